//! 3. Shadow leaks: a thin strip (0.1 m wide, 0.1 m above the floor) under a
//!    0.2 m panel 2 m up. Its umbra on the floor is 0.0947 m wide, the whole
//!    shadow 0.116 m. Vertex receivers see a shadow only where a vertex falls in
//!    it: the test compares, for element sizes from 1/4 to 2× the umbra and
//!    eight placements of the strip across one grid period, the shadow depth at
//!    the vertices (1 − E/E_unoccluded, worst vertex) with the depth the exact
//!    visible-light integral predicts at the same vertices.

use crate::common::{UNIT_RADIOSITY_LE, solve, under_rectangle};
use crate::support::scene;

const UMBRA: f64 = (0.1 - 0.2 * 0.1 / 2.0) / (1.0 - 0.1 / 2.0);

/// Exact irradiance at floor point (x, z) from the panel of radiosity 1 at
/// x ∈ [0.4, 0.6], z ∈ [0, 0.2], y = 2, with the strip x ∈ [c − 0.05, c + 0.05]
/// at y = 0.1 (long in z: it blocks a band of the panel's x-range).
fn exact(x: f64, z: f64, c: Option<f64>) -> f64 {
    let panel = |a: f64, b: f64| under_rectangle(x, z, a, b, 0.0, 0.2, 2.0);
    let full = panel(0.4, 0.6);
    let Some(c) = c else { return full };
    // A panel point lx is hidden when x + (lx − x)·0.1/2 ∈ [c − 0.05, c + 0.05].
    let a = ((c - 0.05 - 0.95 * x) / 0.05).max(0.4);
    let b = ((c + 0.05 - 0.95 * x) / 0.05).min(0.6);
    if a < b { full - panel(a, b) } else { full }
}

/// (measured, predicted) worst-vertex shadow depth.
fn shadow_depth(size: f64, c: f64, rule: &str) -> (f64, f64) {
    let text = format!(
        r#"(
        materials: {{
            "panel": (reflectance: (0, 0, 0), emission: ({le}, {le}, {le})),
            "black": (reflectance: (0, 0, 0)),
        }},
        objects: [
            (name: "panel", shape: Quad([(0.4, 2, 0), (0.6, 2, 0), (0.6, 2, 0.2), (0.4, 2, 0.2)]), material: "panel"),
            (name: "floor", shape: Quad([(0, 0, 0), (0, 0, 0.2), (1, 0, 0.2), (1, 0, 0)]), material: "black"),
            (name: "strip", shape: Quad([({a}, 0.1, -0.5), ({a}, 0.1, 0.7), ({b}, 0.1, 0.7), ({b}, 0.1, -0.5)]), material: "black"),
        ],
        mesh: (element_size: {size}, meshing: Uniform),
        solver: (max_shots: 1, far_field: {rule}, ambient: false),
    )"#,
        le = UNIT_RADIOSITY_LE,
        a = c - 0.05,
        b = c + 0.05,
    );
    let (mesh, _caster, solution) = solve(&scene(&text));
    let mut measured = 0.0f64;
    let mut predicted = 0.0f64;
    for (v, vertex) in mesh.vertices.iter().enumerate() {
        if mesh.pieces[vertex.piece as usize].patch != 1 {
            continue;
        }
        let p = vertex.position.as_dvec3();
        let e = solution.irradiance[v].x as f64;
        assert!(e.is_finite());
        let open = exact(p.x, p.z, None);
        measured = measured.max(1.0 - e / open);
        predicted = predicted.max(1.0 - exact(p.x, p.z, Some(c)) / open);
    }
    (measured, predicted)
}

#[test]
fn thin_occluder_shadow_is_kept_as_far_as_the_element_size_allows() {
    for rule in ["Gauss", "Exact", "Disk"] {
        for factor in [0.25, 0.5, 1.0, 2.0] {
            let size = factor * UMBRA;
            let mut worst_measured = f64::INFINITY;
            let mut worst_gap = 0.0f64;
            for k in 0..8 {
                let c = 0.5 + size * k as f64 / 8.0;
                let (measured, predicted) = shadow_depth(size, c, rule);
                worst_measured = worst_measured.min(measured);
                worst_gap = worst_gap.max(predicted - measured);
                if size <= UMBRA {
                    // A vertex lies in the umbra: every source cell is hidden.
                    assert!(
                        measured > 0.99,
                        "{rule}, h = {factor} umbra, c = {c}: depth {measured}"
                    );
                }
            }
            println!(
                "thin occluder ({rule}), element = {factor} × umbra: shallowest shadow over 8 placements {:.3}, worst loss vs prediction {:.3}",
                worst_measured, worst_gap
            );
            // Derived: an emitter shoots with its full `shooter_cells` (64:
            // 8 × 8 on the square panel), one shadow ray per cell. Seen from a
            // penumbra vertex only one edge of the strip's shadow band crosses
            // the panel (the band is 2 m wide in panel coordinates, the panel
            // 0.2 m), so one column of cells is partly hidden and judged all or
            // nothing: at most that column's share of the vertex's light is
            // misjudged. The columns' shares differ by the cos θ·cos θ'/r²
            // weights across the panel, ≤ 11 % from the floor's far edge
            // (θ from 0.20 to 0.29 rad at 2 m), so the share is ≤ 1.11/8 =
            // 0.139 < 0.15. Measured ≤ 0.013 (at 2 × umbra, both rules).
            assert!(
                worst_gap < 0.15,
                "{rule}, h = {factor} umbra: lost {worst_gap}"
            );
        }
    }
}
