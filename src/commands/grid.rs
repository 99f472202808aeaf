//! `diffusor grid`: illuminance on the scene file's calculation grids, per
//! point to a CSV and summarised per grid (Ē, E_min, E_max, U0, E_min/E_max).

use super::progress::Verbosity;
use super::{MixArgs, SolveArgs, load_with, print_solve};
use clap::Args;
use diffusor::final_gather::FinalGather;
use diffusor::grid::{self, GridLayout, GridReading, GridStatistics};
use diffusor::report::SolveRecord;
use diffusor::scene::{GatherSettings, Output, Overrides, Units};
use diffusor::{Error, output_file, pipeline};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `diffusor grid`.
#[derive(Args)]
pub struct GridArgs {
    #[command(flatten)]
    pub solve: SolveArgs,
    /// Output CSV: grid,x_m,y_m,z_m,nx,ny,nz, E per channel and
    /// luminance-weighted (E_W_m2, or E_lux with units: Photometric) and its
    /// standard error.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Write a JSON report of the run.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Read each point by a final gather with this many indirect rays (and a
    /// sixteenth as many shadow rays per emitter, at least 16); default 256.
    #[arg(long, value_name = "SAMPLES")]
    pub gather: Option<u32>,
    #[command(flatten)]
    pub mix: MixArgs,
}

/// One grid in the report.
#[derive(Serialize)]
struct GridRecord {
    #[serde(flatten)]
    layout: GridLayout,
    /// The luminance-weighted irradiance over the points, in `unit`.
    statistics: GridStatistics,
    /// `W/m²` or `lx`.
    unit: &'static str,
    /// Points inside a closed object.
    inside_points: usize,
}

#[derive(Serialize)]
struct GridReport {
    version: &'static str,
    scene: String,
    units: Units,
    /// How the points were read.
    source: String,
    grids: Vec<GridRecord>,
    patches: usize,
    elements: usize,
    vertices: usize,
    solve: SolveRecord,
    /// Ambient irradiance the gathers' indirect rays read with the solution,
    /// W·m⁻² per channel (internal, radiometric).
    ambient_w_m2: [f32; 3],
    /// Rays cast reading the grids.
    rays: u64,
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
    grids: f64,
    write: f64,
}

