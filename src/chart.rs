//! Speed against accuracy: a sweep of solver settings, each run's wall time,
//! rays and error against the Monte Carlo reference, drawn as a log–log chart.
//!
//! The sweep: estimator (vertex, shooting) × element size (2h, h, h/2 with h
//! the scene's) × a cost level (the vertex estimator: residual 1e-2, 1e-3,
//! 1e-4; shooting: 16 384, 65 536, 262 144 rays per shot at the scene's
//! residual). The error is the relative RMS ([`crate::error_metrics`]) of the
//! irradiance at probe points against the reference gather at the same points.
//! The chart's text uses DejaVu Sans, shipped in `assets/fonts/` and compiled
//! in, so a machine without fonts draws it.

use crate::error::{Error, Result};
use crate::error_metrics::relative_rms;
use crate::pipeline::{self, Solved};
use crate::probe::{ProbePoint, Status, probe_solution};
use crate::scene::{EstimatorKind, MeshingMode, Scene};
use glam::Vec3;
use plotters::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

// The font every label is drawn with: one copy in the binary, shared with
// the false-colour legend.
use crate::view::false_color::FONT;

/// One run of the sweep.
#[derive(Clone, Debug, Serialize)]
pub struct Run {
    /// "vertex" or "shooting".
    pub estimator: String,
    /// Element size, metres.
    pub element_size: f32,
    /// Stopping residual.
    pub residual: f64,
    /// Rays per shot (shooting only; 0 for vertex).
    pub shooting_rays: usize,
    /// Wall time of mesh + BVH + solve, seconds.
    pub seconds: f64,
    /// Rays cast by the solver.
    pub rays: u64,
    /// Shots taken.
    pub shots: usize,
    /// Relative RMS of irradiance at the points against the reference.
    pub error: f64,
}

/// Runs the sweep on `scene` at `points`, against reference irradiances
/// `reference` (one per point, None where there is none). `progress` sees each
/// finished run.
pub fn sweep(
    scene: &Scene,
    points: &[ProbePoint],
    reference: &[Option<Vec3>],
    mut progress: impl FnMut(&Run),
) -> Result<Vec<Run>> {
    let h = scene.element_size;
    let mut runs = Vec::new();
    for estimator in [EstimatorKind::Vertex, EstimatorKind::Shooting] {
        for size in [2.0 * h, h, 0.5 * h] {
            for level in 0..3 {
                let mut s = scene.clone();
                s.solver.estimator = estimator;
                match estimator {
                    EstimatorKind::Vertex => s.solver.residual = [1e-2, 1e-3, 1e-4][level],
                    EstimatorKind::Shooting => {
                        s.solver.shooting_rays = [16_384, 65_536, 262_144][level]
                    }
                }
                // The sweep compares estimators on uniform meshes.
                s.element_size = size;
                s.meshing.mode = MeshingMode::Uniform;
                let t = Instant::now();
                let Solved { mesh, solution, .. } = pipeline::solve(&s, |_| true)?;
                let seconds = t.elapsed().as_secs_f64();
                let tol = crate::probe::DEFAULT_TOLERANCE * mesh.scene_diagonal;
                let got = probe_solution(&mesh, &solution, points, tol);
                let (mut a, mut b) = (Vec::new(), Vec::new());
                for (g, r) in got.iter().zip(reference) {
                    if let (Status::Ok, Some(v), Some(r)) = (g.located.status, g.irradiance, r) {
                        a.push(v);
                        b.push(*r);
                    }
                }
                let error = relative_rms(&a, &b).ok_or_else(|| {
                    Error::invalid(
                        "chart",
                        "no probe point has both a solution and a reference value",
                    )
                })?;
                let run = Run {
                    estimator: format!("{estimator:?}").to_lowercase(),
                    element_size: size,
                    residual: s.solver.residual,
                    shooting_rays: if estimator == EstimatorKind::Shooting {
                        s.solver.shooting_rays
                    } else {
                        0
                    },
                    seconds,
                    rays: solution.stats.rays,
                    shots: solution.stats.shots,
                    error,
                };
                progress(&run);
                runs.push(run);
            }
        }
    }
    Ok(runs)
}

/// The runs as CSV.
pub fn to_csv(runs: &[Run]) -> String {
    let mut s = String::from(
        "estimator,element_size_m,residual,shooting_rays,seconds,rays,shots,relative_rms\n",
    );
    for r in runs {
        let _ = writeln!(
            s,
            "{},{},{},{},{:.4},{},{},{:.6}",
            r.estimator,
            r.element_size,
            r.residual,
            r.shooting_rays,
            r.seconds,
            r.rays,
            r.shots,
            r.error
        );
    }
    s
}

