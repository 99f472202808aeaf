//! Luminaires from photometric files (tests/corpus/luminaires/) against
//! closed forms: an isotropic web's I·cos θ/r², a cosine web against a
//! Lambertian disk in the far and near field, the lumens the solve emits,
//! the symmetric forms against their full forms, EULUMDAT against IES,
//! rotation about the aim and the tilt factor.

use crate::support::{prepare, scene};
use diffusor::color::luminance;
use diffusor::form_factor::point_light::irradiance_at;
use diffusor::mesh::Mesh;
use diffusor::scene::{LUMENS_PER_WATT, Photometry, PointLight, Scene};
use diffusor::solve::{ProgressiveSolver, Solution};
use glam::{DVec3, Vec3};
use std::f64::consts::PI;
use std::path::Path;

const CORPUS: &str = "tests/corpus/luminaires";

/// A black (ρ = 0) floor at y = 0, 2·half m square, facing up, lit by `luminaires`.
fn black_floor(luminaires: &str, half: f32, element: f32) -> Scene {
    scene(&format!(
        r#"(
        materials: {{ "black": (reflectance: (0, 0, 0)) }},
        objects: [
            (name: "floor", material: "black",
             shape: Quad([(-{half}, 0, {half}), ({half}, 0, {half}), ({half}, 0, -{half}), (-{half}, 0, -{half})])),
        ],
        luminaires: [{luminaires}],
        camera: (eye: (0, 3, 0.01), target: (0, 0, 0), fov_y_degrees: 60, width: 32, height: 32),
        mesh: (element_size: {element}, meshing: Uniform),
        solver: (residual: 1e-6),
    )"#
    ))
}

fn at(file: &str, position: [f32; 3], more: &str) -> String {
    format!(
        "(file: \"{CORPUS}/{file}\", position: ({}, {}, {}){more})",
        position[0], position[1], position[2]
    )
}

fn solved(scene: &Scene) -> (Mesh, Solution) {
    let (mesh, caster) = prepare(scene);
    let s = ProgressiveSolver::new(&mesh, &caster, &scene.solver)
        .unwrap()
        .run(|_| true);
    (mesh, s)
}

fn receiver(mesh: &Mesh, v: usize) -> DVec3 {
    let vx = &mesh.vertices[v];
    mesh.evaluation_point(vx.piece, vx.position).as_dvec3()
}

fn photometry(file: &str) -> Photometry {
    Photometry::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(CORPUS)
            .join(file),
    )
    .unwrap_or_else(|e| panic!("{file}: {e}"))
}

/// E = I/r²·cos θ at every vertex of a black plane under isotropic.ies
/// (79.577472 cd, no opening so no near field).
///
/// Tolerance 1e-5 relative, as for a point light (tests/accuracy/lights.rs):
/// the closed form is evaluated at each vertex's evaluation point in f64;
/// what is left is f32 arithmetic (r², cos θ, the division, the f32 intensity
/// 79.577472/683), a few 1e-7, and the web itself, whose equal values
/// interpolate exactly (a + t·(b − a) with b = a).
#[test]
fn an_isotropic_luminaire_gives_i_cos_over_r_squared_at_every_vertex() {
    let light = DVec3::new(0.3, 0.7, -0.2);
    let scene = black_floor(&at("isotropic.ies", [0.3, 0.7, -0.2], ""), 1.0, 0.1);
    let (mesh, s) = solved(&scene);
    assert_eq!(s.stats.shots, 1, "one luminaire shot, then nothing unshot");
    let i = 79.577472 / LUMENS_PER_WATT as f64;
    let mut worst = 0.0f64;
    for v in 0..mesh.vertices.len() {
        let x = receiver(&mesh, v);
        let d = light - x;
        let r2 = d.length_squared();
        let expected = i * (d.y / r2.sqrt()) / r2;
        let got = s.irradiance[v].as_dvec3();
        worst = worst.max(
            ((got - DVec3::splat(expected)) / expected)
                .abs()
                .max_element(),
        );
    }
    println!(
        "{} vertices: worst relative error {worst:.2e}",
        mesh.vertices.len()
    );
    assert!(mesh.vertices.len() >= 400, "{}", mesh.vertices.len());
    assert!(worst < 1e-5, "worst relative error {worst}");
}

