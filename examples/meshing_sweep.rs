//! Error against element count and against time, uniform vs adaptive meshing,
//! on two scenes with independent references (docs/meshing.md):
//!
//! - `scenes/cornell-box.ron`: area-weighted relative RMS of the shown
//!   irradiance (per channel, as [`diffusor::error_metrics::relative_rms`])
//!   at points stratified over the surface area, against the Monte Carlo
//!   reference shipped in `docs/meshing-cornell-reference.csv`, with and
//!   without the reference's own noise subtracted;
//! - `scenes/sharp-shadow.ron`: relative RMS over a 100 × 100 jittered grid of
//!   floor points of the interpolated irradiance against the closed form
//!   ([`diffusor::analytic`]), normalised by the mean closed-form E.
//!
//! Each scene runs uniform meshing at four element sizes and adaptive meshing
//! at five tolerances starting from the second-coarsest size (the coarsest is
//! wider than the sharp shadow's penumbra and the Cornell blocks' contact
//! shadows, which then fall between its sample points).
//!
//!     cargo run --release --example meshing_sweep -- docs/meshing.png > docs/meshing.csv
//!
//! (`-- --quick PNG` runs two coarse sizes and one tolerance, for CI.)
//!
//! writes one CSV row per run on stdout and the 2 × 2 chart (rows: scene;
//! columns: error vs elements, error vs seconds) to the PNG. The Cornell
//! points were written by
//!
//!     cargo run --release --example meshing_sweep -- --write-points docs/meshing-cornell-points.csv
//!
//! and their reference by `diffusor probe` (the command is in docs/meshing.md).
//!
//!     cargo run --release --example meshing_sweep -- --seeds 6 > docs/meshing-seeds.csv
//!
//! repeats the goal's comparison (the finest uniform mesh against adaptive
//! runs from the second-coarsest size) under solver seeds 0 … n − 1: the
//! errors above are one seed's, and the sampling's share of them moves with it.

// The Cornell box at the solver's defaults (what `scenes/cornell-box.ron`
// held when these sweeps were measured), as the tests load it.
#[path = "../tests/support/mod.rs"]
mod support;

use diffusor::analytic::LampAndOccluder;
use diffusor::chart::{self, LabelledPoint, Panel, Series};
use diffusor::color::luminance;
use diffusor::csv_columns;
use diffusor::mesh::Mesh;
use diffusor::meter::irradiance_at;
use diffusor::pipeline::{self, Solved};
use diffusor::probe::{self, ProbePoint, Status};
use diffusor::random;
use diffusor::ray_caster::RayCaster;
use diffusor::scene::MeshingMode;
use diffusor::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Points of the Cornell reference: a few hundred, so 2^19 reference paths per
/// point cost a few minutes on one core (docs/meshing.md).
const CORNELL_POINTS: usize = 600;
/// Seed of the Cornell points' strata jitter.
const POINT_SEED: u64 = 2024;
/// Floor grid of the sharp-shadow error (per side).
const FLOOR_GRID: usize = 100;
/// Seed of the floor grid's jitter.
const FLOOR_SEED: u64 = 7;
/// Uniform element sizes, metres.
const CORNELL_SIZES: [f32; 4] = [0.05, 0.025, 0.0125, 0.00625];
const SHADOW_SIZES: [f32; 4] = [0.1, 0.05, 0.025, 0.0125];
/// Adaptive split tolerances (`mesh.tolerance`: fractions of the scene's mean
/// irradiance, in reflected luminance).
const TOLERANCES: [f32; 5] = [0.1, 0.05, 0.02, 0.01, 0.005];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A Cornell point with the surface area it stands for.
struct WeightedPoint {
    point: ProbePoint,
    /// Area represented, m² (the weights sum to the visible surface area).
    area: f32,
    surface: String,
}

