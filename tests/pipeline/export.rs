//! Exports read back by independent readers (the `gltf` crate, a PLY parser
//! written here, tobj), and saved solutions re-rendered.
//!
//! Expected values come from the library's own definitions — `Solution::radiance`,
//! `Solution::shown_irradiance`, `Metering::display`, `color::srgb_encode` —
//! never from the exporters, so a writer that scrambled, reordered or re-encoded
//! a value fails.

use diffusor::color::srgb_encode;
use diffusor::display_mapping::Mapping;
use diffusor::export::{ColorMode, ExportMesh};
use diffusor::mesh::Mesh;
use diffusor::pipeline::{self, Solved};
use diffusor::scene::Scene;
use diffusor::{solution_file, view};
use glam::Vec3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A closed room with a ceiling light, and inside it a floating triangle (its
/// top row of elements collapses to one triangle each) and a small block.
const ROOM: &str = r#"(
    materials: {
        "white": (reflectance: (0.7, 0.7, 0.7)),
        "red": (reflectance: (0.6, 0.1, 0.1)),
        "lamp": (reflectance: (0.5, 0.5, 0.5), emission: (8.0, 7.0, 5.0)),
    },
    objects: [
        (name: "room", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: true), material: "white"),
        (name: "lamp", shape: Quad([(0.4, 0.99, 0.4), (0.6, 0.99, 0.4), (0.6, 0.99, 0.6), (0.4, 0.99, 0.6)]),
         material: "lamp"),
        (name: "sail triangle", shape: Polygon([(0.2, 0.3, 0.5), (0.5, 0.3, 0.5), (0.3, 0.6, 0.5)]),
         material: "red"),
        (name: "block", shape: Box(min: (0.6, 0, 0.2), max: (0.8, 0.25, 0.4)), material: "red"),
    ],
    camera: (eye: (0.5, 0.5, 0.95), target: (0.5, 0.45, 0.0), fov_y_degrees: 80,
             width: 48, height: 40),
    mesh: (element_size: 0.125),
    solver: (residual: 0.01, max_shots: 300, seed: 3),
)"#;

