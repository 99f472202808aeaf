//! Arguments and loading shared by the subcommands.

pub mod chart;
pub mod info;
pub mod interrupt;
pub mod probe;
pub mod progress;
pub mod render;
pub mod solve;

use clap::Args;
use diffusor::{
    Error,
    mesh::Mesh,
    meter::Metering,
    refine::RefinementStats,
    scene::Scene,
    scene::desc::{EstimatorKind, MeshingMode},
    solve::SolveStats,
};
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
    /// Target element edge length, metres: the uniform size, or the adaptive
    /// starting size (overrides mesh.element_size).
    #[arg(long, value_name = "METRES")]
    pub element_size: Option<f32>,
    /// Uniform elements, or elements refined where the light changes (overrides
    /// mesh.meshing).
    #[arg(long, value_parser = ["uniform", "adaptive"])]
    pub meshing: Option<String>,
    /// Adaptive split tolerance: largest interpolation error of reflected light
    /// allowed in an element, as a fraction of the scene's mean irradiance
    /// (overrides mesh.tolerance).
    #[arg(long, value_name = "FRACTION")]
    pub mesh_tolerance: Option<f32>,
    /// Adaptive: smallest element edge, metres (overrides mesh.min_element_size).
    #[arg(long, value_name = "METRES")]
    pub min_element_size: Option<f32>,
    /// Adaptive: element count refinement stays under (overrides mesh.max_elements).
    #[arg(long)]
    pub max_elements: Option<usize>,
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
    /// Print more: a line per decade of unshot power, the energy bookkeeping.
    #[arg(short, long, conflicts_with = "quiet")]
    pub verbose: bool,
}

impl SolveArgs {
    /// How much to print, from -q and -v.
    pub fn verbosity(&self) -> progress::Verbosity {
        match (self.quiet, self.verbose) {
            (true, _) => progress::Verbosity::Quiet,
            (false, true) => progress::Verbosity::Verbose,
            (false, false) => progress::Verbosity::Normal,
        }
    }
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
        check_element_size(size)?;
        scene.element_size = size;
    }
    if let Some(m) = &args.meshing {
        scene.meshing.mode = match m.as_str() {
            "adaptive" => MeshingMode::Adaptive,
            _ => MeshingMode::Uniform,
        };
    }
    if let Some(t) = args.mesh_tolerance {
        if !(t.is_finite() && t > 0.0) {
            return Err(Error::invalid(
                "--mesh-tolerance",
                format!("{t} must be a positive fraction"),
            ));
        }
        scene.meshing.tolerance = t;
    }
    if let Some(size) = args.min_element_size {
        if !(size.is_finite() && size > 0.0) {
            return Err(Error::invalid(
                "--min-element-size",
                format!("{size} must be a positive length in metres"),
            ));
        }
        scene.meshing.min_element_size = size;
    }
    if let Some(n) = args.max_elements {
        if n == 0 {
            return Err(Error::invalid("--max-elements", "0 must be at least 1"));
        }
        scene.meshing.max_elements = Some(n);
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

/// Prints the mesh's warnings and what the solve did (`render` and `solve` alike).
pub fn print_solve(mesh: &Mesh, stats: &SolveStats, refinement: Option<&RefinementStats>) {
    for w in &mesh.warnings {
        eprintln!("warning: {w}");
    }
    eprintln!(
        "{} patches, {} elements, {} vertices; {} shots, {} rays, unshot {:.4} % ({:?})",
        mesh.patches.len(),
        mesh.elements.len(),
        mesh.vertices.len(),
        stats.shots,
        stats.rays,
        100.0 * stats.unshot_fraction,
        stats.stop_reason
    );
    if let Some(r) = refinement {
        eprintln!(
            "adaptive meshing: {} → {} elements in {} rounds, tolerance {}; {} nodes probed, {} leaves marked for a shadow boundary alone, {} held as sampling noise, {} new vertices ({:.2} s); stopped: {:?}",
            r.initial_elements,
            r.elements,
            r.rounds,
            r.tolerance,
            r.probes,
            r.shadow_marked,
            r.noise_held,
            r.regathered_vertices,
            r.regather_seconds,
            r.stop
        );
    }
}

/// Prints the metering result.
pub fn print_metering(metering: &Metering) {
    eprintln!(
        "metering: {} diffusors, median irradiance {:.4} W/m², m = {:.5}",
        metering.diffusors.len(),
        metering.median_irradiance,
        metering.scale
    );
}

/// Prints the energy bookkeeping and the solve rate (`-v`).
pub fn print_energy(e: &SolveStats) {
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

/// Writes a JSON report atomically.
pub fn write_json(path: &std::path::Path, value: &impl serde::Serialize) -> Result<(), Error> {
    let json = serde_json::to_vec_pretty(value).map_err(|e| Error::Encode {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    diffusor::output_file::write_atomically(path, &json)
}

/// Solves with the progress bar and Ctrl-C handling the verbosity asks for.
pub fn solve_with_progress(
    scene: &Scene,
    args: &SolveArgs,
) -> Result<diffusor::pipeline::Solved, Error> {
    let mut progress = progress::SolveProgress::new(
        args.verbosity(),
        scene.solver.residual,
        scene.solver.max_shots,
    );
    diffusor::pipeline::solve(scene, |p| progress.observe(p))
}

/// Checks an `--element-size` value.
pub fn check_element_size(size: f32) -> Result<(), Error> {
    if size.is_finite() && size > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            "--element-size",
            format!("{size} must be a positive length in metres"),
        ))
    }
}
