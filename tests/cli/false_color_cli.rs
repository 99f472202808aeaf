//! `render --false-color` and `solve --colors false-color` from the command
//! line: a PNG widened by its legend, an export, and bad flags refused with
//! exit 1 naming the flag before anything is solved.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A black floor under a point light, photometric (lux), cheap to solve.
const SCENE: &str = r#"(
    units: Photometric,
    materials: { "black": (reflectance: (0, 0, 0)) },
    objects: [
        (name: "floor", material: "black", shape: Quad([(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)])),
    ],
    lights: [Point(position: (0, 1, 0), intensity: (683, 683, 683))],
    camera: (eye: (0, 3, 0.01), target: (0, 0, 0), fov_y_degrees: 60, width: 200, height: 180),
    mesh: (element_size: 0.25, meshing: Uniform),
)"#;

fn setup(test: &str) -> (PathBuf, PathBuf) {
    let d = std::env::temp_dir().join(format!("diffusor-fc-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let scene = d.join("floor.ron");
    std::fs::write(&scene, SCENE).unwrap();
    (d, scene)
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .args(args)
        .output()
        .unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A false-colour render is the view widened by the legend (its layout for
/// 180 px), and says its mapping; a glb export takes the same flags.
#[test]
fn render_and_export_in_false_color() {
    let (d, scene) = setup("ok");
    let png = d.join("fc.png");
    let out = run(&[
        "render",
        s(&scene),
        "-o",
        s(&png),
        "--false-color",
        "illuminance",
        "--scale",
        "log",
        "--isolines",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("false colour: illuminance in lx, log scale"),
        "{stderr}"
    );
    let img = image::open(&png).unwrap().to_rgb8();
    let legend = diffusor::view::false_color::LegendLayout::for_height(180).width;
    assert_eq!((img.width(), img.height()), (200 + legend, 180));

    let glb = d.join("fc.glb");
    let out = run(&[
        "solve",
        s(&scene),
        "--export",
        s(&glb),
        "--colors",
        "false-color",
        "--false-color",
        "luminance",
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let gltf = gltf::Gltf::from_slice(&std::fs::read(&glb).unwrap()).unwrap();
    let extras = gltf.document.as_json().asset.extras.as_ref().unwrap().get();
    // A black floor has no luminance: the default range falls back to 0..1.
    assert!(extras.contains(r#""quantity":"luminance""#), "{extras}");
    assert!(extras.contains(r#""unit":"cd/m²""#), "{extras}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// Each bad flag exits 1 with a message naming it, and writes nothing.
#[test]
fn bad_false_color_flags_exit_1_naming_the_flag() {
    let (d, scene) = setup("bad");
    let png = d.join("x.png");
    let cases: [(&[&str], &str); 7] = [
        (
            &["--false-color", "illuminance", "--range", "5..1"],
            "--range",
        ),
        (
            &["--false-color", "illuminance", "--range", "a..2"],
            "--range",
        ),
        (
            &["--false-color", "illuminance", "--range", "12"],
            "--range",
        ),
        (
            &[
                "--false-color",
                "luminance",
                "--scale",
                "log",
                "--range",
                "0..10",
            ],
            "--range",
        ),
        (&["--scale", "log"], "--scale"),
        (&["--range", "0..1"], "--range"),
        (&["--isolines"], "--isolines"),
    ];
    let mut checked = 0;
    for (flags, name) in cases {
        let mut args = vec!["render", s(&scene), "-o", s(&png)];
        args.extend_from_slice(flags);
        let out = run(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{flags:?}: {stderr}");
        assert!(stderr.contains(name), "{flags:?}: {stderr}");
        assert!(!png.exists(), "{flags:?} wrote a file");
        checked += 1;
    }
    assert_eq!(checked, 7);
    let glb = d.join("x.glb");
    let out = run(&[
        "solve",
        s(&scene),
        "--export",
        s(&glb),
        "--colors",
        "false-color",
        "--range",
        "3..2",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--range"));
    let out = run(&["solve", s(&scene), "--export", s(&glb), "--scale", "log"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--colors false-color"));
    assert!(!glb.exists());
    std::fs::remove_dir_all(&d).unwrap();
}
