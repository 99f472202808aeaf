//! `diffusor render --camera-path`: numbered frames along a camera path from
//! one solution, each metered on its own (or with m smoothed over the frames),
//! and how much m varies from frame to frame.

use super::super::progress::Verbosity;
use super::RenderArgs;
use diffusor::camera_path::{self, CameraPath};
use diffusor::display_mapping::Mapping;
use diffusor::meter::Metering;
use diffusor::pipeline::{RenderOptions, Solved};
use diffusor::scene::{MeteringMode, Scene};
use diffusor::{Error, view};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One frame of the walkthrough report.
#[derive(Serialize)]
struct FrameRecord {
    /// 0-based frame number, as in the file name.
    frame: usize,
    png: PathBuf,
    eye: [f32; 3],
    /// Unit view direction.
    forward: [f32; 3],
    fov_y_degrees: f32,
    /// Diffusors that found a surface.
    diffusors: usize,
    /// Median diffusor irradiance, W·m⁻².
    median_irradiance: f32,
    /// Incident metering's m = π / median, this frame alone.
    m: f32,
    /// The m the frame is shown with (smoothed, or `m`).
    m_shown: f32,
    /// Mean-value metering's scale 1/(2·L̄) for this frame's pixels, the
    /// reflected-light baseline m is compared with (`None`: no lit pixel).
    mean_value_scale: Option<f32>,
}

/// The walkthrough report (`--report`).
#[derive(Serialize)]
struct WalkthroughReport {
    frames: usize,
    samples: u32,
    smooth_metering_sigma_frames: f32,
    /// Coefficient of variation σ/μ over the frames.
    cv_m: f64,
    cv_m_shown: f64,
    cv_mean_value_scale: Option<f64>,
    /// Largest ratio between consecutive frames' values (≥ 1).
    largest_step_m: f64,
    largest_step_m_shown: f64,
    largest_step_mean_value_scale: Option<f64>,
    frame: Vec<FrameRecord>,
}

/// The camera path `--camera-path` names, read and checked with the flags
/// that go with it (`None` without one).
pub fn load(args: &RenderArgs, scene: &Scene) -> Result<Option<CameraPath>, Error> {
    let sigma = args.smooth_metering;
    if !(sigma.is_finite() && sigma >= 0.0) {
        return Err(Error::invalid(
            "--smooth-metering",
            format!("{sigma} frames must be finite and ≥ 0"),
        ));
    }
    if sigma > 0.0 && scene.metering.mode != MeteringMode::Incident {
        return Err(Error::invalid(
            "--smooth-metering",
            "smooths incident metering's m; the scene asks for a reflected-light baseline",
        ));
    }
    args.camera_path
        .as_ref()
        .map(|path| CameraPath::load(path, &scene.camera))
        .transpose()
}

