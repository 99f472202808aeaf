//! What the binary prints: timings and no progress bar when stderr is not a
//! terminal, nothing with -q, the exit codes in --help, and `info`.

use std::process::{Command, Output};

fn diffusor(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap()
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
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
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
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    // The file says element_size 0.025 and no shot limit short of 10 000.
    assert_eq!(r["element_size"].as_f64().unwrap() as f32, 0.2);
    assert_eq!(r["shots"], 3);
    assert_eq!(r["solve"]["stop_reason"], "shot_limit");
    std::fs::remove_dir_all(&dir).unwrap();
}
