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
//!    [`FarFieldRule::Exact`]; with [`FarFieldRule::Disk`], Wallace's disk
//!    estimate beyond; with [`FarFieldRule::Gauss`] (the default), the exact
//!    factor within [`GAUSS_RATIO`] of the cell's longest edges and the point
//!    kernel integrated by a 2 × 2 Gauss rule beyond.
//!
//! The exact factor near and Gauss's rule far is the default: on the
//! closed-box furnace the exact factor is what keeps Σ_j F = 1 (see
//! docs/accuracy.md), and beyond 6 longest edges the Gauss rule matches it
//! to 2·10⁻⁴ (6·10⁻⁴ for a sliver) for a fifth of its cost (four kernel values against the `atan2`s and
//! normalisations of four edges); most of a receiver's cells are far.

use super::{FormFactorEstimator, Shot, SourceCell};
use crate::lambert;
use crate::mesh::{BilinearJacobian, Mesh, Piece, RECEIVER_LIFT};
use crate::ray_caster::{OccluderList, RayCaster};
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

/// With [`FarFieldRule::Gauss`], leaf cells at least this many times their
/// longest edge away take the 2 × 2 Gauss rule of the point kernel
/// ([`gauss_factor`]) in place of the exact factor. The rule's relative
/// error falls as (edge/r)⁴; at 6 it is below 2·10⁻⁴ for quads of any
/// orientation and 6·10⁻⁴ for a fan's slivers, whose error falls only as
/// (edge/r)³ (unit test against an f64 reference). Measured
/// against the longest edge, not √ΔA: a disk's fan of thin triangles has
/// cells far longer than their area says.
pub const GAUSS_RATIO: f32 = 6.0;

/// The 2 × 2 Gauss rule over the parameters of the planar bilinear quad
/// `c` = [p00, p10, p11, p01]: its four points and their weights, each ¼ of
/// the map's Jacobian (m²) divided by π, so that Σ wᵢ·cos θx·cos θy/rᵢ² is
/// the form factor from a point to the quad. The rule integrates polynomials
/// to degree 3 exactly; the kernel's fourth derivatives set its error,
/// O((size/r)⁴).
pub fn gauss_rule(c: &[Vec3; 4]) -> GaussRule {
    const G: [f32; 2] = GAUSS_NODES;
    let jacobian = BilinearJacobian::of(c);
    let mut rule = GaussRule {
        points: [Vec3::ZERO; 4],
        weights: [0.0; 4],
    };
    for (k, (u, v)) in [(G[0], G[0]), (G[1], G[0]), (G[0], G[1]), (G[1], G[1])]
        .into_iter()
        .enumerate()
    {
        rule.points[k] =
            (1.0 - v) * ((1.0 - u) * c[0] + u * c[1]) + v * ((1.0 - u) * c[3] + u * c[2]);
        rule.weights[k] = jacobian.area_scale(u, v) / (4.0 * PI);
    }
    rule
}

/// (1 ∓ 1/√3)/2: the two-point Gauss–Legendre nodes on [0, 1]. Point k of
/// [`gauss_rule`] sits at (`GAUSS_NODES[k % 2]`, `GAUSS_NODES[k / 2]`).
pub const GAUSS_NODES: [f32; 2] = [0.211_324_87, 0.788_675_1];

/// What the departure of a cell's radiosity from its mean adds at receiver
/// `x` (unit normal `n`), W·m⁻²: Σ wᵢ·kᵢ·spreadᵢ over its [`gauss_rule`]
/// ([`SourceCell::spread`]). For a cell above x's tangent plane, to within
/// the receiver's lift off its surface (points below it count nothing).
#[inline]
fn spread_irradiance(x: Vec3, n: Vec3, nc: Vec3, rule: &GaussRule, spread: &[Vec3; 4]) -> Vec3 {
    let mut sum = Vec3::ZERO;
    for ((y, w), s) in rule.points.iter().zip(&rule.weights).zip(spread) {
        let d = *y - x;
        let r2 = d.length_squared();
        sum += (w * (n.dot(d).max(0.0) * (-nc.dot(d)).max(0.0)) / (r2 * r2)) * *s;
    }
    sum
}

/// A cell's 2 × 2 Gauss points (world space) and their weights (m² / π):
/// the far-field factor is Σ w·cos θx·cos θy/r² ([`gauss_factor`]).
#[derive(Clone, Copy, Debug)]
pub struct GaussRule {
    /// The four points.
    pub points: [Vec3; 4],
    /// Their weights.
    pub weights: [f32; 4],
}

