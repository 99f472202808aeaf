//! Source-to-vertex form factors by ray casting (Wallace, Elmquist & Haines 1989).
//!
//! For each receiver vertex x and each source cell k of the shooter:
//! ΔE(x) = Σ_k ΔB_k · F(x → cell_k) · V(x, y_k), one shadow ray to the cell's
//! jittered sample y_k giving the visibility V. Receivers are vertices, so nothing
//! is divided by a receiver's area and small elements facing a large shooter do not
//! blow up.
//!
//! ## The near-field rule
//! Wallace's disk estimate cosθs·cosθr·ΔA/(πr² + ΔA) reads 15–25 % low once the
//! sample spacing √ΔA is comparable to the distance r. So:
//! 1. a cell with r < [`SUBDIVIDE_RATIO`]·√ΔA is split into four, down to
//!    [`MAX_DEPTH`] levels (each sub-cell with its own sample, shadow ray and
//!    unshot radiosity), so visibility and radiosity are resolved near the receiver;
//! 2. a leaf cell's geometric factor is the exact point-to-polygon form factor
//!    (Lambert) when r < [`DISK_RATIO`]·√ΔA or when the far-field rule is
//!    [`FarFieldRule::Exact`]; otherwise Wallace's disk estimate.
//!
//! The exact rule is the default: measured on the closed-box furnace it is the one
//! that keeps Σ_j F = 1 (see docs/accuracy.md).

use super::{FormFactorEstimator, Shot, SourceCell};
use crate::lambert;
use crate::mesh::Mesh;
use crate::random;
use crate::ray_caster::RayCaster;
use crate::scene::FarFieldRule;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::f32::consts::PI;

/// A cell closer than this many √ΔA is subdivided.
pub const SUBDIVIDE_RATIO: f32 = 2.0;
/// Subdivision depth limit (4^3 = 64 sub-cells per cell at most).
pub const MAX_DEPTH: u32 = 3;
/// With the disk rule, leaf cells closer than this many √ΔA use the exact factor;
/// beyond it the disk estimate's bias, about ΔA/(πr²), is below 2 %.
pub const DISK_RATIO: f32 = 4.0;

/// The source-to-vertex estimator.
#[derive(Clone, Copy, Debug)]
pub struct SourceToVertex {
    /// Geometric factor for far cells.
    pub far_field: FarFieldRule,
}

/// One receiver point's evaluation of one shot: what every cell's
/// contribution is computed against.
struct Reception<'a> {
    estimator: &'a SourceToVertex,
    shot: &'a Shot,
    mesh: &'a Mesh,
    caster: &'a RayCaster,
    /// The receiver's evaluation point ([`Mesh::evaluation_point`]), metres.
    x: Vec3,
    /// Its unit normal.
    n: Vec3,
    /// The patch it lies on (ignored by its shadow rays).
    receiver: u32,
}

