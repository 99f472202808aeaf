//! View: the rasterized radiance image, its metered display encoding, and files.
//!
//! Display value = clip(c·m·L, 0, 1), then the sRGB transfer function to 8 bits.
//! The raw image is the linear radiance itself, unscaled, for HDR files.
//!
//! Both are made from the same box-filtered pixels: the rasterizer averages
//! each pixel's samples as radiance, and the display mapping is applied to
//! that mean, once per pixel. A pixel half covered by a light 20 times
//! brighter than white is then white, as on a sensor exposed for the room,
//! and the PNG stays the HDR file's exposure: mapping each sample and
//! averaging the display values would soften such edges but make the PNG an
//! image no exposure of the raw file gives (docs/view.md).

pub mod false_color;
pub mod pixel_direct;
pub mod pixel_gather;
mod projection;
pub mod raster;
pub mod wireframe;

use crate::color::srgb_u8;
use crate::display_mapping::Mapping;
use crate::error::{Error, Result};
use crate::output_file;
pub use raster::{NO_FRONT, RadianceImage, Samples, rasterize, rasterize_keeping_pieces};
use std::io::Cursor;
use std::path::Path;

/// 8-bit sRGB pixels (RGB, row-major) of a metered radiance image.
pub fn display_pixels(image: &RadianceImage, mapping: &Mapping) -> Vec<u8> {
    image
        .pixels
        .iter()
        .flat_map(|&l| mapping.display(l).to_array().map(srgb_u8))
        .collect()
}

/// Writes the metered image as an 8-bit sRGB PNG (atomically).
pub fn write_png(path: &Path, image: &RadianceImage, mapping: &Mapping) -> Result<()> {
    let pixels = display_pixels(image, mapping);
    write_png_pixels(path, image.width, image.height, &pixels)
}

/// Writes 8-bit sRGB pixels (RGB, row-major, `3 · width · height` bytes) as a
/// PNG (atomically): for display pixels drawn over, as by a wireframe.
pub fn write_png_pixels(path: &Path, width: u32, height: u32, pixels: &[u8]) -> Result<()> {
    let mut bytes = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut bytes),
        pixels,
        width,
        height,
        image::ExtendedColorType::Rgb8,
    )
    .map_err(|e| encode_error(path, e))?;
    output_file::write_atomically(path, &bytes)
}

/// Writes the raw linear radiance (W·sr⁻¹·m⁻²), unscaled, as Radiance `.hdr` or
/// OpenEXR `.exr`, chosen by the extension (atomically).
pub fn write_raw(path: &Path, image: &RadianceImage) -> Result<()> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let mut bytes = Vec::new();
    match ext.as_str() {
        "hdr" => {
            let px: Vec<image::Rgb<f32>> = image
                .pixels
                .iter()
                .map(|p| image::Rgb(p.to_array()))
                .collect();
            image::codecs::hdr::HdrEncoder::new(&mut bytes)
                .encode(&px, image.width as usize, image.height as usize)
                .map_err(|e| encode_error(path, e))?;
        }
        "exr" => {
            let flat: Vec<u8> = image
                .pixels
                .iter()
                .flat_map(|p| p.to_array())
                .flat_map(f32::to_ne_bytes)
                .collect();
            image::ImageEncoder::write_image(
                image::codecs::openexr::OpenExrEncoder::new(Cursor::new(&mut bytes)),
                &flat,
                image.width,
                image.height,
                image::ExtendedColorType::Rgb32F,
            )
            .map_err(|e| encode_error(path, e))?;
        }
        _ => {
            return Err(Error::Encode {
                path: path.to_owned(),
                message: "raw output must end in .hdr or .exr".into(),
            });
        }
    }
    output_file::write_atomically(path, &bytes)
}

fn encode_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Encode {
        path: path.to_owned(),
        message: e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn gradient() -> RadianceImage {
        let pixels = (0..12)
            .map(|i| Vec3::new(0.01 * i as f32, 1.5 + i as f32, 300.0 / (1 + i) as f32))
            .collect();
        RadianceImage {
            width: 4,
            height: 3,
            pixels,
            covered: 12,
            front_samples: 12,
            back_samples: Vec::new(),
            samples: Samples::ONE,
            depth: vec![0.0; 12],
            front_pieces: Vec::new(),
        }
    }

    #[test]
    fn raw_images_read_back_as_written() {
        let dir = std::env::temp_dir().join(format!("diffusor-raw-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let img = gradient();
        for (ext, tolerance) in [("exr", 0.0f32), ("hdr", 1.0 / 128.0)] {
            let path = dir.join(format!("raw.{ext}"));
            write_raw(&path, &img).unwrap();
            let back = image::open(&path).unwrap().to_rgb32f();
            assert_eq!((back.width(), back.height()), (4, 3));
            for (p, q) in img.pixels.iter().zip(back.pixels()) {
                for c in 0..3 {
                    // RGBE keeps an 8-bit mantissa per pixel: relative error < 1/128
                    // of the largest channel; EXR float is exact.
                    let scale = p.max_element();
                    assert!(
                        (p[c] - q.0[c]).abs() <= tolerance * scale + 1e-6,
                        "{ext}: {p} vs {:?}",
                        q.0
                    );
                }
            }
        }
        assert!(write_raw(&dir.join("raw.png"), &img).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
