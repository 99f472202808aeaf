//! Ray casting over the patches' geometry: closest hit and occlusion.
//!
//! The BVH holds the pieces' own triangles (two per bilinear quad, one per
//! triangle), not the elements: a shot casts a shadow ray per (receiver vertex,
//! source sample), and a BVH over a few hundred large triangles answers those
//! much faster than one over every element. Hits are mapped back to elements by
//! [`crate::mesh::Piece::parameters`].
//!
//! The BVH is obvhs' compressed wide BVH (CWBVH, 8-wide, SIMD node tests), built
//! with PLOC; see ARCHITECTURE.md for why.
//!
//! obvhs' node test starts every ray at t ≥ 1e-4 *units* (`cwbvh::node::EPSILON`),
//! whatever the ray's own t_min: in metres, nothing within 0.1 mm of a ray's
//! origin could be hit, which in a millimetre-sized scene is everything. So the
//! BVH lives in a uniformly scaled copy of the scene whose diagonal is about
//! [`BVH_DIAGONAL`] units. The scale is a power of two, so scaling is exact in
//! floating point and every ray/triangle test gives the same answer as in metres;
//! only obvhs' fixed epsilon shrinks to 1e-4 / [`BVH_DIAGONAL`] of the scene.

use crate::mesh::Mesh;
use glam::{Vec3, Vec3A};
use obvhs::{
    BvhBuildParams,
    cwbvh::{CwBvh, builder::build_cwbvh_from_tris},
    ray::{Ray, RayHit},
    triangle::Triangle,
};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// Piece (and patch) id of the BVH's padding triangle, which is never hit.
const NO_PIECE: u32 = u32::MAX;

/// The first surface along a ray.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Distance along the (unit) ray direction, metres.
    pub t: f32,
    /// Piece that was hit.
    pub piece: u32,
    /// Patch that was hit.
    pub patch: u32,
    /// Hit point, metres.
    pub point: Vec3,
    /// Whether the ray met the piece's front side.
    pub front: bool,
}

/// Target bounding-box diagonal of the BVH's copy of the scene, in BVH units.
pub const BVH_DIAGONAL: f32 = 1024.0;

/// BVH over the mesh's pieces, with counters of the rays it answered.
pub struct RayCaster {
    bvh: CwBvh,
    /// BVH units per metre: a power of two (see the module docs).
    scale: f32,
    /// Triangles in BVH primitive order.
    triangles: Vec<Triangle>,
    /// Piece of each triangle, in BVH primitive order.
    piece_of: Vec<u32>,
    /// Patch of each triangle, in BVH primitive order.
    patch_of: Vec<u32>,
    /// Normal of each triangle's piece, in BVH primitive order.
    normal_of: Vec<Vec3A>,
    /// Whether each triangle, in BVH primitive order, is one twin of a
    /// two-sided face ([`crate::mesh::Side`]): closest hits skip it from
    /// behind, where its coincident twin faces the ray.
    twinned: Vec<bool>,
    /// Bounding box of each triangle, BVH units, in BVH primitive order,
    /// widened past [`EDGE_SLACK`]'s reach: for [`OccluderList`]s. Empty when
    /// the scene has more than [`OCCLUDER_LIST_SCENE`] triangles.
    bounds_of: Vec<(Vec3A, Vec3A)>,
    rays: AtomicU64,
}

/// Scenes of at most this many triangles answer shadow rays from
/// [`OccluderList`]s where one applies: scanning every triangle's box for
/// one receiver and one shooter costs less than the rays it saves (a room,
/// a Cornell box); larger scenes take every ray through the BVH.
pub const OCCLUDER_LIST_SCENE: usize = 256;

/// The longest [`OccluderList`]: each ray tests the listed triangles' boxes
/// against its own and the triangles whose boxes meet it; past a few dozen
/// that costs what a BVH traversal does.
pub const OCCLUDER_LIST_MAX: usize = 24;

