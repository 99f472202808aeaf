//! Incident metering by value: one E for the view and the diffusors, m against
//! an independent reference in strong gradients, the exposure bias, the
//! scalars under coloured light, even diffusor counts, the robust statistics
//! and free-space diffusors.

use crate::support;

use diffusor::display_mapping::Mapping;
use diffusor::pipeline::{self, RenderOptions};
use diffusor::reference::Reference;
use diffusor::scene::GatherSettings;
use glam::Vec3;
use std::f32::consts::PI;

/// A closed 1 m box of glowing walls (Le = `le`, ρ = `rho`) seen from inside;
/// `metering` is the scene's metering section.
fn furnace(rho: f32, le: [f32; 3], metering: &str) -> String {
    let [r, g, b] = le;
    format!(
        r#"(
        materials: {{ "wall": (reflectance: ({rho}, {rho}, {rho}), emission: ({r}, {g}, {b})) }},
        objects: [ (name: "box", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: true), material: "wall") ],
        camera: (eye: (0.5, 0.5, 0.9), target: (0.5, 0.5, 0), fov_y_degrees: 60, width: 16, height: 16),
        mesh: (element_size: 0.125, meshing: Uniform),
        solver: (residual: 1e-6, max_shots: 100000),
        // The view the metering is checked against: the solution's own.
        shading: (view: Interpolated),
        metering: {metering},
    )"#
    )
}

const GATHER: &str = "(direct_samples: 16, indirect_samples: 64)";

/// One E: in the furnace every wall's reflected part ρE/π must display as
/// exactly ρ, the view and the diffusors reading the same E. To make the two
/// possible E's differ, the converged solution is scaled to half its value
/// (uniform, as a solution is that stopped early without its ambient term):
/// then the interpolated E is π·Le/(1 − ρ)/2 = π and the gathered one is
/// exact direct π·Le plus the indirect ρ·π read from the halved solution,
/// 1.5π. A view of one and diffusors of the other would show ρ·1.5 or ρ/1.5.
/// Tolerance 0.5 %: the converged solution's own non-uniformity in this box
/// (tests/accuracy/final_gather.rs); the gathers add no noise here, as every
/// indirect ray reads the same uniform value and every shadow ray is visible.
#[test]
fn view_and_diffusors_read_one_e_gathered_or_not() {
    let rho = 0.5;
    for (label, metering) in [
        ("interpolated", "(grid: (4, 4))".to_owned()),
        ("gathered", format!("(grid: (4, 4), gather: {GATHER})")),
    ] {
        let scene = support::scene(&furnace(rho, [1.0; 3], &metering));
        let mut solved = pipeline::solve(&scene, |_| true).unwrap();
        for e in &mut solved.solution.irradiance {
            *e *= 0.5;
        }
        solved.solution.ambient *= 0.5;
        let r = solved.render(&scene).unwrap();
        let m = r.metering.scale;
        let expected_e = if label == "gathered" { 1.5 * PI } else { PI };
        assert!(
            (r.metering.median_irradiance / expected_e - 1.0).abs() < 5e-3,
            "{label}: median E {} (expected {expected_e})",
            r.metering.median_irradiance
        );
        let mut worst = 0.0f32;
        for p in r.image.pixels.iter().filter(|p| p.max_element() > 0.0) {
            // L = Le + ρE/π: the reflected part, metered, is the albedo.
            let shown = m * (p.x - 1.0);
            worst = worst.max((shown / rho - 1.0).abs());
        }
        println!("{label}: m = {m:.5}, worst |m·(L − Le)/ρ − 1| = {worst:.2e}");
        assert!(worst < 5e-3, "{label}: {worst}");
    }
}

