//! Hidden vertices: receivers that a surface covers from every side.
//!
//! A vertex of a floor under a box resting on it, or of a ceiling under a
//! fixture hung a fraction of a millimetre below it, receives nothing, and
//! rightly: its surface is not there to be seen. But the mesh interpolates
//! between it and its lit neighbours, so its zero darkens a band of the
//! visible surface as wide as an element around every contact and every
//! fixture (on the Cornell box at 50 mm: ceiling points beside the light read
//! 16–74 % low), and the band's lost light is missing from every bounce.
//! Splitting the elements there (adaptive meshing does) narrows the band at
//! the cost of many elements; these vertices instead take what their visible
//! neighbours show, so the interpolant across a contact line is the visible
//! side's light.
//!
//! A vertex is hidden when every one of [`HIDDEN_RAYS`] stratified
//! cosine-distributed rays from its evaluation point meets the back of a
//! surface: it lies inside a closed object, or under a one-sided cover.
//! One ray that escapes, or meets a front, keeps it visible, so a vertex on
//! a contact line (half its hemisphere open) is never hidden.

use crate::mesh::Mesh;
use crate::random;
use crate::ray_caster::RayCaster;
use crate::sampling::cosine_direction;
use rayon::prelude::*;

/// Rays per vertex (a 3 × 3 stratification of the cosine hemisphere).
pub const HIDDEN_RAYS: u32 = 9;

/// Per vertex of `mesh`: whether it is hidden.
pub fn hidden_vertices(mesh: &Mesh, caster: &RayCaster) -> Vec<bool> {
    let side = (HIDDEN_RAYS as f32).sqrt() as u32;
    (0..mesh.vertices.len())
        .into_par_iter()
        .map(|v| {
            let (x, n) = crate::form_factor::receiver_point(mesh, v);
            (0..HIDDEN_RAYS).all(|k| {
                let h = random::hash(0x4849_4444, &[v as u64, k as u64]);
                let (a, b) = random::unit_pair(h, &[0]);
                let (i, j) = ((k % side) as f32, (k / side) as f32);
                let dir = cosine_direction(n, (i + a) / side as f32, (j + b) / side as f32);
                matches!(caster.closest_hit(x, dir, 0.0, f32::INFINITY), Some(hit) if !hit.front)
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::scene;
    use glam::Vec3;

    #[test]
    fn a_floor_under_a_box_and_a_ceiling_under_a_fixture_are_hidden_and_nothing_else() {
        // A closed box resting on the floor over [0.3, 0.7]², and a one-sided
        // lamp facing down 1 mm under the ceiling over [0.4, 0.6]² (a room of
        // 1 × 1 × 1 m, faces inward).
        let mesh = Mesh::build(
            &scene(
                r#"(
            materials: { "m": (reflectance: (0.5, 0.5, 0.5)),
                         "lamp": (reflectance: (0.5, 0.5, 0.5), emission: (1, 1, 1)) },
            objects: [
                (name: "room", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: true), material: "m"),
                (name: "box", shape: Box(min: (0.3, 0, 0.3), max: (0.7, 0.3, 0.7), inward: false), material: "m"),
                (name: "lamp", shape: Quad([(0.4, 0.999, 0.4), (0.6, 0.999, 0.4), (0.6, 0.999, 0.6), (0.4, 0.999, 0.6)]), material: "lamp"),
            ],
        )"#,
            ),
            0.05,
        )
        .unwrap();
        let caster = RayCaster::new(&mesh);
        let hidden = hidden_vertices(&mesh, &caster);
        let (mut floor_in, mut ceiling_in, mut open) = (0, 0, 0);
        for (v, vertex) in mesh.vertices.iter().enumerate() {
            let p = vertex.position;
            let (x, n) = crate::form_factor::receiver_point(&mesh, v);
            let within = |q: Vec3, lo: f32, hi: f32| q.x > lo && q.x < hi && q.z > lo && q.z < hi;
            // A floor vertex on the contact line is received at a point moved
            // towards the floor's centre (`Mesh::evaluation_point`), so inside
            // the box: it is hidden with those under it.
            let expected = if p.y < 1e-6 && n.y > 0.5 && within(x, 0.3, 0.7) {
                floor_in += 1;
                true
            } else if p.y > 1.0 - 1e-6 && n.y < -0.5 && within(p, 0.4 + 1e-3, 0.6 - 1e-3) {
                ceiling_in += 1;
                true
            } else {
                open += 1;
                false
            };
            // Ceiling vertices on the lamp's outline see half a hemisphere
            // open under its edge and stay visible; they fall in `open`.
            assert_eq!(hidden[v], expected, "vertex {v} at {p} (normal {n})");
        }
        assert_eq!((floor_in, ceiling_in), (49 + 32, 9));
        assert!(open > 1000, "{open}");
    }
}
