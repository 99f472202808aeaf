//! The sky on the command line: a scene file in which nothing emits and no sky
//! is set is refused with a message that suggests `sky`; the same scene with a
//! `sky` renders; the bundled sky scene renders and reports the sky's power.
//! (A bare OBJ without light: `obj_input`'s white-sky test.)

use std::path::{Path, PathBuf};
use std::process::Command;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("diffusor-sky-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const DARK_FLOOR: &str = r#"(materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
    objects: [ (name: "floor", material: "m", shape: Quad([(0, 0, 0), (1, 0, 0), (1, 0, -1), (0, 0, -1)])) ],
    camera: (eye: (0.5, 2, 0.5), target: (0.5, 0, -0.5), fov_y_degrees: 60, width: 32, height: 32),"#;

#[test]
fn a_scene_file_with_nothing_lit_and_no_sky_is_refused_suggesting_sky() {
    // Its own subfolder: the tests run in parallel, and removing the shared
    // folder would pull it from under the others.
    let d = dir().join("refused");
    std::fs::create_dir_all(&d).unwrap();
    let bin = env!("CARGO_BIN_EXE_diffusor");
    let dark = d.join("dark.ron");
    std::fs::write(&dark, format!("{DARK_FLOOR})")).unwrap();
    let png = d.join("dark.png");
    let out = Command::new(bin)
        .args(["render", "-q"])
        .arg(&dark)
        .arg("-o")
        .arg(&png)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("dark.ron")
            && err.contains("nothing emits light")
            && err.contains("sky: Uniform((1, 1, 1))"),
        "{err}"
    );
    assert!(!png.exists(), "nothing written");

    // The same floor under a sky renders, without a warning (the user set it).
    let lit = d.join("lit.ron");
    std::fs::write(&lit, format!("{DARK_FLOOR} sky: Uniform((1, 1, 1)))")).unwrap();
    let report = d.join("lit.json");
    let out = Command::new(bin)
        .arg("render")
        .arg(&lit)
        .arg("-o")
        .arg(d.join("lit.png"))
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(!err.contains("white sky"), "{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["sky"], "Uniform((1, 1, 1))");
    // An unoccluded 1 m² floor under L = 1: π W per channel, exactly.
    let sky_power = json["solve"]["sky_power"][0].as_f64().unwrap();
    assert!(
        (sky_power - std::f64::consts::PI).abs() < 1e-5,
        "{sky_power}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_bundled_sky_scene_renders_from_the_command_line() {
    let d = dir().join("bundled");
    std::fs::create_dir_all(&d).unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/open-box-sky.ron");
    let png = d.join("sky.png");
    let out = Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .args(["render", "-q"])
        .arg(&scene)
        .arg("-o")
        .arg(&png)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(std::fs::metadata(&png).unwrap().len() > 0);
    std::fs::remove_dir_all(&d).unwrap();
}

/// `--sky-rays` sets a bare model's sky rays (it has no scene file to set
/// them in), and a bad count is named by setting and flag.
#[test]
fn sky_rays_is_a_flag_for_bare_models() {
    let d = dir().join("flag");
    std::fs::create_dir_all(&d).unwrap();
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/quirks/no-emitter.obj");
    let report = d.join("r.json");
    let run = |rays: &str| {
        Command::new(env!("CARGO_BIN_EXE_diffusor"))
            .args(["render", "-q", "--sky-rays", rays])
            .arg(&model)
            .arg("-o")
            .arg(d.join("m.png"))
            .arg("--report")
            .arg(&report)
            .output()
            .unwrap()
    };
    let out = run("10");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    // 10 rounds up to 4 × 4 strata.
    assert_eq!(json["sky_rays"], 16);
    let out = run("0");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("solver.sky_rays (--sky-rays): 0 must be between 1 and 65536"),
        "{err}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}
