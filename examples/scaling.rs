//! How the solve scales with element count on the Cornell box: for each element
//! size, the time per shot (first `SHOTS` shots), rays per shot, and, if asked,
//! the time to reach 1 % and 0.1 % unshot power.
//!
//! ```text
//! cargo run --release --example scaling -- [--shots N] [--converge] SIZE...
//! ```
//! Prints one Markdown table row per size. Thread count: RAYON_NUM_THREADS.

use diffusor::mesh::Mesh;
use diffusor::ray_caster::RayCaster;
use diffusor::report::peak_memory_bytes;
use diffusor::scene::{Overrides, Scene};
use diffusor::solve::ProgressiveSolver;
use std::path::Path;
use std::time::Instant;

fn main() {
    let mut shots = 10usize;
    let mut converge = false;
    let mut sizes = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--shots" => shots = args.next().unwrap().parse().unwrap(),
            "--converge" => converge = true,
            s => sizes.push(s.parse::<f32>().unwrap()),
        }
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.ron");
    println!(
        "| element size (m) | elements | vertices | ms/shot (first {shots}) | rays/shot | ns/(vertex·shot) | shots/s | time to 1 % (s) | time to 0.1 % (s) | shots to 0.1 % | peak RSS (MB) |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for size in sizes {
        let mut scene = Scene::load_with(&path, &Overrides::solver_defaults_at(0.025)).unwrap();
        scene.element_size = size;
        let mesh = Mesh::build(&scene, size).unwrap();
        let caster = RayCaster::new(&mesh);
        let mut settings = scene.solver.clone();
        if !converge {
            settings.max_shots = shots;
        }
        let solver = ProgressiveSolver::new(&mesh, &caster, &settings).unwrap();
        let start = Instant::now();
        let mut first_shots = None;
        let mut to_1 = None;
        let mut to_01 = None;
        let mut shots_to_01 = None;
        let solution = solver.run(|p| {
            let t = start.elapsed().as_secs_f64();
            if p.shots == shots {
                first_shots = Some(t);
            }
            if to_1.is_none() && p.unshot_fraction < 0.01 {
                to_1 = Some(t);
            }
            if to_01.is_none() && p.unshot_fraction < 0.001 {
                to_01 = Some(t);
                shots_to_01 = Some(p.shots);
            }
            true
        });
        let s = &solution.stats;
        let first = first_shots.unwrap_or(s.seconds);
        let n = shots.min(s.shots);
        let fmt = |x: Option<f64>| x.map_or("–".to_owned(), |t| format!("{t:.2}"));
        println!(
            "| {size} | {} | {} | {:.1} | {:.0} | {:.0} | {:.2} | {} | {} | {} | {:.0} |",
            mesh.elements.len(),
            mesh.vertices.len(),
            1e3 * first / n as f64,
            s.rays as f64 / s.shots as f64,
            1e9 * first / n as f64 / mesh.vertices.len() as f64,
            s.shots as f64 / s.seconds,
            fmt(to_1),
            fmt(to_01),
            shots_to_01.map_or("–".to_owned(), |n| n.to_string()),
            peak_memory_bytes().unwrap_or(0) as f64 / 1e6,
        );
    }
}
