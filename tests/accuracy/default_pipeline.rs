//! The solver's default pipeline (adaptive meshing from 25 mm, what
//! `scenes/cornell-box.ron` held before it chose its own route:
//! `--solver-defaults --element-size 0.025`) against the stored Monte Carlo
//! reference, at points in light, in penumbra and in umbra; and, at the end,
//! the bundled scene files' own routes against theirs.
//!
//! Reference: `docs/meshing-cornell-reference.csv`, 2²⁰ paths at each of the
//! 573 points of `docs/meshing-cornell-points.csv` (stratified over every
//! surface's area), written by
//! `diffusor probe scenes/cornell-box.ron --points docs/meshing-cornell-points.csv
//! --reference 1048576 --threads 1 -o docs/meshing-cornell-reference.csv`
//! (docs/meshing.md, "The error measures"). Stored, because at 2²⁰ paths it
//! costs 7 CPU-minutes; the solve it is compared with runs here, so a solver
//! bug moves the solver's side.
//!
//! Each point is classed by the fraction f of the lamp it sees, found with the
//! reference's own tracer (not the solver's ray caster) over a 16 × 16 grid of
//! lamp points: light (f = 1), penumbra (0 < f < 1), umbra (f = 0, or the lamp
//! behind the point's horizon: indirect light only).

use crate::support;
use diffusor::color::luminance;
use diffusor::lambert::point_to_polygon;
use diffusor::mesh::{Mesh, Piece};
use diffusor::pipeline;
use diffusor::probe::{self, ProbePoint, Status};
use diffusor::reference::tracer::Tracer;
use diffusor::refine::RefinementStop;
use diffusor::scene::MeshingMode;
use glam::{DVec3, Vec3};
use std::fmt::Write;
use std::path::Path;

/// Lamp samples per side for the seen fraction.
const LAMP_GRID: usize = 16;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Class {
    Light,
    Penumbra,
    Umbra,
}

/// One compared point: luminance irradiance of solver and reference (W/m²),
/// the reference's standard error of it, its error bound, the point's area
/// weight (m²) and its lamp visibility.
#[derive(Clone, Copy, Debug)]
struct Compared {
    position: Vec3,
    solver: f64,
    reference: f64,
    sigma: f64,
    bound: f64,
    area: f64,
    seen: f64,
    class: Class,
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Columns `names` of a CSV with a header (after `#` comments), by name.
fn columns<const N: usize>(path: &Path, names: [&str; N]) -> Vec<[String; N]> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text
        .lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty());
    let header: Vec<&str> = lines.next().unwrap().split(',').map(str::trim).collect();
    let idx = names.map(|n| {
        header
            .iter()
            .position(|h| *h == n)
            .unwrap_or_else(|| panic!("{}: no column {n}", path.display()))
    });
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            idx.map(|i| f.get(i).copied().unwrap_or("").trim().to_string())
        })
        .collect()
}

/// The Cornell box's reference (E and its standard error per channel) at
/// each point, None where it has no value, and each point's area weight.
fn stored_reference(points: &[ProbePoint]) -> (Vec<Option<(Vec3, Vec3)>>, Vec<f64>) {
    stored_reference_in(
        "docs/meshing-cornell-points.csv",
        "docs/meshing-cornell-reference.csv",
        points,
    )
}

/// [`stored_reference`] from a points file (with `area_m2`) and its
/// reference CSV, both relative to the repository.
fn stored_reference_in(
    points_file: &str,
    reference_file: &str,
    points: &[ProbePoint],
) -> (Vec<Option<(Vec3, Vec3)>>, Vec<f64>) {
    let points_path = root().join(points_file);
    let areas: Vec<f64> = columns(&points_path, ["area_m2"])
        .iter()
        .map(|[a]| a.parse().unwrap())
        .collect();
    let rows = columns(
        &root().join(reference_file),
        [
            "x", "y", "z", "E_r", "E_g", "E_b", "se_r", "se_g", "se_b", "status",
        ],
    );
    assert_eq!(rows.len(), points.len(), "reference rows against points");
    assert_eq!(areas.len(), points.len(), "areas against points");
    let values = rows
        .iter()
        .zip(points)
        .map(|(r, p)| {
            let f = |k: usize| r[k].parse::<f32>().unwrap();
            let at = Vec3::new(f(0), f(1), f(2));
            assert!(at.distance(p.position) < 1e-5, "row for {}", p.position);
            (r[9] == "ok").then(|| (Vec3::new(f(3), f(4), f(5)), Vec3::new(f(6), f(7), f(8))))
        })
        .collect();
    (values, areas)
}

