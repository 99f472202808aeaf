//! The exact form factor from a differential area to a polygon (Lambert 1760).
//!
//! F(dA_x → P) = 1/(2π) · Σ_i γ_i · n·(R_i × R_{i+1}) / |R_i × R_{i+1}|, where R_i
//! runs from x to the polygon's vertices and γ_i is the angle between R_i and
//! R_{i+1}. It is exact for an unoccluded planar polygon wholly above the receiver's
//! tangent plane, so the polygon is clipped to that half-space first.

use glam::Vec3;
use std::f32::consts::PI;

/// Largest polygon handled (a quad clipped by one plane has at most 5 vertices).
const MAX_VERTICES: usize = 8;

/// Clips a convex polygon to the half-space n·(q − x) ≥ 0. Returns the vertex
/// count written into `out`.
pub fn clip_to_hemisphere(
    x: Vec3,
    n: Vec3,
    polygon: &[Vec3],
    out: &mut [Vec3; MAX_VERTICES],
) -> usize {
    let mut count = 0;
    let k = polygon.len();
    for i in 0..k {
        let (a, b) = (polygon[i], polygon[(i + 1) % k]);
        let (da, db) = (n.dot(a - x), n.dot(b - x));
        if da >= 0.0 && count < MAX_VERTICES {
            out[count] = a;
            count += 1;
        }
        if (da >= 0.0) != (db >= 0.0) && count < MAX_VERTICES {
            let t = da / (da - db);
            out[count] = a + t * (b - a);
            count += 1;
        }
    }
    count
}

/// Whether a one-sided quad (corners p00, p10, p11, p01; p11 = p01 for a
/// triangle) whose front faces along `front` can radiate towards `x`.
///
/// A bilinear piece may leave its mean plane by up to the planarity
/// tolerance (1 % of its diagonal), far more than a receiver on its edge is
/// inset: by a mean plane, the parts along a twisted edge read as behind the
/// receivers on it. So the quad is behind `x` only when `x` is behind its
/// own plane (its diagonals' normal, turned to `front`, through its centre)
/// by more than its corners leave that plane; a planar quad, exactly when
/// `x` is on or behind it. A caller that keeps a quad near `x` lets the
/// factor's clipping, or a finer split, sort out its parts.
#[inline]
pub fn radiates_towards(corners: &[Vec3; 4], front: Vec3, x: Vec3) -> bool {
    let c = corners;
    let centre = 0.25 * (c[0] + c[1] + c[2] + c[3]);
    let normal = (c[2] - c[0]).cross(c[3] - c[1]).normalize_or_zero();
    let normal = if normal.dot(front) < 0.0 {
        -normal
    } else {
        normal
    };
    let twist = normal.dot(c[0] - centre).abs();
    let height = normal.dot(x - centre);
    // A flat quad's twist is 0: then exactly when x is strictly in front.
    height > -twist
}

/// Exact unoccluded form factor from a differential area at `x` with unit normal
/// `n` to a planar convex `polygon` (any winding), counting only the part above the
/// tangent plane. Dimensionless, in [0, 1].
pub fn point_to_polygon(x: Vec3, n: Vec3, polygon: &[Vec3]) -> f32 {
    let mut clipped = [Vec3::ZERO; MAX_VERTICES];
    let k = clip_to_hemisphere(x, n, polygon, &mut clipped);
    if k < 3 {
        return 0.0;
    }
    unclipped_point_to_polygon(x, n, &clipped[..k])
}

/// [`point_to_polygon`] for a polygon (of at least 3 vertices) already wholly
/// above the tangent plane (n·(q − x) ≥ 0 for every vertex q), which clipping
/// would return unchanged: the same result without the clipping pass.
#[inline]
pub fn unclipped_point_to_polygon(x: Vec3, n: Vec3, polygon: &[Vec3]) -> f32 {
    let k = polygon.len();
    let mut sum = 0.0f32;
    let mut r_prev = (polygon[k - 1] - x).normalize_or_zero();
    for q in polygon {
        let r = (*q - x).normalize_or_zero();
        let c = r_prev.cross(r);
        let s = c.length();
        if s > 0.0 {
            let gamma = edge_angle(s, r_prev.dot(r));
            sum += gamma * n.dot(c) / s;
        }
        r_prev = r;
    }
    (sum.abs() / (2.0 * PI)).min(1.0)
}

