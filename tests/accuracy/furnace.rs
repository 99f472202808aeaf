//! Closed-box identities: the furnace value, energy bookkeeping and metering
//! exactness under homogeneous light.

use crate::support;

use crate::support::{prepare, scene};
use diffusor::{pipeline, solve::ProgressiveSolver};
use glam::Vec3;
use std::f32::consts::PI;

/// A closed unit box whose six inward faces all emit `le` and reflect `rho`.
fn furnace(rho: f32, le: f32, extra: &str) -> String {
    format!(
        r#"(
        materials: {{
            "wall": (reflectance: ({rho}, {rho}, {rho}), emission: ({le}, {le}, {le})),
            "dark": (reflectance: (0.2, 0.2, 0.2)),
            "light": (reflectance: (0.8, 0.8, 0.8)),
        }},
        objects: [
            (name: "box", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: true), material: "wall"),
            {extra}
        ],
        camera: (eye: (0.5, 0.5, 0.05), target: (0.5, 0.5, 1.0), fov_y_degrees: 60, width: 64, height: 64),
        mesh: (element_size: 0.125, meshing: Uniform),
        solver: (residual: 1e-6, max_shots: 100000),
    )"#
    )
}

/// Every vertex's radiosity B = πLe + ρ(E + ambient) equals πLe/(1 − ρ).
///
/// Tolerance 0.5 % (the issue's). The estimator's geometry is exact here
/// (Lambert's formula per source cell, nothing occludes), the residual 1e-6
/// contributes < 1e-5, so what is left is the receiver-side quadrature of the
/// bookkeeping, which the assertion bounds.
fn furnace_holds(rho: f32) {
    let scene = scene(&furnace(rho, 1.0, ""));
    let (mesh, caster) = prepare(&scene);
    let solution = ProgressiveSolver::new(&mesh, &caster, &scene.solver)
        .unwrap()
        .run(|_| true);
    let expected = PI / (1.0 - rho);
    let mut worst = 0.0f32;
    for v in 0..mesh.vertices.len() {
        let b = PI * solution.radiance(&mesh, v);
        for c in b.to_array() {
            worst = worst.max((c - expected).abs() / expected);
        }
    }
    println!(
        "ρ = {rho}: {} shots, worst vertex radiosity error {:.4} %",
        solution.stats.shots,
        100.0 * worst
    );
    assert!(worst < 0.005, "ρ = {rho}: worst relative error {worst}");
}

#[test]
fn furnace_at_half_reflectance() {
    furnace_holds(0.5);
}

#[test]
fn furnace_at_ninety_percent_reflectance() {
    furnace_holds(0.9);
}

/// **Bookkeeping**: emitted = absorbed + unshot + lost, per channel, to 1e-6
/// relative, at every stage of an unconverged solve. True by construction
/// (lost is what a shot sent and no receiver took, so the identity only fails
/// when a term is dropped or double-booked). The physics it stands for is the
/// second check, that a closed box loses almost nothing (Σ_j F_ij = 1), and
/// `furnace_holds`, every vertex at π Le/(1 − ρ).
#[test]
fn energy_books_balance_and_a_closed_box_loses_almost_nothing() {
    for shots in [1, 5, 40] {
        let text =
            furnace(0.7, 1.0, "").replace("max_shots: 100000", &format!("max_shots: {shots}"));
        let scene = scene(&text);
        let (mesh, caster) = prepare(&scene);
        let s = ProgressiveSolver::new(&mesh, &caster, &scene.solver)
            .unwrap()
            .run(|_| true)
            .stats;
        assert_eq!(s.shots, shots);
        for c in 0..3 {
            let emitted = s.emitted_power[c];
            let sum = s.absorbed_power[c] + s.unshot_power[c] + s.lost_power[c];
            let rel = (emitted - sum).abs() / emitted;
            assert!(
                rel < 1e-6,
                "after {shots} shots, channel {c}: {emitted} vs {sum}"
            );
            // Physics: Σ_j F_ij = 1 in a closed box, so the estimator's
            // quadrature error is all that may be "lost". 1e-3 of the emitted
            // power is the bound asserted (the CIE room's measured O(h²) closure,
            // 0.054·h² per shot at h = 0.1 m, is 5e-4).
            let lost = s.lost_power[c] / emitted;
            println!("after {shots} shots: lost fraction {lost:+.2e}");
            assert!(lost.abs() < 1e-3, "after {shots} shots: lost {lost}");
        }
    }
}

/// Under homogeneous light, incident metering shows a Lambertian surface at its
/// albedo: plates of albedo 0.2 and 0.8 in a furnace box display at 0.2 and 0.8.
///
/// Tolerance 1 % (the issue's). The plates are small (1 % of the box's surface)
/// so the light inside stays homogeneous to well under that.
#[test]
fn incident_metering_shows_albedo() {
    let plates = r#"
        (name: "dark plate", shape: Quad([(0.25, 0.45, 0.6), (0.25, 0.55, 0.6), (0.35, 0.55, 0.6), (0.35, 0.45, 0.6)]), material: "dark"),
        (name: "light plate", shape: Quad([(0.65, 0.45, 0.6), (0.65, 0.55, 0.6), (0.75, 0.55, 0.6), (0.75, 0.45, 0.6)]), material: "light"),
    "#;
    let scene =
        scene(&furnace(0.5, 1.0, plates).replace("element_size: 0.125", "element_size: 0.05"));
    let r = pipeline::render(&scene, |_| true).unwrap();
    for (patch, albedo) in [(6u32, 0.2f32), (7, 0.8)] {
        let p = &r.mesh.patches[patch as usize];
        assert!((p.reflectance.x - albedo).abs() < 1e-6);
        // Display value of the plate's vertices, before sRGB encoding.
        let shown = support::patch_mean(
            &r.mesh,
            &(0..r.mesh.vertices.len())
                .map(|v| r.mapping.display(r.solution.radiance(&r.mesh, v)))
                .collect::<Vec<Vec3>>(),
            &[patch],
        );
        println!("albedo {albedo}: displayed {shown}");
        for c in shown.to_array() {
            assert!(
                (c - albedo).abs() / albedo < 0.01,
                "albedo {albedo} displayed {c}"
            );
        }
    }
}
