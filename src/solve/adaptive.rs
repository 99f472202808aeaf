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
//! A leaf is split too where a dominant emitter is partly visible from it (a
//! shadow boundary crosses it) and the step that makes in reflected light,
//! halved, exceeds the same threshold: see [`shadow_boundary_error`].
//! And a probe's error counts only where it stands out of the noise of the
//! estimator's own visibility sampling, measured by sampling the dominant
//! emitters' visibility a second time at the probe ([`NOISE_MARGIN`]).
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
use crate::scene::{EstimatorKind, SolverSettings};
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::{HashMap, HashSet};
use std::time::Instant;

/// A gather samples each reflector with this many times its shooter cells.
pub const GATHER_CELLS_FACTOR: usize = 4;

/// Shooters are dominant when they are emitters with at least this share of the
/// strongest emitter's power.
pub const DOMINANT_SHARE: f32 = 0.1;
/// Dominant shooters watched for partial visibility at most (the strongest).
pub const MAX_DOMINANT: usize = 4;
/// A leaf sees a dominant shooter partly (a shadow boundary crosses it) when
/// the fraction of the shooter seen ranges over at least this much across the
/// leaf's corners and split nodes; a gentler range is a wide penumbra, which
/// the interpolation probes judge on their own.
pub const PARTLY_VISIBLE: f32 = 0.5;

/// A probe's interpolation error splits its leaf only when it is at least
/// this many times the sampling noise of the dominant shooters' visibility
/// there (see [`Gatherer::resampled_difference`]): splitting cannot remove
/// the estimator's own noise, only chase it.
pub const NOISE_MARGIN: f32 = 2.0;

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

/// Solves `mesh` with adaptive refinement; returns the refined mesh and its
/// solution (whose `stats.refinement` says what refinement did).
pub fn solve(
    mesh: Mesh,
    caster: &RayCaster,
    settings: &SolverSettings,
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
    /// Leaves split for a shadow boundary alone (their probes were within
    /// tolerance).
    shadow_marked: usize,
    /// Vertices whose view of the dominant shooters was gathered.
    visibility_points: usize,
    /// Leaves whose probe error exceeded the threshold but not
    /// [`NOISE_MARGIN`] × the visibility sampling's noise.
    noise_held: usize,
    /// Probes where a dominant shooter's visibility was sampled again.
    resampled_points: usize,
}

