//! What the per-pixel views' CLI tests share (`pixel_gather_cli`,
//! `pixel_direct_cli`): a small render of the Cornell box.

use std::path::Path;

/// `diffusor render` of the Cornell box into `dir/out.png` at 16 × 16 on a
/// 0.2 m uniform mesh, quietly, with `extra` flags.
pub fn render_small_cornell(dir: &Path, extra: &[&str]) -> std::process::Output {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.ron");
    std::process::Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(dir.join("out.png"))
        .args(["--width", "16", "--height", "16", "--element-size", "0.2"])
        .args(["--meshing", "uniform", "-q"])
        .args(extra)
        .output()
        .unwrap()
}

/// Renders with `flags` and a report into `dir`, and checks that a lit
/// 16 × 16 PNG was written and that the report's notes hold `note`.
pub fn assert_rendered_with_note(dir: &Path, flags: &[&str], note: &str) {
    let report = dir.join("report.json");
    let out = render_small_cornell(
        dir,
        &[flags, &["--report", report.to_str().unwrap()]].concat(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let png = image::open(dir.join("out.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (16, 16));
    assert!(png.pixels().any(|p| p.0 != [0, 0, 0]), "a lit image");
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let notes = json["notes"].as_array().unwrap();
    assert!(
        notes.iter().any(|n| n.as_str().unwrap().contains(note)),
        "{notes:?}"
    );
}
