//! `diffusor probe` end to end: statuses, reference columns, report, errors.

use std::path::PathBuf;
use std::process::Command;

const SCENE: &str = r#"(
    materials: {
        "lamp": (reflectance: (0, 0, 0), emission: (3, 3, 3)),
        "black": (reflectance: (0, 0, 0)),
    },
    objects: [
        (name: "floor", material: "black", shape: Quad([(-3, 0, -3), (-3, 0, 3), (3, 0, 3), (3, 0, -3)])),
        (name: "lamp", material: "lamp", shape: Quad([(0, 1, 0), (1, 1, 0), (1, 1, 1), (0, 1, 1)])),
    ],
    camera: (eye: (0, 0.5, -3), target: (0, 0.5, 0), fov_y_degrees: 60),
    mesh: (element_size: 0.25),
)"#;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("diffusor-probe-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn probe_writes_values_statuses_and_errors() {
    // Its own subfolder: tests run in parallel, and removing the shared
    // folder would pull it from under the other.
    let d = dir().join("values");
    std::fs::create_dir_all(&d).unwrap();
    let scene = d.join("lamp.ron");
    std::fs::write(&scene, SCENE).unwrap();
    let points = d.join("points.csv");
    // On the floor under the lamp's corner; in mid-air; under the floor (its back).
    std::fs::write(
        &points,
        "x,y,z,nx,ny,nz\n0,0,0,0,2,0\n0,0.5,0,0,1,0\n0,0,0,0,-1,0\n",
    )
    .unwrap();
    let out = d.join("out.csv");
    let report = d.join("report.json");
    let bin = env!("CARGO_BIN_EXE_diffusor");
    // `probe` of the scene at the points with `extra`: the output's rows.
    let probe = |extra: &[&str]| -> Vec<Vec<String>> {
        let status = Command::new(bin)
            .args([
                "probe",
                scene.to_str().unwrap(),
                "--points",
                points.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
                "-q",
            ])
            .args(extra)
            .status()
            .unwrap();
        assert!(status.success(), "{extra:?}");
        std::fs::read_to_string(&out)
            .unwrap()
            .lines()
            .map(|l| l.split(',').map(str::to_owned).collect())
            .collect()
    };
    // π · 3 · 0.138532 (point under the corner of a unit square at h = 1).
    let exact = std::f64::consts::PI * 3.0 * 0.138532;

    let rows = probe(&["--report", report.to_str().unwrap(), "--interpolated"]);
    assert_eq!(rows[0][6..9], ["E_r", "E_g", "E_b"]);
    assert_eq!(rows[1][9], "ok");
    let e: f64 = rows[1][6].parse().unwrap();
    assert!((e - exact).abs() < 1e-3, "{e}");
    assert_eq!(
        (rows[2][6].as_str(), rows[2][9].as_str()),
        ("", "off-surface")
    );
    assert_eq!(
        (rows[3][6].as_str(), rows[3][9].as_str()),
        ("", "normal-mismatch")
    );
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(json["ok"], 1);
    assert_eq!(json["off_surface"], 1);

    // By default the points are gathered, with standard errors: nothing
    // stands between the point and the lamp, so the direct light is
    // Lambert's exact factor, and the black room reflects nothing.
    let rows = probe(&[]);
    assert_eq!(
        rows[0][6..12],
        ["E_r", "E_g", "E_b", "se_r", "se_g", "se_b"]
    );
    assert_eq!(rows[1][12], "ok");
    let e: f64 = rows[1][6].parse().unwrap();
    assert!((e - exact).abs() < 1e-3, "{e}");

    // Reference mode adds standard errors; the mid-air point is gathered there.
    let rows = probe(&["--reference", "4096"]);
    assert_eq!(rows[0][9..12], ["se_r", "se_g", "se_b"]);
    let (e, se): (f64, f64) = (rows[1][6].parse().unwrap(), rows[1][9].parse().unwrap());
    assert!((e - exact).abs() < 4.0 * se, "{e} ± {se}");
    assert_eq!(rows[2][12], "free-space");

    // A bad line is an error naming file:line, and nothing is written.
    std::fs::write(&points, "0,0,0,0,1,0\n0,0,oops,0,1,0\n").unwrap();
    let bad_out = d.join("bad.csv");
    let o = Command::new(bin)
        .args([
            "probe",
            scene.to_str().unwrap(),
            "--points",
            points.to_str().unwrap(),
        ])
        .args(["-o", bad_out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("points.csv:2") && err.contains("'oops'"),
        "{err}"
    );
    assert!(!bad_out.exists());
    std::fs::remove_dir_all(&d).unwrap();
}

/// probe meshes and solves through the pipeline (issue 13), so a scene that
/// fails there is named in the error exactly as `render` names it, and
/// nothing is written.
#[test]
fn probe_errors_name_the_scene_file_as_render_does() {
    let d = dir().join("errors");
    std::fs::create_dir_all(&d).unwrap();
    let scene = d.join("dark.ron");
    std::fs::write(
        &scene,
        r#"(materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
            objects: [ (name: "floor", material: "m", shape: Quad([(0, 0, 0), (1, 0, 0), (1, 0, -1), (0, 0, -1)])) ])"#,
    )
    .unwrap();
    let points = d.join("dark-points.csv");
    std::fs::write(&points, "x,y,z,nx,ny,nz\n0.5,0,-0.5,0,1,0\n").unwrap();
    let bin = env!("CARGO_BIN_EXE_diffusor");
    let out = d.join("dark-out.csv");
    let probe = Command::new(bin)
        .args(["probe", "-q"])
        .arg(&scene)
        .arg("--points")
        .arg(&points)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let render = Command::new(bin)
        .args(["render", "-q"])
        .arg(&scene)
        .arg("-o")
        .arg(d.join("dark.png"))
        .output()
        .unwrap();
    assert_eq!(probe.status.code(), Some(1));
    let (p, r) = (
        String::from_utf8_lossy(&probe.stderr),
        String::from_utf8_lossy(&render.stderr),
    );
    assert!(p.contains(&*scene.to_string_lossy()), "{p}");
    assert!(p.contains("nothing emits light"), "{p}");
    assert_eq!(p, r, "probe and render report the same error");
    assert!(!out.exists(), "nothing written");
}
