//! `diffusor render`: solve (or load a saved solution), meter, rasterize, write.

use super::progress::Verbosity;
use super::{CameraArgs, FalseColorArgs, MeterArgs, MixArgs, SolveArgs, load_with};
use clap::Args;
use diffusor::scene::{MeteringMode, Output, Overrides, ViewShading};
use diffusor::view::false_color::QuantityImage;
use diffusor::{Error, pipeline, scene::GatherSettings, view};
use std::path::PathBuf;
use std::time::Instant;

mod walkthrough;

/// Arguments of `diffusor render`.
#[derive(Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub solve: SolveArgs,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Output PNG (8-bit sRGB, metered).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write the raw linear radiance (W·sr⁻¹·m⁻²), unscaled: .hdr or .exr.
    #[arg(long)]
    pub hdr: Option<PathBuf>,
    /// Write a JSON report of the run.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Render a solution saved by `diffusor solve --save` instead of solving.
    /// The scene must mesh as it did then; its camera, image size and metering
    /// may differ.
    #[arg(long, value_name = "FILE")]
    pub solution: Option<PathBuf>,
    /// Show a final gather at every vertex with this many indirect rays (direct
    /// light exact with shadow rays) instead of the solution's own values, and
    /// measure the diffusors by the same gather (overrides metering.gather,
    /// and shading.view with Interpolated).
    #[arg(long, value_name = "SAMPLES")]
    pub gather: Option<u32>,
    /// Shade every pixel by a final gather with this many indirect rays per
    /// pixel (spread over its --samples; direct light exact with shadow rays)
    /// instead of interpolating the solution: sharp shadows from a coarse
    /// mesh, at a cost per pixel. The diffusors are measured by the same
    /// gather (overrides shading.view).
    #[arg(long, value_name = "RAYS", conflicts_with = "gather",
          value_parser = clap::value_parser!(u32).range(1..))]
    pub pixel_gather: Option<u32>,
    /// Shade every pixel with the direct light computed in it (this many
    /// shadow rays per emitter per pixel, from the mean point of its
    /// --samples on each surface they meet) and the indirect light
    /// interpolated from the solution: sharp shadows from a coarse mesh for
    /// a few rays per pixel.
    /// The diffusors are measured as without it (overrides shading.view).
    #[arg(long, value_name = "RAYS", conflicts_with_all = ["gather", "pixel_gather"],
          value_parser = clap::value_parser!(u32).range(1..))]
    pub pixel_direct: Option<u32>,
    /// Shade the view from the solution's vertices, interpolated (overrides
    /// a scene's shading.view of PixelDirect or PixelGather).
    #[arg(long, conflicts_with_all = ["pixel_gather", "pixel_direct"])]
    pub interpolated: bool,
    #[command(flatten)]
    pub meter: MeterArgs,
    #[command(flatten)]
    pub mix: MixArgs,
    /// Metering: incident (default), or a reflected-light baseline for
    /// comparison: mean, log-average, ward, fixed:M (overrides metering.mode).
    #[arg(long, value_name = "MODE")]
    pub metering: Option<MeteringMode>,
    /// Draw the element mesh's visible edges over the PNG (not over --hdr).
    #[arg(long)]
    pub wireframe: bool,
    #[command(flatten)]
    pub false_color: FalseColorArgs,
    /// With --false-color: thin dark lines where the quantity crosses the
    /// legend's interior tick values.
    #[arg(long)]
    pub isolines: bool,
    /// Antialiasing: N × N samples per pixel, box-filtered (1 = one sample at
    /// each pixel's centre, no antialiasing).
    #[arg(long, value_name = "N", default_value_t = 4,
          value_parser = clap::value_parser!(u32).range(1..=view::Samples::MAX as i64))]
    pub samples: u32,
    /// Render a walkthrough: one numbered frame per view of this camera path
    /// file (docs/scene-format.md, "Camera path files"): `-o walk.png` writes
    /// walk-0000.png, walk-0001.png, …, and `--hdr` likewise. Solved once
    /// (or loaded with --solution); metered per frame.
    #[arg(long, value_name = "FILE")]
    pub camera_path: Option<PathBuf>,
    /// With --camera-path: smooth incident metering's m over the frames, a
    /// centred Gaussian of this standard deviation in frames on ln m (0: each
    /// frame metered on its own).
    #[arg(
        long,
        value_name = "FRAMES",
        default_value_t = 0.0,
        requires = "camera_path"
    )]
    pub smooth_metering: f32,
}

