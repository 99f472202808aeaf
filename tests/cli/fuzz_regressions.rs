//! Inputs the fuzzers (fuzz/) found, replayed through the same library path as
//! the fuzz targets: each must be refused or accepted, never panic.
//!
//! tests/corpus/fuzz/scene_ron/*: RON text for parse_ron → Scene::from_desc.
//! tests/corpus/fuzz/scene_obj/*: OBJ text, optionally "\n#MTL\n" and the text
//! of fuzz.mtl, loaded as a bare OBJ.

use diffusor::{mesh::Mesh, scene};
use std::path::{Path, PathBuf};

fn inputs(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/corpus/fuzz")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    files.retain(|p| p.is_file() && p.file_name().is_some_and(|n| n != ".gitkeep"));
    files.sort();
    files
}

fn mesh_coarsely(scene: &mut scene::Scene) {
    let (lo, hi) = scene.bounds();
    scene.element_size = scene.element_size.max((hi - lo).length() / 20.0);
    let _ = Mesh::build(scene, scene.element_size);
}

#[test]
fn ron_crashers_do_not_panic() {
    for input in inputs("scene_ron") {
        let bytes = std::fs::read(&input).unwrap();
        let Ok(text) = std::str::from_utf8(&bytes) else {
            continue;
        };
        let path = Path::new("fuzz.ron");
        if let Ok(desc) = scene::parse_ron(text, path)
            && let Ok(mut s) = scene::Scene::from_desc(desc, path, Path::new("/nonexistent/fuzz"))
        {
            mesh_coarsely(&mut s);
        }
    }
}

#[test]
fn obj_crashers_do_not_panic() {
    let found = inputs("scene_obj");
    assert!(!found.is_empty(), "the OBJ crashers are missing");
    let dir = std::env::temp_dir().join(format!("diffusor-fuzz-regression-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for input in found {
        let data = std::fs::read(&input).unwrap();
        let separator = b"\n#MTL\n";
        let (obj, mtl) = match data.windows(separator.len()).position(|w| w == separator) {
            Some(i) => (&data[..i], &data[i + separator.len()..]),
            None => (&data[..], &[][..]),
        };
        let obj_path = dir.join("fuzz.obj");
        std::fs::write(&obj_path, obj).unwrap();
        std::fs::write(dir.join("fuzz.mtl"), mtl).unwrap();
        match scene::Scene::load(&obj_path) {
            Ok(mut s) => mesh_coarsely(&mut s),
            Err(e) => assert!(e.to_string().contains("fuzz."), "{}: {e}", input.display()),
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
