//! Adaptive meshing: solve, split the elements where the light changes, carry
//! the solution over, re-gather the new vertices, and solve on (Cohen, Greenberg,
//! Immel & Brock 1986: patches shoot, elements receive and are subdivided).
//!
//! A round: progressive refinement to the residual on the current mesh; then
//! every leaf not yet assessed is probed at the five nodes a split would add
//! (its edge midpoints and centre), each gathered once, and the leaves where
//! the solution at one of them differs from what the leaf interpolates there
//! (the mean of that edge's or diagonal's ends) by more than `tolerance` × the
//! scene's mean irradiance, in reflected luminance Y(ρ·ΔE), are split, largest
//! error first, while the element limit allows and their halves stay at least
//! `min_element_size` long. The probes measure the interpolation error
//! itself: a linear gradient, however steep, is not refined, while a shadow
//! edge, a contact line or a small shadow between the vertices is. A probed
//! node becomes a vertex when its leaf splits, so its gather is not wasted.
//!
//! Carrying over: old vertices keep their values; a new vertex first takes the
//! old mesh's interpolant at its place. Children triangulate inside their parent's
//! triangles (see [`crate::mesh::Element::anti_diagonal`]), so that step changes no
//! integral: energy stays booked. Then each new vertex is re-gathered from every
//! patch's already-shot radiosity Le·[shot] + ρ(E − ΔE): the light all past shots
//! would have brought it had it existed. The difference to the interpolant is the
//! coarse mesh's quadrature error: it is added to E and to ΔE (so the patch
//! re-shoots what it now knows it received, or takes back what it did not), and
//! taken from `lost` (the power past shots sent that no receiver took). Hence
//! emitted = absorbed + unshot + lost still holds after every round.
//!
//! Why re-gather rather than replay a shot history: a replay evaluates every
//! shot for each new vertex, a re-gather every patch once; a solve takes several
//! shots per patch (docs/meshing.md gives the measured ratio), and a history would
//! also have to keep each shot's frozen radiosity field.

use super::{Progress, ProgressiveSolver, Solution, SolverState, StopReason};
use crate::color::luminance;
use crate::error::{Error, Result};
use crate::form_factor::{EdgeCache, Shot, SourceToVertex};
use crate::mesh::Mesh;
use crate::random;
use crate::ray_caster::RayCaster;
use crate::scene::Meshing;
use crate::scene::desc::{EstimatorKind, SolverDesc};
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::{HashMap, HashSet};
use std::time::Instant;

/// A gather samples each reflector with this many times its shooter cells.
pub const GATHER_CELLS_FACTOR: usize = 4;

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

