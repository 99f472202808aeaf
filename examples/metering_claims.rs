//! The method's claims, shown (issue 16, item 7): labelled figures for
//! docs/metering.md, each a grid of renders with a title, row and column
//! labels, and under every image the mean display luminance of its lit pixels.
//!
//!     cargo run --release --example metering_claims -- docs
//!
//! writes `metering-reflectance.png` (7a: incident against reflected-light
//! metering on a coal and a snow room, the lamp behind the camera),
//! `metering-scalars.png` (7c: the three scalars and the clip modes under white
//! and saturated light), `metering-exposure.png` (7d: a series in c) and
//! `metering-backlit.png` (7e: a subject before a bright window).

use diffusor::color::{luminance, srgb_u8};
use diffusor::display_mapping::Mapping;
use diffusor::meter::{self, Metering};
use diffusor::pipeline::{self, Rendered};
use diffusor::scene::{Clip, MeterScalar, MeteringMode, Scene, parse_ron};
use glam::Vec3;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::f32::consts::PI;
use std::path::{Path, PathBuf};

static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
/// Image side, pixels.
const SIZE: u32 = 160;

fn main() -> Result<(), diffusor::Error> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "docs".into()));
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| encode_error(&dir, "the shipped font does not parse"))?;
    reflectance(&dir)?;
    scalars(&dir)?;
    exposure(&dir)?;
    backlit(&dir)?;
    Ok(())
}

/// A grey room with a table; `lamp` is its ceiling lamp's emission, `rho` every
/// reflectance, `extra` more objects.
fn room(rho: [f32; 3], lamp: [f32; 3], extra: &str, metering: &str) -> Scene {
    let [r, g, b] = rho;
    let [lr, lg, lb] = lamp;
    let text = format!(
        r#"(
        materials: {{
            "surface": (reflectance: ({r}, {g}, {b})),
            "red": (reflectance: (0.9, 0.05, 0.05)),
            "white": (reflectance: (0.9, 0.9, 0.9)),
            "lamp": (reflectance: (0, 0, 0), emission: ({lr}, {lg}, {lb})),
            "window": (reflectance: (0, 0, 0), emission: (20, 20, 20)),
        }},
        objects: [
            (name: "room", shape: Box(min: (0, 0, 0), max: (3, 2.5, 4), inward: true), material: "surface"),
            (name: "lamp", shape: Quad([(1.2, 2.49, 3.2), (1.8, 2.49, 3.2), (1.8, 2.49, 3.8), (1.2, 2.49, 3.8)]), material: "lamp"),
            (name: "table", shape: Box(min: (0.8, 0, 0.8), max: (1.6, 0.7, 1.6)), material: "surface"),
            {extra}
        ],
        camera: (eye: (1.5, 1.4, 3.0), target: (1.5, 0.8, 0), fov_y_degrees: 70, width: {SIZE}, height: {SIZE}),
        mesh: (element_size: 0.1),
        solver: (residual: 0.002),
        metering: {metering},
    )"#
    );
    let desc = parse_ron(&text, Path::new("claims.ron")).expect("the figure scenes parse");
    Scene::from_desc(desc, Path::new("claims.ron"), Path::new(".")).expect("and are valid")
}

/// One image of a figure: sRGB pixels and the caption under it.
struct Cell {
    pixels: Vec<[u8; 3]>,
    caption: String,
}

/// The image `mapping` makes of `r`, captioned with its lit pixels' mean
/// display luminance (before sRGB).
fn cell(r: &Rendered, mapping: &Mapping) -> Cell {
    let mut sum = 0.0;
    let mut lit = 0;
    let pixels = r
        .image
        .pixels
        .iter()
        .map(|&p| {
            let d = mapping.display(p);
            if p.max_element() > 0.0 {
                sum += luminance(d);
                lit += 1;
            }
            d.to_array().map(srgb_u8)
        })
        .collect();
    Cell {
        pixels,
        caption: format!("mean {:.2}", sum / lit.max(1) as f32),
    }
}

/// The incident mapping of `metering` with m recomputed for `scalar`, `c` and
/// `clip`.
fn incident(metering: &Metering, scalar: MeterScalar, c: f32, clip: Clip) -> Mapping {
    let mut values: Vec<f32> = metering
        .diffusors
        .iter()
        .map(|d| meter::scalar(scalar, Vec3::from(d.irradiance)))
        .collect();
    Mapping::Linear {
        scale: c * PI / meter::median(&mut values),
        clip,
    }
}

