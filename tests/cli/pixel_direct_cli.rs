//! `diffusor render --pixel-direct N`: the view with the direct light at every
//! pixel sample, its note in the report, and the flags it refuses.

use crate::pixel_view_cli::render_small_cornell as render;
use std::path::PathBuf;

fn dir(name: &str) -> PathBuf {
    crate::support::test_dir("pixel-direct-cli", name)
}

#[test]
fn a_view_with_direct_light_per_pixel_is_written_and_says_so_in_the_report() {
    crate::pixel_view_cli::assert_rendered_with_note(
        &dir("written"),
        &["--pixel-direct", "8"],
        "direct light in every pixel (8 shadow rays",
    );
}

#[test]
fn a_view_with_direct_light_per_pixel_refuses_no_rays_the_gathers_and_false_colour() {
    let d = dir("refused");
    let zero = render(&d, &["--pixel-direct", "0"]);
    assert_eq!(zero.status.code(), Some(2), "usage error");
    for other in [["--gather", "16"], ["--pixel-gather", "16"]] {
        let both = render(&d, &[&["--pixel-direct", "8"][..], &other[..]].concat());
        assert_eq!(both.status.code(), Some(2), "usage error with {other:?}");
    }
    let false_colour = render(&d, &["--pixel-direct", "8", "--false-color", "illuminance"]);
    assert!(!false_colour.status.success());
    let err = String::from_utf8_lossy(&false_colour.stderr);
    assert!(err.contains("does not take --pixel-direct"), "{err}");
    assert!(!d.join("out.png").exists(), "nothing written");
}

/// The Cornell box's scene file asks for this view (`shading.view:
/// PixelDirect(32)`), so a plain render is one; `--interpolated` turns it
/// back into the solution's own raster, and false colour (the solution's
/// values) is not refused for it.
#[test]
fn the_scene_files_shading_is_the_renders_default_and_interpolated_turns_it_off() {
    let d = dir("scene");
    let notes = |flags: &[&str]| -> Vec<String> {
        let report = d.join("report.json");
        let out = render(
            &d,
            &[flags, &["--report", report.to_str().unwrap()]].concat(),
        );
        assert!(
            out.status.success(),
            "{flags:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        json["notes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_str().unwrap().to_owned())
            .collect()
    };
    let per_pixel = |notes: &[String]| {
        notes
            .iter()
            .any(|n| n.contains("direct light in every pixel"))
    };
    let plain = notes(&[]);
    assert!(
        plain
            .iter()
            .any(|n| n.contains("direct light in every pixel (32 shadow rays")),
        "{plain:?}"
    );
    assert!(!per_pixel(&notes(&["--interpolated"])), "--interpolated");
    assert!(!per_pixel(&notes(&["--gather", "16"])), "--gather");
    assert!(
        !per_pixel(&notes(&["--false-color", "illuminance"])),
        "false colour"
    );
    let both = render(&d, &["--interpolated", "--pixel-direct", "8"]);
    assert_eq!(both.status.code(), Some(2), "usage error");
}
