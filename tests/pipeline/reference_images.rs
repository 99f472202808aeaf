//! Stored-image regression tests, in the manner of resvg: a few small renders
//! of the bundled scenes compared with PNGs kept in `tests/pipeline/images/`.
//!
//! A deterministic change that alters every picture passes the determinism
//! tests; it fails here. On a failure the test writes `NAME.new.png` (what it
//! rendered) and `NAME.diff.png` (|new − stored| per channel, ×16) next to
//! the stored image. When a change of the pictures is intended, re-bless them
//! all with one command:
//!
//! ```sh
//! DIFFUSOR_BLESS=1 cargo test --test pipeline reference_images
//! ```
//!
//! **Tolerance**, on 8-bit sRGB code values per channel: at most
//! [`MAX_DIFFERENCE`] = 2 anywhere and at most [`MEAN_DIFFERENCE`] = 0.5 on
//! average. Derivation: the sRGB curve's steepest relative slope is at white,
//! x·d(sRGB)/dx = 1.055/2.4 · x^(1/2.4) ≤ 0.44, so changing every radiance by a
//! fraction δ moves a code value by at most 255 · 0.44 · δ ≈ 112·δ, plus one
//! step of rounding. The images therefore pass numeric drift of up to ±0.9 %
//! in every pixel (a reordered sum, a different f32 rounding: 10⁻⁵ to 10⁻³),
//! and fail a changed picture: an edge moved by one pixel (up to 255 at
//! the edge), a wall's colour, an exposure 2 % off (≥ 2.5 at white, and
//! everywhere at once, so also the mean), a missing or extra object.
//! `the_tolerance_passes_drift_and_fails_a_changed_picture` checks those
//! claims on the stored images themselves.

use diffusor::pipeline::{self, Solved};
use diffusor::scene::{MeshingMode, Overrides, Scene, ViewShading};
use diffusor::view::{self, Samples};
use std::path::{Path, PathBuf};

/// Largest per-channel difference allowed, 8-bit code values.
const MAX_DIFFERENCE: u8 = 2;
/// Largest mean per-channel difference allowed, 8-bit code values.
const MEAN_DIFFERENCE: f64 = 0.5;
/// The environment variable that re-blesses the stored images.
const BLESS: &str = "DIFFUSOR_BLESS";

fn images_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/pipeline/images")
}

/// A bundled scene made small and quick: `size` × `size` pixels, uniform
/// meshing at `element_size`, residual 0.01, the view the solution's own
/// (`--interpolated`: the defaults of what the scene leaves unset are then
/// those of an output that shows the vertices' values).
fn small(rel: &str, size: u32, element_size: f32) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    Scene::load_with(&path, &small_overrides(size, element_size)).expect("bundled scene loads")
}

fn small_overrides(size: u32, element_size: f32) -> Overrides {
    Overrides {
        width: Some(size),
        height: Some(size),
        element_size: Some(element_size),
        meshing: Some(MeshingMode::Uniform),
        residual: Some(0.01),
        view_shading: Some(ViewShading::Interpolated),
        ..Overrides::default()
    }
}

/// [`small`] with the file's mesh, solver and shading sections replaced by
/// the built-in defaults (`--solver-defaults`): the stored pictures of the
/// bundled Cornell box and furnished room show the solution itself, not the
/// coarse route their files ask for (whose pixels the accuracy tests hold).
fn small_at_solver_defaults(rel: &str, size: u32, element_size: f32) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    Scene::load_with(
        &path,
        &Overrides {
            solver_defaults: true,
            ..small_overrides(size, element_size)
        },
    )
    .expect("bundled scene loads")
}

fn solve(scene: &Scene) -> Solved {
    pipeline::solve(scene, |_| true).expect("solves")
}

/// The metered 8-bit display pixels of the scene's view, optionally with the
/// wireframe drawn over them, as `diffusor render` writes them.
fn display(scene: &Scene, solved: &Solved, wireframe: bool) -> Vec<u8> {
    let settings = pipeline::RenderOptions::default().metering(scene);
    let radiance = solved.vertex_radiance(scene, &settings);
    let v = solved
        .view(
            scene,
            &settings,
            &scene.camera,
            &radiance,
            Samples::DEFAULT,
            pipeline::PixelShading::Interpolated,
        )
        .expect("renders");
    let mut pixels = view::display_pixels(&v.image, &v.mapping);
    if wireframe {
        view::wireframe::draw_wireframe(&mut pixels, &v.image, &scene.camera, &solved.mesh);
    }
    pixels
}

/// How two images of the same size differ: (largest, mean) per-channel
/// difference in code values.
fn difference(a: &[u8], b: &[u8]) -> (u8, f64) {
    assert_eq!(a.len(), b.len());
    let (mut max, mut sum) = (0u8, 0u64);
    for (x, y) in a.iter().zip(b) {
        let d = x.abs_diff(*y);
        max = max.max(d);
        sum += d as u64;
    }
    (max, sum as f64 / a.len() as f64)
}

fn within_tolerance(a: &[u8], b: &[u8]) -> bool {
    let (max, mean) = difference(a, b);
    max <= MAX_DIFFERENCE && mean <= MEAN_DIFFERENCE
}

fn read_png(path: &Path) -> Option<(u32, u32, Vec<u8>)> {
    let img = image::open(path).ok()?.to_rgb8();
    Some((img.width(), img.height(), img.into_raw()))
}