impl Reception<'_> {
    /// Irradiance (W·m⁻², RGB) at the receiver from one cell at subdivision
    /// `depth`, recursing into sub-cells near it. `grid` is the receiver's edge
    /// cache with the cell's place in its grid, for top-level cells only.
    fn cell_irradiance(
        &self,
        cell: &SourceCell,
        depth: u32,
        tally: &mut Tally,
        grid: Option<(&mut EdgeCache, usize, usize)>,
    ) -> Vec3 {
        let (x, n) = (self.x, self.n);
        let source_normal = self.mesh.pieces[cell.piece as usize].normal;
        // Lambertian surfaces radiate from their front side only.
        if source_normal.dot(x - cell.corners[0]) <= 0.0 {
            return Vec3::ZERO;
        }
        // Heights of the corners above the receiver's tangent plane, as the
        // clipping in `lambert` computes them.
        let above = cell.corners.map(|c| n.dot(c - x));
        if above.iter().all(|&h| h <= 0.0) {
            return Vec3::ZERO;
        }
        let d = cell.sample - x;
        let r2 = d.length_squared();
        if depth < MAX_DEPTH && r2 < SUBDIVIDE_RATIO * SUBDIVIDE_RATIO * cell.area {
            let mid = 0.5 * (cell.uv_min + cell.uv_max);
            let (lo, hi) = (cell.uv_min, cell.uv_max);
            let quads = [
                (lo, mid),
                (Vec2::new(mid.x, lo.y), Vec2::new(hi.x, mid.y)),
                (mid, hi),
                (Vec2::new(lo.x, mid.y), Vec2::new(mid.x, hi.y)),
            ];
            return quads
                .iter()
                .enumerate()
                .map(|(k, &(a, b))| {
                    let key = random::hash(cell.key, &[k as u64]);
                    let sub = self.shot.cell(self.mesh, cell.piece, a, b, key);
                    self.cell_irradiance(&sub, depth + 1, tally, None)
                })
                .sum();
        }
        let exact = self.estimator.far_field == FarFieldRule::Exact
            || r2 < DISK_RATIO * DISK_RATIO * cell.area;
        let factor = if exact {
            if above.iter().all(|&h| h >= 0.0) {
                // Wholly above the plane: clipping would change nothing.
                match grid {
                    Some((cache, i, j)) => cache.factor(x, n, &cell.corners, i, j),
                    None => lambert::unclipped_point_to_polygon(x, n, &cell.corners),
                }
            } else {
                lambert::point_to_polygon(x, n, &cell.corners)
            }
        } else {
            let r = r2.sqrt();
            let cos_r = n.dot(d) / r;
            let cos_s = -source_normal.dot(d) / r;
            if cos_r <= 0.0 || cos_s <= 0.0 {
                0.0
            } else {
                cos_r * cos_s * cell.area / (PI * r2 + cell.area)
            }
        };
        if factor <= 0.0 {
            return Vec3::ZERO;
        }
        // Aim the shadow ray at the sample, or at the visible part's centre when the
        // sample lies below the receiver's horizon.
        let target = if n.dot(d) > 0.0 {
            cell.sample
        } else {
            let mut clipped = [Vec3::ZERO; 8];
            let k = lambert::clip_to_hemisphere(x, n, &cell.corners, &mut clipped);
            if k < 3 {
                return Vec3::ZERO;
            }
            clipped[..k].iter().sum::<Vec3>() / k as f32
        };
        tally.rays += 1;
        tally.unoccluded += cell.radiosity * factor;
        if self
            .caster
            .occluded_uncounted(x, target, self.receiver, self.shot.patch)
        {
            return Vec3::ZERO;
        }
        cell.radiosity * factor
    }
}

/// What one receiver's evaluation of a shot counted besides its irradiance.
#[derive(Clone, Copy, Debug, Default)]
pub struct Tally {
    /// Shadow rays cast.
    pub rays: u64,
    /// The irradiance had every shadow ray been clear, W·m⁻² (RGB): with the
    /// delivered irradiance it gives the fraction of the shooter that is seen.
    pub unoccluded: Vec3,
}

/// One receiver's memo of the exact factor's edge terms over one cell grid.
///
/// Neighbouring cells of a [`super::CellGrid`] share corner points exactly, so
/// the unit directions from the receiver to the grid's nodes and the edge terms
/// of [`lambert::edge_term`] can be computed once and used by both cells of an
/// edge (with the sign flipped): about half the `atan2`s and a quarter of the
/// normalisations, with bit-identical sums. Entries are NaN until computed.
#[derive(Default)]
pub struct EdgeCache {
    cu: usize,
    /// Unit direction to node (i, j) at `j·(cu + 1) + i`.
    dirs: Vec<Vec3>,
    /// Term of edge (i, j) → (i + 1, j) at `j·cu + i`.
    along_u: Vec<f32>,
    /// Term of edge (i, j) → (i, j + 1) at `j·(cu + 1) + i`.
    along_v: Vec<f32>,
}

impl EdgeCache {
    fn reset(&mut self, cu: usize, cv: usize) {
        self.cu = cu;
        self.dirs.clear();
        self.dirs.resize((cu + 1) * (cv + 1), Vec3::NAN);
        self.along_u.clear();
        self.along_u.resize(cu * (cv + 1), f32::NAN);
        self.along_v.clear();
        self.along_v.resize((cu + 1) * cv, f32::NAN);
    }

