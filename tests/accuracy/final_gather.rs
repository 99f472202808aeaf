//! Final gather against closed-form and identity values.

use crate::support;

use crate::support::{piece_at, prepare, scene};
use diffusor::final_gather::FinalGather;
use diffusor::meter::irradiance_at;
use diffusor::scene::GatherSettings;
use diffusor::solve::{ProgressiveSolver, Solution};
use glam::Vec3;
use std::f32::consts::PI;

const SETTINGS: GatherSettings = GatherSettings {
    direct_samples: 16,
    indirect_samples: 256,
};

fn furnace_text(rho: f32, max_shots: usize) -> String {
    format!(
        r#"(
        materials: {{ "wall": (reflectance: ({rho}, {rho}, {rho}), emission: (1, 1, 1)) }},
        objects: [ (name: "box", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: true), material: "wall") ],
        mesh: (element_size: 0.125, meshing: Uniform),
        solver: (residual: 1e-6, max_shots: {max_shots}),
    )"#
    )
}

/// Points on the furnace's floor (normal +y): middle, near an edge, in a corner.
const FLOOR_POINTS: [Vec3; 4] = [
    Vec3::new(0.5, 0.0, 0.5),
    Vec3::new(0.31, 0.0, 0.77),
    Vec3::new(0.99, 0.0, 0.5),
    Vec3::new(0.005, 0.0, 0.995),
];

fn gather_floor(solution: &Solution, text: &str) -> Vec<(Vec3, Vec3)> {
    let scene = scene(text);
    let (mesh, caster) = prepare(&scene);
    let g = FinalGather::new(&mesh, &caster, solution, SETTINGS, 7);
    FLOOR_POINTS
        .iter()
        .enumerate()
        .map(|(k, &p)| {
            let piece = piece_at(&mesh, p, Vec3::Y, 1e-5);
            let r = g.gather(p, Vec3::Y, mesh.pieces[piece as usize].patch, k as u64);
            (r.irradiance, r.standard_error)
        })
        .collect()
}

fn solved(text: &str) -> Solution {
    let scene = scene(text);
    let (mesh, caster) = prepare(&scene);
    ProgressiveSolver::new(&mesh, &caster, &scene.solver)
        .unwrap()
        .run(|_| true)
}

/// In the furnace E = πLe/(1 − ρ) everywhere, corners included. Direct: the five
/// other walls' exact form factors sum to 1, so πLe exactly; indirect: ρ·E of
/// the converged solution. Tolerance: the solution's own 0.5 % plus 4 standard
/// errors of the indirect rays.
#[test]
fn gather_reproduces_the_furnace() {
    let text = furnace_text(0.5, 100_000);
    let solution = solved(&text);
    let expected = PI / (1.0 - 0.5);
    for (e, se) in gather_floor(&solution, &text) {
        println!("furnace gather {e} ± {se} (expected {expected})");
        for c in 0..3 {
            assert!(
                (e[c] - expected).abs() < 0.005 * expected + 4.0 * se[c],
                "{e} ± {se}"
            );
        }
    }
}

/// A gather on an unconverged solution reads its ambient term; without it the
/// unshot power would simply be missing.
#[test]
fn gather_reads_the_ambient_of_an_unconverged_solution() {
    let text = furnace_text(0.5, 3);
    let mut solution = solved(&text);
    assert_eq!(solution.stats.shots, 3);
    let expected = PI / (1.0 - 0.5);
    let with = gather_floor(&solution, &text);
    solution.ambient = Vec3::ZERO;
    let without = gather_floor(&solution, &text);
    for ((a, _), (b, _)) in with.iter().zip(&without) {
        println!("after 3 shots: with ambient {a}, without {b}, expected {expected}");
        assert!((a.x - expected).abs() < 0.05 * expected);
        assert!(b.x < 0.9 * expected);
    }
}