/// A lower bound on the interpolation error a shadow boundary crossing a leaf
/// leaves somewhere in it, in reflected luminance, W·m⁻²; zero when no dominant
/// shooter is partly visible from the leaf.
///
/// `points` are what the leaf's corners and split nodes saw of the first
/// `dominant` shooters. Where the seen fraction ranges over Δf ≥
/// [`PARTLY_VISIBLE`], the shooter's reflected light Y(ρ·E_unoccluded) drops by
/// about J = Δf · max Y(ρ·E_unoccluded) across the boundary; linear
/// interpolation across a step of J is off by at least J / 2 on one side of it,
/// whatever values the vertices hold. The probes can pass such a leaf when the
/// boundary falls between them, or when they sit where the interpolant happens
/// to be right.
fn shadow_boundary_error<'s>(
    points: impl Iterator<Item = &'s Seen>,
    dominant: usize,
    rho: Vec3,
) -> f32 {
    let mut range = [(f32::INFINITY, f32::NEG_INFINITY, 0.0f32); MAX_DOMINANT];
    for seen in points {
        for (d, &(visible, unoccluded)) in seen.iter().take(dominant).enumerate() {
            let full = luminance(unoccluded);
            // A point that faces away from the shooter says nothing about
            // its visibility.
            if full > 0.0 {
                let f = (luminance(visible) / full).clamp(0.0, 1.0);
                let r = &mut range[d];
                *r = (r.0.min(f), r.1.max(f), r.2.max(luminance(rho * unoccluded)));
            }
        }
    }
    range
        .iter()
        .filter(|r| r.1 - r.0 >= PARTLY_VISIBLE)
        .map(|r| 0.5 * (r.1 - r.0) * r.2)
        .fold(0.0, f32::max)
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
    // Each probe: its irradiance, rays, view of the dominant shooters, and the
    // resampled difference of their part.
    let gathered: Vec<(Vec3, u64, Seen, Vec3, bool)> = wanted
        .par_iter()
        .map_init(EdgeCache::default, |cache, &(piece, _, p)| {
            let (e, rays, seen) = gatherer.at_seeing(piece, p, cache);
            let (difference, more) = gatherer.resampled_difference(piece, p, &seen, cache);
            (e, rays + more, seen, difference, more > 0)
        })
        .collect();
    // What the vertices among the candidates' corners and split nodes see of
    // the dominant shooters (the solve keeps only their sum).
    let mut watched: Vec<u32> = Vec::new();
    if !gatherer.dominant.is_empty() {
        let mut is_watched = vec![false; mesh.vertices.len()];
        for (&e, list) in candidates.iter().zip(&nodes) {
            let el = &mesh.elements[e as usize];
            let at_nodes = list.iter().filter_map(|n| existing.get(&(el.piece, n.0)));
            for &v in el.vertices.iter().chain(at_nodes) {
                if !is_watched[v as usize] {
                    is_watched[v as usize] = true;
                    watched.push(v);
                }
            }
        }
    }
    let watched_seen: Vec<(Seen, u64)> = watched
        .par_iter()
        .map_init(EdgeCache::default, |cache, &v| {
            let vertex = &mesh.vertices[v as usize];
            gatherer.seeing(vertex.piece, vertex.position, cache)
        })
        .collect();
    let vertex_seen: HashMap<u32, Seen> = watched
        .iter()
        .zip(&watched_seen)
        .map(|(&v, &(seen, _))| (v, seen))
        .collect();
    let mut probed = Probed {
        split: Vec::new(),
        within: Vec::new(),
        values: HashMap::with_capacity(wanted.len()),
        probes: wanted.len(),
        rays: gathered.iter().map(|g| g.1).sum::<u64>()
            + watched_seen.iter().map(|w| w.1).sum::<u64>(),
        shadow_marked: 0,
        visibility_points: watched.len(),
        noise_held: 0,
        resampled_points: gathered.iter().filter(|g| g.4).count(),
    };
    let mut node_seen: HashMap<(u32, u64), (Seen, Vec3)> = HashMap::with_capacity(wanted.len());
    for (&(piece, key, _), &(e, _, seen, difference, _)) in wanted.iter().zip(&gathered) {
        probed.values.insert((piece, key), e);
        node_seen.insert((piece, key), (seen, difference));
    }
    let mut ranked = Vec::new();
    for (&e, list) in candidates.iter().zip(&nodes) {
        let el = &mesh.elements[e as usize];
        let rho = mesh.patches[mesh.pieces[el.piece as usize].patch as usize].reflectance;
        let interpolation_error = list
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
        // The visibility sampling's noise at the new nodes: a probe error no
        // larger than a few times it is the estimator's staircase, which
        // splitting only follows.
        let noise = list
            .iter()
            .filter_map(|&(key, _, _)| node_seen.get(&(el.piece, key)))
            .map(|&(_, difference)| luminance(rho * difference).abs())
            .fold(0.0, f32::max);
        let interpolation_error = if interpolation_error > NOISE_MARGIN * noise {
            interpolation_error
        } else {
            probed.noise_held += (interpolation_error > threshold) as usize;
            0.0
        };
        let shadow_error = if gatherer.dominant.is_empty() {
            0.0
        } else {
            let points = el
                .vertices
                .iter()
                .map(|v| &vertex_seen[v])
                .chain(
                    list.iter()
                        .map(|&(key, _, _)| match existing.get(&(el.piece, key)) {
                            Some(v) => &vertex_seen[v],
                            None => &node_seen[&(el.piece, key)].0,
                        }),
                );
            shadow_boundary_error(points, gatherer.dominant.len(), rho)
        };
        let error = interpolation_error.max(shadow_error);
        if error > threshold {
            if interpolation_error <= threshold {
                probed.shadow_marked += 1;
            }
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
    /// Indices in `shots` of the dominant shooters: the emitters carrying at
    /// least [`DOMINANT_SHARE`] of the strongest one's power, at most
    /// [`MAX_DOMINANT`].
    dominant: Vec<usize>,
    /// The dominant shooters' shots again with other jitter: their visibility
    /// sampled anew, to measure its noise.
    resampled: Vec<Shot>,
}

/// What a gather at a point saw of each dominant shooter: the irradiance it
/// delivered and the irradiance it would deliver unoccluded, W·m⁻² (RGB).
type Seen = [(Vec3, Vec3); MAX_DOMINANT];

impl<'a> Gatherer<'a> {
    fn new(
        mesh: &'a Mesh,
        caster: &'a RayCaster,
        settings: &SolverSettings,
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
        // Patch j's already-shot radiosity as a shot of `cells` cells.
        let shot_of = |j: u32, cells: usize, seed: u64| {
            Shot::new(
                mesh,
                j,
                &shot_irradiance,
                !solver.emission_pending[j as usize],
                cells,
                settings.source_radiosity,
                seed,
            )
        };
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
                let shot = shot_of(j, cells, seed);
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
        let emitted = |s: &Shot| {
            let p = &mesh.patches[s.patch as usize];
            luminance(p.emission) * p.area
        };
        let strongest = shots.iter().map(emitted).fold(0.0, f32::max);
        let mut dominant: Vec<usize> = (0..shots.len())
            .filter(|&k| strongest > 0.0 && emitted(&shots[k]) >= DOMINANT_SHARE * strongest)
            .collect();
        dominant.sort_by(|&a, &b| {
            emitted(&shots[b])
                .total_cmp(&emitted(&shots[a]))
                .then(a.cmp(&b))
        });
        dominant.truncate(MAX_DOMINANT);
        let resampled = dominant
            .iter()
            .map(|&k| {
                let seed = random::hash(shots[k].seed, &[0x5245_5341, round]);
                shot_of(shots[k].patch, settings.shooter_cells, seed)
            })
            .collect();
        Self {
            mesh,
            caster,
            estimator: SourceToVertex {
                far_field: settings.far_field,
            },
            shots,
            reachable,
            dominant,
            resampled,
        }
    }

    /// [`Gatherer::at`], and what the point saw of each dominant shooter.
    fn at_seeing(&self, piece: u32, p: Vec3, cache: &mut EdgeCache) -> (Vec3, u64, Seen) {
        let mut seen = [(Vec3::ZERO, Vec3::ZERO); MAX_DOMINANT];
        let mut total = (Vec3::ZERO, 0);
        for (k, (shot, reach)) in self.shots.iter().zip(&self.reachable).enumerate() {
            let (e, tally) =
                self.estimator
                    .point_tally(shot, self.mesh, self.caster, reach, piece, p, cache);
            if let Some(d) = self.dominant.iter().position(|&i| i == k) {
                seen[d] = (e, tally.unoccluded);
            }
            total = (total.0 + e, total.1 + tally.rays);
        }
        (total.0, total.1, seen)
    }

    /// What a point sees of each dominant shooter (only those shots are cast),
    /// and the rays taken.
    fn seeing(&self, piece: u32, p: Vec3, cache: &mut EdgeCache) -> (Seen, u64) {
        let mut seen = [(Vec3::ZERO, Vec3::ZERO); MAX_DOMINANT];
        let mut rays = 0;
        for (d, &k) in self.dominant.iter().enumerate() {
            let (e, tally) = self.estimator.point_tally(
                &self.shots[k],
                self.mesh,
                self.caster,
                &self.reachable[k],
                piece,
                p,
                cache,
            );
            seen[d] = (e, tally.unoccluded);
            rays += tally.rays;
        }
        (seen, rays)
    }

    /// Irradiance at surface point `p` of `piece`, W·m⁻², and the rays taken.
    fn at(&self, piece: u32, p: Vec3, cache: &mut EdgeCache) -> (Vec3, u64) {
        let (e, rays, _) = self.at_seeing(piece, p, cache);
        (e, rays)
    }

    /// Source cells one gather evaluates (before near-field subdivision).
    fn cells_per_point(&self) -> u64 {
        self.shots.iter().map(|s| s.cells.len() as u64).sum()
    }

    /// What the dominant shooters partly visible from `p` deliver there with
    /// their visibility sampled afresh, subtracted from what `seen` (the
    /// gather's) says, W·m⁻² (RGB), and the rays taken.
    ///
    /// A penumbra is sampled by one shadow ray per source cell, so the
    /// gathered field there is a staircase about the true one, a step where
    /// each cell's sample goes behind the occluder; the difference of two
    /// independent samplings is √2 times that error's spread. Wholly seen or
    /// wholly hidden shooters add nothing: their cells' factors are exact.
    fn resampled_difference(
        &self,
        piece: u32,
        p: Vec3,
        seen: &Seen,
        cache: &mut EdgeCache,
    ) -> (Vec3, u64) {
        let mut difference = Vec3::ZERO;
        let mut rays = 0;
        for (d, &k) in self.dominant.iter().enumerate() {
            let (visible, unoccluded) = seen[d];
            let partly = luminance(visible) > 0.0 && luminance(visible) < luminance(unoccluded);
            if partly {
                let (e, r) = self.estimator.point_irradiance(
                    &self.resampled[d],
                    self.mesh,
                    self.caster,
                    &self.reachable[k],
                    piece,
                    p,
                    cache,
                );
                difference += visible - e;
                rays += r;
            }
        }
        (difference, rays)
    }

    /// Source cells of the dominant shooters (one [`Gatherer::seeing`]).
    fn dominant_cells(&self) -> u64 {
        self.dominant
            .iter()
            .map(|&k| self.shots[k].cells.len() as u64)
            .sum()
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

    /// The ROOM's floor: the up-facing piece at y = 0.
    fn floor_piece(mesh: &Mesh) -> u32 {
        mesh.pieces
            .iter()
            .position(|p| p.normal.y > 0.99 && p.corners[0].y.abs() < 1e-6)
            .unwrap() as u32
    }

    /// Runs `check` with the solved ROOM, its solver and a gatherer over it.
    fn with_solved_room(check: impl FnOnce(&Mesh, &ProgressiveSolver, &Gatherer)) {
        let s = scene(ROOM);
        let mesh = Mesh::build(&s, s.element_size).unwrap();
        let caster = RayCaster::new(&mesh);
        let mut solver = ProgressiveSolver::new(&mesh, &caster, &s.solver).unwrap();
        solver.run_until(|_| true);
        let gatherer = Gatherer::new(&mesh, &caster, &s.solver, &solver, 1);
        check(&mesh, &solver, &gatherer);
    }

    #[test]
    fn a_gather_at_existing_vertices_reproduces_their_irradiance() {
        with_solved_room(|mesh, solver, gatherer| {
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
        });
    }

    #[test]
    fn the_lamp_is_seen_whole_in_the_open_and_not_at_all_in_the_umbra() {
        with_solved_room(|mesh, _, gatherer| {
            assert_eq!(gatherer.dominant.len(), 1, "one lamp");
            let floor = floor_piece(mesh);
            let mut cache = EdgeCache::default();
            let fraction = |p: Vec3, cache: &mut EdgeCache| {
                let (e, _, seen) = gatherer.at_seeing(floor, p, cache);
                let (visible, unoccluded) = seen[0];
                // The dominant shooter's part is a part of the whole gather.
                assert!(luminance(visible) <= luminance(e) + 1e-6);
                luminance(visible) / luminance(unoccluded)
            };
            // Nothing stands between the far corner of the floor and the lamp.
            assert_eq!(fraction(Vec3::new(0.9, 0.0, 0.9), &mut cache), 1.0);
            // Every segment from the lamp (x, z in [0.4, 0.6] at y 0.99) to
            // (0.28, 0, 0.4) crosses the block's face x = 0.3 below y 0.17.
            assert_eq!(fraction(Vec3::new(0.28, 0.0, 0.4), &mut cache), 0.0);
            // Halfway out of the block's shadow, some of the lamp shows.
            let f = fraction(Vec3::new(0.2, 0.0, 0.4), &mut cache);
            assert!(f > 0.0 && f < 1.0, "{f}");
            // `seeing` casts the dominant shots alone and agrees with `at_seeing`.
            let p = Vec3::new(0.2, 0.0, 0.4);
            let (seen, _) = gatherer.seeing(floor, p, &mut cache);
            assert_eq!(seen[0], gatherer.at_seeing(floor, p, &mut cache).2[0]);
        });
    }

    #[test]
    fn resampling_adds_nothing_where_the_lamp_is_wholly_seen_or_hidden() {
        with_solved_room(|mesh, _, gatherer| {
            let floor = floor_piece(mesh);
            let mut cache = EdgeCache::default();
            let mut difference = |p: Vec3| {
                let (_, _, seen) = gatherer.at_seeing(floor, p, &mut cache);
                gatherer.resampled_difference(floor, p, &seen, &mut cache)
            };
            // Open floor and umbra (as in the test above): every cell's factor
            // is exact and every shadow ray agrees, whatever the jitter.
            assert_eq!(difference(Vec3::new(0.9, 0.0, 0.9)), (Vec3::ZERO, 0));
            assert_eq!(difference(Vec3::new(0.28, 0.0, 0.4)), (Vec3::ZERO, 0));
            // Along a line out of the umbra into the open, the lamp is sampled
            // again where it is partly seen, and there the two samplings of
            // its visibility disagree somewhere, by whole cells: one brings
            // 1/64 of the unoccluded E, π·Le·F ≈ 0.033 W/m² for the 0.2 m lamp
            // 1 m away, so 5e-4 W/m², well over the 1e-4 asked.
            let across: Vec<(Vec3, u64)> = (0..24)
                .map(|k| difference(Vec3::new(0.28 - 0.005 * k as f32, 0.0, 0.4)))
                .collect();
            let resampled = across.iter().filter(|d| d.1 > 0).count();
            assert!(resampled >= 8, "{across:?}");
            assert!(across.iter().any(|d| d.0.x.abs() > 1e-4), "{across:?}");
        });
    }

    fn seen(visible: f32, unoccluded: f32) -> Seen {
        let mut s = [(Vec3::ZERO, Vec3::ZERO); MAX_DOMINANT];
        s[0] = (Vec3::splat(visible), Vec3::splat(unoccluded));
        s
    }

    #[test]
    fn a_shadow_step_across_a_leaf_is_half_the_reflected_jump() {
        let rho = Vec3::splat(0.5);
        // Lit at 2 W/m² on one side, dark on the other: J = 0.5 · 2 = 1.
        let points = [
            seen(2.0, 2.0),
            seen(2.0, 2.0),
            seen(0.0, 2.0),
            seen(0.0, 1.8),
        ];
        let error = shadow_boundary_error(points.iter(), 1, rho);
        assert!((error - 0.5).abs() < 1e-6, "{error}");
        // Only the first `dominant` shooters count.
        assert_eq!(shadow_boundary_error(points.iter(), 0, rho), 0.0);
    }

    #[test]
    fn a_gentle_penumbra_or_a_point_facing_away_is_no_shadow_boundary() {
        let rho = Vec3::splat(0.5);
        // The seen fraction ranges over 0.3 < PARTLY_VISIBLE.
        let penumbra = [seen(1.0, 2.0), seen(1.6, 2.0), seen(1.2, 2.0)];
        assert_eq!(shadow_boundary_error(penumbra.iter(), 1, rho), 0.0);
        // A point that gets nothing unoccluded faces away: it is not a point
        // in shadow.
        let horizon = [seen(2.0, 2.0), seen(0.0, 0.0), seen(1.9, 2.0)];
        assert_eq!(shadow_boundary_error(horizon.iter(), 1, rho), 0.0);
    }
}
