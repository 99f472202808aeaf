//! Adaptive meshing: mesh refinement driven by the solver. Solve, split the
//! elements where the light changes, carry the solution over, re-gather the
//! new vertices, and solve on (Cohen, Greenberg, Immel & Brock 1986: patches
//! shoot, elements receive and are subdivided).
//!
//! A round: progressive refinement to the residual on the current mesh
//! ([`crate::solve`]); then the leaves are probed and those where the
//! interpolation misses the light, or a shadow boundary crosses, are marked
//! (`split_decision`); they are split, largest error first, while the element
//! limit allows and their halves stay at least `min_element_size` long; the
//! solution is carried over to the refined mesh and its new vertices take what
//! a gather from the shots so far finds there (`gatherer`, `carry_over`),
//! so that emitted = absorbed + unshot + lost still holds; and the solve goes
//! on from that state.
//!
//! The refiner sees the solver only through its public state
//! ([`SolverState`], [`ProgressiveSolver::state`], [`ProgressiveSolver::resume`]):
//! data flows from `solve` to here, never back.

mod carry_over;
mod gatherer;
mod split_decision;

pub use gatherer::{DOMINANT_SHARE, GATHER_CELLS_FACTOR, MAX_DOMINANT};
pub use split_decision::{NOISE_MARGIN, PARTLY_VISIBLE};

use carry_over::{book_regathered, carry_over, new_vertices};
use gatherer::Gatherer;
use split_decision::{LeafKey, Probed, probe_leaves};

use crate::error::{Error, Result};
use crate::form_factor::EdgeCache;
use crate::mesh::Mesh;
use crate::ray_caster::RayCaster;
use crate::scene::Meshing;
use crate::scene::{EstimatorKind, SolverSettings};
use crate::solve::{Progress, ProgressiveSolver, Solution, SolverState, StopReason, booked_power};
use glam::Vec3;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::HashSet;
use std::time::Instant;

/// Refinement rounds at most (each at least halves the smallest elements).
pub const MAX_ROUNDS: usize = 12;

/// Why refinement stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RefinementStop {
    /// No element varies by more than the tolerance (or they are at the
    /// minimum size).
    WithinTolerance,
    /// The element limit was reached.
    ElementLimit,
    /// [`MAX_ROUNDS`] rounds were taken.
    RoundLimit,
    /// The solve stopped early (interrupt or shot limit) and refinement with it.
    SolveStopped,
}

/// What adaptive meshing did.
#[derive(Clone, Debug, Serialize)]
pub struct RefinementStats {
    /// Refinement rounds (solves) taken.
    pub rounds: usize,
    /// Elements of the starting (uniform) mesh.
    pub initial_elements: usize,
    /// Elements after refinement.
    pub elements: usize,
    /// Leaves split, balance splits included.
    pub splits: usize,
    /// Element centres probed (gathered) to decide on splits.
    pub probes: usize,
    /// Leaves marked for splitting by the shadow-boundary test alone: their
    /// probes were within tolerance, but a dominant shooter is partly visible.
    pub shadow_marked: usize,
    /// Vertices whose view of the dominant shooters was gathered for that test.
    pub visibility_points: usize,
    /// Leaves whose probe error exceeded the threshold but was held as the
    /// visibility sampling's noise (not over [`NOISE_MARGIN`] × it); a shadow
    /// boundary may still have split them.
    pub noise_held: usize,
    /// New vertices given gathered values (probed centres reused).
    pub regathered_vertices: usize,
    /// Shadow rays of the re-gathers.
    pub regather_rays: u64,
    /// Wall time of probing, splitting and re-gathering, seconds.
    pub regather_seconds: f64,
    /// Source cells the gathers (probes and new vertices) evaluated: per point,
    /// Σ over gathered patches of their cells.
    pub regather_cells: u64,
    /// What replaying the shot history would have evaluated at the same points:
    /// per point, Σ over past shots of their cells.
    pub replay_cells: u64,
    /// The split tolerance.
    pub tolerance: f32,
    /// The smallest element edge allowed, metres.
    pub min_element_size: f32,
    /// The element limit.
    pub max_elements: usize,
    /// Why refinement stopped.
    pub stop: RefinementStop,
}

/// A refined mesh, the solution on it, and what refinement did.
pub struct Refined {
    /// The mesh as refinement left it.
    pub mesh: Mesh,
    /// The solution on `mesh`; its `stats.seconds` is the whole refinement's.
    pub solution: Solution,
    /// What refinement did.
    pub stats: RefinementStats,
}

