//! One shot's form factors: `SourceToVertex::distribute` of the light's first
//! shot on the Cornell box at its default element size (0.025 m), and of a
//! reflector's (the floor, lit) with every vertex casting its own shadow rays
//! and with the visibility of coarse nodes reused (`visibility_stride` 4);
//! the floor's shot again with the exact factor for every cell
//! (`far_field: Exact`, against the default Gauss rule beyond 6 edges) and
//! with every shadow ray through the BVH (no occluder lists); and the
//! floor's shot keeping its near-field sub-cells as the solver's shots do
//! (`Shot::keeping_near_field`: quarters cut once per shot, not per
//! receiver; the same answers bit for bit).
//!
//! `cargo bench --bench form_factor`; uses the global rayon pool (set
//! RAYON_NUM_THREADS=1 for the single-thread figure).

mod support;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use diffusor::form_factor::{FormFactorEstimator, Shot, SourceToVertex};
use diffusor::mesh::Mesh;
use diffusor::ray_caster::RayCaster;
use diffusor::scene::FarFieldRule;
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
        &[],
        true,
        scene.solver.shooter_cells,
        scene.solver.source_radiosity,
        7,
    );
    let estimator = SourceToVertex {
        far_field: scene.solver.far_field,
        visibility_stride: scene.solver.visibility_stride,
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

fn reflector_shot(c: &mut Criterion) {
    let scene = support::cornell(None);
    let mesh = Mesh::build(&scene, scene.element_size).unwrap();
    let caster = RayCaster::new(&mesh);
    // The floor: the largest patch facing up.
    let floor = (0..mesh.patches.len())
        .filter(|&j| mesh.pieces[mesh.patches[j].pieces.start as usize].normal.y > 0.9)
        .max_by(|&a, &b| mesh.patches[a].area.total_cmp(&mesh.patches[b].area))
        .unwrap() as u32;
    let unshot = vec![Vec3::ONE; mesh.vertices.len()];
    let fresh = || {
        Shot::new(
            &mesh,
            floor,
            &unshot,
            &[],
            false,
            scene.solver.shooter_cells,
            scene.solver.source_radiosity,
            7,
        )
    };
    let shot = fresh();
    let mut out = vec![Vec3::ZERO; mesh.vertices.len()];
    let mut g = c.benchmark_group("form_factor");
    g.throughput(Throughput::Elements(mesh.vertices.len() as u64))
        .measurement_time(Duration::from_secs(5));
    for stride in [1, 4] {
        let estimator = SourceToVertex {
            far_field: scene.solver.far_field,
            visibility_stride: stride,
        };
        g.bench_function(format!("cornell_floor_shot_stride_{stride}"), |b| {
            b.iter(|| estimator.distribute(&shot, &mesh, &caster, &mut out))
        });
    }
    // The default's two shortcuts, each undone alone: the exact factor for
    // every cell (no Gauss rule far away), and every shadow ray through the
    // BVH (no occluder lists; the same answers bit for bit).
    let exact = SourceToVertex {
        far_field: FarFieldRule::Exact,
        visibility_stride: 1,
    };
    g.bench_function("cornell_floor_shot_exact_far_field", |b| {
        b.iter(|| exact.distribute(&shot, &mesh, &caster, &mut out))
    });
    let bvh_only = RayCaster::new(&mesh).without_occluder_lists();
    let default = SourceToVertex {
        far_field: scene.solver.far_field,
        visibility_stride: 1,
    };
    g.bench_function("cornell_floor_shot_bvh_only", |b| {
        b.iter(|| default.distribute(&shot, &mesh, &bvh_only, &mut out))
    });
    // A fresh shot per iteration, so every iteration builds its trees as a
    // solver shot does (built once, they would be free after the first).
    g.bench_function("cornell_floor_shot_fresh", |b| {
        b.iter(|| default.distribute(&fresh(), &mesh, &caster, &mut out))
    });
    g.bench_function("cornell_floor_shot_fresh_keeping_near_field", |b| {
        b.iter(|| default.distribute(&fresh().keeping_near_field(), &mesh, &caster, &mut out))
    });
    g.finish();
}

criterion_group!(benches, light_shot, reflector_shot);
criterion_main!(benches);