/// Points stratified over the area of every non-emitting surface.
///
/// The strata are the ray caster's own triangles (two per quad piece, one per
/// triangle piece). Triangle i gets n_i points, n_i ∝ its area by the largest
/// remainder, each standing for area A_i / n_i; within it the unit square is
/// cut into n_i equal cells (√n_i rows of near-equal counts, each row as tall
/// as its share of points) with one jittered sample per cell, mapped to the
/// triangle by the area-preserving (s, t) → a + √s·((1 − t)(b − a) + t(c − a)).
/// A point whose ray along its normal first meets the back of a surface lies
/// inside a closed solid (the floor under the blocks, the ceiling behind the
/// light): no light reaches it, nothing sees it, so it is dropped, and with it
/// that area.
fn cornell_points(scene: &Scene, count: usize) -> Vec<WeightedPoint> {
    let mesh = Mesh::build(scene, scene.element_size).expect("the Cornell box meshes");
    let caster = RayCaster::new(&mesh);
    let mut triangles: Vec<([Vec3; 3], u32)> = Vec::new();
    for (i, pc) in mesh.pieces.iter().enumerate() {
        if mesh.patches[pc.patch as usize].emission != Vec3::ZERO {
            continue;
        }
        let [p00, p10, p11, p01] = pc.corners;
        triangles.push(([p00, p10, p11], i as u32));
        if !pc.triangle {
            triangles.push(([p00, p11, p01], i as u32));
        }
    }
    let area = |t: &[Vec3; 3]| 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length() as f64;
    let total: f64 = triangles.iter().map(|(t, _)| area(t)).sum();
    let shares: Vec<f64> = triangles
        .iter()
        .map(|(t, _)| count as f64 * area(t) / total)
        .collect();
    let mut n: Vec<usize> = shares.iter().map(|s| s.floor() as usize).collect();
    let mut order: Vec<usize> = (0..n.len()).collect();
    order.sort_by(|&a, &b| {
        (shares[b] - shares[b].floor()).total_cmp(&(shares[a] - shares[a].floor()))
    });
    let missing = count - n.iter().sum::<usize>();
    for &k in order.iter().take(missing) {
        n[k] += 1;
    }
    let mut out = Vec::new();
    for (k, ((tri, piece), &nk)) in triangles.iter().zip(&n).enumerate() {
        if nk == 0 {
            continue;
        }
        let pc = &mesh.pieces[*piece as usize];
        let name = &scene.objects[mesh.patches[pc.patch as usize].object as usize].name;
        let rows = ((nk as f64).sqrt().round() as usize).max(1);
        let mut index = 0;
        for r in 0..rows {
            // Row r holds c_r points and spans c_r / n_k of s, so every cell
            // has area 1 / n_k.
            let c = nk / rows + usize::from(r < nk % rows);
            let s0 = index as f32 / nk as f32;
            for j in 0..c {
                let (a, b) = random::unit_pair(POINT_SEED, &[k as u64, index as u64]);
                let s = s0 + a * c as f32 / nk as f32;
                let t = (j as f32 + b) / c as f32;
                let [p0, p1, p2] = *tri;
                let p = p0 + s.sqrt() * ((1.0 - t) * (p1 - p0) + t * (p2 - p0));
                index += 1;
                let from = mesh.evaluation_point(*piece, p);
                let enclosed = caster
                    .closest_hit(from, pc.normal, 0.0, f32::INFINITY)
                    .is_some_and(|h| !h.front);
                if !enclosed {
                    out.push(WeightedPoint {
                        point: ProbePoint {
                            line: 0,
                            position: p,
                            normal: pc.normal,
                        },
                        area: (area(tri) / nk as f64) as f32,
                        surface: name.clone(),
                    });
                }
            }
        }
    }
    out
}

fn write_points(path: &Path) {
    let scene = Scene::load(&root().join("scenes/cornell-box.ron")).unwrap();
    let points = cornell_points(&scene, CORNELL_POINTS);
    let kept: f32 = points.iter().map(|p| p.area).sum();
    let mut s = format!(
        "# {} points stratified over the area of every non-emitting surface of\n\
         # scenes/cornell-box.ron ({CORNELL_POINTS} before dropping those inside the blocks or\n\
         # behind the light; visible area {kept:.6} m²), seed {POINT_SEED}. Written by\n\
         # cargo run --release --example meshing_sweep -- --write-points {}\n\
         # area_m2: the surface area each point stands for (the weight of its squared error).\n\
         x,y,z,nx,ny,nz,area_m2,surface\n",
        points.len(),
        path.display()
    );
    for p in &points {
        let (x, n) = (p.point.position, p.point.normal);
        let _ = writeln!(
            s,
            "{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.8},{}",
            x.x, x.y, x.z, n.x, n.y, n.z, p.area, p.surface
        );
    }
    std::fs::write(path, s).unwrap();
    eprintln!("wrote {} points to {}", points.len(), path.display());
}

/// A data row's fields by header name (after `#` comments).
fn csv_rows<const N: usize>(path: &Path, names: [&str; N]) -> Vec<[String; N]> {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e} (see docs/meshing.md)", path.display()));
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'));
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let idx = csv_columns::header_indices(&header, names)
        .unwrap_or_else(|m| panic!("{}: no column {m}", path.display()));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            idx.map(|i| f.get(i).copied().unwrap_or("").trim().to_string())
        })
        .collect()
}

