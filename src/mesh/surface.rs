//! Reading the surface: one way to read a per-vertex value at a point, and one
//! way to find a user's point and normal on a surface.
//!
//! **Values.** A per-vertex value (irradiance, unshot radiosity, a shot's frozen
//! radiosity) is read between vertices linearly on the triangles of the element
//! that holds the point ([`Element::triangles`]), by the barycentric weights of
//! the world-space triangle: [`Mesh::interpolation`] gives the [`Weights`],
//! [`Weights::value`] applies them to any value with a closure from vertex index
//! to value. The view, the meter, the probes, the final gather, both form-factor
//! estimators and the carry-over of adaptive meshing all read this one
//! interpolant, the one [`super::Vertex::area_weight`] integrates exactly.
//!
//! **Locating.** [`Mesh::locate`] matches a point and a unit normal given by a
//! user (a probe point, a hand-placed diffusor) to the nearest piece within a
//! distance tolerance whose normal agrees with the given one (cosine ≥
//! [`NORMAL_AGREEMENT`]), and projects the point onto it.

use super::{Element, Mesh, Piece};
use glam::{Vec2, Vec3};
use std::ops::{Add, Mul};

/// Minimum cosine between a user's normal and a surface's for them to agree
/// (about 25°): loose enough for normals typed by hand, tight enough that a
/// wall is not mistaken for the floor it meets.
pub const NORMAL_AGREEMENT: f32 = 0.9;

/// The interpolation weights at one point of an element: three (vertex index,
/// weight) pairs of one of its triangles, weights ≥ 0 summing to 1 (clamped to
/// the triangle when the point lies slightly outside it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    /// The element read.
    pub element: u32,
    pairs: [(u32, f32); 3],
}

impl Weights {
    /// The (vertex index, weight) pairs.
    #[inline]
    pub fn pairs(&self) -> &[(u32, f32); 3] {
        &self.pairs
    }

    /// Iterates over the (vertex index, weight) pairs.
    #[inline]
    pub fn iter(&self) -> std::slice::Iter<'_, (u32, f32)> {
        self.pairs.iter()
    }

    /// The interpolated value Σ value(k)·w_k, summed from `T::default()` (zero)
    /// in pair order. `value` maps a vertex index to its value, so any array
    /// works: the solution's, or a patch's slice indexed from its first vertex.
    #[inline]
    pub fn value<T>(&self, mut value: impl FnMut(u32) -> T) -> T
    where
        T: Default + Add<Output = T> + Mul<f32, Output = T>,
    {
        self.pairs
            .iter()
            .fold(T::default(), |sum, &(k, w)| sum + value(k) * w)
    }
}

/// A user's point found on a surface by [`Mesh::locate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    /// The matched piece.
    pub piece: u32,
    /// The point projected onto the piece (its closest point), metres.
    pub point: Vec3,
    /// The piece's unit front normal.
    pub normal: Vec3,
    /// Distance from the user's point to `point`, metres.
    pub distance: f32,
}

/// Why [`Mesh::locate`] found no surface for a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OffSurface {
    /// No surface lies within the tolerance.
    TooFar {
        /// Distance to the nearest surface, metres (infinite without pieces).
        nearest: f32,
    },
    /// Surfaces lie within the tolerance, but none faces the given normal (for
    /// example the point is on a surface's back).
    FacingAway {
        /// Distance to the nearest surface, metres.
        nearest: f32,
    },
}

impl OffSurface {
    /// Distance to the nearest surface, metres.
    pub fn nearest(&self) -> f32 {
        match *self {
            OffSurface::TooFar { nearest } | OffSurface::FacingAway { nearest } => nearest,
        }
    }
}

