//! `--mix` on `render`, `probe` and `grid`: bad mixes are refused before
//! anything is solved, naming what is wrong (an unknown group lists the
//! scene's); a saved solution of several groups renders any mix; and a
//! grid's readings follow the mix linearly, the direct light included.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A grey floor lit by a point light (group `lamp`) and an emitting panel
/// (group `panel`), with a small workplane grid.
const SCENE: &str = r#"(
    materials: {
        "grey": (reflectance: (0.5, 0.5, 0.5)),
        "panel": (reflectance: (0.5, 0.5, 0.5), emission: (2, 2, 2), group: "panel"),
    },
    objects: [
        (name: "floor", material: "grey", shape: Quad([(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)])),
        (name: "panel", material: "panel", shape: Quad([(-0.5, 1.5, -0.5), (0.5, 1.5, -0.5), (0.5, 1.5, 0.5), (-0.5, 1.5, 0.5)])),
    ],
    lights: [Point(position: (0.6, 1.0, 0.2), intensity: (1, 1, 1), group: "lamp")],
    grids: [(name: "desk", kind: Workplane(height: 0.5), over: Polygon([(-1, -1), (1, -1), (1, 1), (-1, 1)]), spacing: Fixed(0.5))],
    camera: (eye: (0, 1.2, 2.5), target: (0, 0, 0), fov_y_degrees: 60, width: 24, height: 24),
    mesh: (element_size: 0.25, meshing: Uniform),
)"#;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "diffusor-light-groups-{name}-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .args(args)
        .output()
        .unwrap()
}

fn scene_in(d: &Path) -> String {
    let path = d.join("room.ron");
    std::fs::write(&path, SCENE).unwrap();
    path.display().to_string()
}

#[test]
fn bad_mixes_are_refused_on_every_command_naming_the_problem() {
    let d = dir("bad");
    let scene = scene_in(&d);
    let points = d.join("points.csv");
    std::fs::write(&points, "0,0,0,0,1,0\n").unwrap();
    let (png, csv) = (
        d.join("x.png").display().to_string(),
        d.join("x.csv").display().to_string(),
    );
    let points = points.display().to_string();
    let commands: [Vec<&str>; 3] = [
        vec!["render", &scene, "-o", &png],
        vec!["probe", &scene, "--points", &points, "-o", &csv],
        vec!["grid", &scene, "-o", &csv],
    ];
    let cases = [
        (
            "desk=1",
            "--mix: no light group 'desk' (the groups are: lamp, panel)",
        ),
        (
            "lamp=-0.5",
            "--mix: group 'lamp': weight -0.5 must be finite and ≥ 0",
        ),
        ("lamp=NaN", "must be finite and ≥ 0"),
        ("lamp=inf", "must be finite and ≥ 0"),
        ("lamp", "--mix: 'lamp' is not GROUP=WEIGHT"),
        ("lamp=0,panel=0", "every group is at weight 0"),
        ("lamp=1,lamp=2", "group 'lamp' is given twice"),
    ];
    let mut checked = 0;
    for command in &commands {
        for (mix, says) in cases {
            let mut args = command.clone();
            args.extend(["--mix", mix]);
            let out = run(&args);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
            assert!(stderr.contains(says), "{args:?}: {stderr}");
            // Refused before the solve: no solver line was printed.
            assert!(!stderr.contains("shots"), "{args:?}: {stderr}");
            checked += 1;
        }
    }
    assert_eq!(checked, 21);
    assert!(!Path::new(&png).exists() && !Path::new(&csv).exists());
    std::fs::remove_dir_all(&d).unwrap();
}

