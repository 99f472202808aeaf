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
//! `metering-backlit.png` (7e: a subject before a bright window) and
//! `metering-samples.png` with `metering-samples.csv` (7b: m against the number
//! of diffusors beside the mean-value scale over as many pixel samples, spread
//! over jitter seeds). Parts after the directory draw only those figures:
//!
//!     cargo run --release --example metering_claims -- docs 7b

use diffusor::color::{luminance, srgb_u8};
use diffusor::display_mapping::Mapping;
use diffusor::meter::{self, Metering};
use diffusor::pipeline::{self, Rendered};
use diffusor::scene::{
    Clip, MeterScalar, MeteringMode, MeteringSettings, Overrides, Scene, parse_ron,
};
use glam::Vec3;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::f32::consts::PI;
use std::path::{Path, PathBuf};

static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
/// Image side, pixels.
const SIZE: u32 = 160;

fn main() -> Result<(), diffusor::Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = PathBuf::from(args.first().cloned().unwrap_or_else(|| "docs".into()));
    let parts: Vec<&str> = args.iter().skip(1).map(String::as_str).collect();
    let wanted = |part: &str| parts.is_empty() || parts.contains(&part);
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| encode_error(&dir, "the shipped font does not parse"))?;
    if wanted("7a") {
        reflectance(&dir)?;
    }
    if wanted("7b") {
        samples(&dir)?;
    }
    if wanted("7c") {
        scalars(&dir)?;
    }
    if wanted("7d") {
        exposure(&dir)?;
    }
    if wanted("7e") {
        backlit(&dir)?;
    }
    Ok(())
}

/// Grid sides n of 7b (n² diffusors or pixel samples; 10 is the default grid).
const SIDES: [u32; 8] = [1, 2, 4, 8, 10, 16, 32, 64];
/// Jitter seeds per n in 7b.
const SEEDS: u64 = 16;

/// 7b: on the Cornell box (100 mm elements, 256² pixels), for every n and
/// jitter seed, incident m over an n × n jittered grid of diffusors and the
/// mean-value scale ([`Mapping::for_pixels`]) over the pixels of the same
/// jittered rays; each divided by its median over the seeds at 64².
fn samples(dir: &Path) -> Result<(), diffusor::Error> {
    let size = 256u32;
    let mut scene = Scene::load_with(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.ron"),
        &Overrides::solver_defaults_at(0.025),
    )?;
    scene.element_size = 0.1;
    scene.camera.width = size;
    scene.camera.height = size;
    let r = pipeline::render(&scene, |_| true)?;
    let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
    // rows[k][s] = (incident m, mean-value scale) for SIDES[k], seed s.
    let mut rows: Vec<Vec<(f32, f32)>> = Vec::new();
    for &n in &SIDES {
        let mut row = Vec::new();
        for seed in 0..SEEDS {
            let settings = MeteringSettings {
                grid: [n, n],
                jitter: Some(seed),
                ..scene.metering.clone()
            };
            // At n = 1 the one jittered ray may leave the open box: no m.
            let m = match meter::meter(
                &settings,
                &scene.camera,
                &r.mesh,
                &r.caster,
                &r.solution,
                &names,
            ) {
                Ok(metering) => metering.scale,
                Err(diffusor::Error::Metering(_)) => f32::NAN,
                Err(e) => return Err(e),
            };
            let mut pixels = Vec::new();
            for j in 0..n {
                for i in 0..n {
                    let [fx, fy] = meter::grid_point(&settings, i, j);
                    let x = ((fx * size as f32) as u32).min(size - 1);
                    let y = ((fy * size as f32) as u32).min(size - 1);
                    pixels.push(r.image.pixels[(y * size + x) as usize]);
                }
            }
            let mean = match Mapping::for_pixels(MeteringMode::Mean, &pixels, 1.0) {
                Some(Mapping::Linear { scale, .. }) => scale,
                // No lit sample (possible at n = 1): no mean-value scale.
                _ => f32::NAN,
            };
            row.push((m, mean));
        }
        rows.push(row);
    }
    let finite_median = |mut v: Vec<f32>| {
        v.retain(|x| x.is_finite());
        meter::median(&mut v)
    };
    let last = rows.last().expect("SIDES is not empty");
    let m64 = finite_median(last.iter().map(|p| p.0).collect());
    let r64 = finite_median(last.iter().map(|p| p.1).collect());
    let mut csv = String::from(
        "n,samples,seed,incident_m,mean_value_scale,incident_normalised,mean_value_normalised\n",
    );
    // (n², [min, p10, median, p90, max]) per method.
    let mut summary: Vec<(f64, [f32; 5], [f32; 5])> = Vec::new();
    let five = |mut v: Vec<f32>| {
        v.retain(|x| x.is_finite());
        if v.is_empty() {
            return [f32::NAN; 5];
        }
        [
            meter::percentile(&mut v, 0.0),
            meter::percentile(&mut v, 10.0),
            meter::percentile(&mut v, 50.0),
            meter::percentile(&mut v, 90.0),
            meter::percentile(&mut v, 100.0),
        ]
    };
    for (k, &n) in SIDES.iter().enumerate() {
        for (seed, &(m, mean)) in rows[k].iter().enumerate() {
            csv += &format!(
                "{n},{},{seed},{m},{mean},{},{}\n",
                n * n,
                m / m64,
                mean / r64
            );
        }
        let none = rows[k].iter().filter(|p| !p.0.is_finite()).count();
        let none_r = rows[k].iter().filter(|p| !p.1.is_finite()).count();
        if none + none_r > 0 {
            println!(
                "7b n = {n}: {none} seeds without a diffusor, {none_r} without a lit pixel (left out)"
            );
        }
        let inc = five(rows[k].iter().map(|p| p.0 / m64).collect());
        let refl = five(rows[k].iter().map(|p| p.1 / r64).collect());
        println!(
            "7b n = {n:>2} ({:>4} samples): incident median {:.3}, 10–90 % {:.3}…{:.3}, min–max {:.3}…{:.3}; mean value median {:.3}, 10–90 % {:.3}…{:.3}, min–max {:.3}…{:.3}",
            n * n,
            inc[2],
            inc[1],
            inc[3],
            inc[0],
            inc[4],
            refl[2],
            refl[1],
            refl[3],
            refl[0],
            refl[4]
        );
        summary.push(((n * n) as f64, inc, refl));
    }
    let csv_path = dir.join("metering-samples.csv");
    diffusor::output_file::write_atomically(&csv_path, csv.as_bytes())?;
    println!("wrote {}", csv_path.display());
    plot_samples(&dir.join("metering-samples.png"), &summary)
}

