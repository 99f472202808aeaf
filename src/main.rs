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
    /// Solve a scene; export the lit mesh and/or save the solution.
    ///
    /// Example: diffusor solve scenes/cornell-box.ron --export lit.glb --save cornell.solution
    Solve(commands::solve::SolveCommandArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => commands::render::run(args),
        Command::Solve(args) => commands::solve::run(args),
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