/// 7a: coal (ρ = 0.2) and snow (ρ = 0.9) under the same lamp, behind the
/// camera; incident metering and the reflected-light baselines.
fn reflectance(dir: &Path) -> Result<(), diffusor::Error> {
    let rooms = [("coal, ρ = 0.2", 0.2f32), ("snow, ρ = 0.9", 0.9)];
    let modes = [
        ("incident", MeteringMode::Incident),
        ("mean value", MeteringMode::Mean),
        ("log-average", MeteringMode::LogAverage),
        ("Ward", MeteringMode::Ward),
    ];
    let renders: Vec<Rendered> = rooms
        .iter()
        .map(|&(_, rho)| pipeline::render(&room([rho; 3], [20.0; 3], "", "()"), |_| true))
        .collect::<Result<_, _>>()?;
    let cells = modes
        .iter()
        .map(|&(_, mode)| {
            renders
                .iter()
                .map(|r| cell(r, &Mapping::choose(mode, &r.metering, &r.image.pixels).0))
                .collect()
        })
        .collect();
    draw(
        &dir.join("metering-reflectance.png"),
        "7a. One room as coal and as snow, same lamp (behind the camera)",
        &rooms.map(|(n, _)| n.to_owned()),
        &modes.map(|(n, _)| n.to_owned()),
        cells,
        "Display value n before sRGB; 'mean' is the lit pixels' mean n. Only incident metering keeps coal dark and snow bright.",
    )
}

/// 7c: a red (ρ = 0.9, 0.05, 0.05) box and a white one under white and under
/// saturated red light; columns: the three scalars (hard clip) and the max
/// scalar with the hue and soft clips.
fn scalars(dir: &Path) -> Result<(), diffusor::Error> {
    let extra = r#"(name: "red box", shape: Box(min: (1.8, 0, 1.0), max: (2.4, 0.6, 1.6)), material: "red"),
            (name: "white box", shape: Box(min: (0.2, 0, 1.6), max: (0.7, 0.5, 2.1)), material: "white"),"#;
    let lights = [
        ("white light", [20.0f32, 20.0, 20.0]),
        ("red light (20, 1, 0.5)", [20.0, 1.0, 0.5]),
    ];
    let columns = [
        ("Y, hard clip", MeterScalar::Luminance, Clip::Hard),
        ("mean, hard", MeterScalar::Mean, Clip::Hard),
        ("max, hard", MeterScalar::Max, Clip::Hard),
        ("Y, hue clip", MeterScalar::Luminance, Clip::Hue),
        ("Y, soft clip", MeterScalar::Luminance, Clip::Soft),
    ];
    let mut cells = Vec::new();
    for &(_, lamp) in &lights {
        let r = pipeline::render(&room([0.5; 3], lamp, extra, "()"), |_| true)?;
        cells.push(
            columns
                .iter()
                .map(|&(_, s, clip)| cell(&r, &incident(&r.metering, s, 1.0, clip)))
                .collect(),
        );
    }
    draw(
        &dir.join("metering-scalars.png"),
        "7c. The scalar f of the diffusors' E and the clip, white and saturated light",
        &columns.map(|(n, _, _)| n.to_owned()),
        &lights.map(|(n, _)| n.to_owned()),
        cells,
        "m = π / median f(E). Under red light Y makes the red box (ρ_r = 0.9) exceed 1 in red; max does not; hue/soft keep its hue.",
    )
}

/// 7d: the exposure bias c = 2^EV, EV = −2 … +2.
fn exposure(dir: &Path) -> Result<(), diffusor::Error> {
    let r = pipeline::render(&room([0.5; 3], [20.0; 3], "", "()"), |_| true)?;
    let evs = [-2.0f32, -1.0, 0.0, 1.0, 2.0];
    let row = evs
        .iter()
        .map(|&ev| {
            cell(
                &r,
                &incident(&r.metering, MeterScalar::Luminance, ev.exp2(), Clip::Hard),
            )
        })
        .collect();
    draw(
        &dir.join("metering-exposure.png"),
        "7d. Exposure bias c = 2^EV: display = clip(c·m·L)",
        &evs.map(|ev| format!("EV {ev:+}, c = {}", ev.exp2())),
        &["grey room, ρ = 0.5".to_owned()],
        vec![row],
        "m fixed by the diffusors; c brightens or darkens on purpose.",
    )
}