/// Fraction of the lamp seen from a point (of the grid samples in front of
/// both the point and the lamp), or None when no sample is.
fn seen_fraction(
    tracer: &Tracer,
    lamp: &Piece,
    lamp_patch: u32,
    start: Vec3,
    normal: Vec3,
    patch: u32,
) -> Option<f64> {
    let [p00, p10, p11, p01] = lamp.corners;
    let (mut facing, mut seen) = (0, 0);
    for i in 0..LAMP_GRID {
        for j in 0..LAMP_GRID {
            let (u, v) = (
                (i as f32 + 0.5) / LAMP_GRID as f32,
                (j as f32 + 0.5) / LAMP_GRID as f32,
            );
            let z = p00.lerp(p10, u).lerp(p01.lerp(p11, u), v);
            let d = z - start;
            if d.dot(normal) <= 0.0 || -d.dot(lamp.normal) <= 0.0 {
                continue;
            }
            facing += 1;
            seen += !tracer.occluded(start, z, patch, lamp_patch) as usize;
        }
    }
    (facing > 0).then(|| seen as f64 / facing as f64)
}

/// Distance from `p` to the nearest piece of another patch, metres.
fn distance_to_other_patches(mesh: &Mesh, patch: u32, p: Vec3) -> f32 {
    let segment = |a: Vec3, b: Vec3| {
        let t = ((p - a).dot(b - a) / (b - a).length_squared().max(1e-30)).clamp(0.0, 1.0);
        p.distance(a + t * (b - a))
    };
    mesh.pieces
        .iter()
        .filter(|pc| pc.patch != patch)
        .map(|pc| {
            let k = if pc.triangle { 3 } else { 4 };
            let c = &pc.corners[..k];
            // Inside the (convex, planar) piece's outline: the plane distance.
            let height = (p - c[0]).dot(pc.normal);
            let q = p - height * pc.normal;
            let inside =
                (0..k).all(|i| (c[(i + 1) % k] - c[i]).cross(q - c[i]).dot(pc.normal) >= 0.0);
            if inside {
                height.abs()
            } else {
                (0..k)
                    .map(|i| segment(c[i], c[(i + 1) % k]))
                    .fold(f32::INFINITY, f32::min)
            }
        })
        .fold(f32::INFINITY, f32::min)
}