/// Runs `diffusor render`.
pub fn run(args: RenderArgs) -> Result<(), Error> {
    let t = Instant::now();
    // Every shading flag replaces the scene's shading.view: --gather shades
    // the vertices, which the raster then interpolates.
    let view_shading = match (args.pixel_direct, args.pixel_gather) {
        (Some(rays), _) => Some(ViewShading::PixelDirect(rays)),
        (None, Some(rays)) => Some(ViewShading::PixelGather(rays)),
        (None, None) => {
            (args.interpolated || args.gather.is_some()).then_some(ViewShading::Interpolated)
        }
    };
    // False colour shows the vertices' own values, whatever the view.
    let output = if args.false_color.false_color.is_some() {
        Output::Vertices
    } else {
        Output::View
    };
    let overrides = Overrides {
        metering: args.metering,
        gather: args.gather.map(GatherSettings::with_indirect),
        view_shading,
        output,
        ..args
            .meter
            .add_to(args.camera.add_to(args.solve.overrides()))
    };
    let scene = load_with(&args.solve, &overrides)?;
    // A bad false-colour flag is refused before anything is solved; with a
    // range given the mapping does not depend on the data.
    match args.false_color.false_color {
        Some(quantity) => {
            if args.camera_path.is_some() {
                return Err(Error::invalid(
                    "--false-color",
                    "false colour renders one view; it does not take --camera-path",
                ));
            }
            if let Some(flag) = [
                (args.gather.is_some(), "--gather"),
                (args.pixel_gather.is_some(), "--pixel-gather"),
                (args.pixel_direct.is_some(), "--pixel-direct"),
            ]
            .iter()
            .find_map(|&(given, flag)| given.then_some(flag))
            {
                return Err(Error::invalid(
                    "--false-color",
                    format!(
                        "false colour shows the solution's own values; it does not take {flag}"
                    ),
                ));
            }
            args.false_color.mapping(quantity, scene.units, 1.0)?;
        }
        None => {
            let flag = args
                .false_color
                .names_a_mapping_flag()
                .or(args.isolines.then_some("--isolines"));
            if let Some(flag) = flag {
                return Err(Error::invalid(flag, "needs --false-color QUANTITY"));
            }
        }
    }
    // A bad camera path or mix is refused before anything is solved.
    let camera_path = walkthrough::load(&args, &scene)?;
    let mix = args.mix.checked(&scene)?;
    let load_time = t.elapsed().as_secs_f64();
    let solved = match &args.solution {
        Some(path) => {
            let prepared = pipeline::prepare(&scene)?;
            prepared.load_solution(path)?
        }
        None => super::solve_with_progress(&scene, &args.solve)?,
    };
    // Printed and reported with the run's notes.
    let (solved, mix_line) = super::mixed(solved, mix.as_ref())?;
    // --gather is metering.gather (set in the overrides above): the view and
    // the diffusors gather alike. False colour shows the solution's own values, whatever the scene's
    // shading.view (a flag asking otherwise was refused above).
    let shading = match args.false_color.false_color {
        None => pipeline::RenderOptions::for_scene(&scene),
        Some(_) => pipeline::RenderOptions::default(),
    };
    let options = pipeline::RenderOptions {
        samples: view::Samples::new(args.samples)?,
        ..shading
    };
    if let Some(path) = &camera_path {
        if let Some(line) = &mix_line
            && args.solve.verbosity() >= Verbosity::Normal
        {
            eprintln!("{line}");
        }
        return walkthrough::run(&args, path, &scene, &solved, &options);
    }
    let mut rendered = solved.render_with(&scene, &options)?;
    rendered.times.load = load_time;

    let t = Instant::now();
    let mut notes = Vec::new();
    if let Some(per_pixel) = options.pixel_gather {
        notes.push(format!(
            "view: a final gather at every pixel sample ({} indirect and {} shadow rays per emitter per pixel, over {} × {} samples)",
            per_pixel.indirect_samples,
            per_pixel.direct_samples,
            args.samples,
            args.samples
        ));
    }
    if let Some(rays) = options.pixel_direct {
        notes.push(format!(
            "view: direct light in every pixel ({rays} shadow rays per emitter per pixel, from its {} × {} samples' mean point on each surface), indirect light interpolated from the solution",
            args.samples, args.samples
        ));
    }
    let (pixels, width) = match args.false_color.false_color {
        None => {
            let mut pixels = view::display_pixels(&rendered.image, &rendered.mapping);
            if args.wireframe {
                // The raster used the scene's camera; the overlay must project the same.
                view::wireframe::draw_wireframe(
                    &mut pixels,
                    &rendered.image,
                    &scene.camera,
                    &rendered.mesh,
                );
            }
            (pixels, rendered.image.width)
        }
        Some(quantity) => {
            let values = quantity.per_vertex(scene.units, &rendered.mesh, &rendered.solution);
            let image = QuantityImage::new(&scene.camera, &rendered.mesh, &values, options.samples);
            let mapping = args
                .false_color
                .mapping(quantity, scene.units, image.max())?;
            let mut pixels = image.pixels(&mapping, args.isolines);
            if args.wireframe {
                image.draw_wireframe(&mut pixels, &scene.camera, &rendered.mesh);
            }
            let height = rendered.image.height;
            if height < view::false_color::LABELLED_LEGEND_MIN_HEIGHT {
                notes.push(format!(
                    "the legend has no labels below {} px of height",
                    view::false_color::LABELLED_LEGEND_MIN_HEIGHT
                ));
            }
            notes.push(format!("false colour: {}", mapping.describe()));
            view::false_color::with_legend(&pixels, rendered.image.width, height, &mapping)?
        }
    };
    view::write_png_pixels(&args.output, width, rendered.image.height, &pixels)?;
    if let Some(hdr) = &args.hdr {
        view::write_raw(hdr, &rendered.image)?;
    }
    rendered.times.write = t.elapsed().as_secs_f64();
    let mut report = rendered.report(&scene);
    report.notes.extend(mix_line);
    report.notes.extend(notes);
    if let Some(path) = &args.report {
        super::write_json(path, &report)?;
    }
    if args.solve.verbosity() >= Verbosity::Normal {
        if let Some(path) = &args.solution {
            eprintln!("solution from {} (not re-solved)", path.display());
        }
        super::print_solve(
            &rendered.mesh,
            &rendered.solution.stats,
            rendered.refinement.as_ref(),
            args.solve.verbosity() >= Verbosity::Verbose,
        );
        super::print_metering(&rendered.metering);
        let s = &report.seconds;
        eprintln!(
            "seconds: load {:.3}, mesh {:.3}, bvh {:.3}, solve {:.3}, meter {:.3}, raster {:.3}, write {:.3}",
            s.load, s.mesh, s.bvh, s.solve, s.meter, s.raster, s.write
        );
        if args.solve.verbosity() >= Verbosity::Verbose {
            super::print_energy(&report.solve.stats);
        }
        for note in &report.notes {
            eprintln!("note: {note}");
        }
        eprintln!("wrote {}", args.output.display());
    }
    Ok(())
}
