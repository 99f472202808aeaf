//! `diffusor render --pixel-gather N`: the view gathered at every pixel, its
//! note in the report, and the flags it refuses.

use crate::pixel_view_cli::render_small_cornell as render;
use std::path::PathBuf;

fn dir(name: &str) -> PathBuf {
    crate::support::test_dir("pixel-gather-cli", name)
}

#[test]
fn a_gathered_view_is_written_and_says_so_in_the_report() {
    crate::pixel_view_cli::assert_rendered_with_note(
        &dir("written"),
        &["--pixel-gather", "16"],
        "final gather at every pixel sample (16 indirect",
    );
}

#[test]
fn a_gathered_view_refuses_no_rays_a_vertex_gather_and_false_colour() {
    let d = dir("refused");
    let zero = render(&d, &["--pixel-gather", "0"]);
    assert_eq!(zero.status.code(), Some(2), "usage error");
    let both = render(&d, &["--pixel-gather", "16", "--gather", "16"]);
    assert_eq!(both.status.code(), Some(2), "usage error");
    let false_colour = render(
        &d,
        &["--pixel-gather", "16", "--false-color", "illuminance"],
    );
    assert!(!false_colour.status.success());
    let err = String::from_utf8_lossy(&false_colour.stderr);
    assert!(err.contains("does not take --pixel-gather"), "{err}");
    assert!(!d.join("out.png").exists(), "nothing written");
}
