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
    /// Base-grid stride of [`CoarseVisibility`]'s nodes in reflector shots
    /// (1: every vertex casts its own shadow rays).
    pub visibility_stride: u32,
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
        self.cell_outcome(cell, depth, tally, grid, None).0
    }

    /// [`Reception::cell_irradiance`] that takes the cell's visibility as
    /// `known` instead of casting its shadow ray (when the cell is not split
    /// for the near field here), and says what it found.
    fn cell_outcome(
        &self,
        cell: &SourceCell,
        depth: u32,
        tally: &mut Tally,
        grid: Option<(&mut EdgeCache, usize, usize)>,
        known: Option<bool>,
    ) -> (Vec3, Outcome) {
        let (x, n) = (self.x, self.n);
        let source_normal = self.mesh.pieces[cell.piece as usize].normal;
        // Lambertian surfaces radiate from their front side only.
        if source_normal.dot(x - cell.corners[0]) <= 0.0 {
            return (Vec3::ZERO, Outcome::NoContribution);
        }
        // Heights of the corners above the receiver's tangent plane, as the
        // clipping in `lambert` computes them.
        let above = cell.corners.map(|c| n.dot(c - x));
        if above.iter().all(|&h| h <= 0.0) {
            return (Vec3::ZERO, Outcome::NoContribution);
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
            let e = quads
                .iter()
                .enumerate()
                .map(|(k, &(a, b))| {
                    let key = random::hash(cell.key, &[k as u64]);
                    let sub = self.shot.cell(self.mesh, cell.piece, a, b, key);
                    self.cell_irradiance(&sub, depth + 1, tally, None)
                })
                .sum();
            return (e, Outcome::Subdivided);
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
            return (Vec3::ZERO, Outcome::NoContribution);
        }
        // Aim the shadow ray at the sample, or at the visible part's centre when the
        // sample lies below the receiver's horizon.
        let target = if n.dot(d) > 0.0 {
            cell.sample
        } else {
            let mut clipped = [Vec3::ZERO; 8];
            let k = lambert::clip_to_hemisphere(x, n, &cell.corners, &mut clipped);
            if k < 3 {
                return (Vec3::ZERO, Outcome::NoContribution);
            }
            clipped[..k].iter().sum::<Vec3>() / k as f32
        };
        tally.unoccluded += cell.radiosity * factor;
        let visible = match known {
            Some(v) => v,
            None => {
                tally.rays += 1;
                !self
                    .caster
                    .occluded_uncounted(x, target, self.receiver, self.shot.patch)
            }
        };
        if visible {
            (cell.radiosity * factor, Outcome::Visible)
        } else {
            (Vec3::ZERO, Outcome::Blocked)
        }
    }
}

/// What a receiver found of one top-level source cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Outcome {
    /// Behind the cell, or the cell below its horizon: no shadow ray.
    NoContribution,
    /// Split into sub-cells for the near field.
    Subdivided,
    /// Its shadow ray reached the cell.
    Visible,
    /// Its shadow ray was blocked.
    Blocked,
}

