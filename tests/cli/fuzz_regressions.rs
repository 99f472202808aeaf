//! Inputs the fuzzers (fuzz/) found, replayed through the same library path as
//! the fuzz targets: each must be refused or accepted, never panic.
//!
//! tests/corpus/fuzz/scene_ron/*: RON text for parse_ron → Scene::from_desc.
//! tests/corpus/fuzz/scene_obj/*: OBJ text, optionally "\n#MTL\n" and the text
//! of fuzz.mtl, loaded as a bare OBJ.
//!
//! The RON fuzzer has found no crasher so far (fuzz/README.md, "Runs so far"),
//! so its folder holds only `.gitkeep`. Rather than pass over an empty folder,
//! the RON replay also runs the fuzzer's seeds (fuzz/seeds/scene_ron: the
//! Cornell box and the broken-input corpus) through the fuzz target's path, and
//! counts what it replayed.

use diffusor::{mesh::Mesh, scene};
use std::path::{Path, PathBuf};

fn inputs(target: &str) -> Vec<PathBuf> {
    files_in(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/corpus/fuzz")
            .join(target),
    )
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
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
fn ron_crashers_and_seeds_do_not_panic() {
    let seeds = files_in(&Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds/scene_ron"));
    let mut found = inputs("scene_ron");
    found.extend(seeds.iter().cloned());
    // The seeds are the Cornell box and the broken corpus' RON files (39 of
    // them today): far fewer means the folder moved and this replays nothing.
    assert!(seeds.len() >= 35, "only {} RON seeds", seeds.len());
    let (mut meshed, mut refused, mut not_text) = (0, 0, 0);
    for input in &found {
        let bytes = std::fs::read(input).unwrap();
        let Ok(text) = std::str::from_utf8(&bytes) else {
            not_text += 1;
            continue;
        };
        let path = Path::new("fuzz.ron");
        match scene::parse_ron(text, path)
            .and_then(|desc| scene::Scene::from_desc(desc, path, Path::new("/nonexistent/fuzz")))
        {
            Ok(mut s) => {
                mesh_coarsely(&mut s);
                meshed += 1;
            }
            Err(e) => {
                // A refusal names the file at fault: the scene, or a file it
                // names (an OBJ under the fake base directory).
                let message = e.to_string();
                assert!(
                    message.contains("fuzz.ron") || message.contains("/nonexistent/fuzz"),
                    "{}: {message}",
                    input.display()
                );
                refused += 1;
            }
        }
    }
    assert_eq!(meshed + refused + not_text, found.len());
    // Both paths ran: the Cornell box meshes, the broken inputs are refused.
    assert!(
        meshed >= 1 && refused >= 30,
        "{meshed} meshed, {refused} refused"
    );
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