impl Mesh {
    /// The interpolation weights at point `p` of `element`, on the element's
    /// triangle that holds it.
    pub fn interpolation(&self, element: u32, p: Vec3) -> Weights {
        let e = &self.elements[element as usize];
        let n = self.pieces[e.piece as usize].normal;
        let pairs = if !e.is_plain() || e.anti_diagonal {
            self.interpolation_on_triangles(e, n, p)
        } else {
            let pos = |k: usize| self.vertices[e.vertices[k] as usize].position;
            let (v0, v2) = (pos(0), pos(2));
            // Which side of the diagonal v00–v11: triangle (0,1,2) or (0,2,3).
            let side = (v2 - v0).cross(p - v0).dot(n);
            let tri = if side <= 0.0 { [0, 1, 2] } else { [0, 2, 3] };
            barycentric(tri.map(|k| (e.vertices[k], pos(k))), n, p)
        };
        Weights { element, pairs }
    }

    /// Weights on any element: of the triangle in which `p` is least outside
    /// (every weight ≥ 0 when `p` lies in the element).
    fn interpolation_on_triangles(&self, e: &Element, n: Vec3, p: Vec3) -> [(u32, f32); 3] {
        let pos = |k: u32| self.vertices[k as usize].position;
        let triangles = e.triangles();
        let mut best: Option<([u32; 3], f32)> = None;
        for t in triangles.as_slice() {
            let (a, b, c) = (pos(t[0]), pos(t[1]), pos(t[2]));
            let area2 = (b - a).cross(c - a).dot(n);
            if area2.abs() < 1e-30 {
                continue;
            }
            let wa = (b - p).cross(c - p).dot(n) / area2;
            let wb = (c - p).cross(a - p).dot(n) / area2;
            let inside = wa.min(wb).min(1.0 - wa - wb);
            if best.is_none_or(|(_, s)| inside > s) {
                best = Some((*t, inside));
            }
        }
        let t = best.map_or(triangles.as_slice()[0], |(t, _)| t);
        barycentric(t.map(|k| (k, pos(k))), n, p)
    }

    /// The element of `piece` that holds point `p` (on or near the piece).
    pub fn element_containing(&self, piece: u32, p: Vec3) -> u32 {
        let uv = self.pieces[piece as usize].parameters(p);
        self.leaf_at(piece, uv).0
    }

    /// The interpolation weights at point `p` (on or near) `piece`.
    pub fn weights_at(&self, piece: u32, p: Vec3) -> Weights {
        self.interpolation(self.element_containing(piece, p), p)
    }

    /// The interpolation weights at parameters `uv` of `piece`, and the point
    /// there: the same as [`Mesh::weights_at`] at that point, without solving
    /// for its parameters.
    pub fn weights_at_parameters(&self, piece: u32, uv: Vec2) -> (Weights, Vec3) {
        let p = self.pieces[piece as usize].point(uv.x, uv.y);
        let (element, _, _) = self.leaf_at(piece, uv);
        (self.interpolation(element, p), p)
    }

    /// The value at point `p` of `piece` of a per-vertex quantity `value`.
    pub fn value_at<T>(&self, piece: u32, p: Vec3, value: impl FnMut(u32) -> T) -> T
    where
        T: Default + Add<Output = T> + Mul<f32, Output = T>,
    {
        self.weights_at(piece, p).value(value)
    }

    /// Finds the surface of a user's point `p` with unit normal `n`: of the
    /// pieces within `tolerance` metres of `p` whose normal agrees with `n`
    /// (cosine ≥ [`NORMAL_AGREEMENT`]), the nearest, with `p` projected onto it.
    ///
    /// Distances are to the closest point of each piece's two triangles (the
    /// ones the ray caster intersects, so a slightly non-planar quad is measured
    /// as it is traced). The tolerance is the caller's, in metres; it should
    /// scale with [`Mesh::scene_diagonal`] (`diffusor probe` uses 1e-3 of it by
    /// default, hand-placed metering diffusors 1e-2). A nearer surface that
    /// faces away never hides one that agrees within the tolerance.
    pub fn locate(&self, p: Vec3, n: Vec3, tolerance: f32) -> Result<SurfacePoint, OffSurface> {
        let mut best: Option<SurfacePoint> = None;
        let mut nearest = f32::INFINITY;
        for (i, piece) in self.pieces.iter().enumerate() {
            let q = closest_on_piece(piece, p);
            let d = q.distance(p);
            nearest = nearest.min(d);
            if d <= tolerance
                && piece.normal.dot(n) >= NORMAL_AGREEMENT
                && best.is_none_or(|b| d < b.distance)
            {
                best = Some(SurfacePoint {
                    piece: i as u32,
                    point: q,
                    normal: piece.normal,
                    distance: d,
                });
            }
        }
        best.ok_or(if nearest <= tolerance {
            OffSurface::FacingAway { nearest }
        } else {
            OffSurface::TooFar { nearest }
        })
    }
}

