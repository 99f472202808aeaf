//! `diffusor solve`: solve once, then export the lit mesh and/or save the
//! solution for `render --solution`.

use super::progress::Verbosity;
use super::{
    CameraArgs, FalseColorArgs, SolveArgs, load_with, print_energy, print_metering, print_solve,
};
use clap::Args;
use diffusor::export::{ColorMode, ExportMesh, Format};
use diffusor::false_color::Quantity;
use diffusor::report::Report;
use diffusor::scene::{Output, Overrides};
use diffusor::{Error, solution_file};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `diffusor solve`.
#[derive(Args)]
pub struct SolveCommandArgs {
    #[command(flatten)]
    pub solve: SolveArgs,
    /// The camera that places the automatic diffusors of the display colours.
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Write the lit element mesh: .glb, .gltf (+ .bin), .ply or .obj (+ .mtl).
    /// May be given more than once.
    #[arg(long, value_name = "FILE")]
    pub export: Vec<PathBuf>,
    /// What the exported vertex colours carry. glTF and PLY keep the display
    /// colour as their colour and add radiance or irradiance as extra
    /// attributes (`_RADIANCE`, `radiance_red`, ...); OBJ writes the raw values.
    /// `false-color` colours every format's vertices by the colour map of
    /// `--false-color` (default illuminance), `--scale` and `--range`.
    #[arg(long, value_enum, default_value_t = ColorMode::Display)]
    pub colors: ColorMode,
    #[command(flatten)]
    pub false_color: FalseColorArgs,
    /// Save the solution, to render it later with `diffusor render --solution`.
    #[arg(long, value_name = "FILE")]
    pub save: Option<PathBuf>,
    /// Write a JSON report of the run (as `render --report` does; the metering
    /// fields are null unless the export metered).
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
}

/// Runs `diffusor solve`.
pub fn run(args: SolveCommandArgs) -> Result<(), Error> {
    // Bad output names fail before the solve, not after it.
    let formats = args
        .export
        .iter()
        .map(|p| Format::from_path(p))
        .collect::<Result<Vec<_>, _>>()?;
    let mode = args.colors;
    let t = Instant::now();
    // An export shows the vertices' own values; a saved solution is for
    // `render --solution`, which meshes as `render` does.
    let output = if args.export.is_empty() {
        Output::View
    } else {
        Output::Vertices
    };
    let overrides = Overrides {
        output,
        ..args.solve.overrides()
    };
    let scene = load_with(&args.solve, &args.camera.add_to(overrides))?;
    // The false-colour flags are checked before the solve; with a range given
    // the mapping does not depend on the data.
    let quantity = args
        .false_color
        .false_color
        .unwrap_or(Quantity::Illuminance);
    if mode == ColorMode::FalseColor {
        args.false_color.mapping(quantity, scene.units, 1.0)?;
    } else {
        let flag = args
            .false_color
            .names_a_mapping_flag()
            .or(args.false_color.false_color.map(|_| "--false-color"));
        if let Some(flag) = flag {
            return Err(Error::invalid(flag, "needs --colors false-color"));
        }
    }
    let load_time = t.elapsed().as_secs_f64();
    let solved = super::solve_with_progress(&scene, &args.solve)?;
    let mut times = solved.times.clone();
    times.load = load_time;
    let quiet = args.solve.verbosity() == Verbosity::Quiet;
    if !quiet {
        print_solve(
            &solved.mesh,
            &solved.solution.stats,
            solved.refinement.as_ref(),
            args.solve.verbosity() >= Verbosity::Verbose,
        );
        if args.solve.verbosity() >= Verbosity::Verbose {
            print_energy(&solved.solution.stats);
        }
        if !solved.group_solutions.is_empty() {
            let shots: Vec<String> = solved
                .mesh
                .light_groups
                .names
                .iter()
                .zip(&solved.group_solutions)
                .map(|(n, s)| format!("{n} ({} shots)", s.stats.shots))
                .collect();
            eprintln!(
                "light groups, each solved alone: {}; exports show all at 1, `--mix GROUP=W,...` on render, probe and grid mixes them",
                shots.join(", ")
            );
        }
    }
    if let Some(path) = &args.save {
        solution_file::save(path, &solved.mesh, &solved.saved_solutions())?;
        if !quiet {
            eprintln!("wrote {}", path.display());
        }
    }
    let metering = if args.export.is_empty() {
        None
    } else if mode == ColorMode::Display
        || (mode != ColorMode::FalseColor && formats.iter().any(|f| f.needs_display()))
    {
        let t = Instant::now();
        let metering = solved.meter(&scene)?;
        times.meter = t.elapsed().as_secs_f64();
        if !quiet {
            print_metering(&metering);
        }
        Some(metering)
    } else {
        None
    };
    let t = Instant::now();
    if !args.export.is_empty() {
        let lit = if mode == ColorMode::FalseColor {
            let values = quantity.per_vertex(scene.units, &solved.mesh, &solved.solution);
            // The default range spans every vertex: an export has no view.
            let max = values.iter().copied().fold(0.0, f32::max);
            let mapping = args.false_color.mapping(quantity, scene.units, max)?;
            if !quiet {
                eprintln!("false colour: {}", mapping.describe());
            }
            ExportMesh::false_color(&scene, &solved.mesh, &solved.solution, &mapping, &values)?
        } else {
            ExportMesh::new(
                &scene,
                &solved.mesh,
                &solved.solution,
                mode,
                metering.as_ref(),
            )?
        };
        for path in &args.export {
            for written in lit.write(path)? {
                if !quiet {
                    eprintln!("wrote {}", written.display());
                }
            }
        }
    }
    if let Some(path) = &args.report {
        times.write = t.elapsed().as_secs_f64();
        let report = Report::new(
            &scene,
            &solved.mesh,
            &solved.solution,
            solved.refinement.as_ref(),
            metering.as_ref(),
            times,
        );
        super::write_json(path, &report)?;
        if !quiet {
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(())
}
