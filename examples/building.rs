//! A generated office building: `ROOMS` sealed rooms (4 × 2.8 × 5 m, 0.2 m
//! walls between them, laid out on a square grid), each with two luminaires, a
//! desk and a two-sided partition. For each room count it solves the building
//! on a uniform mesh and prints one Markdown row: elements, enclosures found,
//! shots, solve time, time and rays per shot, and the process's peak memory so
//! far. It measures issue 14's claim that a shot costs the receivers it can
//! reach (`mesh::enclosure`), not the whole building.
//!
//! ```text
//! cargo run --release --example building -- [--size H] [--residual R]
//!     [--max-shots N] [--no-cull] [--write FILE] ROOMS...
//! ```
//! `--no-cull` drops the enclosures (every receiver evaluated in every shot);
//! `--write FILE` writes the scene of the last room count as RON (for
//! `diffusor render`). Threads: RAYON_NUM_THREADS. Peak memory is the
//! process's high-water mark, so run one room count per process to read it.

#[path = "../benches/support/mod.rs"]
mod support;

use diffusor::mesh::Mesh;
use diffusor::mesh::enclosure::Enclosures;
use diffusor::ray_caster::RayCaster;
use diffusor::report::peak_memory_bytes;
use diffusor::scene::{Scene, parse_ron};
use diffusor::solve::ProgressiveSolver;
use std::path::Path;
use std::time::Instant;

fn main() {
    let mut size = 0.2f32;
    let mut residual = 1e-3f64;
    let mut max_shots = 100_000usize;
    let mut cull = true;
    let mut write = None;
    let mut counts = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().expect("a value after the flag");
        match a.as_str() {
            "--size" => size = value().parse().unwrap(),
            "--residual" => residual = value().parse().unwrap(),
            "--max-shots" => max_shots = value().parse().unwrap(),
            "--no-cull" => cull = false,
            "--write" => write = Some(value()),
            n => counts.push(n.parse::<usize>().expect("a room count")),
        }
    }
    println!(
        "| rooms | elements | enclosures | shots | solve (s) | ms/shot | rays/shot | peak RSS (MB) |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|");
    let mut text = String::new();
    for &rooms in &counts {
        text = support::building(rooms, size, residual, max_shots);
        let desc = parse_ron(&text, Path::new("building.ron")).unwrap();
        let scene = Scene::from_desc(desc, Path::new("building.ron"), Path::new(".")).unwrap();
        let mut mesh = Mesh::build(&scene, scene.element_size).unwrap();
        if !cull {
            mesh.enclosures = Enclosures::none();
        }
        let caster = RayCaster::new(&mesh);
        let solver = ProgressiveSolver::new(&mesh, &caster, &scene.solver).unwrap();
        let start = Instant::now();
        let solution = solver.run(|_| true);
        let seconds = start.elapsed().as_secs_f64();
        let s = &solution.stats;
        println!(
            "| {rooms} | {} | {} | {} | {seconds:.2} | {:.1} | {:.0} | {:.0} |",
            mesh.elements.len(),
            mesh.enclosures.count(),
            s.shots,
            1e3 * seconds / s.shots as f64,
            s.rays as f64 / s.shots as f64,
            peak_memory_bytes().unwrap_or(0) as f64 / 1e6,
        );
    }
    if let Some(path) = write {
        std::fs::write(&path, text).unwrap();
    }
}