impl Outcome {
    /// The visibility four receivers around a point agree on, if they all
    /// cast a ray and found the same.
    fn agreed(corners: [Outcome; 4]) -> Option<bool> {
        match corners {
            [
                Outcome::Visible,
                Outcome::Visible,
                Outcome::Visible,
                Outcome::Visible,
            ] => Some(true),
            [
                Outcome::Blocked,
                Outcome::Blocked,
                Outcome::Blocked,
                Outcome::Blocked,
            ] => Some(false),
            _ => None,
        }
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
    /// Per receiver piece: whether `shot` can reach it at all — no enclosure
    /// ([`crate::mesh::enclosure`]) has the two on opposite sides, some of it
    /// lies in front of some source piece and some source piece lies above its
    /// plane.
    pub fn reachable(shot: &Shot, mesh: &Mesh) -> Vec<bool> {
        let shooter = &mesh.patches[shot.patch as usize];
        let source_pieces =
            &mesh.pieces[shooter.pieces.start as usize..shooter.pieces.end as usize];
        let regions = mesh.enclosures.shooter(mesh, shot.patch);
        mesh.pieces
            .iter()
            .enumerate()
            .map(|(ri, rp)| {
                rp.patch != shot.patch
                    && mesh.enclosures.reaches(&regions, ri)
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
        let total = self.evaluate(
            shot,
            mesh,
            caster,
            piece_index,
            p,
            cache,
            &mut tally,
            &[],
            None,
        );
        (total, tally)
    }

    /// The irradiance of `shot` at surface point `p` of `piece_index`, every
    /// top-level cell in `shot.cells` order (so the sum is always the same).
    /// Cell k's visibility is `known[k]` where that is `Some` (no shadow ray);
    /// `outcomes`, when given, receives what each cell found.
    #[allow(clippy::too_many_arguments)]
    fn evaluate(
        &self,
        shot: &Shot,
        mesh: &Mesh,
        caster: &RayCaster,
        piece_index: u32,
        p: Vec3,
        cache: &mut EdgeCache,
        tally: &mut Tally,
        known: &[Option<bool>],
        mut outcomes: Option<&mut Vec<Outcome>>,
    ) -> Vec3 {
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
        if let Some(o) = outcomes.as_deref_mut() {
            o.clear();
        }
        let mut total = Vec3::ZERO;
        for g in &shot.grids {
            let (cu, cv) = (g.cu as usize, g.cv as usize);
            cache.reset(cu, cv);
            for j in 0..cv {
                for i in 0..cu {
                    let k = g.first_cell as usize + j * cu + i;
                    let hint = known.get(k).copied().flatten();
                    let (e, outcome) =
                        reception.cell_outcome(&shot.cells[k], 0, tally, Some((cache, i, j)), hint);
                    total += e;
                    if let Some(o) = outcomes.as_deref_mut() {
                        o.push(outcome);
                    }
                }
            }
        }
        total
    }
}

/// Base-grid nodes at which a shot is evaluated with every shadow ray, along
/// one side of `n` cells: every `stride`-th node and the last.
fn coarse_nodes(n: u32, stride: u32) -> Vec<u32> {
    let mut nodes: Vec<u32> = (0..=n).step_by(stride as usize).collect();
    if *nodes.last().expect("0 is a node") != n {
        nodes.push(n);
    }
    nodes
}

/// Visibility shared by neighbouring receivers: a shot is evaluated with every
/// shadow ray at the coarse nodes of each receiving piece's base grid
/// ([`coarse_nodes`]), and at every other vertex a source cell takes the
/// visibility its block's four coarse corners agree on, casting a ray only
/// where they disagree (a shadow edge crosses the block), where one of them
/// did not see the cell, or where the cell is split for the near field.
struct CoarseVisibility {
    stride: u32,
    /// Per piece: its coarse nodes, or `None` when the shot cannot reach it.
    pieces: Vec<Option<CoarseNodes>>,
    /// Per coarse node: the outcome of every top-level cell.
    outcomes: Vec<Vec<Outcome>>,
}

/// The coarse nodes of one piece.
struct CoarseNodes {
    /// Base-grid node indices along u.
    u: Vec<u32>,
    /// Base-grid node indices along v.
    v: Vec<u32>,
    /// Index in [`CoarseVisibility::outcomes`] of node (u[0], v[0]); the
    /// piece's nodes follow row by row.
    first: usize,
}

impl CoarseVisibility {
    /// The known visibility of every top-level cell at a vertex of `piece` with
    /// base-grid parameters `uv`, written into `known`.
    fn known_at(
        &self,
        piece: &crate::mesh::Piece,
        index: u32,
        uv: Vec2,
        known: &mut Vec<Option<bool>>,
    ) {
        known.clear();
        let Some(CoarseNodes {
            u: us,
            v: vs,
            first,
        }) = &self.pieces[index as usize]
        else {
            return;
        };
        let block = |g: f32, nodes: &[u32]| {
            ((g / self.stride as f32).floor().max(0.0) as usize).min(nodes.len() - 2)
        };
        let (bi, bj) = (
            block(uv.x * piece.nu as f32, us),
            block(uv.y * piece.nv as f32, vs),
        );
        let at = |i: usize, j: usize| &self.outcomes[first + j * us.len() + i];
        let corners = [
            at(bi, bj),
            at(bi + 1, bj),
            at(bi + 1, bj + 1),
            at(bi, bj + 1),
        ];
        let cells = corners[0].len();
        known.extend((0..cells).map(|k| Outcome::agreed(corners.map(|c| c[k]))));
    }
}

impl FormFactorEstimator for SourceToVertex {
    fn distribute(&self, shot: &Shot, mesh: &Mesh, caster: &RayCaster, out: &mut [Vec3]) {
        let reachable = Self::reachable(shot, mesh);
        // An emitter's shot keeps a ray per vertex and cell: it makes the
        // sharpest shadows, and most of the light.
        let emitter = mesh.patches[shot.patch as usize].emission.max_element() > 0.0;
        if self.visibility_stride > 1 && !emitter {
            return self.distribute_coarse(shot, mesh, caster, &reachable, out);
        }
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

impl SourceToVertex {
    /// [`FormFactorEstimator::distribute`] with [`CoarseVisibility`].
    fn distribute_coarse(
        &self,
        shot: &Shot,
        mesh: &Mesh,
        caster: &RayCaster,
        reachable: &[bool],
        out: &mut [Vec3],
    ) {
        let stride = self.visibility_stride;
        // The coarse nodes of every reachable piece, evaluated with every ray.
        let mut pieces = Vec::with_capacity(mesh.pieces.len());
        let mut nodes = Vec::new();
        for (index, piece) in mesh.pieces.iter().enumerate() {
            if !reachable[index] {
                pieces.push(None);
                continue;
            }
            let (us, vs) = (
                coarse_nodes(piece.nu, stride),
                coarse_nodes(piece.nv, stride),
            );
            let first = nodes.len();
            for &j in &vs {
                for &i in &us {
                    nodes.push((index as u32, piece.vertex(i, j)));
                }
            }
            pieces.push(Some(CoarseNodes {
                u: us,
                v: vs,
                first,
            }));
        }
        let evaluated: Vec<(u32, Vec3, Vec<Outcome>, u64)> = nodes
            .par_iter()
            .map_init(EdgeCache::default, |cache, &(piece, v)| {
                let mut tally = Tally::default();
                let mut outcomes = Vec::new();
                let p = mesh.vertices[v as usize].position;
                let e = self.evaluate(
                    shot,
                    mesh,
                    caster,
                    piece,
                    p,
                    cache,
                    &mut tally,
                    &[],
                    Some(&mut outcomes),
                );
                (v, e, outcomes, tally.rays)
            })
            .collect();
        let mut coarse = vec![false; out.len()];
        let mut outcomes = Vec::with_capacity(evaluated.len());
        let mut rays = 0;
        for (v, e, o, r) in evaluated {
            out[v as usize] = e;
            coarse[v as usize] = true;
            outcomes.push(o);
            rays += r;
        }
        caster.count_rays(rays);
        let grid = CoarseVisibility {
            stride,
            pieces,
            outcomes,
        };
        // Every other vertex, reusing the coarse nodes' visibility.
        out.par_iter_mut()
            .enumerate()
            .filter(|(v, _)| !coarse[*v])
            .for_each_init(
                || (EdgeCache::default(), Vec::new()),
                |(cache, known), (v, o)| {
                    let vertex = &mesh.vertices[v];
                    if !reachable[vertex.piece as usize] {
                        *o = Vec3::ZERO;
                        return;
                    }
                    let piece = &mesh.pieces[vertex.piece as usize];
                    grid.known_at(
                        piece,
                        vertex.piece,
                        piece.node_parameters(vertex.node),
                        known,
                    );
                    let mut tally = Tally::default();
                    *o = self.evaluate(
                        shot,
                        mesh,
                        caster,
                        vertex.piece,
                        vertex.position,
                        cache,
                        &mut tally,
                        known,
                        None,
                    );
                    if tally.rays > 0 {
                        caster.count_rays(tally.rays);
                    }
                },
            );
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
        let shot = Shot::new(&mesh, 1, &unshot, &[], false, 16, Default::default(), 3);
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

    /// A reflector shot from the floor of a room (a box seen from inside; its
    /// lamp hangs outside, above the ceiling, so that it is in no ray's way),
    /// with and without a block standing on the floor, at visibility stride
    /// `stride`: per-vertex irradiance and the shadow rays cast.
    fn floor_shot(block: bool, stride: u32) -> (Vec<Vec3>, u64) {
        let block = if block {
            r#"(name: "block", shape: Box(min: (0.8, 0, 0.8), max: (1.2, 0.6, 1.2)), material: "m"),"#
        } else {
            ""
        };
        let mesh = Mesh::build(
            &crate::mesh::tests_support::scene(&format!(
                r#"(
            materials: {{ "m": (reflectance: (0.5, 0.5, 0.5)), "lamp": (reflectance: (0, 0, 0), emission: (1, 1, 1)) }},
            objects: [
                (name: "room", shape: Box(min: (0, 0, 0), max: (2, 2, 2), inward: true), material: "m"),
                {block}
                (name: "lamp", shape: Quad([(0.9, 2.5, 0.9), (1.1, 2.5, 0.9), (1.1, 2.5, 1.1), (0.9, 2.5, 1.1)]), material: "lamp"),
            ],
        )"#
            )),
            0.1,
        )
        .unwrap();
        let caster = RayCaster::new(&mesh);
        let floor = mesh
            .patches
            .iter()
            .position(|p| p.area > 3.9 && mesh.pieces[p.pieces.start as usize].normal.y > 0.9)
            .unwrap() as u32;
        let unshot = vec![Vec3::ONE; mesh.vertices.len()];
        let shot = Shot::new(&mesh, floor, &unshot, &[], false, 64, Default::default(), 5);
        let estimator = SourceToVertex {
            far_field: FarFieldRule::Exact,
            visibility_stride: stride,
        };
        let mut out = vec![Vec3::ZERO; mesh.vertices.len()];
        caster.take_ray_count();
        estimator.distribute(&shot, &mesh, &caster, &mut out);
        (out, caster.take_ray_count())
    }

    #[test]
    fn reused_visibility_is_exact_where_nothing_is_in_the_way_and_casts_fewer_rays() {
        let (every, rays_every) = floor_shot(false, 1);
        let (coarse, rays_coarse) = floor_shot(false, 4);
        // An empty room: every shadow ray is clear, so the vertices between
        // the coarse nodes take the same visibility and the same factors.
        for (v, (a, b)) in every.iter().zip(&coarse).enumerate() {
            assert_eq!(
                a.to_array().map(f32::to_bits),
                b.to_array().map(f32::to_bits),
                "vertex {v}"
            );
        }
        assert!(
            rays_coarse * 4 < rays_every,
            "{rays_coarse} rays with stride 4 against {rays_every}"
        );
    }

    #[test]
    fn reused_visibility_casts_where_a_shadow_edge_crosses_a_block() {
        let (every, _) = floor_shot(true, 1);
        let (coarse, rays) = floor_shot(true, 4);
        let (_, rays_empty) = floor_shot(false, 4);
        // With a block in the room, vertices whose coarse corners disagree
        // about a cell cast its ray; the rest take the corners' visibility. The
        // irradiance summed over the walls and ceiling moves by the cells whose
        // shadow falls between four corners that all miss it: bounded here by
        // 1 % (the block's shadows are wider than a 0.4 m coarse block).
        let (a, b): (f32, f32) = (
            every.iter().map(|e| e.x).sum(),
            coarse.iter().map(|e| e.x).sum(),
        );
        assert!((a - b).abs() < 0.01 * a, "{a} against {b}");
        // Where the block's shadow edges cross a coarse block, its vertices
        // cast their own rays: more than in the empty room (where only the
        // cells below some vertex's horizon are cast).
        assert!(
            rays > rays_empty,
            "{rays} rays with the block, {rays_empty} without"
        );
    }
}
