//! Error against time for irradiance read at probe points of the Cornell box:
//! (a) interpolated from the solution, (b) by a final gather at several sample
//! counts, on coarse and fine meshes.
//!
//! Reference: the independent Monte Carlo gather (`reference`, 65 536 paths per
//! point), which shares only geometry and ray casting with the solver. Points:
//! 100 area-uniform random points on every surface but the light (fixed seed).
//! Error: relative RMS of luminance irradiance over the points.
//!
//!     cargo run --release --example gather_sweep -- docs/final-gather.png > docs/final-gather.csv
//!
//! The optional argument also draws error against time, one curve per method
//! and mesh. `-- --quick PNG` uses 20 points, 1 024 reference paths, two
//! coarse meshes and two gather settings, for CI.

use diffusor::chart;
use diffusor::color::luminance;
use diffusor::final_gather::FinalGather;
use diffusor::mesh::Mesh;
use diffusor::meter::irradiance_at;
use diffusor::random;
use diffusor::ray_caster::RayCaster;
use diffusor::reference::Reference;
use diffusor::scene::GatherSettings;
use diffusor::scene::{Overrides, Scene};
use diffusor::solve::{Solution, solve};
use glam::Vec3;
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;

struct Solved {
    mesh: Mesh,
    caster: RayCaster,
    solution: Solution,
    seconds: f64,
}

fn solved(scene: &Scene, size: f32, cells: usize, residual: f64) -> Solved {
    let t = Instant::now();
    let mut settings = scene.solver.clone();
    settings.shooter_cells = cells;
    settings.residual = residual;
    let mesh = Mesh::build(scene, size).unwrap();
    let caster = RayCaster::new(&mesh);
    let solution = solve(&mesh, &caster, &settings).unwrap();
    Solved {
        mesh,
        caster,
        solution,
        seconds: t.elapsed().as_secs_f64(),
    }
}

/// (piece, point, normal) probe points, area-uniform over non-emitting pieces.
fn probe_points(mesh: &Mesh, count: usize) -> Vec<(u32, Vec3, Vec3)> {
    let pieces: Vec<u32> = (0..mesh.pieces.len() as u32)
        .filter(|&p| mesh.patches[mesh.pieces[p as usize].patch as usize].emission == Vec3::ZERO)
        .collect();
    let total: f32 = pieces.iter().map(|&p| mesh.pieces[p as usize].area).sum();
    (0..count as u64)
        .map(|k| {
            let (a, b) = random::unit_pair(99, &[k]);
            let mut pick = random::unit_f32(random::hash(98, &[k])) * total;
            let mut chosen = pieces[0];
            for &p in &pieces {
                chosen = p;
                pick -= mesh.pieces[p as usize].area;
                if pick <= 0.0 {
                    break;
                }
            }
            let pc = &mesh.pieces[chosen as usize];
            // Uniform in area for the (planar) bilinear pieces: rejection on the
            // Jacobian would be exact; the pieces here are parallelograms or
            // triangles, for which uniform (u, v) with the triangle's √ is exact.
            let (u, v) = if pc.triangle {
                (b, 1.0 - (1.0 - a).sqrt())
            } else {
                (a, b)
            };
            (chosen, pc.point(u, v), pc.normal)
        })
        .collect()
}

fn rel_rms(got: &[f32], want: &[f32]) -> f64 {
    let num: f64 = got
        .iter()
        .zip(want)
        .map(|(g, w)| ((g - w) as f64).powi(2))
        .sum();
    let den: f64 = want.iter().map(|w| (*w as f64).powi(2)).sum();
    (num / den).sqrt()
}

fn gather_all(
    s: &Solved,
    points: &[(u32, Vec3, Vec3)],
    settings: GatherSettings,
) -> (Vec<f32>, f64) {
    let t = Instant::now();
    let g = FinalGather::new(&s.mesh, &s.caster, &s.solution, settings, 5);
    let values = points
        .par_iter()
        .enumerate()
        .map(|(k, &(piece, p, n))| {
            luminance(
                g.gather(p, n, s.mesh.pieces[piece as usize].patch, k as u64)
                    .irradiance,
            )
        })
        .collect();
    (values, t.elapsed().as_secs_f64())
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.first().map(String::as_str) == Some("--quick");
    if quick {
        args.remove(0);
    }
    let (count, paths, sizes, gathers): (usize, u32, &[f32], &[(u32, u32)]) = if quick {
        (20, 1024, &[0.1, 0.05], &[(4, 16), (16, 64)])
    } else {
        (
            100,
            65_536,
            &[0.05, 0.025, 0.0125],
            &[(4, 16), (16, 64), (16, 256), (32, 1024), (64, 4096)],
        )
    };
    let scene = Scene::load_with(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.ron"),
        &Overrides::solver_defaults_at(0.025),
    )
    .unwrap();
    let geometry = Mesh::build(&scene, 0.05).unwrap();
    let points = probe_points(&geometry, count);
    let t = Instant::now();
    let mc = Reference::new(&geometry, 17);
    let (want, want_se): (Vec<f32>, Vec<f32>) = points
        .par_iter()
        .enumerate()
        .map(|(k, &(piece, p, n))| {
            let patch = geometry.pieces[piece as usize].patch;
            let e = mc.irradiance(p, n, Some(patch), paths, k as u64);
            (luminance(e.value()), luminance(e.error()))
        })
        .unzip();
    let shifted: Vec<f32> = want.iter().zip(&want_se).map(|(w, s)| w + s).collect();
    eprintln!(
        "reference: {:.1} s, relative RMS of its standard errors {:.3} %",
        t.elapsed().as_secs_f64(),
        100.0 * rel_rms(&shifted, &want)
    );
    println!(
        "mesh_mm,elements,method,direct_samples,indirect_samples,solve_seconds,read_seconds,total_seconds,luminance_rel_rms"
    );
    let mut runs = Vec::new();
    for &size in sizes {
        let s = solved(&scene, size, 64, 1e-3);
        let t = Instant::now();
        let got: Vec<f32> = points
            .iter()
            .map(|&(piece, p, _)| luminance(irradiance_at(&s.mesh, &s.solution, piece, p)))
            .collect();
        let read = t.elapsed().as_secs_f64();
        let mut row = |method: &str, d: u32, i: u32, read: f64, err: f64| {
            runs.push(chart::Run {
                estimator: method.to_string(),
                element_size: size,
                residual: 1e-3,
                shooting_rays: i as usize,
                seconds: s.seconds + read,
                rays: 0,
                shots: s.solution.stats.shots,
                error: err,
            });
            println!(
                "{:.0},{},{method},{d},{i},{:.3},{read:.4},{:.3},{err:.5}",
                size * 1000.0,
                s.mesh.elements.len(),
                s.seconds,
                s.seconds + read
            )
        };
        row("interpolated", 0, 0, read, rel_rms(&got, &want));
        for &(d, i) in gathers {
            let (got, read) = gather_all(
                &s,
                &points,
                GatherSettings {
                    direct_samples: d,
                    indirect_samples: i,
                },
            );
            row("gather", d, i, read, rel_rms(&got, &want));
        }
    }
    if let Some(path) = args.first() {
        chart::draw(
            Path::new(&path),
            &runs,
            "Cornell box probes: interpolated solution vs final gather",
            900,
            600,
        )
        .unwrap();
        eprintln!("wrote {path}");
    }
}
