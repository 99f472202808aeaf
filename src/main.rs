//! The `diffusor` command line: a thin layer over the library.

use clap::{Args, Parser, Subcommand};
use diffusor::{Error, output_file, pipeline, scene::Scene, view};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Progressive radiosity with incident light metering.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve a scene and write the metered image.
    ///
    /// Example: diffusor render scenes/cornell-box.ron -o cornell.png --report report.json
    Render(RenderArgs),
}

/// Settings shared by every command that solves; they override the scene file.
#[derive(Args)]
struct SolveArgs {
    /// Scene file (.ron) or a bare .obj.
    scene: PathBuf,
    /// Seed of the sample jitter (overrides solver.seed).
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Target element edge length, metres (overrides mesh.element_size).
    #[arg(long)]
    element_size: Option<f32>,
    /// Stop when unshot power / emitted power is below this (overrides solver.residual).
    #[arg(long)]
    residual: Option<f64>,
    /// Shot limit (overrides solver.max_shots).
    #[arg(long)]
    max_shots: Option<usize>,
    /// Print nothing but errors.
    #[arg(short, long)]
    quiet: bool,
}

#[derive(Args)]
struct RenderArgs {
    #[command(flatten)]
    solve: SolveArgs,
    /// Output PNG (8-bit sRGB, metered).
    #[arg(short, long)]
    output: PathBuf,
    /// Also write the raw linear radiance (W·sr⁻¹·m⁻²), unscaled: .hdr or .exr.
    #[arg(long)]
    hdr: Option<PathBuf>,
    /// Write a JSON report of the run.
    #[arg(long)]
    report: Option<PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            let mut source = std::error::Error::source(&e);
            while let Some(s) = source {
                eprintln!("  caused by: {s}");
                source = s.source();
            }
            ExitCode::from(1)
        }
    }
}

fn load(args: &SolveArgs) -> Result<Scene, Error> {
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .map_err(|e| Error::invalid("--threads", e.to_string()))?;
    }
    let mut scene = Scene::load(&args.scene)?;
    if let Some(seed) = args.seed {
        scene.solver.seed = seed;
    }
    if let Some(size) = args.element_size {
        if !(size.is_finite() && size > 0.0) {
            return Err(Error::invalid(
                "--element-size",
                format!("{size} must be a positive length in metres"),
            ));
        }
        scene.element_size = size;
    }
    if let Some(r) = args.residual {
        if !(r > 0.0 && r < 1.0) {
            return Err(Error::invalid(
                "--residual",
                format!("{r} must be in (0, 1)"),
            ));
        }
        scene.solver.residual = r;
    }
    if let Some(n) = args.max_shots {
        scene.solver.max_shots = n;
    }
    Ok(scene)
}

fn run(cli: Cli) -> Result<(), Error> {
    match cli.command {
        Command::Render(args) => {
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
                eprintln!("wrote {}", args.output.display());
            }
            Ok(())
        }
    }
}