/// Solves `mesh` with adaptive refinement; returns the refined mesh and its
/// solution (whose `stats.refinement` says what refinement did).
pub fn solve(
    mesh: Mesh,
    caster: &RayCaster,
    settings: &SolverDesc,
    meshing: &Meshing,
    mut observer: impl FnMut(&Progress) -> bool,
) -> Result<(Mesh, Solution)> {
    if settings.estimator != EstimatorKind::Vertex {
        return Err(Error::invalid(
            "mesh.meshing",
            "Adaptive meshing re-gathers new vertices with the source-to-vertex estimator: use solver.estimator Vertex (--estimator vertex)",
        ));
    }
    let start = Instant::now();
    caster.take_ray_count();
    let limit = meshing.element_limit(mesh.elements.len());
    let mut stats = RefinementStats {
        rounds: 0,
        initial_elements: mesh.elements.len(),
        elements: mesh.elements.len(),
        splits: 0,
        probes: 0,
        regathered_vertices: 0,
        regather_rays: 0,
        regather_seconds: 0.0,
        regather_cells: 0,
        replay_cells: 0,
        tolerance: meshing.tolerance,
        min_element_size: meshing.min_element_size,
        max_elements: limit,
        stop: RefinementStop::WithinTolerance,
    };
    // Cells per shot, summed over the solve so far (for the replay comparison).
    let mut shot_cells = 0u64;
    // Leaves probed and found within tolerance: not probed again.
    let mut assessed: HashSet<(u32, u8, [u32; 2])> = HashSet::new();
    let mut mesh = mesh;
    let mut state: Option<SolverState> = None;
    // Set when the element limit cut the last refinement short.
    let mut full = false;
    loop {
        let mut solver = match state.take() {
            None => ProgressiveSolver::new(&mesh, caster, settings)?,
            Some(s) => ProgressiveSolver::resume(&mesh, caster, settings, s)?,
        };
        let shots_before = solver.shots;
        let stop = solver.run_until(&mut observer);
        stats.rounds += 1;
        shot_cells += (solver.shots - shots_before) as u64 * settings.shooter_cells as u64;
        let why = if stop != StopReason::Converged {
            Some(RefinementStop::SolveStopped)
        } else if full || mesh.elements.len() + 3 > limit {
            Some(RefinementStop::ElementLimit)
        } else if stats.rounds > MAX_ROUNDS {
            Some(RefinementStop::RoundLimit)
        } else {
            None
        };
        let t = Instant::now();
        // Probe, split and gather, or say why not.
        let plan = match why {
            Some(why) => Err(why),
            None => {
                let gatherer = Gatherer::new(&mesh, caster, settings, &solver, stats.rounds as u64);
                let ambient = solver.ambient();
                let probed = probe_leaves(
                    &mesh,
                    &gatherer,
                    &solver.irradiance,
                    ambient,
                    meshing,
                    &assessed,
                );
                stats.probes += probed.probes;
                stats.regather_rays += probed.rays;
                stats.regather_cells += gatherer.cells_per_point() * probed.probes as u64;
                stats.replay_cells += shot_cells * probed.probes as u64;
                caster.count_rays(probed.rays);
                for &e in &probed.within {
                    let el = &mesh.elements[e as usize];
                    assessed.insert((el.piece, el.level, el.cell));
                }
                let (refined, old_to_new, splits, hit_limit) =
                    mesh.refined_within(&probed.split, limit);
                if probed.split.is_empty() {
                    Err(RefinementStop::WithinTolerance)
                } else if splits == 0 {
                    Err(RefinementStop::ElementLimit)
                } else {
                    let fresh = new_vertices(&refined, &old_to_new);
                    // A probed node's gather is its vertex's value; the rest
                    // are gathered now.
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
                    let values: Vec<Vec3> = fresh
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
                    stats.regather_rays += rays;
                    stats.regathered_vertices += fresh.len();
                    stats.regather_cells += gatherer.cells_per_point() * new_points;
                    stats.replay_cells += shot_cells * new_points;
                    stats.splits += splits;
                    caster.count_rays(rays);
                    Ok((refined, old_to_new, fresh, values, hit_limit))
                }
            }
        };
        stats.regather_seconds += t.elapsed().as_secs_f64();
        let (refined, old_to_new, fresh, values, hit_limit) = match plan {
            Ok(plan) => plan,
            Err(why) => {
                stats.stop = why;
                stats.elements = mesh.elements.len();
                let mut solution =
                    solver.finish(stop, caster.take_ray_count(), start.elapsed().as_secs_f64());
                solution.stats.refinement = Some(stats);
                return Ok((mesh, solution));
            }
        };
        let mut carried = carry_over(&mesh, &refined, &old_to_new, &fresh, solver.into_state());
        book_regathered(&refined, &mut carried, &fresh, &values);
        mesh = refined;
        state = Some(carried);
        // With the limit reached, the next solve is the last.
        full = hit_limit;
    }
}

/// What probing the leaves found.
struct Probed {
    /// Leaves to split, largest interpolation error first.
    split: Vec<u32>,
    /// Leaves probed and found within tolerance.
    within: Vec<u32>,
    /// Irradiance gathered at probed nodes, by (piece, node).
    values: HashMap<(u32, u64), Vec3>,
    /// Points gathered.
    probes: usize,
    /// Shadow rays the probes took.
    rays: u64,
}

