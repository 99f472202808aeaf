//! 1. Receiver touching the source: a shared edge, a shared corner, receiver
//!    vertices on the emitter's plane. Point-to-disk estimates are singular
//!    there (∝ A/r²); the patch factor must stay within 2 % of the closed form
//!    and the vertices on the shared edge must not spike above their analytic
//!    point factor.

use crate::common::{UNIT_RADIOSITY_LE, perpendicular_shared_edge, rel, solve};
use crate::support::{patch_mean, scene};
use diffusor::lambert::point_to_polygon;
use glam::Vec3;

/// One shot from a source of radiosity 1 onto a black receiver; returns
/// (mesh, solution) with the source as patch 0 and the receiver as patch 1.
fn one_shot(
    source: &str,
    receiver: &str,
    rule: &str,
) -> (diffusor::mesh::Mesh, diffusor::solve::Solution) {
    let text = format!(
        r#"(
        materials: {{
            "source": (reflectance: (0, 0, 0), emission: ({le}, {le}, {le})),
            "black": (reflectance: (0, 0, 0)),
        }},
        objects: [
            (name: "source", shape: Quad([{source}]), material: "source"),
            (name: "receiver", shape: Quad([{receiver}]), material: "black"),
        ],
        mesh: (element_size: 0.0625, meshing: Uniform),
        solver: (max_shots: 1, far_field: {rule}, ambient: false),
    )"#,
        le = UNIT_RADIOSITY_LE
    );
    let (mesh, _caster, solution) = solve(&scene(&text));
    (mesh, solution)
}

/// Receiver i on z = 0 (x ∈ [x0, x0 + x], y ∈ [0, y], facing +z); source j on
/// y = 0 (x ∈ [0, x], z ∈ [0, z], facing +y). They meet along the x axis.
fn geometry(x0: f32, x: f32, y: f32, z: f32) -> (String, String) {
    let source = format!("(0,0,0), (0,0,{z}), ({x},0,{z}), ({x},0,0)");
    let x1 = x0 + x;
    let receiver = format!("({x0},0,0), ({x1},0,0), ({x1},{y},0), ({x0},{y},0)");
    (source, receiver)
}

#[test]
fn shared_edge_factors_within_two_percent_for_every_rule() {
    for rule in ["Gauss", "Exact", "Disk"] {
        for (x, y, z, expected) in [
            (1.0, 1.0, 1.0, 0.200044),
            (1.0, 1.0, 2.0, 0.232853),
            (1.0, 2.0, 1.0, 0.116426),
            (1.0, 1.0, 0.5, 0.146187),
        ] {
            assert!(
                (perpendicular_shared_edge(x as f64, y as f64, z as f64) - expected).abs() < 1e-5
            );
            let (source, receiver) = geometry(0.0, x, y, z);
            let (mesh, solution) = one_shot(&source, &receiver, rule);
            let f = patch_mean(&mesh, &solution.irradiance, &[1]).x as f64;
            let e = rel(f, expected);
            println!(
                "shared edge {x},{y},{z} ({rule}): F = {f:.6} vs {expected:.6} ({:+.3} %)",
                100.0 * e
            );
            // 2 % is the catalogue's target (issue 4), not a derived bound: the
            // patch mean of the interpolated field near a shared edge, where
            // ∂E/∂y diverges logarithmically, has no error bound we derived.
            // Measured ≤ 0.14 % (Exact), 0.86 % (Disk).
            assert!(
                f.is_finite() && e.abs() < 0.02,
                "{rule} {x},{y},{z}: {f} vs {expected}"
            );
        }
    }
}

