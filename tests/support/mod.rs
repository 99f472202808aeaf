//! Helpers shared by the scene-level tests.
#![allow(dead_code)]

use diffusor::mesh::Mesh;
use diffusor::meter;
use diffusor::ray_caster::RayCaster;
use diffusor::scene::{Scene, parse_ron};
use diffusor::solve::Solution;
use glam::Vec3;
use std::path::Path;

/// A scene from RON text; relative OBJ paths resolve against the repository root.
pub fn scene(text: &str) -> Scene {
    let desc = parse_ron(text, Path::new("test.ron")).expect("test scene parses");
    Scene::from_desc(
        desc,
        Path::new("test.ron"),
        Path::new(env!("CARGO_MANIFEST_DIR")),
    )
    .expect("test scene is valid")
}

/// A scene file of the repository.
pub fn scene_file(rel: &str) -> Scene {
    Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)).expect("scene loads")
}

/// The piece whose surface holds `p` (within `tol` metres) and whose normal
/// agrees with `n`, found as `diffusor probe` finds it.
pub fn piece_at(mesh: &Mesh, p: Vec3, n: Vec3, tol: f32) -> u32 {
    diffusor::probe::locate(mesh, p, n, tol)
        .piece
        .unwrap_or_else(|| panic!("no surface at {p} facing {n}"))
}

/// Solution irradiance shown at a surface point (interpolated as the view does).
pub fn irradiance(mesh: &Mesh, solution: &Solution, p: Vec3, n: Vec3) -> Vec3 {
    let piece = piece_at(mesh, p, n, 1e-4 * mesh.scene_diagonal.max(1.0));
    meter::irradiance_at(mesh, solution, piece, p)
}

/// Meshes a scene and builds its BVH.
pub fn prepare(scene: &Scene) -> (Mesh, RayCaster) {
    let mesh = Mesh::build(scene, scene.element_size).expect("meshes");
    let caster = RayCaster::new(&mesh);
    (mesh, caster)
}

/// Area-weighted mean of a per-vertex quantity over the vertices of `patches`.
pub fn patch_mean(mesh: &Mesh, values: &[Vec3], patches: &[u32]) -> Vec3 {
    let mut sum = Vec3::ZERO;
    let mut area = 0.0;
    for (v, vertex) in mesh.vertices.iter().enumerate() {
        let patch = mesh.pieces[vertex.piece as usize].patch;
        if patches.contains(&patch) {
            sum += values[v] * vertex.area_weight;
            area += vertex.area_weight;
        }
    }
    sum / area
}

/// The scene rendered on a pool of `threads` worker threads.
pub fn render_with_threads(scene: &Scene, threads: usize) -> diffusor::pipeline::Rendered {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| diffusor::pipeline::render(scene, |_| true).unwrap())
}

/// The bit patterns of `v`, to compare results exactly.
pub fn bits(v: &[Vec3]) -> Vec<u32> {
    v.iter()
        .flat_map(|e| e.to_array().map(f32::to_bits))
        .collect()
}
