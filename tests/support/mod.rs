//! Helpers shared by the scene-level tests.
#![allow(dead_code)]

use diffusor::mesh::Mesh;
use diffusor::meter;
use diffusor::ray_caster::RayCaster;
use diffusor::scene::{Output, Overrides, Scene, parse_ron};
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

/// A scene file of the repository as `solve --export` reads it: what the
/// file leaves unset is the default for an output that shows the solution's
/// vertex values ([`Output::Vertices`]: adaptive meshing, the light's full
/// source cells).
pub fn scene_file_exported(rel: &str) -> Scene {
    Scene::load_with(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join(rel),
        &Overrides {
            output: Output::Vertices,
            ..Overrides::default()
        },
    )
    .expect("scene loads")
}

/// The Cornell box as `scenes/cornell-box.ron` draws it (geometry,
/// materials, camera, metering) at the built-in defaults from a 25 mm
/// starting element size, meshed as for an exported mesh
/// ([`Output::Vertices`]: adaptive), which shows the solution's own vertex
/// values: what `diffusor solve --solver-defaults --element-size 0.025
/// --export …` solves. The scene file itself asks for a coarse uniform solve
/// read by per-pixel direct light and gathered points; the tests that
/// measure the solution itself on the Cornell box read this instead.
pub fn cornell_at_solver_defaults() -> Scene {
    Scene::load_with(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.ron"),
        &Overrides {
            output: Output::Vertices,
            ..Overrides::solver_defaults_at(0.025)
        },
    )
    .expect("scene loads")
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

/// The radiance image of `scene`'s view, solved and rendered with `options`.
pub fn rendered_image(
    scene: &Scene,
    options: &diffusor::pipeline::RenderOptions,
) -> diffusor::view::RadianceImage {
    diffusor::pipeline::solve(scene, |_| true)
        .unwrap()
        .render_with(scene, options)
        .unwrap()
        .image
}

/// A closed unit box, meshed in 0.125 m elements, whose faces all emit
/// Le = 1 and reflect ρ, seen from inside in a 24 × 24 view: every pixel
/// shows Le/(1 − ρ).
pub fn emitting_box(rho: f32) -> Scene {
    scene(&format!(
        r#"(
        materials: {{ "wall": (reflectance: ({rho}, {rho}, {rho}), emission: (1, 1, 1)) }},
        objects: [ (name: "box", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: true), material: "wall") ],
        camera: (eye: (0.5, 0.5, 0.05), target: (0.5, 0.5, 1.0), fov_y_degrees: 90, width: 24, height: 24),
        mesh: (element_size: 0.125, meshing: Uniform),
        solver: (residual: 1e-6, max_shots: 100000),
    )"#
    ))
}

/// The largest relative deviation from `expected` of any channel of any of
/// `pixels`.
pub fn worst_pixel<'a>(pixels: impl IntoIterator<Item = &'a Vec3>, expected: f32) -> f32 {
    pixels
        .into_iter()
        .flat_map(|p| p.to_array())
        .map(|c| (c - expected).abs() / expected)
        .fold(0.0f32, f32::max)
}

/// The pixels of the Cornell box's view (0.1 m uniform mesh, 24 × 24)
/// solved and rendered with `options` on a pool of `threads` threads.
pub fn cornell_view_on(threads: usize, options: &diffusor::pipeline::RenderOptions) -> Vec<Vec3> {
    let mut scene = cornell_at_solver_defaults();
    scene.element_size = 0.1;
    scene.meshing.mode = diffusor::scene::MeshingMode::Uniform;
    scene.camera.width = 24;
    scene.camera.height = 24;
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| rendered_image(&scene, options).pixels)
}

/// A fresh folder for one CLI test (tests run in parallel): `group/name`
/// under the system's temporary folder, per process.
pub fn test_dir(group: &str, name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir()
        .join(format!("diffusor-{group}-{}", std::process::id()))
        .join(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A point light of intensity I = 2 (W·sr⁻¹ per channel) at height h = 1 m
/// over a grey plane (ρ = 0.5, alone: no indirect light), meshed uniformly
/// at `element_size`, seen off-centre in a 40 × 30 view.
pub fn point_light_pool(element_size: f32) -> Scene {
    let (i, h, rho) = (POOL_INTENSITY, POOL_HEIGHT, POOL_RHO);
    scene(&format!(
        r#"(
        materials: {{ "grey": (reflectance: ({rho}, {rho}, {rho})) }},
        objects: [
            (name: "floor", material: "grey",
             shape: Quad([(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)])),
        ],
        lights: [Point(position: (0.25, {h}, -0.15), intensity: ({i}, {i}, {i}))],
        camera: (eye: (0.05, 1.5, 0.02), target: (0, 0, 0), fov_y_degrees: 40, width: 40, height: 30),
        mesh: (element_size: {element_size}, meshing: Uniform),
        solver: (residual: 1e-6),
    )"#
    ))
}

/// [`point_light_pool`]'s intensity, height and reflectance.
pub const POOL_INTENSITY: f32 = 2.0;
pub const POOL_HEIGHT: f32 = 1.0;
pub const POOL_RHO: f32 = 0.5;

/// For [`point_light_pool`]: its peak radiance ρI/(πh²), and the largest
/// error of its rasterized view on a mesh of size `d`: the linear
/// interpolation of L over a right triangle with legs d, at most ½·M·R² with
/// R = d/√2 the circumradius and M = 3ρI/(πh⁴) the largest second derivative
/// of L on the plane (under the light, where E = I·h/(h² + r²)^{3/2} curves
/// most), plus 1e-5 of the peak for f32 and the receivers' lift and inset.
pub fn pool_peak_and_raster_bound(d: f32) -> (f32, f32) {
    let (i, h, rho) = (POOL_INTENSITY, POOL_HEIGHT, POOL_RHO);
    let peak = rho * i / (std::f32::consts::PI * h * h);
    let m = 3.0 * rho * i / (std::f32::consts::PI * h.powi(4));
    (peak, 0.5 * m * (d * d / 2.0) + 1e-5 * peak)
}
