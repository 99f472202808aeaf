//! Which leaves to split: the probes of the interpolation error, held against
//! the visibility sampling's noise, and the shadow-boundary test.
//!
//! Every leaf not yet assessed is probed at the five nodes a split would add
//! (its edge midpoints and centre), each gathered once, and the leaves where
//! the solution at one of them differs from what the leaf interpolates there
//! (the mean of that edge's or diagonal's ends) by more than `tolerance` × the
//! scene's mean irradiance, in reflected luminance Y(ρ·ΔE), are split, largest
//! error first. The probes measure the interpolation error itself: a linear
//! gradient, however steep, is not refined, while a shadow edge, a contact line
//! or a small shadow between the vertices is. A probed node becomes a vertex
//! when its leaf splits, so its gather is not wasted.
//!
//! A leaf is split too where a dominant emitter is partly visible from it (a
//! shadow boundary crosses it) and the step that makes in reflected light,
//! halved, exceeds the same threshold: see [`shadow_boundary_error`]. And a
//! probe's error counts only where it stands out of the noise of the
//! estimator's own visibility sampling, measured by sampling the dominant
//! emitters' visibility a second time at the probe ([`NOISE_MARGIN`]).

use super::gatherer::{Gatherer, MAX_DOMINANT, Seen};
use crate::color::luminance;
use crate::form_factor::EdgeCache;
use crate::mesh::Mesh;
use crate::scene::Meshing;
use glam::Vec3;
use rayon::prelude::*;
use std::collections::{HashMap, HashSet};

/// A leaf sees a dominant shooter partly (a shadow boundary crosses it) when
/// the fraction of the shooter seen ranges over at least this much across the
/// leaf's corners and split nodes; a gentler range is a wide penumbra, which
/// the interpolation probes judge on their own.
pub const PARTLY_VISIBLE: f32 = 0.5;

/// A probe's interpolation error splits its leaf only when it is at least
/// this many times the sampling noise of the dominant shooters' visibility
/// there (the difference to a second, independently jittered sampling of
/// it): splitting cannot remove the estimator's own noise, only chase it.
pub const NOISE_MARGIN: f32 = 2.0;

/// A leaf by its piece, level and cell: the same leaf keeps this key through
/// refinements that do not split it.
pub(super) type LeafKey = (u32, u8, [u32; 2]);

/// A node a split would add: its key on the piece, its position, and the two
/// vertices whose mean the leaf interpolates there.
type SplitNode = (u64, Vec3, [u32; 2]);

/// What probing the leaves found.
pub(super) struct Probed {
    /// Leaves to split, largest interpolation error first.
    pub(super) split: Vec<u32>,
    /// Leaves probed and found within tolerance.
    pub(super) within: Vec<u32>,
    /// Irradiance gathered at probed nodes, by (piece, node).
    pub(super) values: HashMap<(u32, u64), Vec3>,
    /// Points gathered.
    pub(super) probes: usize,
    /// Shadow rays the probes took.
    pub(super) rays: u64,
    /// Leaves split for a shadow boundary alone (their probes were within
    /// tolerance).
    pub(super) shadow_marked: usize,
    /// Vertices whose view of the dominant shooters was gathered.
    pub(super) visibility_points: usize,
    /// Leaves whose probe error exceeded the threshold but not
    /// [`NOISE_MARGIN`] × the visibility sampling's noise.
    pub(super) noise_held: usize,
    /// Probes where a dominant shooter's visibility was sampled again.
    pub(super) resampled_points: usize,
}

/// One probe's gather: its irradiance (W·m⁻²), the rays taken, its view of the
/// dominant shooters, the difference a second sampling of their visibility
/// makes (W·m⁻²), and whether one was taken.
type ProbeGather = (Vec3, u64, Seen, Vec3, bool);

