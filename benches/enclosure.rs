//! Enclosure culling (`mesh::enclosure`): finding the shells of a generated
//! 9-room building, and one luminaire's shot in it (`SourceToVertex::distribute`)
//! with the enclosures and without them (every receiver of the building
//! evaluated, its rays all occluded outside the luminaire's room). The ratio
//! of the two shot times is what culling buys per shot at 9 rooms; it grows
//! with the room count (`examples/building.rs` charts it).
//!
//! Also `Enclosures::find` on the 1 M-triangle room of 67 000 boxes.
//!
//! `cargo bench --bench enclosure`; uses the global rayon pool.

mod support;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use diffusor::form_factor::{FormFactorEstimator, Shot, SourceToVertex};
use diffusor::mesh::Mesh;
use diffusor::mesh::enclosure::Enclosures;
use diffusor::ray_caster::RayCaster;
use diffusor::scene::{Scene, parse_ron};
use glam::Vec3;
use std::path::Path;
use std::time::Duration;

fn building() -> Scene {
    let text = support::building(9, 0.2, 1e-3, 100_000);
    let desc = parse_ron(&text, Path::new("building.ron")).unwrap();
    Scene::from_desc(desc, Path::new("building.ron"), Path::new(".")).unwrap()
}

fn find(c: &mut Criterion) {
    let scene = building();
    let mesh = Mesh::build(&scene, scene.element_size).unwrap();
    let mut g = c.benchmark_group("enclosure");
    g.throughput(Throughput::Elements(mesh.pieces.len() as u64))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("find_9_rooms", |b| {
        b.iter(|| Enclosures::find(&mesh).count())
    });
    g.finish();
}

/// The worst case for finding shells: `support::big_room`, 67 000 closed
/// boxes (each an enclosure) in a room whose walls are cut into 1 M
/// triangles.
fn find_many(c: &mut Criterion) {
    let scene = support::big_room(128, 67_000);
    let mesh = Mesh::build(&scene, scene.element_size).unwrap();
    eprintln!(
        "big room: {} pieces, {} enclosures",
        mesh.pieces.len(),
        mesh.enclosures.count()
    );
    let mut g = c.benchmark_group("enclosure");
    g.throughput(Throughput::Elements(mesh.pieces.len() as u64))
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    g.bench_function("find_big_room", |b| {
        b.iter(|| Enclosures::find(&mesh).count())
    });
    g.finish();
}

fn luminaire_shot(c: &mut Criterion) {
    let scene = building();
    let culled = Mesh::build(&scene, scene.element_size).unwrap();
    assert_eq!(
        culled.enclosures.count(),
        9,
        "9 rooms (the desks are solids)"
    );
    let mut full = culled.clone();
    full.enclosures = Enclosures::none();
    let caster = RayCaster::new(&culled);
    let lamp = culled
        .patches
        .iter()
        .position(|p| p.emission.max_element() > 0.0)
        .unwrap() as u32;
    let unshot = vec![Vec3::ZERO; culled.vertices.len()];
    let estimator = SourceToVertex {
        far_field: scene.solver.far_field,
        visibility_stride: scene.solver.visibility_stride,
    };
    let mut out = vec![Vec3::ZERO; culled.vertices.len()];
    let mut g = c.benchmark_group("enclosure");
    g.throughput(Throughput::Elements(culled.vertices.len() as u64))
        .sample_size(20)
        .measurement_time(Duration::from_secs(5));
    for (name, mesh) in [
        ("luminaire_shot_culled", &culled),
        ("luminaire_shot_full", &full),
    ] {
        let shot = Shot::new(
            mesh,
            lamp,
            &unshot,
            &[],
            true,
            scene.solver.shooter_cells,
            scene.solver.source_radiosity,
            7,
        );
        g.bench_function(name, |b| {
            b.iter(|| estimator.distribute(&shot, mesh, &caster, &mut out))
        });
    }
    g.finish();
}

criterion_group!(benches, find, find_many, luminaire_shot);
criterion_main!(benches);
