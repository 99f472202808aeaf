//! OBJ (+ MTL) bytes → a file → Scene::load → a coarse mesh.
//! The input is the OBJ text, optionally followed by "\n#MTL\n" and the text of
//! `fuzz.mtl`, which the OBJ can name with `mtllib fuzz.mtl`.
#![no_main]

use diffusor::{mesh::Mesh, scene::Scene};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let separator = b"\n#MTL\n";
    let (obj, mtl) = match data.windows(separator.len()).position(|w| w == separator) {
        Some(i) => (&data[..i], &data[i + separator.len()..]),
        None => (data, &[][..]),
    };
    // One folder per fuzzing process; the files are rewritten for every input.
    let dir = std::env::temp_dir().join(format!("diffusor-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let obj_path = dir.join("fuzz.obj");
    std::fs::write(&obj_path, obj).unwrap();
    std::fs::write(dir.join("fuzz.mtl"), mtl).unwrap();
    let Ok(mut scene) = Scene::load(&obj_path) else {
        return;
    };
    let (lo, hi) = scene.bounds();
    scene.element_size = scene.element_size.max((hi - lo).length() / 20.0);
    let _ = Mesh::build(&scene, scene.element_size);
});