/// Irradiance on a parallel plane at height h below the centre of a
/// Lambertian disk of radius `r` and luminance L = I0/(πr²), at lateral
/// offset d: πL/2·(1 − (h² + d² − r²)/√((h² + d² + r²)² − 4r²d²)).
fn disk_irradiance(i0: f64, r: f64, h: f64, d: f64) -> f64 {
    let l = i0 / (PI * r * r);
    let s = h * h + d * d;
    PI * l / 2.0 * (1.0 - (s - r * r) / ((s + r * r).powi(2) - 4.0 * r * r * d * d).sqrt())
}

/// The light of a scene and the irradiance it gives at floor point `x` (normal +y).
fn floor_irradiance(scene: &Scene, x: Vec3) -> f64 {
    let (mesh, caster) = prepare(scene);
    let light = &mesh.point_lights[0];
    let (e, _) = irradiance_at(light, &caster, x, Vec3::Y, mesh.pieces[0].patch);
    e.x as f64
}

/// cosine.ies (I = 1000·cos γ cd, a round opening of diameter D = 0.2 m)
/// seen from beyond 5·D is a point, and a Lambertian disk of that far field
/// differs from a point by its first-order near-field term: expanding the
/// disk's closed form in R²/r² gives
/// E_point/E_disk − 1 = (R²/r²)(1 − 3 sin²γ) + O(R⁴/r⁴). The test checks that prediction, so both a wrong point
/// irradiance and a wrong web show.
///
/// Tolerance: the web's linear interpolation of cos γ at 5° steps, at most
/// Δ²/8 · cos γ_lo/cos γ ≤ 0.00104 relative for γ ≤ 45°, plus the second-order
/// term, below 3·(R²/r²)² ≤ 3e-4 at r ≥ 1 m, plus f32 (1e-6).
#[test]
fn a_cosine_web_matches_a_lambertian_disks_far_field() {
    let (i0, radius) = (1000.0 / LUMENS_PER_WATT as f64, 0.1);
    let mut checked = 0;
    let mut worst = 0.0f64;
    for h in [1.0f32, 1.5, 3.0, 6.0] {
        let scene = black_floor(&at("cosine.ies", [0.0, h, 0.0], ""), 8.0, 2.0);
        for gamma in [0.0f64, 7.0, 15.0, 22.5, 30.0, 37.0, 45.0] {
            let d = h as f64 * gamma.to_radians().tan();
            let x = Vec3::new(d as f32, 0.0, 0.0);
            let got = floor_irradiance(&scene, x);
            let exact = disk_irradiance(i0, radius, h as f64, d);
            let r2 = (h as f64).powi(2) + d * d;
            let predicted = radius * radius / r2 * (1.0 - 3.0 * gamma.to_radians().sin().powi(2));
            let residual = got / exact - 1.0 - predicted;
            let bound = 0.00104 + 3.0 * (radius * radius / r2).powi(2) + 1e-6;
            worst = worst.max(residual.abs() / bound);
            assert!(
                residual.abs() <= bound,
                "h {h}, γ {gamma}: point/disk − 1 = {} predicted {predicted}",
                got / exact - 1.0
            );
            checked += 1;
        }
    }
    println!("worst residual / bound {worst:.3}");
    assert_eq!(checked, 28);
}

