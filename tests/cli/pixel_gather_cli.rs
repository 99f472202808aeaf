//! `diffusor render --pixel-gather N`: the view gathered at every pixel, its
//! note in the report, and the flags it refuses.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn dir(name: &str) -> PathBuf {
    // One subfolder per test: tests run in parallel.
    let d = std::env::temp_dir()
        .join(format!("diffusor-pixel-gather-cli-{}", std::process::id()))
        .join(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn render(d: &Path, extra: &[&str]) -> Output {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.ron");
    Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(d.join("out.png"))
        .args(["--width", "16", "--height", "16", "--element-size", "0.2"])
        .args(["--meshing", "uniform", "-q"])
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn a_gathered_view_is_written_and_says_so_in_the_report() {
    let d = dir("written");
    let report = d.join("report.json");
    let out = render(
        &d,
        &["--pixel-gather", "16", "--report", report.to_str().unwrap()],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let png = image::open(d.join("out.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (16, 16));
    assert!(png.pixels().any(|p| p.0 != [0, 0, 0]), "a lit image");
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let notes = json["notes"].as_array().unwrap();
    assert!(
        notes.iter().any(|n| n
            .as_str()
            .unwrap()
            .contains("final gather at every pixel sample (16 indirect")),
        "{notes:?}"
    );
}

#[test]
fn a_gathered_view_refuses_no_rays_a_vertex_gather_and_false_colour() {
    let d = dir("refused");
    let zero = render(&d, &["--pixel-gather", "0"]);
    assert_eq!(zero.status.code(), Some(2), "usage error");
    let both = render(&d, &["--pixel-gather", "16", "--gather", "16"]);
    assert_eq!(both.status.code(), Some(2), "usage error");
    let false_colour = render(
        &d,
        &["--pixel-gather", "16", "--false-color", "illuminance"],
    );
    assert!(!false_colour.status.success());
    let err = String::from_utf8_lossy(&false_colour.stderr);
    assert!(err.contains("does not take --pixel-gather"), "{err}");
    assert!(!d.join("out.png").exists(), "nothing written");
}
