//! Vertex values whose interpolant carries the power of the field they sample.
//!
//! The source-to-vertex estimator computes E at each vertex: a point value.
//! The mesh interpolates point values linearly on its triangles, and every
//! power sum (what a patch shoots, what a surface absorbs) is the integral of
//! that interpolant, Σ_v w_v·E_v — the trapezoid rule. Where E is curved the
//! interpolant lies on the chord, so a lit wall's hump of light integrates
//! low by ≈ (h²/12)·∫∇²E, every bounce, and the indirect light of a coarse
//! mesh reads several per cent low (docs/performance.md, "The low bias found").
//!
//! The remedy is the L2 projection onto the interpolation basis: values ẽ
//! with M·ẽ = b, M the consistent mass matrix (M_ij = ∫φ_iφ_j) and
//! b_i = ∫φ_i·E. For a quadratic E on a uniform triangulation,
//! b = W·E + ½(M − W)·E exactly (W = diag(w), the lumped mass), and one
//! Neumann step of M⁻¹ gives
//!
//! ẽ_i = E_i − ½ · Σ_{T∋i} (A_T/12)·(E_j + E_k − 2E_i) / w_i,
//!
//! i.e. E_i − (h²/12)·∇²E on a square grid: vertices on a concave hump are
//! raised so that the interpolant passes through the hump's mean, not under
//! its chords. Because the columns of M − W sum to zero the correction moves
//! no power between vertices that all take it; leaving the vertices on a
//! piece's edge as they are is what adds the Euler–Maclaurin end term
//! −(h²/12)·[∂E/∂n] the trapezoid rule lacks, so Σ w·ẽ = ∫E to third order.
//!
//! The correction is taken at every visible vertex inside a piece. The
//! derivation holds exactly where the triangles around a vertex are of one
//! size; at an adaptive mesh's level changes and T-vertex fans it is the
//! same consistent-mass step on unequal triangles, approximate there. It
//! was skipped there once, and every refinement then changed what the
//! books held: a closed room's `lost` came out 4.1e-3 of the emitted power
//! adaptive against −3.2e-3 on its uniform start (taken: 6.9e-4;
//! `refinement_keeps_the_energy_books`). It is linear in
//! the values (its linear part, which a skewed ring would read as curvature,
//! removed), so the projection of a sum is the sum of the projections: the
//! final gather's indirect rays read the solution through it (a mix of light
//! groups gathers as the sum of its parts), and with `source_radiosity:
//! Projected` the shots read their radiosity and the solver books every
//! shot's power through it, the books of many shots being the sum of theirs. Beside a shadow edge it
//! rings by up to 1/12 of the step, both ways, moving no power (the columns
//! of M − W sum to zero): what a shot or a gather integrates over it is
//! unchanged, which is what the projection is for; the solution shown keeps
//! its point values.

use super::Mesh;
use glam::Vec3;
use std::ops::Range;

/// The projected values of the vertices of `pieces` (contiguous, from the
/// first piece's first vertex): `point[k]` is the point value of vertex
/// `first + k`, and so is the returned `ẽ[k]`. Same units as the input.
///
/// `hidden` (per vertex of the mesh, or empty for none) marks receivers a
/// surface covers from every side (`solve::hidden`): each takes the mean of
/// its visible neighbours' values first, so that the interpolant across a
/// contact line is the visible side's, and takes no correction itself.
pub fn projected(mesh: &Mesh, pieces: Range<u32>, point: &[Vec3], hidden: &[bool]) -> Vec<Vec3> {
    let mut out = point.to_vec();
    if pieces.is_empty() {
        return out;
    }
    let first = mesh.pieces[pieces.start as usize].first_vertex;
    for p in pieces {
        project_piece(mesh, p, first, point, hidden, Correction::Linear, &mut out);
    }
    out
}

/// Which correction [`project_piece`] applies.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Correction {
    /// As derived, linear in the values.
    Linear,
    /// None: only the hidden vertices are filled.
    None,
}