    #[inline]
    fn dir(&mut self, x: Vec3, p: Vec3, i: usize, j: usize) -> Vec3 {
        let k = j * (self.cu + 1) + i;
        if self.dirs[k].x.is_nan() {
            self.dirs[k] = (p - x).normalize_or_zero();
        }
        self.dirs[k]
    }

    /// Term of the edge from node (i, j) at `a` to node (i + 1, j) at `b`.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn u_term(&mut self, x: Vec3, n: Vec3, a: Vec3, b: Vec3, i: usize, j: usize) -> f32 {
        let k = j * self.cu + i;
        if self.along_u[k].is_nan() {
            let (ra, rb) = (self.dir(x, a, i, j), self.dir(x, b, i + 1, j));
            self.along_u[k] = lambert::edge_term(n, ra, rb);
        }
        self.along_u[k]
    }

    /// Term of the edge from node (i, j) at `a` to node (i, j + 1) at `b`.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn v_term(&mut self, x: Vec3, n: Vec3, a: Vec3, b: Vec3, i: usize, j: usize) -> f32 {
        let k = j * (self.cu + 1) + i;
        if self.along_v[k].is_nan() {
            let (ra, rb) = (self.dir(x, a, i, j), self.dir(x, b, i, j + 1));
            self.along_v[k] = lambert::edge_term(n, ra, rb);
        }
        self.along_v[k]
    }

    /// [`lambert::unclipped_point_to_polygon`] of cell (i, j) with corners
    /// `c` = [p00, p10, p11, p01], summing its edges in the same order
    /// (p01→p00, p00→p10, p10→p11, p11→p01).
    fn factor(&mut self, x: Vec3, n: Vec3, c: &[Vec3; 4], i: usize, j: usize) -> f32 {
        let mut sum = 0.0f32;
        sum += -self.v_term(x, n, c[0], c[3], i, j);
        sum += self.u_term(x, n, c[0], c[1], i, j);
        sum += self.v_term(x, n, c[1], c[2], i + 1, j);
        sum += -self.u_term(x, n, c[3], c[2], i, j + 1);
        lambert::factor_from_sum(sum)
    }
}

/// Where vertex `v` receives ([`Mesh::evaluation_point`]), and the unit normal
/// there.
#[inline]
pub fn receiver_point(mesh: &Mesh, v: usize) -> (Vec3, Vec3) {
    let vertex = &mesh.vertices[v];
    let n = mesh.pieces[vertex.piece as usize].normal;
    (mesh.evaluation_point(vertex.piece, vertex.position), n)
}

impl SourceToVertex {
    /// Per receiver piece: whether `shot` can reach it at all — some of it lies in
    /// front of some source piece and some source piece lies above its plane.
    pub fn reachable(shot: &Shot, mesh: &Mesh) -> Vec<bool> {
        let shooter = &mesh.patches[shot.patch as usize];
        let source_pieces =
            &mesh.pieces[shooter.pieces.start as usize..shooter.pieces.end as usize];
        mesh.pieces
            .iter()
            .map(|rp| {
                rp.patch != shot.patch
                    && source_pieces.iter().any(|sp| {
                        rp.corners
                            .iter()
                            .any(|c| sp.normal.dot(*c - sp.corners[0]) > 0.0)
                            && sp
                                .corners
                                .iter()
                                .any(|c| rp.normal.dot(*c - rp.corners[0]) > 0.0)
                    })
            })
            .collect()
    }

    /// The irradiance (W·m⁻², RGB) `shot` delivers to vertex `v`, and the shadow
    /// rays it took; `reachable` from [`SourceToVertex::reachable`].
    pub fn vertex_irradiance(
        &self,
        shot: &Shot,
        mesh: &Mesh,
        caster: &RayCaster,
        reachable: &[bool],
        v: usize,
        cache: &mut EdgeCache,
    ) -> (Vec3, u64) {
        let vertex = &mesh.vertices[v];
        self.point_irradiance(
            shot,
            mesh,
            caster,
            reachable,
            vertex.piece,
            vertex.position,
            cache,
        )
    }

