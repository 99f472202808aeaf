//! `units: Photometric` through the other commands: `probe`'s CSV names lux
//! columns, the solve report restates the emitted power as luminous flux.

use std::process::Command;

/// A black floor under a point light of (6830, 13660, 3415) cd at 1.2 m
/// height above the floor's vertex (0.5, 0, −0.5) (0.5 m elements).
const SCENE: &str = r#"(
    units: Photometric,
    materials: { "black": (reflectance: (0, 0, 0)) },
    objects: [
        (name: "floor", material: "black", shape: Quad([(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)])),
    ],
    lights: [Point(position: (0.5, 1.2, -0.5), intensity: (6830, 13660, 3415))],
    camera: (eye: (0, 3, 0.01), target: (0, 0, 0), fov_y_degrees: 60, width: 32, height: 32),
    mesh: (element_size: 0.5, meshing: Uniform),
)"#;

/// Y of the light's candela: 0.2126 × 6830 + 0.7152 × 13660 + 0.0722 × 3415.
const Y_CD: f64 = 0.2126 * 6830.0 + 0.7152 * 13660.0 + 0.0722 * 3415.0;

#[test]
fn probe_and_the_report_name_photometric_units() {
    let d = std::env::temp_dir().join(format!("diffusor-photometric-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let scene = d.join("lamp.ron");
    std::fs::write(&scene, SCENE).unwrap();
    let points = d.join("points.csv");
    std::fs::write(&points, "x,y,z,nx,ny,nz\n0.5,0,-0.5,0,1,0\n").unwrap();
    let out = d.join("probe.csv");
    let bin = env!("CARGO_BIN_EXE_diffusor");
    let run = Command::new(bin)
        .args(["probe", scene.to_str().unwrap(), "--points"])
        .args([points.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows[0][6..10], ["E_r_lx", "E_g_lx", "E_b_lx", "E_lux"]);
    // Straight below at 1.2 m: E = Y·I/h² lux. The point is a vertex, so the
    // probe reads its value, received 1e-6 of the diagonal (2.8e-6 m) above
    // it and 1e-4 of the way towards an element's centre: E changes by
    // 2·lift/h = 4.7e-6 and, at the maximum of E, to second order only
    // (< 1e-8). 2e-5 relative bounds those and f32 rounding.
    let lux: f64 = rows[1][9].parse().unwrap();
    let want = Y_CD / (1.2 * 1.2);
    assert!(((lux - want) / want).abs() < 2e-5, "{lux} vs {want}");
    // The channels are 683 × their watts and weigh up to E_lux (f32: 1e-6).
    let ch: Vec<f64> = rows[1][6..9].iter().map(|v| v.parse().unwrap()).collect();
    let y = 0.2126 * ch[0] + 0.7152 * ch[1] + 0.0722 * ch[2];
    assert!(((y - lux) / lux).abs() < 1e-6, "{y} vs {lux}");

    // The solve report: a point light of I cd emits 4π·Y(I) lm. Tolerance
    // 1e-6 relative: 1/683 and 683 each rounded in f32, the power in f64.
    let report = d.join("solve.json");
    let run = Command::new(bin)
        .args(["solve", scene.to_str().unwrap(), "--report"])
        .args([report.to_str().unwrap(), "-q"])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(json["units"], "Photometric");
    let lm = json["photometric"]["emitted_flux_lm"].as_f64().unwrap();
    let want = 4.0 * std::f64::consts::PI * Y_CD;
    assert!(((lm - want) / want).abs() < 1e-6, "{lm} lm vs {want}");
}
