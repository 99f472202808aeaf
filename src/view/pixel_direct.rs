//! A view with the direct light computed in every pixel and the indirect
//! light interpolated from the solution (`render --pixel-direct N`).
//!
//! What makes a rasterized radiosity view wrong is mostly the direct light:
//! shadows and penumbrae change faster than any affordable mesh, while the
//! light that has bounced once or more is smooth. So each vertex's solved
//! irradiance is split, E = D + I, with D the direct irradiance from the
//! emitters and point lights, estimated at the vertex by
//! [`FinalGather::direct_irradiance_at`], and I = E − D the rest. Every pixel
//! sample's surface is the rasterized view's (its z-buffer's piece); the
//! samples on one piece are shaded once, at the point x of the piece that
//! their mean image position shows (a camera ray's crossing), with radiance
//! L = Le + ρ·(D(x) + I(x))/π, D(x) the same estimator at the point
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
//! - A sample that shows the back of a one-sided face, or nothing, is 0, as
//!   in the rasterized view, whose samples these are; a pixel is the coverage-weighted mean of its
//!   pieces' radiance, so silhouettes keep the samples' 1/N² coverage.
//! - Shading points are keyed by pixel and first sample, vertices by their
//!   index, so the image does not depend on the thread count.
//!
//! The cost is the direct rays per pixel and piece, against a hemisphere of
//! gather rays per sample for [`super::pixel_gather`]: the direct light is
//! the part of the image that needs per-pixel work, and it is a few shadow
//! rays per pixel.

use super::pixel_gather::PIXEL_KEY_BASE;
use super::raster::{NO_FRONT, RadianceImage};
use crate::camera::Camera;
use crate::final_gather::FinalGather;
use crate::form_factor::receiver_point;
use crate::mesh::{Mesh, projection};
use crate::ray_caster::RayCaster;
use crate::scene::GatherSettings;
use crate::solve::{Solution, hidden};
use glam::{DVec2, Vec3};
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
/// light from `rays_per_pixel` shadow rays per emitter per pixel and the
/// indirect light from `solution`. `image` is the rasterized view through
/// the same camera: its samples say which piece's front each one shows.
///
/// A pixel's samples only find what it covers: the samples that show the
/// front of one piece are shaded once, at the point of the piece their mean
/// image position shows, with the pixel's rays in
/// proportion to their share (at least one), weighted by that share. Within
/// a pixel the direct light varies smoothly (a penumbra is many pixels wide)
/// and the interpolated indirect light is linear across an element, so one
/// shading point per piece loses nothing the samples resolved, while a
/// silhouette's coverage is kept to 1/N². Shading every sample instead took
/// 16× the surface evaluations at 4 × 4 samples, and 3.5× this view's time
/// (docs/view.md). The samples' pieces come from the rasterizer's z-buffer,
/// which has them already: a camera ray per sample cost more than the
/// shading (docs/performance.md).
pub fn direct_pixels(
    camera: &Camera,
    mesh: &Mesh,
    caster: &RayCaster,
    solution: &Solution,
    rays_per_pixel: u32,
    image: &RadianceImage,
    seed: u64,
) -> Vec<Vec3> {
    let indirect = vertex_indirect(mesh, caster, solution, seed);
    let samples = image.samples;
    let n = samples.per_axis();
    let n2 = n * n;
    let gather = FinalGather::new(
        mesh,
        caster,
        solution,
        GatherSettings {
            direct_samples: rays_per_pixel,
            indirect_samples: 0,
        },
        seed,
    );
    // A piece covering `covered` of the pixel's samples takes that share of
    // its rays, at least one.
    let rays_for = |covered: u32| {
        ((u64::from(rays_per_pixel.max(1)) * u64::from(covered)).div_ceil(u64::from(n2)) as u32)
            .max(1)
    };
    let (w, h) = (camera.width as usize, camera.height as usize);
    (0..w * h)
        .into_par_iter()
        .map(|p| {
            let (x, y) = (p % w, p / w);
            // (piece, samples, sum of their image positions, first sample's
            // index): a pixel meets few pieces, so a short list searched in
            // order.
            let mut groups: Vec<(u32, u32, DVec2, u32)> = Vec::new();
            for (j, i, piece_index) in front_pieces_of(image, x, y) {
                let at = samples.offset(i, j);
                match groups.iter_mut().find(|g| g.0 == piece_index) {
                    Some(g) => {
                        g.1 += 1;
                        g.2 += at;
                    }
                    None => groups.push((piece_index, 1, at, j * n + i)),
                }
            }
            let mut sum = Vec3::ZERO;
            for (piece_index, covered, at_sum, first) in groups {
                let piece = &mesh.pieces[piece_index as usize];
                // The point the samples' mean image position shows: inside
                // the piece (a convex polygon's image is convex), and within
                // the perspective's second order of their points' mean.
                let at = at_sum / f64::from(covered);
                let dir = camera.ray_direction((x as f64 + at.x) as f32, (y as f64 + at.y) as f32);
                let Some(point) = piece.traced_point(camera.eye, dir) else {
                    continue;
                };
                let key = PIXEL_KEY_BASE + (p as u64) * u64::from(n2) + u64::from(first);
                let origin = mesh.evaluation_point(piece_index, point);
                let rays = rays_for(covered);
                let e = gather.direct_irradiance_with(origin, piece.normal, piece.patch, key, rays)
                    + mesh.value_at(piece_index, point, |v| indirect[v as usize]);
                sum +=
                    covered as f32 * mesh.patches[piece.patch as usize].radiance(e.max(Vec3::ZERO));
            }
            sum / n2 as f32
        })
        .collect()
}

/// The samples (j, i) of pixel (x, y) that show a front face, with its
/// piece, in row order.
pub(super) fn front_pieces_of(
    image: &RadianceImage,
    x: usize,
    y: usize,
) -> impl Iterator<Item = (u32, u32, u32)> + '_ {
    let n = image.samples.per_axis() as usize;
    let row_len = image.width as usize * n;
    assert_eq!(
        image.front_pieces.len(),
        row_len * image.height as usize * n,
        "the image must keep its pieces (view::rasterize_keeping_pieces)"
    );
    (0..n).flat_map(move |j| {
        let row = (y * n + j) * row_len + x * n;
        image.front_pieces[row..row + n]
            .iter()
            .enumerate()
            .filter(|&(_, &piece)| piece != NO_FRONT)
            .map(move |(i, &piece)| (j as u32, i as u32, piece))
    })
}
