//! glTF 2.0 input: the models of tests/corpus/gltf/ (written by its
//! make_corpus.py), external and embedded buffers alike; broken files refused
//! with their reason; a solve exported as .glb and read back.

use diffusor::export::{ColorMode, ExportMesh};
use diffusor::scene::{MeshingMode, Overrides, PunctualKind, Scene, WarningKind};
use glam::Vec3;
use std::path::{Path, PathBuf};

fn corpus(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/corpus/gltf")
        .join(name)
}

fn kinds(scene: &Scene) -> Vec<WarningKind> {
    let mut k: Vec<WarningKind> = scene.warnings.iter().map(|w| w.kind).collect();
    k.sort();
    k
}

/// Newell's normal of a face, unnormalised.
fn normal(v: &[Vec3]) -> Vec3 {
    (0..v.len()).fold(Vec3::ZERO, |n, i| n + v[i].cross(v[(i + 1) % v.len()]))
}

#[test]
fn gltf_and_glb_load_nodes_materials_camera_and_lights() {
    for file in ["room.gltf", "room.glb"] {
        let scene = Scene::load(&corpus(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        let names: Vec<(&str, usize)> = scene
            .objects
            .iter()
            .map(|o| (o.name.as_str(), o.faces.len()))
            .collect();
        // Indexed triangles, a fan of 4 and a strip of 4: two triangles each;
        // the wall's line primitive is skipped.
        assert_eq!(names, [("Floor", 2), ("Lamp", 2), ("Wall", 2)], "{file}");
        use WarningKind::*;
        assert_eq!(
            kinds(&scene),
            [
                // The lamp's base colour is glTF's default, white; the wall's
                // is white too.
                ReflectanceClamped,
                ReflectanceClamped,
                NotSurfaces,
                // The point and spot lights are lit: no warning for them.
                TextureUnread,
            ],
            "{file}: {:#?}",
            scene.warnings
        );
        let material = |o: usize| &scene.materials[scene.objects[o].faces[0].material];
        // 0.5 × the checker's mean: half its texels are sRGB 1 (linear 1),
        // half 0; both decode exactly, so the product is exact.
        assert_eq!(material(0).reflectance, Vec3::splat(0.25), "{file}");
        assert_eq!(material(0).name, format!("room/checker"));
        // emissiveFactor × emissiveStrength 8.
        assert_eq!(material(1).emission, Vec3::new(8.0, 4.0, 2.0), "{file}");
        // White base colour, texture missing: the factor alone, clamped.
        assert!(material(2).reflectance.min_element() > 0.9999, "{file}");
        // Node transforms: the lamp 1 m up facing down, the mirrored wall
        // still facing +z, from x = 0 to 1.
        let lamp = &scene.objects[1].faces[0].vertices;
        assert!(lamp.iter().all(|v| v.y == 1.0), "{lamp:?}");
        assert!(normal(lamp).y < 0.0);
        let wall = &scene.objects[2].faces;
        for f in wall {
            assert!(normal(&f.vertices).normalize().abs_diff_eq(Vec3::Z, 1e-6));
            assert!(f.vertices.iter().all(|v| (0.0..=1.0).contains(&v.x)));
        }
        // The camera node: eye, looking down −z, yfov 0.8 rad, aspect 1.5.
        let c = &scene.camera;
        assert_eq!(c.eye, Vec3::new(0.5, 0.5, 3.0));
        assert!(c.forward.abs_diff_eq(Vec3::NEG_Z, 1e-6));
        assert!((c.fov_y_degrees - 0.8f32.to_degrees()).abs() < 1e-4);
        assert_eq!((c.width, c.height), (768, 512));
        // The lights, in world space, in node order (depth first: the spot is
        // a child of the lamp, the bulb a root after it).
        let l = &scene.punctual_lights;
        assert_eq!(l.len(), 2);
        let (spot, bulb) = (&l[0], &l[1]);
        assert_eq!(bulb.name, "bulb");
        assert_eq!(bulb.kind, PunctualKind::Point);
        assert_eq!(bulb.intensity, Vec3::new(100.0, 50.0, 50.0));
        assert_eq!(bulb.position, Vec3::new(0.5, 0.5, -0.5));
        assert_eq!(spot.name, "Spot");
        assert_eq!(
            spot.kind,
            PunctualKind::Spot {
                inner: 0.2,
                outer: 0.5
            }
        );
        assert!(spot.position.abs_diff_eq(Vec3::new(0.0, 0.9, 0.0), 1e-6));
        assert!(spot.direction.abs_diff_eq(Vec3::NEG_Z, 1e-6));
        assert_eq!(spot.range, Some(5.0));
        // Both are lit, in W·sr⁻¹ (candela / 683), the spot with its cone.
        let lit = &scene.point_lights;
        assert_eq!(lit.len(), 2);
        assert_eq!(lit[1].name, "bulb");
        assert!(lit[1].spot.is_none());
        assert!(
            lit[1]
                .intensity
                .abs_diff_eq(Vec3::new(100.0, 50.0, 50.0) / 683.0, 1e-7)
        );
        let cone = lit[0].spot.expect("the spot keeps its cone");
        assert!((cone.cos_inner - 0.2f32.cos()).abs() < 1e-7);
        assert!((cone.cos_outer - 0.5f32.cos()).abs() < 1e-7);
        assert!(cone.direction.abs_diff_eq(Vec3::NEG_Z, 1e-6));
    }
}

/// Writes `room.gltf` with `edit` applied to its JSON into a fresh folder
/// (with room.bin beside it) and loads it.
fn load_edited(name: &str, edit: impl Fn(&mut serde_json::Value)) -> diffusor::Result<Scene> {
    load_edited_with(name, edit, &[])
}

/// [`load_edited`] with `files` (name, bytes) written beside it too.
fn load_edited_with(
    name: &str,
    edit: impl Fn(&mut serde_json::Value),
    files: &[(&str, &[u8])],
) -> diffusor::Result<Scene> {
    let dir = std::env::temp_dir().join(format!("diffusor-gltf-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(corpus("room.gltf")).unwrap()).unwrap();
    edit(&mut json);
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    std::fs::copy(corpus("room.bin"), dir.join("room.bin")).unwrap();
    for (file, bytes) in files {
        std::fs::write(dir.join(file), bytes).unwrap();
    }
    let result = Scene::load(&path);
    std::fs::remove_dir_all(&dir).unwrap();
    result
}

/// Sparse accessors: the floor's vertex 2 replaced through u16 indices, and
/// the lamp's positions given by sparse values alone over no buffer view
/// (a base of zeros), load as the substitutions say; indices out of order
/// or past the count are refused, naming the index.
#[test]
fn sparse_positions_substitute_their_values() {
    let float = Scene::load(&corpus("room.gltf")).unwrap();
    let bin = std::fs::read(corpus("room.bin")).unwrap();
    let at = |o: usize| f32::from_le_bytes(bin[o..o + 4].try_into().unwrap());
    let moved = Vec3::new(1.0, 0.0, -2.0);
    // sparse.bin: u16 index 2 (+2 padding) | f32 (1, 0, -2) | u8 indices
    // 0..4 | the lamp's 48 bytes of f32 positions | u8 indices 3, 1.
    let mut data = Vec::new();
    data.extend_from_slice(&2u16.to_le_bytes());
    data.extend_from_slice(&[0, 0]);
    for c in moved.to_array() {
        data.extend_from_slice(&c.to_le_bytes());
    }
    data.extend_from_slice(&[0, 1, 2, 3]);
    data.extend_from_slice(&bin[60..108]);
    data.extend_from_slice(&[3, 1]);
    let views = |j: &mut serde_json::Value| {
        let n = data.len();
        j["buffers"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"uri": "sparse.bin", "byteLength": n}));
        let views = j["bufferViews"].as_array_mut().unwrap();
        let first = views.len();
        for (offset, length) in [(0, 2), (4, 12), (16, 4), (20, 48), (68, 2)] {
            views.push(serde_json::json!(
                {"buffer": 1, "byteOffset": offset, "byteLength": length}
            ));
        }
        first
    };
    let substitute = |j: &mut serde_json::Value| {
        let first = views(j);
        j["accessors"][0]["sparse"] = serde_json::json!({"count": 1,
            "indices": {"bufferView": first, "componentType": 5123},
            "values": {"bufferView": first + 1}});
        let lamp = j["accessors"][2].as_object_mut().unwrap();
        lamp.remove("bufferView");
        lamp.insert(
            "sparse".into(),
            serde_json::json!({"count": 4,
                "indices": {"bufferView": first + 2, "componentType": 5121},
                "values": {"bufferView": first + 3}}),
        );
    };
    let scene = load_edited_with("sparse", substitute, &[("sparse.bin", &data)])
        .unwrap_or_else(|e| panic!("{e}"));
    let p2 = Vec3::new(at(24), at(28), at(32));
    let mut replaced = 0;
    for (q, f) in scene.objects.iter().zip(&float.objects) {
        assert_eq!(
            (q.name.as_str(), q.faces.len()),
            (f.name.as_str(), f.faces.len())
        );
        for (qf, ff) in q.faces.iter().zip(&f.faces) {
            for (a, b) in qf.vertices.iter().zip(&ff.vertices) {
                let expected = if q.name == "Floor" && *b == p2 {
                    moved
                } else {
                    *b
                };
                replaced += usize::from(expected == moved);
                assert_eq!(*a, expected, "{}", q.name);
            }
        }
    }
    // Vertex 2 is in both of the floor's triangles.
    assert_eq!(replaced, 2);
    let refused = |name: &str, edit: &dyn Fn(&mut serde_json::Value)| {
        load_edited_with(name, edit, &[("sparse.bin", &data)])
            .unwrap_err()
            .to_string()
    };
    let e = refused("unsorted", &|j| {
        let first = views(j);
        j["accessors"][0]["sparse"] = serde_json::json!({"count": 2,
            "indices": {"bufferView": first + 4, "componentType": 5121},
            "values": {"bufferView": first + 3}});
    });
    assert!(
        e.contains("POSITION accessor 0: sparse index 1 is 1: indices must increase strictly"),
        "{e}"
    );
    let e = refused("past-count", &|j| {
        let first = views(j);
        j["accessors"][0]["count"] = 3.into();
        j["accessors"][0]["sparse"] = serde_json::json!({"count": 1,
            "indices": {"bufferView": first + 4, "componentType": 5121},
            "values": {"bufferView": first + 1}});
    });
    assert!(e.contains("sparse index 0 is 3"), "{e}");
}

/// A model quantized as gltfpack writes it (`KHR_mesh_quantization`,
/// required): the floor's positions as normalised u16 under a node
/// translation, the lamp's as normalised i16, each vertex in an 8-byte
/// stride, load as the float model's faces: the floor's exactly (its
/// corners quantize to 0 and 65535), the lamp's within half an i16 step
/// (0.5 / 32767). A file that requires Draco compression is refused, naming
/// the extension; one that requires `KHR_texture_transform` loads.
#[test]
fn quantized_positions_load_as_the_float_model() {
    let float = Scene::load(&corpus("room.gltf")).unwrap();
    let bin = std::fs::read(corpus("room.bin")).unwrap();
    let at = |o: usize| f32::from_le_bytes(bin[o..o + 4].try_into().unwrap());
    // Views 0 (the floor, offset 0) and 2 (the lamp, offset 60): 4 × VEC3 f32.
    let mut quant = Vec::new();
    for k in 0..4 {
        let p = [at(12 * k), at(12 * k + 4), at(12 * k + 8)];
        // Floor x ∈ [0, 1], y = 0, z ∈ [−1, 0]; the node moves z by −1.
        for c in [p[0], p[1], p[2] + 1.0] {
            quant.extend_from_slice(&((c * 65535.0).round() as u16).to_le_bytes());
        }
        quant.extend_from_slice(&[0, 0]);
    }
    for k in 0..4 {
        let p = [at(60 + 12 * k), at(60 + 12 * k + 4), at(60 + 12 * k + 8)];
        for c in p {
            quant.extend_from_slice(&((c * 32767.0).round() as i16).to_le_bytes());
        }
        quant.extend_from_slice(&[0, 0]);
    }
    // Adds `ext` to the file's used and required extensions.
    fn require(j: &mut serde_json::Value, ext: &str) {
        j["extensionsUsed"].as_array_mut().unwrap().push(ext.into());
        j["extensionsRequired"] = serde_json::json!([ext]);
    }
    let quantize = |j: &mut serde_json::Value| {
        j["buffers"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"uri": "quant.bin", "byteLength": 64}));
        let views = j["bufferViews"].as_array_mut().unwrap();
        let first = views.len();
        for offset in [0, 32] {
            views.push(serde_json::json!(
                {"buffer": 1, "byteOffset": offset, "byteLength": 32, "byteStride": 8}
            ));
        }
        j["accessors"][0] = serde_json::json!({"bufferView": first, "componentType": 5123,
            "normalized": true, "count": 4, "type": "VEC3",
            "min": [0, 0, 0], "max": [65535, 0, 65535]});
        j["accessors"][2] = serde_json::json!({"bufferView": first + 1, "componentType": 5122,
            "normalized": true, "count": 4, "type": "VEC3",
            "min": [8192, 0, -24575], "max": [24575, 0, -8192]});
        j["nodes"][0]["translation"] = serde_json::json!([0, 0, -1]);
        require(j, "KHR_mesh_quantization");
    };
    let scene = load_edited_with("quantized", quantize, &[("quant.bin", &quant)])
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.objects.len(), float.objects.len());
    for (q, f) in scene.objects.iter().zip(&float.objects) {
        assert_eq!(
            (q.name.as_str(), q.faces.len()),
            (f.name.as_str(), f.faces.len())
        );
        let tolerance = if q.name == "Floor" {
            0.0
        } else {
            0.5 / 32767.0
        };
        for (qf, ff) in q.faces.iter().zip(&f.faces) {
            for (a, b) in qf.vertices.iter().zip(&ff.vertices) {
                assert!(
                    (*a - *b).abs().max_element() <= tolerance,
                    "{}: {a} against {b}",
                    q.name
                );
            }
        }
    }
    let e = load_edited("draco", |j| require(j, "KHR_draco_mesh_compression"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("draco.gltf: it requires the glTF extension 'KHR_draco_mesh_compression'"),
        "{e}"
    );
    load_edited("transform", |j| require(j, "KHR_texture_transform"))
        .unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn broken_gltf_files_are_refused_with_their_reason() {
    let err = |name: &str, edit: &dyn Fn(&mut serde_json::Value)| {
        load_edited(name, edit).unwrap_err().to_string()
    };
    let e = err("index-range", &|j| {
        // The floor's POSITION shrunk to 2 vertices: its index 2 points past them.
        j["accessors"][0]["count"] = 2.into();
        j["accessors"][0]["max"] = serde_json::json!([1, 0, 0]);
    });
    assert!(
        e.contains(
            "index-range.gltf: mesh 'FloorMesh' primitive 0: index 2 is out of range (2 vertices)"
        ),
        "{e}"
    );
    let e = err("past-view", &|j| j["accessors"][0]["count"] = 400.into());
    assert!(e.contains("runs past the end of its buffer view"), "{e}");
    let e = err("no-bin", &|j| j["buffers"][0]["uri"] = "nothing.bin".into());
    assert!(e.contains("no-bin.gltf: its buffers cannot be read"), "{e}");
    let e = err("bad-ref", &|j| j["nodes"][0]["mesh"] = 9.into());
    assert!(e.contains("bad-ref.gltf: not a valid glTF 2.0 file"), "{e}");
    let e = err("no-triangles", &|j| {
        j["scenes"][0]["nodes"] = serde_json::json!([3, 4]);
    });
    assert!(
        e.contains("no-triangles.gltf: the default scene has no triangles"),
        "{e}"
    );
    let e = err("negative", &|j| {
        j["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] =
            serde_json::json!([-0.5, 0.5, 0.5, 1]);
    });
    assert!(
        e.contains("material 'negative/checker': red reflectance -0.5"),
        "{e}"
    );
    // A model without emitters loads (for `diffusor info`).
    let s = load_edited("dark", |j: &mut serde_json::Value| {
        j["materials"][1] = serde_json::json!({"name": "lamp"});
    })
    .unwrap();
    assert!(s.materials.iter().all(|m| !m.is_emitter()));
}

/// A solve exported as .glb and read back keeps the node names, the exported
/// triangle counts, and the exporter's one unlit white material.
#[test]
fn a_glb_export_reads_back_with_its_names_and_triangles() {
    let overrides = Overrides {
        meshing: Some(MeshingMode::Uniform),
        element_size: Some(0.25),
        ..Default::default()
    };
    let scene = Scene::load_with(&corpus("room.glb"), &overrides).unwrap();
    let solved = diffusor::pipeline::solve(&scene, |_| true).unwrap();
    let metering = solved.meter(&scene).unwrap();
    let lit = ExportMesh::new(
        &scene,
        &solved.mesh,
        &solved.solution,
        ColorMode::Display,
        Some(&metering),
    )
    .unwrap();
    let out = std::env::temp_dir().join(format!("diffusor-roundtrip-{}.glb", std::process::id()));
    lit.write(&out).unwrap();
    let back = Scene::load(&out).unwrap();
    std::fs::remove_file(&out).unwrap();
    let exported: Vec<(&str, usize)> = lit
        .objects
        .iter()
        .map(|o| (o.name.as_str(), o.triangles.len()))
        .collect();
    let read: Vec<(&str, usize)> = back
        .objects
        .iter()
        .map(|o| (o.name.as_str(), o.faces.len()))
        .collect();
    assert_eq!(read, exported);
    let names: Vec<&str> = exported.iter().map(|(n, _)| *n).collect();
    assert_eq!(names, ["Floor", "Lamp", "Wall"]);
    // The export is the element mesh, finer than the 2 input triangles.
    assert!(exported[0].1 > 2, "{exported:?}");
    // The lighting is in COLOR_0; the one material is white, which reads
    // back clamped (and says so).
    assert_eq!(back.materials.len(), 1);
    assert!(back.materials[0].name.contains("lit vertex colours"));
    assert!(
        back.warnings
            .iter()
            .any(|w| w.kind == WarningKind::ReflectanceClamped)
    );
}

/// A deterministic stand-in for the `scene_gltf` fuzz target (fuzz/): every
/// truncation of the corpus GLB and three replacements of each of its bytes
/// (0, 0xFF, the low bit flipped), each loaded as the target loads it. Each
/// must load (and mesh) or be refused naming the file; none may panic.
#[test]
fn mutated_glb_files_are_refused_or_loaded_never_a_panic() {
    let original = std::fs::read(corpus("room.glb")).unwrap();
    let dir = std::env::temp_dir().join(format!("diffusor-gltf-mutants-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("mutant.glb");
    let mut loaded = 0;
    let mut mutants: Vec<Vec<u8>> = (0..original.len())
        .map(|n| original[..n].to_vec())
        .collect();
    for i in 0..original.len() {
        for b in [0u8, 0xFF, original[i] ^ 1] {
            let mut m = original.clone();
            m[i] = b;
            mutants.push(m);
        }
    }
    for m in &mutants {
        std::fs::write(&path, m).unwrap();
        match Scene::load(&path) {
            Ok(mut s) => {
                loaded += 1;
                let (lo, hi) = s.bounds();
                s.element_size = s.element_size.max((hi - lo).length() / 20.0);
                let _ = diffusor::mesh::Mesh::build(&s, s.element_size);
            }
            Err(e) => assert!(e.to_string().contains("mutant.glb"), "{e}"),
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
    // Bytes of the PNG, of unused padding and of most numbers change nothing
    // fatal: some mutants must load, or the test would exercise only the refusal.
    assert!(loaded > 100, "{loaded} of {} mutants loaded", mutants.len());
}

/// `diffusor solve model.glb --export lit.glb` is a round trip that keeps the
/// node names and the mesh names: lit.glb, read back with the gltf crate,
/// has room.glb's nodes with meshes, in order, each node named as it was and
/// its mesh named as its mesh was (FloorMesh, not Floor).
#[test]
fn solve_export_round_trip_keeps_node_and_mesh_names() {
    let names = |path: &Path| -> Vec<(String, String)> {
        // The JSON alone: the names are all this reads.
        let document = gltf::Gltf::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        document
            .nodes()
            .filter_map(|n| {
                let mesh = n.mesh()?;
                Some((n.name()?.to_owned(), mesh.name()?.to_owned()))
            })
            .collect()
    };
    let input = corpus("room.glb");
    let out = std::env::temp_dir().join(format!("diffusor-names-{}.glb", std::process::id()));
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .arg("solve")
        .arg(&input)
        .args(["--meshing", "uniform", "--element-size", "0.25", "--export"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let before = names(&input);
    let after = names(&out);
    std::fs::remove_file(&out).unwrap();
    let expected: Vec<(String, String)> = [
        ("Floor", "FloorMesh"),
        ("Lamp", "LampMesh"),
        ("Wall", "WallMesh"),
    ]
    .map(|(n, m)| (n.to_owned(), m.to_owned()))
    .into();
    assert_eq!(before, expected, "the corpus model's names");
    assert_eq!(after, before);
}

/// A glTF material with `doubleSided: true` is two-sided: its faces are
/// meshed as back-to-back twins, the others stay one-sided.
#[test]
fn a_double_sided_gltf_material_imports_as_two_sided() {
    let scene = load_edited("double-sided", |j| {
        j["materials"][0]["doubleSided"] = true.into();
    })
    .unwrap();
    let floor = scene.objects.iter().find(|o| o.name == "Floor").unwrap();
    assert!(scene.materials[floor.faces[0].material].two_sided);
    assert!(
        scene.materials[floor.faces[0].material]
            .name
            .ends_with("/checker")
    );
    let mesh = diffusor::mesh::Mesh::build(&scene, 0.5).unwrap();
    use diffusor::mesh::Side;
    let mut sides: Vec<(String, Side)> = mesh
        .patches
        .iter()
        .map(|p| (scene.objects[p.object as usize].name.clone(), p.side))
        .collect();
    sides.dedup();
    let expected: Vec<(String, Side)> = [
        ("Floor", Side::Front),
        ("Floor", Side::Back),
        ("Floor", Side::Front),
        ("Floor", Side::Back),
        ("Lamp", Side::OneSided),
        ("Wall", Side::OneSided),
    ]
    .map(|(n, s)| (n.to_owned(), s))
    .into();
    assert_eq!(sides, expected);
    // Without the flag every face is one-sided.
    let plain = Scene::load(&corpus("room.gltf")).unwrap();
    assert!(plain.materials.iter().all(|m| !m.two_sided));
}
