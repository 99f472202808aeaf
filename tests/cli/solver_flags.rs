//! The solver flags that override the scene file's `solver` settings reach
//! the solve, and a bad value is named by setting and flag.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir()
        .join(format!("diffusor-solver-flags-{}", std::process::id()))
        .join(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `diffusor probe` of the Cornell box at three points (a floor point beside
/// the short block, the ceiling, a wall), coarse and uniform, with `extra`
/// (the scene file's own solver and shading settings unless `extra` starts
/// from `--solver-defaults`).
fn probe(d: &Path, name: &str, extra: &[&str]) -> (Output, String) {
    let points = d.join("points.csv");
    std::fs::write(
        &points,
        "x,y,z,nx,ny,nz\n0.3,0,0.05,0,1,0\n0.28,0.5488,0.28,0,-1,0\n0.0,0.3,0.3,1,0,0\n",
    )
    .unwrap();
    let out = d.join(format!("{name}.csv"));
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.ron");
    let run = Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .arg("probe")
        .arg(&scene)
        .arg("--points")
        .arg(&points)
        .arg("-o")
        .arg(&out)
        .args(["--meshing", "uniform", "--element-size", "0.1", "-q"])
        .args(extra)
        .output()
        .unwrap();
    let csv = std::fs::read_to_string(&out).unwrap_or_default();
    (run, csv)
}

#[test]
fn source_rule_cells_share_and_fill_flags_change_the_solve() {
    let d = dir("change");
    let (base, plain) = probe(&d, "plain", &["--solver-defaults"]);
    assert!(
        base.status.success(),
        "{}",
        String::from_utf8_lossy(&base.stderr)
    );
    assert_eq!(plain.lines().count(), 4, "{plain}");
    for (name, flags) in [
        ("cells", &["--shooter-cells", "16"][..]),
        ("share", &["--full-cells-share", "0.5"][..]),
        ("interpolated", &["--source-radiosity", "interpolated"][..]),
        ("fill", &["--fill-hidden"][..]),
    ] {
        let (run, csv) = probe(&d, name, &[&["--solver-defaults"], flags].concat());
        assert!(
            run.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        assert_eq!(csv.lines().count(), 4, "{name}: {csv}");
        // Each changes what the solver computes, so some value moves.
        assert_ne!(csv, plain, "{name} changed nothing");
    }
}

/// The scene file's solver and shading settings are what `--solver-defaults`
/// and the flags naming them give, byte for byte; each can be turned back
/// from the command line (`--fill-hidden=false`, `--interpolated`).
#[test]
fn the_scene_files_route_is_its_flags_and_each_can_be_turned_off() {
    let d = dir("route");
    let ok = |name: &str, flags: &[&str]| {
        let (run, csv) = probe(&d, name, flags);
        assert!(
            run.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        assert_eq!(csv.lines().count(), 4, "{name}: {csv}");
        csv
    };
    let file = ok("file", &[]);
    let flags = ok(
        "flags",
        &[
            "--solver-defaults",
            "--residual",
            "0.005",
            "--source-radiosity",
            "projected",
            "--fill-hidden",
            "--shooter-cells",
            "32",
            "--full-cells-share",
            "0.1",
            "--gather",
            "1024",
        ],
    );
    assert_eq!(file, flags, "the file's route against its flags");
    let interpolated = ok("interpolated", &["--interpolated"]);
    assert_ne!(interpolated, file, "--interpolated read the points alike");
    let unfilled = ok("unfilled", &["--interpolated", "--fill-hidden=false"]);
    assert_ne!(
        unfilled, interpolated,
        "--fill-hidden=false changed nothing"
    );
    let flags_unfilled = ok(
        "flags-unfilled",
        &[
            "--solver-defaults",
            "--residual",
            "0.005",
            "--source-radiosity",
            "projected",
            "--shooter-cells",
            "32",
            "--full-cells-share",
            "0.1",
            "--interpolated",
        ],
    );
    assert_eq!(
        unfilled, flags_unfilled,
        "--fill-hidden=false against no fill"
    );
}

#[test]
fn bad_solver_flags_are_refused_and_named() {
    let d = dir("refused");
    let (run, _) = probe(&d, "zero", &["--shooter-cells", "0"]);
    assert_eq!(run.status.code(), Some(1));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("solver.shooter_cells (--shooter-cells): 0 must be between 1 and 65536"),
        "{err}"
    );
    let (run, _) = probe(&d, "share", &["--full-cells-share", "1.5"]);
    assert_eq!(run.status.code(), Some(1));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("solver.full_cells_share (--full-cells-share): 1.5 must be a share of the emitted power in [0, 1]"),
        "{err}"
    );
    let (run, _) = probe(&d, "rule", &["--source-radiosity", "average"]);
    assert_eq!(run.status.code(), Some(2), "usage error");
    let (run, _) = probe(&d, "gather", &["--gather", "0"]);
    assert_eq!(run.status.code(), Some(1));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("shading.points (--gather or --interpolated): Gather(0): the rays per point must be 1 to 1048576"),
        "{err}"
    );
}