/// `point` with only the hidden vertices filled (no correction): the
/// solution as shown when `solver.fill_hidden` is on.
pub fn filled_hidden(mesh: &Mesh, point: &[Vec3], hidden: &[bool]) -> Vec<Vec3> {
    let mut out = point.to_vec();
    for p in 0..mesh.pieces.len() as u32 {
        project_piece(mesh, p, 0, point, hidden, Correction::None, &mut out);
    }
    out
}

/// The projected values of every vertex of the mesh.
pub fn projected_all(mesh: &Mesh, point: &[Vec3], hidden: &[bool]) -> Vec<Vec3> {
    projected(mesh, 0..mesh.pieces.len() as u32, point, hidden)
}

/// Per vertex of a piece while its correction is formed.
#[derive(Clone, Copy)]
struct Ring {
    /// Σ A_T/3 over incident triangles, m².
    weight: f32,
    /// Σ (A_T/12)(E_j + E_k − 2E_i) over incident triangles.
    laplacian: Vec3,
    /// Σ (A_T/12)(x_j + x_k − 2x_i): what a linear field puts into
    /// `laplacian` on a ring that is not symmetric about its vertex, m³.
    moment: Vec3,
    /// Σ A_T·∇E_T per channel (the triangles' own gradients), W·m⁻¹.
    gradient: [Vec3; 3],
    /// Σ A_T, m².
    area: f32,
    /// Lowest and highest level of the incident elements.
    levels: (u8, u8),
    /// Whether an incident element is a fan (has T-vertices).
    fan: bool,
}

fn project_piece(
    mesh: &Mesh,
    p: u32,
    first: u32,
    point: &[Vec3],
    hidden: &[bool],
    mode: Correction,
    out: &mut [Vec3],
) {
    let piece = &mesh.pieces[p as usize];
    let base = piece.first_vertex;
    let n = piece.vertex_count() as usize;
    if n == 0 {
        return;
    }
    let local = |v: u32| (v - base) as usize;
    let is_hidden = |v: u32| hidden.get(v as usize).copied().unwrap_or(false);
    let elements = piece.first_element..piece.first_element + piece.element_count;
    // Hidden vertices first take their visible neighbours' mean.
    let mut values: Vec<Vec3> = (0..n).map(|k| point[(base - first) as usize + k]).collect();
    if (base..base + n as u32).any(is_hidden) {
        let mut sums = vec![(Vec3::ZERO, 0u32); n];
        for e in elements.clone() {
            for t in mesh.elements[e as usize].triangles().as_slice() {
                for k in 0..3 {
                    if !is_hidden(t[k]) {
                        continue;
                    }
                    for w in [t[(k + 1) % 3], t[(k + 2) % 3]] {
                        if !is_hidden(w) {
                            let s = &mut sums[local(t[k])];
                            s.0 += values[local(w)];
                            s.1 += 1;
                        }
                    }
                }
            }
        }
        for (k, (s, count)) in sums.into_iter().enumerate() {
            if count > 0 {
                values[k] = s / count as f32;
            }
        }
    }
    let value = |v: u32| values[local(v)];
    let mut rings = vec![
        Ring {
            weight: 0.0,
            laplacian: Vec3::ZERO,
            moment: Vec3::ZERO,
            gradient: [Vec3::ZERO; 3],
            area: 0.0,
            levels: (u8::MAX, 0),
            fan: false,
        };
        n
    ];
    for e in elements.clone() {
        let element = &mesh.elements[e as usize];
        for t in element.triangles().as_slice() {
            let x = t.map(|v| mesh.vertices[v as usize].position);
            let normal = (x[1] - x[0]).cross(x[2] - x[0]);
            let twice_area = normal.length();
            if twice_area <= 0.0 {
                continue;
            }
            let area = 0.5 * twice_area;
            let n = normal / twice_area;
            let e3 = t.map(value);
            // ∇λ_k = n × (x_{k+2} − x_{k+1}) / 2A: the P1 gradient.
            let mut gradient = [Vec3::ZERO; 3];
            for k in 0..3 {
                let g = n.cross(x[(k + 2) % 3] - x[(k + 1) % 3]) / twice_area;
                for (ch, gc) in gradient.iter_mut().enumerate() {
                    *gc += e3[k][ch] * g;
                }
            }
            for k in 0..3 {
                let (j, l) = ((k + 1) % 3, (k + 2) % 3);
                let r = &mut rings[local(t[k])];
                r.weight += area / 3.0;
                r.area += area;
                r.laplacian += (area / 12.0) * (e3[j] + e3[l] - 2.0 * e3[k]);
                r.moment += (area / 12.0) * (x[j] + x[l] - 2.0 * x[k]);
                for (total, g) in r.gradient.iter_mut().zip(gradient) {
                    *total += area * g;
                }
            }
        }
        for &v in element.vertices.iter().chain(&element.midpoints) {
            if v == super::quadtree::NO_VERTEX {
                continue;
            }
            let r = &mut rings[local(v)];
            r.levels = (r.levels.0.min(element.level), r.levels.1.max(element.level));
            r.fan |= !element.is_plain();
        }
        if !element.is_plain() {
            rings[local(element.centre)].fan = true;
        }
    }
    let (w, h) = (piece.nu << piece.max_level, piece.nv << piece.max_level);
    let correction: Vec<Option<Vec3>> = (0..n)
        .map(|k| {
            let r = &rings[k];
            let key = mesh.vertices[base as usize + k].node;
            let (x, y) = ((key >> 32) as u32, key as u32);
            let inside = x > 0 && y > 0 && x < w && y < h;
            let visible = !is_hidden(base + k as u32);
            (mode != Correction::None && inside && visible && r.weight > 0.0).then(|| {
                // Less the linear part, which a skewed ring (a trapezoid
                // piece's grid) would otherwise read as curvature.
                let linear = Vec3::from_array(std::array::from_fn(|ch| {
                    r.gradient[ch].dot(r.moment) / r.area
                }));
                -0.5 * (r.laplacian - linear) / r.weight
            })
        })
        .collect();
    for (k, c) in correction.iter().enumerate() {
        out[(base - first) as usize + k] = values[k] + c.unwrap_or(Vec3::ZERO);
    }
    if mode == Correction::Linear {
        edge_terms(mesh, piece, &values, &rings, is_hidden, |v, term| {
            out[(base - first) as usize + local(v)] += term;
        });
    }
}

