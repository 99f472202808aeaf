//! `diffusor solve`: solve once, then export the lit mesh and/or save the
//! solution for `render --solution`.

use super::progress::Verbosity;
use super::{SolveArgs, load, print_energy, print_metering, print_solve};
use clap::{Args, ValueEnum};
use diffusor::export::{ColorMode, ExportMesh, Format};
use diffusor::{Error, solution_file};
use std::path::PathBuf;

/// What exported vertex colours carry (see `diffusor::export::ColorMode`).
#[derive(Clone, Copy, ValueEnum)]
pub enum Colors {
    /// Metered display value clip(c·m·L, 0, 1), m from the scene's camera.
    Display,
    /// Raw outgoing radiance, W·sr⁻¹·m⁻².
    Radiance,
    /// Raw irradiance, W·m⁻².
    Irradiance,
}

/// Arguments of `diffusor solve`.
#[derive(Args)]
pub struct SolveCommandArgs {
    #[command(flatten)]
    pub solve: SolveArgs,
    /// Write the lit element mesh: .glb, .gltf (+ .bin), .ply or .obj (+ .mtl).
    /// May be given more than once.
    #[arg(long, value_name = "FILE")]
    pub export: Vec<PathBuf>,
    /// What the exported vertex colours carry. glTF and PLY keep the display
    /// colour as their colour and add radiance or irradiance as extra
    /// attributes (`_RADIANCE`, `radiance_red`, ...); OBJ writes the raw values.
    #[arg(long, value_enum, default_value_t = Colors::Display)]
    pub colors: Colors,
    /// Save the solution, to render it later with `diffusor render --solution`.
    #[arg(long, value_name = "FILE")]
    pub save: Option<PathBuf>,
}

/// Runs `diffusor solve`.
pub fn run(args: SolveCommandArgs) -> Result<(), Error> {
    // Bad output names fail before the solve, not after it.
    let formats = args
        .export
        .iter()
        .map(|p| Format::from_path(p))
        .collect::<Result<Vec<_>, _>>()?;
    let mode = match args.colors {
        Colors::Display => ColorMode::Display,
        Colors::Radiance => ColorMode::Radiance,
        Colors::Irradiance => ColorMode::Irradiance,
    };
    let scene = load(&args.solve)?;
    let solved = super::solve_with_progress(&scene, &args.solve)?;
    let quiet = args.solve.verbosity() == Verbosity::Quiet;
    if !quiet {
        print_solve(
            &solved.mesh,
            &solved.solution.stats,
            solved.refinement.as_ref(),
        );
        if args.solve.verbosity() >= Verbosity::Verbose {
            print_energy(&solved.solution.stats);
        }
    }
    if let Some(path) = &args.save {
        solution_file::save(path, &solved.mesh, &solved.solution)?;
        if !quiet {
            eprintln!("wrote {}", path.display());
        }
    }
    if args.export.is_empty() {
        return Ok(());
    }
    let metering = if mode == ColorMode::Display || formats.iter().any(|f| f.needs_display()) {
        let metering = solved.meter(&scene)?;
        if !quiet {
            print_metering(&metering);
        }
        Some(metering)
    } else {
        None
    };
    let lit = ExportMesh::new(
        &scene,
        &solved.mesh,
        &solved.solution,
        mode,
        metering.as_ref(),
    )?;
    for path in &args.export {
        for written in lit.write(path)? {
            if !quiet {
                eprintln!("wrote {}", written.display());
            }
        }
    }
    Ok(())
}