/// Runs `diffusor grid`: the grids are laid out before the solve, so a grid
/// that cannot be laid out fails at once.
pub fn run(args: GridArgs) -> Result<(), Error> {
    let mut secs = Seconds::default();
    let t = Instant::now();
    let overrides = Overrides {
        output: Output::GatheredPoints,
        ..args.solve.overrides()
    };
    let scene = load_with(&args.solve, &overrides)?;
    if scene.grids.is_empty() {
        return Err(Error::invalid(
            scene.source.display().to_string(),
            "the scene has no grids (add `grids: [(name: ..., kind: Workplane(height: 0.8), over: ...)]`)",
        ));
    }
    let layouts = scene
        .grids
        .iter()
        .map(grid::layout)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.in_file(&scene.source))?;
    if args.gather == Some(0) {
        return Err(Error::invalid("--gather", "needs at least 1 ray"));
    }
    let mix = args.mix.checked(&scene)?;
    secs.load = t.elapsed().as_secs_f64();
    let quiet = args.solve.verbosity() == Verbosity::Quiet;
    if !quiet {
        for l in &layouts {
            eprintln!(
                "grid '{}': {}; spacing ≤ {:.4} m ({}{}), {} × {} cells of {:.4} × {:.4} m, {} points{}",
                l.name,
                l.description,
                l.max_spacing_m,
                if l.spacing_rule == "auto" {
                    "EN 12464-1: 0.2 × 5^log10(d)"
                } else {
                    "fixed"
                },
                if l.spacing_rule == "auto" {
                    format!(", d = {:.4} m", l.longer_side_m)
                } else {
                    String::new()
                },
                l.cells[0],
                l.cells[1],
                l.cell_m[0],
                l.cell_m[1],
                l.points.len(),
                if l.border_m > 0.0 {
                    format!(", {} m border left out", l.border_m)
                } else {
                    String::new()
                }
            );
        }
    }

    let prepared = pipeline::prepare(&scene)?;
    secs.mesh = prepared.times.mesh;
    secs.bvh = prepared.times.bvh;
    let solved = super::solve_prepared_with_progress(prepared, &scene, &args.solve)?;
    secs.solve = solved.times.solve;
    // The gather reads the lights directly, dimmed with the mix like the
    // solution it reads the indirect light from.
    let (solved, light_scene) = super::mixed(solved, mix.as_ref())?;
    if !quiet {
        if let Some(line) = &light_scene {
            eprintln!("{line}");
        }
        print_solve(
            &solved.mesh,
            &solved.solution.stats,
            solved.refinement.as_ref(),
            args.solve.verbosity() >= Verbosity::Verbose,
        );
    }

    let t = Instant::now();
    let settings = args
        .gather
        .map_or_else(GatherSettings::default, GatherSettings::with_indirect);
    let (mesh, caster, solution) = (&solved.mesh, &solved.caster, &solved.solution);
    let gather = FinalGather::new(mesh, caster, solution, settings, scene.solver.seed);
    caster.take_ray_count();
    let readings: Vec<Vec<GridReading>> = layouts
        .iter()
        .enumerate()
        .map(|(i, l)| grid::evaluate(l, &gather, caster, mesh.scene_diagonal, i))
        .collect();
    let rays = caster.take_ray_count();
    secs.grids = t.elapsed().as_secs_f64();

    let units = scene.units;
    let t = Instant::now();
    let pairs: Vec<(&GridLayout, &[GridReading])> = layouts
        .iter()
        .zip(&readings)
        .map(|(l, r)| (l, r.as_slice()))
        .collect();
    output_file::write_atomically(&args.output, grid::to_csv(&pairs, units).as_bytes())?;
    secs.write = t.elapsed().as_secs_f64();

    let mut warnings = mesh.warnings.clone();
    let records: Vec<GridRecord> = layouts
        .into_iter()
        .zip(&readings)
        .map(|(layout, r)| {
            let values: Vec<f32> = r.iter().map(|p| units.illuminance(p.irradiance)).collect();
            let inside = r.iter().filter(|p| p.inside).count();
            if inside > 0 {
                warnings.push(format!(
                    "grid '{}': {inside} of {} points are inside a closed object (the rays along and against their normal both leave through a surface's back); they read what reaches them there, usually nothing, and count in the statistics",
                    layout.name,
                    r.len()
                ));
            }
            GridRecord {
                statistics: grid::statistics(&values),
                unit: units.irradiance_unit(),
                inside_points: inside,
                layout,
            }
        })
        .collect();
    let source = format!(
        "final gather from the solution ({} indirect rays, {} shadow rays per emitter)",
        settings.indirect_samples, settings.direct_samples
    );
    if !quiet {
        for w in &warnings[mesh.warnings.len()..] {
            eprintln!("warning: {w}");
        }
        print!("{}", table(&records, units));
        eprintln!("points read by {source}; wrote {}", args.output.display());
    }
    if let Some(path) = &args.report {
        let report = GridReport {
            version: env!("CARGO_PKG_VERSION"),
            scene: scene.source.display().to_string(),
            units,
            source,
            grids: records,
            patches: mesh.patches.len(),
            elements: mesh.elements.len(),
            vertices: mesh.vertices.len(),
            solve: SolveRecord {
                stats: solution.stats.clone(),
                refinement: solved.refinement.clone(),
            },
            ambient_w_m2: solution.ambient.to_array(),
            rays,
            light_scene,
            seconds: secs,
            warnings,
        };
        super::write_json(path, &report)?;
        if !quiet {
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(())
}

/// The per-grid table printed to stdout.
fn table(records: &[GridRecord], units: Units) -> String {
    use std::fmt::Write;
    let u = units.irradiance_unit();
    let width = records
        .iter()
        .map(|r| r.layout.name.chars().count())
        .max()
        .unwrap_or(4)
        .max(4);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<width$}  {:>7}  {:>9}  {:>12}  {:>12}  {:>12}  {:>6}  {:>9}",
        "grid",
        "points",
        "spacing",
        format!("Ē ({u})"),
        format!("Emin ({u})"),
        format!("Emax ({u})"),
        "U0",
        "Emin/Emax",
    );
    let ratio = |r: Option<f32>| r.map_or("—".to_string(), |v| format!("{v:.3}"));
    for r in records {
        let st = &r.statistics;
        let _ = writeln!(
            s,
            "{:<width$}  {:>7}  {:>9}  {:>12.4}  {:>12.4}  {:>12.4}  {:>6}  {:>9}",
            r.layout.name,
            st.points,
            format!("{:.3} m", r.layout.cell_m[0].max(r.layout.cell_m[1])),
            st.mean,
            st.min,
            st.max,
            ratio(st.u0),
            ratio(st.min_over_max),
        );
    }
    s
}