/// Weights β_k of the edge term h·Σ β_k·E_k: what the corrected rule above
/// (trapezoid, interior vertices −Δ²E/12, the edge vertex unchanged) still
/// misses per unit length of an edge, from the values E_0 … E_3 of the
/// first four nodes of a row square to it (spacing h).
///
/// Fitted to E = c₀ + c₁d + c₂d² + a·d ln d. The rule is exact for c₀ and
/// c₁; it reads c₂'s end term h³c₂/12 high, and a's ζ′(−1)·a·h² low. That
/// d ln d is the light a receiver takes from a neighbour meeting it at a
/// concave crease (a wall from the floor), whose radiosity varies towards
/// the shared edge: E's slope is infinite at the crease and the chords of
/// the first elements miss a share falling only as h² (ln h), every bounce.
/// β = ζ′(−1)·α − γ/12, with α and γ the rows of the fit's inverse that give
/// a·h and c₂h²; the weights sum to zero with zero first moment (linear
/// fields are left alone).
const EDGE_WEIGHTS: [f32; 4] = [-0.166_409_56, 0.457_562, -0.415_895_33, 0.124_742_89];

/// Which base node (i, j) is node `k` across of row `a` along an edge.
type NodeOfRow<'a> = dyn Fn(u32, u32) -> Option<(u32, u32)> + 'a;