/// Nearer than 5·D the luminaire is its opening in n × n cells. On the
/// axis of cosine.ies over a parallel plane:
/// - each cell at radius s gives I0·h²/(h² + s²)²/n², so the model's error
///   against the disk is (R²/h²)(1 − 2⟨s²⟩/R²) to first order, with ⟨s²⟩
///   the cells' mean squared radius: between 0 and the point's R²/h²
///   (⟨s²⟩ ∈ [0, R²/2]), so never worse than the point; with n = 2 the
///   concentric cells' centres are at s = R/2, which halves it;
/// - so the jump at 5·D between the point (error R²/h²) and n = 2 (error
///   R²/(2h²)) is at most R²/h² = 1 %;
/// - with more cells it converges to the disk.
///
/// Second-order terms are below 3·(R²/h²)² relative (the far field's
/// expansion), which the 10 % margins on the first-order fractions cover
/// for R²/h² ≤ 0.04 (h ≥ 0.5 m).
#[test]
fn the_near_field_is_never_worse_than_the_point_and_joins_it_at_five_openings() {
    let (i0, radius, d) = (1000.0 / LUMENS_PER_WATT as f64, 0.1, 0.2f64);
    let mut checked = 0;
    for (h, cells) in [
        (0.5f32, 2usize),
        (0.8, 2),
        (0.999, 2),
        (0.3, 4),
        (0.2, 5),
        (0.1, 8),
        (0.05, 8),
    ] {
        let scene = black_floor(&at("cosine.ies", [0.0, h, 0.0], ""), 1.0, 0.5);
        let light: &PointLight = &scene.point_lights[0];
        let mut sources = 0;
        light.for_each_source(Vec3::ZERO, |_, _| sources += 1);
        assert_eq!(sources, cells * cells, "h {h}: n = ⌈5D/h⌉ = {cells}");
        let got = floor_irradiance(&scene, Vec3::ZERO);
        let exact = disk_irradiance(i0, radius, h as f64, 0.0);
        let point_error = radius * radius / (h as f64).powi(2);
        let error = got / exact - 1.0;
        assert!(
            (0.0..=point_error.min(1.0)).contains(&error),
            "h {h}: error {error} against the point's {point_error}"
        );
        if cells == 2 {
            assert!(
                (error / point_error - 0.5).abs() < 0.1,
                "h {h}: n = 2 should halve the point's error: {error} vs {point_error}"
            );
        }
        if h <= 0.2 {
            // 25 to 64 cells: ⟨s²⟩ within 15 % of R²/2, so under 30 % of the point's error.
            assert!(error < 0.3 * point_error, "h {h}: {error} vs {point_error}");
        }
        checked += 1;
    }
    // The crossover: just inside and just outside 5·D.
    let inside = floor_irradiance(
        &black_floor(&at("cosine.ies", [0.0, 0.9999, 0.0], ""), 1.0, 0.5),
        Vec3::ZERO,
    );
    let outside = floor_irradiance(
        &black_floor(&at("cosine.ies", [0.0, 1.0001, 0.0], ""), 1.0, 0.5),
        Vec3::ZERO,
    );
    // Scale the two to the same height (the 2e-4 apart changes E by 4e-4 as 1/h²).
    let jump = (inside * 0.9999f64.powi(2)) / (outside * 1.0001f64.powi(2)) - 1.0;
    println!("jump at 5·D: {jump:+.5}");
    assert!(
        jump.abs() <= radius * radius / (5.0 * d).powi(2),
        "jump {jump}"
    );
    assert_eq!(checked, 7);
}

/// The solve emits the web's lumens × multiplier, 683·Y(power), which is the
/// lumens the file states: isotropic.ies states 1000 lm (1 lamp × 1000 lm)
/// and writes 79.577472 cd = 1000/(4π) rounded to 6 decimals (5.7e-9
/// relative); cosine.ies (absolute photometry) is 1000·cos γ, whose flux is
/// π·1000 lm, and its web's linear interpolation at 5° steps loses at most
/// 2π·(Δ²/8)·I0 of it, Δ²/4 = 1.9e-3 relative; downlight-isym1.ldt's
/// cd/klm were written scaled so that its web gives its light output ratio
/// (90 %) of the lamps' 2000 lm, with the web's flux rounded to 0.1 lm in
/// that scale (±0.05 of 2791.2 lm: 2e-5), so it checks the cd/klm × klm
/// scaling. The solver's own figure is the f64 integral of the f32 peak
/// intensity: 1e-6.
#[test]
fn the_lumens_the_solve_emits_are_the_files_lumens_times_the_multiplier() {
    let mut checked = 0;
    for (file, lumens, tolerance, multiplier) in [
        ("isotropic.ies", 1000.0, 1e-8, 2.5),
        ("cosine.ies", PI * 1000.0, 1.9e-3, 1.0),
        ("downlight-isym1.ldt", 1800.0, 3e-5, 0.5),
    ] {
        let p = photometry(file);
        let web_lumens = p.web.flux();
        println!(
            "{file}: stated {:?} lm, web {web_lumens:.4} lm",
            p.stated_lumens
        );
        assert!(
            (web_lumens / lumens - 1.0).abs() <= tolerance,
            "{file}: web {web_lumens} lm vs {lumens}"
        );
        let scene = black_floor(
            &at(
                file,
                [0.0, 1.5, 0.0],
                &format!(", multiplier: {multiplier}"),
            ),
            1.0,
            0.25,
        );
        let (_, s) = solved(&scene);
        let emitted = DVec3::from(s.stats.emitted_power);
        let solve_lumens = LUMENS_PER_WATT as f64 * luminance(emitted.as_vec3()) as f64;
        let expected = web_lumens * multiplier;
        println!(
            "{file} × {multiplier}: the solve emits {solve_lumens:.4} lm, expected {expected:.4}"
        );
        assert!(
            (solve_lumens / expected - 1.0).abs() < 1e-6,
            "{file}: {solve_lumens} vs {expected}"
        );
        checked += 1;
    }
    assert_eq!(checked, 3);
}

