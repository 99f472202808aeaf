//! Arguments and loading shared by the subcommands.

pub mod chart;
pub mod probe;
pub mod render;

use clap::Args;
use diffusor::{Error, scene::Scene, scene::desc::EstimatorKind};
use std::path::PathBuf;

/// Settings shared by every command that solves; they override the scene file.
#[derive(Args)]
pub struct SolveArgs {
    /// Scene file (.ron) or a bare .obj.
    pub scene: PathBuf,
    /// Seed of the sample jitter (overrides solver.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Target element edge length, metres (overrides mesh.element_size).
    #[arg(long)]
    pub element_size: Option<f32>,
    /// Stop when unshot power / emitted power is below this (overrides solver.residual).
    #[arg(long)]
    pub residual: Option<f64>,
    /// Shot limit (overrides solver.max_shots).
    #[arg(long)]
    pub max_shots: Option<usize>,
    /// Form-factor estimator: vertex (source-to-vertex) or shooting (Monte
    /// Carlo; overrides solver.estimator).
    #[arg(long, value_parser = ["vertex", "shooting"])]
    pub estimator: Option<String>,
    /// Rays per shot of the shooting estimator (overrides solver.shooting_rays).
    #[arg(long)]
    pub shooting_rays: Option<usize>,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Reads the scene and applies the command-line overrides.
pub fn load(args: &SolveArgs) -> Result<Scene, Error> {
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
    if let Some(e) = &args.estimator {
        scene.solver.estimator = match e.as_str() {
            "shooting" => EstimatorKind::Shooting,
            _ => EstimatorKind::Vertex,
        };
    }
    if let Some(n) = args.shooting_rays {
        if n == 0 || n > 1 << 26 {
            return Err(Error::invalid(
                "--shooting-rays",
                format!("{n} must be between 1 and 67108864"),
            ));
        }
        scene.solver.shooting_rays = n;
    }
    Ok(scene)
}