/// Per edge vertex `v` of a piece, `add(v, term)` with the edge term
/// ([`EDGE_WEIGHTS`]) of its row as a change of its value: the term's integral over the vertex's share of
/// the edge, over its weight. Only rows of base nodes whose rings are plain,
/// of level 0 and visible (where the rule the term completes holds); rows
/// need four nodes (three base cells across).
fn edge_terms(
    mesh: &Mesh,
    piece: &super::Piece,
    values: &[Vec3],
    rings: &[Ring],
    is_hidden: impl Fn(u32) -> bool,
    mut add: impl FnMut(u32, Vec3),
) {
    let (nu, nv) = (piece.nu, piece.nv);
    let base = piece.first_vertex;
    let usable = |v: u32| {
        let r = &rings[(v - base) as usize];
        !r.fan && r.levels == (0, 0) && r.weight > 0.0 && !is_hidden(v)
    };
    // The node (i, j) of the apex of a triangle piece is the collapsed row.
    let node = |i: u32, j: u32| (!(piece.triangle && j == nv)).then(|| piece.vertex(i, j));
    let position = |v: u32| mesh.vertices[v as usize].position;
    // (edge nodes along, rows across, node of row `a` at depth `k`)
    let edges: [(u32, u32, &NodeOfRow); 4] = [
        (nv, nu, &|a, k| Some((k, a))),
        (nv, nu, &|a, k| Some((nu - k, a))),
        (nu, nv, &|a, k| Some((a, k))),
        (nu, nv, &|a, k| (!piece.triangle).then_some((a, nv - k))),
    ];
    for (along, across, at) in edges {
        if across < 3 {
            continue;
        }
        let row = |a: u32| -> Option<[u32; 4]> {
            let mut vs = [0u32; 4];
            for (k, v) in vs.iter_mut().enumerate() {
                let (i, j) = at(a, k as u32)?;
                *v = node(i, j)?;
            }
            Some(vs)
        };
        for a in 0..=along {
            let Some(vs) = row(a) else { continue };
            if !vs.iter().all(|&v| usable(v)) {
                continue;
            }
            // The edge's direction here, and the vertex's share of its length.
            let neighbours = [a.checked_sub(1), (a < along).then_some(a + 1)];
            let mut share = 0.0;
            let mut tangent = Vec3::ZERO;
            for b in neighbours.into_iter().flatten() {
                let Some((i, j)) = at(b, 0) else { continue };
                let Some(w) = node(i, j) else { continue };
                let d = position(w) - position(vs[0]);
                share += 0.5 * d.length();
                tangent += if b > a { d } else { -d };
            }
            let tangent = tangent.normalize_or_zero();
            let step = position(vs[1]) - position(vs[0]);
            let h = (step - step.dot(tangent) * tangent).length();
            if share <= 0.0 || h <= 0.0 || tangent == Vec3::ZERO {
                continue;
            }
            let sum: Vec3 = vs
                .iter()
                .zip(EDGE_WEIGHTS)
                .map(|(&v, b)| b * values[(v - base) as usize])
                .sum();
            let weight = rings[(vs[0] - base) as usize].weight;
            add(vs[0], sum * (h * share / weight));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::scene;

    fn square(element: f32) -> Mesh {
        Mesh::build(
            &scene(
                r#"(
            materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
            objects: [ (name: "q", shape: Quad([(0,0,0), (1,0,0), (1,1,0), (0,1,0)]), material: "m") ],
        )"#,
            ),
            element,
        )
        .unwrap()
    }

    /// Σ w·value over the mesh, in f64.
    fn integral(mesh: &Mesh, values: &[Vec3]) -> f64 {
        mesh.vertices
            .iter()
            .zip(values)
            .map(|(v, e)| v.area_weight as f64 * e.x as f64)
            .sum()
    }

    #[test]
    fn a_quadratic_hump_integrates_exactly_after_projection() {
        // E = 1 + x(1 − x) + y(1 − y) on the unit square: ∫E = 1 + 1/6 + 1/6.
        // The trapezoid rule reads (h²/12)·∫∇²E = −h²/3 low. What the
        // projection leaves is O(h³), two terms of −h³/3 each: the end term's
        // slope taken as a first difference, E₁ − E₀ = h·E′ + h²E″/2, and the
        // edge rows (weight h/2), whose vertices take no correction along the
        // edge. So |error| ≤ (2/3)h³, and 0.75·h³ allows for the corner
        // vertices' P1 weights.
        let f = |p: Vec3| 1.0 + p.x * (1.0 - p.x) + p.y * (1.0 - p.y);
        let exact = 1.0 + 1.0 / 3.0;
        for h in [0.25f32, 0.125, 0.0625] {
            let bound = 0.75 * (h as f64).powi(3);
            let mesh = square(h);
            let point: Vec<Vec3> = mesh
                .vertices
                .iter()
                .map(|v| Vec3::splat(f(v.position)))
                .collect();
            let trapezoid = integral(&mesh, &point);
            let projected = integral(&mesh, &projected_all(&mesh, &point, &[]));
            let h2 = (h * h) as f64;
            assert!(
                ((trapezoid - exact) + h2 / 3.0).abs() < 0.05 * h2,
                "h = {h}: the trapezoid rule should read −h²/3 low: {trapezoid} vs {exact}"
            );
            println!(
                "h = {h}: trapezoid {:+.3e}, projected {:+.3e}",
                trapezoid - exact,
                projected - exact
            );
            assert!(
                (projected - exact).abs() < bound,
                "h = {h}: projected {projected} vs {exact} (trapezoid {trapezoid})"
            );
        }
    }

    #[test]
    fn interior_vertices_move_by_h2_over_12_of_the_laplacian_and_edges_take_the_end_term() {
        // ∇²E = −4 for the hump above: interior values rise by h²/3. A row
        // square to an edge reads E = const − d² (c₂ = −1), whose end term
        // is −h³c₂/12 per unit length: over an edge vertex's share h and
        // weight h²/2 that is a rise of h²/6. Corners take two such terms
        // over their own weights and are only counted.
        let h = 0.125f32;
        let mesh = square(h);
        let f = |p: Vec3| 1.0 + p.x * (1.0 - p.x) + p.y * (1.0 - p.y);
        let point: Vec<Vec3> = mesh
            .vertices
            .iter()
            .map(|v| Vec3::splat(f(v.position)))
            .collect();
        let got = projected_all(&mesh, &point, &[]);
        let (mut inner, mut edge, mut corner) = (0, 0, 0);
        for (v, (e, g)) in mesh.vertices.iter().zip(point.iter().zip(&got)) {
            let p = v.position;
            let on = |c: f32| c.abs() < 1e-6 || (c - 1.0).abs() < 1e-6;
            let rise = match (on(p.x), on(p.y)) {
                (true, true) => {
                    corner += 1;
                    continue;
                }
                (true, false) | (false, true) => {
                    edge += 1;
                    h * h / 6.0
                }
                (false, false) => {
                    inner += 1;
                    h * h / 3.0
                }
            };
            assert!(
                (g.x - e.x - rise).abs() < 1e-5,
                "at {p}: {} → {} (rise {rise})",
                e.x,
                g.x
            );
        }
        assert_eq!((inner, edge, corner), (49, 28, 4));
    }

    #[test]
    fn a_crease_rows_d_ln_d_integrates_to_third_order() {
        // E = d·ln d + 1 from the edge x = 0 (the light a neighbour across a
        // concave crease gives, its radiosity rising from the edge): the
        // rule without the edge term reads ζ′(−1)·h² too much per unit
        // length (ζ′(−1) = −0.16542), and with it the error is the
        // expansion's next term, O(h³ ln h).
        let f = |p: Vec3| 1.0 + if p.x > 0.0 { p.x * p.x.ln() } else { 0.0 };
        let exact = 1.0 - 0.25;
        let zeta = -0.165_421_143_700_450_9f64;
        for h in [0.125f32, 0.0625] {
            let mesh = square(h);
            let point: Vec<Vec3> = mesh
                .vertices
                .iter()
                .map(|v| Vec3::splat(f(v.position)))
                .collect();
            let projected = integral(&mesh, &projected_all(&mesh, &point, &[]));
            let h2 = (h * h) as f64;
            // Without the edge term: the interior corrections alone.
            let mut no_edge = projected_all(&mesh, &point, &[]);
            for (k, v) in mesh.vertices.iter().enumerate() {
                let p = v.position;
                if [p.x, p.y]
                    .iter()
                    .any(|&c| c.abs() < 1e-6 || (c - 1.0).abs() < 1e-6)
                {
                    no_edge[k] = point[k];
                }
            }
            let old = integral(&mesh, &no_edge);
            println!(
                "h = {h}: without the edge term {:+.4}·h², with it {:+.4}·h²",
                (exact - old) / h2,
                (exact - projected) / h2
            );
            // The boundary rows y = 0 and y = 1 (half a row each) take no
            // interior correction: their trapezoid rule adds O(h³ ln h).
            let next = (h as f64).powi(3) * (h as f64).ln().abs();
            assert!(
                ((exact - old) / h2 - zeta).abs() < 0.3 * next / h2,
                "h = {h}: without the edge term {old} vs {exact}"
            );
            assert!(
                (projected - exact).abs() < 0.2 * next,
                "h = {h}: projected {projected} vs {exact}"
            );
        }
    }

    #[test]
    fn linear_fields_are_reproduced() {
        let mesh = square(0.1);
        // Linear fields are reproduced exactly (no curvature).
        let linear: Vec<Vec3> = mesh
            .vertices
            .iter()
            .map(|v| Vec3::new(v.position.x, 2.0 - v.position.y, 0.5))
            .collect();
        for (a, b) in projected_all(&mesh, &linear, &[]).iter().zip(&linear) {
            assert!(a.distance(*b) < 1e-5, "{a} vs {b}");
        }
    }

    #[test]
    fn hidden_vertices_take_their_visible_neighbours_mean_and_no_correction() {
        // A step that a cover hides: E = 1 for x < 0.55, 0 under the cover
        // (x > 0.55). The hidden row next to the lit side takes the lit
        // value, deeper hidden rows (no visible neighbour) keep their own.
        let mesh = square(0.1);
        let point: Vec<Vec3> = mesh
            .vertices
            .iter()
            .map(|v| Vec3::splat(if v.position.x < 0.55 { 1.0 } else { 0.0 }))
            .collect();
        let hidden: Vec<bool> = mesh.vertices.iter().map(|v| v.position.x > 0.55).collect();
        let got = projected_all(&mesh, &point, &hidden);
        let (mut filled, mut kept) = (0, 0);
        for (v, g) in mesh.vertices.iter().zip(&got) {
            let x = v.position.x;
            let want = if x < 0.65 { 1.0 } else { 0.0 };
            assert!(
                (g.x - want).abs() < 1e-6,
                "at {}: {} (want {want})",
                v.position,
                g.x
            );
            if (0.55..0.65).contains(&x) {
                filled += 1;
            } else if x > 0.65 {
                kept += 1;
            }
        }
        assert_eq!((filled, kept), (11, 44));
    }

    #[test]
    fn the_projection_is_linear_and_moves_no_power_off_a_step() {
        // A step (a shadow edge) and a hump: the projection of their
        // sum is the sum of their projections (to f32 rounding), and across
        // the step the interior corrections sum to zero (the columns of
        // M − W do), so only the edge rows' end terms change Σ w·E.
        let mesh = square(0.1);
        let step: Vec<Vec3> = mesh
            .vertices
            .iter()
            .map(|v| Vec3::splat(if v.position.x > 0.45 { 1.0 } else { 0.0 }))
            .collect();
        let hump: Vec<Vec3> = mesh
            .vertices
            .iter()
            .map(|v| Vec3::splat(v.position.y * (1.0 - v.position.y)))
            .collect();
        let sum: Vec<Vec3> = step.iter().zip(&hump).map(|(a, b)| *a + *b).collect();
        let (ps, ph, psum) = (
            projected_all(&mesh, &step, &[]),
            projected_all(&mesh, &hump, &[]),
            projected_all(&mesh, &sum, &[]),
        );
        for k in 0..sum.len() {
            assert!(
                (psum[k] - ps[k] - ph[k]).abs().max_element() < 1e-6,
                "vertex {k}"
            );
        }
        // The step rings: below 0 on its dark side, above 1 on its lit one,
        // by at most 1/12 of the step.
        assert!(ps.iter().any(|e| e.x < 0.0) && ps.iter().any(|e| e.x > 1.0));
        assert!(
            ps.iter()
                .all(|e| e.x >= -1.0 / 12.0 - 1e-6 && e.x <= 1.0 + 1.0 / 12.0 + 1e-6)
        );
        // Σ w·E of the step moves only by the vertices beside the step on
        // the edge rows y = h and y = 1 − h, whose stencils reach the
        // uncorrected edge: at most 2 rows × 2 vertices × w·(1/12).
        let moved = (integral(&mesh, &ps) - integral(&mesh, &step)).abs();
        assert!(moved <= 4.0 * 0.01 / 12.0 + 1e-6, "{moved}");
    }
}
