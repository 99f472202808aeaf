//! A view with the direct light computed at every pixel sample and the
//! indirect light interpolated from the solution (`render --pixel-direct N`).
//!
//! What makes a rasterized radiosity view wrong is mostly the direct light:
//! shadows and penumbrae change faster than any affordable mesh, while the
//! light that has bounced once or more is smooth. So each vertex's solved
//! irradiance is split, E = D + I, with D the direct irradiance from the
//! emitters and point lights, estimated at the vertex by
//! [`FinalGather::direct_irradiance_at`], and I = E − D the rest. Every pixel
//! sample's surface point is found by a camera ray, and its radiance is
//! L = Le + ρ·(D(x) + I(x))/π with D(x) the same estimator at the point
//! (Lambert's exact unoccluded factor times a visible fraction from
//! stratified shadow rays: exact wherever the light is wholly seen or wholly
//! hidden) and I(x) the mesh's interpolation of the vertices' I.
//!
//! Invariants:
//! - Where the vertices' D is the solver's own direct light (a light wholly
//!   seen from them, a point light), I is exactly what the solution reflected
//!   on: the view adds nothing the solution did not deliver and loses nothing.
//! - Hidden vertices ([`crate::solve::hidden`]: a floor under a block) take
//!   their visible neighbours' I ([`projection::filled_hidden`]), so an
//!   element across a contact line interpolates the visible side's indirect
//!   light instead of being pulled towards the hidden vertex's zero.
//! - The sky's light stays in I (the solver's sky shot is its own direct
//!   light, read as it was solved).
//! - E is clamped at zero per channel: where a penumbra vertex's D reads
//!   above the solver's (both are sampled), I can be negative.
//! - A sample that meets the back of a one-sided face, or nothing, is 0, as
//!   in the rasterized view; samples are keyed by pixel and sample, vertices
//!   by their index, so the image does not depend on the thread count.
//!
//! The cost is a camera ray and the direct rays per sample, against a
//! hemisphere of gather rays for [`super::pixel_gather`]: the direct light is
//! the part of the image that needs per-pixel work, and it is a few shadow
//! rays per pixel.

use super::pixel_gather::shade_samples;
use super::raster::Samples;
use crate::camera::Camera;
use crate::final_gather::FinalGather;
use crate::form_factor::receiver_point;
use crate::mesh::{Mesh, projection};
use crate::ray_caster::RayCaster;
use crate::scene::GatherSettings;
use crate::solve::{Solution, hidden};
use glam::Vec3;
use rayon::prelude::*;

/// Shadow rays per emitter (before the gather's growth with solid angle)
/// with which each vertex's direct light is estimated: as many as the
/// solver's default source cells, so the split E = D + I is as fine as the
/// light's own shot.
pub const VERTEX_DIRECT_RAYS: u32 = 64;

/// The indirect irradiance I = E − D at every vertex (W·m⁻², RGB; the
/// ambient term included, as shown), hidden vertices filled from their
/// visible neighbours.
pub fn vertex_indirect(
    mesh: &Mesh,
    caster: &RayCaster,
    solution: &Solution,
    seed: u64,
) -> Vec<Vec3> {
    let gather = FinalGather::new(
        mesh,
        caster,
        solution,
        GatherSettings {
            direct_samples: VERTEX_DIRECT_RAYS,
            indirect_samples: 0,
        },
        seed,
    );
    let indirect: Vec<Vec3> = (0..mesh.vertices.len())
        .into_par_iter()
        .map(|v| {
            let (x, n) = receiver_point(mesh, v);
            let patch = mesh.pieces[mesh.vertices[v].piece as usize].patch;
            solution.shown_irradiance(v) - gather.direct_irradiance_at(x, n, patch, v as u64)
        })
        .collect();
    let hidden = hidden::hidden_vertices(mesh, caster);
    projection::filled_hidden(mesh, &indirect, &hidden)
}

/// Radiance (W·sr⁻¹·m⁻², RGB) of every pixel of `camera`'s view, row-major
/// from the top row, each the mean of its N × N samples, with the direct
/// light from `rays_per_pixel` shadow rays per emitter per pixel (spread over
/// the samples, at least one each) and the indirect light from `solution`.
pub fn direct_pixels(
    camera: &Camera,
    mesh: &Mesh,
    caster: &RayCaster,
    solution: &Solution,
    rays_per_pixel: u32,
    samples: Samples,
    seed: u64,
) -> Vec<Vec3> {
    let indirect = vertex_indirect(mesh, caster, solution, seed);
    let n2 = samples.per_axis() * samples.per_axis();
    let gather = FinalGather::new(
        mesh,
        caster,
        solution,
        GatherSettings {
            direct_samples: rays_per_pixel.div_ceil(n2).max(1),
            indirect_samples: 0,
        },
        seed,
    );
    shade_samples(camera, samples, |dir, key| {
        let Some(hit) = caster.closest_hit(camera.eye, dir, 0.0, f32::INFINITY) else {
            return Vec3::ZERO;
        };
        if !hit.front {
            return Vec3::ZERO;
        }
        let piece = &mesh.pieces[hit.piece as usize];
        let origin = mesh.evaluation_point(hit.piece, hit.point);
        let e = gather.direct_irradiance_at(origin, piece.normal, hit.patch, key)
            + mesh.value_at(hit.piece, hit.point, |v| indirect[v as usize]);
        mesh.patches[hit.patch as usize].radiance(e.max(Vec3::ZERO))
    })
}
