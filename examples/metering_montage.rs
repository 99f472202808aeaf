//! docs/metering.png: the Cornell box as "coal" (every reflectance × 0.2), as it
//! is, and as "snow" (every reflectance × 0.9/0.725, so the white walls reflect
//! 0.9), under the same light; one row per metering mode (incident, mean,
//! log-average, Ward, fixed). A title, each column's room and each row's
//! mode are written on it.
//!
//!     cargo run --release --example metering_montage -- docs/metering.png
//!
//! (`-- --quick PNG` draws small tiles on a coarse mesh, for CI.)

use diffusor::color::srgb_u8;
use diffusor::scene::MeteringMode;
use diffusor::{pipeline, scene::Scene};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::{Path, PathBuf};

static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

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
    let rooms = [
        ("coal", "coal (ρ × 0.2)", 0.2f32),
        ("as is", "as is", 1.0),
        ("snow", "snow (white ρ = 0.9)", 0.9 / 0.725),
    ];
    let modes = [
        (MeteringMode::Incident, "incident"),
        (MeteringMode::Mean, "mean value"),
        (MeteringMode::LogAverage, "log-average"),
        (MeteringMode::Ward, "Ward"),
        (MeteringMode::Fixed(8.6), "fixed m = 8.6"),
    ];
    let (size, element_size) = if quick { (32u32, 0.1) } else { (160u32, 0.04) };
    let mut canvas = image::RgbImage::new(size * rooms.len() as u32, size * modes.len() as u32);
    for (col, (name, _, factor)) in rooms.iter().enumerate() {
        let mut scene = base.clone();
        scene.element_size = element_size;
        scene.camera.width = size;
        scene.camera.height = size;
        for m in &mut scene.materials {
            m.reflectance = (m.reflectance * *factor).min(glam::Vec3::splat(0.99));
        }
        let rendered = pipeline::render(&scene, |_| true)?;
        for (row, &(mode, _)) in modes.iter().enumerate() {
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
    let canvas = labelled(
        &out,
        &canvas,
        size,
        &rooms.map(|r| r.1),
        &modes.map(|m| m.1),
    )?;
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

/// `tiles` (a grid of `size`-pixel images) with a title above, each column's
/// room over it and each row's metering mode left of it.
fn labelled(
    out: &Path,
    tiles: &image::RgbImage,
    size: u32,
    columns: &[&str],
    rows: &[&str],
) -> Result<image::RgbImage, diffusor::Error> {
    let fail = |message: String| diffusor::Error::Encode {
        path: out.to_owned(),
        message,
    };
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| fail("the shipped font does not parse".into()))?;
    let (left, top, gap) = (120u32, 56u32, 8u32);
    // Room for the column labels however small the tiles (--quick).
    let pitch = (size + gap).max(150);
    let width = (left + columns.len() as u32 * pitch).max(560);
    let height = top + rows.len() as u32 * (size + gap);
    let mut buf = vec![255u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let text = |s: &str, x: u32, y: u32, px: u32| {
            root.draw(&Text::new(
                s.to_owned(),
                (x as i32, y as i32),
                ("sans-serif", px).into_font(),
            ))
            .map_err(|e| fail(e.to_string()))
        };
        text(
            "Cornell box: metering mode (rows) × reflectances (columns), same light",
            8,
            6,
            16,
        )?;
        for (c, name) in columns.iter().enumerate() {
            text(name, left + c as u32 * pitch, top - 22, 13)?;
        }
        for (r, name) in rows.iter().enumerate() {
            let y0 = top + r as u32 * (size + gap);
            text(name, 8, y0 + size / 2 - 7, 13)?;
            for c in 0..columns.len() as u32 {
                let x0 = left + c * pitch;
                for y in 0..size {
                    for x in 0..size {
                        let p = tiles.get_pixel(c * size + x, r as u32 * size + y).0;
                        root.draw_pixel(
                            ((x0 + x) as i32, (y0 + y) as i32),
                            &RGBColor(p[0], p[1], p[2]),
                        )
                        .map_err(|e| fail(e.to_string()))?;
                    }
                }
            }
        }
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    Ok(image::RgbImage::from_raw(width, height, buf).expect("buffer of the right size"))
}