/// The triangles that can block a segment from one point to one convex
/// piece (BVH primitive indices): what [`RayCaster::occluders_in_pyramid`]
/// found. A shot's shadow rays from one receiver to one shooter piece all
/// lie in the pyramid between them; in an open room most such pyramids hold
/// few occluders or none, and the rays then cost a few box tests.
#[derive(Clone, Copy, Debug, Default)]
pub struct OccluderList {
    ids: [u32; OCCLUDER_LIST_MAX],
    len: usize,
}

impl OccluderList {
    /// The listed triangles.
    pub fn ids(&self) -> &[u32] {
        &self.ids[..self.len]
    }
}

impl RayCaster {
    /// Builds the BVH over every piece of `mesh`.
    pub fn new(mesh: &Mesh) -> Self {
        let exponent = (BVH_DIAGONAL / mesh.scene_diagonal.max(f32::MIN_POSITIVE))
            .log2()
            .round()
            .clamp(-100.0, 100.0);
        let scale = exponent.exp2();
        let mut tris = Vec::new();
        let mut piece_of = Vec::new();
        for (pi, piece) in mesh.pieces.iter().enumerate() {
            let [p00, p10, p11, p01] = piece.corners.map(|c| Vec3A::from(c * scale));
            tris.push(Triangle {
                v0: p00,
                v1: p10,
                v2: p11,
            });
            piece_of.push(pi as u32);
            if !piece.triangle {
                tris.push(Triangle {
                    v0: p00,
                    v1: p11,
                    v2: p01,
                });
                piece_of.push(pi as u32);
            }
        }
        // obvhs sorts primitives by 21-bit Morton codes of their centres scaled to
        // the primitives' bounding box, and a centre exactly on the box's maximum
        // face maps to 2^21, which its encoder masks to 0: the ceiling and the
        // far walls of a room are sorted among the floor and the near walls, and
        // PLOC pairs them into nodes that span the room (on a room whose walls are
        // 128 × 128 quads, 198 triangle tests per ray instead of ~10). A zero-area
        // triangle just beyond the maximum corner keeps every real centre below
        // that face. It can never be hit (its determinant is 0).
        let (lo, hi) = tris.iter().fold(
            (Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY)),
            |(lo, hi), t| {
                (
                    lo.min(t.v0.min(t.v1.min(t.v2))),
                    hi.max(t.v0.max(t.v1.max(t.v2))),
                )
            },
        );
        let pad = hi + 0.01 * (hi - lo).max(Vec3A::splat((hi - lo).length().max(1e-3)));
        tris.push(Triangle {
            v0: pad,
            v1: pad,
            v2: pad,
        });
        piece_of.push(NO_PIECE);
        let bvh = build_cwbvh_from_tris(
            &tris,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        // Reorder the triangles into BVH order so a leaf's triangles are adjacent.
        let order: Vec<usize> = bvh.primitive_indices.iter().map(|&i| i as usize).collect();
        let piece_of: Vec<u32> = order.iter().map(|&i| piece_of[i]).collect();
        let triangles: Vec<Triangle> = order.iter().map(|&i| tris[i]).collect();
        // A hit counts up to EDGE_SLACK past each edge in barycentrics, so up
        // to 2·EDGE_SLACK of the triangle's extent past its box; padding by
        // 1e-4 of the extent (and 1e-6 of the scene) covers that and rounding.
        let scene_pad = Vec3A::splat(1e-6 * BVH_DIAGONAL);
        // (+ 1: the padding triangle above.)
        let bounds_of = if triangles.len() <= OCCLUDER_LIST_SCENE + 1 {
            triangles
                .iter()
                .zip(&piece_of)
                .map(|(t, &p)| {
                    if p == NO_PIECE {
                        // Never hit (zero area): never listed.
                        return (Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY));
                    }
                    let (lo, hi) = (t.v0.min(t.v1.min(t.v2)), t.v0.max(t.v1.max(t.v2)));
                    let pad = Vec3A::splat(1e-4 * (hi - lo).max_element()) + scene_pad;
                    (lo - pad, hi + pad)
                })
                .collect()
        } else {
            Vec::new()
        };
        Self {
            triangles,
            bounds_of,
            patch_of: piece_of
                .iter()
                .map(|&p| mesh.pieces.get(p as usize).map_or(NO_PIECE, |pc| pc.patch))
                .collect(),
            normal_of: piece_of
                .iter()
                .map(|&p| {
                    mesh.pieces
                        .get(p as usize)
                        .map_or(Vec3A::ZERO, |pc| Vec3A::from(pc.normal))
                })
                .collect(),
            twinned: piece_of
                .iter()
                .map(|&p| p != NO_PIECE && mesh.twin_piece(p).is_some())
                .collect(),
            piece_of,
            bvh,
            scale,
            rays: AtomicU64::new(0),
        }
    }

    /// Closest surface hit by the ray from `origin` along unit `direction` within
    /// (`t_min`, `t_max`).
    ///
    /// The twins of a two-sided face lie at the same distance; the hit is the
    /// one facing the ray (the other is skipped from behind), so it is a
    /// front hit on a two-sided face from either side.
    pub fn closest_hit(
        &self,
        origin: Vec3,
        direction: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<Hit> {
        self.rays.fetch_add(1, Ordering::Relaxed);
        let k = self.scale;
        let ray = Ray::new(
            (origin * k).into(),
            positive_zeros(direction).into(),
            t_min * k,
            t_max * k,
        );
        let mut hit = RayHit::none();
        let d = Vec3A::from(direction);
        if self.bvh.ray_traverse(ray, &mut hit, |ray, id| {
            if self.twinned[id] && self.normal_of[id].dot(d) >= 0.0 {
                f32::INFINITY
            } else {
                intersect(&self.triangles[id], ray)
            }
        }) {
            let id = hit.primitive_id as usize;
            let t = hit.t / k;
            Some(Hit {
                t,
                piece: self.piece_of[id],
                patch: self.patch_of[id],
                point: origin + t * direction,
                front: self.normal_of[id].dot(direction.into()) < 0.0,
            })
        } else {
            None
        }
    }

    /// Whether any surface other than patches `ignore_a` and `ignore_b` lies on the
    /// open segment from `from` to `to`.
    ///
    /// Ignoring the two end patches is exact for planar patches (a plane cannot
    /// block a segment that ends on it from its front side) and removes the
    /// self-intersection errors that plague epsilon offsets.
    pub fn occluded(&self, from: Vec3, to: Vec3, ignore_a: u32, ignore_b: u32) -> bool {
        self.rays.fetch_add(1, Ordering::Relaxed);
        self.occluded_uncounted(from, to, ignore_a, ignore_b)
    }

    /// [`Self::occluded`] without counting the ray: for callers that count their
    /// rays in bulk with [`Self::count_rays`].
    #[inline]
    pub fn occluded_uncounted(&self, from: Vec3, to: Vec3, ignore_a: u32, ignore_b: u32) -> bool {
        match self.shadow_ray(from, to) {
            Some(ray) => self.traverse_occluded(ray, [ignore_a, ignore_b]),
            None => false,
        }
    }

    /// Adds `n` rays to the count that [`Self::take_ray_count`] returns.
    #[inline]
    pub fn count_rays(&self, n: u64) {
        self.rays.fetch_add(n, Ordering::Relaxed);
    }

    /// Whether any surface other than the patches in `ignore` lies on the ray
    /// from `origin` along unit `direction` within (0, `t_max`): the query behind
    /// [`Self::occluded`], for callers that already have the ray.
    #[inline]
    pub fn occluded_ray(
        &self,
        origin: Vec3,
        direction: Vec3,
        t_max: f32,
        ignore: [u32; 2],
    ) -> bool {
        self.rays.fetch_add(1, Ordering::Relaxed);
        self.occluded_ray_uncounted(origin, direction, t_max, ignore)
    }

    /// This caster with every shadow ray answered by the BVH, never by an
    /// [`OccluderList`]: the reference the lists are tested against, and the
    /// benches' baseline.
    pub fn without_occluder_lists(mut self) -> Self {
        self.bounds_of = Vec::new();
        self
    }

    /// The triangles other than those of patches `ignore` that can meet a
    /// segment from `apex` to a point of the planar convex polygon `base`
    /// (metres; a quad, or a triangle with a repeated corner): those whose
    /// boxes meet the box around apex and base and that no face of the
    /// pyramid between them (its sides, its base's plane) leaves wholly
    /// outside. So [`Self::occluded_among`] answers every such segment as
    /// [`Self::occluded_uncounted`] does. `None` when the scene is larger
    /// than [`OCCLUDER_LIST_SCENE`] triangles or more than
    /// [`OCCLUDER_LIST_MAX`] qualify: the BVH is then the faster answer.
    pub fn occluders_in_pyramid(
        &self,
        apex: Vec3,
        base: &[Vec3; 4],
        ignore: [u32; 2],
    ) -> Option<OccluderList> {
        if self.bounds_of.is_empty() {
            return None;
        }
        let k = self.scale;
        let x = Vec3A::from(apex * k);
        let c = base.map(|p| Vec3A::from(p * k));
        let (lo, hi) = c.iter().fold((x, x), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        // The pyramid's faces as (unit normal, offset), inside where
        // n·p ≥ offset: a side only where the base's other corners are
        // inside it (a hull face), and the base's plane facing the apex.
        let mut faces = [(Vec3A::ZERO, 0.0f32); 5];
        let mut count = 0;
        for i in 0..4 {
            let (a, b) = (c[i], c[(i + 1) % 4]);
            let n = (a - x).cross(b - x).normalize_or_zero();
            if n == Vec3A::ZERO {
                continue;
            }
            // Facing the base's centre (the sum of its corners' offsets).
            let n = if c.iter().map(|&p| n.dot(p - x)).sum::<f32>() < 0.0 {
                -n
            } else {
                n
            };
            let offset = n.dot(x);
            if c.iter().all(|&p| n.dot(p) - offset >= -1e-4 * BVH_DIAGONAL) {
                faces[count] = (n, offset);
                count += 1;
            }
        }
        let plane = (c[1] - c[0]).cross(c[2] - c[0]) + (c[2] - c[0]).cross(c[3] - c[0]);
        let plane = plane.normalize_or_zero();
        if plane != Vec3A::ZERO {
            let n = if plane.dot(x - c[0]) < 0.0 {
                -plane
            } else {
                plane
            };
            faces[count] = (n, n.dot(c[0]));
            count += 1;
        }
        let mut list = OccluderList::default();
        for (id, (a, b)) in self.bounds_of.iter().enumerate() {
            if !(a.cmple(hi).all() && b.cmpge(lo).all()) {
                continue;
            }
            let patch = self.patch_of[id];
            if patch == ignore[0] || patch == ignore[1] {
                continue;
            }
            let t = &self.triangles[id];
            // A hit can reach a hair past the triangle (EDGE_SLACK, and
            // rounding): a face that leaves it farther outside than the
            // box's padding (a little more, to be safe) separates it from
            // the pyramid.
            let margin = 2e-4 * (*b - *a).max_element() + 2e-6 * BVH_DIAGONAL;
            let outside = faces[..count].iter().any(|&(n, offset)| {
                [t.v0, t.v1, t.v2]
                    .iter()
                    .all(|&v| n.dot(v) - offset < -margin)
            });
            if outside {
                continue;
            }
            if list.len == OCCLUDER_LIST_MAX {
                return None;
            }
            list.ids[list.len] = id as u32;
            list.len += 1;
        }
        Some(list)
    }

    /// Whether any triangle of `list` lies on the open segment from `from` to
    /// `to`, uncounted: for a segment inside the box the list was found for,
    /// the same answer (the same ray, the same triangle test) as
    /// [`Self::occluded_uncounted`] with the list's `ignore`.
    #[inline]
    pub fn occluded_among(&self, list: &OccluderList, from: Vec3, to: Vec3) -> bool {
        if list.len == 0 {
            return false;
        }
        let Some(ray) = self.shadow_ray(from, to) else {
            return false;
        };
        // Only triangles whose boxes meet the segment's own box can meet
        // it: a few comparisons spare most triangle tests.
        let (a, b) = (Vec3A::from(from * self.scale), Vec3A::from(to * self.scale));
        let (lo, hi) = (a.min(b), a.max(b));
        list.ids().iter().any(|&id| {
            let (tlo, thi) = self.bounds_of[id as usize];
            tlo.cmple(hi).all()
                && thi.cmpge(lo).all()
                && intersect(&self.triangles[id as usize], &ray) < ray.tmax
        })
    }

    /// The BVH-unit ray of the open segment from `from` to `to`, stopped just
    /// short of `to`; `None` for a segment of zero length.
    #[inline]
    fn shadow_ray(&self, from: Vec3, to: Vec3) -> Option<Ray> {
        let d = to - from;
        let len = d.length();
        if len <= 0.0 {
            return None;
        }
        Some(self.scaled_ray(from, d / len, len * (1.0 - 1e-5)))
    }

    /// The BVH-unit ray from `origin` along unit `direction` within (0, `t_max`).
    #[inline]
    fn scaled_ray(&self, origin: Vec3, direction: Vec3, t_max: f32) -> Ray {
        let k = self.scale;
        Ray::new(
            (origin * k).into(),
            positive_zeros(direction).into(),
            0.0,
            t_max * k,
        )
    }

    /// [`Self::occluded_ray`] without counting the ray (see
    /// [`Self::occluded_uncounted`]).
    #[inline]
    pub fn occluded_ray_uncounted(
        &self,
        origin: Vec3,
        direction: Vec3,
        t_max: f32,
        ignore: [u32; 2],
    ) -> bool {
        self.traverse_occluded(self.scaled_ray(origin, direction, t_max), ignore)
    }

    /// Whether the BVH-unit `ray` meets a triangle of a patch not in `ignore`.
    #[inline]
    fn traverse_occluded(&self, ray: Ray, ignore: [u32; 2]) -> bool {
        !self.bvh.ray_traverse_miss(ray, |ray, id| {
            let patch = self.patch_of[id];
            if patch == ignore[0] || patch == ignore[1] {
                f32::INFINITY
            } else {
                intersect(&self.triangles[id], ray)
            }
        })
    }

    /// The BVH's triangles (two per quad piece, one per triangle piece) as
    /// `[v0, v1, v2]`, in BVH primitive order: for exporting the same geometry to
    /// another ray tracer.
    pub fn triangles(&self) -> impl Iterator<Item = [Vec3; 3]> + '_ {
        self.triangles
            .iter()
            .zip(&self.piece_of)
            .filter(|&(_, &p)| p != NO_PIECE)
            .map(|(t, _)| [t.v0.into(), t.v1.into(), t.v2.into()])
    }

    /// Rays answered since construction (or the last [`Self::take_ray_count`]).
    pub fn take_ray_count(&self) -> u64 {
        self.rays.swap(0, Ordering::Relaxed)
    }
}