/// The Cornell points with their weights and the reference (value, standard
/// error) at each, None where the reference has no value.
struct CornellReference {
    points: Vec<ProbePoint>,
    areas: Vec<f64>,
    values: Vec<Option<(Vec3, Vec3)>>,
}

fn cornell_reference() -> CornellReference {
    let points_path = root().join("docs/meshing-cornell-points.csv");
    let points = probe::read_points(&points_path).unwrap();
    let areas: Vec<f64> = csv_rows(&points_path, ["area_m2"])
        .iter()
        .map(|[a]| a.parse().unwrap())
        .collect();
    let names = [
        "x", "y", "z", "E_r", "E_g", "E_b", "se_r", "se_g", "se_b", "status",
    ];
    let rows = csv_rows(&root().join("docs/meshing-cornell-reference.csv"), names);
    assert_eq!(rows.len(), points.len(), "reference rows vs points");
    let values = rows
        .iter()
        .zip(&points)
        .map(|(r, p)| {
            let f = |k: usize| r[k].parse::<f32>().ok();
            let pos = Vec3::new(f(0).unwrap(), f(1).unwrap(), f(2).unwrap());
            assert!(
                pos.distance(p.position) < 1e-5,
                "reference row for {}",
                p.position
            );
            match (r[9].as_str(), f(3), f(4), f(5), f(6), f(7), f(8)) {
                ("ok", Some(a), Some(b), Some(c), Some(d), Some(e), Some(g)) => {
                    Some((Vec3::new(a, b, c), Vec3::new(d, e, g)))
                }
                _ => None,
            }
        })
        .collect();
    CornellReference {
        points,
        areas,
        values,
    }
}

/// Cornell error of one solution.
struct CornellError {
    /// Area-weighted relative RMS, reference noise subtracted.
    corrected: f64,
    /// The same without the subtraction.
    raw: f64,
    /// The reference's own relative noise √(Σ w σ² / Σ w r²).
    noise: f64,
    /// Points compared.
    used: usize,
}

/// Per channel, with w the point's area, r̂ the reference and σ its standard
/// error: raw² = Σ w |v − r̂|² / Σ w |r̂|². Since E|v − r̂|² = |v − r|² + Σσ²
/// and E|r̂|² = |r|² + Σσ², the corrected value subtracts Σ w Σσ² from both
/// sums (clamped at 0 when the error is below the noise).
fn cornell_error(solved: &Solved, reference: &CornellReference) -> CornellError {
    let tol = probe::DEFAULT_TOLERANCE * solved.mesh.scene_diagonal;
    let got = probe::probe_solution(&solved.mesh, &solved.solution, &reference.points, tol);
    let (mut num, mut den, mut var, mut used) = (0.0f64, 0.0f64, 0.0f64, 0);
    for ((g, w), r) in got.iter().zip(&reference.areas).zip(&reference.values) {
        if let (Status::Ok, Some(v), Some((r, se))) = (g.located.status, g.irradiance, r) {
            num += w * (v - *r).as_dvec3().length_squared();
            den += w * r.as_dvec3().length_squared();
            var += w * se.as_dvec3().length_squared();
            used += 1;
        }
    }
    CornellError {
        corrected: ((num - var).max(0.0) / (den - var)).sqrt(),
        raw: (num / den).sqrt(),
        noise: (var / den).sqrt(),
        used,
    }
}

/// The floor grid: one jittered point per cell of a FLOOR_GRID² grid over the
/// 2 m × 2 m floor, with the closed-form E (luminance) at each.
fn floor_grid(scene: &Scene) -> (Vec<ProbePoint>, Vec<f64>) {
    let shadow = LampAndOccluder::from_scene(scene, "lamp", "plate").unwrap();
    let points: Vec<ProbePoint> = (0..FLOOR_GRID * FLOOR_GRID)
        .map(|k| {
            let (i, j) = (k % FLOOR_GRID, k / FLOOR_GRID);
            let (a, b) = random::unit_pair(FLOOR_SEED, &[k as u64]);
            let cell = 2.0 / FLOOR_GRID as f32;
            ProbePoint {
                line: 0,
                position: Vec3::new(
                    -1.0 + (i as f32 + a) * cell,
                    0.0,
                    -1.0 + (j as f32 + b) * cell,
                ),
                normal: Vec3::Y,
            }
        })
        .collect();
    let exact = points
        .iter()
        .map(|p| luminance(shadow.irradiance(p.position, p.normal).unwrap()) as f64)
        .collect();
    (points, exact)
}