/// The bug the issue found: hand-placed diffusors ignored `metering.gather`.
/// In the halved furnace above a gathered diffusor reads 1.5π, an
/// interpolated one π (same 0.5 % tolerance).
#[test]
fn hand_placed_diffusors_on_surfaces_are_gathered() {
    let diffusors = "diffusors: [(position: (0.5, 0, 0.5), normal: (0, 1, 0)), (position: (0.3, 0.6, 0), normal: (0, 0, 1))]";
    for (gather, expected) in [(None, PI), (Some(GATHER), 1.5 * PI)] {
        let metering = match gather {
            Some(g) => format!("({diffusors}, gather: {g})"),
            None => format!("({diffusors})"),
        };
        let scene = support::scene(&furnace(0.5, [1.0; 3], &metering));
        let mut solved = pipeline::solve(&scene, |_| true).unwrap();
        for e in &mut solved.solution.irradiance {
            *e *= 0.5;
        }
        solved.solution.ambient *= 0.5;
        let metering = solved.meter(&scene).unwrap();
        for d in &metering.diffusors {
            println!(
                "gather {gather:?}: {:?} reads {:?}",
                d.position, d.irradiance
            );
            assert_eq!(d.gathered, gather.is_some());
            assert!((d.scalar / expected - 1.0).abs() < 5e-3, "{}", d.scalar);
        }
    }
}

/// `render --gather` (RenderOptions::view_gather) gathers the diffusors too.
#[test]
fn the_view_gather_option_gathers_the_diffusors_too() {
    let scene = support::scene(&furnace(0.5, [1.0; 3], "(grid: (3, 3))"));
    let options = RenderOptions {
        view_gather: Some(GatherSettings::with_indirect(64)),
        ..RenderOptions::default()
    };
    let r = pipeline::solve(&scene, |_| true)
        .unwrap()
        .render_with(&scene, &options)
        .unwrap();
    assert!(r.metering.diffusors.iter().all(|d| d.gathered));
}

/// Under coloured homogeneous light the three scalars give their closed forms.
/// In the converged furnace E = πLe/(1 − ρ) per channel, so m = π/f(E) is
/// (1 − ρ)/f(Le): f = Y (Rec. 709), the mean or the max. Tolerance 0.5 %, the
/// solution's uniformity as above.
#[test]
fn luminance_mean_and_max_scalars_by_value_under_coloured_light() {
    let le = [2.0f32, 0.5, 0.1];
    let rho = 0.5;
    let cases = [
        (
            "Luminance",
            0.2126 * le[0] + 0.7152 * le[1] + 0.0722 * le[2],
        ),
        ("Mean", (le[0] + le[1] + le[2]) / 3.0),
        ("Max", le[0]),
    ];
    for (name, f_le) in cases {
        let scene = support::scene(&furnace(
            rho,
            le,
            &format!("(grid: (4, 4), scalar: {name})"),
        ));
        let r = pipeline::render(&scene, |_| true).unwrap();
        let expected = (1.0 - rho) / f_le;
        println!("{name}: m = {} (expected {expected})", r.metering.scale);
        assert!(
            (r.metering.scale / expected - 1.0).abs() < 5e-3,
            "{name}: m = {} expected {expected}",
            r.metering.scale
        );
    }
}

/// A grey room lit by one small lamp low over the floor: strong gradients.
fn spot_room(metering: &str) -> String {
    format!(
        r#"(
        materials: {{
            "grey": (reflectance: (0.5, 0.5, 0.5)),
            "lamp": (reflectance: (0.0, 0.0, 0.0), emission: (60, 60, 60)),
        }},
        objects: [
            (name: "room", shape: Box(min: (0, 0, 0), max: (3, 2.5, 3), inward: true), material: "grey"),
            (name: "lamp", shape: Quad([(0.8, 0.6, 0.8), (1.0, 0.6, 0.8), (1.0, 0.6, 1.0), (0.8, 0.6, 1.0)]), material: "lamp"),
            (name: "block", shape: Box(min: (1.6, 0, 1.2), max: (2.2, 0.5, 1.8)), material: "grey"),
        ],
        camera: (eye: (1.5, 1.8, 2.9), target: (1.2, 0.3, 0.6), fov_y_degrees: 70, width: 32, height: 32),
        mesh: (element_size: 0.15, meshing: Uniform),
        solver: (residual: 1e-3),
        metering: {metering},
    )"#
    )
}

