//! docs/metering.png: the Cornell box as "coal" (every reflectance × 0.2), as it
//! is, and as "snow" (every reflectance × 0.9/0.725, so the white walls reflect
//! 0.9), under the same light; one row per metering mode (incident, mean,
//! log-average, Ward, fixed).
//!
//!     cargo run --release --example metering_montage -- docs/metering.png
//!
//! (`-- --quick PNG` draws small tiles on a coarse mesh, for CI.)

use diffusor::color::srgb_u8;
use diffusor::scene::MeteringMode;
use diffusor::{pipeline, scene::Scene};
use std::path::{Path, PathBuf};

fn main() -> Result<(), diffusor::Error> {
    // `--quick PNG`: 32-pixel tiles on a 100 mm mesh, so that CI can run it in
    // seconds (.ci/docs-figures --quick).
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.first().map(String::as_str) == Some("--quick");
    if quick {
        args.remove(0);
    }
    let out = PathBuf::from(
        args.first()
            .cloned()
            .unwrap_or_else(|| "docs/metering.png".into()),
    );
    let base = Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.ron"))?;
    let rooms = [("coal", 0.2f32), ("as is", 1.0), ("snow", 0.9 / 0.725)];
    let modes = [
        MeteringMode::Incident,
        MeteringMode::Mean,
        MeteringMode::LogAverage,
        MeteringMode::Ward,
        MeteringMode::Fixed(8.6),
    ];
    let (size, element_size) = if quick { (32u32, 0.1) } else { (160u32, 0.04) };
    let mut canvas = image::RgbImage::new(size * rooms.len() as u32, size * modes.len() as u32);
    for (col, (name, factor)) in rooms.iter().enumerate() {
        let mut scene = base.clone();
        scene.element_size = element_size;
        scene.camera.width = size;
        scene.camera.height = size;
        for m in &mut scene.materials {
            m.reflectance = (m.reflectance * *factor).min(glam::Vec3::splat(0.99));
        }
        let rendered = pipeline::render(&scene, |_| true)?;
        for (row, &mode) in modes.iter().enumerate() {
            let (mapping, _) = diffusor::display_mapping::Mapping::choose(
                mode,
                &rendered.metering,
                &rendered.image.pixels,
            );
            let mean: f32 = rendered
                .image
                .pixels
                .iter()
                .map(|&p| diffusor::color::luminance(mapping.display(p)))
                .sum::<f32>()
                / rendered.image.pixels.len() as f32;
            println!("{name:>6} | {mode:?}: mean display {mean:.3}");
            for (i, p) in rendered.image.pixels.iter().enumerate() {
                let d = mapping.display(*p).to_array().map(srgb_u8);
                let (x, y) = (i as u32 % size, i as u32 / size);
                canvas.put_pixel(col as u32 * size + x, row as u32 * size + y, image::Rgb(d));
            }
        }
    }
    let mut bytes = Vec::new();
    canvas
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| diffusor::Error::Encode {
            path: out.clone(),
            message: e.to_string(),
        })?;
    diffusor::output_file::write_atomically(&out, &bytes)?;
    println!("wrote {}", out.display());
    Ok(())
}
