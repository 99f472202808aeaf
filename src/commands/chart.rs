//! `diffusor chart`: the speed-versus-accuracy sweep and its chart.

use super::{CameraArgs, SolveArgs, load_with};
use clap::Args;
use diffusor::probe::{self, ProbePoint};
use diffusor::reference::Reference;
use diffusor::scene::MeshingMode;
use diffusor::{Error, chart, output_file, pipeline};
use std::path::PathBuf;

/// Arguments of `diffusor chart`.
#[derive(Args)]
pub struct ChartArgs {
    #[command(flatten)]
    pub solve: SolveArgs,
    /// The camera whose 10 × 10 grid of rays places the default points.
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Output PNG.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write the runs as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Probe points CSV (x,y,z,nx,ny,nz); default: the surfaces met by a 10 × 10
    /// grid of camera rays.
    #[arg(long)]
    pub points: Option<PathBuf>,
    /// Reference paths per point.
    #[arg(long, default_value_t = 16384)]
    pub reference_samples: u32,
}

/// Runs `diffusor chart`.
pub fn run(args: ChartArgs) -> Result<(), Error> {
    // The sweep compares the estimators on uniform meshes of 2h, h and h/2 (the
    // shooting estimator cannot refine); a silently ignored flag would mislead.
    if args.solve.mesh.meshing == Some(MeshingMode::Adaptive) {
        return Err(Error::invalid(
            "--meshing",
            "chart sweeps the estimators on uniform meshes; the uniform-against-adaptive chart is `cargo run --release --example meshing_sweep` (docs/meshing.md)",
        ));
    }
    let scene = load_with(&args.solve, &args.camera.add_to(args.solve.overrides()))?;
    let pipeline::Prepared { mesh, caster, .. } = pipeline::prepare(&scene)?;
    let points: Vec<ProbePoint> = match &args.points {
        Some(p) => probe::read_points(p)?,
        None => {
            let cam = &scene.camera;
            let mut pts = Vec::new();
            for j in 0..10 {
                for i in 0..10 {
                    let sx = (i as f32 + 0.5) / 10.0 * cam.width as f32;
                    let sy = (j as f32 + 0.5) / 10.0 * cam.height as f32;
                    let dir = cam.ray_direction(sx, sy);
                    if let Some(h) = caster
                        .closest_hit(cam.eye, dir, 0.0, f32::INFINITY)
                        .filter(|h| h.front)
                    {
                        pts.push(ProbePoint {
                            line: pts.len() + 1,
                            position: h.point,
                            normal: mesh.pieces[h.piece as usize].normal,
                        });
                    }
                }
            }
            pts
        }
    };
    let tol = probe::DEFAULT_TOLERANCE * mesh.scene_diagonal;
    let reference = Reference::new(&mesh, scene.solver.seed);
    let gathered = probe::probe_reference(&reference, &points, tol, args.reference_samples.max(2));
    let values: Vec<_> = gathered
        .iter()
        .map(|g| {
            (g.located.status == probe::Status::Ok)
                .then_some(g.irradiance)
                .flatten()
        })
        .collect();
    if !args.solve.quiet {
        eprintln!(
            "reference: {} points, {} paths each",
            points.len(),
            args.reference_samples
        );
    }
    let quiet = args.solve.quiet;
    let runs = chart::sweep(&scene, &points, &values, |r| {
        if !quiet {
            eprintln!(
                "{:>8} element {:.4} m residual {:.0e} rays/shot {:>6}: {:.2} s, {} rays, error {:.4}",
                r.estimator,
                r.element_size,
                r.residual,
                r.shooting_rays,
                r.seconds,
                r.rays,
                r.error
            );
        }
    })?;
    let title = format!(
        "{}: error vs time",
        scene
            .source
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    );
    chart::draw(&args.output, &runs, &title, 900, 640)?;
    if let Some(csv) = &args.csv {
        output_file::write_atomically(csv, chart::to_csv(&runs).as_bytes())?;
    }
    if !quiet {
        eprintln!("wrote {}", args.output.display());
    }
    Ok(())
}
