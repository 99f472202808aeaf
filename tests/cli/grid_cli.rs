//! `diffusor grid` end to end: the CSV's columns and units, its values
//! against the inverse-square law, the report's statistics against the CSV,
//! photometric units, bad grids, and the bundled office scene.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A black floor under a point light, a workplane (8 × 8 points at 0.5 m)
/// and a vertical grid (4 × 4) facing the light; `units` and the light's
/// intensity are filled in.
fn scene(units: &str, intensity: &str) -> String {
    format!(
        r#"(
    units: {units},
    materials: {{ "black": (reflectance: (0, 0, 0)) }},
    objects: [
        (name: "floor", material: "black", shape: Quad([(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)])),
    ],
    lights: [Point(position: (0.3, 2.0, -0.2), intensity: {intensity})],
    grids: [
        (name: "desk", kind: Workplane(height: 0.8), over: Polygon([(-2, -2), (2, -2), (2, 2), (-2, 2)]), spacing: Fixed(0.5)),
        (name: "wall", kind: Vertical(from: (-1, -1.5), to: (1, -1.5), bottom: 0.5, top: 2.5, facing: Right), spacing: Fixed(0.5)),
    ],
    camera: (eye: (0, 3, 0.01), target: (0, 0, 0), fov_y_degrees: 60, width: 32, height: 32),
    mesh: (element_size: 0.5, meshing: Uniform),
)"#
    )
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("diffusor-grid-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run_grid(scene: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .arg("grid")
        .arg(scene)
        .arg("-o")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

/// The CSV as a header and rows of fields.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

fn number(row: &[String], k: usize) -> f64 {
    row[k].parse().unwrap()
}

/// Rec. 709 Y of I·max(0, cos θ)/r², in f64.
fn closed_form(intensity: [f64; 3], x: [f64; 3], n: [f64; 3]) -> f64 {
    let light = [0.3, 2.0, -0.2];
    let d: Vec<f64> = (0..3).map(|c| light[c] - x[c]).collect();
    let r2: f64 = d.iter().map(|v| v * v).sum();
    let cos = (0..3).map(|c| n[c] * d[c]).sum::<f64>() / r2.sqrt();
    let y = 0.2126 * intensity[0] + 0.7152 * intensity[1] + 0.0722 * intensity[2];
    y * cos.max(0.0) / r2
}

/// Relative tolerance of the direct light of a point light at a grid point:
/// the gather's 1e-6-of-the-diagonal lift moves E by at most 2·lift/h
/// (h ≥ 1 m here: ≤ 5.7e-6) and f32 arithmetic by a few ulp; the CSV prints
/// f32 values exactly (shortest round trip). See tests/accuracy/grids.rs.
const POINT_LIGHT_TOLERANCE: f64 = 2e-5;

#[test]
fn grid_writes_points_in_named_units_and_statistics_that_match_them() {
    let d = dir();
    let radiometric = d.join("lamp.ron");
    std::fs::write(&radiometric, scene("Radiometric", "(10, 20, 5)")).unwrap();
    let out = d.join("grids.csv");
    let report = d.join("grids.json");
    let run = run_grid(&radiometric, &out, &["--report", report.to_str().unwrap()]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let (header, rows) = read_csv(&out);
    assert_eq!(
        header,
        [
            "grid",
            "x_m",
            "y_m",
            "z_m",
            "nx",
            "ny",
            "nz",
            "E_r_W_m2",
            "E_g_W_m2",
            "E_b_W_m2",
            "E_W_m2",
            "se_E_W_m2"
        ]
    );
    assert_eq!(rows.len(), 64 + 16);
    let e = column(&header, "E_W_m2");
    let mut checked = 0;
    for row in &rows {
        let x = [number(row, 1), number(row, 2), number(row, 3)];
        let n = [number(row, 4), number(row, 5), number(row, 6)];
        let want = closed_form([10.0, 20.0, 5.0], x, n);
        let got = number(row, e);
        assert!(
            ((got - want) / want).abs() < POINT_LIGHT_TOLERANCE,
            "{row:?}: {want}"
        );
        checked += 1;
    }
    assert_eq!(checked, 80);

    // The report's statistics are the CSV's: Ē to f32 rounding of an f64
    // mean (1e-6 relative), the extremes and ratios exactly as f32.
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(json["units"], "Radiometric");
    let mut grids_checked = 0;
    for g in json["grids"].as_array().unwrap() {
        let name = g["name"].as_str().unwrap();
        let values: Vec<f32> = rows
            .iter()
            .filter(|r| r[0] == name)
            .map(|r| r[e].parse().unwrap())
            .collect();
        let st = &g["statistics"];
        assert_eq!(st["points"].as_u64().unwrap() as usize, values.len());
        let mean = values.iter().map(|&v| v as f64).sum::<f64>() / values.len() as f64;
        let min = values.iter().copied().fold(f32::INFINITY, f32::min);
        let max = values.iter().copied().fold(0.0, f32::max);
        let as_f32 = |v: &serde_json::Value| v.as_f64().unwrap() as f32;
        assert!(((as_f32(&st["mean"]) as f64 - mean) / mean).abs() < 1e-6);
        assert_eq!(as_f32(&st["min"]), min);
        assert_eq!(as_f32(&st["max"]), max);
        assert_eq!(as_f32(&st["u0"]), min / as_f32(&st["mean"]));
        assert_eq!(as_f32(&st["min_over_max"]), min / max);
        assert_eq!(g["unit"], "W/m²");
        grids_checked += 1;
    }
    assert_eq!(grids_checked, 2);
    let table = String::from_utf8_lossy(&run.stdout);
    assert!(
        table.contains("U0") && table.contains("Ē (W/m²)"),
        "{table}"
    );
    assert!(table.lines().any(|l| l.starts_with("desk ")), "{table}");

    // Photometric, intensities × 683 (candela): the columns say lux and E_lux
    // is 683 × E_W_m2 (1e-6 relative: a few f32 roundings of 683 and 1/683).
    let photometric = d.join("lamp-lux.ron");
    std::fs::write(&photometric, scene("Photometric", "(6830, 13660, 3415)")).unwrap();
    let out_lux = d.join("grids-lux.csv");
    let run = run_grid(&photometric, &out_lux, &["-q"]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(run.stdout.is_empty() && run.stderr.is_empty());
    let (header_lux, rows_lux) = read_csv(&out_lux);
    assert_eq!(
        header_lux[7..],
        ["E_r_lx", "E_g_lx", "E_b_lx", "E_lux", "se_E_lux"]
    );
    let lux = column(&header_lux, "E_lux");
    assert_eq!(rows_lux.len(), rows.len());
    for (a, b) in rows.iter().zip(&rows_lux) {
        let (w, lx) = (number(a, e), number(b, lux));
        assert!(((lx - 683.0 * w) / (683.0 * w)).abs() < 1e-6, "{lx} vs {w}");
        // Each channel column is 683 × the watts of that channel.
        let g = column(&header_lux, "E_g_lx");
        let gw = column(&header, "E_g_W_m2");
        assert!(((number(b, g) - 683.0 * number(a, gw)) / number(b, g)).abs() < 1e-6);
    }
}

#[test]
fn bad_grids_exit_1_naming_the_grid_and_write_nothing() {
    let d = dir();
    let base = scene("Radiometric", "(1, 1, 1)");
    let desk = r#"(name: "desk", kind: Workplane(height: 0.8), over: Polygon([(-2, -2), (2, -2), (2, 2), (-2, 2)]), spacing: Fixed(0.5)),"#;
    let cases = [
        (
            "unknown-object",
            r#"(name: "desk", kind: Workplane(height: 0.8), over: Object("table")),"#,
            "no object",
        ),
        (
            "degenerate",
            r#"(name: "desk", kind: Workplane(height: 0.8), over: Polygon([(0, 0), (1, 1), (2, 2)])),"#,
            "degenerate",
        ),
        (
            "zero-spacing",
            r#"(name: "desk", kind: Workplane(height: 0.8), over: Object("floor"), spacing: Fixed(0)),"#,
            "spacing",
        ),
        (
            "negative-spacing",
            r#"(name: "desk", kind: Workplane(height: 0.8), over: Object("floor"), spacing: Fixed(-0.5)),"#,
            "spacing",
        ),
    ];
    let mut checked = 0;
    for (stem, grid, what) in cases {
        let text = base.replace(desk, grid);
        assert_ne!(text, base, "{stem}: the case replaced nothing");
        let path = d.join(format!("{stem}.ron"));
        std::fs::write(&path, text).unwrap();
        let out = d.join(format!("{stem}.csv"));
        let run = run_grid(&path, &out, &[]);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{stem}: {stderr}");
        let first = stderr.lines().next().unwrap_or("");
        assert!(
            first.starts_with("error: ")
                && first.contains(&format!("{stem}.ron"))
                && first.contains("grids[0] 'desk'")
                && first.contains(what),
            "{stem}: {stderr}"
        );
        assert!(!out.exists(), "{stem}: wrote {}", out.display());
        checked += 1;
    }
    assert_eq!(checked, 4);
}

/// scenes/office-grid.ron at a coarse setting: both grids come out with the
/// point counts EN 12464-1 gives (workplane: 5 × 4 m less the 0.5 m band is
/// 4 × 3 m, p = 0.2 × 5^log10(4) = 0.527 m, 8 × ⌈3/0.527⌉ = 8 × 6 = 48; back
/// wall: 4.5 × 2 m, p = 0.2 × 5^log10(4.5) = 0.572 m, 8 × 4 = 32), in lux,
/// lit, with 0 < U0 ≤ 1.
#[test]
fn the_bundled_office_scene_runs() {
    let d = dir();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/office-grid.ron");
    let out = d.join("office.csv");
    let report = d.join("office.json");
    let run = run_grid(
        &scene,
        &out,
        &[
            "--element-size",
            "0.5",
            "--residual",
            "0.05",
            "--gather",
            "64",
            "-q",
            "--report",
            report.to_str().unwrap(),
        ],
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let (header, rows) = read_csv(&out);
    let lux = column(&header, "E_lux");
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(json["units"], "Photometric");
    let mut checked = 0;
    for (name, count) in [("workplane", 48), ("back wall", 32)] {
        let values: Vec<f64> = rows
            .iter()
            .filter(|r| r[0] == name)
            .map(|r| number(r, lux))
            .collect();
        assert_eq!(values.len(), count, "{name}");
        assert!(values.iter().all(|&v| v > 0.0), "{name}: {values:?}");
        let g = json["grids"]
            .as_array()
            .unwrap()
            .iter()
            .find(|g| g["name"] == name)
            .unwrap();
        assert_eq!(g["spacing_rule"], "auto");
        assert_eq!(g["unit"], "lx");
        let u0 = g["statistics"]["u0"].as_f64().unwrap();
        assert!(u0 > 0.0 && u0 <= 1.0, "{name}: U0 {u0}");
        checked += 1;
    }
    assert_eq!(checked, 2);
}

/// The same grids with one thread and with two are the same bytes: every
/// point's samples are keyed by (seed, grid, point), never by the thread
/// (the office's panels are sampled area emitters, so there is noise to
/// differ).
#[test]
fn grid_output_does_not_depend_on_the_thread_count() {
    let d = dir();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/office-grid.ron");
    let mut outputs = Vec::new();
    for threads in ["1", "2"] {
        let out = d.join(format!("office-{threads}.csv"));
        let run = Command::new(env!("CARGO_BIN_EXE_diffusor"))
            .arg("grid")
            .arg(&scene)
            .arg("-o")
            .arg(&out)
            .args([
                "--element-size",
                "0.5",
                "--residual",
                "0.05",
                "--gather",
                "64",
            ])
            .args(["--threads", threads, "-q"])
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        outputs.push(std::fs::read(&out).unwrap());
    }
    assert_eq!(outputs.len(), 2);
    assert!(outputs[0].len() > 1000);
    assert!(
        outputs[0] == outputs[1],
        "the CSVs differ between 1 and 2 threads"
    );
}