/// √(mean (v − E)²) / mean E over the floor grid (luminance; the scene is grey).
fn shadow_error(solved: &Solved, points: &[ProbePoint], exact: &[f64]) -> f64 {
    let got: Vec<f64> = points
        .par_iter()
        .map(|p| {
            let piece = probe::locate(&solved.mesh, p.position, p.normal, 1e-4)
                .piece
                .expect("every grid point is on the floor");
            luminance(irradiance_at(
                &solved.mesh,
                &solved.solution,
                piece,
                p.position,
            )) as f64
        })
        .collect();
    let n = exact.len() as f64;
    let mse = got
        .iter()
        .zip(exact)
        .map(|(g, e)| (g - e).powi(2))
        .sum::<f64>()
        / n;
    mse.sqrt() / (exact.iter().sum::<f64>() / n)
}

/// One run of the sweep.
struct Run {
    scene: &'static str,
    adaptive: bool,
    element_size: f32,
    tolerance: Option<f32>,
    elements: usize,
    vertices: usize,
    shots: usize,
    seconds: f64,
    error: f64,
    raw: Option<f64>,
    noise: Option<f64>,
}

/// Meshes and solves, uniform or (with a tolerance) adaptive; returns the
/// result and its wall time.
fn run(scene: &Scene, size: f32, tolerance: Option<f32>) -> (Solved, f64) {
    let mut s = scene.clone();
    s.element_size = size;
    s.meshing.mode = MeshingMode::Uniform;
    if let Some(t) = tolerance {
        s.meshing.mode = MeshingMode::Adaptive;
        s.meshing.tolerance = t;
    }
    let t = Instant::now();
    match pipeline::solve(&s, |_| true) {
        Ok(solved) => (solved, t.elapsed().as_secs_f64()),
        Err(e) => panic!("{size} m, tolerance {tolerance:?}: {e}"),
    }
}

fn sweep<F>(
    name: &'static str,
    scene: &Scene,
    (sizes, tolerances): (&[f32], &[f32]),
    mut error: F,
    runs: &mut Vec<Run>,
) where
    F: FnMut(&Solved) -> (f64, Option<f64>, Option<f64>),
{
    let mut settings: Vec<(f32, Option<f32>)> = sizes.iter().map(|&s| (s, None)).collect();
    settings.extend(tolerances.iter().map(|&t| (sizes[1], Some(t))));
    for (size, tolerance) in settings {
        let (solved, seconds) = run(scene, size, tolerance);
        let (e, raw, noise) = error(&solved);
        let r = Run {
            scene: name,
            adaptive: tolerance.is_some(),
            element_size: size,
            tolerance,
            elements: solved.mesh.elements.len(),
            vertices: solved.mesh.vertices.len(),
            shots: solved.solution.stats.shots,
            seconds,
            error: e,
            raw,
            noise,
        };
        eprintln!(
            "{name}: {} {:.2} mm{}: {} elements, {:.3} s, relative RMS {:.3} %",
            if r.adaptive { "adaptive" } else { "uniform" },
            size * 1000.0,
            tolerance.map_or(String::new(), |t| format!(", tolerance {t}")),
            r.elements,
            seconds,
            100.0 * e
        );
        runs.push(r);
    }
}

fn to_csv(runs: &[Run]) -> String {
    let mut s = String::from(
        "scene,meshing,element_size_m,tolerance,elements,vertices,shots,seconds,relative_rms,relative_rms_raw,reference_noise\n",
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.6}"));
    for r in runs {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{:.5},{:.6},{},{}",
            r.scene,
            if r.adaptive { "adaptive" } else { "uniform" },
            r.element_size,
            r.tolerance.map_or(String::new(), |t| t.to_string()),
            r.elements,
            r.vertices,
            r.shots,
            r.seconds,
            r.error,
            opt(r.raw),
            opt(r.noise)
        );
    }
    s
}

fn chart_panels(runs: &[Run]) -> Vec<Panel> {
    let mut panels = Vec::new();
    for (scene, y_desc) in [
        (
            "cornell-box",
            "area-weighted rel. RMS of E vs MC (noise subtracted)",
        ),
        ("sharp-shadow", "rel. RMS of E vs closed form / mean E"),
    ] {
        for x_is_time in [false, true] {
            let series = [false, true]
                .iter()
                .map(|&adaptive| Series {
                    name: if adaptive { "adaptive" } else { "uniform" }.into(),
                    points: runs
                        .iter()
                        .filter(|r| r.scene == scene && r.adaptive == adaptive)
                        .map(|r| LabelledPoint {
                            x: if x_is_time {
                                r.seconds
                            } else {
                                r.elements as f64
                            },
                            y: r.error,
                            label: match r.tolerance {
                                Some(t) => format!("tol {t}"),
                                None => format!("{} mm", r.element_size * 1000.0),
                            },
                        })
                        .collect(),
                })
                .collect();
            panels.push(Panel {
                title: format!(
                    "{scene}: error vs {}",
                    if x_is_time { "time" } else { "elements" }
                ),
                x_desc: if x_is_time {
                    "wall time of mesh + solve, s (log)"
                } else {
                    "elements (log)"
                }
                .into(),
                y_desc: format!("{y_desc} (log)"),
                series,
            });
        }
    }
    panels
}

