//! 11. Bad numbers and missing inputs: each is an error that names the file,
//!     line or object (the command line turns it into a non-zero exit; that part
//!     is tested with the CLI).

use crate::common::stability_path;
use diffusor::Error;
use diffusor::scene::{Scene, parse_ron};
use std::path::Path;

fn from_text(text: &str) -> Result<Scene, Error> {
    let desc = parse_ron(text, Path::new("bad.ron"))?;
    Scene::from_desc(desc, Path::new("bad.ron"), &stability_path("bad"))
}

fn scene_with(material: &str, shape: &str) -> String {
    format!(
        r#"(
        materials: {{ "m": {material} }},
        objects: [ (name: "thing", shape: {shape}, material: "m") ],
    )"#
    )
}

const QUAD: &str = "Quad([(0,0,0), (1,0,0), (1,1,0), (0,1,0)])";
const GREY: &str = "(reflectance: (0.5, 0.5, 0.5), emission: (1, 1, 1))";

fn expect_err(what: &str, r: Result<Scene, Error>, needles: &[&str]) {
    let e = r
        .err()
        .unwrap_or_else(|| panic!("{what}: accepted"))
        .to_string();
    println!("{what}: {e}");
    for n in needles {
        assert!(e.contains(n), "{what}: '{e}' lacks '{n}'");
    }
}

#[test]
fn bad_numbers_are_named() {
    expect_err(
        "NaN coordinate in RON",
        from_text(&scene_with(
            GREY,
            "Quad([(0,0,0), (1,0,0), (1,NaN,0), (0,1,0)])",
        )),
        &["object 'thing' face 1", "NaN"],
    );
    expect_err(
        "infinite coordinate in RON",
        from_text(&scene_with(
            GREY,
            "Quad([(0,0,0), (1,0,0), (1,inf,0), (0,1,0)])",
        )),
        &["object 'thing' face 1", "infinite"],
    );
    expect_err(
        "overflow after the transform",
        from_text(&scene_with(GREY, QUAD).replace(
            "material: \"m\"",
            "material: \"m\", transform: (scale: 1e38, translate: (3e38, 0, 0))",
        )),
        &["object 'thing' face 1", "overflows"],
    );
    for (rho, channel) in [
        ("(1.0, 0.5, 0.5)", "red"),
        ("(0.5, -0.1, 0.5)", "green"),
        ("(0.5, 0.5, 1.5)", "blue"),
    ] {
        expect_err(
            "reflectance outside [0, 1)",
            from_text(&scene_with(&format!("(reflectance: {rho})"), QUAD)),
            &["material 'm'", channel, "outside [0, 1)"],
        );
    }
    expect_err(
        "negative emission",
        from_text(&scene_with(
            "(reflectance: (0.5, 0.5, 0.5), emission: (1, -2, 1))",
            QUAD,
        )),
        &["material 'm'", "green emission -2"],
    );
    expect_err(
        "NaN emission",
        from_text(&scene_with(
            "(reflectance: (0.5, 0.5, 0.5), emission: (NaN, 1, 1))",
            QUAD,
        )),
        &["material 'm'", "red emission NaN"],
    );
    expect_err(
        "NaN coordinate in an OBJ",
        from_text(&scene_with(GREY, "Obj(\"nan.obj\")")),
        // The OBJ pre-scan names the file and the line of the bad vertex.
        &["nan.obj:5:", "NaN"],
    );
    expect_err(
        "infinite coordinate in an OBJ",
        from_text(&scene_with(GREY, "Obj(\"inf.obj\")")),
        &["inf.obj:", "infinite"],
    );
}

#[test]
fn empty_and_missing_inputs_are_named() {
    expect_err(
        "no objects",
        from_text("(objects: [])"),
        &["bad.ron", "no objects"],
    );
    expect_err(
        "OBJ without faces",
        from_text(&scene_with(GREY, "Obj(\"empty.obj\")")),
        &["empty.obj", "no faces"],
    );
    expect_err(
        "missing OBJ",
        Scene::load(&stability_path("bad/missing-obj.ron")),
        &["no-such-chair.obj", "no such OBJ file"],
    );
    // A missing MTL (a third-party file's problem, issue 15) gives the default
    // grey with a warning naming the OBJ when its materials are needed...
    let s = from_text(r#"(objects: [ (name: "thing", shape: Obj("missing-mtl.obj")) ])"#)
        .expect("a missing MTL is forgiven");
    assert!(
        s.warnings
            .iter()
            .any(|w| w.kind == diffusor::scene::WarningKind::MissingMtl
                && w.file.ends_with("missing-mtl.obj")),
        "{:?}",
        s.warnings
    );
    // ...and no warning at all when the object's `material` replaces them.
    let s = from_text(&scene_with(GREY, "Obj(\"missing-mtl.obj\")")).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    match Scene::load(&stability_path("bad/unknown-field.ron")) {
        Err(e @ Error::SceneSyntax { line, .. }) => {
            println!("unknown field: {e}");
            assert_eq!(line, 7);
            assert!(
                e.to_string().contains("unknown-field.ron:7:") && e.to_string().contains("residul"),
                "{e}"
            );
        }
        other => panic!("unknown field: {other:?}"),
    }
    // A mesh whose every face is degenerate is refused by the mesher.
    let s = from_text(&scene_with(GREY, "Polygon([(0,0,0), (1,0,0), (2,0,0)])")).unwrap();
    let e = diffusor::mesh::Mesh::build(&s, 0.1)
        .err()
        .unwrap()
        .to_string();
    println!("all faces degenerate: {e}");
    assert!(e.contains("no usable faces"), "{e}");
}
