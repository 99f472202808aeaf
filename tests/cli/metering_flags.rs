//! `render`'s incident-metering flags: each reaches the setting it overrides
//! (read back from the report), a bad value is named with its setting, and the
//! summary line counts the diffusors that missed.

use std::process::{Command, Output};

fn diffusor(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn metering_flags_reach_the_report() {
    let dir = std::env::temp_dir().join(format!("diffusor-meter-flags-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("out.png");
    let json = dir.join("report.json");
    let run = diffusor(&[
        "render",
        "scenes/cornell-box.ron",
        "-o",
        png.to_str().unwrap(),
        "--report",
        json.to_str().unwrap(),
        "--element-size",
        "0.1",
        "--width",
        "32",
        "--height",
        "32",
        "--exposure",
        "-1",
        "--meter-grid",
        "4x3",
        "--meter-scalar",
        "max",
        "--meter-statistic",
        "percentile:75",
        "--clip",
        "hue",
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let m = &r["metering"];
    // c = 2^−1.
    assert_eq!(m["exposure_bias"], 0.5, "{m}");
    // 4 × 3 rays: diffusors and misses add up to 12.
    let count = m["diffusors"].as_array().unwrap().len() as u64;
    assert_eq!(count + m["missed"].as_u64().unwrap(), 12, "{m}");
    assert_eq!(m["statistic"]["Percentile"], 75.0, "{m}");
    assert_eq!(m["clip"], "Hue", "{m}");
    assert_eq!(r["display_mapping"]["Linear"]["clip"], "Hue", "{r}");
    // The max scalar: every diffusor's scalar is its largest channel.
    for d in m["diffusors"].as_array().unwrap() {
        let e: Vec<f64> = d["irradiance"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let max = e.iter().copied().fold(0.0, f64::max);
        assert!(
            (d["scalar"].as_f64().unwrap() - max).abs() <= 1e-6 * max,
            "{d}"
        );
    }
    assert!(stderr.contains(" missed, "), "{stderr}");
    assert!(stderr.contains("exposure bias c = 0.5000"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_metering_flags_are_named_with_their_setting() {
    let cases: [(&[&str], &str); 4] = [
        (&["--meter-grid", "0x3"], "metering.grid (--meter-grid)"),
        (
            &["--meter-statistic", "percentile:101"],
            "metering.statistic (--meter-statistic)",
        ),
        (
            &["--exposure", "nan"],
            "metering.exposure_bias (--exposure)",
        ),
        (&["--meter-grid", "4by3"], "expected N or NxM"),
    ];
    for (flags, expected) in cases {
        let run = diffusor(
            &[
                &[
                    "render",
                    "scenes/cornell-box.ron",
                    "-o",
                    "/nonexistent/x.png",
                ][..],
                flags,
            ]
            .concat(),
        );
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{flags:?}");
        assert!(stderr.contains(expected), "{flags:?}: {stderr}");
    }
}
