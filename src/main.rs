//! The `diffusor` command line: a thin layer over the library.
//!
//! One file per subcommand under `commands/`; this file parses, dispatches and
//! prints the error chain.

mod commands;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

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
    Render(commands::render::RenderArgs),
    /// Irradiance at given points (like rtrace -I), from the solution or the
    /// Monte Carlo reference.
    ///
    /// Example: diffusor probe scenes/cornell-box.ron --points points.csv -o out.csv
    Probe(commands::probe::ProbeArgs),
    /// Sweep estimator × element size × cost level and chart error against time.
    ///
    /// Example: diffusor chart scenes/cornell-box.ron -o docs/speed-vs-accuracy.png --csv chart.csv
    Chart(commands::chart::ChartArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => commands::render::run(args),
        Command::Probe(args) => commands::probe::run(args),
        Command::Chart(args) => commands::chart::run(args),
    };
    match result {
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
