//! `diffusor probe`: irradiance at given points, from the solution or the
//! Monte Carlo reference.

use super::{SolveArgs, load};
use clap::Args;
use diffusor::final_gather::{FinalGather, GatherSettings};
use diffusor::mesh::Mesh;
use diffusor::probe::{self, Status};
use diffusor::ray_caster::RayCaster;
use diffusor::reference::Reference;
use diffusor::refine;
use diffusor::report::SolveRecord;
use diffusor::scene::desc::MeshingMode;
use diffusor::solve::ProgressiveSolver;
use diffusor::{Error, error_metrics, output_file};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `diffusor probe`.
#[derive(Args)]
pub struct ProbeArgs {
    #[command(flatten)]
    pub solve: SolveArgs,
    /// Points CSV: x,y,z,nx,ny,nz per line (metres; optional header).
    #[arg(long)]
    pub points: PathBuf,
    /// Output CSV: the points plus E_r,E_g,E_b (W/m²), status, distance_m.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Write a JSON report of the run.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Use the Monte Carlo reference gather with this many paths per point
    /// instead of solving; adds standard-error columns se_r,se_g,se_b.
    #[arg(long, value_name = "SAMPLES", conflicts_with = "gather")]
    pub reference: Option<u32>,
    /// Read each point by a final gather from the solution with this many
    /// indirect rays (direct light exact with shadow rays), with standard errors.
    #[arg(long, value_name = "SAMPLES")]
    pub gather: Option<u32>,
    /// Largest distance from a point to its surface, metres (default: 1e-3 of
    /// the scene's diagonal).
    #[arg(long)]
    pub tolerance: Option<f32>,
    /// Also print the relative RMS error against this reference CSV (same
    /// points, columns x,y,z,E_r,E_g,E_b, e.g. a `--reference` run's output).
    #[arg(long)]
    pub compare: Option<PathBuf>,
}

#[derive(Serialize)]
struct ProbeReport {
    version: &'static str,
    scene: String,
    points_file: String,
    points: usize,
    ok: usize,
    off_surface: usize,
    normal_mismatch: usize,
    free_space: usize,
    tolerance_m: f32,
    /// "solution (vertex)", "solution (shooting)" or "reference".
    source: String,
    reference_samples: Option<u32>,
    patches: usize,
    elements: usize,
    vertices: usize,
    element_size: f32,
    solve: Option<SolveRecord>,
    ambient: Option<[f32; 3]>,
    /// Rays cast by the reference gather or the final gather (0 when reading the solution).
    reference_rays: u64,
    relative_rms_vs_compare: Option<f64>,
    seconds: Seconds,
    warnings: Vec<String>,
}

#[derive(Serialize, Default)]
struct Seconds {
    load: f64,
    mesh: f64,
    bvh: f64,
    solve: f64,
    probe: f64,
    write: f64,
}

