//! View: the rasterized radiance image, its metered display encoding, and files.
//!
//! Display value = clip(c·m·L, 0, 1), then the sRGB transfer function to 8 bits.
//! The raw image is the linear radiance itself, unscaled, for HDR files.

pub mod raster;

use crate::color::srgb_u8;
use crate::error::{Error, Result};
use crate::meter::Metering;
use crate::output_file;
pub use raster::{RadianceImage, rasterize};
use std::io::Cursor;
use std::path::Path;

/// 8-bit sRGB pixels (RGB, row-major) of a metered radiance image.
pub fn display_pixels(image: &RadianceImage, metering: &Metering) -> Vec<u8> {
    image
        .pixels
        .iter()
        .flat_map(|&l| metering.display(l).to_array().map(srgb_u8))
        .collect()
}

/// Writes the metered image as an 8-bit sRGB PNG (atomically).
pub fn write_png(path: &Path, image: &RadianceImage, metering: &Metering) -> Result<()> {
    let pixels = display_pixels(image, metering);
    let mut bytes = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut bytes),
        &pixels,
        image.width,
        image.height,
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