/// Directions on a grid over the sphere (γ, C in degrees), `n` × `2n`.
fn directions(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for i in 0..=n {
        for j in 0..2 * n {
            out.push((
                180.0 * i as f64 / n as f64 + 0.37 * (i < n) as u8 as f64,
                180.0 * j as f64 / n as f64 + 0.71,
            ));
        }
    }
    out
}

/// A bilateral (C 0–180) and a quadrant (C 0–90) file expand to the same web
/// as their full-circle forms: same planes, and the same candela in every
/// direction to rounding (the values are the same text).
#[test]
fn symmetric_forms_expand_to_the_same_web_as_the_full_form() {
    let mut checked = 0;
    for (sym, full) in [
        ("bilateral.ies", "bilateral-full.ies"),
        ("quadrant.ies", "quadrant-full.ies"),
    ] {
        let (a, b) = (photometry(sym), photometry(full));
        assert_eq!(a.web.c(), b.web.c(), "{sym}");
        assert_eq!(a.web.gamma(), b.web.gamma(), "{sym}");
        for (g, c) in directions(36) {
            let (x, y) = (a.web.candela(g, c), b.web.candela(g, c));
            assert!(
                (x - y).abs() <= 1e-9 * y.max(1.0),
                "{sym} at γ {g} C {c}: {x} vs {y}"
            );
            checked += 1;
        }
        assert!((a.web.flux() - b.web.flux()).abs() < 1e-9 * b.web.flux());
    }
    assert_eq!(checked, 2 * 37 * 72);
}

