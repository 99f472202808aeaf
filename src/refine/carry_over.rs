//! Carrying a solve over onto a refined mesh.
//!
//! Old vertices keep their values; a new vertex first takes the old mesh's
//! interpolant at its place. Children triangulate inside their parent's
//! triangles (see [`crate::mesh::Element::anti_diagonal`]), so that step changes
//! no integral: energy stays booked. Then each new vertex is given what a
//! re-gather from every patch's already-shot radiosity found there
//! ([`super::gatherer`]): the light all past shots would have brought it had it
//! existed. The difference to the interpolant is the coarse mesh's quadrature
//! error: it is added to E and to ΔE (so the patch re-shoots what it now knows
//! it received, or takes back what it did not), and taken from `lost` (the power
//! past shots sent that no receiver took). Hence emitted = absorbed + unshot +
//! lost still holds after every round.

use crate::mesh::Mesh;
use crate::solve::SolverState;
use glam::Vec3;
use rayon::prelude::*;

/// The vertices of `refined` that the mesh before it did not have.
pub(super) fn new_vertices(refined: &Mesh, old_to_new: &[u32]) -> Vec<u32> {
    let mut is_old = vec![false; refined.vertices.len()];
    for &w in old_to_new {
        is_old[w as usize] = true;
    }
    (0..refined.vertices.len() as u32)
        .filter(|&v| !is_old[v as usize])
        .collect()
}

/// Sets the fresh vertices' gathered irradiance and adds the difference to
/// their interpolated values to ΔE too (the caller books the power it
/// makes, the coarse mesh's quadrature error there, against `lost`: see the
/// module docs).
pub(super) fn book_regathered(state: &mut SolverState, fresh: &[u32], gathered: &[Vec3]) {
    for (&v, &e) in fresh.iter().zip(gathered) {
        let v = v as usize;
        let correction = e - state.irradiance[v];
        state.irradiance[v] = e;
        state.unshot[v] += correction;
    }
}

/// The state on the refined mesh: old vertices keep their values, the `fresh`
/// ones take the old interpolant at their place.
pub(super) fn carry_over(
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
            // The old interpolant at the new vertex, read as every other value
            // between vertices is read.
            let w = old.interpolation(e, vertex.position);
            (
                w.value(|k| state.irradiance[k as usize]),
                w.value(|k| state.unshot[k as usize]),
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