/// One edge's term of the unclipped sum, γ·n·(a × b)/|a × b| for unit (or zero)
/// directions `a`, `b` from the receiver to consecutive vertices, or 0 when they
/// are parallel: exactly what [`unclipped_point_to_polygon`] adds for that edge.
/// Reversing the edge negates the term exactly.
#[inline]
pub fn edge_term(n: Vec3, a: Vec3, b: Vec3) -> f32 {
    let c = a.cross(b);
    let s = c.length();
    if s > 0.0 {
        let gamma = edge_angle(s, a.dot(b));
        gamma * n.dot(c) / s
    } else {
        0.0
    }
}

/// The angle, in [0, π], between two directions whose cross product has
/// length `s` ≥ 0 and whose dot product is `d` (both of unit vectors, or
/// scaled alike): atan2(s, d), to 3.5·10⁻⁷ rad (about an ulp of π).
///
/// The exact factors spend most of their time on this angle (one per edge
/// of every near cell), and libm's `atan2f` is a general function of two
/// signed arguments. Here the octant is reduced by hand (s ≥ 0) and the
/// arctangent on [0, 1] is an odd polynomial of degree 15, fitted by us to
/// the minimax error 3.7·10⁻⁸ in f64 (Lawson's iteration on 4 000 Chebyshev
/// nodes); its f32 evaluation errs by at most 1.4·10⁻⁷, within a few ulp of
/// π as `atan2f` is, so the factors keep their stated rounding bounds.
/// Only multiplications and additions, in a fixed order: the same bits on
/// every machine.
#[inline]
pub fn edge_angle(s: f32, d: f32) -> f32 {
    const C: [f32; 8] = [
        0.999_999_34,
        -0.333_298_6,
        0.199_465_65,
        -0.139_086_28,
        0.096_421_93,
        -0.055_912_256,
        0.021_862_905,
        -0.004_054_552,
    ];
    let ad = d.abs();
    let (num, den) = if s <= ad { (s, ad) } else { (ad, s) };
    let t = if den > 0.0 { num / den } else { 0.0 };
    let u = t * t;
    let mut p = C[7];
    for &c in C[..7].iter().rev() {
        p = p * u + c;
    }
    let mut angle = p * t;
    if s > ad {
        angle = std::f32::consts::FRAC_PI_2 - angle;
    }
    if d < 0.0 {
        angle = PI - angle;
    }
    angle
}

