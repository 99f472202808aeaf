//! Ctrl-C on a running solve, through the real binary: the first SIGINT stops
//! shooting and writes the anytime result (exit 130, the report says so); two
//! SIGINTs exit at once with 130 and write nothing.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Starts a solve slow enough to interrupt (fine elements, no realistic end)
/// and returns once it reports its first shot.
fn start(out: &Path) -> Child {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.ron");
    let mut child = Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(out.join("out.png"))
        .arg("--report")
        .arg(out.join("report.json"))
        .args([
            "--element-size",
            "0.006",
            "--residual",
            "1e-9",
            "--max-shots",
            "1000000",
        ])
        .args(["--threads", "1", "-v"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // -v prints "shot 1: ..." after the first shot: the handler is installed
    // and the solve is under way. The rest of stderr is drained on a thread so
    // the child never blocks on a full pipe.
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    loop {
        match lines.next() {
            Some(Ok(line)) if line.starts_with("shot ") => break,
            Some(Ok(_)) => {}
            _ => panic!("the solve ended before its first shot was reported"),
        }
    }
    std::thread::spawn(move || lines.for_each(drop));
    child
}

fn sigint(child: &Child) {
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -INT failed");
}

fn wait(child: &mut Child) -> ExitStatus {
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the run did not stop within 120 s of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("diffusor-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn first_ctrl_c_writes_the_anytime_result() {
    let dir = scratch("interrupt-once");
    let mut child = start(&dir);
    sigint(&child);
    let status = wait(&mut child);
    assert_eq!(status.code(), Some(130), "{status:?}");
    let png = std::fs::read(dir.join("out.png")).expect("the PNG was written");
    assert_eq!(&png[1..4], b"PNG");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["solve"]["stop_reason"], "interrupted", "{report}");
    let notes = report["notes"].to_string();
    assert!(notes.contains("interrupted after"), "{notes}");
    // Stopped early: far from the residual.
    assert!(report["unshot_fraction"].as_f64().unwrap() > 1e-6);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn second_ctrl_c_exits_at_once_without_writing() {
    let dir = scratch("interrupt-twice");
    let mut child = start(&dir);
    sigint(&child);
    // Apart enough that the two signals are not merged into one, and well
    // inside the shot under way: a shot of this mesh takes about a second on
    // one thread, and after it the raster and write take longer than 20 ms too.
    std::thread::sleep(Duration::from_millis(20));
    sigint(&child);
    let status = wait(&mut child);
    assert_eq!(status.code(), Some(130), "{status:?}");
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert!(left.is_empty(), "written: {left:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}
