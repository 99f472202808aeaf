//! A view shaded by a final gather at every pixel sample (two-pass radiosity's
//! "final gather" image; `render --pixel-gather N`).
//!
//! The rasterized view shows the solution's vertex values, interpolated: its
//! error is the mesh's wherever the light changes faster than the elements
//! (penumbrae, contact shadows, the corners of a room). Here every pixel
//! sample's surface is the rasterized view's (its z-buffer's piece), its
//! point the camera ray's on that piece, and its radiance is
//! L = Le + ρ·E/π with E gathered there ([`FinalGather`]): direct light exact
//! with shadow rays, indirect light from the solution's reflected radiance
//! along cosine rays. The solution then only has to carry the indirect light,
//! which is smooth, so a coarse mesh serves; the image costs a gather per
//! sample and is view-dependent, where the rasterized view is free once
//! solved.
//!
//! A pixel of N × N samples spreads its gather over them: each sample
//! gathers with 1/N² of the pixel's indirect and direct rays (at least one
//! each), so a pixel costs about the same whatever N, and its samples stratify
//! the pixel's area as well as its hemisphere.
//!
//! Invariants: a sample that shows the back of a one-sided face is black, and
//! one that shows nothing is 0, as in the rasterized view whose samples these
//! are (a two-sided face shows the side facing the camera); samples are keyed by pixel and sample
//! index, so the image does not depend on the thread count.

use super::pixel_direct::front_pieces_of;
use super::raster::{RadianceImage, Samples};
use crate::camera::Camera;
use crate::final_gather::FinalGather;
use crate::mesh::Mesh;
use crate::ray_caster::RayCaster;
use crate::scene::GatherSettings;
use crate::solve::Solution;
use glam::Vec3;
use rayon::prelude::*;

/// Keys of pixel samples start here, clear of the vertex keys (vertex index)
/// that a gather at every vertex uses, so the two never share samples.
pub(super) const PIXEL_KEY_BASE: u64 = 1 << 48;

/// The gather settings of one of a pixel's N × N samples, for `per_pixel`
/// rays per pixel.
pub fn per_sample(per_pixel: GatherSettings, samples: Samples) -> GatherSettings {
    let n2 = samples.per_axis() * samples.per_axis();
    GatherSettings {
        direct_samples: per_pixel.direct_samples.div_ceil(n2).max(1),
        indirect_samples: per_pixel.indirect_samples.div_ceil(n2).max(1),
    }
}

/// Radiance (W·sr⁻¹·m⁻², RGB) of every pixel of `camera`'s view, row-major
/// from the top row, each the mean of its N × N samples, with E gathered from
/// `solution` with `per_pixel` rays per pixel and `seed`. `image` is the
/// rasterized view through the same camera: its samples say which piece's
/// front each one shows.
pub fn gather_pixels(
    camera: &Camera,
    mesh: &Mesh,
    caster: &RayCaster,
    solution: &Solution,
    per_pixel: GatherSettings,
    image: &RadianceImage,
    seed: u64,
) -> Vec<Vec3> {
    let samples = image.samples;
    let gather = FinalGather::new(mesh, caster, solution, per_sample(per_pixel, samples), seed);
    let n = samples.per_axis();
    let (w, h) = (camera.width as usize, camera.height as usize);
    // Keys are unique per pixel sample and clear of vertex keys
    // ([`PIXEL_KEY_BASE`]), and the pixels are independent, so the image
    // does not depend on the thread count.
    (0..w * h)
        .into_par_iter()
        .map(|p| {
            let (x, y) = (p % w, p / w);
            let mut sum = Vec3::ZERO;
            for (j, i, piece_index) in front_pieces_of(image, x, y) {
                let offset = samples.offset(i, j);
                let dir = camera
                    .ray_direction((x as f64 + offset.x) as f32, (y as f64 + offset.y) as f32);
                let piece = &mesh.pieces[piece_index as usize];
                let Some(point) = piece.traced_point(camera.eye, dir) else {
                    continue;
                };
                let key = PIXEL_KEY_BASE + (p as u64) * u64::from(n * n) + u64::from(j * n + i);
                // L = Le + ρ·E/π at the front the sample shows.
                let e = gather
                    .gather(point, piece.normal, piece.patch, key)
                    .irradiance;
                sum += mesh.patches[piece.patch as usize].radiance(e);
            }
            sum / (n * n) as f32
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pixel_spreads_its_rays_over_its_samples() {
        let pixel = GatherSettings {
            direct_samples: 16,
            indirect_samples: 256,
        };
        let one = per_sample(pixel, Samples::ONE);
        assert_eq!(one, pixel);
        let four = per_sample(pixel, Samples::new(4).unwrap());
        assert_eq!((four.direct_samples, four.indirect_samples), (1, 16));
        // Never below one ray of each.
        let eight = per_sample(pixel, Samples::new(8).unwrap());
        assert_eq!((eight.direct_samples, eight.indirect_samples), (1, 4));
        let sixteen = per_sample(pixel, Samples::new(16).unwrap());
        assert_eq!((sixteen.direct_samples, sixteen.indirect_samples), (1, 1));
    }
}