/// Weights of triangle (a, b, c) (vertex index, position) at `p`, clamped to the
/// triangle and summing to 1; a degenerate triangle gives ⅓ each.
fn barycentric(t: [(u32, Vec3); 3], n: Vec3, p: Vec3) -> [(u32, f32); 3] {
    let [(ia, a), (ib, b), (ic, c)] = t;
    let area2 = (b - a).cross(c - a).dot(n);
    if area2.abs() < 1e-30 {
        return [(ia, 1.0 / 3.0), (ib, 1.0 / 3.0), (ic, 1.0 / 3.0)];
    }
    let wa = (b - p).cross(c - p).dot(n) / area2;
    let wb = (c - p).cross(a - p).dot(n) / area2;
    let mut w = [wa.max(0.0), wb.max(0.0), (1.0 - wa - wb).max(0.0)];
    let sum = w[0] + w[1] + w[2];
    if sum > 0.0 {
        w = w.map(|x| x / sum);
    } else {
        w = [1.0 / 3.0; 3];
    }
    [(ia, w[0]), (ib, w[1]), (ic, w[2])]
}

/// The closest point of a piece to `p`: of its triangles (p00, p10, p11) and
/// (p00, p11, p01).
fn closest_on_piece(piece: &Piece, p: Vec3) -> Vec3 {
    let [p00, p10, p11, p01] = piece.corners;
    let a = closest_on_triangle(p, p00, p10, p11);
    if piece.triangle {
        return a;
    }
    let b = closest_on_triangle(p, p00, p11, p01);
    if a.distance_squared(p) <= b.distance_squared(p) {
        a
    } else {
        b
    }
}

/// Closest point of triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5).
fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[cfg(test)]
mod tests {
    use super::super::tests_support::{scene, two_quads};
    use super::*;

    use super::super::tests_support::QUAD_AND_TRIANGLE as SCENE;

    /// The mesh refined around a corner of the quad and at the triangle's apex,
    /// with balance splits and T-vertices.
    fn refined() -> Mesh {
        let mut mesh = Mesh::build(&scene(SCENE), 0.4).unwrap();
        for _ in 0..3 {
            let apex = mesh
                .elements
                .iter()
                .rposition(|e| e.vertices[2] == e.vertices[3])
                .unwrap() as u32;
            mesh = mesh.refined(&[0, apex]).0;
        }
        assert!(mesh.elements.iter().any(|e| !e.is_plain()));
        mesh
    }

    #[test]
    fn every_reading_reproduces_linear_functions() {
        let f = |p: Vec3| Vec3::new(2.0 * p.x - p.y + 0.5, p.y, 1.0 - p.x);
        for mesh in [Mesh::build(&scene(SCENE), 0.3).unwrap(), refined()] {
            let value = |k: u32| f(mesh.vertices[k as usize].position);
            for (i, piece) in mesh.pieces.iter().enumerate() {
                assert_eq!(piece.triangle, i == 1);
                for k in 0..300 {
                    let uv = Vec2::new((k % 20) as f32 / 19.0, (k / 20) as f32 / 14.0);
                    let (w, p) = mesh.weights_at_parameters(i as u32, uv);
                    let by_point = mesh.value_at(i as u32, p, value);
                    let by_parameters = w.value(value);
                    for got in [by_point, by_parameters] {
                        assert!(got.distance(f(p)) < 1e-4, "{got} vs {} at {uv}", f(p));
                    }
                    let sum: f32 = w.iter().map(|&(_, w)| w).sum();
                    assert!((sum - 1.0).abs() < 1e-5 && w.iter().all(|&(_, w)| w >= 0.0));
                }
            }
        }
    }

