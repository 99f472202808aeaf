//! Form factors: how one shot's unshot radiosity reaches every receiver.
//!
//! A [`Shot`] is the shooting patch cut into source cells, each carrying the
//! unshot radiosity of the element under its sample point. A
//! [`FormFactorEstimator`] turns a shot into the irradiance it delivers to every
//! mesh vertex. One estimator per file; [`SourceToVertex`] is the default,
//! [`Shooting`] (Monte Carlo shooting) the alternative. Point and spot lights
//! need no shot: [`point_light`] gives their exact direct irradiance.

pub mod point_light;
mod shooting;
pub mod sky;
mod vertex;

pub use shooting::Shooting;
pub use vertex::{EdgeCache, SourceToVertex, Tally, receiver_point};

use crate::mesh::{BilinearJacobian, Mesh, Weights, projection};
use crate::random;
use crate::ray_caster::RayCaster;
use crate::scene::SourceRadiosity;
use glam::{Vec2, Vec3};
use std::borrow::Cow;
use std::f32::consts::PI;
use std::sync::OnceLock;

/// Distributes one shot: the irradiance ΔE (W·m⁻², RGB) it delivers to each vertex.
pub trait FormFactorEstimator: Send + Sync {
    /// Writes into `out[v]` the irradiance that `shot` delivers to vertex `v`
    /// (zero for vertices it does not reach, including the shooter's own).
    fn distribute(&self, shot: &Shot, mesh: &Mesh, caster: &RayCaster, out: &mut [Vec3]);
}

/// A rectangle of a piece's parameter domain, shot from as one unit.
#[derive(Clone, Copy, Debug)]
pub struct SourceCell {
    /// The piece it lies on.
    pub piece: u32,
    /// Parameter rectangle [uv_min, uv_max].
    pub uv_min: Vec2,
    /// Parameter rectangle [uv_min, uv_max].
    pub uv_max: Vec2,
    /// Corners in world space (p00, p10, p11, p01 of the rectangle).
    pub corners: [Vec3; 4],
    /// Area, m².
    pub area: f32,
    /// Jittered sample point, world space.
    pub sample: Vec3,
    /// Unshot radiosity ΔB (W·m⁻², RGB): with [`Shot::linear_cells`] its
    /// area mean over the cell ([`Shot::mean_radiosity`]), else its value
    /// at the sample.
    pub radiosity: Vec3,
    /// How ΔB departs from that mean at the cell's four 2 × 2 Gauss points
    /// ([`vertex::gauss_rule`]'s order), W·m⁻²: the interpolant's values
    /// there less their weighted mean, so that the rule's weighted sum is
    /// zero and the linear part moves no power (zero without
    /// [`Shot::linear_cells`]). A receiver beyond the cell's near field adds
    /// Σ wᵢ·kᵢ·spreadᵢ to the mean's share. Without it every receiver reads
    /// the cell as uniform and misses how the cell's radiosity and the
    /// receiver's kernel vary together across it: the ceiling beside a wall
    /// lit from above, whose kernel and whose neighbour's light both rise
    /// from the crease, read the wall low, and 0.5 % of the wall's first
    /// shot was lost at 64 cells, falling as the cells' area
    /// (docs/accuracy.md).
    pub spread: [Vec3; 4],
    /// Key of the cell for deriving sub-cell jitter.
    pub key: u64,
    /// Square of its longest edge, m²: the size the Gauss rule's error goes
    /// with (a sliver's area says nothing of its length).
    pub longest_edge2: f32,
    /// The cell's far-field quadrature ([`vertex::gauss_rule`]), made once
    /// per shot for its top-level cells, and for every cell of a shot with
    /// [`Shot::linear_cells`] (whose mean and linear part it weighs); else
    /// `None` for near-field sub-cells, almost never far enough from a
    /// receiver to use it.
    pub gauss: Option<vertex::GaussRule>,
    /// Where it sits in its shot's near-field tree.
    pub node: CellNode,
}

