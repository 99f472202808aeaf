//! `diffusor render`: solve, meter, rasterize, write.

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
    let mut rendered = pipeline::render(&scene, |_| true)?;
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
    if !args.solve.quiet {
        super::print_solve(&rendered.mesh, &rendered.solution.stats);
        super::print_metering(&rendered.metering);
        let s = &report.seconds;
        eprintln!(
            "seconds: load {:.3}, mesh {:.3}, bvh {:.3}, solve {:.3}, meter {:.3}, raster {:.3}, write {:.3}",
            s.load, s.mesh, s.bvh, s.solve, s.meter, s.raster, s.write
        );
        eprintln!("wrote {}", args.output.display());
    }
    Ok(())
}