/// Solves `mesh` with adaptive refinement; returns the refined mesh, its
/// solution and what refinement did. `observer` sees every shot of every
/// round and may stop the solve (and refinement with it) by returning false.
pub fn solve(
    mesh: Mesh,
    caster: &RayCaster,
    settings: &SolverSettings,
    meshing: &Meshing,
    mut observer: impl FnMut(&Progress) -> bool,
) -> Result<Refined> {
    if settings.estimator != EstimatorKind::Vertex {
        return Err(Error::invalid(
            "mesh.meshing",
            "Adaptive meshing re-gathers new vertices with the source-to-vertex estimator: use solver.estimator Vertex (--estimator vertex)",
        ));
    }
    let start = Instant::now();
    caster.take_ray_count();
    let limit = meshing.element_limit(mesh.elements.len());
    let mut rounds = Rounds {
        caster,
        settings,
        meshing,
        limit,
        stats: RefinementStats::before(mesh.elements.len(), meshing, limit),
        assessed: HashSet::new(),
    };
    let mut mesh = mesh;
    let mut state: Option<SolverState> = None;
    // Set when the element limit cut the last refinement short.
    let mut full = false;
    loop {
        let mut solver = match state.take() {
            None => ProgressiveSolver::new(&mesh, caster, settings)?,
            Some(s) => ProgressiveSolver::resume(&mesh, caster, settings, s)?,
        };
        let stop = rounds.solve(&mut solver, &mut observer);
        let t = Instant::now();
        let split = match rounds.stop_before_probing(stop, full, mesh.elements.len()) {
            Some(why) => Err(why),
            None => rounds.probe_and_split(&mesh, &solver),
        };
        rounds.stats.regather_seconds += t.elapsed().as_secs_f64();
        let split = match split {
            Ok(split) => split,
            Err(why) => {
                let mut stats = rounds.stats;
                stats.stop = why;
                stats.elements = mesh.elements.len();
                let solution =
                    solver.finish(stop, caster.take_ray_count(), start.elapsed().as_secs_f64());
                return Ok(Refined {
                    mesh,
                    solution,
                    stats,
                });
            }
        };
        let state_before = solver.into_state();
        let books_before = booked_power(&mesh, settings, &state_before);
        let mut carried = carry_over(
            &mesh,
            &split.mesh,
            &split.old_to_new,
            &split.fresh,
            state_before,
        );
        book_regathered(&mut carried, &split.fresh, &split.values);
        // What the same light is booked as on the refined mesh, less what it
        // was on the old one, comes out of `lost`: the coarse mesh's
        // quadrature error, found now.
        carried.lost -= booked_power(&split.mesh, settings, &carried) - books_before;
        mesh = split.mesh;
        state = Some(carried);
        // With the limit reached, the next solve is the last.
        full = split.hit_limit;
    }
}

impl RefinementStats {
    /// Nothing done yet to a mesh of `elements` elements.
    fn before(elements: usize, meshing: &Meshing, max_elements: usize) -> Self {
        Self {
            rounds: 0,
            initial_elements: elements,
            elements,
            splits: 0,
            probes: 0,
            shadow_marked: 0,
            visibility_points: 0,
            noise_held: 0,
            regathered_vertices: 0,
            regather_rays: 0,
            regather_seconds: 0.0,
            regather_cells: 0,
            replay_cells: 0,
            tolerance: meshing.tolerance,
            min_element_size: meshing.min_element_size,
            max_elements,
            stop: RefinementStop::WithinTolerance,
        }
    }
}

/// A mesh one round's splits made, with the irradiance gathered at its new
/// vertices.
struct Split {
    /// The refined mesh.
    mesh: Mesh,
    /// Per vertex of the mesh before: its index in `mesh`.
    old_to_new: Vec<u32>,
    /// The vertices of `mesh` the mesh before did not have.
    fresh: Vec<u32>,
    /// Gathered irradiance at `fresh`, W·m⁻².
    values: Vec<Vec3>,
    /// Whether the element limit cut the splits short.
    hit_limit: bool,
}

/// The refinement's settings, and what it has done and learnt over its rounds.
struct Rounds<'a> {
    caster: &'a RayCaster,
    settings: &'a SolverSettings,
    meshing: &'a Meshing,
    /// The element limit.
    limit: usize,
    stats: RefinementStats,
    /// Leaves probed and found within tolerance: not probed again.
    assessed: HashSet<LeafKey>,
}