/// A cell's mean radiosity and [`SourceCell::spread`] over parameters
/// [`uv_min`, `uv_max`] of its piece (Gauss rule `rule`), from `at`,
/// the radiosity at piece parameters: `mean` when given, else the Gauss
/// rule's mean of `at` (exact for a bilinear `at`, a parent cell's model).
fn linear_part(
    rule: &vertex::GaussRule,
    uv_min: Vec2,
    uv_max: Vec2,
    at: &dyn Fn(Vec2) -> Vec3,
    mean: Option<Vec3>,
    sign: Vec3,
) -> (Vec3, [Vec3; 4]) {
    let g = vertex::GAUSS_NODES;
    let at_points: [Vec3; 4] =
        std::array::from_fn(|k| at(uv_min + (uv_max - uv_min) * Vec2::new(g[k % 2], g[k / 2])));
    let total: f32 = rule.weights.iter().sum();
    if total <= 0.0 {
        return (
            mean.unwrap_or_else(|| at(0.5 * (uv_min + uv_max))),
            [Vec3::ZERO; 4],
        );
    }
    let rule_mean = at_points
        .iter()
        .zip(rule.weights)
        .map(|(b, w)| *b * w)
        .sum::<Vec3>()
        / total;
    let mean = mean.unwrap_or(rule_mean);
    let spread = at_points.map(|b| b - rule_mean);
    // A cell whose projected mean rings below zero beside a shadow's edge
    // (the projection of a step overshoots by up to 1/12 of it, both ways)
    // sends nothing rather than negative light into the dark (a floor
    // behind a partition read −6e-4 of its lit neighbourhood): the books
    // then hold that little less than was sent, a gain in `lost`. (Scaling
    // the linear part down so that no corner of a cell's model is
    // negative was tried and not kept: the Cornell image read 1.60 %
    // against 1.42 % without it.) "Below zero" is against the shot's own
    // sign: an overshooting solve's correction shots are negative
    // throughout, and clamped to zero they never sent it (the solve
    // read 2.2 % off, `tests/stability/bright.rs`: [`Shot::with_sign_rule`]).
    let signed = mean * sign;
    if signed.cmple(Vec3::ZERO).any() {
        let keep = Vec3::select(signed.cmpgt(Vec3::ZERO), Vec3::ONE, Vec3::ZERO);
        return (mean * keep, spread.map(|s| s * keep));
    }
    (mean, spread)
}

/// The bilinear through `values` at the four Gauss nodes (in
/// [`vertex::gauss_rule`]'s order), at node coordinates (s, t): 0 and 1 at
/// the nodes.
fn bilinear(values: &[Vec3; 4], s: f32, t: f32) -> Vec3 {
    (1.0 - s) * (1.0 - t) * values[0]
        + s * (1.0 - t) * values[1]
        + (1.0 - s) * t * values[2]
        + s * t * values[3]
}

impl SourceCell {
    /// The radiosity the cell stands for at parameters `uv` of its piece,
    /// W·m⁻²: its mean plus the bilinear through its [`SourceCell::spread`]
    /// at the Gauss nodes. A near-field sub-cell reads its radiosity from
    /// this, not from the mesh: every receiver, near or far, then sees the
    /// same source, and the shot sends the same power to the near receivers
    /// as the far field's accounting assumes. (Sub-cells read from the
    /// mesh would resolve the radiosity's curvature for the near receivers
    /// only; on the CIE room as a bare OBJ the model took the closure's
    /// loss from 39.3 to 37.0 W of 10 kW, before the lift fix of
    /// [`SourceCell::spread`]'s gate took the rest.)
    pub fn model_at(&self, uv: Vec2) -> Vec3 {
        let [g0, g1] = vertex::GAUSS_NODES;
        let span = (self.uv_max - self.uv_min).max(Vec2::splat(f32::MIN_POSITIVE));
        let local = (uv - self.uv_min) / span;
        let s = (local - Vec2::splat(g0)) / (g1 - g0);
        self.radiosity + bilinear(&self.spread, s.x, s.y)
    }
}

/// Where a source cell sits in its shot's near-field tree: the index of its
/// top-level cell in [`Shot::cells`], and its place below that cell (0 the
/// top-level cell itself; the quarters of place `i` are places `4i + 1` …
/// `4i + 4`, in [`Shot::quarters`] order).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellNode {
    /// Index in [`Shot::cells`], or [`CellNode::LOOSE`].
    pub top: u32,
    /// Place below the top-level cell.
    pub place: u32,
}

impl CellNode {
    /// `top` of a cell made outside a shot's grid ([`Shot::cell`] on its
    /// own): its quarters are made afresh each time.
    pub const LOOSE: u32 = u32::MAX;
}

/// Places below a top-level cell that have quarters of their own: those above
/// the near-field depth limit, 1 + 4 + 16 for [`vertex::MAX_DEPTH`] = 3.
const PLACES_WITH_QUARTERS: usize = (4usize.pow(vertex::MAX_DEPTH) - 1) / 3;

/// The most memory a shot's near-field trees may take were every top-level
/// cell to need one: a shot of more cells (`shooter_cells` goes to 65 536)
/// cuts its quarters afresh instead, as before the trees.
const NEAR_FIELD_BUDGET_BYTES: usize = 64 << 20;

/// The source cells of one piece: a `cu × cv` grid of parameter rectangles,
/// stored row by row (cell (i, j) at `first_cell + j·cu + i`). Neighbouring cells
/// share their corner points exactly.
#[derive(Clone, Copy, Debug)]
pub struct CellGrid {
    /// Index of cell (0, 0) in [`Shot::cells`].
    pub first_cell: u32,
    /// Cells along u.
    pub cu: u32,
    /// Cells along v.
    pub cv: u32,
}

