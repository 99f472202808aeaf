//! RON scene text → parse_ron → Scene::from_desc → a coarse mesh.
//! Any input may be refused with an error; none may panic.
#![no_main]

use diffusor::{mesh::Mesh, scene};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz.ron");
    let Ok(desc) = scene::parse_ron(text, path) else {
        return;
    };
    // OBJ shapes resolve against a folder that does not exist: they must fail
    // cleanly; the OBJ path has its own target.
    let Ok(mut scene) = scene::Scene::from_desc(desc, path, Path::new("/nonexistent/fuzz"))
    else {
        return;
    };
    mesh_coarsely(&mut scene);
});

/// Meshes coarsely: the geometry code (cleaning, ear clipping, gridding) sees
/// every face, without the millions of elements a tiny element size asks for.
fn mesh_coarsely(scene: &mut scene::Scene) {
    let (lo, hi) = scene.bounds();
    let coarse = (hi - lo).length() / 20.0;
    scene.element_size = scene.element_size.max(coarse);
    let _ = Mesh::build(scene, scene.element_size);
}
