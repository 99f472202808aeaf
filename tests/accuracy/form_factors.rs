//! The solver's own form-factor estimator against closed-form patch-to-patch
//! form factors (docs/radiosity-notes.md).
//!
//! Set-up: the source j emits Le = 1/π (radiosity B = 1 W·m⁻²), the receiver i is
//! black, and exactly one shot is taken. Then each receiver vertex's irradiance
//! is F(dA_v → j), and F_i→j = (1/A_i)·∫_i F(dA → j) dA = Σ_v w_v E_v / A_i. For
//! equal areas F_i→j = F_j→i, the tabulated value.
//!
//! Tolerance: 1 %, as the issue asks. What remains is the receiver's quadrature
//! error (linear interpolation between vertices of a smooth point factor, O(h²)
//! with h = 1/16 of the side: about 0.1 %) plus the visibility sampling, which is
//! exact here (nothing occludes).

use crate::support::{patch_mean, prepare, scene};
use diffusor::solve::ProgressiveSolver;

fn patch_to_patch(source: &str, receiver: &str) -> f32 {
    patch_to_patch_with(source, receiver, "Exact")
}

/// F(receiver → source) with the given far-field rule (`Exact` or `Disk`).
fn patch_to_patch_with(source: &str, receiver: &str, rule: &str) -> f32 {
    let text = format!(
        r#"(
        materials: {{
            "source": (reflectance: (0, 0, 0), emission: (0.3183098862, 0.3183098862, 0.3183098862)),
            "black": (reflectance: (0, 0, 0)),
        }},
        objects: [
            (name: "source", shape: Quad([{source}]), material: "source"),
            (name: "receiver", shape: Quad([{receiver}]), material: "black"),
        ],
        mesh: (element_size: 0.0625, meshing: Uniform),
        solver: (max_shots: 1, far_field: {rule}),
    )"#
    );
    let scene = scene(&text);
    let (mesh, caster) = prepare(&scene);
    let solution = ProgressiveSolver::new(&mesh, &caster, &scene.solver)
        .unwrap()
        .run(|_| true);
    assert_eq!(solution.stats.shots, 1);
    patch_mean(&mesh, &solution.irradiance, &[1]).x
}

fn check(name: &str, got: f32, expected: f32) {
    let rel = (got - expected).abs() / expected;
    println!(
        "{name}: {got:.6} vs {expected:.6} ({:+.3} %)",
        100.0 * (got - expected) / expected
    );
    assert!(rel < 0.01, "{name}: {got} vs {expected}");
}

#[test]
fn parallel_unit_squares_at_distance_one() {
    // Source at z = 1 facing down, receiver at z = 0 facing up.
    let f = patch_to_patch(
        "(0,0,1), (0,1,1), (1,1,1), (1,0,1)",
        "(0,0,0), (1,0,0), (1,1,0), (0,1,0)",
    );
    check("1×1 at 1", f, 0.199825);
}

#[test]
fn parallel_unit_squares_at_distance_one_half() {
    let f = patch_to_patch(
        "(0,0,0.5), (0,1,0.5), (1,1,0.5), (1,0,0.5)",
        "(0,0,0), (1,0,0), (1,1,0), (0,1,0)",
    );
    check("1×1 at 0.5", f, 0.415253);
}

#[test]
fn perpendicular_unit_squares_sharing_an_edge() {
    // The kernel is singular along the shared edge (x axis): the near-field rule
    // is what keeps this within 1 %.
    let f = patch_to_patch(
        "(0,0,0), (0,0,1), (1,0,1), (1,0,0)",
        "(0,0,0), (1,0,0), (1,1,0), (0,1,0)",
    );
    check("perpendicular, shared edge", f, 0.200044);
}

#[test]
fn disk_rule_is_also_within_one_percent_at_distance_one() {
    let f = patch_to_patch_with(
        "(0,0,1), (0,1,1), (1,1,1), (1,0,1)",
        "(0,0,0), (1,0,0), (1,1,0), (0,1,0)",
        "Disk",
    );
    check("1×1 at 1, disk rule", f, 0.199825);
}
