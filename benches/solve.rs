//! A full Cornell box solve (to the scene's residual, 0.1 % unshot) at three
//! element densities: ≈1 k, 10 k and 100 k elements; and the bundled scene
//! file's own route (35 mm, residual 0.5 %) with its weak shots given fewer
//! cells (`full_cells_share` 0.1, the file's) and with every shot all 32
//! (`solve/cornell-route/full-cells-share-0`), the ratio importance per shot
//! buys.
//!
//! `cargo bench --bench solve`; uses the global rayon pool. A full solve at
//! 100 k elements takes about 85 s on the 2-core machine (docs/performance.md),
//! so ten samples of it would take a quarter of an hour: that density is
//! benchmarked over its first 10 shots instead (about 10 s a sample); its full
//! solve time comes from `examples/scaling.rs --converge`.

mod support;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use diffusor::mesh::Mesh;
use diffusor::ray_caster::RayCaster;
use diffusor::scene::Scene;
use diffusor::solve::solve;
use std::time::Duration;

/// Element sizes (m) giving about 1 k, 10 k and 100 k elements.
pub const SIZES: [(&str, f32); 3] = [("1k", 0.045), ("10k", 0.0142), ("100k", 0.00449)];

fn cornell_solve(c: &mut Criterion) {
    let mut g = c.benchmark_group("solve/cornell");
    for (label, size) in SIZES {
        let mut scene = support::cornell(Some(size));
        if label == "100k" {
            scene.solver.max_shots = 10;
        }
        let mesh = Mesh::build(&scene, size).unwrap();
        let caster = RayCaster::new(&mesh);
        let elements = mesh.elements.len();
        eprintln!(
            "{label}: {elements} elements, {} vertices",
            mesh.vertices.len()
        );
        g.throughput(Throughput::Elements(elements as u64));
        g.sample_size(10);
        let secs = match label {
            "1k" => 5,
            "10k" => 10,
            _ => 1,
        };
        g.warm_up_time(Duration::from_millis(100))
            .measurement_time(Duration::from_secs(secs));
        let id = if label == "100k" {
            "100k-first-10-shots"
        } else {
            label
        };
        g.bench_with_input(BenchmarkId::from_parameter(id), &mesh, |b, mesh| {
            b.iter(|| solve(mesh, &caster, &scene.solver).unwrap().stats.shots)
        });
    }
    g.finish();
}

fn cornell_route_solve(c: &mut Criterion) {
    let scene = Scene::load(&support::cornell_path()).expect("scenes/cornell-box.ron loads");
    let mesh = Mesh::build(&scene, scene.element_size).unwrap();
    let caster = RayCaster::new(&mesh);
    let mut g = c.benchmark_group("solve/cornell-route");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(200))
        .measurement_time(Duration::from_secs(5));
    for share in [scene.solver.full_cells_share, 0.0] {
        let mut settings = scene.solver.clone();
        settings.full_cells_share = share;
        g.bench_function(format!("full-cells-share-{share}"), |b| {
            b.iter(|| solve(&mesh, &caster, &settings).unwrap().stats.shots)
        });
    }
    g.finish();
}

criterion_group!(benches, cornell_solve, cornell_route_solve);
criterion_main!(benches);