/// The form factor from receiver point `x` (unit normal `n`) to a planar
/// cell with unit normal `nc`, by its [`gauss_rule`] of the point-to-point
/// kernel cos θx·cos θy/(π r²). For a cell wholly above x's tangent plane,
/// x in front of it and far from it compared with its size.
#[inline]
pub fn gauss_factor(x: Vec3, n: Vec3, nc: Vec3, rule: &GaussRule) -> f32 {
    let mut sum = 0.0f32;
    for (y, w) in rule.points.iter().zip(&rule.weights) {
        let d = *y - x;
        let r2 = d.length_squared();
        sum += w * (n.dot(d).max(0.0) * (-nc.dot(d)).max(0.0)) / (r2 * r2);
    }
    sum
}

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
    /// The triangles that can block its rays to the shooter piece being
    /// evaluated, when the scene is small enough to list them
    /// ([`RayCaster::occluders_in_pyramid`]); `None`: ask the BVH.
    occluders: Option<OccluderList>,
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
        // Lambertian surfaces radiate from their front side only: the
        // cell's own, beyond its twist (by the piece's mean plane a third of
        // the Cornell box's red light was lost along its twisted edge).
        if !lambert::radiates_towards(&cell.corners, source_normal, x) {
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
            let e = self
                .shot
                .quarters(self.mesh, cell)
                .iter()
                .map(|sub| self.cell_irradiance(sub, depth + 1, tally, None))
                .sum();
            return (e, Outcome::Subdivided);
        }
        let exact = self.estimator.far_field != FarFieldRule::Disk
            || r2 < DISK_RATIO * DISK_RATIO * cell.area;
        let wholly_above = above.iter().all(|&h| h >= 0.0);
        let factor = if exact {
            if wholly_above
                && self.estimator.far_field == FarFieldRule::Gauss
                && r2 >= GAUSS_RATIO * GAUSS_RATIO * cell.longest_edge2
            {
                // Top-level cells carry their rule; a near-field sub-cell
                // (rarely this far) makes its own.
                let rule = cell.gauss.unwrap_or_else(|| gauss_rule(&cell.corners));
                gauss_factor(x, n, source_normal, &rule)
            } else if wholly_above {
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
        // The cell's linear part, where its Gauss points resolve the kernel:
        // beyond the near field (a leaf of the deepest level may be nearer)
        // and with the cell above the horizon. "Above" allows for the
        // receiver's lift off its surface: a wall's cells that end on the
        // ceiling's plane lie that little below a ceiling receiver's
        // horizon, and skipping their linear part there lost 1 % of what
        // a wall lit from above sends to the ceiling (its light, and the
        // ceiling's kernel, both rise from the crease).
        let lift = 2.0 * RECEIVER_LIFT * self.mesh.scene_diagonal;
        let mut e = cell.radiosity * factor;
        if above.iter().all(|&h| h >= -lift)
            && r2 >= SUBDIVIDE_RATIO * SUBDIVIDE_RATIO * cell.area
            && cell.spread != [Vec3::ZERO; 4]
        {
            let rule = cell.gauss.unwrap_or_else(|| gauss_rule(&cell.corners));
            e += spread_irradiance(x, n, source_normal, &rule, &cell.spread);
        }
        tally.unoccluded += e;
        let visible = match known {
            Some(v) => v,
            None => {
                tally.rays += 1;
                match &self.occluders {
                    Some(list) => !self.caster.occluded_among(list, x, target),
                    None => {
                        !self
                            .caster
                            .occluded_uncounted(x, target, self.receiver, self.shot.patch)
                    }
                }
            }
        };
        if visible {
            (e, Outcome::Visible)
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
        let mut reception = Reception {
            estimator: self,
            shot,
            mesh,
            caster,
            x: mesh.evaluation_point(piece_index, p),
            n: piece.normal,
            receiver: piece.patch,
            occluders: None,
        };
        if let Some(o) = outcomes.as_deref_mut() {
            o.clear();
        }
        let mut total = Vec3::ZERO;
        for g in &shot.grids {
            // Every shadow ray to this grid runs from x to a point of its
            // piece (a sample, or the centre of a part above x's horizon),
            // so inside the pyramid from x to the piece.
            let Some(first) = shot.cells.get(g.first_cell as usize) else {
                continue;
            };
            let source = &mesh.pieces[first.piece as usize];
            let (cu, cv) = (g.cu as usize, g.cv as usize);
            if on_or_behind_flat(source, reception.x) {
                // Nothing to receive, and its cells, their corners rounded
                // an ulp off the plane, would each read a rounding's worth
                // of factor along rays grazing whatever else lies in it.
                if let Some(o) = outcomes.as_deref_mut() {
                    o.extend(std::iter::repeat_n(Outcome::NoContribution, cu * cv));
                }
                continue;
            }
            let corners = &source.corners;
            reception.occluders =
                caster.occluders_in_pyramid(reception.x, corners, [piece.patch, shot.patch]);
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

/// Whether `x` lies on or behind the plane of `piece` (its Newell normal
/// through its centre: height ≤ 0, no tolerance) and the piece is flat (its
/// corners within f32 rounding of that plane: four ulps of the largest
/// coordinate). A receiver on an edge is moved square to the edge
/// (`Mesh::evaluation_point`), so it can lie exactly in the plane of another
/// face that ends on that line (a block's face in line with the wall vertex
/// at its end). A point in front by any margin, however small, is left to
/// the cells: a small piece's edge vertex is moved less than f32 rounding
/// off a neighbour's plane, and still sees it; and so is a twisted piece
/// (`lambert::radiates_towards`).
fn on_or_behind_flat(piece: &Piece, x: Vec3) -> bool {
    let c = &piece.corners;
    let centre = 0.25 * (c[0] + c[1] + c[2] + c[3]);
    let scale = c.iter().fold(x.abs(), |m, p| m.max(p.abs())).max_element();
    let rounding = 4.0 * f32::EPSILON * scale;
    let n = piece.normal;
    let flat = c.iter().all(|&p| n.dot(p - centre).abs() <= rounding);
    flat && n.dot(x - centre) <= 0.0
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
    use crate::random;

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

    /// The room of [`floor_shot`], its caster and its floor's patch.
    fn room_and_floor(block: bool) -> (Mesh, RayCaster, u32) {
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
        (mesh, caster, floor)
    }

    /// A reflector shot from the floor of a room (a box seen from inside; its
    /// lamp hangs outside, above the ceiling, so that it is in no ray's way),
    /// with and without a block standing on the floor, at visibility stride
    /// `stride`: per-vertex irradiance and the shadow rays cast.
    fn floor_shot(block: bool, stride: u32) -> (Vec<Vec3>, u64) {
        let (mesh, caster, floor) = room_and_floor(block);
        let unshot = vec![Vec3::ONE; mesh.vertices.len()];
        let shot = Shot::new(&mesh, floor, &unshot, &[], false, 64, Default::default(), 5);
        distributed(&shot, &mesh, &caster, stride)
    }

    /// A receiver in the plane of a flat source piece (a wall's edge vertex
    /// in line with a block's face) or behind it receives nothing from it;
    /// in front by any margin, it is left to the cells; a twisted piece
    /// always is.
    #[test]
    fn a_receiver_on_a_flat_sources_plane_is_skipped() {
        let (mesh, _, _) = room_and_floor(true);
        let face = mesh
            .pieces
            .iter()
            .find(|p| p.normal.z < -0.99 && p.corners.iter().all(|c| c.z == 0.8))
            .expect("the block's face z = 0.8");
        assert!(on_or_behind_flat(
            face,
            Vec3::new(3.774_917e-6, 1.999_898_1, 0.8)
        ));
        assert!(on_or_behind_flat(face, Vec3::new(0.3, 1.7, 0.9)));
        assert!(!on_or_behind_flat(face, Vec3::new(0.3, 1.7, 0.8 - 1e-5)));
        // In front by less than rounding (the edge vertex of a 1 cm piece
        // beside the face) is still in front.
        assert!(!on_or_behind_flat(face, Vec3::new(0.3, 1.7, 0.8 - 1e-7)));
        let mut twisted = face.clone();
        twisted.corners[2].z += 0.01;
        assert!(!on_or_behind_flat(&twisted, Vec3::new(0.3, 1.7, 0.8)));
    }

    /// Occluder lists change which code answers a shadow ray, never the
    /// answer: a room with a block, every shot (the lamp above the ceiling,
    /// the floor, a wall, the block's top) distributed with the lists and
    /// with every ray through the BVH gives the same irradiance bit for bit
    /// and the same ray count, and the block's shadow is there to find.
    #[test]
    fn occluder_lists_give_the_bvhs_answers_bit_for_bit() {
        let (mesh, caster, floor) = room_and_floor(true);
        let bvh_only = RayCaster::new(&mesh).without_occluder_lists();
        let unshot = vec![Vec3::ONE; mesh.vertices.len()];
        let estimator = SourceToVertex {
            far_field: FarFieldRule::Gauss,
            visibility_stride: 1,
        };
        let mut blocked_somewhere = false;
        let shooters = [
            floor,
            1,
            mesh.patches.len() as u32 - 1,
            mesh.patches.len() as u32 - 3,
        ];
        for patch in shooters {
            let shot = Shot::new(&mesh, patch, &unshot, &[], false, 64, Default::default(), 3);
            let (mut a, mut b) = (
                vec![Vec3::ZERO; mesh.vertices.len()],
                vec![Vec3::ZERO; mesh.vertices.len()],
            );
            caster.take_ray_count();
            estimator.distribute(&shot, &mesh, &caster, &mut a);
            bvh_only.take_ray_count();
            estimator.distribute(&shot, &mesh, &bvh_only, &mut b);
            assert_eq!(
                caster.take_ray_count(),
                bvh_only.take_ray_count(),
                "shooter {patch}"
            );
            for (v, (x, y)) in a.iter().zip(&b).enumerate() {
                assert_eq!(
                    x.to_array().map(f32::to_bits),
                    y.to_array().map(f32::to_bits),
                    "shooter {patch}, vertex {v}"
                );
            }
            // The lists' own answers include blocked rays: some vertex gets
            // less than its unoccluded share.
            let reachable = SourceToVertex::reachable(&shot, &mesh);
            let mut cache = EdgeCache::default();
            for vertex in &mesh.vertices {
                let (e, tally) = estimator.point_tally(
                    &shot,
                    &mesh,
                    &caster,
                    &reachable,
                    vertex.piece,
                    vertex.position,
                    &mut cache,
                );
                blocked_somewhere |= e.x < 0.99 * tally.unoccluded.x;
            }
        }
        assert!(blocked_somewhere, "the block's shadow was not found");
        // And the lists were in use: this scene is small enough for them.
        let corners = &mesh.pieces[0].corners;
        let apex = Vec3::new(1.0, 1.0, 1.0);
        assert!(
            caster
                .occluders_in_pyramid(apex, corners, [u32::MAX; 2])
                .is_some()
        );
        assert!(
            bvh_only
                .occluders_in_pyramid(apex, corners, [u32::MAX; 2])
                .is_none()
        );
    }

    /// `shot` distributed at visibility stride `stride` with the exact rule:
    /// per-vertex irradiance and the shadow rays counted.
    fn distributed(shot: &Shot, mesh: &Mesh, caster: &RayCaster, stride: u32) -> (Vec<Vec3>, u64) {
        let mut out = vec![Vec3::ZERO; mesh.vertices.len()];
        caster.take_ray_count();
        SourceToVertex {
            far_field: FarFieldRule::Exact,
            visibility_stride: stride,
        }
        .distribute(shot, mesh, caster, &mut out);
        (out, caster.take_ray_count())
    }

    /// The rays the coarse nodes (at `stride`) of the pieces `shot` reaches
    /// cast, each as that vertex alone casts them (`alone`, per vertex).
    fn coarse_node_rays(mesh: &Mesh, reachable: &[bool], alone: &[u64], stride: u32) -> u64 {
        let mut rays = 0;
        for (k, piece) in mesh.pieces.iter().enumerate() {
            if !reachable[k] {
                continue;
            }
            for j in coarse_nodes(piece.nv, stride) {
                for i in coarse_nodes(piece.nu, stride) {
                    rays += alone[piece.vertex(i, j) as usize];
                }
            }
        }
        rays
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

    /// The Gauss rule beyond [`GAUSS_RATIO`] longest edges against the f64
    /// exact factor: square, skewed, trapezoidal and sliver cells, facing,
    /// tilted and seen edge-on, all wholly above the receiver's plane. The
    /// bounds are the rule's own error at the ratio: 2·10⁻⁴ for quads, whose
    /// error is (1/6)⁴ × the kernel's fourth-derivative constant (measured
    /// 1.9·10⁻⁴), and 6·10⁻⁴ for the sliver, whose Jacobian vanishes at the
    /// apex and leaves a third-order term (measured 5.5·10⁻⁴). At half the
    /// ratio the error must be several times larger (why near cells keep the
    /// exact factor).
    #[test]
    fn the_gauss_rule_matches_the_exact_factor_beyond_its_ratio() {
        let cells: [[Vec3; 4]; 4] = [
            [
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(0.1, 0.0, 0.0),
                Vec3::new(0.1, 0.1, 0.0),
                Vec3::new(0.0, 0.1, 0.0),
            ],
            [
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(0.12, 0.0, 0.0),
                Vec3::new(0.16, 0.08, 0.0),
                Vec3::new(0.04, 0.08, 0.0),
            ],
            [
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(0.14, 0.0, 0.0),
                Vec3::new(0.1, 0.07, 0.0),
                Vec3::new(0.03, 0.07, 0.0),
            ],
            // A sliver of a disk's fan (a triangle piece's cell: two corners
            // at its apex): its area understates its length 15-fold.
            [
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(0.3, 0.01, 0.0),
                Vec3::new(0.3, -0.01, 0.0),
            ],
        ];
        // Receivers below the cells (the cells face −z), normals towards them.
        let directions = [
            Vec3::new(0.0, 0.0, -1.0),
            Vec3::new(0.5, 0.2, -1.0).normalize(),
            Vec3::new(-0.9, 0.3, -0.4).normalize(),
        ];
        let normals = [
            Vec3::Z,
            Vec3::new(0.3, -0.2, 1.0).normalize(),
            Vec3::new(0.8, 0.0, 0.6).normalize(),
        ];
        // Worst relative error at the ratio over the regular cells, over the
        // sliver, and over all at half the ratio.
        let (mut worst_regular, mut worst_sliver, mut worst_near) = (0.0f64, 0.0f64, 0.0f64);
        for (index, c) in cells.iter().enumerate() {
            let edge = (0..4)
                .map(|k| c[k].distance(c[(k + 1) % 4]))
                .fold(0.0, f32::max);
            let centre = c.iter().sum::<Vec3>() / 4.0;
            let nc = -Vec3::Z;
            for dir in directions {
                for n in normals {
                    let far = if index < 3 {
                        &mut worst_regular
                    } else {
                        &mut worst_sliver
                    };
                    for (ratio, worst) in [(GAUSS_RATIO, far), (0.5 * GAUSS_RATIO, &mut worst_near)]
                    {
                        let x = centre + dir * (ratio * edge);
                        if c.iter().any(|&p| n.dot(p - x) <= 0.0) {
                            continue;
                        }
                        let exact = reference_factor(x, n, c);
                        let gauss = f64::from(gauss_factor(x, n, nc, &gauss_rule(c)));
                        *worst = worst.max((gauss / exact - 1.0).abs());
                    }
                }
            }
        }
        assert!(
            worst_regular < 2e-4,
            "{worst_regular} at {GAUSS_RATIO} edges"
        );
        assert!(
            worst_sliver < 6e-4,
            "sliver: {worst_sliver} at {GAUSS_RATIO} edges"
        );
        let worst_far = worst_regular.max(worst_sliver);
        assert!(
            worst_near > 4.0 * worst_far,
            "{worst_near} at half the ratio against {worst_far}"
        );
    }

    /// Lambert's point-to-polygon factor in f64, the polygon clipped to the
    /// receiver's hemisphere first: an independent reference for the f32
    /// estimator (F = |Σ θ_i n·(r_i × r_i+1)/|r_i × r_i+1|| / 2π).
    fn reference_factor(x: Vec3, n: Vec3, polygon: &[Vec3]) -> f64 {
        let (x, n) = (x.as_dvec3(), n.as_dvec3());
        let height = |p: glam::DVec3| n.dot(p - x);
        let mut clipped = Vec::new();
        for (k, &a) in polygon.iter().enumerate() {
            let (a, b) = (a.as_dvec3(), polygon[(k + 1) % polygon.len()].as_dvec3());
            let (ha, hb) = (height(a), height(b));
            if ha >= 0.0 {
                clipped.push(a);
            }
            if (ha >= 0.0) != (hb >= 0.0) {
                clipped.push(a + (b - a) * (ha / (ha - hb)));
            }
        }
        let mut sum = 0.0;
        for (k, &a) in clipped.iter().enumerate() {
            let b = clipped[(k + 1) % clipped.len()];
            let (ra, rb) = ((a - x).normalize(), (b - x).normalize());
            let c = ra.cross(rb);
            if c.length() > 0.0 {
                sum += ra.dot(rb).clamp(-1.0, 1.0).acos() * n.dot(c.normalize());
            }
        }
        sum.abs() / (2.0 * std::f64::consts::PI)
    }

    /// A unit floor square (element 0.25: 25 vertices) and a lamp quad of
    /// radiance 1 given by its corners (wound to face the floor), with
    /// optional extra objects: the mesh, its caster and the lamp's patch.
    fn lamp_and_floor(lamp: &str, extra: &str) -> (Mesh, RayCaster, u32) {
        lamp_and_floor_at(0.0, lamp, extra)
    }

    /// [`lamp_and_floor`] with the floor at height `z`.
    fn lamp_and_floor_at(z: f32, lamp: &str, extra: &str) -> (Mesh, RayCaster, u32) {
        let mesh = Mesh::build(
            &crate::mesh::tests_support::scene(&format!(
                r#"(
            materials: {{ "m": (reflectance: (0.5, 0.5, 0.5)), "lamp": (reflectance: (0, 0, 0), emission: (1, 1, 1)) }},
            objects: [
                (name: "floor", shape: Quad([(0, 0, {z}), (1, 0, {z}), (1, 1, {z}), (0, 1, {z})]), material: "m"),
                (name: "lamp", shape: Quad({lamp}), material: "lamp"),
                {extra}
            ],
        )"#
            )),
            0.25,
        )
        .unwrap();
        let caster = RayCaster::new(&mesh);
        let lamp = mesh
            .patches
            .iter()
            .position(|p| p.emission.x > 0.0)
            .unwrap() as u32;
        (mesh, caster, lamp)
    }

    /// The lamp's emission shot (πLe = π on every cell), cut into 16 cells.
    fn emission_shot(mesh: &Mesh, lamp: u32) -> Shot {
        let unshot = vec![Vec3::ZERO; mesh.vertices.len()];
        Shot::new(mesh, lamp, &unshot, &[], true, 16, Default::default(), 7)
    }

    /// The vertices of the floor (the scene's first object).
    fn floor_vertices(mesh: &Mesh) -> Vec<usize> {
        (0..mesh.vertices.len())
            .filter(|&v| {
                mesh.patches[mesh.pieces[mesh.vertices[v].piece as usize].patch as usize].object
                    == 0
            })
            .collect()
    }

    /// Asserts that vertex `v` received π·Le·F (Le = 1) from the lamp with
    /// `corners`, F the f64 reference factor, within 5e-4·π per channel
    /// (the exact rule's rounding bound, derived where it is used).
    fn assert_receives_exact_factor(
        mesh: &Mesh,
        out: &[Vec3],
        v: usize,
        corners: &[Vec3; 4],
        lamp: &str,
    ) {
        let (x, n) = receiver_point(mesh, v);
        let expected = PI as f64 * reference_factor(x, n, corners);
        for c in out[v].to_array() {
            assert!(
                (c as f64 - expected).abs() < 5e-4 * PI as f64,
                "{lamp}: vertex {v} at {x} received {c}, expected {expected}"
            );
        }
    }

    const EXACT: SourceToVertex = SourceToVertex {
        far_field: FarFieldRule::Exact,
        visibility_stride: 1,
    };

    /// With the exact rule and nothing in the way, every vertex receives
    /// πLe·F(x → lamp) whatever the cells and their near-field split, since
    /// the cells' factors add up to the lamp's. Checked against the f64
    /// reference for a parallel lamp close enough (0.3 m, cells 0.25 m) that
    /// cells are split, and a perpendicular lamp that crosses the floor's
    /// plane (cells below the horizon, cells straddling it, and floor
    /// vertices 0.1 m from it). Tolerance: f32 rounding of the edge terms,
    /// each good to a few ulp of its angle (≤ π): with ≤ 16·64 cells of 4
    /// edges, ≤ 4096·4·6e-8·π/2π ≈ 5e-4 in F at full subdivision, far less
    /// where cells are not split; 5e-4·π absolute in E.
    #[test]
    fn unoccluded_vertices_receive_pi_le_times_the_exact_factor() {
        // The floor's height and the lamp; the third is the second raised by
        // 2 m, so that the receiver is not at the origin (heights above its
        // plane are then relative to it, not to the world's); the fourth a
        // diamond, so that the horizon leaves cells a single corner (a
        // triangle) above it. Under the floor of the wall lamps, a slab
        // 2 cm down: a shadow ray aimed at a sample below the horizon would
        // meet it, and the light above the horizon must not be lost so; and
        // behind them a backdrop, which a ray aimed past the lamp would meet.
        let slab = |z: f32| {
            let (lo, hi) = (z - 1.0, z + 1.5);
            format!(
                r#"(name: "slab", shape: Quad([(-1, -1, {z}), (1.09, -1, {z}), (1.09, 2, {z}), (-1, 2, {z})]), material: "m"),
                (name: "backdrop", shape: Quad([(1.5, -1, {lo}), (1.5, 2.5, {lo}), (1.5, 2.5, {hi}), (1.5, -1, {hi})]), material: "m"),"#
            )
        };
        let lamps = [
            (
                0.0,
                "[(0, 0, 0.3), (0, 1, 0.3), (1, 1, 0.3), (1, 0, 0.3)]",
                String::new(),
            ),
            (
                0.0,
                "[(1.1, 0, -0.4), (1.1, 0, 0.6), (1.1, 1, 0.6), (1.1, 1, -0.4)]",
                slab(-0.02),
            ),
            (
                2.0,
                "[(1.1, 0, 1.6), (1.1, 0, 2.6), (1.1, 1, 2.6), (1.1, 1, 1.6)]",
                slab(1.98),
            ),
            (
                0.0,
                "[(1.1, 0.5, -0.45), (1.1, -0.1, 0.15), (1.1, 0.5, 0.75), (1.1, 1.1, 0.15)]",
                slab(-0.02),
            ),
        ];
        let mut checked = 0;
        for (z, lamp_text, extra) in lamps {
            let (mesh, caster, lamp) = lamp_and_floor_at(z, lamp_text, &extra);
            let shot = emission_shot(&mesh, lamp);
            let corners = mesh.pieces[mesh.patches[lamp as usize].pieces.start as usize].corners;
            let mut out = vec![Vec3::splat(-1.0); mesh.vertices.len()];
            EXACT.distribute(&shot, &mesh, &caster, &mut out);
            let floor = floor_vertices(&mesh);
            assert_eq!(floor.len(), 25);
            let mut split = 0;
            for &v in &floor {
                assert_receives_exact_factor(&mesh, &out, v, &corners, lamp_text);
                // The near-field split casts a ray per sub-cell; a vertex
                // within 2√ΔA = 0.5 m of a cell's sample must have split it.
                let reachable = SourceToVertex::reachable(&shot, &mesh);
                let mut cache = EdgeCache::default();
                let (e, rays) =
                    EXACT.vertex_irradiance(&shot, &mesh, &caster, &reachable, v, &mut cache);
                assert_eq!(e.to_array(), out[v].to_array(), "vertex {v}: distribute");
                assert!(
                    rays <= 16 * 64,
                    "vertex {v}: {rays} rays, at most 4³ per cell"
                );
                if rays > 16 {
                    split += 1;
                }
                checked += 1;
            }
            // Some floor vertex lies within 0.5 m of a cell's sample here.
            assert!(split > 0, "{lamp_text}: no cell was split");
            // The lamp's own vertices receive nothing.
            for (v, e) in out.iter().enumerate() {
                if mesh.pieces[mesh.vertices[v].piece as usize].patch == lamp {
                    assert_eq!(*e, Vec3::ZERO, "lamp vertex {v}");
                }
            }
        }
        assert_eq!(checked, 100);
    }

    /// A lamp standing on the floor's edge, twisted out of its plane by 4 mm
    /// at one corner (0.28 % of its diagonal: one bilinear piece, as the
    /// planarity tolerance keeps a wall that is not quite flat, like the
    /// Cornell box's red wall), lights the floor vertices on that edge, a
    /// hair (the receiver inset) in front of it. A cell is in front of a
    /// receiver by its own plane: by the piece's mean plane, which the
    /// twisted edge leaves, the cells along it read as behind the receivers
    /// on it and a third of the light was lost there. Every floor vertex
    /// receives πLe·F, F the f64 contour integral of the twisted quad
    /// (exact for any surface it bounds that the receiver sees whole), for
    /// both senses of the twist. Tolerance as in
    /// `unoccluded_vertices_receive_pi_le_times_the_exact_factor`, 5e-4·π.
    #[test]
    fn a_twisted_lamp_lights_the_receivers_on_its_edge_fully() {
        let mut on_edge = 0;
        for top in ["1.004", "0.996"] {
            let lamp_text = format!("[(1, 0, 0), (1, 0, 1), ({top}, 1, 1), (1, 1, 0)]");
            let (mesh, caster, lamp) = lamp_and_floor_at(0.0, &lamp_text, "");
            let shot = emission_shot(&mesh, lamp);
            let corners = mesh.pieces[mesh.patches[lamp as usize].pieces.start as usize].corners;
            let mut out = vec![Vec3::splat(-1.0); mesh.vertices.len()];
            EXACT.distribute(&shot, &mesh, &caster, &mut out);
            for v in floor_vertices(&mesh) {
                assert_receives_exact_factor(&mesh, &out, v, &corners, &lamp_text);
                if mesh.vertices[v].position.x == 1.0 {
                    on_edge += 1;
                }
            }
        }
        assert_eq!(on_edge, 10, "five vertices on the edge, two twists");
    }

    /// Far from the lamp (1.5 m, cells 0.25 m: no split, one shadow ray per
    /// cell), a vertex casts exactly one ray per cell, and the disk rule is
    /// Wallace's estimate Σ πLe·cosθr·cosθs·ΔA/(πr² + ΔA) over the cells'
    /// samples, every cell beyond DISK_RATIO·√ΔA = 1 m. Nearer (0.6 m) the
    /// cells within 1 m of the receiver take the exact factor instead.
    /// Tolerance: f32 rounding of a 16-term sum of positive terms, 16·4 ε
    /// relative (4 roundings per term); the exact cells' terms as above.
    #[test]
    fn the_disk_rule_is_wallaces_estimate_beyond_disk_ratio_and_exact_within() {
        let disk = SourceToVertex {
            far_field: FarFieldRule::Disk,
            visibility_stride: 1,
        };
        let mut checked = 0;
        let mut exact_cells = 0;
        for h in [1.5f32, 0.6] {
            let lamp_text = format!("[(0, 0, {h}), (0, 1, {h}), (1, 1, {h}), (1, 0, {h})]");
            let (mesh, caster, lamp) = lamp_and_floor(&lamp_text, "");
            let shot = emission_shot(&mesh, lamp);
            assert_eq!(shot.cells.len(), 16);
            let reachable = SourceToVertex::reachable(&shot, &mesh);
            let mut cache = EdgeCache::default();
            for v in floor_vertices(&mesh) {
                let (x, n) = receiver_point(&mesh, v);
                let mut expected = 0.0f64;
                for cell in &shot.cells {
                    let d = (cell.sample - x).as_dvec3();
                    let r2 = d.length_squared();
                    let area = cell.area as f64;
                    expected += if r2 < (DISK_RATIO * DISK_RATIO) as f64 * area {
                        exact_cells += 1;
                        PI as f64 * reference_factor(x, n, &cell.corners)
                    } else {
                        let r = r2.sqrt();
                        let cos_r = n.as_dvec3().dot(d) / r;
                        let cos_s = d.z / r;
                        PI as f64 * cos_r * cos_s * area / (std::f64::consts::PI * r2 + area)
                    };
                }
                let (e, rays) =
                    disk.vertex_irradiance(&shot, &mesh, &caster, &reachable, v, &mut cache);
                assert_eq!(rays, 16, "h = {h}, vertex {v}: one ray per cell");
                assert!(
                    (e.x as f64 - expected).abs() < 64.0 * f32::EPSILON as f64 * expected + 1e-5,
                    "h = {h}, vertex {v}: {} against {expected}",
                    e.x
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 50);
        assert!(
            exact_cells > 0,
            "no cell was near enough for the exact rule"
        );
    }

    /// A blocker halfway between the lamp and the floor: the tally's
    /// unoccluded irradiance is what the vertex gets without the blocker,
    /// the delivered irradiance is less by at least the cells the blocker
    /// certainly hides, and a vertex the blocker cannot hide some cells from
    /// still gets them. Tolerances: f32 rounding as in the exact test.
    #[test]
    fn a_blocker_removes_the_cells_it_hides_and_the_tally_keeps_the_unoccluded_light() {
        let lamp_text = "[(0, 0, 1), (0, 1, 1), (1, 1, 1), (1, 0, 1)]";
        let blocker = r#"(name: "blocker", shape: Quad([(0.3, 0.3, 0.5), (0.7, 0.3, 0.5), (0.7, 0.7, 0.5), (0.3, 0.7, 0.5)]), material: "m"),"#;
        let (open, open_caster, lamp) = lamp_and_floor(lamp_text, "");
        let (mesh, caster, blocked_lamp) = lamp_and_floor(lamp_text, blocker);
        let (open_shot, shot) = (
            emission_shot(&open, lamp),
            emission_shot(&mesh, blocked_lamp),
        );
        let (open_reach, reach) = (
            SourceToVertex::reachable(&open_shot, &open),
            SourceToVertex::reachable(&shot, &mesh),
        );
        let mut cache = EdgeCache::default();
        let at = |m: &Mesh, p: Vec3| {
            (0..m.vertices.len())
                .find(|&v| m.vertices[v].position.distance(p) < 1e-6)
                .unwrap()
        };
        let lamp_corners =
            mesh.pieces[mesh.patches[blocked_lamp as usize].pieces.start as usize].corners;
        let rect = |a: f32, b: f32| {
            [
                Vec3::new(a, a, 1.0),
                Vec3::new(b, a, 1.0),
                Vec3::new(b, b, 1.0),
                Vec3::new(a, b, 1.0),
            ]
        };
        let tolerance = 5e-4 * PI;
        // Under the blocker's centre, its shadow on the lamp is [0.1, 0.9]²,
        // which holds the samples of the four central cells ([0.25, 0.75]²).
        let centre = Vec3::new(0.5, 0.5, 0.0);
        // From the corner (0, 0) the shadow is [0.6, 1.4]²: the cells of
        // [0, 0.5]² are seen whatever their samples.
        let corner = Vec3::ZERO;
        let mut checked = 0;
        for (p, hidden, seen) in [
            (centre, Some(rect(0.25, 0.75)), None),
            (corner, None, Some(rect(0.0, 0.5))),
        ] {
            let (open_e, _) = EXACT.vertex_irradiance(
                &open_shot,
                &open,
                &open_caster,
                &open_reach,
                at(&open, p),
                &mut cache,
            );
            let v = at(&mesh, p);
            let (x, n) = receiver_point(&mesh, v);
            let (e, tally) = EXACT.point_tally(
                &shot,
                &mesh,
                &caster,
                &reach,
                mesh.vertices[v].piece,
                mesh.vertices[v].position,
                &mut cache,
            );
            assert_eq!(tally.rays, 16, "{p}: one ray per cell");
            assert!(
                (tally.unoccluded.x - open_e.x).abs() < tolerance,
                "{p}: unoccluded {} against {}",
                tally.unoccluded.x,
                open_e.x
            );
            let full = PI as f64 * reference_factor(x, n, &lamp_corners);
            if let Some(hidden) = hidden {
                let removed = PI as f64 * reference_factor(x, n, &hidden);
                assert!(
                    (e.x as f64) < full - removed + tolerance as f64,
                    "{p}: {} not below {}",
                    e.x,
                    full - removed
                );
                assert!(e.x < tally.unoccluded.x);
            }
            if let Some(seen) = seen {
                let kept = PI as f64 * reference_factor(x, n, &seen);
                assert!(
                    (e.x as f64) > kept - tolerance as f64,
                    "{p}: {} below {kept}",
                    e.x
                );
            }
            checked += 1;
        }
        assert_eq!(checked, 2);
    }

    /// A lamp facing away from the floor, or the floor in the lamp's plane,
    /// cannot be reached; neither can the shooter itself.
    #[test]
    fn pieces_behind_beside_and_on_the_shooter_are_unreachable() {
        let mut checked = 0;
        // The floor's height, the lamp, and whether the floor is reached;
        // the last two are the first and fourth with the scene raised by
        // 0.5 m, so that the heights are taken from the pieces' own planes.
        for (z, lamp_text, floor_reached) in [
            (0.0, "[(0, 0, 1), (0, 1, 1), (1, 1, 1), (1, 0, 1)]", true),
            (0.0, "[(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]", false),
            (0.0, "[(1, 0, 0), (2, 0, 0), (2, 1, 0), (1, 1, 0)]", false),
            // Above the floor's plane only at one edge: it faces the floor,
            // but the floor faces away from it.
            (0.0, "[(2, 0, 0), (2, 1, 0), (2, 1, -1), (2, 0, -1)]", false),
            // Standing on the floor's edge, facing away: the floor touches
            // its plane but is nowhere in front of it.
            (0.0, "[(0, 0, 0), (0, 0, 1), (0, 1, 1), (0, 1, 0)]", false),
            (
                0.5,
                "[(0, 0, 1.5), (0, 1, 1.5), (1, 1, 1.5), (1, 0, 1.5)]",
                true,
            ),
            (
                0.5,
                "[(2, 0, 0.5), (2, 1, 0.5), (2, 1, -0.5), (2, 0, -0.5)]",
                false,
            ),
        ] {
            let (mesh, caster, lamp) = lamp_and_floor_at(z, lamp_text, "");
            let shot = emission_shot(&mesh, lamp);
            let reachable = SourceToVertex::reachable(&shot, &mesh);
            assert_eq!(reachable.len(), mesh.pieces.len());
            for (k, piece) in mesh.pieces.iter().enumerate() {
                let expected = piece.patch != lamp && floor_reached;
                assert_eq!(reachable[k], expected, "{lamp_text}: piece {k}");
                checked += 1;
            }
            let mut out = vec![Vec3::ONE; mesh.vertices.len()];
            EXACT.distribute(&shot, &mesh, &caster, &mut out);
            if !floor_reached {
                assert!(out.iter().all(|e| *e == Vec3::ZERO), "{lamp_text}");
            }
        }
        assert_eq!(checked, 14);
    }

    #[test]
    fn four_corners_agree_only_when_each_cast_a_ray_and_found_the_same() {
        use Outcome::*;
        assert_eq!(Outcome::agreed([Visible; 4]), Some(true));
        assert_eq!(Outcome::agreed([Blocked; 4]), Some(false));
        let mut checked = 0;
        for other in [NoContribution, Subdivided, Blocked, Visible] {
            for k in 0..4 {
                for base in [Visible, Blocked] {
                    if other == base {
                        continue;
                    }
                    let mut corners = [base; 4];
                    corners[k] = other;
                    assert_eq!(Outcome::agreed(corners), None, "{corners:?}");
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 24);
    }

    #[test]
    fn coarse_nodes_are_every_stride_th_and_the_last() {
        assert_eq!(coarse_nodes(10, 4), [0, 4, 8, 10]);
        assert_eq!(coarse_nodes(8, 4), [0, 4, 8]);
        assert_eq!(coarse_nodes(3, 1), [0, 1, 2, 3]);
        assert_eq!(coarse_nodes(2, 4), [0, 2]);
    }

    /// A vertex takes a cell's visibility from the four coarse nodes of the
    /// block it lies in: along each side the last block [u_a, u_a+1] with
    /// u_a ≤ g. Checked against outcomes drawn at random per node and cell,
    /// on the second of two pieces so that its nodes start past the
    /// first's.
    #[test]
    fn known_visibility_comes_from_the_four_nodes_of_the_vertexs_block() {
        let mesh = two_quads();
        let piece = &mesh.pieces[1];
        let (nu, nv) = (piece.nu, piece.nv);
        assert_eq!((nu, nv), (4, 4));
        let cells = 32;
        let mut checked = 0;
        // Strides 3 and 1: three nodes along a side (a short last block),
        // and five (every node coarse).
        for (stride, nodes) in [(3, vec![0, 3, 4]), (1, vec![0, 1, 2, 3, 4])] {
            let (us, vs) = (coarse_nodes(nu, stride), coarse_nodes(nv, stride));
            assert_eq!(us, nodes);
            let first = 5;
            let outcome = |node: usize, k: usize| {
                if random::hash(11, &[node as u64, k as u64]).is_multiple_of(3) {
                    Outcome::Blocked
                } else {
                    Outcome::Visible
                }
            };
            let outcomes: Vec<Vec<Outcome>> = (0..first + us.len() * vs.len())
                .map(|node| (0..cells).map(|k| outcome(node, k)).collect())
                .collect();
            let grid = CoarseVisibility {
                stride,
                pieces: vec![
                    None,
                    Some(CoarseNodes {
                        u: us.clone(),
                        v: vs.clone(),
                        first,
                    }),
                ],
                outcomes,
            };
            // The last block starting at or before g (a node between two
            // blocks belongs to the later one, the last node to the last block).
            let block = |g: u32, nodes: &[u32]| {
                (0..nodes.len() - 1).rev().find(|&a| nodes[a] <= g).unwrap()
            };
            let mut known = Vec::new();
            for j in 0..=nv {
                for i in 0..=nu {
                    let uv = Vec2::new(i as f32 / nu as f32, j as f32 / nv as f32);
                    grid.known_at(piece, 1, uv, &mut known);
                    assert_eq!(known.len(), cells);
                    let (a, b) = (block(i, &us), block(j, &vs));
                    let node = |a: usize, b: usize| first + b * us.len() + a;
                    for (k, got) in known.iter().enumerate() {
                        let corners = [
                            node(a, b),
                            node(a + 1, b),
                            node(a + 1, b + 1),
                            node(a, b + 1),
                        ]
                        .map(|c| outcome(c, k));
                        assert_eq!(*got, Outcome::agreed(corners), "node ({i}, {j}) cell {k}");
                        checked += 1;
                    }
                }
            }
            // An unreachable piece knows nothing.
            grid.known_at(&mesh.pieces[0], 0, Vec2::ZERO, &mut known);
            assert!(known.is_empty());
        }
        assert_eq!(checked, 2 * 25 * cells);
    }

    /// With a block in the room and stride 4: the coarse nodes are evaluated
    /// with every ray, so they read bit for bit what stride 1 gives and
    /// the rays counted are at least theirs, plus the rays the other
    /// vertices cast where a shadow edge crosses their block.
    #[test]
    fn coarse_nodes_cast_every_ray_and_the_rest_cast_near_shadow_edges() {
        let (every, _) = floor_shot(true, 1);
        let (coarse, rays) = floor_shot(true, 4);
        let mesh = Mesh::build(&crate::mesh::tests_support::scene(r#"(
            materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
            objects: [ (name: "room", shape: Box(min: (0, 0, 0), max: (2, 2, 2), inward: true), material: "m") ],
        )"#), 0.1).unwrap();
        // The room's own pieces come first in the block scene too (same
        // object order), so its base nodes have the same indices.
        let mut nodes = 0;
        for piece in &mesh.pieces {
            for j in coarse_nodes(piece.nv, 4) {
                for i in coarse_nodes(piece.nu, 4) {
                    let v = piece.vertex(i, j) as usize;
                    assert_eq!(
                        every[v].to_array().map(f32::to_bits),
                        coarse[v].to_array().map(f32::to_bits),
                        "coarse node {v}"
                    );
                    nodes += 1;
                }
            }
        }
        assert!(nodes > 100, "{nodes} coarse nodes");
        let (_, rays_empty) = floor_shot(false, 4);
        assert!(
            rays > rays_empty,
            "{rays} with the block, {rays_empty} without"
        );
    }

    /// An emitter's shot keeps a ray per vertex and cell whatever the
    /// stride: bit for bit the stride-1 result, with a block casting shadows.
    #[test]
    fn an_emitters_shot_ignores_the_visibility_stride() {
        let blocker = r#"(name: "blocker", shape: Quad([(0.3, 0.3, 0.5), (0.7, 0.3, 0.5), (0.7, 0.7, 0.5), (0.3, 0.7, 0.5)]), material: "m"),"#;
        let (mesh, caster, lamp) =
            lamp_and_floor("[(0, 0, 1), (0, 1, 1), (1, 1, 1), (1, 0, 1)]", blocker);
        let shot = emission_shot(&mesh, lamp);
        let run = |stride| distributed(&shot, &mesh, &caster, stride);
        let (one, rays_one) = run(1);
        let (four, rays_four) = run(4);
        assert_eq!(rays_one, rays_four);
        // At least the floor's 25 vertices cast a ray to each of the 16
        // cells (1 m away: none split).
        assert!(rays_one >= 25 * 16, "{rays_one} rays");
        for (v, (a, b)) in one.iter().zip(&four).enumerate() {
            assert_eq!(
                a.to_array().map(f32::to_bits),
                b.to_array().map(f32::to_bits),
                "vertex {v}"
            );
        }
    }

    /// The near-field split stops at MAX_DEPTH levels: a one-cell shot
    /// casts at most 4^MAX_DEPTH = 64 rays at any receiver, even at one
    /// touching the lamp (a floor vertex on the foot of a wall lamp, where
    /// r → 0 would split without end), and splits there.
    #[test]
    fn the_near_field_split_stops_at_max_depth() {
        let (mesh, caster, lamp) =
            lamp_and_floor("[(1, 0, 0), (1, 0, 1), (1, 1, 1), (1, 1, 0)]", "");
        let unshot = vec![Vec3::ZERO; mesh.vertices.len()];
        let shot = Shot::new(&mesh, lamp, &unshot, &[], true, 1, Default::default(), 7);
        assert_eq!(shot.cells.len(), 1);
        let reachable = SourceToVertex::reachable(&shot, &mesh);
        let mut cache = EdgeCache::default();
        let mut touching = 0;
        for v in floor_vertices(&mesh) {
            let (_, rays) =
                EXACT.vertex_irradiance(&shot, &mesh, &caster, &reachable, v, &mut cache);
            assert!(rays <= 4u64.pow(MAX_DEPTH), "vertex {v}: {rays} rays");
            if mesh.vertices[v].position.x == 1.0 {
                assert!(
                    rays > 4,
                    "vertex {v}: {rays} rays, not split at the foot of the lamp"
                );
                touching += 1;
            }
        }
        assert_eq!(touching, 5);
    }

    /// One shadow ray per cell, to the cell's jittered sample: a 1 cm chip
    /// on the segment from a floor vertex to the sample of the cell whose
    /// sample lies farthest from its centre hides that cell (its exact
    /// factor is missing from the vertex's irradiance), though it lies off
    /// the segment to the cell's centre. The chip comes after the lamp, so
    /// the lamp's pieces and the shot's samples are the same with it.
    /// Tolerance: f32 rounding as in the exact test, 5e-4·π.
    #[test]
    fn the_shadow_ray_goes_to_the_cells_jittered_sample() {
        let lamp_text = "[(0, 0, 1), (0, 1, 1), (1, 1, 1), (1, 0, 1)]";
        let (open, open_caster, lamp) = lamp_and_floor(lamp_text, "");
        let shot = emission_shot(&open, lamp);
        let centre = |c: &SourceCell| c.corners.iter().sum::<Vec3>() / 4.0;
        let cell = *shot
            .cells
            .iter()
            .max_by(|a, b| {
                a.sample
                    .distance(centre(a))
                    .total_cmp(&b.sample.distance(centre(b)))
            })
            .unwrap();
        // Off by more than the chip's half-diagonal (7 mm) at half height.
        assert!(cell.sample.distance(centre(&cell)) > 0.04);
        let v = floor_vertices(&open)
            .into_iter()
            .find(|&v| open.vertices[v].position.distance(Vec3::new(0.5, 0.5, 0.0)) < 1e-6)
            .unwrap();
        let (x, n) = receiver_point(&open, v);
        let m = 0.5 * (x + cell.sample);
        let chip = format!(
            r#"(name: "chip", shape: Quad([({}, {}, {z}), ({}, {}, {z}), ({}, {}, {z}), ({}, {}, {z})]), material: "m"),"#,
            m.x - 0.005,
            m.y - 0.005,
            m.x + 0.005,
            m.y - 0.005,
            m.x + 0.005,
            m.y + 0.005,
            m.x - 0.005,
            m.y + 0.005,
            z = m.z
        );
        let (mesh, caster, chipped_lamp) = lamp_and_floor(lamp_text, &chip);
        assert_eq!(chipped_lamp, lamp);
        let chipped_shot = emission_shot(&mesh, lamp);
        assert_eq!(chipped_shot.cells.len(), shot.cells.len());
        let mut cache = EdgeCache::default();
        let (e_open, _) = EXACT.vertex_irradiance(
            &shot,
            &open,
            &open_caster,
            &SourceToVertex::reachable(&shot, &open),
            v,
            &mut cache,
        );
        let (e, _) = EXACT.vertex_irradiance(
            &chipped_shot,
            &mesh,
            &caster,
            &SourceToVertex::reachable(&chipped_shot, &mesh),
            v,
            &mut cache,
        );
        let hidden = PI * reference_factor(x, n, &cell.corners) as f32;
        assert!(
            e.x < e_open.x - hidden + 5e-4 * PI,
            "{} against {} − {hidden}",
            e.x,
            e_open.x
        );
    }

    /// The rays counted are the rays cast. At stride 1 on a mesh with a
    /// refined wall (vertices off the base grid), every vertex casts its
    /// own: the count and the irradiance are those of evaluating each vertex
    /// alone. At stride 4 the count is at least the coarse nodes' own rays,
    /// and more: the vertices whose block a shadow edge crosses cast too.
    #[test]
    fn the_rays_counted_are_the_rays_cast_at_every_stride() {
        let (base, _, floor) = room_and_floor(true);
        // Split elements of a wall (the floor shoots; a wall receives).
        let wall = base
            .pieces
            .iter()
            .find(|p| p.normal.x > 0.9 && p.patch != floor)
            .unwrap();
        let split: Vec<u32> = (wall.first_element..wall.first_element + 60).collect();
        let (mesh, _) = base.refined(&split);
        assert!(mesh.vertices.len() > base.vertices.len());
        let caster = RayCaster::new(&mesh);
        let unshot = vec![Vec3::ONE; mesh.vertices.len()];
        let shot = Shot::new(&mesh, floor, &unshot, &[], false, 64, Default::default(), 5);
        let reachable = SourceToVertex::reachable(&shot, &mesh);
        let mut cache = EdgeCache::default();
        let alone: Vec<(Vec3, u64)> = (0..mesh.vertices.len())
            .map(|v| EXACT.vertex_irradiance(&shot, &mesh, &caster, &reachable, v, &mut cache))
            .collect();
        let run = |stride| distributed(&shot, &mesh, &caster, stride);
        let (one, rays_one) = run(1);
        assert_eq!(rays_one, alone.iter().map(|a| a.1).sum::<u64>());
        for (v, (e, a)) in one.iter().zip(&alone).enumerate() {
            assert_eq!(
                e.to_array().map(f32::to_bits),
                a.0.to_array().map(f32::to_bits),
                "vertex {v}"
            );
        }
        let (_, rays_four) = run(4);
        let alone_rays: Vec<u64> = alone.iter().map(|a| a.1).collect();
        let coarse_rays = coarse_node_rays(&mesh, &reachable, &alone_rays, 4);
        assert!(coarse_rays > 0);
        assert!(
            rays_four > coarse_rays,
            "{rays_four} rays at stride 4, {coarse_rays} of them the coarse nodes'"
        );
        assert!(rays_four < rays_one);
    }

    /// Where nothing is in the way, the vertices between coarse nodes take
    /// every cell's visibility from their corners and cast only for cells
    /// split in the near field, so the count at stride 4 is the coarse
    /// nodes' own rays (each what that vertex casts alone) plus those: at
    /// least the coarse nodes', and less than every vertex's at stride 1.
    /// (A count that left the coarse nodes out would fall below them: the
    /// near-field rays are fewer here, which the test checks first.)
    #[test]
    fn the_count_at_a_stride_includes_the_coarse_nodes_rays() {
        // Two unit squares 1 m apart: no contact, so few near-field splits.
        let mesh = crate::mesh::tests_support::two_quads();
        let caster = RayCaster::new(&mesh);
        let unshot = vec![Vec3::ONE; mesh.vertices.len()];
        let shot = Shot::new(&mesh, 0, &unshot, &[], false, 64, Default::default(), 5);
        let reachable = SourceToVertex::reachable(&shot, &mesh);
        let mut cache = EdgeCache::default();
        let alone: Vec<u64> = (0..mesh.vertices.len())
            .map(|v| {
                EXACT
                    .vertex_irradiance(&shot, &mesh, &caster, &reachable, v, &mut cache)
                    .1
            })
            .collect();
        let coarse_rays = coarse_node_rays(&mesh, &reachable, &alone, 4);
        let (_, rays_four) = distributed(&shot, &mesh, &caster, 4);
        let near_field = rays_four - coarse_rays.min(rays_four);
        assert!(coarse_rays > 0);
        assert!(
            near_field < coarse_rays,
            "{near_field} near-field rays against {coarse_rays} coarse"
        );
        assert!(
            rays_four >= coarse_rays,
            "{rays_four} rays at stride 4, fewer than the coarse nodes' {coarse_rays}"
        );
        let every: u64 = alone.iter().sum();
        assert!(rays_four < every, "{rays_four} against {every} at stride 1");
    }
}
