//! Closed-form direct irradiance from a convex lamp partly hidden by a convex
//! occluder: an oracle for shadows that shares nothing with the solver but
//! Lambert's point-to-polygon formula ([`crate::lambert`], itself
//! tested against closed forms in `tests/accuracy/form_factors.rs`).
//!
//! From a receiver point x with unit normal n, the part of the lamp L hidden by
//! an occluder O is L ∩ P, where P is O's central projection from x onto the
//! lamp's plane (the lamp points whose segment to x crosses O). Lambert's form
//! factor is additive over disjoint polygons, so
//!
//! F(x → visible part of L) = F(x → L) − F(x → L ∩ P),
//!
//! and the irradiance from a lamp of uniform radiance Le is E = π·Le·F
//! (W·m⁻² for Le in W·sr⁻¹·m⁻²). L ∩ P is found by Sutherland–Hodgman clipping;
//! it may be empty (x fully lit), part of L (penumbra) or all of it (umbra).
//!
//! Assumptions, checked where they can be:
//! - the lamp and the occluder are planar convex polygons (any winding);
//! - the lamp's emitting side faces x (not checked: the caller knows);
//! - the occluder lies wholly between x and the lamp's plane: every occluder
//!   vertex is strictly on x's side of that plane and strictly nearer to it
//!   than x is (otherwise [`visible_form_factor`] returns `None`), so the
//!   projection is a bounded convex polygon;
//! - nothing else occludes, and one occluder only (two overlapping shadows
//!   would be subtracted twice).
//!
//! Precision: f64 for the projection and clipping, then Lambert's formula in
//! f32 (relative error ~1e-6 for the small lamps used here).

use crate::error::{Error, Result};
use crate::lambert::point_to_polygon;
use crate::scene::Scene;
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

/// The polygon's normal by Newell's method (length = twice its area); its
/// direction follows the winding (counter-clockwise seen from its tip).
fn newell_normal(polygon: &[DVec3]) -> DVec3 {
    let mut n = DVec3::ZERO;
    for (i, a) in polygon.iter().enumerate() {
        let b = polygon[(i + 1) % polygon.len()];
        n += a.cross(b);
    }
    n
}

/// Central projection of `polygon` from `eye` onto the plane through
/// `plane_point` with normal `plane_normal` (any length): each vertex o goes to
/// eye + t·(o − eye), where that ray meets the plane. `None` unless every ray
/// from the eye through a vertex meets the plane ahead of the eye (t > 0):
/// then the polygon lies wholly on one side of the plane through the eye
/// parallel to the target plane, and the image of a convex polygon is convex
/// and bounded.
pub fn project_from_point(
    eye: Vec3,
    polygon: &[Vec3],
    plane_point: Vec3,
    plane_normal: Vec3,
) -> Option<Vec<Vec3>> {
    let (e, p0, n) = (
        eye.as_dvec3(),
        plane_point.as_dvec3(),
        plane_normal.as_dvec3(),
    );
    let height = n.dot(p0 - e);
    polygon
        .iter()
        .map(|o| {
            let d = o.as_dvec3() - e;
            let along = n.dot(d);
            // Same sign as the eye's height and non-zero: the ray reaches the plane.
            let t = height / along;
            (along != 0.0 && t > 0.0 && t.is_finite()).then(|| (e + t * d).as_vec3())
        })
        .collect()
}

/// Sutherland–Hodgman: the part of `subject` inside the convex `clip` polygon,
/// both planar and in the same plane (any windings). Empty when they do not
/// overlap (fewer than 3 vertices are never returned).
pub fn clip_convex(subject: &[Vec3], clip: &[Vec3]) -> Vec<Vec3> {
    let clip: Vec<DVec3> = clip.iter().map(|v| v.as_dvec3()).collect();
    let mut out: Vec<DVec3> = subject.iter().map(|v| v.as_dvec3()).collect();
    let normal = newell_normal(&clip);
    if normal.length_squared() == 0.0 {
        return Vec::new();
    }
    for (i, &a) in clip.iter().enumerate() {
        let b = clip[(i + 1) % clip.len()];
        // Inside = left of a → b seen from the clip polygon's own normal, so
        // either winding works.
        let side = |p: DVec3| (b - a).cross(p - a).dot(normal);
        let input = std::mem::take(&mut out);
        for (k, &p) in input.iter().enumerate() {
            let q = input[(k + 1) % input.len()];
            let (sp, sq) = (side(p), side(q));
            if sp >= 0.0 {
                out.push(p);
            }
            if (sp >= 0.0) != (sq >= 0.0) {
                out.push(p + (q - p) * (sp / (sp - sq)));
            }
        }
        if out.len() < 3 {
            return Vec::new();
        }
    }
    out.into_iter().map(|v| v.as_vec3()).collect()
}

