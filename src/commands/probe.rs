//! `diffusor probe`: irradiance at given points, from the solution or the
//! Monte Carlo reference.

use super::{MixArgs, SolveArgs, load_with};
use clap::Args;
use diffusor::final_gather::FinalGather;
use diffusor::probe::{self, Status};
use diffusor::reference::Reference;
use diffusor::report::SolveRecord;
use diffusor::scene::{GatherSettings, Output, Overrides, PointShading};
use diffusor::{Error, error_metrics, output_file, pipeline};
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
    /// Output CSV: the points plus E_r,E_g,E_b (W/m²; with units: Photometric
    /// E_r_lx,E_g_lx,E_b_lx, each channel ×683, and E_lux), status, distance_m.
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
    /// indirect rays (direct light exact with shadow rays), with standard
    /// errors (overrides shading.points).
    #[arg(long, value_name = "SAMPLES")]
    pub gather: Option<u32>,
    /// Read each point from the solution's vertices, interpolated (overrides
    /// a scene's shading.points of Gather).
    #[arg(long, conflicts_with_all = ["gather", "reference"])]
    pub interpolated: bool,
    /// Largest distance from a point to its surface, metres (default: 1e-3 of
    /// the scene's diagonal).
    #[arg(long)]
    pub tolerance: Option<f32>,
    #[command(flatten)]
    pub mix: MixArgs,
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
    /// The scene's units: the CSV's E columns are W/m² (Radiometric) or
    /// ×683 with E_lux (Photometric); `ambient` is always W/m².
    units: diffusor::scene::Units,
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
    /// The light scene read (`--mix`), or `null`: every group on.
    light_scene: Option<String>,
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

/// What a probe run read at the points, and how.
struct Probed {
    results: Vec<probe::ProbeResult>,
    /// The solve's statistics and ambient term (`None` for the reference).
    solve: Option<(SolveRecord, [f32; 3])>,
    /// Where the values came from, for the report.
    source: String,
    /// Rays cast reading the points.
    rays: u64,
}

/// Runs `diffusor probe`: the scene is meshed (and solved, unless the
/// reference is asked for) by the pipeline, like every other subcommand, so it
/// has the same progress, Ctrl-C and error messages.
pub fn run(args: ProbeArgs) -> Result<(), Error> {
    let mut secs = Seconds::default();
    let t = Instant::now();
    let point_shading = match args.gather {
        Some(rays) => Some(PointShading::Gather(rays)),
        None => args.interpolated.then_some(PointShading::Interpolated),
    };
    let overrides = Overrides {
        point_shading,
        output: Output::Points,
        ..args.solve.overrides()
    };
    let scene = load_with(&args.solve, &overrides)?;
    let points = probe::read_points(&args.points)?;
    let mix = args.mix.checked(&scene)?;
    secs.load = t.elapsed().as_secs_f64();

    let mut prepared = pipeline::prepare(&scene)?;
    let mut light_scene = None;
    secs.mesh = prepared.times.mesh;
    secs.bvh = prepared.times.bvh;
    let tolerance = tolerance(args.tolerance, prepared.mesh.scene_diagonal)?;
    let (probed, mesh) = match args.reference {
        Some(samples) => {
            if samples < 2 {
                return Err(Error::invalid("--reference", "needs at least 2 samples"));
            }
            // The reference traces the mesh's lights: dimmed as the mix asks.
            if let Some(mix) = &mix {
                light_scene = Some(format!(
                    "light scene (--mix): {}",
                    mix.describe(&prepared.mesh.light_groups.names)
                ));
                prepared.mix_lights(mix, "--mix")?;
            }
            let t = Instant::now();
            let probed = read_reference(&prepared, &scene, &points, tolerance, samples);
            secs.probe = t.elapsed().as_secs_f64();
            (probed, prepared.mesh)
        }
        None => {
            let solved = super::solve_prepared_with_progress(prepared, &scene, &args.solve)?;
            secs.solve = solved.times.solve;
            let (solved, line) = super::mixed(solved, mix.as_ref())?;
            light_scene = line;
            let t = Instant::now();
            let gather = match scene.shading.points {
                PointShading::Interpolated => None,
                PointShading::Gather(rays) => Some(rays),
            };
            let probed = read_solution(&solved, &scene, &points, tolerance, gather);
            secs.probe = t.elapsed().as_secs_f64();
            (probed, solved.mesh)
        }
    };
    let Probed {
        results,
        solve,
        source,
        rays,
    } = probed;
    let (stats, ambient) = match solve {
        Some((s, a)) => (Some(s), Some(a)),
        None => (None, None),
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
    output_file::write_atomically(
        &args.output,
        probe::to_csv_in(&results, scene.units).as_bytes(),
    )?;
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
        units: scene.units,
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
        light_scene,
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
        if let Some(line) = &report.light_scene {
            eprintln!("{line}");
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

/// The largest point-to-surface distance: `--tolerance`, or
/// [`probe::DEFAULT_TOLERANCE`] of the scene's diagonal.
fn tolerance(flag: Option<f32>, diagonal: f32) -> Result<f32, Error> {
    match flag {
        Some(t) if t.is_finite() && t > 0.0 => Ok(t),
        Some(t) => Err(Error::invalid(
            "--tolerance",
            format!("{t} must be a positive length in metres"),
        )),
        None => Ok(probe::DEFAULT_TOLERANCE * diagonal),
    }
}

/// The points read by the Monte Carlo reference on the unsolved mesh.
fn read_reference(
    prepared: &pipeline::Prepared,
    scene: &diffusor::scene::Scene,
    points: &[probe::ProbePoint],
    tolerance: f32,
    samples: u32,
) -> Probed {
    let reference = Reference::new(&prepared.mesh, scene.solver.seed);
    let results = probe::probe_reference(&reference, points, tolerance, samples);
    Probed {
        results,
        solve: None,
        source: "reference".to_string(),
        rays: reference.take_ray_count(),
    }
}

/// The points read from a solution: interpolated, or by a final gather with
/// `gather` indirect rays.
fn read_solution(
    solved: &pipeline::Solved,
    scene: &diffusor::scene::Scene,
    points: &[probe::ProbePoint],
    tolerance: f32,
    gather: Option<u32>,
) -> Probed {
    let (mesh, caster, solution) = (&solved.mesh, &solved.caster, &solved.solution);
    caster.take_ray_count();
    let (results, source) = match gather {
        Some(n) => {
            let settings = GatherSettings::with_indirect(n);
            let gather = FinalGather::new(mesh, caster, solution, settings, scene.solver.seed);
            (
                probe::probe_gather(&gather, mesh, points, tolerance),
                format!("final gather ({n} rays) from the solution"),
            )
        }
        None => (
            probe::probe_solution(mesh, solution, points, tolerance),
            format!("solution ({:?})", scene.solver.estimator).to_lowercase(),
        ),
    };
    Probed {
        results,
        solve: Some((
            SolveRecord {
                stats: solution.stats.clone(),
                refinement: solved.refinement.clone(),
            },
            solution.ambient.to_array(),
        )),
        source,
        rays: caster.take_ray_count(),
    }
}
