//! `mesh::projection::projected_all`: the L2 projection of a solution's
//! vertex values that the final gather's indirect rays read (made once per
//! gatherer, at its first indirect read), on the Cornell box's starting mesh
//! (0.025 m, uniform: `Mesh::build` does not refine) solved to its residual.
//!
//! `cargo bench --bench projection`; the projection is single-threaded.

mod support;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use diffusor::mesh::Mesh;
use diffusor::mesh::projection::projected_all;
use diffusor::ray_caster::RayCaster;
use diffusor::solve::solve;
use std::time::Duration;

fn projection(c: &mut Criterion) {
    let scene = support::cornell(None);
    let mesh = Mesh::build(&scene, scene.element_size).unwrap();
    let caster = RayCaster::new(&mesh);
    let solution = solve(&mesh, &caster, &scene.solver).unwrap();
    let mut g = c.benchmark_group("projection");
    g.throughput(Throughput::Elements(mesh.vertices.len() as u64))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("cornell_projected_all", |b| {
        b.iter(|| projected_all(&mesh, &solution.irradiance, &[]).len())
    });
    g.finish();
}

criterion_group!(benches, projection);
criterion_main!(benches);