/// One shot of progressive refinement: a patch and a frozen copy of its unshot
/// radiosity, cut into source cells.
pub struct Shot {
    /// The shooting patch.
    pub patch: u32,
    /// Seed for this shot's jitter (derived from the run seed and shot index).
    pub seed: u64,
    /// Source cells covering the patch exactly.
    pub cells: Vec<SourceCell>,
    /// How `cells` are laid out: one `cu × cv` grid per source piece, in order.
    pub grids: Vec<CellGrid>,
    /// Unshot radiosity ΔB (W·m⁻²) of the patch's vertices at the shot's start,
    /// indexed from `first_vertex`.
    pub vertex_radiosity: Vec<Vec3>,
    /// Index of the patch's first vertex.
    pub first_vertex: u32,
    /// Whether cells carry the mean and linear part of the radiosity over
    /// them ([`SourceRadiosity::Projected`], whose books must match what
    /// a shot sends), or the value at their jittered sample, which the
    /// shadow ray shares (the others: radiosity and visibility sampled at
    /// one point keep their correlation, which a cell's mean loses where a
    /// cell is part lit, part shadowed; the power sent is then a random
    /// variable about what the books took).
    pub linear_cells: bool,
    /// Per channel, +1 or −1: the sign a linear cell's mean must have to
    /// be sent; a cell of the other sign is the projection's ringing and
    /// sends nothing. +1, except for [`Shot::with_sign_rule`] with `signed`:
    /// there the sign of the power the shot carries in all (area-weighted
    /// sum of `vertex_radiosity`), so that an overshooting solve's
    /// corrections, negative, are sent.
    pub sign: Vec3,
    /// Per top-level cell, its near-field sub-cells (places 1 … in
    /// [`CellNode`] order), made by the first receiver that needs them:
    /// every receiver near a cell would otherwise cut the same quarters.
    /// Empty unless [`Shot::keeping_near_field`] asked for it, so that shots
    /// kept for replay hold no more than their cells.
    near_field: Vec<OnceLock<Box<[SourceCell]>>>,
}