/// Probes every splittable leaf not yet assessed at the five nodes a split
/// would add (its edge midpoints and centre), and marks for splitting those
/// where the solution at one of them differs from what the leaf interpolates
/// there (the mean of that edge's or diagonal's ends) by more than
/// `tolerance` × the scene's mean irradiance, in reflected luminance
/// Y(ρ·ΔE). A node that is already a vertex (a T-vertex, a fan's centre) is
/// read, the others are gathered once per round and, when the leaf splits,
/// become its new vertices' values.
pub(super) fn probe_leaves(
    mesh: &Mesh,
    gatherer: &Gatherer,
    irradiance: &[Vec3],
    ambient: Vec3,
    meshing: &Meshing,
    assessed: &HashSet<LeafKey>,
) -> Probed {
    let threshold = split_threshold(mesh, irradiance, ambient, meshing.tolerance);
    let candidates = splittable_leaves(mesh, meshing, assessed);
    let existing: HashMap<(u32, u64), u32> = mesh
        .vertices
        .iter()
        .enumerate()
        .map(|(k, v)| ((v.piece, v.node), k as u32))
        .collect();
    let nodes: Vec<[SplitNode; 5]> = candidates.iter().map(|&e| split_nodes(mesh, e)).collect();
    let wanted = nodes_to_gather(mesh, &candidates, &nodes, &existing);
    let gathered: Vec<ProbeGather> = wanted
        .par_iter()
        .map_init(EdgeCache::default, |cache, &(piece, _, p)| {
            let (e, rays, seen) = gatherer.at_seeing(piece, p, cache);
            let (difference, more) = gatherer.resampled_difference(piece, p, &seen, cache);
            (e, rays + more, seen, difference, more > 0)
        })
        .collect();
    // What the vertices among the candidates' corners and split nodes see of
    // the dominant shooters (the solve keeps only their sum).
    let watched = if gatherer.dominant_count() == 0 {
        Vec::new()
    } else {
        watched_vertices(mesh, &candidates, &nodes, &existing)
    };
    let watched_seen: Vec<(Seen, u64)> = watched
        .par_iter()
        .map_init(EdgeCache::default, |cache, &v| {
            let vertex = &mesh.vertices[v as usize];
            gatherer.seeing(vertex.piece, vertex.position, cache)
        })
        .collect();

    let mut values = HashMap::with_capacity(wanted.len());
    let mut node_seen = HashMap::with_capacity(wanted.len());
    for (&(piece, key, _), &(e, _, seen, difference, _)) in wanted.iter().zip(&gathered) {
        values.insert((piece, key), e);
        node_seen.insert((piece, key), (seen, difference));
    }
    let judge = LeafJudge {
        mesh,
        irradiance,
        existing: &existing,
        values: &values,
        node_seen: &node_seen,
        vertex_seen: watched
            .iter()
            .zip(&watched_seen)
            .map(|(&v, &(seen, _))| (v, seen))
            .collect(),
        dominant: gatherer.dominant_count(),
    };
    let (mut shadow_marked, mut noise_held) = (0, 0);
    let mut within = Vec::new();
    let mut ranked = Vec::new();
    for (&e, list) in candidates.iter().zip(&nodes) {
        let errors = judge.errors(e, list);
        let interpolation_error = if errors.interpolation > NOISE_MARGIN * errors.noise {
            errors.interpolation
        } else {
            noise_held += (errors.interpolation > threshold) as usize;
            0.0
        };
        let error = interpolation_error.max(errors.shadow_boundary);
        if error > threshold {
            if interpolation_error <= threshold {
                shadow_marked += 1;
            }
            ranked.push((error, e));
        } else {
            within.push(e);
        }
    }
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    Probed {
        split: ranked.into_iter().map(|(_, e)| e).collect(),
        within,
        values,
        probes: wanted.len(),
        rays: gathered.iter().map(|g| g.1).sum::<u64>()
            + watched_seen.iter().map(|w| w.1).sum::<u64>(),
        shadow_marked,
        visibility_points: watched.len(),
        noise_held,
        resampled_points: gathered.iter().filter(|g| g.4).count(),
    }
}

/// The split threshold: `tolerance` × the scene's area-weighted mean
/// luminance of the shown irradiance E + ambient, W·m⁻².
fn split_threshold(mesh: &Mesh, irradiance: &[Vec3], ambient: Vec3, tolerance: f32) -> f32 {
    let (mut sum, mut area) = (0.0f64, 0.0f64);
    for (v, vertex) in mesh.vertices.iter().enumerate() {
        sum += luminance(irradiance[v] + ambient) as f64 * vertex.area_weight as f64;
        area += vertex.area_weight as f64;
    }
    tolerance * (sum / area.max(f64::MIN_POSITIVE)) as f32
}

/// The leaves that may split (below their piece's deepest level, with halves
/// no shorter than the minimum element size) and are not yet assessed.
fn splittable_leaves(mesh: &Mesh, meshing: &Meshing, assessed: &HashSet<LeafKey>) -> Vec<u32> {
    (0..mesh.elements.len() as u32)
        .filter(|&e| {
            let el = &mesh.elements[e as usize];
            el.level < mesh.pieces[el.piece as usize].max_level
                && mesh.element_extent(e) >= 2.0 * meshing.min_element_size
                && !assessed.contains(&(el.piece, el.level, el.cell))
        })
        .collect()
}