/// The five nodes a split adds to a leaf (edge midpoints 0–3, then the
/// centre), and for each the two corners whose mean the leaf interpolates there
/// (ignoring T-vertices: what the leaf itself represents).
fn split_nodes(mesh: &Mesh, e: u32) -> [(u64, Vec3, [u32; 2]); 5] {
    let el = &mesh.elements[e as usize];
    let piece = &mesh.pieces[el.piece as usize];
    let (i, j) = (2 * el.cell[0], 2 * el.cell[1]);
    let at = |x: u32, y: u32| {
        let (key, uv) = piece.node_at(el.level + 1, x, y);
        (key, piece.point(uv.x, uv.y))
    };
    let v = el.vertices;
    let diagonal = if el.anti_diagonal {
        [v[1], v[3]]
    } else {
        [v[0], v[2]]
    };
    let nodes = [
        (at(i + 1, j), [v[0], v[1]]),
        (at(i + 2, j + 1), [v[1], v[2]]),
        (at(i + 1, j + 2), [v[2], v[3]]),
        (at(i, j + 1), [v[3], v[0]]),
        (at(i + 1, j + 1), diagonal),
    ];
    nodes.map(|((key, p), ends)| (key, p, ends))
}

/// Probes every splittable leaf not yet assessed at the five nodes a split
/// would add (its edge midpoints and centre), and marks for splitting those
/// where the solution at one of them differs from what the leaf interpolates
/// there (the mean of that edge's or diagonal's ends) by more than
/// `tolerance` × the scene's mean irradiance, in reflected luminance
/// Y(ρ·ΔE). A node that is already a vertex (a T-vertex, a fan's centre) is
/// read, the others are gathered once per round and, when the leaf splits,
/// become its new vertices' values.
fn probe_leaves(
    mesh: &Mesh,
    gatherer: &Gatherer,
    irradiance: &[Vec3],
    ambient: Vec3,
    meshing: &Meshing,
    assessed: &HashSet<(u32, u8, [u32; 2])>,
) -> Probed {
    let (mut sum, mut area) = (0.0f64, 0.0f64);
    for (v, vertex) in mesh.vertices.iter().enumerate() {
        sum += luminance(irradiance[v] + ambient) as f64 * vertex.area_weight as f64;
        area += vertex.area_weight as f64;
    }
    let threshold = meshing.tolerance * (sum / area.max(f64::MIN_POSITIVE)) as f32;
    let candidates: Vec<u32> = (0..mesh.elements.len() as u32)
        .filter(|&e| {
            let el = &mesh.elements[e as usize];
            el.level < mesh.pieces[el.piece as usize].max_level
                && mesh.element_extent(e) >= 2.0 * meshing.min_element_size
                && !assessed.contains(&(el.piece, el.level, el.cell))
        })
        .collect();
    // Every node to gather, once: those that are not vertices yet.
    let existing: HashMap<(u32, u64), u32> = mesh
        .vertices
        .iter()
        .enumerate()
        .map(|(k, v)| ((v.piece, v.node), k as u32))
        .collect();
    let mut wanted: Vec<(u32, u64, Vec3)> = Vec::new();
    let mut seen: HashSet<(u32, u64)> = HashSet::new();
    let nodes: Vec<[(u64, Vec3, [u32; 2]); 5]> =
        candidates.iter().map(|&e| split_nodes(mesh, e)).collect();
    for (&e, list) in candidates.iter().zip(&nodes) {
        let piece = mesh.elements[e as usize].piece;
        for &(key, p, _) in list {
            if !existing.contains_key(&(piece, key)) && seen.insert((piece, key)) {
                wanted.push((piece, key, p));
            }
        }
    }
    let gathered: Vec<(Vec3, u64)> = wanted
        .par_iter()
        .map_init(EdgeCache::default, |cache, &(piece, _, p)| {
            gatherer.at(piece, p, cache)
        })
        .collect();
    let mut probed = Probed {
        split: Vec::new(),
        within: Vec::new(),
        values: HashMap::with_capacity(wanted.len()),
        probes: wanted.len(),
        rays: gathered.iter().map(|g| g.1).sum(),
    };
    for (&(piece, key, _), &(e, _)) in wanted.iter().zip(&gathered) {
        probed.values.insert((piece, key), e);
    }
    let mut ranked = Vec::new();
    for (&e, list) in candidates.iter().zip(&nodes) {
        let el = &mesh.elements[e as usize];
        let rho = mesh.patches[mesh.pieces[el.piece as usize].patch as usize].reflectance;
        let error = list
            .iter()
            .map(|&(key, _, [a, b])| {
                let value = match existing.get(&(el.piece, key)) {
                    Some(&v) => irradiance[v as usize],
                    None => probed.values[&(el.piece, key)],
                };
                let interpolated = 0.5 * (irradiance[a as usize] + irradiance[b as usize]);
                luminance(rho * (value - interpolated)).abs()
            })
            .fold(0.0, f32::max);
        if error > threshold {
            ranked.push((error, e));
        } else {
            probed.within.push(e);
        }
    }
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    probed.split = ranked.into_iter().map(|(_, e)| e).collect();
    probed
}

