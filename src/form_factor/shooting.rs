//! Monte Carlo shooting (stochastic radiosity): rays carry power to elements.
//!
//! The shot's N rays start from stratified points on the shooting patch: the
//! shot's source cells are the strata (rays per cell ∝ its area), the point is
//! uniform within its cell. Each ray leaves in a cosine-distributed direction
//! and carries the power ΔΦ = ΔB(y)·A_cell / n_cell, ΔB(y) the unshot radiosity
//! interpolated at its origin, so the rays' powers sum to an unbiased estimate of
//! the shot's power ∫ΔB dA. A ray that meets the front of an element gives its
//! power to that element's vertices by the interpolation weights w_k at the hit
//! point, divided by each vertex's area weight a_k: ΔE_k += ΔΦ·w_k / a_k. Then
//! Σ_k ΔE_k·a_k = ΔΦ: power is conserved ray by ray. Rays that miss, or meet a
//! surface's (black) back, deliver nothing.
//!
//! The estimate at a vertex is the basis-weighted mean of the irradiance over
//! its neighbouring elements, so it is smooth (no shadow-ray aliasing) but noisy
//! (relative noise about 1/√(hits per vertex)).
//!
//! Determinism: every ray's random numbers are keyed by (shot seed, ray index);
//! rays are traced in parallel but their deposits are added in ray order.

use super::{FormFactorEstimator, Shot};
use crate::mesh::{Mesh, RECEIVER_LIFT, Weights};
use crate::random;
use crate::ray_caster::RayCaster;
use crate::sampling::cosine_direction;
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// The shooting estimator.
#[derive(Clone, Copy, Debug)]
pub struct Shooting {
    /// Rays per shot.
    pub rays: usize,
}

/// One ray's delivery: vertex weights and the power it carries.
type Deposit = Option<(Weights, Vec3)>;

impl FormFactorEstimator for Shooting {
    fn distribute(&self, shot: &Shot, mesh: &Mesh, caster: &RayCaster, out: &mut [Vec3]) {
        out.fill(Vec3::ZERO);
        let total_area: f32 = shot.cells.iter().map(|c| c.area).sum();
        if total_area <= 0.0 || shot.cells.is_empty() {
            return;
        }
        let n = self.rays.max(shot.cells.len());
        // Rays per cell ∝ area (at least one), by largest remainders so Σ = n.
        let mut counts: Vec<usize> = shot
            .cells
            .iter()
            .map(|c| ((n as f64) * (c.area / total_area) as f64).floor().max(1.0) as usize)
            .collect();
        let mut given: usize = counts.iter().sum();
        let mut order: Vec<usize> = (0..counts.len()).collect();
        order.sort_by(|&a, &b| {
            let fa = n as f64 * (shot.cells[a].area / total_area) as f64;
            let fb = n as f64 * (shot.cells[b].area / total_area) as f64;
            (fb - fb.floor()).total_cmp(&(fa - fa.floor()))
        });
        for &i in order.iter().cycle().take(n.saturating_sub(given)) {
            counts[i] += 1;
            given += 1;
        }
        // Ray index → (cell, index within cell).
        let mut rays = Vec::with_capacity(given);
        for (ci, &k) in counts.iter().enumerate() {
            rays.extend(std::iter::repeat_n(ci as u32, k));
        }
        // Ray origins are lifted off the shooter as receivers are off theirs.
        let lift = RECEIVER_LIFT * mesh.scene_diagonal;
        let deposits: Vec<Deposit> = rays
            .par_iter()
            .enumerate()
            .map(|(r, &ci)| {
                let cell = &shot.cells[ci as usize];
                let piece = &mesh.pieces[cell.piece as usize];
                let h = random::hash(shot.seed, &[r as u64, 0x5_0007]);
                let (a, b) = random::unit_pair(h, &[1]);
                let (c, d) = random::unit_pair(h, &[2]);
                let uv = cell.uv_min + (cell.uv_max - cell.uv_min) * Vec2::new(a, b);
                let power = shot.radiosity_at(mesh, cell.piece, uv)
                    * (cell.area / counts[ci as usize] as f32);
                if power.max_element() <= 0.0 {
                    return None;
                }
                let origin = piece.point(uv.x, uv.y) + piece.normal * lift;
                let dir = cosine_direction(piece.normal, c, d);
                let hit = caster.closest_hit(origin, dir, 0.0, f32::INFINITY)?;
                if !hit.front {
                    return None;
                }
                Some((mesh.weights_at(hit.piece, hit.point), power))
            })
            .collect();
        for (weights, power) in deposits.into_iter().flatten() {
            for &(v, w) in weights.iter() {
                let a = mesh.vertices[v as usize].area_weight;
                if w > 0.0 && a > 0.0 {
                    out[v as usize] += power * (w / a);
                }
            }
        }
    }
}