/// 7e: a grey box before a bright window (an emitting back wall): incident
/// metering of the whole frame and of the box alone, and the baselines.
fn backlit(dir: &Path) -> Result<(), diffusor::Error> {
    let extra = r#"(name: "window", shape: Quad([(0.5, 0.6, 0.01), (2.5, 0.6, 0.01), (2.5, 2.2, 0.01), (0.5, 2.2, 0.01)]), material: "window"),
            (name: "subject", shape: Box(min: (1.2, 0, 1.0), max: (1.8, 1.2, 1.4)), material: "white"),"#;
    // A dim ceiling lamp (Le = 2); the window ten times as bright.
    let text_scene = |metering: &str| room([0.5; 3], [2.0; 3], extra, metering);
    let whole = pipeline::render(&text_scene("()"), |_| true)?;
    let subject = pipeline::render(&text_scene(r#"(objects: ["subject"])"#), |_| true)?;
    let cells = vec![vec![
        cell(&whole, &whole.mapping),
        cell(&subject, &subject.mapping),
        cell(
            &whole,
            &Mapping::choose(MeteringMode::Mean, &whole.metering, &whole.image.pixels).0,
        ),
        cell(
            &whole,
            &Mapping::choose(
                MeteringMode::LogAverage,
                &whole.metering,
                &whole.image.pixels,
            )
            .0,
        ),
    ]];
    draw(
        &dir.join("metering-backlit.png"),
        "7e. A subject before a bright window",
        &[
            "incident, whole frame".to_owned(),
            "incident, subject only".to_owned(),
            "mean value".to_owned(),
            "log-average".to_owned(),
        ],
        &["back-lit".to_owned()],
        cells,
        "Subject metering (metering.objects) meters the light on the subject, not the window.",
    )
}

fn encode_error(path: &Path, message: &str) -> diffusor::Error {
    diffusor::Error::Encode {
        path: path.to_owned(),
        message: message.to_owned(),
    }
}

/// Draws `cells` (rows of images) with a title, column and row labels, each
/// image's caption under it and a footnote, and writes the PNG atomically.
fn draw(
    path: &Path,
    title: &str,
    columns: &[String],
    rows: &[String],
    cells: Vec<Vec<Cell>>,
    footnote: &str,
) -> Result<(), diffusor::Error> {
    let fail = |e: String| encode_error(path, &e);
    let (left, top, gap, caption, foot) = (150u32, 64u32, 8u32, 20u32, 36u32);
    // Wide enough for the title and the footnote however few the columns.
    let width = (left + columns.len() as u32 * (SIZE + gap) + gap).max(900);
    let height = top + rows.len() as u32 * (SIZE + caption + gap) + foot;
    let mut buf = vec![255u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let text = |s: &str, x: u32, y: u32, size: u32| {
            root.draw(&Text::new(
                s.to_owned(),
                (x as i32, y as i32),
                ("sans-serif", size).into_font(),
            ))
            .map_err(|e| fail(e.to_string()))
        };
        text(title, 10, 8, 20)?;
        for (c, name) in columns.iter().enumerate() {
            text(name, left + c as u32 * (SIZE + gap), top - 24, 14)?;
        }
        for (r, row) in cells.iter().enumerate() {
            let y0 = top + r as u32 * (SIZE + caption + gap);
            text(&rows[r], 10, y0 + SIZE / 2 - 8, 14)?;
            for (c, cell) in row.iter().enumerate() {
                let x0 = left + c as u32 * (SIZE + gap);
                for (i, p) in cell.pixels.iter().enumerate() {
                    let (x, y) = (x0 + i as u32 % SIZE, y0 + i as u32 / SIZE);
                    root.draw_pixel((x as i32, y as i32), &RGBColor(p[0], p[1], p[2]))
                        .map_err(|e| fail(e.to_string()))?;
                }
                text(&cell.caption, x0, y0 + SIZE + 2, 13)?;
            }
        }
        text(footnote, 10, height - foot + 10, 13)?;
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    let image = image::RgbImage::from_raw(width, height, buf).expect("buffer of the right size");
    let mut bytes = Vec::new();
    image
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| fail(e.to_string()))?;
    diffusor::output_file::write_atomically(path, &bytes)?;
    println!("wrote {}", path.display());
    Ok(())
}