/// The state on the refined mesh: old vertices keep their values, the `fresh`
/// ones take the old interpolant at their place.
fn carry_over(
    old: &Mesh,
    new: &Mesh,
    old_to_new: &[u32],
    fresh: &[u32],
    state: SolverState,
) -> SolverState {
    let n = new.vertices.len();
    let mut irradiance = vec![Vec3::ZERO; n];
    let mut unshot = vec![Vec3::ZERO; n];
    for (v, &w) in old_to_new.iter().enumerate() {
        irradiance[w as usize] = state.irradiance[v];
        unshot[w as usize] = state.unshot[v];
    }
    let values: Vec<(Vec3, Vec3)> = fresh
        .par_iter()
        .map(|&v| {
            let vertex = &new.vertices[v as usize];
            let piece = &new.pieces[vertex.piece as usize];
            let uv = piece.node_parameters(vertex.node);
            let (e, _, _) = old.leaf_at(vertex.piece, uv);
            old.interpolation(e, vertex.position).iter().fold(
                (Vec3::ZERO, Vec3::ZERO),
                |(a, b), &(k, w)| {
                    (
                        a + w * state.irradiance[k as usize],
                        b + w * state.unshot[k as usize],
                    )
                },
            )
        })
        .collect();
    for (&v, (e, de)) in fresh.iter().zip(values) {
        irradiance[v as usize] = e;
        unshot[v as usize] = de;
    }
    SolverState {
        irradiance,
        unshot,
        ..state
    }
}

/// Gathers irradiance at any surface point from every patch's already-shot
/// radiosity Le·[shot] + ρ(E − ΔE), with the source-to-vertex estimator.
struct Gatherer<'a> {
    mesh: &'a Mesh,
    caster: &'a RayCaster,
    estimator: SourceToVertex,
    shots: Vec<Shot>,
    reachable: Vec<Vec<bool>>,
}

impl<'a> Gatherer<'a> {
    fn new(
        mesh: &'a Mesh,
        caster: &'a RayCaster,
        settings: &SolverDesc,
        solver: &ProgressiveSolver,
        round: u64,
    ) -> Self {
        // Already-shot irradiance E − ΔE: with ρ (and Le where the emission was
        // shot) it is the radiosity every past shot together has sent.
        let shot_irradiance: Vec<Vec3> = solver
            .irradiance
            .iter()
            .zip(&solver.unshot)
            .map(|(e, de)| *e - *de)
            .collect();
        let shots: Vec<Shot> = (0..mesh.patches.len() as u32)
            .filter_map(|j| {
                // An emitter is sampled as its emission shot was, so new
                // vertices see the same shadow samples as their neighbours.
                let seed = solver.first_shot_seeds[j as usize].unwrap_or_else(|| {
                    random::hash(settings.seed, &[0x4e47_4154, round, j as u64])
                });
                // A reflector shot several times, each with its own jitter, so
                // the vertices it lit average several sample patterns: one
                // gather of it takes GATHER_CELLS_FACTOR times the cells to be
                // as smooth. An emitter shot its emission once, with this seed.
                let emitter = mesh.patches[j as usize].emission.max_element() > 0.0;
                let cells = if emitter {
                    settings.shooter_cells
                } else {
                    settings.shooter_cells * GATHER_CELLS_FACTOR
                };
                let shot = Shot::new(
                    mesh,
                    j,
                    &shot_irradiance,
                    !solver.emission_pending[j as usize],
                    cells,
                    settings.source_radiosity,
                    seed,
                );
                shot.vertex_radiosity
                    .iter()
                    .any(|b| *b != Vec3::ZERO)
                    .then_some(shot)
            })
            .collect();
        let reachable = shots
            .iter()
            .map(|s| SourceToVertex::reachable(s, mesh))
            .collect();
        Self {
            mesh,
            caster,
            estimator: SourceToVertex {
                far_field: settings.far_field,
            },
            shots,
            reachable,
        }
    }