/// A fresh directory for one test.
fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("diffusor-export-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes the scene text into `dir` and loads it.
fn load(dir: &Path, text: &str) -> (PathBuf, Scene) {
    let path = dir.join("room.ron");
    std::fs::write(&path, text).unwrap();
    let scene = Scene::load(&path).unwrap();
    (path, scene)
}

fn solved(dir: &Path) -> (Scene, Solved) {
    let (_, scene) = load(dir, ROOM);
    let solved = pipeline::solve(&scene, |_| true).unwrap();
    (scene, solved)
}

fn radiance(mesh: &Mesh, solved: &Solved) -> Vec<Vec3> {
    (0..mesh.vertices.len())
        .map(|v| solved.solution.radiance(mesh, v))
        .collect()
}

/// Triangles per scene object (by name), as the view draws them.
fn expected_triangles(scene: &Scene, mesh: &Mesh) -> HashMap<String, usize> {
    let mut out = HashMap::new();
    for e in &mesh.elements {
        let patch = &mesh.patches[mesh.pieces[e.piece as usize].patch as usize];
        *out.entry(scene.objects[patch.object as usize].name.clone())
            .or_insert(0) += e.triangles().as_slice().len();
    }
    out
}

fn assert_vec3_eq(got: [f32; 3], want: Vec3, what: &str) {
    assert_eq!(got, want.to_array(), "{what}");
}

/// One mesh of a glTF document as read back.
struct GltfMesh {
    name: String,
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    colors: Vec<[f32; 3]>,
    /// The application-specific attribute `raw` names, if asked for.
    raw: Option<Vec<[f32; 3]>>,
    indices: Vec<u32>,
}

fn read_gltf(document: &gltf::Document, buffer: &[u8], raw: Option<&str>) -> Vec<GltfMesh> {
    document
        .meshes()
        .map(|m| {
            let primitives: Vec<_> = m.primitives().collect();
            assert_eq!(primitives.len(), 1);
            let p = &primitives[0];
            let r = p.reader(|_| Some(buffer));
            GltfMesh {
                name: m.name().unwrap().to_owned(),
                positions: r.read_positions().unwrap().collect(),
                normals: r.read_normals().unwrap().collect(),
                colors: r.read_colors(0).unwrap().into_rgb_f32().collect(),
                raw: raw.map(|name| {
                    let semantic = gltf::Semantic::Extras(name.to_owned());
                    let accessor = p.get(&semantic).expect("raw attribute");
                    gltf::accessor::Iter::<[f32; 3]>::new(accessor, |_| Some(buffer))
                        .unwrap()
                        .collect()
                }),
                indices: r.read_indices().unwrap().into_u32().collect(),
            }
        })
        .collect()
}

/// Checks meshes read back against the solution: every vertex once, in object
/// order, with its position, normal, display colour and (if read) raw value;
/// triangles per object.
fn check_gltf_meshes(
    scene: &Scene,
    solved: &Solved,
    meshes: &[GltfMesh],
    display: &dyn Fn(usize) -> Vec3,
    raw: &dyn Fn(usize) -> Vec3,
) {
    let mesh = &solved.mesh;
    let triangles = expected_triangles(scene, mesh);
    let mut v = 0;
    for m in meshes {
        let (name, positions, indices) = (&m.name, &m.positions, &m.indices);
        assert_eq!(indices.len() % 3, 0);
        assert_eq!(indices.len() / 3, triangles[name], "{name}");
        assert!(indices.iter().all(|&i| (i as usize) < positions.len()));
        for k in 0..positions.len() {
            let vertex = &mesh.vertices[v + k];
            let object = mesh.patches[mesh.pieces[vertex.piece as usize].patch as usize].object;
            assert_eq!(&scene.objects[object as usize].name, name);
            assert_vec3_eq(positions[k], vertex.position, "position");
            assert_vec3_eq(
                m.normals[k],
                mesh.pieces[vertex.piece as usize].normal,
                "normal",
            );
            assert_vec3_eq(m.colors[k], display(v + k), "colour");
            if let Some(values) = &m.raw {
                assert_vec3_eq(values[k], raw(v + k), "raw value");
            }
        }
        v += positions.len();
    }
    assert_eq!(v, mesh.vertices.len(), "every vertex exported once");
    assert_eq!(meshes.len(), scene.objects.len());
}

#[test]
fn glb_round_trips_through_the_gltf_crate() {
    let dir = temp_dir("glb");
    let (scene, solved) = solved(&dir);
    let metering = solved.meter(&scene).unwrap();
    let lit = ExportMesh::new(
        &scene,
        &solved.mesh,
        &solved.solution,
        ColorMode::Display,
        Some(&metering),
    )
    .unwrap();
    let path = dir.join("lit.glb");
    assert_eq!(lit.write(&path).unwrap(), vec![path.clone()]);

    let gltf = gltf::Gltf::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let blob = gltf.blob.as_deref().unwrap();
    let meshes = read_gltf(&gltf.document, blob, None);
    let l = radiance(&solved.mesh, &solved);
    let display = |v: usize| Mapping::incident(&metering).display(l[v]);
    check_gltf_meshes(&scene, &solved, &meshes, &display, &|_| unreachable!());
    // The metered colours are neither all black nor all clipped to white.
    let shades: std::collections::BTreeSet<_> =
        (0..l.len()).map(|v| display(v).x.to_bits()).collect();
    assert!(shades.len() > 10, "{} distinct red values", shades.len());
    // Nodes name their objects; the metadata says what the colours are.
    let names: Vec<_> = gltf.document.nodes().map(|n| n.name().unwrap()).collect();
    assert_eq!(names, ["room", "lamp", "sail triangle", "block"]);
    let extras = gltf.document.as_json().asset.extras.as_ref().unwrap().get();
    assert!(extras.contains(r#""colors":"display""#), "{extras}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn gltf_with_bin_carries_raw_radiance_and_irradiance() {
    let dir = temp_dir("gltf");
    let (scene, solved) = solved(&dir);
    let l = radiance(&solved.mesh, &solved);
    let metering = solved.meter(&scene).unwrap();
    for (mode, unit, attribute) in [
        (ColorMode::Radiance, "W·sr⁻¹·m⁻²", "RADIANCE"),
        (ColorMode::Irradiance, "W·m⁻²", "IRRADIANCE"),
    ] {
        // COLOR_0 must stay in [0, 1], so it needs the metering whatever the mode.
        let no_metering = ExportMesh::new(&scene, &solved.mesh, &solved.solution, mode, None)
            .unwrap()
            .write(&dir.join("unmetered.gltf"))
            .unwrap_err();
        assert!(no_metering.to_string().contains("unmetered.gltf"));
        assert!(!dir.join("unmetered.gltf").exists());
        let lit = ExportMesh::new(
            &scene,
            &solved.mesh,
            &solved.solution,
            mode,
            Some(&metering),
        )
        .unwrap();
        let path = dir.join(format!("lit {}.gltf", mode.name()));
        let written = lit.write(&path).unwrap();
        assert_eq!(written[1], dir.join(format!("lit {}.bin", mode.name())));

        let gltf = gltf::Gltf::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        let buffer = gltf.document.buffers().next().unwrap();
        let gltf::buffer::Source::Uri(uri) = buffer.source() else {
            panic!("external buffer expected")
        };
        assert_eq!(uri, format!("lit%20{}.bin", mode.name()));
        let bin = std::fs::read(&written[1]).unwrap();
        assert_eq!(bin.len(), buffer.length());
        let meshes = read_gltf(&gltf.document, &bin, Some(attribute));
        let expected = |v: usize| match mode {
            ColorMode::Radiance => l[v],
            _ => solved.solution.shown_irradiance(v),
        };
        let display = |v: usize| Mapping::incident(&metering).display(l[v]);
        check_gltf_meshes(&scene, &solved, &meshes, &display, &expected);
        // Raw values are unclipped: the lamp's radiance (8 W·sr⁻¹·m⁻² red) is
        // far beyond display white.
        assert!(
            mode != ColorMode::Radiance
                || meshes
                    .iter()
                    .flat_map(|m| m.raw.as_ref().unwrap())
                    .any(|c| c[0] > 1.0)
        );
        let extras = gltf.document.as_json().asset.extras.as_ref().unwrap().get();
        assert!(extras.contains(unit), "{extras}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A minimal binary little-endian PLY reader: the header's elements and
/// properties, then each vertex's properties by name and the faces' index lists.
struct Ply {
    comments: Vec<String>,
    vertex_properties: Vec<(String, String)>,
    vertices: Vec<HashMap<String, f64>>,
    faces: Vec<Vec<u32>>,
}

fn read_ply(bytes: &[u8]) -> Ply {
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .expect("end_header")
        + 11;
    let header = std::str::from_utf8(&bytes[..end]).unwrap();
    let mut lines = header.lines();
    assert_eq!(lines.next(), Some("ply"));
    assert_eq!(lines.next(), Some("format binary_little_endian 1.0"));
    let (mut comments, mut props) = (Vec::new(), Vec::new());
    let (mut nv, mut nf, mut current) = (0, 0, "");
    for line in lines {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["comment", ..] => comments.push(line["comment ".len()..].to_owned()),
            ["element", "vertex", n] => (nv, current) = (n.parse().unwrap(), "vertex"),
            ["element", "face", n] => (nf, current) = (n.parse().unwrap(), "face"),
            ["property", "list", "uchar", "uint", "vertex_indices"] => assert_eq!(current, "face"),
            ["property", ty, name] => {
                assert_eq!(current, "vertex");
                props.push((ty.to_string(), name.to_string()));
            }
            ["end_header"] => {}
            other => panic!("unexpected header line {other:?}"),
        }
    }
    let mut at = end;
    let mut take = |n: usize| {
        let s = &bytes[at..at + n];
        at += n;
        s
    };
    let mut vertices = Vec::new();
    for _ in 0..nv {
        let mut v = HashMap::new();
        for (ty, name) in &props {
            let value = match ty.as_str() {
                "float" => f32::from_le_bytes(take(4).try_into().unwrap()) as f64,
                "uchar" => take(1)[0] as f64,
                other => panic!("type {other}"),
            };
            v.insert(name.clone(), value);
        }
        vertices.push(v);
    }
    let mut faces = Vec::new();
    for _ in 0..nf {
        let n = take(1)[0] as usize;
        faces.push(
            (0..n)
                .map(|_| u32::from_le_bytes(take(4).try_into().unwrap()))
                .collect(),
        );
    }
    assert_eq!(at, bytes.len(), "no bytes after the faces");
    Ply {
        comments,
        vertex_properties: props,
        vertices,
        faces,
    }
}

#[test]
fn ply_round_trips_display_bytes_and_raw_floats() {
    let dir = temp_dir("ply");
    let (scene, solved) = solved(&dir);
    let mesh = &solved.mesh;
    let metering = solved.meter(&scene).unwrap();
    let l = radiance(mesh, &solved);
    for mode in [ColorMode::Display, ColorMode::Irradiance] {
        let lit = ExportMesh::new(&scene, mesh, &solved.solution, mode, Some(&metering)).unwrap();
        let path = dir.join(format!("lit-{}.ply", mode.name()));
        lit.write(&path).unwrap();
        let ply = read_ply(&std::fs::read(&path).unwrap());
        assert_eq!(ply.vertices.len(), mesh.vertices.len());
        let raw = mode == ColorMode::Irradiance;
        assert_eq!(ply.vertex_properties.len(), if raw { 12 } else { 9 });
        for (v, p) in ply.vertices.iter().enumerate() {
            let pos = mesh.vertices[v].position;
            assert_eq!([p["x"], p["y"], p["z"]], pos.as_dvec3().to_array());
            let want = Mapping::incident(&metering)
                .display(l[v])
                .to_array()
                .map(|c| srgb_encode(c) * 255.0);
            for (name, w) in ["red", "green", "blue"].iter().zip(want) {
                assert!(
                    (p[*name] - w as f64).abs() <= 1.0,
                    "{name}: {} vs {w}",
                    p[*name]
                );
            }
            if raw {
                let e = solved.solution.shown_irradiance(v).as_dvec3().to_array();
                assert_eq!(
                    [
                        p["irradiance_red"],
                        p["irradiance_green"],
                        p["irradiance_blue"]
                    ],
                    e
                );
            }
        }
        let triangles: usize = expected_triangles(&scene, mesh).values().sum();
        assert_eq!(ply.faces.len(), triangles);
        assert!(
            ply.faces
                .iter()
                .all(|f| f.len() == 3 && f.iter().all(|&i| (i as usize) < mesh.vertices.len()))
        );
        if raw {
            assert!(
                ply.comments.iter().any(|c| c.contains("W/m^2")),
                "{:?}",
                ply.comments
            );
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn obj_round_trips_through_tobj() {
    let dir = temp_dir("obj");
    let (scene, solved) = solved(&dir);
    let mesh = &solved.mesh;
    let metering = solved.meter(&scene).unwrap();
    let l = radiance(mesh, &solved);
    let lit = ExportMesh::new(
        &scene,
        mesh,
        &solved.solution,
        ColorMode::Display,
        Some(&metering),
    )
    .unwrap();
    let path = dir.join("lit.obj");
    lit.write(&path).unwrap();

    // In this scene no two vertices share both position and normal, so that
    // pair identifies a vertex in what tobj hands back.
    let key = |p: [f32; 3], n: [f32; 3]| (p.map(f32::to_bits), n.map(f32::to_bits));
    let mut by_key = HashMap::new();
    for (v, vertex) in mesh.vertices.iter().enumerate() {
        let n = mesh.pieces[vertex.piece as usize].normal;
        assert!(
            by_key
                .insert(key(vertex.position.to_array(), n.to_array()), v)
                .is_none()
        );
    }
    let (models, materials) = tobj::load_obj(
        &path,
        &tobj::LoadOptions {
            single_index: true,
            triangulate: false,
            ..Default::default()
        },
    )
    .unwrap();
    let materials = materials.unwrap();
    let mut seen = vec![false; mesh.vertices.len()];
    let mut triangles: HashMap<String, usize> = HashMap::new();
    for model in &models {
        let m = &model.mesh;
        *triangles.entry(model.name.clone()).or_insert(0) += m.indices.len() / 3;
        let material = &materials[m.material_id.unwrap()];
        for k in 0..m.positions.len() / 3 {
            let p = [0, 1, 2].map(|c| m.positions[3 * k + c]);
            let n = [0, 1, 2].map(|c| m.normals[3 * k + c]);
            let v = by_key[&key(p, n)];
            assert!(!seen[v], "vertex {v} twice");
            seen[v] = true;
            let want = Mapping::incident(&metering)
                .display(l[v])
                .to_array()
                .map(srgb_encode);
            let got = [0, 1, 2].map(|c| m.vertex_color[3 * k + c]);
            assert_eq!(got, want, "vertex {v}");
            let patch_material = {
                let piece = &mesh.pieces[mesh.vertices[v].piece as usize];
                &scene.materials[mesh.patches[piece.patch as usize].material as usize]
            };
            assert_eq!(material.name, patch_material.name);
            assert_eq!(
                material.diffuse.unwrap(),
                patch_material.reflectance.to_array()
            );
        }
    }
    assert!(seen.iter().all(|&s| s), "every vertex exported");
    assert_eq!(triangles, expected_triangles(&scene, mesh));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_saved_solution_renders_the_same_images_new_views_included() {
    let dir = temp_dir("saved");
    let (_, scene) = load(&dir, ROOM);
    let direct = pipeline::render(&scene, |_| true).unwrap();
    let saved = dir.join("room.solution");
    solution_file::save(&saved, &direct.mesh, &[&direct.solution]).unwrap();

    // Another view and image size of the same scene: the mesh is unchanged.
    let moved = ROOM
        .replace("eye: (0.5, 0.5, 0.95)", "eye: (0.9, 0.8, 0.9)")
        .replace("width: 48, height: 40", "width: 37, height: 29");
    for (name, text) in [("same", ROOM), ("moved", moved.as_str())] {
        let scene = Scene::load(&{
            let p = dir.join(format!("{name}.ron"));
            std::fs::write(&p, text).unwrap();
            p
        })
        .unwrap();
        let expected = pipeline::render(&scene, |_| true).unwrap();
        let prepared = pipeline::prepare(&scene).unwrap();
        let again = prepared
            .load_solution(&saved)
            .unwrap()
            .render(&scene)
            .unwrap();
        let (a, b) = (
            dir.join(format!("{name}-a.png")),
            dir.join(format!("{name}-b.png")),
        );
        view::write_png(&a, &expected.image, &expected.mapping).unwrap();
        view::write_png(&b, &again.image, &again.mapping).unwrap();
        assert_eq!(
            std::fs::read(&a).unwrap(),
            std::fs::read(&b).unwrap(),
            "{name}"
        );
        assert_eq!(again.solution.stats.shots, direct.solution.stats.shots);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn damaged_foreign_and_stale_solution_files_are_clear_errors() {
    let dir = temp_dir("damaged");
    let (_, scene) = load(&dir, ROOM);
    let solved = pipeline::solve(&scene, |_| true).unwrap();
    let good = solution_file::encode(&solved.mesh, &[&solved.solution]);
    let path = dir.join("s.bin");
    let name = path.display().to_string();
    let error_for = |bytes: &[u8], mesh: &Mesh| {
        std::fs::write(&path, bytes).unwrap();
        let e = solution_file::load(&path, mesh.clone())
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(&name), "{e}");
        e
    };
    let e = error_for(&good[..good.len() / 2], &solved.mesh);
    assert!(e.contains("truncated"), "{e}");
    let mut flipped = good.clone();
    flipped[good.len() / 2] ^= 1;
    let e = error_for(&flipped, &solved.mesh);
    assert!(e.contains("corrupted"), "{e}");
    let e = error_for(b"solid cube\nfacet normal 0 0 1\n", &solved.mesh);
    assert!(e.contains("not a diffusor solution file"), "{e}");

    // The scene changed since: finer elements, or a moved lamp.
    for changed in [
        ROOM.replace("element_size: 0.125", "element_size: 0.1"),
        ROOM.replace(
            "(0.4, 0.99, 0.4), (0.6, 0.99, 0.4)",
            "(0.4, 0.98, 0.4), (0.6, 0.98, 0.4)",
        )
        .replace(
            "(0.6, 0.99, 0.6), (0.4, 0.99, 0.6)",
            "(0.6, 0.98, 0.6), (0.4, 0.98, 0.6)",
        ),
    ] {
        assert_ne!(changed, ROOM);
        let (_, other) = load(&dir, &changed);
        let mesh = pipeline::prepare(&other).unwrap().mesh;
        let e = error_for(&good, &mesh);
        assert!(e.contains("does not belong to this scene"), "{e}");
    }
    let missing = solution_file::load(&dir.join("none.bin"), solved.mesh.clone()).unwrap_err();
    assert!(missing.to_string().contains("none.bin"), "{missing}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_command_line_solves_exports_saves_and_renders_the_saved_solution() {
    let dir = temp_dir("cli");
    let (scene_path, _) = load(&dir, ROOM);
    let exe = env!("CARGO_BIN_EXE_diffusor");
    let run = |args: &[&str]| {
        let out = Command::new(exe).args(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        (out.status.success(), stderr)
    };
    let p = |name: &str| dir.join(name).to_string_lossy().into_owned();
    let scene = scene_path.to_string_lossy().into_owned();
    let (ok, log) = run(&[
        "solve",
        &scene,
        "--export",
        &p("a.glb"),
        "--export",
        &p("a.ply"),
        "--export",
        &p("a.obj"),
        "--save",
        &p("s.bin"),
    ]);
    assert!(ok, "{log}");
    assert!(
        log.contains(" shots, ") && log.contains("metering: "),
        "{log}"
    );
    for f in ["a.glb", "a.ply", "a.obj", "a.mtl", "s.bin"] {
        assert!(dir.join(f).is_file(), "{f} missing; {log}");
    }
    // Solved with an export, the solution is the export's (the file leaves
    // the meshing and the cells to the output: adaptive, 64 cells, every
    // shot with all of them), and a render of it is the render of that
    // solve; `render` itself solves for its view, and a `solve --save`
    // without an export solves as it does.
    let render = |extra: &[&str], out: &str| {
        let (ok, log) = run(&[&["render", &scene, "-o", &p(out)], extra].concat());
        assert!(ok, "{log}");
        log
    };
    render(
        &[
            "--meshing",
            "adaptive",
            "--shooter-cells",
            "64",
            "--full-cells-share",
            "0",
        ],
        "as-exported.png",
    );
    let log = render(&["--solution", &p("s.bin")], "saved.png");
    assert!(log.contains("not re-solved"), "{log}");
    let png = |name: &str| std::fs::read(dir.join(name)).unwrap();
    assert_eq!(png("as-exported.png"), png("saved.png"));
    let (ok, log) = run(&["solve", &scene, "--save", &p("view.bin")]);
    assert!(ok, "{log}");
    render(&[], "direct.png");
    render(&["--solution", &p("view.bin")], "view.png");
    assert_eq!(png("direct.png"), png("view.png"));
    assert_ne!(png("direct.png"), png("saved.png"), "the two solves differ");

    // A bad export name fails before the solve, and writes nothing.
    let (ok, log) = run(&["solve", &scene, "--export", &p("a.fbx")]);
    assert!(!ok && log.contains("a.fbx"), "{log}");
    // A stale solution is refused with the file named.
    let (ok, log) = run(&[
        "render",
        &scene,
        "--element-size",
        "0.2",
        "--solution",
        &p("s.bin"),
        "-o",
        &p("stale.png"),
    ]);
    assert!(
        !ok && log.contains("s.bin") && log.contains("solve again"),
        "{log}"
    );
    assert!(!dir.join("stale.png").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--colors false-color` in a glb: COLOR_0 of every vertex is exactly the
/// colour map's linear colour of that vertex's illuminance (the same f32
/// values written and read, so equality), and the extras give the quantity,
/// unit, scale and range. Would catch colours interpolated or mapped from
/// another quantity, the vertex order lost, or the metadata missing.
#[test]
fn glb_false_colours_are_the_map_of_each_vertex_quantity() {
    use diffusor::false_color::{FalseColor, Quantity, Range, Scale};
    let dir = temp_dir("false-color");
    let (scene, solved) = solved(&dir);
    let values = Quantity::Illuminance.per_vertex(scene.units, &solved.mesh, &solved.solution);
    let max = values.iter().copied().fold(0.0, f32::max);
    let mapping = FalseColor::new(
        Quantity::Illuminance,
        scene.units,
        Scale::Log,
        Some(Range {
            low: max / 100.0,
            high: max,
        }),
        max,
        "--range",
    )
    .unwrap();
    let lit =
        ExportMesh::false_color(&scene, &solved.mesh, &solved.solution, &mapping, &values).unwrap();
    let path = dir.join("false.glb");
    lit.write(&path).unwrap();
    let gltf = gltf::Gltf::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let meshes = read_gltf(&gltf.document, gltf.blob.as_deref().unwrap(), None);
    let colour = |v: usize| mapping.linear(values[v]);
    check_gltf_meshes(&scene, &solved, &meshes, &colour, &|_| unreachable!());
    // The room spans more than the two decades: both end colours occur, and
    // so do colours between them.
    let distinct: std::collections::BTreeSet<_> =
        (0..values.len()).map(|v| mapping.srgb(values[v])).collect();
    assert!(distinct.len() > 10, "{} distinct colours", distinct.len());
    let extras = gltf.document.as_json().asset.extras.as_ref().unwrap().get();
    for needle in [
        r#""colors":"false_color""#,
        r#""quantity":"illuminance""#,
        r#""scale":"log""#,
    ] {
        assert!(extras.contains(needle), "{needle} in {extras}");
    }
    let extras: serde_json::Value = serde_json::from_str(extras).unwrap();
    let range = &extras["false_color"];
    // The range is f32, written widened to f64; serde_json's default parser
    // may read a 17-digit f64 back an ulp off (it is not correctly rounded
    // without its `float_roundtrip` feature), so compare at f32, the
    // precision the range has.
    let as_f32 = |v: &serde_json::Value| v.as_f64().map(|x| x as f32);
    assert_eq!(as_f32(&range["high"]), Some(max), "{extras}");
    assert_eq!(as_f32(&range["low"]), Some(max / 100.0), "{extras}");
    assert_eq!(range["unit"], "W/m²", "{extras}");
    // OBJ and PLY take the same colours (sRGB-encoded in their files).
    for other in ["false.obj", "false.ply"] {
        lit.write(&dir.join(other)).unwrap();
    }
    let obj = std::fs::read_to_string(dir.join("false.obj")).unwrap();
    assert!(
        obj.contains("# vertex colours: false colour (viridis)"),
        "OBJ header"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
