//! Warps from uniform numbers to directions and points, shared by the solver's
//! estimators, the final gather and the independent reference.
//!
//! Both sides draw from here so that neither imports the other: the reference
//! stays an oracle (it imports nothing from `form_factor`, `solve`,
//! `final_gather` or `meter`), and the solver does not lean on it. A warp is a
//! pure function of its uniform numbers in [0, 1); the random numbers
//! themselves come from [`crate::random`].

use glam::Vec3;
use std::f32::consts::PI;

/// A right-handed orthonormal frame (tangent, bitangent, normal).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// First tangent, unit length, ⟂ `normal`.
    pub tangent: Vec3,
    /// Second tangent, `normal × tangent`.
    pub bitangent: Vec3,
    /// The unit normal the frame was built around.
    pub normal: Vec3,
}

impl Frame {
    /// The frame about unit `n` whose tangent is the world x axis (or y, when `n`
    /// is within about 25° of x) projected onto `n`'s plane: smooth in `n` away
    /// from that switch.
    pub fn projected_axis(n: Vec3) -> Self {
        let t = if n.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
        let t = (t - n * n.dot(t)).normalize();
        Self {
            tangent: t,
            bitangent: n.cross(t),
            normal: n,
        }
    }

    /// The frame about unit `n` from [`Vec3::any_orthonormal_pair`] (branch-free,
    /// Duff et al. 2017).
    pub fn any_about(n: Vec3) -> Self {
        let (t, b) = n.any_orthonormal_pair();
        Self {
            tangent: t,
            bitangent: b,
            normal: n,
        }
    }

    /// World vector of local coordinates `l` (x along the tangent, z along the
    /// normal).
    #[inline]
    pub fn to_world(&self, l: Vec3) -> Vec3 {
        self.tangent * l.x + self.bitangent * l.y + self.normal * l.z
    }
}

/// A cosine-distributed direction (pdf cosθ/π) in local coordinates, z up, from
/// two uniform numbers (Malley's method: uniform on the unit disk by
/// `r = √a, φ = 2πb`, projected up). Its length is 1 up to rounding.
#[inline]
pub fn cosine_hemisphere(a: f32, b: f32) -> Vec3 {
    let r = a.sqrt();
    let phi = 2.0 * PI * b;
    Vec3::new(r * phi.cos(), r * phi.sin(), (1.0 - a).max(0.0).sqrt())
}

/// A cosine-distributed unit direction about unit `n` ([`cosine_hemisphere`] in
/// [`Frame::any_about`], renormalised).
pub fn cosine_direction(n: Vec3, a: f32, b: f32) -> Vec3 {
    Frame::any_about(n)
        .to_world(cosine_hemisphere(a, b))
        .normalize()
}

/// A uniform point on triangle `c` from two uniform numbers (square-root
/// parametrisation: `s = √a`, weights 1 − s, s(1 − b), s·b).
#[inline]
pub fn uniform_triangle(c: &[Vec3; 3], a: f32, b: f32) -> Vec3 {
    let s = a.sqrt();
    (1.0 - s) * c[0] + s * (1.0 - b) * c[1] + s * b * c[2]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random;

    #[test]
    fn cosine_directions_have_the_right_mean_cosine() {
        // E[cosθ] = 2/3 for the cosine distribution.
        let n = Vec3::new(0.3, 0.9, -0.2).normalize();
        let m: f32 = (0..20_000)
            .map(|i| {
                let (a, b) = random::unit_pair(5, &[i]);
                let d = cosine_direction(n, a, b);
                assert!(d.dot(n) >= 0.0 && (d.length() - 1.0).abs() < 1e-5);
                d.dot(n)
            })
            .sum::<f32>()
            / 20_000.0;
        assert!((m - 2.0 / 3.0).abs() < 0.01, "{m}");
    }

    #[test]
    fn frames_are_orthonormal_and_right_handed() {
        for n in [
            Vec3::X,
            Vec3::Y,
            -Vec3::Z,
            Vec3::new(0.95, 0.3, 0.1).normalize(),
            Vec3::new(-0.2, 0.4, 0.89).normalize(),
        ] {
            for f in [Frame::projected_axis(n), Frame::any_about(n)] {
                assert!((f.tangent.length() - 1.0).abs() < 1e-5);
                assert!((f.bitangent.length() - 1.0).abs() < 1e-5);
                assert!(f.tangent.dot(n).abs() < 1e-5 && f.bitangent.dot(n).abs() < 1e-5);
                assert!(f.tangent.cross(f.bitangent).distance(n) < 1e-5, "{f:?}");
            }
        }
    }

    #[test]
    fn triangle_points_are_uniform() {
        // The mean of uniform points is the centroid.
        let c = [
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let m = (0..20_000)
            .map(|i| {
                let (a, b) = random::unit_pair(9, &[i]);
                uniform_triangle(&c, a, b)
            })
            .sum::<Vec3>()
            / 20_000.0;
        assert!(m.distance((c[0] + c[1] + c[2]) / 3.0) < 0.01, "{m}");
    }
}