    /// Irradiance at surface point `p` of `piece`, W·m⁻², and the rays taken.
    fn at(&self, piece: u32, p: Vec3, cache: &mut EdgeCache) -> (Vec3, u64) {
        self.shots
            .iter()
            .zip(&self.reachable)
            .fold((Vec3::ZERO, 0), |(e, r), (shot, reach)| {
                let (de, rays) = self.estimator.point_irradiance(
                    shot,
                    self.mesh,
                    self.caster,
                    reach,
                    piece,
                    p,
                    cache,
                );
                (e + de, r + rays)
            })
    }

    /// Source cells one gather evaluates (before near-field subdivision).
    fn cells_per_point(&self) -> u64 {
        self.shots.iter().map(|s| s.cells.len() as u64).sum()
    }
}

/// The vertices of `refined` that the mesh before it did not have.
fn new_vertices(refined: &Mesh, old_to_new: &[u32]) -> Vec<u32> {
    let mut is_old = vec![false; refined.vertices.len()];
    for &w in old_to_new {
        is_old[w as usize] = true;
    }
    (0..refined.vertices.len() as u32)
        .filter(|&v| !is_old[v as usize])
        .collect()
}

/// Sets the fresh vertices' gathered irradiance and books the difference to
/// their interpolated values (see the module docs).
fn book_regathered(mesh: &Mesh, state: &mut SolverState, fresh: &[u32], gathered: &[Vec3]) {
    let mut found = DVec3::ZERO;
    for (&v, &e) in fresh.iter().zip(gathered) {
        let v = v as usize;
        let correction = e - state.irradiance[v];
        state.irradiance[v] = e;
        state.unshot[v] += correction;
        found += correction.as_dvec3() * mesh.vertices[v].area_weight as f64;
    }
    state.lost -= found;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::scene;

    const ROOM: &str = r#"(
        materials: {
            "wall": (reflectance: (0.5, 0.5, 0.5)),
            "lamp": (reflectance: (0, 0, 0), emission: (1, 1, 1)),
            "block": (reflectance: (0.3, 0.3, 0.3)),
        },
        objects: [
            (name: "room", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: true), material: "wall"),
            (name: "lamp", shape: Quad([(0.4, 0.99, 0.4), (0.6, 0.99, 0.4), (0.6, 0.99, 0.6), (0.4, 0.99, 0.6)]), material: "lamp"),
            (name: "block", shape: Box(min: (0.3, 0, 0.3), max: (0.5, 0.3, 0.5)), material: "block"),
        ],
        mesh: (element_size: 0.125),
    )"#;

    #[test]
    fn a_gather_at_existing_vertices_reproduces_their_irradiance() {
        let s = scene(ROOM);
        let mesh = Mesh::build(&s, s.element_size).unwrap();
        let caster = RayCaster::new(&mesh);
        let mut solver = ProgressiveSolver::new(&mesh, &caster, &s.solver).unwrap();
        solver.run_until(|_| true);
        let gatherer = Gatherer::new(&mesh, &caster, &s.solver, &solver, 1);
        let mut cache = EdgeCache::default();
        let (mut solved, mut gathered) = (0.0f64, 0.0f64);
        for (v, vertex) in mesh.vertices.iter().enumerate() {
            let (e, _) = gatherer.at(vertex.piece, vertex.position, &mut cache);
            gathered += (e.x * vertex.area_weight) as f64;
            solved += (solver.irradiance[v].x * vertex.area_weight) as f64;
        }
        // The solve stopped at 0.1 % unshot, and the gather samples each
        // reflector once where the solve sampled it in every shot it took: the
        // two integrals agree to well under 1 %.
        let error = (gathered - solved) / solved;
        assert!(error.abs() < 0.01, "{error}");
    }
}