/// Draws error (log) against time (log), one curve per estimator and element
/// size, into a PNG of `width` × `height` pixels.
pub fn draw(path: &Path, runs: &[Run], title: &str, width: u32, height: u32) -> Result<()> {
    let fail = |e: String| Error::Encode {
        path: path.to_owned(),
        message: e,
    };
    // Registering twice is harmless (the map entry is replaced).
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| fail("the shipped font does not parse".into()))?;
    let mut buf = vec![255u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let (t0, t1) = runs.iter().fold((f64::MAX, f64::MIN), |(a, b), r| {
            (a.min(r.seconds), b.max(r.seconds))
        });
        let (e0, e1) = runs.iter().fold((f64::MAX, f64::MIN), |(a, b), r| {
            (a.min(r.error), b.max(r.error))
        });
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(
                (t0 / 1.5..t1 * 1.5).log_scale(),
                (e0 / 1.5..e1 * 1.5).log_scale(),
            )
            .map_err(|e| fail(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("wall time of mesh + solve, s (log)")
            .y_desc("relative RMS error of E vs reference (log)")
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        let mut curves: Vec<(String, f32)> = Vec::new();
        for r in runs {
            if !curves
                .iter()
                .any(|(e, s)| *e == r.estimator && *s == r.element_size)
            {
                curves.push((r.estimator.clone(), r.element_size));
            }
        }
        for (k, (est, size)) in curves.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            let mut pts: Vec<(f64, f64)> = runs
                .iter()
                .filter(|r| r.estimator == *est && r.element_size == *size)
                .map(|r| (r.seconds, r.error))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let style = if est == "vertex" {
                color.stroke_width(2)
            } else {
                color.stroke_width(1)
            };
            chart
                .draw_series(LineSeries::new(pts.clone(), style))
                .map_err(|e| fail(e.to_string()))?
                .label(format!("{est}, element {:.1} mm", size * 1000.0))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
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
    crate::view::write_png_pixels(path, width, height, &buf)
}

/// A log axis' tick value to three significant digits, without trailing zeros
/// ("1000", "0.05"), so rounding in the scale's key points does not show.
fn tick(v: f64) -> String {
    if v <= 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (2 - v.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A point of a [`Series`] with the text written beside it.
#[derive(Clone, Debug)]
pub struct LabelledPoint {
    /// Abscissa (> 0: the axes are logarithmic).
    pub x: f64,
    /// Ordinate (> 0).
    pub y: f64,
    /// Text drawn beside the point (e.g. its element size).
    pub label: String,
}

/// A curve of a [`Panel`]: its points joined in the order given.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// The points; an empty series is left out of the panel and its legend.
    pub points: Vec<LabelledPoint>,
}

/// One log–log chart of a [`draw_panels`] grid.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Caption above the panel.
    pub title: String,
    /// Horizontal axis description.
    pub x_desc: String,
    /// Vertical axis description.
    pub y_desc: String,
    /// Curves, coloured by their index (the same index gets the same colour
    /// in every panel).
    pub series: Vec<Series>,
}

/// Draws `panels` row by row in a grid of `columns` columns, each a log–log
/// chart whose points carry their labels, into a PNG of `width` × `height`
/// pixels. Points with a non-positive or non-finite coordinate are skipped
/// (a log axis cannot show them).
pub fn draw_panels(
    path: &Path,
    panels: &[Panel],
    columns: usize,
    width: u32,
    height: u32,
) -> Result<()> {
    let fail = |e: String| Error::Encode {
        path: path.to_owned(),
        message: e,
    };
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| fail("the shipped font does not parse".into()))?;
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns).max(1);
    let mut buf = vec![255u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let areas = root.split_evenly((rows, columns));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            let usable =
                |p: &LabelledPoint| p.x > 0.0 && p.y > 0.0 && p.x.is_finite() && p.y.is_finite();
            let all: Vec<&LabelledPoint> = panel
                .series
                .iter()
                .flat_map(|s| s.points.iter())
                .filter(|p| usable(p))
                .collect();
            if all.is_empty() {
                area.titled(&panel.title, ("sans-serif", 18))
                    .map_err(|e| fail(e.to_string()))?;
                continue;
            }
            let span = |f: fn(&LabelledPoint) -> f64| {
                all.iter()
                    .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(f(p)), b.max(f(p))))
            };
            let (x0, x1) = span(|p| p.x);
            let (y0, y1) = span(|p| p.y);
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 18))
                .margin(12)
                .x_label_area_size(44)
                .y_label_area_size(64)
                .build_cartesian_2d(
                    (x0 / 1.6..x1 * 1.6).log_scale(),
                    (y0 / 1.4..y1 * 1.4).log_scale(),
                )
                .map_err(|e| fail(e.to_string()))?;
            chart
                .configure_mesh()
                .x_desc(panel.x_desc.as_str())
                .y_desc(panel.y_desc.as_str())
                // Fewer labels than the default 10 on x, where "9" and "10"
                // would run together; y keeps its 1…9 steps.
                .x_labels(6)
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| tick(*v))
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 14))
                .draw()
                .map_err(|e| fail(e.to_string()))?;
            for (k, series) in panel.series.iter().enumerate() {
                let pts: Vec<&LabelledPoint> = series.points.iter().filter(|p| usable(p)).collect();
                if pts.is_empty() {
                    continue;
                }
                let color = Palette99::pick(k).to_rgba();
                chart
                    .draw_series(LineSeries::new(
                        pts.iter().map(|p| (p.x, p.y)),
                        color.stroke_width(2),
                    ))
                    .map_err(|e| fail(e.to_string()))?
                    .label(series.name.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                chart
                    .draw_series(pts.iter().map(|p| {
                        EmptyElement::at((p.x, p.y))
                            + Circle::new((0, 0), 4, color.filled())
                            + Text::new(p.label.clone(), (6, -14), ("sans-serif", 12))
                    }))
                    .map_err(|e| fail(e.to_string()))?;
            }
            chart
                .configure_series_labels()
                .label_font(("sans-serif", 13))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(|e| fail(e.to_string()))?;
        }
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    crate::view::write_png_pixels(path, width, height, &buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_a_chart_with_the_shipped_font() {
        let run = |est: &str, size: f32, seconds: f64, error: f64| Run {
            estimator: est.into(),
            element_size: size,
            residual: 1e-3,
            shooting_rays: 0,
            seconds,
            rays: 1,
            shots: 1,
            error,
        };
        let runs = vec![
            run("vertex", 0.05, 0.5, 0.03),
            run("vertex", 0.05, 1.0, 0.02),
            run("shooting", 0.05, 0.4, 0.2),
            run("shooting", 0.05, 2.0, 0.05),
        ];
        let dir = std::env::temp_dir().join(format!("diffusor-chart-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.png");
        draw(&path, &runs, "test", 320, 240).unwrap();
        let img = image::open(&path).unwrap().into_rgb8();
        // Text and curves put non-white pixels on the canvas.
        let ink = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
        assert!(ink > 1000, "{ink}");
        assert!(to_csv(&runs).lines().count() == 5);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn draws_a_grid_of_labelled_panels() {
        let point = |x: f64, y: f64| LabelledPoint {
            x,
            y,
            label: format!("{x}"),
        };
        let panel = |title: &str, series: Vec<Series>| Panel {
            title: title.into(),
            x_desc: "x".into(),
            y_desc: "y".into(),
            series,
        };
        let curve = Series {
            name: "uniform".into(),
            points: vec![point(100.0, 0.1), point(400.0, 0.05), point(1600.0, 0.02)],
        };
        let empty = Series {
            name: "adaptive".into(),
            points: Vec::new(),
        };
        let panels = vec![
            panel("a", vec![curve.clone(), empty.clone()]),
            panel("b", vec![curve]),
            panel("no data", vec![empty]),
        ];
        let dir = std::env::temp_dir().join(format!("diffusor-panels-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.png");
        draw_panels(&path, &panels, 2, 640, 480).unwrap();
        let img = image::open(&path).unwrap().into_rgb8();
        assert_eq!(img.dimensions(), (640, 480));
        // Each drawn panel puts ink in its own quarter; the empty one only a caption.
        let ink = |x0: u32, y0: u32| {
            (0..240)
                .flat_map(|y| (0..320).map(move |x| (x, y)))
                .filter(|&(x, y)| img.get_pixel(x0 + x, y0 + y).0 != [255, 255, 255])
                .count()
        };
        assert!(
            ink(0, 0) > 1000 && ink(320, 0) > 1000,
            "{} {}",
            ink(0, 0),
            ink(320, 0)
        );
        assert!(ink(0, 240) < ink(0, 0));
        assert_eq!(
            [
                tick(1000.0),
                tick(0.05),
                tick(0.099999),
                tick(12.5),
                tick(0.0)
            ],
            ["1000", "0.05", "0.1", "12.5", "0"]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