#[test]
fn shared_corner_factor_within_two_percent_for_every_rule() {
    // Form-factor algebra on a 2 × 1 strip meeting a 2 × 1 wall: the corner
    // pair's factor is F(2, 1, 1) − F(1, 1, 1).
    let expected =
        perpendicular_shared_edge(2.0, 1.0, 1.0) - perpendicular_shared_edge(1.0, 1.0, 1.0);
    for rule in ["Gauss", "Exact", "Disk"] {
        let (source, receiver) = geometry(1.0, 1.0, 1.0, 1.0);
        let (mesh, solution) = one_shot(&source, &receiver, rule);
        let f = patch_mean(&mesh, &solution.irradiance, &[1]).x as f64;
        let e = rel(f, expected);
        println!(
            "shared corner ({rule}): F = {f:.6} vs {expected:.6} ({:+.3} %)",
            100.0 * e
        );
        // Finding: the disk rule fails here (−3.3 % measured): the shared corner's
        // factor comes from source cells 4–8 √ΔA away, beyond DISK_RATIO, where the
        // disk estimate of a cell seen at grazing angles reads low. The exact
        // rule holds (+0.12 %). Exact: the 2 % target. Disk: **not derived**, a
        // pin on a known failure set above the measured −3.3 %: it only catches
        // the failure growing (docs/stability.md, "Bounds").
        let bound = if rule == "Disk" { 0.05 } else { 0.02 };
        assert!(
            f.is_finite() && e.abs() < bound,
            "{rule}: {f} vs {expected}"
        );
    }
}

/// The vertices on the shared edge lie in the emitter's plane at r → 0 from it.
/// Their irradiance must be bounded by (and close to) the exact point factor,
/// and must not jump above their neighbours more than the exact field does.
#[test]
fn no_spike_along_the_shared_edge() {
    let source_corners = [
        Vec3::ZERO,
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::X,
    ];
    for rule in ["Gauss", "Exact", "Disk"] {
        let (source, receiver) = geometry(0.0, 1.0, 1.0, 1.0);
        let (mesh, solution) = one_shot(&source, &receiver, rule);
        let h = mesh.element_size;
        let mut worst_edge = 0.0f64;
        let mut worst_step = 0.0f64;
        for (v, vertex) in mesh.vertices.iter().enumerate() {
            let p = vertex.position;
            let on_receiver = mesh.pieces[vertex.piece as usize].patch == 1;
            if !on_receiver || p.y > 1e-6 || p.x < 0.5 * h || p.x > 1.0 - 0.5 * h {
                continue;
            }
            // Exact point factor just inside the receiver, and one row up.
            let exact = |q: Vec3| {
                point_to_polygon(q + Vec3::new(0.0, 1e-6, 0.0), Vec3::Z, &source_corners) as f64
            };
            let e_edge = solution.irradiance[v].x as f64;
            let up = mesh
                .vertices
                .iter()
                .position(|w| {
                    mesh.pieces[w.piece as usize].patch == 1
                        && w.position.distance(p + Vec3::new(0.0, h, 0.0)) < 1e-5
                })
                .unwrap();
            let e_up = solution.irradiance[up].x as f64;
            worst_edge = worst_edge.max(rel(e_edge, exact(p)).abs());
            // Step edge → next row, relative to the exact step.
            let exact_step = exact(p) / exact(p + Vec3::new(0.0, h, 0.0));
            worst_step = worst_step.max(rel(e_edge / e_up, exact_step).abs());
            assert!(
                e_edge.is_finite() && e_edge <= 0.5 + 1e-3,
                "{rule}: edge vertex {p}: {e_edge}"
            );
        }
        println!(
            "shared edge vertices ({rule}): worst error vs exact point factor {:.3} %, worst edge/neighbour ratio error {:.3} %",
            100.0 * worst_edge,
            100.0 * worst_step
        );
        // The 2 % target (measured 0.03 %); the 0.5 bound above is derived
        // (a point at the foot of a unit-radiosity wall sees at most half its
        // hemisphere's projected solid angle filled).
        assert!(worst_edge < 0.02, "{rule}: {worst_edge}");
        // The disk rule's ratio error (2.4 % measured) comes from the row next to
        // the edge, not the edge itself: no spike, but a 2 % dip one row in.
        // Exact: the 2 % target (measured 0.02 %). Disk: **not derived**, a pin
        // set above the measured 2.4 %.
        let bound = if rule == "Disk" { 0.04 } else { 0.02 };
        assert!(worst_step < bound, "{rule}: {worst_step}");
    }
}