/// Runs `diffusor probe`.
pub fn run(args: ProbeArgs) -> Result<(), Error> {
    let mut secs = Seconds::default();
    let t = Instant::now();
    let scene = load(&args.solve)?;
    let points = probe::read_points(&args.points)?;
    secs.load = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let mut mesh = Mesh::build(&scene, scene.element_size)?;
    secs.mesh = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let caster = RayCaster::new(&mesh);
    secs.bvh = t.elapsed().as_secs_f64();
    let tolerance = match args.tolerance {
        Some(t) if t.is_finite() && t > 0.0 => t,
        Some(t) => {
            return Err(Error::invalid(
                "--tolerance",
                format!("{t} must be a positive length in metres"),
            ));
        }
        None => probe::DEFAULT_TOLERANCE * mesh.scene_diagonal,
    };

    let (results, stats, ambient, source, rays) = match args.reference {
        Some(samples) => {
            if samples < 2 {
                return Err(Error::invalid("--reference", "needs at least 2 samples"));
            }
            let t = Instant::now();
            let reference = Reference::new(&mesh, &caster, scene.solver.seed);
            caster.take_ray_count();
            let r = probe::probe_reference(&reference, &points, tolerance, samples);
            secs.probe = t.elapsed().as_secs_f64();
            (
                r,
                None,
                None,
                "reference".to_string(),
                caster.take_ray_count(),
            )
        }
        None => {
            let t = Instant::now();
            let (solution, refinement) = match scene.meshing.mode {
                MeshingMode::Uniform => (
                    ProgressiveSolver::new(&mesh, &caster, &scene.solver)?.run(|_| true),
                    None,
                ),
                MeshingMode::Adaptive => {
                    let refined = refine::solve(
                        mesh.clone(),
                        &caster,
                        &scene.solver,
                        &scene.meshing,
                        |_| true,
                    )?;
                    mesh = refined.mesh;
                    (refined.solution, Some(refined.stats))
                }
            };
            secs.solve = t.elapsed().as_secs_f64();
            let t = Instant::now();
            caster.take_ray_count();
            let (r, name) = match args.gather {
                Some(n) => {
                    let settings = GatherSettings::with_indirect(n);
                    let gather =
                        FinalGather::new(&mesh, &caster, &solution, settings, scene.solver.seed);
                    (
                        probe::probe_gather(&gather, &mesh, &points, tolerance),
                        format!("final gather ({n} rays) from the solution"),
                    )
                }
                None => (
                    probe::probe_solution(&mesh, &solution, &points, tolerance),
                    format!("solution ({:?})", scene.solver.estimator).to_lowercase(),
                ),
            };
            secs.probe = t.elapsed().as_secs_f64();
            (
                r,
                Some(SolveRecord {
                    stats: solution.stats.clone(),
                    refinement,
                }),
                Some(solution.ambient.to_array()),
                name,
                caster.take_ray_count(),
            )
        }
    };

    let compare = match &args.compare {
        Some(path) => {
            let reference = error_metrics::read_reference_csv(path)?;
            let positions: Vec<_> = results.iter().map(|r| r.point.position).collect();
            let values: Vec<_> = results.iter().map(|r| r.irradiance).collect();
            let (e, n) = error_metrics::relative_rms_against_csv(
                &positions,
                &values,
                &reference,
                1e-4 * mesh.scene_diagonal,
            )
            .map_err(|e| Error::invalid(path.display().to_string(), e.to_string()))?;
            Some((e, n))
        }
        None => None,
    };

    let t = Instant::now();
    output_file::write_atomically(&args.output, probe::to_csv(&results).as_bytes())?;
    secs.write = t.elapsed().as_secs_f64();
    let count = |s: Status| results.iter().filter(|r| r.located.status == s).count();
    let report = ProbeReport {
        version: env!("CARGO_PKG_VERSION"),
        scene: scene.source.display().to_string(),
        points_file: args.points.display().to_string(),
        points: results.len(),
        ok: count(Status::Ok),
        off_surface: count(Status::OffSurface),
        normal_mismatch: count(Status::NormalMismatch),
        free_space: count(Status::FreeSpace),
        tolerance_m: tolerance,
        source,
        reference_samples: args.reference,
        patches: mesh.patches.len(),
        elements: mesh.elements.len(),
        vertices: mesh.vertices.len(),
        element_size: mesh.element_size,
        solve: stats,
        ambient,
        reference_rays: rays,
        relative_rms_vs_compare: compare.and_then(|c| c.0),
        seconds: secs,
        warnings: mesh.warnings.clone(),
    };
    if let Some(path) = &args.report {
        super::write_json(path, &report)?;
    }
    if !args.solve.quiet {
        for w in &report.warnings {
            eprintln!("warning: {w}");
        }
        if let Some(SolveRecord { stats: s, .. }) = &report.solve {
            eprintln!(
                "{} shots, {} rays, unshot {:.4} % ({:?})",
                s.shots,
                s.rays,
                100.0 * s.unshot_fraction,
                s.stop_reason
            );
        }
        eprintln!(
            "{} points from {}: {} ok, {} off-surface, {} normal-mismatch, {} free-space",
            report.points,
            report.source,
            report.ok,
            report.off_surface,
            report.normal_mismatch,
            report.free_space
        );
        if let Some((e, n)) = compare {
            match e {
                Some(e) => eprintln!("relative RMS vs reference over {n} points: {e:.5}"),
                None => eprintln!("relative RMS vs reference: undefined ({n} points)"),
            }
        }
        eprintln!("wrote {}", args.output.display());
    }
    Ok(())
}