/// The default Cornell solve compared with the reference at every point,
/// with each point's bound; and the count of points left out at contact
/// lines.
fn compare() -> (Vec<Compared>, usize) {
    let scene = support::cornell_at_solver_defaults();
    assert_eq!(scene.meshing.mode, MeshingMode::Adaptive, "the default");
    let solved = pipeline::solve(&scene, |_| true).unwrap();
    let (mesh, solution) = (&solved.mesh, &solved.solution);
    let refinement = solved.refinement.as_ref().unwrap();
    // The contract below is the refinement's: it holds where refinement
    // stopped because every leaf was within tolerance.
    assert_eq!(
        refinement.stop,
        RefinementStop::WithinTolerance,
        "{refinement:?}"
    );

    let points = probe::read_points(&root().join("docs/meshing-cornell-points.csv")).unwrap();
    let (reference, areas) = stored_reference(&points);
    let tol = probe::DEFAULT_TOLERANCE * mesh.scene_diagonal;
    let got = probe::probe_solution(mesh, solution, &points, tol);
    let tracer = Tracer::new(mesh, 1e-6);
    let lamp_patch = mesh
        .patches
        .iter()
        .position(|p| p.emission.max_element() > 0.0)
        .unwrap() as u32;
    let lamp = &mesh.patches[lamp_patch as usize];
    assert_eq!(lamp.pieces.len(), 1, "one lamp quad");
    let lamp_piece = &mesh.pieces[lamp.pieces.start as usize];

    // The refinement's threshold: τ × the area-weighted mean luminance of the
    // shown irradiance (refine::split_decision), W/m².
    let (mut sum, mut weight) = (0.0f64, 0.0f64);
    for (v, vertex) in mesh.vertices.iter().enumerate() {
        sum += luminance(solution.shown_irradiance(v)) as f64 * vertex.area_weight as f64;
        weight += vertex.area_weight as f64;
    }
    let threshold = scene.meshing.tolerance as f64 * sum / weight;
    // The unshot power is shown as a uniform ambient; where the light it stands
    // for would land differs from that by at most all of it, a share
    // `unshot_fraction` of the light. (`lost` is no deficit here: the box is
    // open at its front, and refinement books its re-gathers there.)
    let st = &solution.stats;
    let y = |p: [f64; 3]| luminance(DVec3::from(p).as_vec3()) as f64;
    let books = st.unshot_fraction;
    // Source cells of the lamp's shot (one shadow ray each).
    let cells = scene.solver.shooter_cells as f64;
    let contact = 2.0 * scene.meshing.min_element_size;

    let mut out = Vec::new();
    let mut at_contact = 0;
    for ((g, r), &area) in got.iter().zip(&reference).zip(&areas) {
        let (Status::Ok, Some(v), Some((e, se)), Some(piece)) =
            (g.located.status, g.irradiance, *r, g.located.piece)
        else {
            continue;
        };
        let pc = &mesh.pieces[piece as usize];
        let x = g.located.surface_point;
        if distance_to_other_patches(mesh, pc.patch, x) < contact {
            at_contact += 1;
            continue;
        }
        let n = g.point.normal;
        let start = tracer.start_point(pc.patch, x, n).unwrap();
        let seen = seen_fraction(&tracer, lamp_piece, lamp_patch, start, n, pc.patch);
        let class = match seen {
            Some(f) if f >= 1.0 => Class::Light,
            Some(f) if f > 0.0 => Class::Penumbra,
            _ => Class::Umbra,
        };
        let rho = mesh.patches[pc.patch as usize].reflectance;
        let reference = luminance(e) as f64;
        // The channels' standard errors come from one path set, so they are
        // correlated; the weights' sum bounds σ_Y for any correlation.
        let sigma = luminance(se) as f64;
        // Interpolation: the refinement leaves no probed node whose reflected
        // luminance error Y(ρ·ΔE) exceeds the threshold; in irradiance that is
        // threshold / ρ_eff, with ρ_eff = Y(ρE)/Y(E) of the light there (the
        // error has about the colour of the light).
        let rho_eff = luminance(rho * e) as f64 / reference;
        let interpolation = threshold / rho_eff;
        // Penumbra: one shadow ray per source cell; the seen fraction's
        // estimate has σ ≤ 1/(2√cells) of the unoccluded direct light, the
        // solver reads that noise (4σ) and the refinement lets through errors
        // under twice it (split_decision's NOISE_MARGIN).
        let visibility = if class == Class::Penumbra {
            let unoccluded = std::f64::consts::PI
                * luminance(lamp.emission) as f64
                * point_to_polygon(x, n, &lamp_piece.corners) as f64;
            (4.0 + 2.0) * unoccluded / (2.0 * cells.sqrt())
        } else {
            0.0
        };
        let bound = 4.0 * sigma + interpolation + books * reference + visibility;
        out.push(Compared {
            position: g.point.position,
            solver: luminance(v) as f64,
            reference,
            sigma,
            bound,
            area,
            seen: seen.unwrap_or(0.0),
            class,
        });
    }
    println!(
        "threshold {threshold:.4} W/m², unshot {:.3} %, lost {:.2} % of emitted, {} elements, contact band {:.1} mm ({at_contact} points)",
        100.0 * books,
        100.0 * y(st.lost_power) / y(st.emitted_power),
        mesh.elements.len(),
        1e3 * contact
    );
    (out, at_contact)
}