/// 7b's chart: median and min–max band over the seeds against n², log x.
fn plot_samples(path: &Path, summary: &[(f64, [f32; 5], [f32; 5])]) -> Result<(), diffusor::Error> {
    let fail = |e: String| encode_error(path, &e);
    let (width, height) = (900u32, 560u32);
    let (lo, hi) = summary.iter().fold((1.0f32, 1.0f32), |(a, b), (_, i, r)| {
        (a.min(i[0]).min(r[0]), b.max(i[4]).max(r[4]))
    });
    let mut buf = vec![255u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "7b. Scale against the number of samples, Cornell box (16 jitter seeds each)",
                ("sans-serif", 20),
            )
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(
                (0.8f64..5000.0).log_scale(),
                ((lo / 1.2) as f64..(hi * 1.2) as f64).log_scale(),
            )
            .map_err(|e| fail(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("samples n² (diffusors, or pixels for the mean value; log)")
            .y_desc("scale / its median at 64² (1 = converged; log)")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.2}"))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        let series = [
            ("incident m = π / median E", RGBColor(200, 60, 20), 0usize),
            ("mean-value scale 1/(2·mean Y)", RGBColor(30, 90, 200), 1),
        ];
        for (name, color, which) in series {
            let pick = |s: &(f64, [f32; 5], [f32; 5])| if which == 0 { s.1 } else { s.2 };
            let upper: Vec<(f64, f64)> = summary.iter().map(|s| (s.0, pick(s)[4] as f64)).collect();
            let lower: Vec<(f64, f64)> = summary.iter().map(|s| (s.0, pick(s)[0] as f64)).collect();
            let band: Vec<(f64, f64)> = upper
                .iter()
                .copied()
                .chain(lower.iter().rev().copied())
                .collect();
            chart
                .draw_series(std::iter::once(Polygon::new(
                    band,
                    color.mix(0.18).filled(),
                )))
                .map_err(|e| fail(e.to_string()))?
                .label(format!("{name}: min–max over seeds"))
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], color.mix(0.18).filled())
                });
            let median: Vec<(f64, f64)> =
                summary.iter().map(|s| (s.0, pick(s)[2] as f64)).collect();
            chart
                .draw_series(LineSeries::new(median.clone(), color.stroke_width(2)))
                .map_err(|e| fail(e.to_string()))?
                .label(format!("{name}: median over seeds"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(median.iter().map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(|e| fail(e.to_string()))?;
        }
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    diffusor::view::write_png_pixels(path, width, height, &buf)?;
    println!("wrote {}", path.display());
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
    diffusor::view::write_png_pixels(path, width, height, &buf)?;
    println!("wrote {}", path.display());
    Ok(())
}
