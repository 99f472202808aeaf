//! `diffusor render --camera-path`: numbered frames from one saved solution,
//! the same bytes for the same path, per-frame metering in the report, and
//! errors that name the path file.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A lit box seen from outside through its open front (as the Cornell box).
const SCENE: &str = r#"(
    materials: {
        "white": (reflectance: (0.7, 0.7, 0.7)),
        "red": (reflectance: (0.6, 0.1, 0.1)),
        "lamp": (reflectance: (0, 0, 0), emission: (10, 10, 10)),
    },
    objects: [
        (name: "floor", material: "white", shape: Quad([(1, 0, 0), (0, 0, 0), (0, 0, 1), (1, 0, 1)])),
        (name: "back", material: "white", shape: Quad([(1, 0, 1), (0, 0, 1), (0, 1, 1), (1, 1, 1)])),
        (name: "left", material: "red", shape: Quad([(1, 0, 0), (1, 0, 1), (1, 1, 1), (1, 1, 0)])),
        (name: "lamp", material: "lamp", shape: Quad([(0.6, 0.99, 0.4), (0.6, 0.99, 0.6), (0.4, 0.99, 0.6), (0.4, 0.99, 0.4)])),
    ],
    camera: (eye: (0.5, 0.5, -1.5), target: (0.5, 0.5, 0.5), fov_y_degrees: 40, width: 24, height: 24),
    mesh: (element_size: 0.25, meshing: Uniform),
    solver: (residual: 0.01),
)"#;

/// 20 frames: in towards the box, then a turn to the red wall.
const PATH: &str = r#"(
    frames: 20,
    keys: [
        (eye: (0.5, 0.5, -1.5), target: (0.5, 0.5, 0.5)),
        (eye: (0.5, 0.5, -0.5), target: (0.5, 0.4, 0.5)),
        (eye: (0.4, 0.5, 0.2), target: (1.0, 0.5, 0.6), fov_y_degrees: 60),
    ],
)"#;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("diffusor-camera-path-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn diffusor(args: &[&Path]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .args(args)
        .output()
        .unwrap()
}

fn p(s: &str) -> &Path {
    Path::new(s)
}

#[test]
fn a_camera_path_renders_numbered_frames_from_one_solution() {
    // Its own subfolder: tests run in parallel, and removing the shared
    // folder would pull it from under the others.
    let d = dir().join("frames");
    std::fs::create_dir_all(&d).unwrap();
    let (scene, path, solution) = (
        d.join("box.ron"),
        d.join("path.ron"),
        d.join("box.solution"),
    );
    std::fs::write(&scene, SCENE).unwrap();
    std::fs::write(&path, PATH).unwrap();
    let run = diffusor(&[p("solve"), &scene, p("--save"), &solution, p("-q")]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );

    let render = |out: &Path, report: &Path, extra: &[&Path]| {
        let mut args = vec![
            p("render"),
            &scene,
            p("--solution"),
            &solution,
            p("--camera-path"),
            &path,
        ];
        args.extend_from_slice(&[p("-o"), out, p("--report"), report]);
        args.extend_from_slice(extra);
        let run = diffusor(&args);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        String::from_utf8_lossy(&run.stderr).into_owned()
    };
    let stderr = render(&d.join("walk.png"), &d.join("walk.json"), &[]);
    assert!(stderr.contains("walkthrough: 20 frames"), "{stderr}");
    for f in 0..20 {
        let frame = d.join(format!("walk-{f:04}.png"));
        let img = image::open(&frame).unwrap_or_else(|e| panic!("{}: {e}", frame.display()));
        assert_eq!((img.width(), img.height()), (24, 24));
    }
    assert!(!d.join("walk-0020.png").exists());
    // The first and last frames are the first and last keys: different views.
    let bytes = |name: &str| std::fs::read(d.join(name)).unwrap();
    assert_ne!(bytes("walk-0000.png"), bytes("walk-0019.png"));

    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("walk.json")).unwrap()).unwrap();
    let frames = report["frame"].as_array().unwrap();
    assert_eq!(frames.len(), 20);
    let m: Vec<f64> = frames.iter().map(|f| f["m"].as_f64().unwrap()).collect();
    assert!(m.iter().all(|&x| x.is_finite() && x > 0.0), "{m:?}");
    // Unsmoothed, each frame is shown with its own m.
    for f in frames {
        assert_eq!(f["m"], f["m_shown"]);
    }
    let cv = report["cv_m"].as_f64().unwrap();
    assert!(cv > 0.0 && cv.is_finite(), "{cv}");

    // Smoothed: the same frames' own m, a steadier m shown, and the same
    // bytes for the same path rendered again.
    render(
        &d.join("smooth.png"),
        &d.join("smooth.json"),
        &[p("--smooth-metering"), p("3")],
    );
    render(
        &d.join("again.png"),
        &d.join("again.json"),
        &[p("--smooth-metering"), p("3")],
    );
    let smooth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("smooth.json")).unwrap()).unwrap();
    assert_eq!(smooth["cv_m"], report["cv_m"]);
    let cv_shown = smooth["cv_m_shown"].as_f64().unwrap();
    assert!(cv_shown < cv, "smoothed {cv_shown} vs {cv}");
    for f in 0..20 {
        assert_eq!(
            bytes(&format!("smooth-{f:04}.png")),
            bytes(&format!("again-{f:04}.png"))
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_bad_camera_path_is_an_error_naming_the_file() {
    let d = dir().join("bad");
    std::fs::create_dir_all(&d).unwrap();
    let (scene, path) = (d.join("box.ron"), d.join("path.ron"));
    std::fs::write(&scene, SCENE).unwrap();
    std::fs::write(
        &path,
        "(\n  keys: [(eye: (0, 0, 0), target: (0, 0, 1), fov: 30)],\n)",
    )
    .unwrap();
    let out = d.join("walk.png");
    let run = diffusor(&[
        p("render"),
        &scene,
        p("--camera-path"),
        &path,
        p("-o"),
        &out,
    ]);
    assert_eq!(run.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains(&format!("{}:2:", path.display())),
        "{stderr}"
    );
    assert!(!d.join("walk-0000.png").exists());

    std::fs::write(&path, "(keys: [(eye: (0, 0, 0), target: (0, 0, 0))])").unwrap();
    let run = diffusor(&[
        p("render"),
        &scene,
        p("--camera-path"),
        &path,
        p("-o"),
        &out,
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains(&path.display().to_string()) && stderr.contains("key 1"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}
