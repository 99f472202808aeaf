//! Every file in tests/corpus/broken/ is a scene (.ron) or bare model (.obj,
//! .glb) that must be refused: exit code 1, a first line `error: ...` naming the file
//! (or the OBJ/MTL file it refers to, which shares its name), then only the
//! cause chain; no panic, and no output written. Files under parts/ and .mtl
//! files are what the cases refer to, not cases.

use std::path::{Path, PathBuf};
use std::process::Command;

fn cases() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/broken");
    let mut cases: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension()
                .is_some_and(|e| e == "ron" || e == "obj" || e == "glb")
        })
        .collect();
    cases.sort();
    cases
}

#[test]
fn every_broken_input_is_a_one_line_error_naming_the_file() {
    let cases = cases();
    assert!(
        cases.len() >= 60,
        "the corpus shrank: {} cases",
        cases.len()
    );
    let out = std::env::temp_dir().join(format!("diffusor-broken-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let mut failures = Vec::new();
    for case in &cases {
        let stem = case.file_stem().unwrap().to_string_lossy().into_owned();
        let png = out.join(format!("{stem}.png"));
        let report = out.join(format!("{stem}.json"));
        let run = Command::new(env!("CARGO_BIN_EXE_diffusor"))
            .arg("render")
            .arg(case)
            .arg("-o")
            .arg(&png)
            .arg("--report")
            .arg(&report)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        let first = stderr.lines().next().unwrap_or("");
        let mut problems = Vec::new();
        if run.status.code() != Some(1) {
            problems.push(format!("exit status {:?}", run.status));
        }
        if !(first.starts_with("error: ") && first.contains(&format!("{stem}."))) {
            problems.push("the first line is not `error: ` naming the file".into());
        }
        if stderr
            .lines()
            .skip(1)
            .any(|l| !l.starts_with("  caused by: "))
        {
            problems.push("more than the error and its causes".into());
        }
        if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
            problems.push("panic".into());
        }
        let written: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
        if !written.is_empty() {
            problems.push(format!("{} files written", written.len()));
            for f in written {
                let _ = std::fs::remove_file(f.unwrap().path());
            }
        }
        if !problems.is_empty() {
            failures.push(format!("{stem}: {}\n{stderr}", problems.join(", ")));
        }
    }
    std::fs::remove_dir_all(&out).unwrap();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// What tobj alone would have panicked on, and what needs a line number.
#[test]
fn obj_and_mtl_errors_give_file_and_line() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/broken");
    for (case, expected) in [
        ("short-kd.obj", "short-kd.mtl:2: `Kd 0.5 0.5`"),
        ("bad-index.obj", "bad-index.obj:7: `f` corner 99"),
        ("nan-vertex.obj", "nan-vertex.obj:2: `v nan 0 0`"),
        ("bad-kd-number.obj", "bad-kd-number.mtl:2: `Kd 0.5 zz 0.5`"),
        (
            "unknown-field.ron",
            "unknown-field.ron:12:30: Unexpected field named `colour`",
        ),
        (
            "light-negative-intensity.ron",
            "lights[2]: intensity [1.0, -1.0, 1.0] must be finite and ≥ 0",
        ),
        (
            "light-spot-angles.ron",
            "lights[0]: angles must satisfy 0 < inner_angle_degrees ≤ outer_angle_degrees ≤ 90",
        ),
        ("light-unknown-field.ron", "Unexpected field named `radius`"),
    ] {
        let run = Command::new(env!("CARGO_BIN_EXE_diffusor"))
            .args(["info"])
            .arg(dir.join(case))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{case}: {stderr}");
        assert!(stderr.contains(expected), "{case}: {stderr}");
    }
}

/// Photometric files (luminaires) refused with file:line and what is wrong.
#[test]
fn photometric_file_errors_give_file_and_line() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/broken");
    let cases = [
        (
            "luminaire-unknown-version",
            "luminaire-unknown-version.ies:1: unknown version line `IESNA:LM-63-2099`",
        ),
        (
            "luminaire-type-a",
            "luminaire-type-a.ies:7: photometric type 3 (type A) is not supported",
        ),
        (
            "luminaire-type-b",
            "luminaire-type-b.ies:7: photometric type 2 (type B) is not supported",
        ),
        (
            "luminaire-too-few-values",
            "luminaire-too-few-values.ies:12: the file ends where a candela value (C = 0) was expected",
        ),
        (
            "luminaire-too-many-values",
            "luminaire-too-many-values.ies:14: `79.577472` after the last candela value",
        ),
        (
            "luminaire-not-a-number",
            "luminaire-not-a-number.ies:10: `l80` is not a number (a vertical angle)",
        ),
        (
            "luminaire-negative-candela",
            "luminaire-negative-candela.ies:13: the candela value -79.577472 (C = 0) is negative",
        ),
        (
            "luminaire-angles-decreasing",
            "luminaire-angles-decreasing.ies:9: the vertical angles are not increasing: 45 follows 90",
        ),
        (
            "luminaire-no-tilt",
            "luminaire-no-tilt.ies:12: no `TILT=` line",
        ),
        (
            "luminaire-ldt-bad-isym",
            "luminaire-ldt-bad-isym.ldt:3: the symmetry indicator Isym is 7",
        ),
        (
            "luminaire-ldt-short",
            "luminaire-ldt-short.ldt:85: the file ends where a γ angle was expected",
        ),
        ("luminaire-missing-file", "luminaire-missing-file.ies"),
        (
            "luminaire-zero-aim",
            "luminaire-zero-aim.ron: luminaires[0]: aim [0.0, 0.0, 0.0] must be finite and non-zero",
        ),
    ];
    for (case, expected) in cases {
        let run = Command::new(env!("CARGO_BIN_EXE_diffusor"))
            .args(["info"])
            .arg(dir.join(format!("{case}.ron")))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{case}: {stderr}");
        assert!(stderr.contains(expected), "{case}: {stderr}");
    }
    assert_eq!(cases.len(), 13);
}
