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
