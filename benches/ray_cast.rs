//! Ray casting throughput: closest hit and occlusion (any hit), on the Cornell
//! box and on the generated ~1 M-triangle room, with incoherent random rays and
//! with the solver's own (coherent) shadow rays.
//!
//! `cargo bench --bench ray_cast`; single-threaded (one ray after another).

mod support;

use criterion::{BenchmarkId, Criterion, Throughput, black_box, criterion_group, criterion_main};
use diffusor::mesh::Mesh;
use diffusor::ray_caster::RayCaster;
use std::time::Duration;
use support::RaySpec;

const RAYS: usize = 10_000;

fn closest(caster: &RayCaster, rays: &[RaySpec]) -> usize {
    rays.iter()
        .filter(|r| {
            caster
                .closest_hit(r.origin, r.direction, 0.0, r.t_max)
                .is_some()
        })
        .count()
}

fn occluded(caster: &RayCaster, rays: &[RaySpec]) -> usize {
    rays.iter()
        .filter(|r| caster.occluded_ray(r.origin, r.direction, r.t_max, r.ignore))
        .count()
}

fn scene_group(c: &mut Criterion, name: &str, mesh: &Mesh, lo: glam::Vec3, hi: glam::Vec3) {
    let caster = RayCaster::new(mesh);
    let random = support::random_rays(lo, hi, RAYS, 1);
    let segments = support::random_segments(lo, hi, RAYS, 2);
    let shadow = support::shadow_rays(mesh, 64, RAYS);
    let mut g = c.benchmark_group(format!("rays/{name}"));
    g.measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    for (kind, rays) in [
        ("random", &random),
        ("segments", &segments),
        ("shadow", &shadow),
    ] {
        g.throughput(Throughput::Elements(rays.len() as u64));
        if kind == "random" {
            g.bench_with_input(BenchmarkId::new("closest_hit", kind), rays, |b, r| {
                b.iter(|| closest(&caster, black_box(r)))
            });
        }
        g.bench_with_input(BenchmarkId::new("occluded", kind), rays, |b, r| {
            b.iter(|| occluded(&caster, black_box(r)))
        });
    }
    g.finish();
}

fn cornell(c: &mut Criterion) {
    let scene = support::cornell(None);
    let mesh = Mesh::build(&scene, scene.element_size).unwrap();
    let (lo, hi) = scene.bounds();
    scene_group(c, "cornell", &mesh, lo, hi);
}

fn big_room(c: &mut Criterion) {
    let scene = support::big_room(128, 67_000);
    let mesh = Mesh::build(&scene, scene.element_size).unwrap();
    scene_group(c, "room-1M", &mesh, glam::Vec3::ZERO, support::ROOM);
}

criterion_group!(benches, cornell, big_room);
criterion_main!(benches);