/// One run: element size, metres, and the adaptive tolerance (`None`: uniform).
type Setting = (f32, Option<f32>);

/// The goal's runs per scene: the finest uniform mesh and adaptive meshing
/// from the second-coarsest size.
const SEED_RUNS: [(&str, &[Setting]); 2] = [
    (
        "cornell-box",
        &[
            (0.00625, None),
            (0.025, Some(0.05)),
            (0.025, Some(0.02)),
            (0.025, Some(0.01)),
        ],
    ),
    (
        "sharp-shadow",
        &[(0.0125, None), (0.05, Some(0.1)), (0.05, Some(0.05))],
    ),
];

/// Prints one CSV row per scene, run and solver seed in `0..seeds`.
fn seed_study(seeds: u64) {
    let cornell = support::cornell_at_solver_defaults();
    let reference = cornell_reference();
    let shadow = Scene::load(&root().join("scenes/sharp-shadow.ron")).unwrap();
    let (points, exact) = floor_grid(&shadow);
    println!("scene,seed,meshing,element_size_m,tolerance,elements,seconds,relative_rms");
    for seed in 0..seeds {
        for (name, runs) in SEED_RUNS {
            for &(size, tolerance) in runs {
                let mut scene = if name == "cornell-box" {
                    cornell.clone()
                } else {
                    shadow.clone()
                };
                scene.solver.seed = seed;
                let (solved, seconds) = run(&scene, size, tolerance);
                let error = if name == "cornell-box" {
                    cornell_error(&solved, &reference).corrected
                } else {
                    shadow_error(&solved, &points, &exact)
                };
                println!(
                    "{name},{seed},{},{size},{},{},{seconds:.5},{error:.6}",
                    if tolerance.is_some() {
                        "adaptive"
                    } else {
                        "uniform"
                    },
                    tolerance.map_or(String::new(), |t| t.to_string()),
                    solved.mesh.elements.len()
                );
            }
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--write-points") {
        let path = args.get(1).expect("--write-points PATH");
        write_points(Path::new(path));
        return;
    }
    if args.first().map(String::as_str) == Some("--seeds") {
        let n = args.get(1).and_then(|n| n.parse().ok()).expect("--seeds N");
        seed_study(n);
        return;
    }
    // `--quick [PNG]`: two coarse sizes and one tolerance per scene, so that CI
    // can run the whole example in seconds (.ci/docs-figures --quick).
    let quick = args.first().map(String::as_str) == Some("--quick");
    let args = if quick { &args[1..] } else { &args[..] };
    let (cornell_sizes, shadow_sizes, tolerances): (&[f32], &[f32], &[f32]) = if quick {
        (&[0.1, 0.05], &[0.2, 0.1], &[0.1])
    } else {
        (&CORNELL_SIZES, &SHADOW_SIZES, &TOLERANCES)
    };
    let mut runs = Vec::new();

    let cornell = support::cornell_at_solver_defaults();
    let reference = cornell_reference();
    sweep(
        "cornell-box",
        &cornell,
        (cornell_sizes, tolerances),
        |s| {
            let e = cornell_error(s, &reference);
            if e.used != reference.points.len() {
                eprintln!("  {} of {} points compared", e.used, reference.points.len());
            }
            (e.corrected, Some(e.raw), Some(e.noise))
        },
        &mut runs,
    );

    let shadow = Scene::load(&root().join("scenes/sharp-shadow.ron")).unwrap();
    let (points, exact) = floor_grid(&shadow);
    sweep(
        "sharp-shadow",
        &shadow,
        (shadow_sizes, tolerances),
        |s| (shadow_error(s, &points, &exact), None, None),
        &mut runs,
    );

    print!("{}", to_csv(&runs));
    if let Some(path) = args.first() {
        chart::draw_panels(Path::new(path), &chart_panels(&runs), 2, 1200, 900).unwrap();
        eprintln!("wrote {path}");
    }
}
