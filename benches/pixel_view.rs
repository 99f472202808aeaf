//! The three ways `render` shades a view of one solution, on the Cornell
//! box solved at 0.05 m (uniform, projected source radiosity, hidden
//! vertices filled, 32 source cells: the fast image route of
//! docs/mitsuba-comparison.md), 64 × 64 pixels of 4 × 4 samples:
//! - `raster`: the vertices' radiance interpolated (`view::rasterize`);
//! - `pixel_direct_16`: the direct light at every sample, 16 shadow rays per
//!   emitter per pixel, the indirect interpolated (`view::pixel_direct`; its
//!   per-vertex split E = D + I included);
//! - `pixel_gather_256`: a final gather at every sample, 256 indirect rays
//!   per pixel (`view::pixel_gather`).
//!
//! The two shaded views include the rasterization whose samples they shade,
//! as `render` runs them.
//!
//! `cargo bench --bench pixel_view`; rayon's default pool (the machine's
//! cores). Throughput in pixels.

mod support;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use diffusor::mesh::Mesh;
use diffusor::ray_caster::RayCaster;
use diffusor::scene::{GatherSettings, MeshingMode, SourceRadiosity};
use diffusor::solve::solve;
use diffusor::view::pixel_direct::direct_pixels;
use diffusor::view::pixel_gather::gather_pixels;
use diffusor::view::{Samples, rasterize, rasterize_keeping_pieces};
use std::time::Duration;

fn pixel_view(c: &mut Criterion) {
    let mut scene = support::cornell(Some(0.05));
    scene.meshing.mode = MeshingMode::Uniform;
    scene.solver.source_radiosity = SourceRadiosity::Projected;
    scene.solver.fill_hidden = true;
    scene.solver.shooter_cells = 32;
    scene.camera.width = 64;
    scene.camera.height = 64;
    let mesh = Mesh::build(&scene, scene.element_size).unwrap();
    let caster = RayCaster::new(&mesh);
    let solution = solve(&mesh, &caster, &scene.solver).unwrap();
    let radiance: Vec<_> = (0..mesh.vertices.len())
        .map(|v| solution.radiance(&mesh, v))
        .collect();
    let samples = Samples::new(4).unwrap();
    let camera = &scene.camera;
    let seed = scene.solver.seed;
    let mut g = c.benchmark_group("pixel_view");
    g.throughput(Throughput::Elements(u64::from(
        camera.width * camera.height,
    )))
    .sample_size(10)
    .measurement_time(Duration::from_secs(4));
    g.bench_function("raster", |b| {
        b.iter(|| rasterize(camera, &mesh, &radiance, samples).pixels.len())
    });
    g.bench_function("pixel_direct_16", |b| {
        b.iter(|| {
            let image = rasterize_keeping_pieces(camera, &mesh, &radiance, samples);
            direct_pixels(camera, &mesh, &caster, &solution, 16, &image, seed).len()
        })
    });
    g.bench_function("pixel_gather_256", |b| {
        b.iter(|| {
            let image = rasterize_keeping_pieces(camera, &mesh, &radiance, samples);
            gather_pixels(
                camera,
                &mesh,
                &caster,
                &solution,
                GatherSettings::with_indirect(256),
                &image,
                seed,
            )
            .len()
        })
    });
    g.finish();
}

criterion_group!(benches, pixel_view);
criterion_main!(benches);