impl Rounds<'_> {
    /// A round's solve: shoots until the residual, the shot limit or the
    /// observer says stop; says which.
    fn solve(
        &mut self,
        solver: &mut ProgressiveSolver,
        observer: impl FnMut(&Progress) -> bool,
    ) -> StopReason {
        let stop = solver.run_until(observer);
        self.stats.rounds += 1;
        stop
    }

    /// Why refinement ends after a solve that stopped for `stop`, on a mesh
    /// of `elements` elements, before probing; `None` when it goes on.
    fn stop_before_probing(
        &self,
        stop: StopReason,
        full: bool,
        elements: usize,
    ) -> Option<RefinementStop> {
        if stop != StopReason::Converged {
            Some(RefinementStop::SolveStopped)
        } else if full || elements + 3 > self.limit {
            Some(RefinementStop::ElementLimit)
        } else if self.stats.rounds > MAX_ROUNDS {
            Some(RefinementStop::RoundLimit)
        } else {
            None
        }
    }

    /// Probes `mesh`'s leaves against `solver`'s solution, splits those that
    /// need it and gathers the new vertices; or says why refinement ends.
    fn probe_and_split(
        &mut self,
        mesh: &Mesh,
        solver: &ProgressiveSolver,
    ) -> std::result::Result<Split, RefinementStop> {
        let gatherer = Gatherer::new(
            mesh,
            self.caster,
            self.settings,
            solver.state(),
            self.stats.rounds as u64,
        );
        let probed = probe_leaves(
            mesh,
            &gatherer,
            solver.irradiance(),
            solver.ambient(),
            self.meshing,
            &self.assessed,
        );
        // What replaying every shot so far would cost per point, in cells.
        let shot_cells = solver.state().cells_shot;
        self.count_probes(&probed, &gatherer, shot_cells);
        for &e in &probed.within {
            let el = &mesh.elements[e as usize];
            self.assessed.insert((el.piece, el.level, el.cell));
        }
        let (refined, old_to_new, splits, hit_limit) =
            mesh.refined_within(&probed.split, self.limit);
        if probed.split.is_empty() {
            return Err(RefinementStop::WithinTolerance);
        }
        if splits == 0 {
            return Err(RefinementStop::ElementLimit);
        }
        let fresh = new_vertices(&refined, &old_to_new);
        let values = self.gather_fresh(&refined, &fresh, &probed, &gatherer, shot_cells);
        self.stats.splits += splits;
        Ok(Split {
            mesh: refined,
            old_to_new,
            fresh,
            values,
            hit_limit,
        })
    }

    /// Books what the probes did.
    fn count_probes(&mut self, probed: &Probed, gatherer: &Gatherer, shot_cells: u64) {
        let stats = &mut self.stats;
        stats.probes += probed.probes;
        stats.shadow_marked += probed.shadow_marked;
        stats.noise_held += probed.noise_held;
        stats.visibility_points += probed.visibility_points;
        stats.regather_rays += probed.rays;
        // A replay would have each shot's part of a vertex for free: the
        // visibility gathers count against the re-gather.
        stats.regather_cells += gatherer.cells_per_point() * probed.probes as u64
            + gatherer.dominant_cells()
                * (probed.visibility_points + probed.resampled_points) as u64;
        stats.replay_cells += shot_cells * probed.probes as u64;
        self.caster.count_rays(probed.rays);
    }

    /// Irradiance at the `fresh` vertices of `refined`, W·m⁻²: a probed
    /// node's gather is its vertex's value, the rest are gathered now.
    fn gather_fresh(
        &mut self,
        refined: &Mesh,
        fresh: &[u32],
        probed: &Probed,
        gatherer: &Gatherer,
        shot_cells: u64,
    ) -> Vec<Vec3> {
        let gathered: Vec<Option<(Vec3, u64)>> = fresh
            .par_iter()
            .map_init(EdgeCache::default, |cache, &v| {
                let vertex = &refined.vertices[v as usize];
                match probed.values.get(&(vertex.piece, vertex.node)) {
                    Some(_) => None,
                    None => Some(gatherer.at(vertex.piece, vertex.position, cache)),
                }
            })
            .collect();
        let values = fresh
            .iter()
            .zip(&gathered)
            .map(|(&v, g)| match g {
                Some((e, _)) => *e,
                None => {
                    let vertex = &refined.vertices[v as usize];
                    probed.values[&(vertex.piece, vertex.node)]
                }
            })
            .collect();
        let new_points = gathered.iter().flatten().count() as u64;
        let rays: u64 = gathered.iter().flatten().map(|g| g.1).sum();
        self.stats.regather_rays += rays;
        self.stats.regathered_vertices += fresh.len();
        self.stats.regather_cells += gatherer.cells_per_point() * new_points;
        self.stats.replay_cells += shot_cells * new_points;
        self.caster.count_rays(rays);
        values
    }
}