/// m = π/median(E) in strong gradients (a lamp 0.6 m over the floor pointing
/// down, its light falling off over the visible floor and walls), against the
/// Monte Carlo reference gathered at each diffusor. Each diffusor's gather is
/// allowed 4 of its and the reference's combined standard errors plus 5 % of
/// its indirect part (the bound tests/accuracy/final_gather.rs holds the gather
/// to against the same reference on the Cornell box); the median is monotone
/// in every argument, so the median of the lower bounds and that of the upper
/// bounds bound the median itself.
#[test]
fn m_matches_the_reference_median_in_strong_gradients() {
    let scene = support::scene(&spot_room(
        "(grid: (5, 5), gather: (direct_samples: 16, indirect_samples: 256))",
    ));
    let r = pipeline::render(&scene, |_| true).unwrap();
    let reference = Reference::new(&r.mesh, 99);
    let (mut lo, mut hi, mut refs) = (Vec::new(), Vec::new(), Vec::new());
    let mut spread = (f32::INFINITY, 0.0f32);
    for (i, d) in r.metering.diffusors.iter().enumerate() {
        let p = Vec3::from(d.position);
        let n = Vec3::from(d.normal);
        let piece = support::piece_at(&r.mesh, p, n, 1e-3);
        let patch = r.mesh.pieces[piece as usize].patch;
        let est = reference.irradiance(p, n, Some(patch), 16384, i as u64);
        let e_ref = diffusor::color::luminance(est.value());
        let se_ref = diffusor::color::luminance(est.error());
        let se = diffusor::color::luminance(Vec3::from(d.standard_error));
        let indirect = diffusor::color::luminance(Vec3::from(d.indirect));
        let tol = 4.0 * (se * se + se_ref * se_ref).sqrt() + 0.05 * indirect;
        lo.push(e_ref - tol);
        hi.push(e_ref + tol);
        refs.push(e_ref);
        println!(
            "diffusor {i}: gathered {:.4} ± {se:.4} (indirect {indirect:.4}), reference {e_ref:.4} ± {se_ref:.4}",
            d.scalar
        );
        spread = (spread.0.min(e_ref), spread.1.max(e_ref));
    }
    let (lo, hi) = (
        diffusor::meter::median(&mut lo),
        diffusor::meter::median(&mut hi),
    );
    let median_ref = diffusor::meter::median(&mut refs);
    let median = r.metering.median_irradiance;
    println!(
        "{} diffusors, reference E {:.3} … {:.3} W/m² (ratio {:.0}); median {median:.4}, reference {median_ref:.4} in [{lo:.4}, {hi:.4}]; m = {:.4}, π/reference median = {:.4}",
        refs.len(),
        spread.0,
        spread.1,
        spread.1 / spread.0,
        r.metering.scale,
        PI / median_ref
    );
    assert!(
        spread.1 > 10.0 * spread.0,
        "the scene must have strong gradients"
    );
    assert!(lo <= median && median <= hi, "{median} not in [{lo}, {hi}]");
    assert!((r.metering.scale - PI / median).abs() < 1e-6 * r.metering.scale);
}

/// c scales the display linearly: every pixel below the clip at c = 1 shows
/// c times as bright at c = 0.5 and 0.25 (to f32 rounding, 1e-6 relative).
#[test]
fn exposure_bias_scales_the_display_linearly() {
    let render = |c: f32| {
        let scene = support::scene(&spot_room(&format!("(exposure_bias: {c})")));
        pipeline::render(&scene, |_| true).unwrap()
    };
    let base = render(1.0);
    for c in [0.5f32, 0.25] {
        let r = render(c);
        assert_eq!(
            r.metering.scale, base.metering.scale,
            "m does not depend on c"
        );
        let mut compared = 0;
        for (p, q) in base.image.pixels.iter().zip(&r.image.pixels) {
            let one = base.mapping.display(*p);
            if one.max_element() >= 1.0 {
                continue;
            }
            let shown = r.mapping.display(*q);
            assert!((shown - c * one).abs().max_element() <= 1e-6 * one.max_element().max(1e-3));
            compared += 1;
        }
        assert!(compared > 100, "{compared} unclipped pixels");
    }
}

