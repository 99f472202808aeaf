//! What the binary prints: timings and no progress bar when stderr is not a
//! terminal, nothing with -q, the exit codes in --help, `info`, and what
//! `render --wireframe` writes; the flags every subcommand shares (a bad one is
//! named with the setting it overrides, `--width`/`--height`, `solve --report`,
//! `info`'s mesh flags).

use diffusor::view::wireframe::{LINE_ALPHA, LINE_RGB};
use std::process::{Command, Output};

fn diffusor(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap()
}

/// Fails the test with the run's stderr unless it exited 0.
fn assert_ok(run: &Output) {
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

/// A JSON report written by a run.
fn read_json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

#[test]
fn no_bar_when_stderr_is_a_pipe_and_nothing_with_q() {
    let dir = std::env::temp_dir().join(format!("diffusor-output-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("out.png");
    let png = png.to_str().unwrap();
    let common = [
        "render",
        "scenes/cornell-box.ron",
        "-o",
        png,
        "--element-size",
        "0.1",
    ];

    let run = diffusor(&common);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(stderr.contains("seconds: load "), "{stderr}");
    assert!(stderr.contains(", write "), "{stderr}");
    // indicatif draws nothing on a pipe: no bar, no carriage returns or escapes.
    assert!(!stderr.contains("solve ["), "{stderr}");
    assert!(
        !stderr.contains('\r') && !stderr.contains('\x1b'),
        "{stderr:?}"
    );

    let run = diffusor(&[&common[..], &["-q"]].concat());
    assert!(run.status.success());
    assert!(
        run.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );

    let run = diffusor(&[&common[..], &["-v"]].concat());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("shot 1: unshot"), "{stderr}");
    assert!(stderr.contains("energy (W, r g b): emitted"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn usage_errors_exit_2_and_help_lists_exit_codes() {
    let run = diffusor(&["render", "--no-such-flag"]);
    assert_eq!(run.status.code(), Some(2));
    let run = diffusor(&[
        "render",
        "scenes/cornell-box.ron",
        "-o",
        "x.png",
        "-q",
        "-v",
    ]);
    assert_eq!(run.status.code(), Some(2), "-q and -v conflict");
    let help = String::from_utf8(diffusor(&["--help"]).stdout).unwrap();
    assert!(help.contains("130  interrupted"), "{help}");
    for sub in ["render", "info"] {
        let help = String::from_utf8(diffusor(&[sub, "--help"]).stdout).unwrap();
        assert!(help.contains("Examples:"), "{sub}: {help}");
        assert!(help.contains("Exit codes:"), "{sub}: {help}");
    }
}

#[test]
fn info_describes_the_cornell_box() {
    let run = diffusor(&["info", "scenes/cornell-box.ron", "--element-size", "0.1"]);
    let out = String::from_utf8_lossy(&run.stdout);
    assert_ok(&run);
    assert!(
        out.contains("objects:  16 (16 faces, 4 materials)"),
        "{out}"
    );
    assert!(
        out.contains("emitters: 1 patches in 1 objects: light"),
        "{out}"
    );
    // π · Le · A with the light's 0.130 m × 0.105 m: red 17 W·sr⁻¹·m⁻² → 0.7290 W.
    let expected = std::f64::consts::PI * 17.0 * 0.130 * 0.105;
    assert!(
        out.contains(&format!("emitted power: {expected:.4}")),
        "{expected:.6}\n{out}"
    );
    // The file's own route, as it states it.
    assert!(
        out.contains("source_radiosity Projected, fill_hidden true"),
        "{out}"
    );
    assert!(
        out.contains("residual 0.005, max_shots 10000, shooter_cells 32 (fewer for reflector shots below 0.1 of the emitted power)"),
        "{out}"
    );
    assert!(
        out.contains("shading:  view PixelDirect(32), points Gather(1024)"),
        "{out}"
    );
}

/// `info --solver-defaults` describes what the solving commands'
/// `--solver-defaults` runs: the built-in mesh, solver and shading, then
/// the mesh flags.
#[test]
fn info_with_solver_defaults_describes_the_built_in_route() {
    let run = diffusor(&[
        "info",
        "scenes/cornell-box.ron",
        "--solver-defaults",
        "--element-size",
        "0.1",
    ]);
    let out = String::from_utf8_lossy(&run.stdout);
    assert_ok(&run);
    assert!(out.contains("element size 0.1 m"), "{out}");
    assert!(
        out.contains("meshing:  by output: uniform for `render`; uniform for `probe`; uniform for `grid`; adaptive from the elements above: tolerance 0.05"),
        "{out}"
    );
    assert!(
        out.contains("residual 0.001, max_shots 10000, shooter_cells 32 (fewer for reflector shots below 0.1 of the emitted power)"),
        "{out}"
    );
    assert!(
        out.contains("source_radiosity Projected, fill_hidden false"),
        "{out}"
    );
    assert!(
        out.contains("shading:  view PixelDirect(32), points Gather(1024)"),
        "{out}"
    );
    assert!(
        out.contains("export:   `solve --export` shows the vertices' values: shooter_cells 64, full_cells_share 0 "),
        "{out}"
    );
}

#[test]
fn flags_override_the_scene_file() {
    let dir = std::env::temp_dir().join(format!("diffusor-override-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let report = dir.join("r.json");
    let png = dir.join("r.png");
    let run = diffusor(&[
        "render",
        "scenes/cornell-box.ron",
        "-o",
        png.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--element-size",
        "0.2",
        "--max-shots",
        "3",
        "-q",
    ]);
    assert_ok(&run);
    let r: serde_json::Value = read_json(&report);
    // The file says element_size 0.025 and no shot limit short of 10 000.
    assert_eq!(r["element_size"].as_f64().unwrap() as f32, 0.2);
    assert_eq!(r["shots"], 3);
    assert_eq!(r["solve"]["stop_reason"], "shot_limit");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn wireframe_draws_over_the_png_only() {
    let dir = std::env::temp_dir().join(format!("diffusor-wireframe-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = |name: &str| dir.join(name).to_str().unwrap().to_owned();
    let render = |png: &str, hdr: &str, wireframe: bool| {
        let mut args = vec![
            "render",
            "scenes/cornell-box.ron",
            "-o",
            png,
            "--hdr",
            hdr,
            "--element-size",
            "0.1",
            "-q",
        ];
        if wireframe {
            args.push("--wireframe");
        }
        let run = diffusor(&args);
        assert_ok(&run);
    };
    render(&out("plain.png"), &out("plain.hdr"), false);
    render(&out("wire.png"), &out("wire.hdr"), true);
    let plain = image::open(out("plain.png")).unwrap().to_rgb8();
    let wire = image::open(out("wire.png")).unwrap().to_rgb8();
    assert_eq!(plain.dimensions(), wire.dimensions());
    let (mut differing, mut whole) = (0, 0);
    for (a, b) in plain.pixels().zip(wire.pixels()).filter(|(a, b)| a != b) {
        differing += 1;
        // Each line pixel is the plain one blended with the line colour, by
        // the fraction of its samples the line covers (antialiased): between
        // the plain value and the whole pixel's blend.
        let mut all_whole = true;
        for ((&s, &w), &l) in a.0.iter().zip(&b.0).zip(&LINE_RGB) {
            let (s, l) = (s as u16, l as u16);
            let blend = (s * (256 - LINE_ALPHA) + l * LINE_ALPHA + 128) >> 8;
            assert!(
                s.min(blend) <= w as u16 && w as u16 <= s.max(blend),
                "{s} {w} {blend}"
            );
            all_whole &= w as u16 == blend;
        }
        whole += all_whole as usize;
    }
    // Some pixels lie wholly on a line, and not all: the lines are antialiased.
    assert!(whole > 0 && whole < differing, "{whole} of {differing}");
    // Lines over the image: some pixels, far from all of them.
    let total = (plain.width() * plain.height()) as usize;
    assert!(
        differing > 0 && differing < total / 2,
        "{differing} of {total}"
    );
    // The raw radiance is not drawn on.
    assert_eq!(
        std::fs::read(out("plain.hdr")).unwrap(),
        std::fs::read(out("wire.hdr")).unwrap()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bad_flag_is_named_with_the_setting_it_overrides() {
    let dir = std::env::temp_dir().join(format!("diffusor-bad-flag-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("x.png");
    let png = png.to_str().unwrap();
    for (args, expected) in [
        (
            vec![
                "render",
                "scenes/cornell-box.ron",
                "-o",
                png,
                "--residual",
                "2",
            ],
            "scenes/cornell-box.ron: solver.residual (--residual): 2 must be in (0, 1)",
        ),
        // A bare OBJ takes the same flags, checked the same way.
        (
            vec![
                "render",
                "scenes/mcguire/CornellBox-Original.obj",
                "-o",
                png,
                "--max-elements",
                "0",
            ],
            "mesh.max_elements (--max-elements): 0 must be at least 1",
        ),
        (
            vec!["solve", "scenes/cornell-box.ron", "--width", "0"],
            "camera (--width): image size 0 × 512",
        ),
        (
            vec!["info", "scenes/cornell-box.ron", "--element-size=-1"],
            "mesh.element_size (--element-size): -1 m must be a positive length",
        ),
    ] {
        let run = diffusor(&args);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
    assert!(!dir.join("x.png").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn solve_writes_a_report_like_render() {
    let dir = std::env::temp_dir().join(format!("diffusor-solve-report-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let report = dir.join("r.json");
    let run = diffusor(&[
        "solve",
        "scenes/cornell-box.ron",
        "--report",
        report.to_str().unwrap(),
        "--element-size",
        "0.2",
        "--max-shots",
        "3",
        "-q",
    ]);
    assert_ok(&run);
    let r: serde_json::Value = read_json(&report);
    assert_eq!(r["element_size"].as_f64().unwrap() as f32, 0.2);
    assert_eq!(r["shots"], 3);
    assert_eq!(r["solve"]["stop_reason"], "shot_limit");
    assert!(r["seconds"]["solve"].as_f64().unwrap() > 0.0);
    // Nothing was exported, so nothing was metered.
    assert!(r["metering"].is_null() && r["m"].is_null(), "{r}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn width_and_height_set_the_image_size() {
    let dir = std::env::temp_dir().join(format!("diffusor-size-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("small.png");
    let run = diffusor(&[
        "render",
        "scenes/cornell-box.ron",
        "-o",
        png.to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "48",
        "--element-size",
        "0.2",
        "--max-shots",
        "20",
        "-q",
    ]);
    assert_ok(&run);
    assert_eq!(image::open(&png).unwrap().to_rgb8().dimensions(), (64, 48));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn info_takes_the_mesh_flags() {
    let info = |extra: &[&str]| {
        let run = diffusor(&[&["info", "scenes/cornell-box.ron"], extra].concat());
        assert_ok(&run);
        String::from_utf8(run.stdout).unwrap()
    };
    let out = info(&["--element-size", "0.1", "--meshing", "uniform"]);
    assert!(out.contains("(element size 0.1 m)"), "{out}");
    assert!(out.contains("meshing:  uniform"), "{out}");
    let out = info(&[
        "--meshing",
        "adaptive",
        "--mesh-tolerance",
        "0.2",
        "--min-element-size",
        "0.01",
        "--max-elements",
        "5000",
    ]);
    assert!(
        out.contains("tolerance 0.2, smallest element 0.01 m, at most 5000 elements"),
        "{out}"
    );
}