/// The E_W_m2 column of a grid CSV.
fn grid_values(path: &Path) -> Vec<f32> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "E_W_m2").unwrap();
    lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn a_grid_follows_the_mix_and_a_saved_solution_renders_any_mix() {
    let d = dir("grid");
    let scene = scene_in(&d);
    let grid = |mix: Option<&str>, name: &str| -> Vec<f32> {
        let out_path = d.join(format!("{name}.csv"));
        let out_str = out_path.display().to_string();
        let mut args = vec!["grid", scene.as_str(), "-o", out_str.as_str(), "-q"];
        if let Some(m) = mix {
            args.extend(["--mix", m]);
        }
        let out = run(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        grid_values(&out_path)
    };
    let all = grid(None, "all");
    let lamp = grid(Some("lamp=1"), "lamp");
    let panel = grid(Some("panel=1"), "panel");
    let both = grid(Some("lamp=1,panel=1"), "both");
    let dimmed = grid(Some("lamp=0.5,panel=2"), "dimmed");
    // No mix is every group at 1: the same computation, the same bits.
    assert_eq!(all, both);
    assert_eq!(all.len(), 16);
    for k in 0..all.len() {
        // The gather sums 256 indirect rays and the lights' terms (under 300
        // terms), each rounding at most u = 2^-24 of the running sum; the
        // CSV prints f32 in full; powers of two scale exactly.
        let tolerance = |x: f32| 300.0 * f32::EPSILON / 2.0 * x + 1e-12;
        assert!(
            (both[k] - (lamp[k] + panel[k])).abs() <= tolerance(both[k]),
            "point {k}: {} vs {} + {}",
            both[k],
            lamp[k],
            panel[k]
        );
        let expected = 0.5 * lamp[k] + 2.0 * panel[k];
        assert!(
            (dimmed[k] - expected).abs() <= tolerance(expected),
            "point {k}: {} vs {expected}",
            dimmed[k]
        );
        assert!(lamp[k] > 0.0 && panel[k] > 0.0, "point {k}");
    }

    // Solve once, save, render two light scenes from the file.
    let saved = d.join("room.solution").display().to_string();
    let out = run(&["solve", &scene, "--save", &saved]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("light groups, each solved alone: lamp"),
        "{stderr}"
    );
    let mut pngs = Vec::new();
    for mix in ["lamp=1", "panel=1"] {
        let png = d.join(format!("{mix}.png")).display().to_string();
        let out = run(&[
            "render",
            &scene,
            "--solution",
            &saved,
            "--mix",
            mix,
            "-o",
            &png,
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{stderr}");
        assert!(stderr.contains("not re-solved"), "{stderr}");
        assert!(
            stderr.contains(&format!(
                "light scene (--mix): {} × 1; off:",
                &mix[..mix.len() - 2]
            )),
            "{stderr}"
        );
        pngs.push(std::fs::read(&png).unwrap());
    }
    assert_ne!(pngs[0], pngs[1], "two light scenes, two pictures");
    let report = d.join("render.json").display().to_string();
    let png = d.join("r.png").display().to_string();
    let out = run(&[
        "render",
        &scene,
        "--solution",
        &saved,
        "--mix",
        "panel=0.5",
        "-o",
        &png,
        "--report",
        &report,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = std::fs::read_to_string(&report).unwrap();
    assert!(
        json.contains("\"light_groups\": [\n    \"lamp\",\n    \"panel\"\n  ]"),
        "{json}"
    );
    assert!(
        json.contains("light scene (--mix): panel × 0.5; off: lamp"),
        "{json}"
    );

    // The Monte Carlo reference reads the lights as the mix dims them.
    let points = d.join("points.csv");
    std::fs::write(&points, "0.2,0,0.1,0,1,0\n").unwrap();
    let probe = |mix: &str| -> f32 {
        let csv = d.join(format!("probe-{mix}.csv"));
        let out = run(&[
            "probe",
            &scene,
            "--points",
            &points.display().to_string(),
            "-o",
            &csv.display().to_string(),
            "--reference",
            "256",
            "--mix",
            mix,
            "-q",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = std::fs::read_to_string(&csv).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = header.iter().position(|h| *h == "E_g").unwrap();
        lines
            .next()
            .unwrap()
            .split(',')
            .nth(col)
            .unwrap()
            .parse()
            .unwrap()
    };
    // One group on, at 1 or at 2: the same paths with the same seed carry
    // twice the light (2 is a power of two, so exactly, bar the rounding of
    // the paths' sum: 256 terms, each at most u = 2^-24 of it).
    let (lamp, twice, panel) = (probe("lamp=1"), probe("lamp=2"), probe("panel=1"));
    assert!(lamp > 0.0 && panel > 0.0, "{lamp} {panel}");
    assert!(
        (twice - 2.0 * lamp).abs() <= 256.0 * f32::EPSILON * lamp,
        "{twice} vs 2 × {lamp}"
    );
    assert_ne!(lamp, panel, "each group its own light");
    std::fs::remove_dir_all(&d).unwrap();
}