/// An emitter above a black floor: the gather is exactly the direct irradiance
/// π·Le·F of the closed form (corner formula), nothing more; and on the emitter
/// itself it is the emitter's irradiance, never its emission.
#[test]
fn gather_counts_emission_once() {
    let text = r#"(
        materials: {
            "lamp": (reflectance: (0.5, 0.5, 0.5), emission: (2, 2, 2)),
            "black": (reflectance: (0, 0, 0)),
            "grey": (reflectance: (0.5, 0.5, 0.5)),
        },
        objects: [
            (name: "lamp", shape: Quad([(0,1,0), (1,1,0), (1,1,1), (0,1,1)]), material: "lamp"),
            (name: "floor", shape: Quad([(-3,0,-3), (-3,0,4), (4,0,4), (4,0,-3)]), material: "black"),
            (name: "grey card", shape: Quad([(0.6,0.5,0.6), (0.6,0.5,1), (1,0.5,1), (1,0.5,0.6)]), material: "grey"),
        ],
        mesh: (element_size: 0.1, meshing: Uniform),
        solver: (residual: 1e-6),
    )"#;
    let scene = scene(text);
    let (mesh, caster) = prepare(&scene);
    let solution = ProgressiveSolver::new(&mesh, &caster, &scene.solver)
        .unwrap()
        .run(|_| true);
    let g = FinalGather::new(&mesh, &caster, &solution, SETTINGS, 3);
    // Under the lamp's corner at height 1: F = 0.138532 (docs/radiosity-notes.md).
    let p = Vec3::new(0.0, 0.0, 0.0);
    let floor = piece_at(&mesh, p, Vec3::Y, 1e-5);
    let r = g.gather(p, Vec3::Y, mesh.pieces[floor as usize].patch, 0);
    let expected = PI * 2.0 * 0.138532;
    println!(
        "under the corner: direct {} indirect {} (expected direct {expected})",
        r.direct, r.indirect
    );
    // Unoccluded, the direct term is Lambert's exact value; it is evaluated at the
    // receiver point moved 1e-4 of the way (70 µm) to the floor's centre, which
    // changes F by about 1e-4 relative: 5e-4 is the bound.
    assert!((r.direct.x - expected).abs() < 5e-4 * expected + 3.0 * r.standard_error.x);
    // The black floor reflects nothing; the grey card (which does not block this
    // point's view of the lamp) reflects a little onto it.
    assert!(r.indirect.x < 0.05 * expected);

    // On the lamp (facing down, at its centre): it sees the lit grey card below.
    let q = Vec3::new(0.5, 1.0, 0.5);
    let lamp = piece_at(&mesh, q, Vec3::NEG_Y, 1e-5);
    let on = g.gather(q, Vec3::NEG_Y, mesh.pieces[lamp as usize].patch, 1);
    let interpolated = irradiance_at(&mesh, &solution, lamp, q);
    println!(
        "on the lamp: gathered {} ± {}, solution {interpolated}",
        on.irradiance, on.standard_error
    );
    assert_eq!(on.direct, Vec3::ZERO, "a lamp does not light itself");
    // Counting the lamp's own emission would add πLe = 6.28 W/m².
    assert!(on.irradiance.x < 0.1 * PI * 2.0, "irradiance, not emission");
    assert!(
        (on.irradiance.x - interpolated.x).abs()
            < 0.05 * interpolated.x + 4.0 * on.standard_error.x
    );
}

