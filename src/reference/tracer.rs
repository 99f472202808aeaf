//! The reference's own ray casting, written apart from [`crate::ray_caster`] so
//! that a bug there cannot be common to the solver and its oracle.
//!
//! It reads the same triangles (two per bilinear quad piece, p00 p10 p11 and
//! p00 p11 p01; one per triangle piece): that is the scene as the solver sees
//! it, which is what the reference is asked about. Everything else is its own:
//! a binary BVH split at the median centroid of the widest axis, slab tests and
//! a Möller–Trumbore test in f64 on the triangles in metres (the solver's caster
//! works in f32 on a power-of-two scaled copy inside obvhs' CWBVH, with its own
//! edge slack), and its own start point on a surface ([`Tracer::start_point`],
//! not [`crate::mesh::Mesh::evaluation_point`]).
//!
//! `tests::agrees_with_the_solvers_caster_hit_for_hit` checks the two casters
//! against each other on random rays through the Cornell box.

use crate::mesh::{Mesh, Side};
use glam::{DVec3, Vec3};
use std::sync::atomic::{AtomicU64, Ordering};

/// Barycentric slack, so that a ray through an edge shared by two triangles
/// meets at least one of them. Relative to the triangle (barycentrics are
/// dimensionless): 1e-9 of an edge is far below f32 resolution of the inputs
/// and far above f64 rounding of the test.
const EDGE_SLACK: f64 = 1e-9;
/// Triangles per BVH leaf.
const LEAF_SIZE: usize = 4;

/// The first surface along a ray, as the reference needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TracedHit {
    /// Distance along the unit direction, metres.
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

#[derive(Clone, Copy, Debug)]
struct Triangle {
    v0: DVec3,
    e1: DVec3,
    e2: DVec3,
    /// The piece's front normal (unit).
    normal: DVec3,
    piece: u32,
    patch: u32,
    /// One of the two back-to-back twins of a two-sided face.
    twinned: bool,
}

impl Triangle {
    fn corner(&self, k: usize) -> DVec3 {
        match k {
            0 => self.v0,
            1 => self.v0 + self.e1,
            _ => self.v0 + self.e2,
        }
    }

    fn centroid(&self) -> DVec3 {
        self.v0 + (self.e1 + self.e2) / 3.0
    }

    /// Ray parameter of the hit with `origin + t·dir` (both sides count), or
    /// None when the ray misses the triangle or its plane.
    fn intersect(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        let p = dir.cross(self.e2);
        let det = self.e1.dot(p);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let s = origin - self.v0;
        let u = s.dot(p) / det;
        let q = s.cross(self.e1);
        let v = dir.dot(q) / det;
        if u < -EDGE_SLACK || v < -EDGE_SLACK || u + v > 1.0 + EDGE_SLACK {
            return None;
        }
        Some(self.e2.dot(q) / det)
    }

    /// Distance from `x` to the triangle (its closest point), metres.
    fn distance(&self, x: DVec3) -> f64 {
        let n = self.e1.cross(self.e2);
        let n2 = n.length_squared();
        if n2 > 0.0 {
            let plane = (x - self.v0).dot(n) / n2;
            let y = x - n * plane;
            // Barycentrics of the projection: inside, the plane distance is it.
            let s = y - self.v0;
            let (d11, d12, d22) = (
                self.e1.dot(self.e1),
                self.e1.dot(self.e2),
                self.e2.dot(self.e2),
            );
            let (s1, s2) = (s.dot(self.e1), s.dot(self.e2));
            let den = d11 * d22 - d12 * d12;
            let u = (d22 * s1 - d12 * s2) / den;
            let v = (d11 * s2 - d12 * s1) / den;
            if u >= 0.0 && v >= 0.0 && u + v <= 1.0 {
                return (x - y).length();
            }
        }
        (0..3)
            .map(|k| segment_distance(x, self.corner(k), self.corner((k + 1) % 3)))
            .fold(f64::INFINITY, f64::min)
    }
}