/// Renders every frame of `path`.
pub fn run(
    args: &RenderArgs,
    path: &CameraPath,
    scene: &Scene,
    solved: &Solved,
    options: &RenderOptions,
) -> Result<(), Error> {
    let cameras = &path.cameras;
    let sigma = args.smooth_metering;
    let quiet = args.solve.verbosity() < Verbosity::Normal;
    // First every frame's m (a hundred rays each), so that a smoothed m can
    // look ahead; then each frame is drawn and written.
    let settings = options.metering(scene);
    let meterings: Vec<Metering> = cameras
        .iter()
        .map(|c| solved.meter_through(&settings, scene, c))
        .collect::<Result<_, _>>()?;
    let m: Vec<f32> = meterings.iter().map(|x| x.scale).collect();
    let shown = camera_path::smooth_scale(&m, sigma);
    let radiance = solved.raster_radiance(scene, &settings, options);
    let digits = cameras.len().saturating_sub(1).to_string().len().max(4);
    let mut records = Vec::with_capacity(cameras.len());
    for (f, camera) in cameras.iter().enumerate() {
        let v = solved.view(
            scene,
            &settings,
            camera,
            &radiance,
            options.samples,
            options.shading(),
        )?;
        let mapping = if v.metering_mode == MeteringMode::Incident {
            Mapping::incident(&Metering {
                scale: shown[f],
                ..v.metering.clone()
            })
        } else {
            v.mapping
        };
        let mut pixels = view::display_pixels(&v.image, &mapping);
        if args.wireframe {
            view::wireframe::draw_wireframe(&mut pixels, &v.image, camera, &solved.mesh);
        }
        let png = numbered(&args.output, f, digits);
        view::write_png_pixels(&png, v.image.width, v.image.height, &pixels)?;
        if let Some(hdr) = &args.hdr {
            view::write_raw(&numbered(hdr, f, digits), &v.image)?;
        }
        let mean_value_scale = match Mapping::for_pixels(MeteringMode::Mean, &v.image.pixels, 1.0) {
            Some(Mapping::Linear { scale, .. }) => Some(scale),
            _ => None,
        };
        records.push(FrameRecord {
            frame: f,
            png,
            eye: camera.eye.to_array(),
            forward: camera.forward.to_array(),
            fov_y_degrees: camera.fov_y_degrees,
            diffusors: v.metering.diffusors.len(),
            median_irradiance: v.metering.median_irradiance,
            m: m[f],
            m_shown: shown[f],
            mean_value_scale,
        });
    }
    let means: Option<Vec<f32>> = records.iter().map(|r| r.mean_value_scale).collect();
    let report = WalkthroughReport {
        frames: records.len(),
        samples: options.samples.per_axis(),
        smooth_metering_sigma_frames: sigma,
        cv_m: camera_path::coefficient_of_variation(&m),
        cv_m_shown: camera_path::coefficient_of_variation(&shown),
        cv_mean_value_scale: means.as_deref().map(camera_path::coefficient_of_variation),
        largest_step_m: camera_path::largest_step(&m),
        largest_step_m_shown: camera_path::largest_step(&shown),
        largest_step_mean_value_scale: means.as_deref().map(camera_path::largest_step),
        frame: records,
    };
    if let Some(path) = &args.report {
        super::super::write_json(path, &report)?;
    }
    if !quiet {
        let mean = |r: Option<f64>| r.map_or("-".into(), |x| format!("{:.2} %", 100.0 * x));
        eprintln!(
            "walkthrough: {} frames; m varies by {:.2} % (σ/μ; largest step ×{:.3}), \
             mean-value metering's scale by {} (largest step ×{}); shown m by {:.2} %",
            report.frames,
            100.0 * report.cv_m,
            report.largest_step_m,
            mean(report.cv_mean_value_scale),
            report
                .largest_step_mean_value_scale
                .map_or("-".into(), |x| format!("{x:.3}")),
            100.0 * report.cv_m_shown,
        );
        eprintln!(
            "wrote {} … {}",
            report.frame[0].png.display(),
            report.frame[report.frames - 1].png.display()
        );
    }
    Ok(())
}

/// `dir/name.ext` → `dir/name-0007.ext` (at least four digits, more when the
/// path has 10 000 frames or more, so that the names sort in order).
fn numbered(path: &Path, frame: usize, digits: usize) -> PathBuf {
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    let name = match path.extension() {
        Some(ext) => format!("{stem}-{frame:0digits$}.{}", ext.to_string_lossy()),
        None => format!("{stem}-{frame:0digits$}"),
    };
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_names_sort_in_order() {
        assert_eq!(
            numbered(Path::new("out/walk.png"), 7, 4),
            Path::new("out/walk-0007.png")
        );
        assert_eq!(
            numbered(Path::new("w.exr"), 12345, 5),
            Path::new("w-12345.exr")
        );
        assert_eq!(
            numbered(Path::new("frames"), 3, 4),
            Path::new("frames-0003")
        );
    }
}