/// An even count through the pipeline: four hand-placed diffusors at
/// different distances from the lamp; the median is the mean of the middle
/// two, and m = π over it.
#[test]
fn an_even_diffusor_count_takes_the_mean_of_the_middle_two() {
    let diffusors = "diffusors: [
        (position: (0.9, 0, 0.9), normal: (0, 1, 0)),
        (position: (1.5, 0, 0.9), normal: (0, 1, 0)),
        (position: (2.5, 0, 2.5), normal: (0, 1, 0)),
        (position: (0, 1.0, 1.5), normal: (1, 0, 0)),
    ]";
    let r = pipeline::render(
        &support::scene(&spot_room(&format!("({diffusors})"))),
        |_| true,
    )
    .unwrap();
    let mut e: Vec<f32> = r.metering.diffusors.iter().map(|d| d.scalar).collect();
    assert_eq!(e.len(), 4);
    e.sort_by(f32::total_cmp);
    println!(
        "sorted diffusor E {e:?}, median {}",
        r.metering.median_irradiance
    );
    assert!(e[0] < e[1] && e[1] < e[2] && e[2] < e[3], "distinct values");
    assert_eq!(r.metering.median_irradiance, 0.5 * (e[1] + e[2]));
    assert_eq!(r.metering.scale, PI / r.metering.median_irradiance);
}

/// A spot-lit subject on a dark stage: a black room (ρ = 0.02), a grey block
/// with a small lamp 0.1 m over the back of its top, facing down, seen from
/// above and in front (so the lamp hides only the back of the top). A lit
/// floor point at distance r from the lamp (height 0.7) receives about
/// 0.7²/r⁴ of what the top receives at 0.1 (1/0.1²), under 1 % beyond
/// r = 0.84 m, and the block shadows the floor out to 0.54 m from its edge:
/// most grid diffusors read almost nothing. The median meters the dark and a
/// warning says so; metering the block's object, or its image region, meters
/// the subject instead.
fn stage(metering: &str) -> String {
    format!(
        r#"(
        materials: {{
            "black": (reflectance: (0.02, 0.02, 0.02)),
            "grey": (reflectance: (0.5, 0.5, 0.5)),
            "lamp": (reflectance: (0.0, 0.0, 0.0), emission: (50, 50, 50)),
        }},
        objects: [
            (name: "stage", shape: Box(min: (-3, 0, -3), max: (3, 3, 3), inward: true), material: "black"),
            (name: "lamp", shape: Quad([(-0.1, 0.7, -0.3), (0.1, 0.7, -0.3), (0.1, 0.7, -0.1), (-0.1, 0.7, -0.1)]), material: "lamp"),
            (name: "subject", shape: Box(min: (-0.3, 0, -0.3), max: (0.3, 0.6, 0.3)), material: "grey"),
        ],
        camera: (eye: (0, 2.6, 1.4), target: (0, 0.6, 0), fov_y_degrees: 60, width: 32, height: 32),
        mesh: (element_size: 0.25, meshing: Uniform),
        solver: (residual: 1e-3),
        metering: {metering},
    )"#
    )
}