    #[test]
    fn a_value_is_summed_in_pair_order_from_zero() {
        // The same bits as the Σ w·v the readers used to write by hand.
        let mesh = refined();
        let values: Vec<Vec3> = (0..mesh.vertices.len())
            .map(|k| Vec3::new(k as f32 * 0.1, 1.0 / (k as f32 + 1.0), 3.0))
            .collect();
        let p = mesh.pieces[0].point(0.13, 0.71);
        let w = mesh.weights_at(0, p);
        let by_hand: Vec3 = w.iter().map(|&(k, w)| w * values[k as usize]).sum();
        assert_eq!(w.value(|k| values[k as usize]), by_hand);
    }

    #[test]
    fn locate_finds_points_above_and_beside_a_surface() {
        let mesh = two_quads(); // floor z = 0 facing +z, ceiling z = 1 facing −z
        let tol = 1e-3;
        let above = mesh
            .locate(Vec3::new(0.3, 0.6, 5e-4), Vec3::Z, tol)
            .unwrap();
        assert_eq!(above.piece, 0);
        assert_eq!(above.normal, Vec3::Z);
        assert!(above.point.distance(Vec3::new(0.3, 0.6, 0.0)) < 1e-6);
        assert!((above.distance - 5e-4).abs() < 1e-7);
        // Beside the floor's edge, within the tolerance: projected onto the edge.
        let beside = mesh
            .locate(Vec3::new(1.0007, 0.5, 0.0), Vec3::Z, tol)
            .unwrap();
        assert_eq!(beside.piece, 0);
        assert!(beside.point.distance(Vec3::new(1.0, 0.5, 0.0)) < 1e-6);
        // A normal 20° off the floor's still agrees; one 30° off does not.
        let tilted = |deg: f32| Vec3::new(deg.to_radians().sin(), 0.0, deg.to_radians().cos());
        assert!(
            mesh.locate(Vec3::new(0.5, 0.5, 0.0), tilted(20.0), tol)
                .is_ok()
        );
        assert_eq!(
            mesh.locate(Vec3::new(0.5, 0.5, 0.0), tilted(30.0), tol),
            Err(OffSurface::FacingAway { nearest: 0.0 })
        );
    }

    #[test]
    fn locate_refuses_points_too_far_or_facing_the_wrong_way() {
        let mesh = two_quads();
        let tol = 1e-3;
        let far = mesh.locate(Vec3::new(0.3, 0.6, 0.5), Vec3::Z, tol);
        assert!(matches!(far, Err(OffSurface::TooFar { nearest }) if (nearest - 0.5).abs() < 1e-6));
        let beyond = mesh.locate(Vec3::new(1.002, 0.5, 0.0), Vec3::Z, tol);
        assert!(
            matches!(beyond, Err(OffSurface::TooFar { .. })),
            "{beyond:?}"
        );
        // The ceiling's back, seen with the floor's normal.
        let back = mesh.locate(Vec3::new(0.3, 0.6, 1.0), Vec3::Z, tol);
        assert!(matches!(back, Err(OffSurface::FacingAway { nearest }) if nearest < 1e-6));
        // The nearer surface faces away, a farther one within the tolerance agrees.
        let mesh = Mesh::build(
            &scene(
                r#"(
            materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
            objects: [
                (name: "up", shape: Quad([(0,0,0), (1,0,0), (1,1,0), (0,1,0)]), material: "m"),
                (name: "down", shape: Quad([(0,0,0.01), (0,1,0.01), (1,1,0.01), (1,0,0.01)]), material: "m"),
            ],
        )"#,
            ),
            0.5,
        )
        .unwrap();
        let hit = mesh
            .locate(Vec3::new(0.5, 0.5, 0.009), Vec3::Z, 0.02)
            .unwrap();
        assert_eq!(mesh.pieces[hit.piece as usize].normal, Vec3::Z);
        assert!((hit.distance - 0.009).abs() < 1e-6);
    }
}