/// Every point within its bound: 4σ of the stored reference, the adaptive
/// refinement's own tolerance converted to irradiance, the unshot power as a
/// share of the point's light, and in penumbrae the solver's visibility
/// noise. Points within two minimum
/// elements of another surface (contact lines, where refinement stops at
/// `min_element_size` and no bound follows from the settings) are left out and
/// counted.
#[test]
fn default_pipeline_matches_the_reference_in_light_penumbra_and_umbra() {
    let (points, at_contact) = compare();
    let mut table = String::new();
    let mut failed = Vec::new();
    for class in [Class::Light, Class::Penumbra, Class::Umbra] {
        let of: Vec<&Compared> = points.iter().filter(|c| c.class == class).collect();
        let w: f64 = of.iter().map(|c| c.area).sum();
        let num: f64 = of
            .iter()
            .map(|c| c.area * (c.solver - c.reference).powi(2))
            .sum();
        let noise: f64 = of.iter().map(|c| c.area * c.sigma * c.sigma).sum();
        let den: f64 = of.iter().map(|c| c.area * c.reference.powi(2)).sum();
        let rms = ((num - noise).max(0.0) / (den - noise)).sqrt();
        let worst = of
            .iter()
            .map(|c| ((c.solver - c.reference).abs() / c.bound, c))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        writeln!(
            table,
            "{class:?}: {} points, {w:.3} m², rel. RMS {:.2} %; worst |error|/bound {:.2} at {} (f = {:.2}, solver {:.4}, reference {:.4} ± {:.4}, bound {:.4})",
            of.len(),
            100.0 * rms,
            worst.0,
            worst.1.position,
            worst.1.seen,
            worst.1.solver,
            worst.1.reference,
            worst.1.sigma,
            worst.1.bound,
        )
        .unwrap();
        failed.extend(
            of.iter()
                .filter(|c| (c.solver - c.reference).abs() > c.bound)
                .map(|c| {
                    format!(
                        "{class:?} {}: {:.4} vs {:.4} (bound {:.4})",
                        c.position, c.solver, c.reference, c.bound
                    )
                }),
        );
    }
    println!("{table}");
    // Each class is there in numbers (the 573 points are stratified by area),
    // and the contact band is a small part of them.
    for class in [Class::Light, Class::Penumbra, Class::Umbra] {
        let n = points.iter().filter(|c| c.class == class).count();
        assert!(n >= 30, "{n} {class:?} points\n{table}");
    }
    assert!(at_contact < 60, "{at_contact} points at contact lines");
    assert!(failed.is_empty(), "{}\n{table}", failed.join("\n"));
}

/// The stored reference is still what the reference computes: at 9 of its
/// points (every 71st, spread over the surfaces) the current reference
/// with 2¹⁶ paths agrees with the stored 2²⁰-path value within 4 σ of their
/// difference (σ² the sum of both variances). The stored file predates the
/// reference's own tracer and start point, so this also checks that change
/// moved nothing beyond noise.
#[test]
fn stored_reference_is_reproduced_by_the_current_reference() {
    use diffusor::reference::Reference;
    let scene = support::cornell_at_solver_defaults();
    let (mesh, _) = support::prepare(&scene);
    let points = probe::read_points(&root().join("docs/meshing-cornell-points.csv")).unwrap();
    let (stored, _) = stored_reference(&points);
    let chosen: Vec<ProbePoint> = points.iter().step_by(71).copied().collect();
    assert_eq!(chosen.len(), 9, "points chosen");
    let reference = Reference::new(&mesh, scene.solver.seed.wrapping_add(1));
    let tol = probe::DEFAULT_TOLERANCE * mesh.scene_diagonal;
    let fresh = probe::probe_reference(&reference, &chosen, tol, 1 << 16);
    let mut compared = 0;
    for (k, f) in fresh.iter().enumerate() {
        let Some((e, se)) = stored[k * 71] else {
            continue;
        };
        let (v, s) = (f.irradiance.unwrap(), f.std_error.unwrap());
        for c in 0..3 {
            let sigma = (se[c].powi(2) + s[c].powi(2)).sqrt();
            assert!(
                (v[c] - e[c]).abs() <= 4.0 * sigma,
                "{} channel {c}: now {} ± {}, stored {} ± {}",
                f.point.position,
                v[c],
                s[c],
                e[c],
                se[c]
            );
        }
        compared += 1;
    }
    assert!(compared >= 8, "{compared} points compared");
}

