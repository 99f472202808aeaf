//! The same scene, settings and seed give byte-identical output whatever the
//! number of threads: the PNG and the report, timings aside.

use std::path::Path;
use std::process::Command;

fn render(threads: &str, dir: &Path) -> (Vec<u8>, serde_json::Value) {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.ron");
    let png = dir.join(format!("t{threads}.png"));
    let report = dir.join(format!("t{threads}.json"));
    let run = Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(&png)
        .arg("--report")
        .arg(&report)
        // The scene's own route (per-pixel direct light, projected source
        // radiosity, hidden receivers filled) on an adaptive mesh: every
        // parallel stage the shipped render and the default solver run.
        .args(["--element-size", "0.1", "--meshing", "adaptive"])
        .args(["--threads", threads, "-q"])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let mut json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    // Wall-clock times and the process's peak memory (which depends on how many
    // worker threads have stacks) are the only things allowed to differ.
    json.as_object_mut().unwrap().remove("seconds").unwrap();
    json.as_object_mut()
        .unwrap()
        .remove("peak_memory_bytes")
        .unwrap();
    json["solve"]
        .as_object_mut()
        .unwrap()
        .remove("seconds")
        .unwrap();
    // Meshed adaptively: its refinement's own wall time too.
    json["solve"]["refinement"]
        .as_object_mut()
        .expect("the Cornell box is meshed adaptively")
        .remove("regather_seconds")
        .unwrap();
    (std::fs::read(&png).unwrap(), json)
}

#[test]
fn one_and_two_threads_give_identical_png_and_report() {
    let dir = std::env::temp_dir().join(format!("diffusor-determinism-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (png1, report1) = render("1", &dir);
    let (png2, report2) = render("2", &dir);
    assert!(report1["shots"].as_u64().unwrap() > 10, "{report1}");
    assert_eq!(report1, report2);
    assert!(png1 == png2, "the PNGs differ");
    std::fs::remove_dir_all(&dir).unwrap();
}
