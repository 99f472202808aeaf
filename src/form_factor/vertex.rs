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

use super::{FormFactorEstimator, Shot, SourceCell, lambert};
use crate::mesh::Mesh;
use crate::random;
use crate::ray_caster::RayCaster;
use crate::scene::desc::FarFieldRule;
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
/// Receiver points are lifted off their surface by this fraction of the scene's
/// diagonal, and moved this fraction of the way to the piece's centre, so that a
/// vertex on a shared edge is evaluated inside its own surface, off its
/// neighbour's plane.
pub const RECEIVER_OFFSET: f32 = 1e-6;

/// The source-to-vertex estimator.
#[derive(Clone, Copy, Debug)]
pub struct SourceToVertex {
    /// Geometric factor for far cells.
    pub far_field: FarFieldRule,
}

impl SourceToVertex {
    /// Irradiance at receiver point `x` (unit normal `n`, on patch `receiver`)
    /// from one cell, recursing into sub-cells near `x`.
    #[allow(clippy::too_many_arguments)]
    fn cell_irradiance(
        &self,
        x: Vec3,
        n: Vec3,
        receiver: u32,
        cell: &SourceCell,
        depth: u32,
        shot: &Shot,
        mesh: &Mesh,
        caster: &RayCaster,
    ) -> Vec3 {
        let source_normal = mesh.pieces[cell.piece as usize].normal;
        // Lambertian surfaces radiate from their front side only.
        if source_normal.dot(x - cell.corners[0]) <= 0.0 {
            return Vec3::ZERO;
        }
        if cell.corners.iter().all(|c| n.dot(*c - x) <= 0.0) {
            return Vec3::ZERO;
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
            return quads
                .iter()
                .enumerate()
                .map(|(k, &(a, b))| {
                    let sub =
                        shot.cell(mesh, cell.piece, a, b, random::hash(cell.key, &[k as u64]));
                    self.cell_irradiance(x, n, receiver, &sub, depth + 1, shot, mesh, caster)
                })
                .sum();
        }
        let exact =
            self.far_field == FarFieldRule::Exact || r2 < DISK_RATIO * DISK_RATIO * cell.area;
        let factor = if exact {
            lambert::point_to_polygon(x, n, &cell.corners)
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
            return Vec3::ZERO;
        }
        // Aim the shadow ray at the sample, or at the visible part's centre when the
        // sample lies below the receiver's horizon.
        let target = if n.dot(d) > 0.0 {
            cell.sample
        } else {
            let mut clipped = [Vec3::ZERO; 8];
            let k = lambert::clip_to_hemisphere(x, n, &cell.corners, &mut clipped);
            if k < 3 {
                return Vec3::ZERO;
            }
            clipped[..k].iter().sum::<Vec3>() / k as f32
        };
        if caster.occluded(x, target, receiver, shot.patch) {
            return Vec3::ZERO;
        }
        cell.radiosity * factor
    }
}

/// Where vertex `v` receives: its position moved a hair towards its piece's
/// centre and lifted off the surface (see [`RECEIVER_OFFSET`]), and the unit
/// normal there.
#[inline]
pub fn receiver_point(mesh: &Mesh, v: usize) -> (Vec3, Vec3) {
    let vertex = &mesh.vertices[v];
    let piece = &mesh.pieces[vertex.piece as usize];
    let lift = RECEIVER_OFFSET * mesh.scene_diagonal;
    let centre = piece.corners.iter().sum::<Vec3>() / 4.0;
    let n = piece.normal;
    (
        vertex.position + (centre - vertex.position) * 1e-4 + n * lift,
        n,
    )
}

impl FormFactorEstimator for SourceToVertex {
    fn name(&self) -> &'static str {
        "vertex"
    }

    fn distribute(&self, shot: &Shot, mesh: &Mesh, caster: &RayCaster, out: &mut [Vec3]) {
        let shooter = &mesh.patches[shot.patch as usize];
        let source_pieces =
            &mesh.pieces[shooter.pieces.start as usize..shooter.pieces.end as usize];
        // A receiver piece can be reached only if some of it lies in front of some
        // source piece and some source piece lies above its plane.
        let reachable: Vec<bool> = mesh
            .pieces
            .iter()
            .map(|rp| {
                rp.patch != shot.patch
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
            .collect();
        out.par_iter_mut().enumerate().for_each(|(vi, o)| {
            let vertex = &mesh.vertices[vi];
            *o = Vec3::ZERO;
            if !reachable[vertex.piece as usize] {
                return;
            }
            let piece = &mesh.pieces[vertex.piece as usize];
            let (x, n) = receiver_point(mesh, vi);
            *o = shot
                .cells
                .iter()
                .map(|c| self.cell_irradiance(x, n, piece.patch, c, 0, shot, mesh, caster))
                .sum();
        });
    }
}