    /// [`SourceToVertex::vertex_irradiance`] at surface point `p` of `piece`,
    /// received where a vertex there would receive ([`Mesh::evaluation_point`]).
    #[allow(clippy::too_many_arguments)]
    pub fn point_irradiance(
        &self,
        shot: &Shot,
        mesh: &Mesh,
        caster: &RayCaster,
        reachable: &[bool],
        piece_index: u32,
        p: Vec3,
        cache: &mut EdgeCache,
    ) -> (Vec3, u64) {
        let (e, tally) = self.point_tally(shot, mesh, caster, reachable, piece_index, p, cache);
        (e, tally.rays)
    }

    /// [`SourceToVertex::point_irradiance`] with its [`Tally`]: the rays, and the
    /// irradiance the shot would deliver were nothing in the way.
    #[allow(clippy::too_many_arguments)]
    pub fn point_tally(
        &self,
        shot: &Shot,
        mesh: &Mesh,
        caster: &RayCaster,
        reachable: &[bool],
        piece_index: u32,
        p: Vec3,
        cache: &mut EdgeCache,
    ) -> (Vec3, Tally) {
        let mut tally = Tally::default();
        if !reachable[piece_index as usize] {
            return (Vec3::ZERO, tally);
        }
        let piece = &mesh.pieces[piece_index as usize];
        let reception = Reception {
            estimator: self,
            shot,
            mesh,
            caster,
            x: mesh.evaluation_point(piece_index, p),
            n: piece.normal,
            receiver: piece.patch,
        };
        // Cells in `shot.cells` order, so the sum is the same.
        let mut total = Vec3::ZERO;
        for g in &shot.grids {
            let (cu, cv) = (g.cu as usize, g.cv as usize);
            cache.reset(cu, cv);
            for j in 0..cv {
                for i in 0..cu {
                    let cell = &shot.cells[g.first_cell as usize + j * cu + i];
                    total += reception.cell_irradiance(cell, 0, &mut tally, Some((cache, i, j)));
                }
            }
        }
        (total, tally)
    }
}

impl FormFactorEstimator for SourceToVertex {
    fn distribute(&self, shot: &Shot, mesh: &Mesh, caster: &RayCaster, out: &mut [Vec3]) {
        let reachable = Self::reachable(shot, mesh);
        out.par_iter_mut()
            .enumerate()
            .for_each_init(EdgeCache::default, |cache, (vi, o)| {
                let (e, rays) = self.vertex_irradiance(shot, mesh, caster, &reachable, vi, cache);
                *o = e;
                // Rays are counted per vertex, not per ray: one shared atomic
                // counter per shadow ray is a contended cache line once several
                // threads shoot.
                if rays > 0 {
                    caster.count_rays(rays);
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::two_quads;

    #[test]
    fn shared_edge_terms_give_the_per_cell_factor_bit_for_bit() {
        let mesh = two_quads();
        let unshot = vec![Vec3::ZERO; mesh.vertices.len()];
        // Shoot from the ceiling (patch 1) at floor points.
        let shot = Shot::new(&mesh, 1, &unshot, false, 16, Default::default(), 3);
        let mut cache = EdgeCache::default();
        for v in 0..mesh.vertices.len() {
            if mesh.pieces[mesh.vertices[v].piece as usize].patch != 0 {
                continue;
            }
            let (x, n) = receiver_point(&mesh, v);
            for g in &shot.grids {
                let (cu, cv) = (g.cu as usize, g.cv as usize);
                cache.reset(cu, cv);
                for j in 0..cv {
                    for i in 0..cu {
                        let cell = &shot.cells[g.first_cell as usize + j * cu + i];
                        let shared = cache.factor(x, n, &cell.corners, i, j);
                        let alone = lambert::unclipped_point_to_polygon(x, n, &cell.corners);
                        assert!(alone > 0.0);
                        assert_eq!(shared.to_bits(), alone.to_bits(), "vertex {v} cell {i},{j}");
                    }
                }
            }
        }
    }
}