/// Every split node to gather, once, as (piece, node key, position): those
/// that are not vertices yet, in the order the candidates name them.
fn nodes_to_gather(
    mesh: &Mesh,
    candidates: &[u32],
    nodes: &[[SplitNode; 5]],
    existing: &HashMap<(u32, u64), u32>,
) -> Vec<(u32, u64, Vec3)> {
    let mut wanted = Vec::new();
    let mut seen: HashSet<(u32, u64)> = HashSet::new();
    for (&e, list) in candidates.iter().zip(nodes) {
        let piece = mesh.elements[e as usize].piece;
        for &(key, p, _) in list {
            if !existing.contains_key(&(piece, key)) && seen.insert((piece, key)) {
                wanted.push((piece, key, p));
            }
        }
    }
    wanted
}

/// The vertices among the candidates' corners and split nodes, once each, in
/// the order the candidates name them: where the shadow-boundary test needs
/// each dominant shooter's part of the irradiance.
fn watched_vertices(
    mesh: &Mesh,
    candidates: &[u32],
    nodes: &[[SplitNode; 5]],
    existing: &HashMap<(u32, u64), u32>,
) -> Vec<u32> {
    let mut watched = Vec::new();
    let mut is_watched = vec![false; mesh.vertices.len()];
    for (&e, list) in candidates.iter().zip(nodes) {
        let el = &mesh.elements[e as usize];
        let at_nodes = list.iter().filter_map(|n| existing.get(&(el.piece, n.0)));
        for &v in el.vertices.iter().chain(at_nodes) {
            if !is_watched[v as usize] {
                is_watched[v as usize] = true;
                watched.push(v);
            }
        }
    }
    watched
}

/// What a leaf's split test weighs, in reflected luminance, W·m⁻².
struct LeafErrors {
    /// The largest interpolation error at its split nodes.
    interpolation: f32,
    /// The largest visibility sampling noise at its probed nodes.
    noise: f32,
    /// [`shadow_boundary_error`] over its corners and split nodes.
    shadow_boundary: f32,
}

/// Everything one round's probes found, to judge each candidate leaf by.
struct LeafJudge<'a> {
    mesh: &'a Mesh,
    /// The solve's irradiance per vertex, W·m⁻².
    irradiance: &'a [Vec3],
    /// The vertex at each (piece, node) that has one.
    existing: &'a HashMap<(u32, u64), u32>,
    /// Irradiance gathered at the probed nodes, W·m⁻².
    values: &'a HashMap<(u32, u64), Vec3>,
    /// What the probed nodes saw of the dominant shooters, and their
    /// resampled difference.
    node_seen: &'a HashMap<(u32, u64), (Seen, Vec3)>,
    /// What the watched vertices saw of the dominant shooters.
    vertex_seen: HashMap<u32, Seen>,
    /// Dominant shooters watched.
    dominant: usize,
}

impl LeafJudge<'_> {
    /// The errors of leaf `e`, whose split nodes are `list`.
    fn errors(&self, e: u32, list: &[SplitNode; 5]) -> LeafErrors {
        let el = &self.mesh.elements[e as usize];
        let rho = self.mesh.patches[self.mesh.pieces[el.piece as usize].patch as usize].reflectance;
        let irradiance = self.irradiance;
        let interpolation = list
            .iter()
            .map(|&(key, _, [a, b])| {
                let value = match self.existing.get(&(el.piece, key)) {
                    Some(&v) => irradiance[v as usize],
                    None => self.values[&(el.piece, key)],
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
            .filter_map(|&(key, _, _)| self.node_seen.get(&(el.piece, key)))
            .map(|&(_, difference)| luminance(rho * difference).abs())
            .fold(0.0, f32::max);
        let shadow_boundary = if self.dominant == 0 {
            0.0
        } else {
            let points =
                el.vertices
                    .iter()
                    .map(|v| &self.vertex_seen[v])
                    .chain(list.iter().map(
                        |&(key, _, _)| match self.existing.get(&(el.piece, key)) {
                            Some(v) => &self.vertex_seen[v],
                            None => &self.node_seen[&(el.piece, key)].0,
                        },
                    ));
            shadow_boundary_error(points, self.dominant, rho)
        };
        LeafErrors {
            interpolation,
            noise,
            shadow_boundary,
        }
    }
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
fn split_nodes(mesh: &Mesh, e: u32) -> [SplitNode; 5] {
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

#[cfg(test)]
mod tests {
    use super::*;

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