/// The form factor from a sum of edge terms, as [`unclipped_point_to_polygon`]
/// finishes it.
#[inline]
pub fn factor_from_sum(sum: f32) -> f32 {
    (sum.abs() / (2.0 * PI)).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `edge_angle` against f64 `atan2` over the whole half-plane, exact at
    /// the axes (0, π/2, π), and monotone along the unit half-circle. Bound
    /// 3.5·10⁻⁷ rad: the fit's 1.4·10⁻⁷ in f32, plus f32 π's own error
    /// (8.7·10⁻⁸) and the rounding of π − angle (half an ulp of π, 1.2·10⁻⁷)
    /// on the obtuse side; the f32 spacing there is 2.4·10⁻⁷, so this is
    /// about an ulp, as `atan2f` is.
    #[test]
    fn the_edge_angle_is_atan2_to_a_few_ulp() {
        let mut worst = 0.0f64;
        let mut previous = -1.0f32;
        let steps = 200_000;
        for k in 0..=steps {
            let theta = std::f64::consts::PI * k as f64 / steps as f64;
            let (s, d) = (theta.sin().max(0.0) as f32, theta.cos() as f32);
            let got = edge_angle(s, d);
            let want = (s as f64).atan2(d as f64);
            worst = worst.max((got as f64 - want).abs());
            assert!(got >= previous, "not monotone at θ = {theta}");
            previous = got;
        }
        assert!(worst < 3.5e-7, "worst {worst}");
        // Scaled alike: the same angle.
        for (s, d) in [(0.3f32, 0.4f32), (2.0, -1.0), (1e-6, 1.0)] {
            let ratio = (edge_angle(s, d) - edge_angle(4.0 * s, 4.0 * d)).abs();
            assert!(ratio <= 2.0 * f32::EPSILON * PI, "({s}, {d})");
        }
        assert_eq!(edge_angle(0.0, 1.0), 0.0);
        assert_eq!(edge_angle(1.0, 0.0), std::f32::consts::FRAC_PI_2);
        assert_eq!(edge_angle(0.0, -1.0), PI);
        assert_eq!(edge_angle(0.0, 0.0), 0.0);
    }

    /// A flat quad radiates only to points strictly in front of it, whatever
    /// its winding (`front` decides); a quad twisted by t (its corners ±t/4
    /// off its own plane) still radiates to points up to that far behind its
    /// plane, where its edges are, and not beyond.
    #[test]
    fn a_quad_radiates_in_front_of_itself_and_a_twisted_one_within_its_twist() {
        let flat = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        for (front, sign) in [(Vec3::Z, 1.0f32), (-Vec3::Z, -1.0)] {
            let at = |z: f32| Vec3::new(0.3, 0.6, sign * z);
            assert!(radiates_towards(&flat, front, at(1e-6)));
            assert!(!radiates_towards(&flat, front, at(0.0)));
            assert!(!radiates_towards(&flat, front, at(-1e-6)));
        }
        // One corner raised by t: the diagonals' normal is (−t/2, −t/2, 1)
        // (unnormalized) and the corners sit ±t/4 off the plane through the
        // centre (0.5, 0.5, t/4). Points at height h along that normal:
        // radiated to for h > −t/4, not below.
        let t = 0.01f32;
        let mut twisted = flat;
        twisted[2].z = t;
        let centre = Vec3::new(0.5, 0.5, t / 4.0);
        let normal = Vec3::new(-t / 2.0, -t / 2.0, 1.0).normalize();
        let at = |h: f32| {
            centre + Vec3::new(0.3, -0.2, 0.0) + normal * h
                - normal * normal.dot(Vec3::new(0.3, -0.2, 0.0))
        };
        assert!(radiates_towards(&twisted, Vec3::Z, at(-0.2 * t)));
        assert!(!radiates_towards(&twisted, Vec3::Z, at(-0.3 * t)));
        assert!(radiates_towards(&twisted, Vec3::Z, at(0.1 * t)));
    }

    /// Square of side `a` × `b` with one corner straight above x at height h.
    fn corner_rect(a: f32, b: f32, h: f32) -> [Vec3; 4] {
        [
            Vec3::new(0.0, 0.0, h),
            Vec3::new(a, 0.0, h),
            Vec3::new(a, b, h),
            Vec3::new(0.0, b, h),
        ]
    }

    #[test]
    fn point_under_rectangle_corner_matches_closed_form() {
        // Values from docs/radiosity-notes.md (closed form).
        for &(a, b, c, f) in &[
            (1.0, 1.0, 1.0, 0.138532),
            (2.0, 1.0, 1.0, 0.167375),
            (1.0, 1.0, 2.0, 0.059864),
        ] {
            let got = point_to_polygon(Vec3::ZERO, Vec3::Z, &corner_rect(a, b, c));
            assert!((got - f).abs() < 2e-6, "{a}×{b} at {c}: {got} vs {f}");
        }
    }

    /// Only positions relative to the receiver count: the closed-form cases
    /// and a polygon cut by the tangent plane, all moved with the receiver to
    /// (3, −2, 5), give the same factors. Tolerance: the moved coordinates
    /// (|c| ≤ 7) are rounded to f32 at 4e-7 absolute, which moves each unit
    /// direction, and so each edge term (|γ| ≤ π), by about 1e-6 of the
    /// 2π the sum is divided by: 5e-6 on top of the closed form's 2e-6.
    #[test]
    fn a_moved_receiver_sees_the_same_factor() {
        let t = Vec3::new(3.0, -2.0, 5.0);
        let mut checked = 0;
        for &(a, b, c, f) in &[
            (1.0, 1.0, 1.0, 0.138532),
            (2.0, 1.0, 1.0, 0.167375),
            (1.0, 1.0, 2.0, 0.059864),
        ] {
            let moved = corner_rect(a, b, c).map(|p| p + t);
            let clipped = point_to_polygon(t, Vec3::Z, &moved);
            let unclipped = unclipped_point_to_polygon(t, Vec3::Z, &moved);
            assert!(
                (clipped - f).abs() < 7e-6,
                "{a}×{b} at {c}: {clipped} vs {f}"
            );
            assert!(
                (unclipped - f).abs() < 7e-6,
                "{a}×{b} at {c}: {unclipped} vs {f}"
            );
            checked += 1;
        }
        assert_eq!(checked, 3);
        // Cut by the plane: the part above is a 1 × 1 wall beside the receiver
        // (the unit square of the next test, with `above`'s factor).
        let through = [
            Vec3::new(1.0, -0.5, -1.0),
            Vec3::new(1.0, 0.5, -1.0),
            Vec3::new(1.0, 0.5, 1.0),
            Vec3::new(1.0, -0.5, 1.0),
        ];
        let here = point_to_polygon(Vec3::ZERO, Vec3::Z, &through);
        let there = point_to_polygon(t, Vec3::Z, &through.map(|p| p + t));
        assert!(
            here > 0.01 && (here - there).abs() < 5e-6,
            "{here} vs {there}"
        );
    }

    #[test]
    fn polygon_through_the_tangent_plane_is_clipped() {
        // A vertical unit square standing on the receiver's plane, beside x:
        // only the part with z ≥ 0 counts; extending it below changes nothing.
        let above = [
            Vec3::new(1.0, -0.5, 0.0),
            Vec3::new(1.0, 0.5, 0.0),
            Vec3::new(1.0, 0.5, 1.0),
            Vec3::new(1.0, -0.5, 1.0),
        ];
        let through = [
            Vec3::new(1.0, -0.5, -1.0),
            Vec3::new(1.0, 0.5, -1.0),
            Vec3::new(1.0, 0.5, 1.0),
            Vec3::new(1.0, -0.5, 1.0),
        ];
        let a = point_to_polygon(Vec3::ZERO, Vec3::Z, &above);
        let b = point_to_polygon(Vec3::ZERO, Vec3::Z, &through);
        assert!(a > 0.01 && (a - b).abs() < 1e-6, "{a} {b}");
    }

    #[test]
    fn unclipped_matches_clipped_for_polygons_above_the_plane() {
        for h in [0.5f32, 1.0, 3.0] {
            let square = corner_rect(1.0, 0.7, h).map(|p| p + Vec3::new(-0.3, 0.2, 0.0));
            let n = Vec3::new(0.1, -0.2, 1.0).normalize();
            assert!(square.iter().all(|q| n.dot(*q) >= 0.0));
            let a = point_to_polygon(Vec3::ZERO, n, &square);
            let b = unclipped_point_to_polygon(Vec3::ZERO, n, &square);
            assert_eq!(a.to_bits(), b.to_bits());
        }
    }

    /// The factor is additive over a polygon's parts: the two triangles of a
    /// square split along its diagonal give the square's factor, to f32
    /// rounding of the edge sums (a few ulps of terms ≤ π, so 1e-6 of a
    /// factor ~0.14). A triangle is a polygon too: three vertices are enough.
    #[test]
    fn triangles_of_a_square_add_up_to_the_square() {
        let [a, b, c, d] = corner_rect(1.0, 1.0, 1.0);
        let square = point_to_polygon(Vec3::ZERO, Vec3::Z, &[a, b, c, d]);
        let first = point_to_polygon(Vec3::ZERO, Vec3::Z, &[a, b, c]);
        let second = point_to_polygon(Vec3::ZERO, Vec3::Z, &[a, c, d]);
        assert!(first > 0.01 && second > 0.01, "{first} {second}");
        assert!(
            (first + second - square).abs() < 1e-6,
            "{first} + {second} vs {square}"
        );
        // Wholly below the tangent plane: nothing is seen.
        let below = corner_rect(1.0, 1.0, -1.0);
        assert_eq!(point_to_polygon(Vec3::ZERO, Vec3::Z, &below), 0.0);
    }

    /// Degenerate edges contribute nothing, and never a NaN: a repeated
    /// vertex (what clipping writes when a vertex lies on the tangent plane
    /// and the next one below it, and what a triangle piece's collapsed edge
    /// gives the cell grid) leaves the factor as it was, and an edge whose
    /// two directions coincide has a zero term.
    #[test]
    fn repeated_vertices_add_nothing() {
        let [a, b, c, d] = corner_rect(1.0, 1.0, 1.0);
        let square = unclipped_point_to_polygon(Vec3::ZERO, Vec3::Z, &[a, b, c, d]);
        let repeated = unclipped_point_to_polygon(Vec3::ZERO, Vec3::Z, &[a, b, b, c, d]);
        assert_eq!(square.to_bits(), repeated.to_bits());
        let r = a.normalize();
        assert_eq!(edge_term(Vec3::Z, r, r), 0.0);
        // A vertical square hanging below the receiver's plane with its top
        // edge on it: clipping keeps that edge and writes each of its ends
        // twice (kept, and again as the crossing at t = 0 or 1). What is left
        // has no area above the plane, so nothing is seen, exactly: the
        // edge's two directions cancel and the repeats add 0.
        let x = Vec3::ZERO;
        let n = Vec3::Z;
        let wall = [
            Vec3::new(1.0, -0.5, 0.0),
            Vec3::new(1.0, 0.5, 0.0),
            Vec3::new(1.0, 0.5, -1.0),
            Vec3::new(1.0, -0.5, -1.0),
        ];
        let mut clipped = [Vec3::ZERO; MAX_VERTICES];
        let k = clip_to_hemisphere(x, n, &wall, &mut clipped);
        assert_eq!(&clipped[..k], &[wall[0], wall[1], wall[1], wall[0]]);
        let f = point_to_polygon(x, n, &wall);
        assert_eq!(f, 0.0, "a wall at or below the horizon: {f}");
    }

    /// The edge-by-edge form is the same computation: the terms of a
    /// polygon's edges, summed in the same order and finished by
    /// `factor_from_sum`, give `unclipped_point_to_polygon` bit for bit
    /// (what the estimator's shared edge cache relies on), and reversing an
    /// edge negates its term exactly.
    #[test]
    fn edge_terms_sum_to_the_factor() {
        let n = Vec3::new(0.1, -0.2, 1.0).normalize();
        let mut checked = 0;
        for h in [0.5f32, 1.0, 3.0] {
            let quad = corner_rect(1.0, 0.7, h).map(|p| p + Vec3::new(-0.3, 0.2, 0.0));
            let dirs = quad.map(|q| q.normalize_or_zero());
            let sum: f32 = (0..4)
                .map(|i| edge_term(n, dirs[(i + 3) % 4], dirs[i]))
                .sum();
            let whole = unclipped_point_to_polygon(Vec3::ZERO, n, &quad);
            assert!(whole > 0.01, "{whole}");
            assert_eq!(factor_from_sum(sum).to_bits(), whole.to_bits(), "h = {h}");
            assert_eq!(
                edge_term(n, dirs[1], dirs[0]),
                -edge_term(n, dirs[0], dirs[1])
            );
            checked += 1;
        }
        assert_eq!(checked, 3);
    }

    #[test]
    fn huge_polygon_approaches_one() {
        let big = corner_rect(2000.0, 2000.0, 1.0).map(|p| p - Vec3::new(1000.0, 1000.0, 0.0));
        let f = point_to_polygon(Vec3::ZERO, Vec3::Z, &big);
        assert!((f - 1.0).abs() < 1e-3, "{f}");
    }
}