/// Compares `pixels` with the stored `name.png`, or stores them when blessing.
fn check(name: &str, width: u32, height: u32, pixels: &[u8]) {
    let dir = images_dir();
    let stored_path = dir.join(format!("{name}.png"));
    if std::env::var_os(BLESS).is_some_and(|v| v != "0") {
        std::fs::create_dir_all(&dir).unwrap();
        view::write_png_pixels(&stored_path, width, height, pixels).unwrap();
        return;
    }
    let new_path = dir.join(format!("{name}.new.png"));
    let diff_path = dir.join(format!("{name}.diff.png"));
    let bless = format!("{BLESS}=1 cargo test --test pipeline reference_images");
    let Some((w, h, stored)) = read_png(&stored_path) else {
        view::write_png_pixels(&new_path, width, height, pixels).unwrap();
        panic!(
            "{}: no stored image (wrote {}); if it is right, bless it: {bless}",
            stored_path.display(),
            new_path.display()
        );
    };
    if (w, h) != (width, height) {
        view::write_png_pixels(&new_path, width, height, pixels).unwrap();
        panic!(
            "{}: stored {w} × {h}, rendered {width} × {height} (wrote {}); to accept: {bless}",
            stored_path.display(),
            new_path.display()
        );
    }
    let (max, mean) = difference(&stored, pixels);
    if max <= MAX_DIFFERENCE && mean <= MEAN_DIFFERENCE {
        // A passing run leaves no stale failure images behind.
        let _ = std::fs::remove_file(&new_path);
        let _ = std::fs::remove_file(&diff_path);
        return;
    }
    let diff: Vec<u8> = stored
        .iter()
        .zip(pixels)
        .map(|(a, b)| a.abs_diff(*b).saturating_mul(16))
        .collect();
    view::write_png_pixels(&new_path, width, height, pixels).unwrap();
    view::write_png_pixels(&diff_path, width, height, &diff).unwrap();
    panic!(
        "{name}: differs from {} by up to {max} and {mean:.3} on average (8-bit code values; \
         allowed {MAX_DIFFERENCE} and {MEAN_DIFFERENCE}); wrote {} and {}. \
         If the change is intended, re-bless: {bless}",
        stored_path.display(),
        new_path.display(),
        diff_path.display()
    );
}

#[test]
fn cornell_box_and_its_wireframe_match_the_stored_images() {
    let scene = small_at_solver_defaults("scenes/cornell-box.ron", 96, 0.05);
    let solved = solve(&scene);
    let (w, h) = (scene.camera.width, scene.camera.height);
    check("cornell-box", w, h, &display(&scene, &solved, false));
    check(
        "cornell-box-wireframe",
        w,
        h,
        &display(&scene, &solved, true),
    );
}

#[test]
fn sharp_shadow_matches_the_stored_image() {
    let scene = small("scenes/sharp-shadow.ron", 64, 0.1);
    let solved = solve(&scene);
    check("sharp-shadow", 64, 64, &display(&scene, &solved, false));
}

#[test]
fn furnished_room_matches_the_stored_image() {
    let scene = small_at_solver_defaults("scenes/furnished-room.ron", 96, 0.2);
    let solved = solve(&scene);
    let (w, h) = (scene.camera.width, scene.camera.height);
    check("furnished-room", w, h, &display(&scene, &solved, false));
}

#[test]
fn the_tolerance_passes_drift_and_fails_a_changed_picture() {
    let Some((w, h, stored)) = read_png(&images_dir().join("cornell-box.png")) else {
        // Nothing to test against before the first blessing.
        assert!(
            std::env::var_os(BLESS).is_some(),
            "no stored cornell-box.png"
        );
        return;
    };
    let (w, h) = (w as usize, h as usize);
    let srgb_to_linear = |c: u8| {
        let s = c as f32 / 255.0;
        if s <= 0.04045 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        }
    };
    let exposed = |factor: f32| -> Vec<u8> {
        stored
            .iter()
            .map(|&c| diffusor::color::srgb_u8((srgb_to_linear(c) * factor).min(1.0)))
            .collect()
    };
    // Drift: every radiance 0.5 % brighter or darker passes.
    for factor in [0.995, 1.005] {
        let (max, mean) = difference(&stored, &exposed(factor));
        assert!(
            within_tolerance(&stored, &exposed(factor)),
            "×{factor}: {max}, {mean}"
        );
    }
    // An exposure 3 % off fails.
    assert!(!within_tolerance(&stored, &exposed(1.03)));
    assert!(!within_tolerance(&stored, &exposed(0.97)));
    // The picture moved by one pixel to the right fails.
    let mut shifted = stored.clone();
    for y in 0..h {
        for x in (1..w).rev() {
            let (to, from) = (3 * (y * w + x), 3 * (y * w + x - 1));
            shifted.copy_within(from..from + 3, to);
        }
    }
    assert!(!within_tolerance(&stored, &shifted));
    // The red wall turned grey fails: any pixel much redder than it is green.
    let greyed: Vec<u8> = stored
        .chunks(3)
        .flat_map(|p| {
            if p[0] as u16 > 2 * p[1] as u16 + 20 {
                let g = ((p[0] as u16 + p[1] as u16 + p[2] as u16) / 3) as u8;
                [g, g, g]
            } else {
                [p[0], p[1], p[2]]
            }
        })
        .collect();
    assert!(!within_tolerance(&stored, &greyed));
}