fn segment_distance(x: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let s = if l2 > 0.0 {
        ((x - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (x - (a + ab * s)).length()
}

#[derive(Clone, Copy, Debug)]
struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Leaf: first triangle; inner: index of the first child (the second is
    /// `first + 1`).
    first: u32,
    /// Leaf: triangle count; inner: 0.
    count: u32,
}

/// Ray casting over a mesh's pieces for the reference.
pub struct Tracer {
    triangles: Vec<Triangle>,
    nodes: Vec<Node>,
    /// Start points are lifted off their surface by this, metres.
    lift: f64,
    /// Rays cast since construction or the last [`Tracer::take_ray_count`].
    rays: AtomicU64,
}

/// A start point on a surface is moved this fraction of the way towards the
/// centroid of the triangle it lies on, so that a point on an edge shared with
/// another surface starts inside its own and off the neighbour's plane. Chosen
/// for the reference (the solver's receivers use their own, larger inset): a
/// change of the solver's receiver placement cannot move both alike.
pub const START_INSET: f64 = 1e-5;

impl Tracer {
    /// The tracer over `mesh`'s pieces; start points are lifted by
    /// `lift_fraction` of the scene's diagonal.
    pub fn new(mesh: &Mesh, lift_fraction: f32) -> Self {
        let mut triangles = Vec::new();
        for (i, piece) in mesh.pieces.iter().enumerate() {
            let [p00, p10, p11, p01] = piece.corners.map(|c| c.as_dvec3());
            let mut corners = vec![[p00, p10, p11]];
            if !piece.triangle {
                corners.push([p00, p11, p01]);
            }
            for [a, b, c] in corners {
                triangles.push(Triangle {
                    v0: a,
                    e1: b - a,
                    e2: c - a,
                    normal: piece.normal.as_dvec3(),
                    piece: i as u32,
                    patch: piece.patch,
                    twinned: mesh.patches[piece.patch as usize].side != Side::OneSided,
                });
            }
        }
        let mut tracer = Self {
            triangles,
            nodes: Vec::new(),
            lift: (lift_fraction * mesh.scene_diagonal) as f64,
            rays: AtomicU64::new(0),
        };
        if !tracer.triangles.is_empty() {
            tracer.nodes.push(Node {
                lo: DVec3::ZERO,
                hi: DVec3::ZERO,
                first: 0,
                count: 0,
            });
            let n = tracer.triangles.len();
            tracer.build(0, 0, n);
        }
        tracer
    }

    /// Fills node `node` with triangles `start..end`, splitting while more than
    /// [`LEAF_SIZE`] remain.
    fn build(&mut self, node: usize, start: usize, end: usize) {
        let tris = &mut self.triangles[start..end];
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        let (mut clo, mut chi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for t in tris.iter() {
            for k in 0..3 {
                lo = lo.min(t.corner(k));
                hi = hi.max(t.corner(k));
            }
            clo = clo.min(t.centroid());
            chi = chi.max(t.centroid());
        }
        self.nodes[node].lo = lo;
        self.nodes[node].hi = hi;
        if tris.len() <= LEAF_SIZE {
            self.nodes[node].first = start as u32;
            self.nodes[node].count = tris.len() as u32;
            return;
        }
        let extent = chi - clo;
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        let mid = tris.len() / 2;
        tris.select_nth_unstable_by(mid, |a, b| {
            a.centroid()[axis].total_cmp(&b.centroid()[axis])
        });
        let first = self.nodes.len();
        let empty = self.nodes[node];
        self.nodes.push(empty);
        self.nodes.push(empty);
        self.nodes[node].first = first as u32;
        self.nodes[node].count = 0;
        self.build(first, start, start + mid);
        self.build(first + 1, start + mid, end);
    }

    /// Visits the triangles whose leaves' boxes the ray meets within
    /// (0, t_max); `visit` returns true to stop.
    fn traverse(
        &self,
        origin: DVec3,
        dir: DVec3,
        mut t_max: impl FnMut() -> f64,
        mut visit: impl FnMut(usize, &Triangle) -> bool,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let inv = dir.recip();
        // Depth-first; a median split halves the triangles per level, so the
        // stack never holds more than log2(count) + 2 nodes.
        let mut stack = [0usize; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top]];
            // Slab test. A NaN from 0·∞ (an origin on a slab with a zero
            // direction component) drops out: f64::min and max return the
            // other operand, so that axis constrains nothing. The relative and
            // absolute 1e-12 keep flat boxes (planar, axis-aligned triangles)
            // from being missed by rounding.
            let a = (node.lo - origin) * inv;
            let b = (node.hi - origin) * inv;
            let near = a.min(b).max_element().max(0.0);
            let far = a.max(b).min_element().min(t_max());
            if near > far * (1.0 + 1e-12) + 1e-12 {
                continue;
            }
            if node.count > 0 {
                let range = node.first as usize..(node.first + node.count) as usize;
                for i in range {
                    if visit(i, &self.triangles[i]) {
                        return;
                    }
                }
            } else {
                stack[top] = node.first as usize;
                stack[top + 1] = node.first as usize + 1;
                top += 2;
            }
        }
    }

    /// The first surface along `origin + t·direction` (unit direction) for t in
    /// (0, ∞).
    pub fn closest_hit(&self, origin: Vec3, direction: Vec3) -> Option<TracedHit> {
        self.rays.fetch_add(1, Ordering::Relaxed);
        let (o, d) = (origin.as_dvec3(), direction.as_dvec3());
        // The traversal reads the best distance so far to prune, while the
        // visitor updates it.
        let best = std::cell::Cell::new((f64::INFINITY, usize::MAX));
        self.traverse(
            o,
            d,
            || best.get().0,
            |i, t| {
                // A two-sided face's twins coincide: the ray sees the one
                // facing it, so the other is passed from behind.
                let hidden_twin = t.twinned && t.normal.dot(d) >= 0.0;
                if !hidden_twin
                    && let Some(s) = t.intersect(o, d)
                    && s > 0.0
                    && s < best.get().0
                {
                    best.set((s, i));
                }
                false
            },
        );
        let (s, i) = best.get();
        let tri = self.triangles.get(i)?;
        Some(TracedHit {
            t: s as f32,
            piece: tri.piece,
            patch: tri.patch,
            point: (o + d * s).as_vec3(),
            front: tri.normal.dot(d) < 0.0,
        })
    }

    /// Whether a surface of a patch other than `ignore_a` and `ignore_b` lies on
    /// the open segment from `from` to `to` (the end patches are ignored: a
    /// planar patch cannot block a segment ending on its front side).
    pub fn occluded(&self, from: Vec3, to: Vec3, ignore_a: u32, ignore_b: u32) -> bool {
        self.rays.fetch_add(1, Ordering::Relaxed);
        let (o, d) = (from.as_dvec3(), to.as_dvec3() - from.as_dvec3());
        if d.length_squared() == 0.0 {
            return false;
        }
        // Segment parameter in (0, 1); the last millionth is left out so that a
        // surface touching the end point (a wall beside a lamp) does not count.
        let end = 1.0 - 1e-6;
        let mut blocked = false;
        self.traverse(
            o,
            d,
            || end,
            |_, t| {
                if t.patch == ignore_a || t.patch == ignore_b {
                    return false;
                }
                blocked = t.intersect(o, d).is_some_and(|s| s > 0.0 && s < end);
                blocked
            },
        );
        blocked
    }

    /// Where a path that gathers at `x` on patch `patch` with normal `n` starts,
    /// and the normal of the piece it starts on: `x` moved [`START_INSET`] of the
    /// way to the centroid of the patch's nearest triangle that faces `n`, and
    /// lifted along that triangle's normal. None when no triangle of the patch
    /// faces `n`.
    pub fn start_point(&self, patch: u32, x: Vec3, n: Vec3) -> Option<Vec3> {
        let (xd, nd) = (x.as_dvec3(), n.as_dvec3());
        let nearest = self
            .triangles
            .iter()
            .filter(|t| t.patch == patch && t.normal.dot(nd) > 0.0)
            .map(|t| (t.distance(xd), t))
            .min_by(|a, b| a.0.total_cmp(&b.0))?
            .1;
        let start = xd + (nearest.centroid() - xd) * START_INSET + nearest.normal * self.lift;
        Some(start.as_vec3())
    }

    /// Rays cast since construction (or the last call).
    pub fn take_ray_count(&self) -> u64 {
        self.rays.swap(0, Ordering::Relaxed)
    }

    /// `x` lifted off its surface along normal `n` (unit).
    pub fn lifted(&self, x: Vec3, n: Vec3) -> Vec3 {
        (x.as_dvec3() + n.as_dvec3() * self.lift).as_vec3()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random;
    use crate::ray_caster::RayCaster;
    use crate::scene::Scene;
    use std::path::Path;

    fn cornell() -> Mesh {
        let s = Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.ron"))
            .unwrap();
        Mesh::build(&s, 0.1).unwrap()
    }

    /// Random rays from random points inside the Cornell box (some of them
    /// inside the blocks, so back faces are met too), in uniform directions.
    fn rays(count: u64) -> impl Iterator<Item = (Vec3, Vec3)> {
        (0..count).map(|k| {
            let (a, b) = random::unit_pair(5, &[k, 0]);
            let c = random::unit_f32(random::hash(5, &[k, 1]));
            let origin = Vec3::new(0.01 + 0.54 * a, 0.01 + 0.53 * b, 0.01 + 0.54 * c);
            let (u, v) = random::unit_pair(5, &[k, 2]);
            let z = 1.0 - 2.0 * u;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = 2.0 * std::f32::consts::PI * v;
            (origin, Vec3::new(r * phi.cos(), r * phi.sin(), z))
        })
    }

    /// Distance from `p` to the nearest edge of `piece`'s triangles, metres.
    fn edge_distance(mesh: &Mesh, piece: u32, p: Vec3) -> f32 {
        let pc = &mesh.pieces[piece as usize];
        let [a, b, c, d] = pc.corners;
        [(a, b), (b, c), (c, d), (d, a), (a, c)]
            .iter()
            .map(|&(u, v)| segment_distance(p.as_dvec3(), u.as_dvec3(), v.as_dvec3()) as f32)
            .fold(f32::INFINITY, f32::min)
    }

    #[test]
    fn agrees_with_the_solvers_caster_hit_for_hit() {
        let mesh = cornell();
        let caster = RayCaster::new(&mesh);
        let tracer = Tracer::new(&mesh, 1e-6);
        let (mut same, mut at_edges, mut missed, mut occlusion_checked) = (0, 0, 0, 0);
        let count = 20_000;
        for (o, d) in rays(count) {
            let ours = tracer.closest_hit(o, d);
            let theirs = caster.closest_hit(o, d, 0.0, f32::INFINITY);
            match (ours, theirs) {
                (Some(a), Some(b)) if a.piece == b.piece => {
                    // Same triangle: distances agree to f32 rounding of a
                    // metre-sized scene (the solver's caster is f32).
                    assert!((a.t - b.t).abs() < 1e-5, "{o} {d}: {a:?} vs {b:?}");
                    assert_eq!(a.front, b.front, "{o} {d}");
                    assert_eq!(a.patch, b.patch);
                    same += 1;
                }
                (Some(a), Some(b)) => {
                    // Different pieces only where the ray passes within f32
                    // rounding of an edge (both casters' slack admit both).
                    assert!((a.t - b.t).abs() < 1e-5, "{o} {d}: {a:?} vs {b:?}");
                    let gap = edge_distance(&mesh, a.piece, a.point)
                        .min(edge_distance(&mesh, b.piece, b.point));
                    assert!(gap < 1e-5, "{o} {d}: {a:?} vs {b:?}");
                    at_edges += 1;
                }
                (None, None) => missed += 1,
                (a, b) => panic!("{o} {d}: one caster hit, the other not: {a:?} vs {b:?}"),
            }
            // Occlusion of a segment towards a random point of the box, ignoring
            // nothing (u32::MAX is no patch).
            let (a, b) = random::unit_pair(6, &[occlusion_checked as u64]);
            let to = Vec3::new(0.02 + 0.52 * a, 0.02 + 0.52 * b, 0.3);
            assert_eq!(
                tracer.occluded(o, to, u32::MAX, u32::MAX),
                caster.occluded(o, to, u32::MAX, u32::MAX),
                "{o} → {to}"
            );
            occlusion_checked += 1;
        }
        assert_eq!(same + at_edges + missed, count as usize);
        // The box is open only at its front (z = 0): most rays from inside hit
        // something, and some leave.
        assert!(
            same > count as usize * 3 / 4 && missed > 0,
            "{same} hits, {missed} misses"
        );
        // Rays within 1e-5 m of an edge are a tiny fraction of random rays.
        assert!(at_edges < count as usize / 100, "{at_edges} at edges");
        assert_eq!(occlusion_checked, count as usize);
    }

    #[test]
    fn occlusion_ignores_the_end_patches_and_counts_both_sides() {
        let mesh = crate::mesh::tests_support::two_quads();
        let tracer = Tracer::new(&mesh, 1e-6);
        let (below, above) = (Vec3::new(0.5, 0.5, -1.0), Vec3::new(0.5, 0.5, 2.0));
        assert!(tracer.occluded(below, above, u32::MAX, u32::MAX));
        assert!(tracer.occluded(below, above, 0, u32::MAX));
        assert!(!tracer.occluded(below, above, 0, 1));
        // Beside the quads nothing is in the way.
        assert!(!tracer.occluded(Vec3::new(2.0, 0.5, -1.0), Vec3::new(2.0, 0.5, 2.0), 9, 9));
        // Straight up from below, the floor is met first, from its back.
        let hit = tracer.closest_hit(below, Vec3::Z).unwrap();
        assert_eq!(hit.patch, 0);
        assert!(!hit.front);
        assert!((hit.t - 1.0).abs() < 1e-6);
    }

    #[test]
    fn start_point_is_on_its_own_side_and_inside_its_own_patch() {
        let mesh = crate::mesh::tests_support::two_quads();
        let tracer = Tracer::new(&mesh, 1e-6);
        // A corner of the floor: moved inside, towards its triangle's centroid,
        // and above the floor by the lift (1e-6 of the diagonal √3).
        let p = tracer.start_point(0, Vec3::ZERO, Vec3::Z).unwrap();
        assert!(p.x > 0.0 && p.y > 0.0, "{p}");
        assert!((p.z - 1e-6 * 3f32.sqrt()).abs() < 1e-9, "{p}");
        // The floor does not face −z.
        assert_eq!(tracer.start_point(0, Vec3::ZERO, -Vec3::Z), None);
    }
}
