//! `diffusor render`: solve, meter, rasterize, write.

use super::progress::{SolveProgress, Verbosity};
use super::{SolveArgs, load};
use clap::Args;
use diffusor::{Error, output_file, pipeline, view};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `diffusor render`.
#[derive(Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub solve: SolveArgs,
    /// Output PNG (8-bit sRGB, metered).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write the raw linear radiance (W·sr⁻¹·m⁻²), unscaled: .hdr or .exr.
    #[arg(long)]
    pub hdr: Option<PathBuf>,
    /// Write a JSON report of the run.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// Runs `diffusor render`.
pub fn run(args: RenderArgs) -> Result<(), Error> {
    let t = Instant::now();
    let scene = load(&args.solve)?;
    let load_time = t.elapsed().as_secs_f64();
    let mut progress = SolveProgress::new(
        args.solve.verbosity(),
        scene.solver.residual,
        scene.solver.max_shots,
    );
    let mut rendered = pipeline::render(&scene, |p| progress.observe(p))?;
    drop(progress);
    rendered.times.load = load_time;

    let t = Instant::now();
    view::write_png(&args.output, &rendered.image, &rendered.metering)?;
    if let Some(hdr) = &args.hdr {
        view::write_raw(hdr, &rendered.image)?;
    }
    rendered.times.write = t.elapsed().as_secs_f64();
    let report = rendered.report(&scene);
    if let Some(path) = &args.report {
        let json = serde_json::to_vec_pretty(&report).map_err(|e| Error::Encode {
            path: path.clone(),
            message: e.to_string(),
        })?;
        output_file::write_atomically(path, &json)?;
    }
    if args.solve.verbosity() >= Verbosity::Normal {
        for w in &report.warnings {
            eprintln!("warning: {w}");
        }
        eprintln!(
            "{} patches, {} elements, {} vertices; {} shots, {} rays, unshot {:.4} % ({:?})",
            report.patches,
            report.elements,
            report.vertices,
            report.shots,
            report.rays,
            100.0 * report.unshot_fraction,
            report.solve.stop_reason
        );
        eprintln!(
            "metering: {} diffusors, median irradiance {:.4} W/m², m = {:.5}",
            report.diffusor_count, report.median_irradiance, report.m
        );
        let s = &report.seconds;
        eprintln!(
            "seconds: load {:.3}, mesh {:.3}, bvh {:.3}, solve {:.3}, meter {:.3}, raster {:.3}, write {:.3}",
            s.load, s.mesh, s.bvh, s.solve, s.meter, s.raster, s.write
        );
        if args.solve.verbosity() >= Verbosity::Verbose {
            let e = &report.solve;
            let w = |p: [f64; 3]| format!("{:.4} {:.4} {:.4}", p[0], p[1], p[2]);
            eprintln!(
                "energy (W, r g b): emitted {}, absorbed {}, unshot {}, lost {}",
                w(e.emitted_power),
                w(e.absorbed_power),
                w(e.unshot_power),
                w(e.lost_power)
            );
            if e.seconds > 0.0 {
                eprintln!(
                    "solve rate: {:.1} shots/s, {:.3e} rays/s",
                    e.shots as f64 / e.seconds,
                    e.rays as f64 / e.seconds
                );
            }
        }
        for note in &report.notes {
            eprintln!("note: {note}");
        }
        eprintln!("wrote {}", args.output.display());
    }
    Ok(())
}