/// An LDT and an IES of the same distribution give the same irradiance:
/// downlight-isym1.ldt (Isym 1, cd/klm × 2000 lm) against downlight-1986.ies
/// (the same in cd, feet, no version line), and bilateral-isym2.ldt (Isym 2,
/// CRLF, decimal commas) against bilateral.ies, over a floor in both their
/// far and near fields. The files' values agree to their 6 decimals (1e-9 of
/// their ~1000 cd), so what is left is f32: 1e-5 relative.
#[test]
fn an_ldt_and_an_ies_of_the_same_distribution_give_the_same_irradiance() {
    let mut checked = 0;
    for (ldt, ies) in [
        ("downlight-isym1.ldt", "downlight-1986.ies"),
        ("bilateral-isym2.ldt", "bilateral.ies"),
    ] {
        let (pl, pi) = (photometry(ldt), photometry(ies));
        assert!(
            (pl.opening.largest() - pi.opening.largest()).abs() < 1e-9,
            "{ldt}: {:?} vs {:?}",
            pl.opening,
            pi.opening
        );
        for h in [0.4f32, 2.0] {
            let more = ", aim: (0.2, -1, 0.1), rotation_degrees: 30";
            let a = black_floor(&at(ldt, [0.1, h, -0.2], more), 2.0, 0.5);
            let b = black_floor(&at(ies, [0.1, h, -0.2], more), 2.0, 0.5);
            for k in 0..25 {
                let x = Vec3::new(
                    -1.5 + 0.75 * (k % 5) as f32,
                    0.0,
                    -1.5 + 0.75 * (k / 5) as f32,
                );
                let (ea, eb) = (floor_irradiance(&a, x), floor_irradiance(&b, x));
                assert!(
                    (ea - eb).abs() <= 1e-5 * eb.max(1e-12),
                    "{ldt} vs {ies} at {x}, h {h}: {ea} vs {eb}"
                );
                assert!(eb > 0.0, "{ies} at {x}: lit");
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 2 * 2 * 25);
}

/// Turning a bilateral pattern 90° about its aim (straight down) turns its
/// light on the floor: E at x with the turn is E at x turned back without
/// it, to f32 rounding; and the pattern is not itself symmetric under the
/// turn (else the test would prove nothing).
#[test]
fn rotation_about_the_aim_rotates_a_bilateral_pattern() {
    let plain = black_floor(&at("bilateral.ies", [0.0, 2.0, 0.0], ""), 2.0, 0.5);
    let turned = black_floor(
        &at("bilateral.ies", [0.0, 2.0, 0.0], ", rotation_degrees: 90"),
        2.0,
        0.5,
    );
    let mut checked = 0;
    let mut asymmetry = 0.0f64;
    for k in 0..36 {
        let angle = (k as f32 * 10.0 + 3.0).to_radians();
        let x = Vec3::new(1.2 * angle.cos(), 0.0, 1.2 * angle.sin());
        // C counts counter-clockwise seen from above: a turn of +90° about +y.
        let back = glam::Quat::from_rotation_y(-90f32.to_radians()) * x;
        let (et, ep) = (floor_irradiance(&turned, x), floor_irradiance(&plain, back));
        assert!((et - ep).abs() <= 1e-5 * ep, "at {x}: {et} vs {ep}");
        asymmetry = asymmetry.max((floor_irradiance(&plain, x) / ep - 1.0).abs());
        checked += 1;
    }
    assert!(
        asymmetry > 0.1,
        "the pattern barely changes under the turn: {asymmetry}"
    );
    assert_eq!(checked, 36);
}

/// Tilt data scale the lamp at the luminaire's actual tilt: tilt-include.ies
/// (factors 1, 0.9, 0.8, 0.5 at 0°, 30°, 60°, 90°, a vertical lamp) aimed
/// down emits its 1000 lm, aimed 30° from down 900 lm, 45° 850 lm (linear
/// between the angles); tilt-file.ies reads the same data from a file
/// beside it; an aim beyond the data's 90° is refused by name.
#[test]
fn tilt_data_scale_the_lamp_at_the_luminaires_tilt() {
    let mut checked = 0;
    for file in ["tilt-include.ies", "tilt-file.ies"] {
        for (degrees, factor) in [(0.0f32, 1.0), (30.0, 0.9), (45.0, 0.85), (90.0, 0.5)] {
            let (s, c) = degrees.to_radians().sin_cos();
            let aim = format!(", aim: ({s}, {}, 0)", -c);
            let scene = black_floor(&at(file, [0.0, 1.0, 0.0], &aim), 1.0, 0.5);
            let lumens =
                LUMENS_PER_WATT as f64 * luminance(scene.point_lights[0].power().as_vec3()) as f64;
            let expected = 1000.0 * factor * (4.0 * PI * 79.577472 / 1000.0);
            assert!(
                (lumens / expected - 1.0).abs() < 1e-6,
                "{file} at {degrees}°: {lumens} lm vs {expected}"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 8);
    let desc = diffusor::scene::parse_ron(
        &format!(
            r#"(objects: [(name: "floor", material: "m", shape: Quad([(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)]))],
            materials: {{ "m": (reflectance: (0.5, 0.5, 0.5)) }},
            luminaires: [{}])"#,
            at("tilt-include.ies", [0.0, 1.0, 0.0], ", aim: (0, 1, 0.2)")
        ),
        Path::new("t.ron"),
    )
    .unwrap();
    let err = Scene::from_desc(
        desc,
        Path::new("t.ron"),
        Path::new(env!("CARGO_MANIFEST_DIR")),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("luminaires[0]")
            && err.contains("tilt-include.ies")
            && err.contains("outside the tilt data"),
        "{err}"
    );
}

/// The bundled example loads with its four downlights from downlight.ies,
/// whose web gives less than the lamps' 1500 lm (the candela include the
/// luminaire's light output ratio: nothing is rescaled), and the solver books
/// exactly the four webs' lumens (683·Y of the power, 1e-6 for f32 intensities).
#[test]
fn the_bundled_downlight_room_is_lit_by_its_luminaires() {
    let scene = crate::support::scene_file("scenes/downlight-room.ron");
    assert_eq!(scene.point_lights.len(), 4);
    assert!(scene.materials.iter().all(|m| !m.is_emitter()));
    let mut web_lumens = 0.0;
    for l in &scene.point_lights {
        let m = l.luminaire.as_ref().expect("a luminaire");
        assert_eq!(m.photometry.stated_lumens, Some(1500.0));
        let flux = m.photometry.web.flux();
        assert!(flux > 0.5 * 1500.0 && flux < 1500.0, "{flux}");
        web_lumens += flux;
    }
    let power: DVec3 = scene.point_lights.iter().map(|l| l.power()).sum();
    let lumens = LUMENS_PER_WATT as f64 * luminance(power.as_vec3()) as f64;
    assert!(
        (lumens / web_lumens - 1.0).abs() < 1e-6,
        "{lumens} vs {web_lumens}"
    );
}

/// The Monte Carlo reference sees a luminaire's near field as the solver
/// does: on a black floor 0.3 m under cosine.ies (inside 5·D = 1 m: 4 × 4
/// cells) its paths end at the first vertex, so it reads exactly what the
/// solver's direct term gives at the reference's own start point, 1e-5 (f32).
#[test]
fn the_reference_reads_a_luminaires_near_field_as_the_solver_does() {
    use diffusor::reference::Reference;
    let scene = black_floor(&at("cosine.ies", [0.0, 0.3, 0.0], ""), 1.0, 0.25);
    let (mesh, caster) = prepare(&scene);
    let reference = Reference::new(&mesh, 5);
    let mut checked = 0;
    for p in [
        Vec3::new(0.1, 0.0, 0.05),
        Vec3::new(-0.4, 0.0, 0.3),
        Vec3::ZERO,
    ] {
        let got = reference.irradiance(p, Vec3::Y, Some(0), 16, 0);
        let x = diffusor::reference::tracer::Tracer::new(&mesh, diffusor::reference::LIFT)
            .start_point(0, p, Vec3::Y)
            .expect("the floor faces up");
        let (expected, rays) = irradiance_at(&mesh.point_lights[0], &caster, x, Vec3::Y, 0);
        assert!(rays > 1, "in the near field: {rays} rays");
        let expected = expected.x as f64;
        assert!(
            (got.irradiance[0] - expected).abs() < 1e-5 * expected,
            "at {p}: {} vs {expected}",
            got.irradiance[0]
        );
        checked += 1;
    }
    assert_eq!(checked, 3);
}

/// C counts counter-clockwise seen from above (LM-63, EULUMDAT): a
/// downlight from asymmetric.ies (10, 40, 20, 30 cd at the horizon towards
/// C 0, 90, 180, 270) with no rotation sends 10 cd along +x and 40 cd along
/// −z; turned 90° its C = 0 is −z. Each direction is a web node, so what
/// is left is f32: the W·sr⁻¹ conversion (a few 6e-8) and the f32 C axes,
/// which put the direction up to ~4e-6° off its node, moving I by under
/// 2e-7 of it: 1e-6 relative.
#[test]
fn c_counts_counter_clockwise_seen_from_above() {
    let mut checked = 0;
    for (rotation, towards) in [
        (
            0.0,
            [
                (Vec3::X, 10.0),
                (Vec3::NEG_Z, 40.0),
                (Vec3::NEG_X, 20.0),
                (Vec3::Z, 30.0),
            ],
        ),
        (
            90.0,
            [
                (Vec3::NEG_Z, 10.0),
                (Vec3::NEG_X, 40.0),
                (Vec3::Z, 20.0),
                (Vec3::X, 30.0),
            ],
        ),
    ] {
        let scene = black_floor(
            &at(
                "asymmetric.ies",
                [0.0, 1.0, 0.0],
                &format!(", rotation_degrees: {rotation}"),
            ),
            1.0,
            0.5,
        );
        let light = &scene.point_lights[0];
        for (omega, cd) in towards {
            let got = light.intensity_towards(omega).x as f64 * LUMENS_PER_WATT as f64;
            assert!(
                (got - cd).abs() < 1e-6 * cd,
                "rotation {rotation}, towards {omega}: {got} cd, expected {cd}"
            );
            checked += 1;
        }
        let down = light.intensity_towards(Vec3::NEG_Y).x as f64 * LUMENS_PER_WATT as f64;
        assert!((down - 50.0).abs() < 1e-6 * 50.0, "{down}");
    }
    assert_eq!(checked, 8);
}