/// Form factor to a convex polygon of any vertex count: Lambert's formula on
/// the polygon itself when [`point_to_polygon`]'s fixed buffer can hold it
/// after hemisphere clipping (a convex k-gon clipped by a plane has at most
/// k + 1 vertices, and the buffer holds 8), otherwise summed over a fan of
/// triangles (the form factor is additive over a partition).
fn polygon_factor(x: Vec3, n: Vec3, polygon: &[Vec3]) -> f64 {
    if polygon.len() < 3 {
        return 0.0;
    }
    if polygon.len() <= 7 {
        return point_to_polygon(x, n, polygon) as f64;
    }
    (1..polygon.len() - 1)
        .map(|k| point_to_polygon(x, n, &[polygon[0], polygon[k], polygon[k + 1]]) as f64)
        .sum()
}

/// Unoccluded form factor from a differential area at `x` (unit normal `n`) to
/// a convex `lamp` polygon, counting only the part above x's tangent plane.
pub fn form_factor(x: Vec3, n: Vec3, lamp: &[Vec3]) -> f64 {
    polygon_factor(x, n, lamp)
}

/// Form factor from `x` (unit normal `n`) to the part of the convex `lamp` not
/// hidden by the convex `occluder`: F(L) − F(L ∩ P) (module docs). `None` when
/// the occluder is not wholly between x and the lamp's plane.
pub fn visible_form_factor(x: Vec3, n: Vec3, lamp: &[Vec3], occluder: &[Vec3]) -> Option<f64> {
    let full = form_factor(x, n, lamp);
    let plane_normal = newell_normal(&lamp.iter().map(|v| v.as_dvec3()).collect::<Vec<_>>());
    let (xd, l0) = (x.as_dvec3(), lamp[0].as_dvec3());
    let height = plane_normal.dot(l0 - xd);
    // Each occluder vertex strictly between x and the lamp's plane.
    let between = occluder.iter().all(|o| {
        let h = plane_normal.dot(l0 - o.as_dvec3());
        h * height > 0.0 && h.abs() < height.abs()
    });
    if !between {
        return None;
    }
    let shadow = project_from_point(x, occluder, lamp[0], plane_normal.as_vec3())?;
    let hidden = polygon_factor(x, n, &clip_convex(lamp, &shadow));
    // Rounding can leave a tiny negative difference in the umbra.
    Some((full - hidden).max(0.0))
}

/// Direct irradiance at `x` (unit normal `n`) from a lamp of uniform radiance
/// `le` (W·sr⁻¹·m⁻²) past `occluder`: π·Le·F(visible), W·m⁻². `None` as for
/// [`visible_form_factor`].
pub fn direct_irradiance(
    x: Vec3,
    n: Vec3,
    le: f64,
    lamp: &[Vec3],
    occluder: &[Vec3],
) -> Option<f64> {
    visible_form_factor(x, n, lamp, occluder).map(|f| PI * le * f)
}

/// A lamp and an occluder read from a scene by object name, for the closed-form
/// floor irradiance of `scenes/sharp-shadow.ron`.
#[derive(Clone, Debug)]
pub struct LampAndOccluder {
    /// The lamp's corners in world space, metres.
    pub lamp: Vec<Vec3>,
    /// The lamp's emitted radiance Le per channel, W·sr⁻¹·m⁻².
    pub emission: Vec3,
    /// The occluder's corners in world space, metres.
    pub occluder: Vec<Vec3>,
}

