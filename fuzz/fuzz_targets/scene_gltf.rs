//! glTF bytes → a file → Scene::load → a coarse mesh.
//! Input starting with `glTF` is a GLB (`fuzz.glb`); anything else is glTF
//! JSON (`fuzz.gltf`), optionally followed by "\n#BIN\n" and the bytes of
//! `fuzz.bin`, which the JSON can name as a buffer's `uri`.
#![no_main]

use diffusor::{mesh::Mesh, scene::Scene};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let separator = b"\n#BIN\n";
    let (main, bin) = match data.windows(separator.len()).position(|w| w == separator) {
        Some(i) => (&data[..i], &data[i + separator.len()..]),
        None => (data, &[][..]),
    };
    // One folder per fuzzing process; the files are rewritten for every input.
    let dir = std::env::temp_dir().join(format!("diffusor-fuzz-gltf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let name = if main.starts_with(b"glTF") { "fuzz.glb" } else { "fuzz.gltf" };
    let path = dir.join(name);
    std::fs::write(&path, main).unwrap();
    std::fs::write(dir.join("fuzz.bin"), bin).unwrap();
    let Ok(mut scene) = Scene::load(&path) else {
        return;
    };
    let (lo, hi) = scene.bounds();
    scene.element_size = scene.element_size.max((hi - lo).length() / 20.0);
    let _ = Mesh::build(&scene, scene.element_size);
});