impl Shot {
    /// Freezes patch `patch`'s unshot radiosity and cuts it into about `cells`
    /// source cells. `unshot_irradiance` is ΔE per vertex; `emission_pending`
    /// says whether the patch's own emission πLe has not been shot yet;
    /// `hidden` (per vertex, or empty) marks the vertices a surface covers,
    /// which [`SourceRadiosity::Projected`] fills from their neighbours.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        mesh: &Mesh,
        patch: u32,
        unshot_irradiance: &[Vec3],
        hidden: &[bool],
        emission_pending: bool,
        cells: usize,
        source_radiosity: SourceRadiosity,
        seed: u64,
    ) -> Self {
        Self::with_sign_rule(
            mesh,
            patch,
            unshot_irradiance,
            hidden,
            emission_pending,
            cells,
            source_radiosity,
            seed,
            false,
        )
    }

    /// [`Shot::new`], or with `signed` a shot of an overshooting solve,
    /// whose shots carry signed power: a shot whose power in a channel is
    /// negative (a correction of light sent ahead) sends its negative cells,
    /// and only cells of the other sign send nothing ([`Shot::sign`]).
    /// Clamped to nothing instead, the corrections left the overshooting
    /// room of `tests/stability/bright.rs` 2.2 % off its faces' means.
    #[allow(clippy::too_many_arguments)]
    pub fn with_sign_rule(
        mesh: &Mesh,
        patch: u32,
        unshot_irradiance: &[Vec3],
        hidden: &[bool],
        emission_pending: bool,
        cells: usize,
        source_radiosity: SourceRadiosity,
        seed: u64,
        signed: bool,
    ) -> Self {
        let p = &mesh.patches[patch as usize];
        let pieces = &mesh.pieces[p.pieces.start as usize..p.pieces.end as usize];
        let first_vertex = pieces[0].first_vertex;
        let last = pieces.last().unwrap();
        let end_vertex = last.first_vertex + last.vertex_count();
        let emitted = if emission_pending {
            PI * p.emission
        } else {
            Vec3::ZERO
        };
        let point = &unshot_irradiance[first_vertex as usize..end_vertex as usize];
        let projected;
        let unshot = match source_radiosity {
            SourceRadiosity::Projected => {
                projected = projection::projected(mesh, p.pieces.clone(), point, hidden);
                &projected[..]
            }
            _ => point,
        };
        let mut vertex_radiosity: Vec<Vec3> = unshot
            .iter()
            .map(|&de| emitted + p.reflectance * de)
            .collect();
        if source_radiosity == SourceRadiosity::PatchAverage {
            let weights = &mesh.vertices[first_vertex as usize..end_vertex as usize];
            let mean = vertex_radiosity
                .iter()
                .zip(weights)
                .map(|(b, v)| *b * v.area_weight)
                .sum::<Vec3>()
                / p.area;
            vertex_radiosity.fill(mean);
        }
        let sign = if signed {
            let total: Vec3 = vertex_radiosity
                .iter()
                .zip(&mesh.vertices[first_vertex as usize..end_vertex as usize])
                .map(|(b, v)| *b * v.area_weight)
                .sum();
            Vec3::select(total.cmplt(Vec3::ZERO), -Vec3::ONE, Vec3::ONE)
        } else {
            Vec3::ONE
        };
        let mut shot = Shot {
            patch,
            seed,
            cells: Vec::new(),
            grids: Vec::new(),
            vertex_radiosity,
            first_vertex,
            linear_cells: source_radiosity == SourceRadiosity::Projected,
            sign,
            near_field: Vec::new(),
        };
        for (k, piece) in pieces.iter().enumerate() {
            let piece_index = p.pieces.start + k as u32;
            let share = ((cells as f32 * piece.area / p.area.max(f32::MIN_POSITIVE)).round()
                as usize)
                .max(1);
            let len_u = piece.corners[0].distance(piece.corners[1]);
            let len_v = piece.corners[0].distance(piece.corners[3]).max(1e-12);
            // A reflector's cells are no finer than its base elements: its
            // radiosity has no finer detail, and a model of many small faces
            // would otherwise cast `cells` rays per face. An emitter's cells are
            // not bounded so: they sample the visibility of the light itself,
            // which is what resolves its shadows' penumbrae, however coarse the
            // emitter's own mesh.
            let (max_u, max_v) = if emitted != Vec3::ZERO {
                (u32::MAX, u32::MAX)
            } else {
                (piece.nu, piece.nv)
            };
            let cu = ((share as f32 * len_u / len_v).sqrt().round() as u32).clamp(1, max_u);
            let cv = ((share as f32 / cu as f32).round() as u32).clamp(1, max_v);
            shot.grids.push(CellGrid {
                first_cell: shot.cells.len() as u32,
                cu,
                cv,
            });
            for j in 0..cv {
                for i in 0..cu {
                    let uv_min = Vec2::new(i as f32 / cu as f32, j as f32 / cv as f32);
                    let uv_max = Vec2::new((i + 1) as f32 / cu as f32, (j + 1) as f32 / cv as f32);
                    let key = random::hash(piece_index as u64, &[i as u64, j as u64]);
                    let mean = shot
                        .linear_cells
                        .then(|| shot.mean_radiosity(mesh, piece_index, uv_min, uv_max));
                    let at = |uv: Vec2| shot.radiosity_at(mesh, piece_index, uv);
                    let mut cell = shot.cell(mesh, piece_index, uv_min, uv_max, key, &at, mean);
                    cell.gauss
                        .get_or_insert_with(|| vertex::gauss_rule(&cell.corners));
                    cell.node = CellNode {
                        top: shot.cells.len() as u32,
                        place: 0,
                    };
                    shot.cells.push(cell);
                }
            }
        }
        shot
    }

    /// A source cell over a parameter rectangle of a piece, with its jittered
    /// sample. `at` is the radiosity at piece parameters uv: with
    /// [`Shot::linear_cells`] the cell carries its mean (`mean` when known,
    /// else the Gauss rule's mean of `at`, exact when `at` is bilinear, as a
    /// parent cell's model is) and linear part, else `at` its sample.
    #[allow(clippy::too_many_arguments)]
    pub fn cell(
        &self,
        mesh: &Mesh,
        piece: u32,
        uv_min: Vec2,
        uv_max: Vec2,
        key: u64,
        at: &dyn Fn(Vec2) -> Vec3,
        mean: Option<Vec3>,
    ) -> SourceCell {
        let pc = &mesh.pieces[piece as usize];
        let corners = [
            pc.point(uv_min.x, uv_min.y),
            pc.point(uv_max.x, uv_min.y),
            pc.point(uv_max.x, uv_max.y),
            pc.point(uv_min.x, uv_max.y),
        ];
        let area = 0.5
            * ((corners[1] - corners[0]).cross(corners[2] - corners[0])
                + (corners[2] - corners[0]).cross(corners[3] - corners[0]))
            .length();
        let (a, b) = random::unit_pair(self.seed, &[key]);
        let uv = uv_min + (uv_max - uv_min) * Vec2::new(a, b);
        // A linear cell's Gauss rule weighs its mean and linear part, and
        // every receiver beyond its near field reads the linear part with it.
        let gauss = self.linear_cells.then(|| vertex::gauss_rule(&corners));
        let (radiosity, spread) = match &gauss {
            Some(rule) => linear_part(rule, uv_min, uv_max, at, mean, self.sign),
            None => (at(uv), [Vec3::ZERO; 4]),
        };
        SourceCell {
            piece,
            uv_min,
            uv_max,
            corners,
            area,
            sample: pc.point(uv.x, uv.y),
            radiosity,
            spread,
            key,
            longest_edge2: (0..4)
                .map(|k| corners[k].distance_squared(corners[(k + 1) % 4]))
                .fold(0.0, f32::max),
            gauss,
            node: CellNode {
                top: CellNode::LOOSE,
                place: 0,
            },
        }
    }

    /// This shot with its near-field sub-cells kept once made (see
    /// `near_field`): for a shot evaluated at every receiver and then
    /// dropped. At most 84 cells per top-level cell, and only while all of
    /// them would fit in [`NEAR_FIELD_BUDGET_BYTES`].
    pub fn keeping_near_field(mut self) -> Self {
        let most = self.cells.len() * 4 * PLACES_WITH_QUARTERS * size_of::<SourceCell>();
        if most <= NEAR_FIELD_BUDGET_BYTES {
            self.near_field = (0..self.cells.len()).map(|_| OnceLock::new()).collect();
        }
        self
    }

    /// The four quarters of `cell`'s parameter rectangle as source cells,
    /// for a receiver in its near field: (lo, mid), then the (+u), (+u +v)
    /// and (+v) quarters, each jittered by its own key. From the shot's
    /// near-field tree when it keeps one, else made here; the same cells
    /// either way.
    pub fn quarters<'a>(&'a self, mesh: &Mesh, cell: &SourceCell) -> Cow<'a, [SourceCell]> {
        let place = cell.node.place as usize;
        match self.near_field.get(cell.node.top as usize) {
            Some(lock) if place < PLACES_WITH_QUARTERS => {
                let tree = lock.get_or_init(|| self.near_field_tree(mesh, cell.node.top));
                Cow::Borrowed(&tree[4 * place..4 * place + 4])
            }
            _ => Cow::Owned(self.cut_quarters(mesh, cell).to_vec()),
        }
    }

    /// Every sub-cell of top-level cell `top` down to [`vertex::MAX_DEPTH`],
    /// place `p` at index `p − 1`: breadth first, so the quarters of place
    /// `p` are pushed when the tree holds `4p` cells.
    fn near_field_tree(&self, mesh: &Mesh, top: u32) -> Box<[SourceCell]> {
        let mut tree: Vec<SourceCell> = Vec::with_capacity(4 * PLACES_WITH_QUARTERS);
        for place in 0..PLACES_WITH_QUARTERS {
            let parent = match place {
                0 => self.cells[top as usize],
                p => tree[p - 1],
            };
            tree.extend(self.cut_quarters(mesh, &parent));
        }
        tree.into_boxed_slice()
    }

    /// [`Shot::quarters`] made afresh.
    fn cut_quarters(&self, mesh: &Mesh, cell: &SourceCell) -> [SourceCell; 4] {
        let mid = 0.5 * (cell.uv_min + cell.uv_max);
        let (lo, hi) = (cell.uv_min, cell.uv_max);
        let quads = [
            (lo, mid),
            (Vec2::new(mid.x, lo.y), Vec2::new(hi.x, mid.y)),
            (mid, hi),
            (Vec2::new(lo.x, mid.y), Vec2::new(mid.x, hi.y)),
        ];
        std::array::from_fn(|k| {
            let (a, b) = quads[k];
            let key = random::hash(cell.key, &[k as u64]);
            let at = |uv: Vec2| {
                if self.linear_cells {
                    cell.model_at(uv)
                } else {
                    self.radiosity_at(mesh, cell.piece, uv)
                }
            };
            let mut sub = self.cell(mesh, cell.piece, a, b, key, &at, None);
            sub.node = CellNode {
                top: cell.node.top,
                place: (4 * cell.node.place).saturating_add(1 + k as u32),
            };
            sub
        })
    }

    /// The shot's unshot radiosity at parameters `uv` of `piece`, read as every
    /// other per-vertex value is ([`Mesh::weights_at_parameters`]).
    pub fn radiosity_at(&self, mesh: &Mesh, piece: u32, uv: Vec2) -> Vec3 {
        let (weights, _) = mesh.weights_at_parameters(piece, uv);
        self.value_of(weights)
    }

    /// The shot's unshot radiosity under interpolation weights `weights`.
    fn value_of(&self, weights: Weights) -> Vec3 {
        weights.value(|k| self.vertex_radiosity[(k - self.first_vertex) as usize])
    }

    /// The area mean of the shot's unshot radiosity over the parameter
    /// rectangle [`uv_min`, `uv_max`] of `piece`, W·m⁻² (RGB): what a cell
    /// carries. A 2 × 2 Gauss rule on each quadtree leaf's part of the
    /// rectangle (so refined shadows are integrated at their own
    /// resolution), weighted by the piece's area element |∂p/∂u × ∂p/∂v|.
    ///
    /// The mean, not the value at the cell's jittered sample: the estimator
    /// pairs the value with the cell's whole factor, so a sampled value
    /// makes the power a shot sends, Σ ΔB·A, a random variable about what
    /// the books took from the patch (at most seeds a closed room then
    /// read 1 % low; docs/accuracy.md, "The closure's spread over seeds").
    pub fn mean_radiosity(&self, mesh: &Mesh, piece: u32, uv_min: Vec2, uv_max: Vec2) -> Vec3 {
        let pc = &mesh.pieces[piece as usize];
        let (nu, nv) = (pc.nu as f32, pc.nv as f32);
        let span = |lo: f32, hi: f32, n: f32| {
            let first = ((lo * n).floor().max(0.0) as u32).min(n as u32 - 1);
            let last = ((hi * n).ceil() as u32).clamp(first + 1, n as u32);
            first..last
        };
        let (mut sum, mut weight) = (Vec3::ZERO, 0.0f32);
        for j in span(uv_min.y, uv_max.y, nv) {
            for i in span(uv_min.x, uv_max.x, nu) {
                let lo = Vec2::new(i as f32 / nu, j as f32 / nv);
                let hi = Vec2::new((i + 1) as f32 / nu, (j + 1) as f32 / nv);
                let cell = pc.first_cell + j * pc.nu + i;
                self.integrate_leaves(
                    mesh,
                    piece,
                    cell,
                    (lo, hi),
                    (uv_min, uv_max),
                    &mut sum,
                    &mut weight,
                );
            }
        }
        if weight > 0.0 {
            sum / weight
        } else {
            self.radiosity_at(mesh, piece, 0.5 * (uv_min + uv_max))
        }
    }

    /// Adds to `sum` and `weight` the 2 × 2 Gauss rule of ΔB·dA and dA over
    /// the part of quadtree cell `cell` (parameters `node`) inside `rect`,
    /// leaf by leaf.
    #[allow(clippy::too_many_arguments)]
    fn integrate_leaves(
        &self,
        mesh: &Mesh,
        piece: u32,
        cell: u32,
        node: (Vec2, Vec2),
        rect: (Vec2, Vec2),
        sum: &mut Vec3,
        weight: &mut f32,
    ) {
        let (a, b) = (node.0.max(rect.0), node.1.min(rect.1));
        if a.x >= b.x || a.y >= b.y {
            return;
        }
        let children = mesh.cells[cell as usize].children;
        if children != crate::mesh::quadtree::NO_CHILDREN {
            let mid = 0.5 * (node.0 + node.1);
            for (k, (lo, hi)) in [
                (node.0, mid),
                (Vec2::new(mid.x, node.0.y), Vec2::new(node.1.x, mid.y)),
                (Vec2::new(node.0.x, mid.y), Vec2::new(mid.x, node.1.y)),
                (mid, node.1),
            ]
            .into_iter()
            .enumerate()
            {
                self.integrate_leaves(
                    mesh,
                    piece,
                    children + k as u32,
                    (lo, hi),
                    rect,
                    sum,
                    weight,
                );
            }
            return;
        }
        // The leaf is known: interpolate on its element, not by a search
        // from the base cell for every point.
        let element = mesh.cells[cell as usize].element;
        let pc = &mesh.pieces[piece as usize];
        let jacobian = BilinearJacobian::of(&pc.corners);
        let quarter = 0.25 * (b.x - a.x) * (b.y - a.y);
        for gv in vertex::GAUSS_NODES {
            let v = a.y + (b.y - a.y) * gv;
            for gu in vertex::GAUSS_NODES {
                let u = a.x + (b.x - a.x) * gu;
                let w = quarter * jacobian.area_scale(u, v);
                *sum += w * self.value_of(mesh.interpolation(element, pc.point(u, v)));
                *weight += w;
            }
        }
    }

    /// Power leaving the patch in this shot, W (RGB): Σ_cells ΔB·A.
    pub fn power(&self) -> Vec3 {
        self.cells.iter().map(|c| c.radiosity * c.area).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::scene;

    /// A signed shot (an overshooting solve's) whose power is negative, a
    /// correction, sends its negative light as the books took it, and
    /// nothing from a cell whose mean has the other sign (in green here, a
    /// positive shot's negative side); an unsigned shot sends no negative
    /// cell at all.
    #[test]
    fn a_signed_shot_sends_its_negative_correction() {
        let mesh = Mesh::build(
            &scene(
                r#"(
            materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
            objects: [ (name: "w", shape: Quad([(0,0,0), (4,0,0), (4,4,0), (0,4,0)]), material: "m") ],
        )"#,
            ),
            0.25,
        )
        .unwrap();
        // Smooth and negative everywhere in red; in green a step from −1 to
        // +3 at x = 2 (positive in all).
        let f = |p: Vec3| Vec3::new(-1.0 - 0.1 * p.x, if p.x < 2.0 { -1.0 } else { 3.0 }, 0.0);
        let unshot: Vec<Vec3> = mesh.vertices.iter().map(|v| f(v.position)).collect();
        let unsigned = Shot::new(
            &mesh,
            0,
            &unshot,
            &[],
            false,
            64,
            SourceRadiosity::Projected,
            0,
        );
        assert_eq!(unsigned.sign, Vec3::ONE);
        assert!(unsigned.cells.iter().all(|c| c.radiosity.x == 0.0));
        let shot = Shot::with_sign_rule(
            &mesh,
            0,
            &unshot,
            &[],
            false,
            64,
            SourceRadiosity::Projected,
            0,
            true,
        );
        assert_eq!(shot.sign, Vec3::new(-1.0, 1.0, 1.0));
        let projected = projection::projected_all(&mesh, &unshot, &[]);
        let books: Vec3 = mesh
            .vertices
            .iter()
            .zip(&projected)
            .map(|(v, e)| 0.5 * *e * v.area_weight)
            .sum();
        let sent = shot.power();
        assert!(
            ((sent.x - books.x) / books.x).abs() < 1e-4,
            "red: sent {} vs booked {}",
            sent.x,
            books.x
        );
        assert!(shot.cells.iter().all(|c| c.radiosity.x < 0.0));
        assert!(shot.cells.iter().all(|c| c.radiosity.y >= 0.0));
        assert!(shot.cells.iter().any(|c| c.radiosity.y == 0.0));
    }

    #[test]
    fn a_projected_shots_cells_send_what_the_books_took_and_stand_for_one_source() {
        // A wall lit unevenly, as a lamp above leaves it (ΔE rising from
        // the top edge, curved), shot with `Projected`: the cells' power
        // Σ ΔB·A is the books' Σ w·ρ·ẽ exactly (their means), whatever the
        // seed; each cell's linear part sums to nothing under its Gauss
        // rule; and a cell's quarters, read from its model, hold its power
        // and its model's values at their centres.
        // A quad, and a triangle piece (its corner collapsed, its area
        // element vanishing at the apex).
        for shape in [
            "Quad([(0,0,0), (4,0,0), (4,4,0), (0,4,0)])",
            "Polygon([(0,0,0), (4,0,0), (1,4,0)])",
        ] {
            let mesh = Mesh::build(
                &scene(
                    r#"(
                materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
                objects: [ (name: "w", shape: SHAPE, material: "m") ],
            )"#
                    .replace("SHAPE", shape)
                    .as_str(),
                ),
                0.25,
            )
            .unwrap();
            let f = |p: Vec3| {
                let d = 4.0 - p.y;
                Vec3::new(d * (5.0 - d), 1.0 + p.x, d * d)
            };
            let unshot: Vec<Vec3> = mesh.vertices.iter().map(|v| f(v.position)).collect();
            let projected = projection::projected_all(&mesh, &unshot, &[]);
            let books: Vec3 = mesh
                .vertices
                .iter()
                .zip(&projected)
                .map(|(v, e)| 0.5 * *e * v.area_weight)
                .sum();
            for seed in 0..3 {
                let shot = Shot::new(
                    &mesh,
                    0,
                    &unshot,
                    &[],
                    false,
                    64,
                    SourceRadiosity::Projected,
                    seed,
                );
                assert!(shot.linear_cells);
                let sent = shot.power();
                assert!(
                    // Exact for a bilinear ΔB; the interpolant kinks along
                    // each element's diagonal, which a leaf's 2 × 2 rule reads
                    // to second order (5e-5 on the triangle here): a tenth
                    // of the 1e-3 a bounce may lose.
                    ((sent - books) / books).abs().max_element() < 1e-4,
                    "seed {seed}: sent {sent} vs booked {books}"
                );
                for cell in &shot.cells {
                    let rule = vertex::gauss_rule(&cell.corners);
                    let moved: Vec3 = cell
                        .spread
                        .iter()
                        .zip(rule.weights)
                        .map(|(s, w)| w * *s)
                        .sum();
                    assert!(
                        moved.abs().max_element() < 1e-4 * cell.radiosity.max_element() * cell.area
                    );
                    let quarters = shot.quarters(&mesh, cell);
                    let held: Vec3 = quarters.iter().map(|q| q.radiosity * q.area).sum();
                    assert!(
                        ((held - cell.radiosity * cell.area) / (cell.radiosity * cell.area))
                            .abs()
                            .max_element()
                            < 1e-5
                    );
                    for q in quarters.iter() {
                        let centre = 0.5 * (q.uv_min + q.uv_max);
                        let want = cell.model_at(centre);
                        assert!(q.model_at(centre).distance(want) < 1e-3 * want.length());
                    }
                }
            }
            // Any other rule keeps the value at the sample, and no linear part.
            let shot = Shot::new(
                &mesh,
                0,
                &unshot,
                &[],
                false,
                64,
                SourceRadiosity::Interpolated,
                1,
            );
            assert!(!shot.linear_cells);
            for cell in &shot.cells {
                let uv = mesh.pieces[0].parameters(cell.sample);
                assert!(cell.spread == [Vec3::ZERO; 4]);
                assert!(
                    cell.radiosity.distance(shot.radiosity_at(&mesh, 0, uv))
                        < 1e-3 * cell.radiosity.length()
                );
            }
        }
    }

    #[test]
    fn a_shot_reads_its_radiosity_as_the_mesh_does_on_triangle_pieces() {
        // A lit triangle: its frozen radiosity ρ·ΔE is linear in position when
        // ΔE is, and the shot must read back that linear function.
        let mesh = Mesh::build(
            &scene(
                r#"(
            materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
            objects: [
                (name: "tri", shape: Polygon([(0,0,0), (1,0,0), (0.2,1,0)]), material: "m"),
                (name: "wall", shape: Quad([(0,0,1), (0,1,1), (1,1,1), (1,0,1)]), material: "m"),
            ],
        )"#,
            ),
            0.3,
        )
        .unwrap();
        assert!(mesh.pieces[0].triangle);
        let f = |p: Vec3| Vec3::new(1.0 + p.x, 2.0 - p.y, 0.5 + p.x * 0.25 + p.y);
        let unshot: Vec<Vec3> = mesh.vertices.iter().map(|v| f(v.position)).collect();
        let shot = Shot::new(&mesh, 0, &unshot, &[], false, 16, Default::default(), 1);
        for k in 0..100 {
            let uv = Vec2::new((k % 10) as f32 / 9.0, (k / 10) as f32 / 9.0);
            let p = mesh.pieces[0].point(uv.x, uv.y);
            let got = shot.radiosity_at(&mesh, 0, uv);
            assert!(
                got.distance(0.5 * f(p)) < 1e-5,
                "{got} vs {} at {uv}",
                0.5 * f(p)
            );
        }
    }

    /// A floor meeting a wall, lit unevenly: the wall's receivers along the
    /// edge are in every depth of the floor cells' near field.
    fn corner_shot(keep: bool) -> (Mesh, Shot) {
        let mesh = Mesh::build(
            &scene(
                r#"(
            materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
            objects: [
                (name: "floor", shape: Quad([(0,0,0), (0,0,1), (1,0,1), (1,0,0)]), material: "m"),
                (name: "wall", shape: Quad([(0,0,0), (1,0,0), (1,1,0), (0,1,0)]), material: "m"),
            ],
        )"#,
            ),
            0.125,
        )
        .unwrap();
        let unshot: Vec<Vec3> = mesh
            .vertices
            .iter()
            .map(|v| Vec3::new(1.0 + v.position.x, 2.0 - v.position.z, 0.5))
            .collect();
        let shot = Shot::new(&mesh, 0, &unshot, &[], false, 16, Default::default(), 1);
        let shot = if keep {
            shot.keeping_near_field()
        } else {
            shot
        };
        (mesh, shot)
    }

    #[test]
    fn the_kept_near_field_tree_holds_the_quarters_made_afresh() {
        let (mesh, kept) = corner_shot(true);
        let (_, loose) = corner_shot(false);
        let same = |a: &SourceCell, b: &SourceCell| {
            let bits = |c: &SourceCell| {
                let mut v: Vec<f32> = c.corners.iter().flat_map(|p| p.to_array()).collect();
                v.extend(c.sample.to_array().iter().chain(&c.radiosity.to_array()));
                v.push(c.area);
                v.into_iter().map(f32::to_bits).collect::<Vec<u32>>()
            };
            assert_eq!((a.key, a.node), (b.key, b.node));
            assert_eq!(bits(a), bits(b), "cell {:?}", a.node);
        };
        // Every place down to the depth limit, kept and made afresh alike,
        // and the places numbered as CellNode says.
        let mut stack: Vec<(SourceCell, SourceCell, u32)> = kept
            .cells
            .iter()
            .zip(&loose.cells)
            .map(|(a, b)| (*a, *b, 0))
            .collect();
        let mut compared = 0;
        while let Some((a, b, depth)) = stack.pop() {
            same(&a, &b);
            compared += 1;
            if depth == vertex::MAX_DEPTH {
                continue;
            }
            let (qa, qb) = (kept.quarters(&mesh, &a), loose.quarters(&mesh, &b));
            assert!(matches!(qa, Cow::Borrowed(_)), "kept quarters are borrowed");
            assert!(matches!(qb, Cow::Owned(_)), "loose quarters are made");
            for (k, (x, y)) in qa.iter().zip(qb.iter()).enumerate() {
                assert_eq!(x.node.top, a.node.top);
                assert_eq!(x.node.place, 4 * a.node.place + 1 + k as u32);
                stack.push((*x, *y, depth + 1));
            }
        }
        assert_eq!(compared, kept.cells.len() * (1 + 4 + 16 + 64));
    }

    #[test]
    fn a_shot_keeping_its_near_field_delivers_the_same_irradiance_bit_for_bit() {
        let (mesh, kept) = corner_shot(true);
        let (_, loose) = corner_shot(false);
        let caster = RayCaster::new(&mesh);
        let deliver = |shot: &Shot| {
            let mut out = vec![Vec3::ZERO; mesh.vertices.len()];
            let estimator = SourceToVertex {
                far_field: crate::scene::FarFieldRule::Gauss,
                visibility_stride: 1,
            };
            estimator.distribute(shot, &mesh, &caster, &mut out);
            out.iter()
                .flat_map(|e| e.to_array().map(f32::to_bits))
                .collect::<Vec<_>>()
        };
        let (a, b) = (deliver(&kept), deliver(&loose));
        assert!(a.iter().any(|&bits| bits != 0), "the wall is lit");
        assert_eq!(a, b);
        // Some receivers were in a cell's near field, so the tree was used.
        assert!(kept.near_field.iter().any(|t| t.get().is_some()));
    }

    #[test]
    fn a_shot_too_fine_for_the_budget_keeps_no_near_field_and_cuts_alike() {
        let (mesh, mut kept) = corner_shot(false);
        // As many cells as would overflow the budget (copies of the first:
        // only their count matters to the budget).
        let per_cell = 4 * PLACES_WITH_QUARTERS * size_of::<SourceCell>();
        let first = kept.cells[0];
        kept.cells
            .resize(NEAR_FIELD_BUDGET_BYTES / per_cell + 1, first);
        let kept = kept.keeping_near_field();
        assert!(kept.near_field.is_empty());
        let quarters = kept.quarters(&mesh, &first);
        assert!(matches!(quarters, Cow::Owned(_)));
        let (_, loose) = corner_shot(false);
        assert_eq!(
            quarters.iter().map(|c| c.key).collect::<Vec<_>>(),
            loose
                .quarters(&mesh, &first)
                .iter()
                .map(|c| c.key)
                .collect::<Vec<_>>()
        );
    }
}