impl LampAndOccluder {
    /// Takes the objects named `lamp` and `occluder`, each of which must be
    /// one planar convex face (checked); the lamp's material gives Le.
    pub fn from_scene(scene: &Scene, lamp: &str, occluder: &str) -> Result<Self> {
        let face = |name: &str| {
            let object = scene
                .objects
                .iter()
                .find(|o| o.name == name)
                .ok_or_else(|| Error::invalid(name, "no object of this name in the scene"))?;
            match object.faces.as_slice() {
                [face] if is_convex(&face.vertices) => Ok(face),
                [_] => Err(Error::invalid(name, "the face is not planar and convex")),
                _ => Err(Error::invalid(name, "needs exactly one face")),
            }
        };
        let (l, o) = (face(lamp)?, face(occluder)?);
        Ok(Self {
            lamp: l.vertices.clone(),
            emission: scene.materials[l.material].emission,
            occluder: o.vertices.clone(),
        })
    }

    /// Direct irradiance at `x` (unit normal `n`) past the occluder, W·m⁻²
    /// per channel; `None` outside the assumptions ([`visible_form_factor`]).
    pub fn irradiance(&self, x: Vec3, n: Vec3) -> Option<Vec3> {
        visible_form_factor(x, n, &self.lamp, &self.occluder)
            .map(|f| (PI * f) as f32 * self.emission)
    }

    /// Irradiance at `x` with nothing occluding, W·m⁻² per channel.
    pub fn unoccluded_irradiance(&self, x: Vec3, n: Vec3) -> Vec3 {
        (PI * form_factor(x, n, &self.lamp)) as f32 * self.emission
    }
}