/// CIE 171:2006 TC 5.8: a closed 4 m cube whose surfaces (the emitter too) all
/// reflect ρ = 0.5, lit by Φ = 10 000 W: mean irradiance Φ/(96 m² (1 − ρ)) =
/// 208.33 W/m². The gather at every vertex, weighted by the vertices' areas.
/// Tolerance 1 %: the identity is exact, the 0.25 m vertex grid's quadrature of
/// the direct field near the emitter is what remains (the solver's own mean is
/// checked to 0.5 % in tests/accuracy/analytic.rs).
#[test]
fn gather_reproduces_the_cie_room_mean() {
    let rho = 0.5f32;
    let le = 10_000.0 / (PI * 0.25);
    let text = format!(
        r#"(
        materials: {{
            "surface": (reflectance: ({rho}, {rho}, {rho})),
            "emitter": (reflectance: ({rho}, {rho}, {rho}), emission: ({le}, {le}, {le})),
        }},
        objects: [
            (name: "floor", shape: Quad([(0,0,0), (0,0,4), (4,0,4), (4,0,0)]), material: "surface"),
            (name: "wall -x", shape: Quad([(0,0,0), (0,4,0), (0,4,4), (0,0,4)]), material: "surface"),
            (name: "wall +x", shape: Quad([(4,0,0), (4,0,4), (4,4,4), (4,4,0)]), material: "surface"),
            (name: "wall -z", shape: Quad([(0,0,0), (4,0,0), (4,4,0), (0,4,0)]), material: "surface"),
            (name: "wall +z", shape: Quad([(0,0,4), (0,4,4), (4,4,4), (4,0,4)]), material: "surface"),
            (name: "ceiling a", shape: Quad([(0,4,0), (4,4,0), (4,4,1.75), (0,4,1.75)]), material: "surface"),
            (name: "ceiling b", shape: Quad([(0,4,2.25), (4,4,2.25), (4,4,4), (0,4,4)]), material: "surface"),
            (name: "ceiling c", shape: Quad([(0,4,1.75), (1.75,4,1.75), (1.75,4,2.25), (0,4,2.25)]), material: "surface"),
            (name: "ceiling d", shape: Quad([(2.25,4,1.75), (4,4,1.75), (4,4,2.25), (2.25,4,2.25)]), material: "surface"),
            (name: "emitter", shape: Quad([(1.75,4,1.75), (2.25,4,1.75), (2.25,4,2.25), (1.75,4,2.25)]), material: "emitter"),
        ],
        mesh: (element_size: 0.25, meshing: Uniform),
        solver: (residual: 1e-5),
    )"#
    );
    let scene = scene(&text);
    let (mesh, caster) = prepare(&scene);
    let area: f32 = mesh.patches.iter().map(|p| p.area).sum();
    assert!((area - 96.0).abs() < 1e-3);
    let solution = ProgressiveSolver::new(&mesh, &caster, &scene.solver)
        .unwrap()
        .run(|_| true);
    let g = FinalGather::new(&mesh, &caster, &solution, SETTINGS, 11);
    use rayon::prelude::*;
    let (sum, weight): (f64, f64) = mesh
        .vertices
        .par_iter()
        .enumerate()
        .map(|(v, vertex)| {
            let piece = &mesh.pieces[vertex.piece as usize];
            let e = g
                .gather(vertex.position, piece.normal, piece.patch, v as u64)
                .irradiance;
            (
                e.x as f64 * vertex.area_weight as f64,
                vertex.area_weight as f64,
            )
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    let mean = sum / weight;
    let expected = 10_000.0 / (96.0 * (1.0 - rho as f64));
    println!(
        "CIE room ρ = {rho}: gathered mean {mean:.2} vs {expected:.2} ({:+.3} %)",
        100.0 * (mean - expected) / expected
    );
    assert!((mean - expected).abs() < 0.01 * expected);
}

/// In the Cornell box's penumbrae the gather agrees with the independent Monte
/// Carlo reference within their combined standard errors plus an allowance for
/// the indirect light it reads from a coarse 50 mm solution (5 % of the indirect
/// part: the 50 mm solution's own error, docs/final-gather.md); the interpolated
/// solution, whose 50 mm elements straddle the 20–40 mm penumbrae, errs more.
#[test]
fn gather_agrees_with_the_reference_in_penumbrae() {
    use diffusor::color::luminance;
    use diffusor::lambert::point_to_polygon;
    use diffusor::reference::Reference;
    let mut scene = support::cornell_at_solver_defaults();
    scene.element_size = 0.05;
    let (mesh, caster) = prepare(&scene);
    let solution = ProgressiveSolver::new(&mesh, &caster, &scene.solver)
        .unwrap()
        .run(|_| true);
    let g = FinalGather::new(
        &mesh,
        &caster,
        &solution,
        GatherSettings {
            direct_samples: 64,
            indirect_samples: 1024,
        },
        5,
    );
    let reference = Reference::new(&mesh, 9);
    let light = mesh
        .pieces
        .iter()
        .find(|p| mesh.patches[p.patch as usize].emission.x > 0.0)
        .unwrap();
    // Floor points along the short block's shadow edges (mm), kept where the
    // light is between 15 % and 85 % visible: penumbra.
    let candidates = (0..20).flat_map(|k| {
        let t = k as f32 / 20.0;
        [
            Vec3::new(180.0, 0.0, 2.0 + 40.0 * t),
            Vec3::new(70.0 * t, 0.0, 85.0),
        ]
    });
    let (mut gather_err, mut interp_err, mut count) = (0.0f32, 0.0f32, 0);
    for (k, p) in candidates.map(|p| p * 0.001).enumerate() {
        let piece = piece_at(&mesh, p, Vec3::Y, 1e-5);
        let patch = mesh.pieces[piece as usize].patch;
        let r = g.gather(p, Vec3::Y, patch, k as u64);
        let open = std::f32::consts::PI
            * luminance(mesh.patches[light.patch as usize].emission)
            * point_to_polygon(p, Vec3::Y, &light.corners);
        let visible = luminance(r.direct) / open;
        if !(0.15..0.85).contains(&visible) {
            continue;
        }
        let want = reference.irradiance(p, Vec3::Y, Some(patch), 16384, k as u64);
        let (gv, rv) = (luminance(r.irradiance), luminance(want.value()));
        let allowed = 4.0
            * (luminance(r.standard_error).powi(2) + luminance(want.error()).powi(2)).sqrt()
            + 0.05 * luminance(r.indirect);
        let interpolated = luminance(irradiance_at(&mesh, &solution, piece, p));
        println!(
            "{p}: visible {visible:.2}, gather {gv:.4}, reference {rv:.4} ± {:.4}, interpolated {interpolated:.4}",
            luminance(want.error())
        );
        assert!(
            (gv - rv).abs() < allowed,
            "gather {gv} vs reference {rv} (allowed {allowed})"
        );
        gather_err += (gv - rv).abs() / rv;
        interp_err += (interpolated - rv).abs() / rv;
        count += 1;
    }
    println!(
        "{count} penumbra points: mean |error| gather {:.2} %, interpolated {:.2} %",
        100.0 * gather_err / count as f32,
        100.0 * interp_err / count as f32
    );
    assert!(count >= 6, "found {count} penumbra points");
    assert!(gather_err < interp_err);
}