/// The direction with every −0.0 component made +0.0. obvhs takes the sign of a
/// zero component from `signum` in one place and from `< 0` in another, and a ray
/// with a −0.0 component (a negated axis, such as a diffusor's −normal) misses
/// everything.
#[inline]
fn positive_zeros(d: Vec3) -> Vec3 {
    Vec3::select(d.cmpeq(Vec3::ZERO), Vec3::ZERO, d)
}

/// Barycentric slack that makes triangles sharing an edge overlap by a hair, so a
/// ray through the shared edge (a pixel centre on a quad's diagonal, say) cannot
/// slip between them.
const EDGE_SLACK: f32 = 1e-6;

/// Möller–Trumbore ray/triangle distance, or infinity; both sides count.
#[inline(always)]
fn intersect(tri: &Triangle, ray: &Ray) -> f32 {
    let e1 = tri.v1 - tri.v0;
    let e2 = tri.v2 - tri.v0;
    let p = ray.direction.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 || !det.is_finite() {
        return f32::INFINITY;
    }
    let inv = 1.0 / det;
    let s = ray.origin - tri.v0;
    let u = s.dot(p) * inv;
    let q = s.cross(e1);
    let v = ray.direction.dot(q) * inv;
    if u < -EDGE_SLACK || v < -EDGE_SLACK || u + v > 1.0 + EDGE_SLACK {
        return f32::INFINITY;
    }
    let t = e2.dot(q) * inv;
    if t > ray.tmin && t < ray.tmax {
        t
    } else {
        f32::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::two_quads;

    #[test]
    fn hits_closer_than_a_tenth_of_a_millimetre_are_found_in_a_tiny_scene() {
        // obvhs' node test ignores t < 1e-4 units; the BVH's scaled copy of the
        // scene keeps that far below the scene's size. Here the scene is 1 mm.
        use crate::mesh::tests_support::scene;
        let s = scene(
            r#"(
            materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
            objects: [
                (name: "floor", shape: Quad([(0,0,0), (0.001,0,0), (0.001,0.001,0), (0,0.001,0)]), material: "m"),
                (name: "roof", shape: Quad([(0,0,0.001), (0,0.001,0.001), (0.001,0.001,0.001), (0.001,0,0.001)]), material: "m"),
            ],
        )"#,
        );
        let mesh = Mesh::build(&s, 0.00025).unwrap();
        let caster = RayCaster::new(&mesh);
        let from = Vec3::new(0.0004, 0.0006, 0.00002);
        let hit = caster.closest_hit(from, Vec3::new(0.1, 0.0, -1.0).normalize(), 0.0, 1.0);
        assert!(
            hit.is_some_and(|h| h.patch == 0 && (h.t - 2.01e-5).abs() < 1e-7),
            "{hit:?}"
        );
        let up = Vec3::new(0.0004, 0.0006, 0.00098);
        assert!(caster.occluded(from, up + Vec3::new(0.0, 0.0, 0.00004), 99, 99));
        assert!(!caster.occluded(from, up, 99, 99));
    }

    #[test]
    fn closest_hit_and_occlusion_agree_with_geometry() {
        let mesh = two_quads();
        let caster = RayCaster::new(&mesh);
        // Looking down at the upper quad (z = 1) from above its centre.
        let hit = caster
            .closest_hit(Vec3::new(0.5, 0.5, 3.0), Vec3::NEG_Z, 0.0, f32::INFINITY)
            .unwrap();
        assert!((hit.t - 2.0).abs() < 1e-5, "{hit:?}");
        assert_eq!(hit.patch, 1);
        // The upper quad faces down: from above we see its back.
        assert!(!hit.front);
        // The upper quad blocks the segment between the floor and a point above it...
        assert!(caster.occluded(Vec3::new(0.5, 0.5, 0.0), Vec3::new(0.5, 0.5, 2.0), 0, 0));
        // ...unless it is one of the two ignored patches.
        assert!(!caster.occluded(Vec3::new(0.5, 0.5, 0.0), Vec3::new(0.5, 0.5, 2.0), 0, 1));
        // A ray exactly along a quad's diagonal edge still hits it.
        let diag = caster.closest_hit(Vec3::new(0.25, 0.25, -1.0), Vec3::Z, 0.0, f32::INFINITY);
        assert!(diag.is_some_and(|h| h.patch == 0 && (h.t - 1.0).abs() < 1e-5));
        // A negated axis has −0.0 components: still a hit (obvhs missed it).
        let down = caster.closest_hit(Vec3::new(0.3, 0.6, 3.0), -Vec3::Z, 0.0, f32::INFINITY);
        assert!(down.is_some_and(|h| h.patch == 1), "{down:?}");
        assert!(caster.occluded(
            Vec3::new(0.3, 0.6, 3.0),
            Vec3::new(0.3, 0.6, 3.0) - 2.5 * Vec3::Z,
            0,
            0
        ));
        // A segment beside the quads is free.
        assert!(!caster.occluded(Vec3::new(3.0, 0.5, 0.0), Vec3::new(3.0, 0.5, 2.0), 0, 0));
        // The padding triangle is not part of the exported geometry and is
        // never hit, even by a ray aimed at it.
        assert_eq!(caster.triangles().count(), 2 * mesh.pieces.len());
        let beyond = Vec3::splat(1.0 + 0.01 * 3f32.sqrt());
        let from = beyond + Vec3::ONE;
        // Stops just past the padding point, short of the quads' corner (1, 1, 1).
        let to_pad = from.distance(beyond);
        let hit = caster.closest_hit(from, -Vec3::ONE.normalize(), 0.0, to_pad + 1e-3);
        assert!(hit.is_none(), "{hit:?}");
    }
}