#[test]
fn a_spot_lit_subject_warns_and_subject_or_spot_metering_meters_it() {
    let whole = pipeline::render(&support::scene(&stage("(grid: (20, 20))")), |_| true).unwrap();
    println!(
        "whole frame: {} diffusors, {} dark, {} missed, median {:.4}, warnings {:?}",
        whole.metering.diffusors.len(),
        whole.metering.dark,
        whole.metering.missed,
        whole.metering.median_irradiance,
        whole.metering.warnings
    );
    assert!(2 * whole.metering.dark > whole.metering.diffusors.len());
    assert_eq!(whole.metering.warnings.len(), 1);
    assert!(
        whole
            .report(&support::scene(&stage("()")))
            .notes
            .iter()
            .any(|n| n.contains("read under 1 %"))
    );

    // Subject metering: the grid diffusors that land on the block.
    let subject = pipeline::render(
        &support::scene(&stage(r#"(grid: (20, 20), objects: ["subject"])"#)),
        |_| true,
    )
    .unwrap();
    // Spot metering: the middle of the block's top, at the image's centre;
    // seen from 2.4 m its 0.6 m span covers about a fifth of the frame.
    let spot = pipeline::render(
        &support::scene(&stage("(region: (0.46, 0.46, 0.54, 0.54))")),
        |_| true,
    )
    .unwrap();
    for (label, r) in [("objects", &subject), ("region", &spot)] {
        println!(
            "{label}: {} diffusors ({} excluded), median {:.4}, warnings {:?}",
            r.metering.diffusors.len(),
            r.metering.excluded,
            r.metering.median_irradiance,
            r.metering.warnings
        );
        assert!(r.metering.warnings.is_empty(), "{label}");
        // The lit subject is brighter than the stage by far more than 10×.
        assert!(r.metering.median_irradiance > 10.0 * whole.metering.median_irradiance);
    }
    assert!(subject.metering.excluded > 0);
    // Every subject diffusor lies on the block.
    for d in &subject.metering.diffusors {
        let p = Vec3::from(d.position);
        assert!(
            p.x.abs() <= 0.3 + 1e-3 && p.z.abs() <= 0.3 + 1e-3 && p.y <= 0.6 + 1e-3,
            "{p}"
        );
    }
    // An unknown object is a clear error naming it.
    let err = pipeline::render(&support::scene(&stage(r#"(objects: ["sujbect"])"#)), |_| {
        true
    })
    .err()
    .unwrap()
    .to_string();
    assert!(
        err.contains("'sujbect'") && err.contains("subject"),
        "{err}"
    );
}

/// The statistics by value through the pipeline, and the bootstrap interval
/// brackets the statistic.
#[test]
fn trimmed_mean_and_percentile_by_value_with_their_interval() {
    let base = pipeline::render(&support::scene(&spot_room("(grid: (6, 6))")), |_| true).unwrap();
    let mut e: Vec<f32> = base.metering.diffusors.iter().map(|d| d.scalar).collect();
    e.sort_by(f32::total_cmp);
    let n = e.len();
    for (text, expected) in [
        ("Median", diffusor::meter::median(&mut e.clone())),
        ("Percentile(50)", diffusor::meter::median(&mut e.clone())),
        ("Percentile(100)", e[n - 1]),
        ("Percentile(0)", e[0]),
        ("TrimmedMean(0)", e.iter().sum::<f32>() / n as f32),
        ("TrimmedMean(0.1)", {
            let d = n / 10;
            e[d..n - d].iter().map(|&v| v as f64).sum::<f64>() as f32 / (n - 2 * d) as f32
        }),
    ] {
        let r = pipeline::render(
            &support::scene(&spot_room(&format!("(grid: (6, 6), statistic: {text})"))),
            |_| true,
        )
        .unwrap();
        let m = &r.metering;
        let [lo, hi] = m.statistic_interval;
        println!(
            "{text}: {} (expected {expected}), 95 % [{lo}, {hi}]",
            m.statistic_irradiance
        );
        assert!(
            (m.statistic_irradiance / expected - 1.0).abs() < 1e-5,
            "{text}"
        );
        assert_eq!(m.scale, PI / m.statistic_irradiance);
        assert!(lo <= m.statistic_irradiance + 1e-6 && m.statistic_irradiance <= hi + 1e-6);
    }
}

/// A small black room with one small lamp straight above a free-space
/// diffusor at distance 2: flat facing it, a dome about it, a sphere. For a
/// small source the kernels are cos θ, (1 + cos θ)/4 and ¼ at θ ≈ 0, so the
/// three read E_flat : E_dome : E_sphere = 1 : ½ : ¼. Tolerances: the lamp
/// subtends 0.05 rad, which moves each kernel by under 1e-3 over it; the
/// 64-normal set's kernel error (meter::ORIENTATION_KERNEL_ERROR, 2 % of
/// the peak); and 4 standard errors of the gathers.
#[test]
fn free_space_diffusors_flat_dome_and_sphere_under_a_small_lamp() {
    let text = |facing: &str| {
        format!(
            r#"(
            materials: {{
                "black": (reflectance: (0, 0, 0)),
                "lamp": (reflectance: (0, 0, 0), emission: (100, 100, 100)),
            }},
            objects: [
                (name: "room", shape: Box(min: (-3, -3, -3), max: (3, 3, 3), inward: true), material: "black"),
                (name: "lamp", shape: Quad([(-0.05, 2, -0.05), (0.05, 2, -0.05), (0.05, 2, 0.05), (-0.05, 2, 0.05)]), material: "lamp"),
            ],
            camera: (eye: (0, 1.5, 1.5), target: (0, 0, 0), fov_y_degrees: 50, width: 16, height: 16),
            mesh: (element_size: 0.5, meshing: Uniform),
            metering: (diffusors: [(position: (0, 0, 0), facing: {facing})]),
        )"#
        )
    };
    let read = |facing: &str| {
        let r = pipeline::render(&support::scene(&text(facing)), |_| true).unwrap();
        let d = r.metering.diffusors[0];
        assert!(d.gathered);
        (d.scalar, Vec3::from(d.standard_error).y)
    };
    let (flat, se_flat) = read("Direction((0, 1, 0))");
    // π·Le·F with F ≈ A/(π r²) for the small lamp: 100·0.01/4 = 0.25 W/m².
    assert!(
        (flat / 0.25 - 1.0).abs() < 2e-3 + 4.0 * se_flat / flat,
        "{flat}"
    );
    // Facing away from the only lamp it reads nothing, and m is refused.
    let err = pipeline::render(&support::scene(&text("Direction((0, -1, 0))")), |_| true)
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("median diffusor irradiance is 0"), "{err}");
    // Facing the camera at (0, 1.5, 1.5), the lamp is 45° off its normal.
    let (camera, se_camera) = read("Camera");
    let expected = flat * std::f32::consts::FRAC_1_SQRT_2;
    println!("flat {flat}, facing the camera {camera} (expected {expected})");
    assert!((camera / expected - 1.0).abs() < 2e-3 + 4.0 * (se_camera + se_flat) / camera);
    // The kernel error bound is a fraction of each kernel's peak: ½ for the
    // dome, ¼ for the sphere, in units where the flat diffusor's is 1.
    let tol = diffusor::meter::ORIENTATION_KERNEL_ERROR;
    let (dome, se_dome) = read("Dome((0, 1, 0))");
    println!("dome {dome} ± {se_dome}: {:.4} of flat", dome / flat);
    assert!((dome / flat - 0.5).abs() < 0.5 * tol + 1e-3 + 4.0 * se_dome / flat);
    // Towards the camera the dome's axis is 45° off the lamp: (1 + cos 45°)/4
    // of the flat diffusor facing the lamp.
    let (dome_camera, se_dc) = read("DomeToCamera");
    let want = (1.0 + std::f32::consts::FRAC_1_SQRT_2) / 4.0;
    println!(
        "dome to camera {:.4} of flat (expected {want:.4})",
        dome_camera / flat
    );
    assert!((dome_camera / flat - want).abs() < 0.5 * tol + 1e-3 + 4.0 * se_dc / flat);
    let (sphere, se_sphere) = read("Sphere");
    println!(
        "sphere {sphere} ± {se_sphere}: {:.4} of flat",
        sphere / flat
    );
    assert!((sphere / flat - 0.25).abs() < 0.25 * tol + 1e-3 + 4.0 * se_sphere / flat);
}

/// Under homogeneous light every free-space diffusor, whatever its facing,
/// reads what a surface diffusor reads: in the converged furnace
/// πLe/(1 − ρ) (0.5 % as above, plus 4 standard errors).
#[test]
fn free_space_diffusors_read_homogeneous_light_like_a_surface() {
    let facings = [
        "Camera",
        "Direction((1, 2, 3))",
        "DomeToCamera",
        "Dome((0, -1, 0))",
        "Sphere",
    ];
    let list: Vec<String> = facings
        .iter()
        .map(|f| format!("(position: (0.4, 0.5, 0.6), facing: {f})"))
        .collect();
    let metering = format!("(diffusors: [{}])", list.join(", "));
    let r = pipeline::render(&support::scene(&furnace(0.5, [1.0; 3], &metering)), |_| {
        true
    })
    .unwrap();
    let expected = PI / (1.0 - 0.5);
    for (f, d) in facings.iter().zip(&r.metering.diffusors) {
        let se = Vec3::from(d.standard_error).y;
        println!("{f}: {} ± {se} (expected {expected})", d.scalar);
        assert!(
            (d.scalar / expected - 1.0).abs() < 5e-3 + 4.0 * se / expected,
            "{f}"
        );
    }
}

/// The mapping's clip modes reach the image through the scene's setting.
#[test]
fn the_clip_setting_reaches_the_mapping() {
    for (text, clip) in [
        ("Hard", diffusor::scene::Clip::Hard),
        ("Hue", diffusor::scene::Clip::Hue),
        ("Soft", diffusor::scene::Clip::Soft),
    ] {
        let r = pipeline::render(
            &support::scene(&spot_room(&format!("(clip: {text})"))),
            |_| true,
        )
        .unwrap();
        assert_eq!(
            r.mapping,
            Mapping::Linear {
                scale: r.metering.scale,
                clip
            }
        );
    }
}