/// Whether a polygon is planar (every vertex within 1e-5 of its size of the
/// plane) and convex (every turn the same way about its Newell normal).
fn is_convex(polygon: &[Vec3]) -> bool {
    let p: Vec<DVec3> = polygon.iter().map(|v| v.as_dvec3()).collect();
    let n = newell_normal(&p);
    let size = p.iter().map(|v| v.distance(p[0])).fold(0.0, f64::max);
    if p.len() < 3 || n.length_squared() == 0.0 {
        return false;
    }
    let unit = n.normalize();
    let k = p.len();
    (0..k).all(|i| {
        let (a, b, c) = (p[i], p[(i + 1) % k], p[(i + 2) % k]);
        (b - a).cross(c - b).dot(unit) >= 0.0 && unit.dot(a - p[0]).abs() <= 1e-5 * size
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square of half-size `h` centred at (cx, y, cz) in a plane y = const,
    /// wound counter-clockwise seen from below (facing −y, like a lamp).
    fn square(cx: f32, y: f32, cz: f32, h: f32) -> Vec<Vec3> {
        vec![
            Vec3::new(cx - h, y, cz - h),
            Vec3::new(cx + h, y, cz - h),
            Vec3::new(cx + h, y, cz + h),
            Vec3::new(cx - h, y, cz + h),
        ]
    }

    /// Under the corner of an a × b rectangle at height c (radiosity notes).
    fn corner(a: f64, b: f64, c: f64) -> f64 {
        let (a, b) = (a / c, b / c);
        let (sa, sb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
        (a / sa * (b / sa).atan() + b / sb * (a / sb).atan()) / (2.0 * PI)
    }

    #[test]
    fn unoccluded_lamp_matches_the_closed_form() {
        let lamp = square(0.0, 1.0, 0.0, 0.5);
        let f = form_factor(Vec3::ZERO, Vec3::Y, &lamp);
        assert!((f - 0.239456).abs() < 1e-5, "{f}");
        // An occluder whose shadow misses the lamp changes nothing.
        let aside = square(2.0, 0.5, 0.0, 0.2);
        let v = visible_form_factor(Vec3::ZERO, Vec3::Y, &lamp, &aside).unwrap();
        assert!((v - f).abs() < 1e-9, "{v} vs {f}");
    }

    #[test]
    fn an_occluder_covering_the_whole_lamp_leaves_nothing() {
        let lamp = square(0.0, 1.0, 0.0, 0.05);
        // At half height a 0.2 m plate projects to 0.4 m on the lamp plane.
        let plate = square(0.0, 0.5, 0.0, 0.1);
        let v = visible_form_factor(Vec3::ZERO, Vec3::Y, &lamp, &plate).unwrap();
        assert!(v.abs() < 1e-9, "{v}");
        // Off-centre, the projection still covers the lamp: still 0.
        let x = Vec3::new(0.05, 0.0, -0.03);
        let v = visible_form_factor(x, Vec3::Y, &lamp, &plate).unwrap();
        assert!(v.abs() < 1e-9, "{v}");
    }

    #[test]
    fn a_half_plane_shadow_through_the_centre_halves_the_lamp() {
        // The plate covers x > 0 at height 0.5; seen from the origin it hides
        // the lamp's x > 0 half, which by symmetry is half of F.
        let lamp = square(0.0, 1.0, 0.0, 0.3);
        let plate = vec![
            Vec3::new(0.0, 0.5, -1.0),
            Vec3::new(1.0, 0.5, -1.0),
            Vec3::new(1.0, 0.5, 1.0),
            Vec3::new(0.0, 0.5, 1.0),
        ];
        let full = form_factor(Vec3::ZERO, Vec3::Y, &lamp);
        let v = visible_form_factor(Vec3::ZERO, Vec3::Y, &lamp, &plate).unwrap();
        assert!((v - 0.5 * full).abs() < 1e-6 * full, "{v} vs {full}");
        // A quarter: the plate's shadow covers the lamp's x > 0, z > 0
        // quadrant, whose factor is the corner formula.
        let quadrant = vec![
            Vec3::new(0.0, 0.5, 0.0),
            Vec3::new(1.0, 0.5, 0.0),
            Vec3::new(1.0, 0.5, 1.0),
            Vec3::new(0.0, 0.5, 1.0),
        ];
        let v = visible_form_factor(Vec3::ZERO, Vec3::Y, &lamp, &quadrant).unwrap();
        let exact = full - corner(0.3, 0.3, 1.0);
        assert!((v - exact).abs() < 1e-6, "{v} vs {exact}");
    }

    #[test]
    fn the_penumbra_falls_monotonically_across_a_shadow_edge() {
        // Moving x under a plate edge, the visible part shrinks from all to none.
        let lamp = square(0.0, 1.0, 0.0, 0.05);
        let plate = vec![
            Vec3::new(0.0, 0.2, -1.0),
            Vec3::new(1.0, 0.2, -1.0),
            Vec3::new(1.0, 0.2, 1.0),
            Vec3::new(0.0, 0.2, 1.0),
        ];
        // From floor point x0 the plate's edge projects to −4·x0 on the lamp's
        // plane (ratio 1/0.2), so the hidden part is the lamp's x > −4·x0: the
        // penumbra is x0 ∈ [−0.0125, 0.0125].
        let f =
            |x: f32| visible_form_factor(Vec3::new(x, 0.0, 0.0), Vec3::Y, &lamp, &plate).unwrap();
        let lit = form_factor(Vec3::new(-0.0126, 0.0, 0.0), Vec3::Y, &lamp);
        assert!((f(-0.0126) - lit).abs() < 1e-9);
        assert!(f(0.0126) < 1e-9);
        let mut prev = f64::INFINITY;
        for k in 0..=20 {
            let v = f(-0.0125 + 0.00125 * k as f32);
            assert!(v <= prev + 1e-9, "{k}: {v} > {prev}");
            prev = v;
        }
        // Under the edge itself half the lamp is hidden (symmetric about x = 0).
        let mid = form_factor(Vec3::ZERO, Vec3::Y, &lamp);
        assert!((f(0.0) - 0.5 * mid).abs() < 1e-6 * mid);
    }

    #[test]
    fn clipping_gives_the_overlap_and_projection_scales_about_the_eye() {
        let a = square(0.0, 0.0, 0.0, 1.0);
        // Reversed winding on purpose: clipping must not care.
        let mut b = square(1.0, 0.0, 1.0, 1.0);
        b.reverse();
        let overlap = clip_convex(&a, &b);
        let area =
            newell_normal(&overlap.iter().map(|v| v.as_dvec3()).collect::<Vec<_>>()).length() / 2.0;
        assert!((area - 1.0).abs() < 1e-6, "{area}");
        assert!(clip_convex(&a, &square(5.0, 0.0, 0.0, 1.0)).is_empty());
        // From the origin, a plate at y = 0.5 maps onto y = 1 scaled by 2.
        let p = project_from_point(
            Vec3::ZERO,
            &square(0.1, 0.5, 0.0, 0.1),
            Vec3::Y,
            Vec3::NEG_Y,
        )
        .unwrap();
        assert!(
            p.iter()
                .zip(square(0.2, 1.0, 0.0, 0.2))
                .all(|(a, b)| a.distance(b) < 1e-6)
        );
        // A vertex behind the eye has no image.
        assert!(
            project_from_point(
                Vec3::ZERO,
                &[Vec3::NEG_Y, Vec3::Y, Vec3::X],
                Vec3::Y,
                Vec3::Y
            )
            .is_none()
        );
        // An occluder beyond the lamp's plane is outside the assumptions.
        let lamp = square(0.0, 1.0, 0.0, 0.05);
        assert!(
            visible_form_factor(Vec3::ZERO, Vec3::Y, &lamp, &square(0.0, 1.5, 0.0, 0.1)).is_none()
        );
    }

    #[test]
    fn many_sided_overlaps_use_the_fan() {
        // A lamp clipped by a 45°-turned square gives an octagon (8 vertices),
        // more than Lambert's buffer takes after hemisphere clipping.
        let lamp = square(0.0, 1.0, 0.0, 0.5);
        let r = 0.5 * 1.2f32;
        let diamond: Vec<Vec3> = (0..4)
            .map(|k| {
                let a = std::f32::consts::FRAC_PI_2 * k as f32;
                Vec3::new(r * a.cos(), 1.0, r * a.sin())
            })
            .collect();
        let oct = clip_convex(&lamp, &diamond);
        assert_eq!(oct.len(), 8);
        let direct = point_to_polygon(Vec3::new(0.01, 0.0, 0.02), Vec3::Y, &oct[..7]);
        // The fan of the full octagon exceeds the first seven vertices' polygon.
        let fan = polygon_factor(Vec3::new(0.01, 0.0, 0.02), Vec3::Y, &oct);
        assert!(fan > direct as f64);
        // And equals the sum over its two halves.
        let halves = polygon_factor(Vec3::new(0.01, 0.0, 0.02), Vec3::Y, &oct[..5])
            + polygon_factor(
                Vec3::new(0.01, 0.0, 0.02),
                Vec3::Y,
                &[oct[0], oct[4], oct[5], oct[6], oct[7]],
            );
        assert!((fan - halves).abs() < 1e-6, "{fan} vs {halves}");
    }

    #[test]
    fn the_sharp_shadow_scene_has_a_lit_centre_and_a_dark_umbra() {
        let scene = Scene::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/sharp-shadow.ron"),
        )
        .unwrap();
        let s = LampAndOccluder::from_scene(&scene, "lamp", "plate").unwrap();
        // Under the lamp: π·Le·F with F = 4 × the corner formula (0.05, 0.05, 1).
        let e = s.irradiance(Vec3::ZERO, Vec3::Y).unwrap();
        let exact = PI * 100.0 * 4.0 * corner(0.05, 0.05, 1.0);
        assert!((e.x as f64 - exact).abs() < 1e-5 * exact, "{e} vs {exact}");
        // Under the plate's centre, scaled by 1/(1 − 0.2) from the lamp: umbra.
        let umbra = Vec3::new(0.45, 0.0, 0.2) * 1.25;
        assert_eq!(s.irradiance(umbra, Vec3::Y), Some(Vec3::ZERO));
        assert!(LampAndOccluder::from_scene(&scene, "lamp", "nothing").is_err());
    }
}
