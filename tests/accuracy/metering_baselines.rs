//! Incident metering against reflected-light baselines: the same room, dark
//! ("coal", reflectance 0.2) and bright ("snow", 0.9), under the same light (a
//! ceiling lamp behind the camera, so that no view is dominated by the lamp
//! itself). Only incident metering keeps the first dark and the second bright.
//!
//! Also included by path in `examples/accuracy_tables.rs`, which writes the
//! side-by-side table of docs/accuracy-tables.md with [`mean_display`].

#![allow(dead_code)] // the example uses what the tests do not, and back

use crate::support;

use diffusor::color::luminance;
use diffusor::pipeline;

/// The room at reflectance `rho`, metered by `mode` (RON `MeteringMode`).
pub fn room(rho: f32, mode: &str) -> String {
    format!(
        r#"(
        materials: {{
            "surface": (reflectance: ({rho}, {rho}, {rho})),
            "lamp": (reflectance: ({rho}, {rho}, {rho}), emission: (20, 20, 20)),
        }},
        objects: [
            (name: "room", shape: Box(min: (0, 0, 0), max: (3, 2.5, 4), inward: true), material: "surface"),
            (name: "lamp", shape: Quad([(1.2, 2.49, 3.2), (1.8, 2.49, 3.2), (1.8, 2.49, 3.8), (1.2, 2.49, 3.8)]), material: "lamp"),
            (name: "table", shape: Box(min: (0.8, 0, 0.8), max: (1.6, 0.7, 1.6)), material: "surface"),
        ],
        camera: (eye: (1.5, 1.4, 3.0), target: (1.5, 0.8, 0), fov_y_degrees: 70, width: 48, height: 48),
        mesh: (element_size: 0.2, meshing: Uniform),
        solver: (residual: 0.01),
        metering: (mode: {mode}),
    )"#
    )
}

/// Mean display luminance (before sRGB) over the covered pixels.
pub fn mean_display(rho: f32, mode: &str) -> f32 {
    let r = pipeline::render(&support::scene(&room(rho, mode)), |_| true).unwrap();
    let shown: Vec<f32> = r
        .image
        .pixels
        .iter()
        .filter(|p| p.max_element() > 0.0)
        .map(|&p| luminance(r.mapping.display(p)))
        .collect();
    shown.iter().sum::<f32>() / shown.len() as f32
}

/// The metering law itself, where it is exact: a grey card of albedo a at the
/// diffusors' median irradiance E_med has radiance a·E_med/π and shows at
/// c·m·a·E_med/π = a (m = π/E_med, c = 1). So the two middle diffusors, whose
/// mean is the median, show a card of the room's albedo at exactly that albedo
/// on average: 0.2 in the coal room, 0.9 in the snow room, a ratio of 0.2/0.9 =
/// 0.222 (f32 rounding: 1e-5). Swapping m's numerator, dropping c or taking
/// the mean instead of the median moves it.
#[test]
fn a_grey_card_at_the_median_diffusor_shows_its_albedo() {
    use glam::Vec3;
    use std::f32::consts::PI;
    for rho in [0.2f32, 0.9] {
        let r = pipeline::render(&support::scene(&room(rho, "Incident")), |_| true).unwrap();
        let mut scalars: Vec<f32> = r.metering.diffusors.iter().map(|d| d.scalar).collect();
        scalars.sort_by(f32::total_cmp);
        let n = scalars.len();
        assert!(n >= 50, "{n} diffusors");
        let middle: Vec<f32> = if n % 2 == 1 {
            vec![scalars[n / 2]]
        } else {
            vec![scalars[n / 2 - 1], scalars[n / 2]]
        };
        let shown = middle
            .iter()
            .map(|&e| luminance(r.mapping.display(Vec3::splat(rho * e / PI))))
            .sum::<f32>()
            / middle.len() as f32;
        println!("albedo {rho}: a card at the median diffusor shows {shown:.5}");
        assert!((shown - rho).abs() < 1e-5, "albedo {rho} shows {shown}");
    }
}

/// Whole images. Incident metering: the coal room's mean display luminance is
/// below 0.4 of the snow room's. The exact figure is not a closed form (each
/// room's pixels spread about its median differently: more interreflection
/// evens out the snow room's light, and the snow room's brightest pixels clip),
/// so this is a direction check with margin; the exact law is the grey-card
/// test above, and the measured ratio (0.27) is reported by
/// `cargo test --test accuracy metering_baselines:: -- --nocapture`.
///
/// Mean-value metering's coal ≈ snow is **bookkeeping**, true by construction:
/// the scale is computed from the same pixels it is applied to, so both rooms'
/// mean display value is 1/2 up to clipping whatever the albedo. It stays as a
/// check that the mode is wired to the pixels; the scale's formula is
/// `display_mapping::tests::mean_maps_the_mean_to_one_half_whatever_the_level`.
#[test]
fn incident_metering_keeps_coal_dark_and_reflected_metering_does_not() {
    let coal = mean_display(0.2, "Incident");
    let snow = mean_display(0.9, "Incident");
    println!(
        "incident: coal {coal:.3}, snow {snow:.3}, ratio {:.3}",
        coal / snow
    );
    assert!(coal < 0.4 * snow, "incident: coal {coal} vs snow {snow}");
    let coal = mean_display(0.2, "Mean");
    let snow = mean_display(0.9, "Mean");
    println!(
        "mean: coal {coal:.3}, snow {snow:.3}, ratio {:.3}",
        coal / snow
    );
    // Bookkeeping (see above): 1/2 each, less what clipping takes off.
    assert!(
        (coal - snow).abs() < 0.1 * snow,
        "mean: coal {coal} vs snow {snow}"
    );
    for mode in ["LogAverage", "Ward", "Fixed(0.5)"] {
        let (c, s) = (mean_display(0.2, mode), mean_display(0.9, mode));
        println!("{mode}: coal {c:.3}, snow {s:.3}, ratio {:.3}", c / s);
        assert!(c.is_finite() && s.is_finite() && c > 0.0);
    }
}

/// The exposure bias c scales what the pipeline displays: the same room at
/// c = 2 shows every unclipped pixel at exactly twice its c = 1 value (same
/// solve, same diffusors, so m is the same). Ignoring c in the display scale
/// passes every other test here.
#[test]
fn exposure_bias_doubles_the_displayed_value() {
    let render = |text: String| pipeline::render(&support::scene(&text), |_| true).unwrap();
    let plain = render(room(0.2, "Incident"));
    let biased = render(room(0.2, "Incident").replace(
        "metering: (mode: Incident)",
        "metering: (mode: Incident, exposure_bias: 2)",
    ));
    assert_eq!(biased.metering.exposure_bias, 2.0);
    assert_eq!(plain.metering.scale, biased.metering.scale);
    let mut compared = 0;
    for (&a, &b) in plain.image.pixels.iter().zip(&biased.image.pixels) {
        let (da, db) = (plain.mapping.display(a), biased.mapping.display(b));
        if a.max_element() > 0.0 && db.max_element() < 1.0 {
            assert!((db - 2.0 * da).abs().max_element() <= 1e-6, "{da} {db}");
            compared += 1;
        }
    }
    // Most of the coal room is below display 1/2 at c = 1.
    assert!(
        compared > plain.image.pixels.len() / 2,
        "{compared} pixels compared"
    );
}

#[test]
fn cli_metering_flag_parses_every_mode() {
    use diffusor::scene::MeteringMode;
    for m in ["incident", "mean", "log-average", "ward", "fixed:3"] {
        assert!(m.parse::<MeteringMode>().is_ok(), "{m}");
    }
}
