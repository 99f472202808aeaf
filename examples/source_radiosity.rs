//! Measures what source samples should carry: the unshot radiosity interpolated
//! at each sample (`Interpolated`) or the patch's average (`PatchAverage`).
//!
//! Reference: the Cornell box at element size 12.5 mm, 128 source cells,
//! residual 1e-4. Each coarse solution is read at every reference vertex
//! (interpolated as the view does) and compared by the area-weighted relative
//! RMS of luminance irradiance.
//!
//!     cargo run --release --example source_radiosity

use diffusor::color::luminance;
use diffusor::mesh::Mesh;
use diffusor::meter::irradiance_at;
use diffusor::ray_caster::RayCaster;
use diffusor::scene::{Overrides, Scene, SourceRadiosity};
use diffusor::solve::{Solution, solve};
use std::path::Path;
use std::time::Instant;

fn run(
    scene: &Scene,
    size: f32,
    cells: usize,
    residual: f64,
    rule: SourceRadiosity,
) -> (Mesh, Solution, f64) {
    let mut settings = scene.solver.clone();
    settings.shooter_cells = cells;
    settings.residual = residual;
    settings.source_radiosity = rule;
    let t = Instant::now();
    let mesh = Mesh::build(scene, size).unwrap();
    let caster = RayCaster::new(&mesh);
    let solution = solve(&mesh, &caster, &settings).unwrap();
    (mesh, solution, t.elapsed().as_secs_f64())
}

fn main() {
    let scene = Scene::load_with(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.ron"),
        &Overrides::solver_defaults_at(0.025),
    )
    .unwrap();
    let (ref_mesh, reference, t) = run(&scene, 0.0125, 128, 1e-4, SourceRadiosity::Interpolated);
    println!(
        "reference: {} elements, {} shots, {:.1} s",
        ref_mesh.elements.len(),
        reference.stats.shots,
        t
    );
    println!(
        "| element size | source radiosity | elements | shots | seconds | rel. RMS vs reference |"
    );
    println!("|---|---|---|---|---|---|");
    for size in [0.05f32, 0.025] {
        for rule in [SourceRadiosity::Interpolated, SourceRadiosity::PatchAverage] {
            let (mesh, solution, t) = run(&scene, size, 64, 1e-3, rule);
            let (mut num, mut den) = (0.0f64, 0.0f64);
            for (v, vertex) in ref_mesh.vertices.iter().enumerate() {
                let want = luminance(reference.shown_irradiance(v)) as f64;
                let got = luminance(irradiance_at(
                    &mesh,
                    &solution,
                    vertex.piece,
                    vertex.position,
                )) as f64;
                let w = vertex.area_weight as f64;
                num += w * (got - want).powi(2);
                den += w * want * want;
            }
            println!(
                "| {:.0} mm | {rule:?} | {} | {} | {t:.1} | {:.2} % |",
                size * 1000.0,
                mesh.elements.len(),
                solution.stats.shots,
                100.0 * (num / den).sqrt()
            );
        }
    }
}
