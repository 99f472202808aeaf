//! One shot's form factors: `SourceToVertex::distribute` of the light's first
//! shot on the Cornell box at its default element size (0.025 m).
//!
//! `cargo bench --bench form_factor`; uses the global rayon pool (set
//! RAYON_NUM_THREADS=1 for the single-thread figure).

mod support;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use diffusor::form_factor::{FormFactorEstimator, Shot, SourceToVertex};
use diffusor::mesh::Mesh;
use diffusor::ray_caster::RayCaster;
use glam::Vec3;
use std::time::Duration;

fn light_shot(c: &mut Criterion) {
    let scene = support::cornell(None);
    let mesh = Mesh::build(&scene, scene.element_size).unwrap();
    let caster = RayCaster::new(&mesh);
    let light = mesh
        .patches
        .iter()
        .position(|p| p.emission.max_element() > 0.0)
        .unwrap() as u32;
    let unshot = vec![Vec3::ZERO; mesh.vertices.len()];
    let shot = Shot::new(
        &mesh,
        light,
        &unshot,
        true,
        scene.solver.shooter_cells,
        scene.solver.source_radiosity,
        7,
    );
    let estimator = SourceToVertex {
        far_field: scene.solver.far_field,
    };
    let mut out = vec![Vec3::ZERO; mesh.vertices.len()];
    let mut g = c.benchmark_group("form_factor");
    g.throughput(Throughput::Elements(mesh.vertices.len() as u64))
        .measurement_time(Duration::from_secs(5));
    g.bench_function("cornell_light_shot", |b| {
        b.iter(|| estimator.distribute(&shot, &mesh, &caster, &mut out))
    });
    g.finish();
}

criterion_group!(benches, light_shot);
criterion_main!(benches);
