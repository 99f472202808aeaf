//! The `diffusor` command line: a thin layer over the library.
//!
//! One file per subcommand under `commands/`; this file parses, dispatches and
//! prints the error chain.

mod commands;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// The exit codes, shown by every `--help` and documented in README.md.
const EXIT_CODES: &str = "\
Exit codes:
  0    success
  1    bad input (scene, OBJ/MTL, a setting) or an output that could not be written
  2    usage error (unknown flag, missing argument)
  130  interrupted by Ctrl-C: after the first, the anytime result was written;
       after a second, nothing was";

/// Progressive radiosity with incident light metering.
#[derive(Parser)]
#[command(version, about, long_about = None, after_help = EXIT_CODES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve a scene and write the metered image.
    #[command(after_help = concat!(
        "Examples:\n",
        "  diffusor render scenes/cornell-box.ron -o cornell.png\n",
        "  diffusor render scenes/cornell-box.ron -o cornell.png --hdr cornell.exr --report report.json\n",
        "  diffusor render model.obj -o quick.png --element-size 0.1 --residual 0.01 -q\n",
        "  diffusor render scenes/cornell-box.ron -o mesh.png --wireframe\n",
        "  diffusor render scenes/cornell-box.ron -o wide.png --width 1024 --height 512 --eye 0.28,0.27,-0.6 --fov 50\n",
        "\n",
        "Flags override the scene file's settings of the same name \
         (--element-size is mesh.element_size, --residual solver.residual, --width camera.width, ...) \
         and are checked as the file's values are.\n",
        "Ctrl-C once stops shooting and writes the current result; twice quits without writing.\n\n",
        "Exit codes: 0 success, 1 bad input, 2 usage, 130 interrupted."
    ))]
    Render(commands::render::RenderArgs),
    /// Solve a scene; export the lit mesh and/or save the solution.
    #[command(after_help = concat!(
        "Examples:\n",
        "  diffusor solve scenes/cornell-box.ron --export lit.glb --save cornell.solution\n",
        "  diffusor solve scenes/cornell-box.ron --export lit.ply --export lit.obj --colors irradiance\n",
        "  diffusor solve scenes/cornell-box.ron --save cornell.solution --report report.json\n\n",
        "Exit codes: 0 success, 1 bad input, 2 usage, 130 interrupted."
    ))]
    Solve(commands::solve::SolveCommandArgs),
    /// Describe a scene without solving it: objects, patches, elements,
    /// emitters, emitted power, bounding box, warnings.
    #[command(after_help = concat!(
        "Examples:\n",
        "  diffusor info scenes/cornell-box.ron\n",
        "  diffusor info model.obj --element-size 0.05 --verbose\n",
        "  diffusor info scenes/cornell-box.ron --meshing adaptive --mesh-tolerance 0.1\n\n",
        "Exit codes: 0 success, 1 bad input, 2 usage."
    ))]
    Info(commands::info::InfoArgs),
    /// Irradiance at given points (like rtrace -I), from the solution or the
    /// Monte Carlo reference.
    ///
    /// Example: diffusor probe scenes/cornell-box.ron --points points.csv -o out.csv
    Probe(commands::probe::ProbeArgs),
    /// Illuminance on the scene's calculation grids (`grids`): per point to a
    /// CSV, and Ē, Emin, Emax, U0 = Emin/Ē, Emin/Emax per grid.
    #[command(after_help = concat!(
        "Examples:\n",
        "  diffusor grid scenes/office-grid.ron -o grids.csv\n",
        "  diffusor grid scenes/office-grid.ron -o grids.csv --gather 1024 --report grids.json\n\n",
        "Exit codes: 0 success, 1 bad input, 2 usage, 130 interrupted."
    ))]
    Grid(commands::grid::GridArgs),
    /// Sweep estimator × element size × cost level and chart error against time.
    ///
    /// Example: diffusor chart scenes/cornell-box.ron -o docs/speed-vs-accuracy.png --csv chart.csv
    Chart(commands::chart::ChartArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => commands::render::run(args),
        Command::Solve(args) => commands::solve::run(args),
        Command::Info(args) => commands::info::run(args),
        Command::Probe(args) => commands::probe::run(args),
        Command::Grid(args) => commands::grid::run(args),
        Command::Chart(args) => commands::chart::run(args),
    };
    match result {
        Ok(()) if commands::interrupt::requested() => {
            ExitCode::from(commands::interrupt::EXIT_CODE)
        }
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line saying what and where, then the causes not already in it.
            let mut shown = e.to_string();
            eprintln!("error: {shown}");
            let mut source = std::error::Error::source(&e);
            while let Some(s) = source {
                let text = s.to_string();
                if !shown.contains(&text) {
                    eprintln!("  caused by: {text}");
                }
                shown = text;
                source = s.source();
            }
            ExitCode::from(1)
        }
    }
}