/// Area-weighted relative RMS of luminance of the points `scene_file` reads
/// as it ships (its coarse uniform solve, read by the final gather its
/// `shading.points` asks for, as `diffusor probe SCENE` reads them) against
/// the stored reference, and the reference's own noise on the same measure.
/// The noise is subtracted as benches/radiance_compare.py subtracts it; a
/// point the gather does not read counts as 0 so that it cannot hide an
/// error.
fn shipped_route_error(scene_file: &str, points_file: &str, reference_file: &str) -> (f64, f64) {
    use diffusor::final_gather::FinalGather;
    use diffusor::scene::{GatherSettings, PointShading};
    let scene = support::scene_file(scene_file);
    let PointShading::Gather(rays) = scene.shading.points else {
        panic!("{scene_file} gathers its points: {:?}", scene.shading)
    };
    assert_eq!(
        scene.meshing.mode,
        MeshingMode::Uniform,
        "{scene_file}'s route"
    );
    let solved = pipeline::solve(&scene, |_| true).unwrap();
    let points = probe::read_points(&root().join(points_file)).unwrap();
    let (reference, areas) = stored_reference_in(points_file, reference_file, &points);
    let gather = FinalGather::new(
        &solved.mesh,
        &solved.caster,
        &solved.solution,
        GatherSettings::with_indirect(rays),
        scene.solver.seed,
    );
    let tol = probe::DEFAULT_TOLERANCE * solved.mesh.scene_diagonal;
    let got = probe::probe_gather(&gather, &solved.mesh, &points, tol);
    let (mut num, mut den, mut noise, mut compared) = (0.0f64, 0.0f64, 0.0f64, 0);
    for ((g, r), &w) in got.iter().zip(&reference).zip(&areas) {
        let Some((e, se)) = *r else { continue };
        let y = g.irradiance.map_or(0.0, |v| luminance(v) as f64);
        let yr = luminance(e) as f64;
        // The channels' errors come from one path set: their weighted sum
        // bounds σ_Y for any correlation.
        let sy = luminance(se) as f64;
        num += w * (y - yr).powi(2);
        den += w * yr * yr;
        noise += w * sy * sy;
        compared += 1;
    }
    assert!(compared > 400, "{scene_file}: {compared} points compared");
    (
        ((num - noise).max(0.0) / (den - noise)).sqrt(),
        (noise / den).sqrt(),
    )
}

/// The Cornell box as its scene file ships it (35 mm, projected source
/// radiosity, hidden receivers filled, 32 source cells, points gathered
/// with 1024 rays) at the 573 points. The bound is the target for
/// points, 1 % (measured 0.59 %, docs/performance.md "The bundled scene's
/// route"; the reference's noise 0.08 %). Losing the gather's direct or
/// indirect part, or reading the solution instead (1.97 %), fails.
#[test]
fn the_cornell_files_own_route_reads_the_points_within_one_percent() {
    let (rms, noise) = shipped_route_error(
        "scenes/cornell-box.ron",
        "docs/meshing-cornell-points.csv",
        "docs/meshing-cornell-reference.csv",
    );
    assert!(
        rms < 0.01,
        "{:.3} % RMS (reference noise {:.3} %)",
        100.0 * rms,
        100.0 * noise
    );
}

/// The furnished room as its scene file ships it (0.2 m, the same options)
/// at its 499 points (docs/radiance-comparison.md), against its stored
/// reference: the same 1 % bound.
#[test]
fn the_furnished_rooms_own_route_reads_the_points_within_one_percent() {
    let (rms, noise) = shipped_route_error(
        "scenes/furnished-room.ron",
        "docs/furnished-room-points.csv",
        "docs/furnished-room-reference.csv",
    );
    assert!(
        rms < 0.01,
        "{:.3} % RMS (reference noise {:.3} %)",
        100.0 * rms,
        100.0 * noise
    );
}
