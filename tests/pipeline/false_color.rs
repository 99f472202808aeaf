//! False colour against a closed form: a black floor under a point light,
//! E = I·cos θ / r², rendered as illuminance in lux. The pixel at a point of
//! known E shows the colour of that E; the isolines sit at the radii where E
//! equals the tick values; the legend has labels.

use crate::support;
use diffusor::false_color::{FalseColor, Quantity, Range, Scale, TICK_INTERVALS, map_srgb};
use diffusor::pipeline;
use diffusor::scene::Scene;
use diffusor::view::Samples;
use diffusor::view::false_color::{ISOLINE, LegendLayout, QuantityImage, with_legend};

/// Light height above the floor, metres.
const H: f64 = 1.0;
/// Intensity, cd per channel (683 cd = 1 W·sr⁻¹ per channel, white).
const I_CD: f64 = 683.0;
/// Element edge, metres.
const ELEMENT: f64 = 0.05;
/// Image size, pixels (square).
const SIZE: u32 = 256;

fn scene() -> Scene {
    let text = format!(
        r#"(
        units: Photometric,
        materials: {{ "black": (reflectance: (0, 0, 0)) }},
        objects: [
            (name: "floor", material: "black",
             shape: Quad([(-2, 0, 2), (2, 0, 2), (2, 0, -2), (-2, 0, -2)])),
        ],
        lights: [Point(position: (0, {H}, 0), intensity: ({I_CD}, {I_CD}, {I_CD}))],
        camera: (eye: (0, 3, 0.01), target: (0, 0, 0), fov_y_degrees: 70,
                 width: {SIZE}, height: {SIZE}),
        mesh: (element_size: {ELEMENT}, meshing: Uniform),
        solver: (residual: 1e-6),
    )"#
    );
    support::scene(&text)
}

/// E in lux at distance `rho` from the foot of the light: Y of white is 1, so
/// 683·Y(E) = I_cd · H / (H² + ρ²)^{3/2}.
fn lux(rho: f64) -> f64 {
    I_CD * H / (H * H + rho * rho).powf(1.5)
}

/// The radius at which E = `e` lux (the closed form inverted).
fn radius_of(e: f64) -> f64 {
    ((I_CD * H / e).powf(2.0 / 3.0) - H * H).sqrt()
}

/// The floor point under pixel (x, y)'s centre, as (x, z).
fn floor_point(scene: &Scene, x: u32, y: u32) -> (f64, f64) {
    let c = &scene.camera;
    let d = c.ray_direction(x as f32 + 0.5, y as f32 + 0.5).as_dvec3();
    let e = c.eye.as_dvec3();
    let t = -e.y / d.y;
    (e.x + t * d.x, e.z + t * d.z)
}

/// Linear interpolation on a triangle of diameter d errs by at most
/// ½·M·d², M the largest second directional derivative. E(ρ) = I·H/(H²+ρ²)^{3/2}
/// has its largest curvature at ρ = 0 (radially and tangentially 3·I/H⁴;
/// elsewhere the radial one, 3·I·H·(4ρ² − H²)/(H²+ρ²)^{7/2}, stays below it),
/// and an element's triangles have diameter √2·ELEMENT: bound 3·I/H⁴·ELEMENT².
fn interpolation_bound() -> f64 {
    0.5 * 3.0 * I_CD / H.powi(4) * 2.0 * ELEMENT * ELEMENT
}

/// Pixels at known E show its colour. One sample per pixel (at its centre),
/// so a pixel's quantity is the interpolant at the floor point under the
/// centre, within [`interpolation_bound`] of the closed form (5.1 lx of 683;
/// the solver's own error, f32 rounding, is 1e-5 relative:
/// accuracy `lights::a_point_light_gives_i_cos_over_r_squared_on_a_black_plane`).
/// The colour is then the map's over E ± that bound, each channel ±1 code for
/// 8-bit rounding. Would catch colours interpolated instead of the quantity
/// (wrong between vertices), a wrong quantity (E vs L, or missing 683), or a
/// range mapped the wrong way.
#[test]
fn a_pixel_shows_the_colour_of_the_closed_form_illuminance() {
    let scene = scene();
    let solved = pipeline::solve(&scene, |_| true).unwrap();
    let values = Quantity::Illuminance.per_vertex(scene.units, &solved.mesh, &solved.solution);
    let image = QuantityImage::new(&scene.camera, &solved.mesh, &values, Samples::ONE);
    let mapping = FalseColor::new(
        Quantity::Illuminance,
        scene.units,
        Scale::Linear,
        Some(Range {
            low: 0.0,
            high: 700.0,
        }),
        image.max(),
        "--range",
    )
    .unwrap();
    assert_eq!(mapping.unit, "lx");
    let pixels = image.pixels(&mapping, false);
    let bound = interpolation_bound();
    let mut checked = 0;
    let y = SIZE / 2;
    for x in (SIZE / 2..SIZE - 8).step_by(8) {
        let (px, pz) = floor_point(&scene, x, y);
        if px.abs() > 1.95 || pz.abs() > 1.95 {
            continue;
        }
        let expected = lux(px.hypot(pz));
        let k = (y * SIZE + x) as usize;
        let (q, coverage) = image.value(k).expect("floor under the pixel");
        assert_eq!(coverage, 1.0);
        assert!(
            (q as f64 - expected).abs() <= bound,
            "pixel {x}: {q} lx, closed form {expected}, bound {bound}"
        );
        let got = &pixels[3 * k..3 * k + 3];
        let (lo, hi) = (0..=64).fold(([255u8; 3], [0u8; 3]), |(lo, hi), i| {
            let e = expected - bound + 2.0 * bound * i as f64 / 64.0;
            let c = mapping.srgb(e as f32);
            (
                [0, 1, 2].map(|n| lo[n].min(c[n])),
                [0, 1, 2].map(|n| hi[n].max(c[n])),
            )
        });
        for n in 0..3 {
            assert!(
                got[n] + 1 >= lo[n] && got[n] <= hi[n].saturating_add(1),
                "pixel {x} ({expected} lx): {got:?} outside {lo:?}..{hi:?}"
            );
        }
        checked += 1;
    }
    // From the centre to x = 1.95 m: ρ/pixel ≈ 2·3·tan 35°/256 = 0.0164 m,
    // so about 119 pixels, one in eight checked.
    assert!(checked >= 12, "{checked} pixels checked");
}

/// Isolines at the tick values sit at the closed-form radii. Along the row
/// through the light's foot, going outward, E falls, and the isoline pixel is
/// the last one whose value is still at or above the tick. Its floor point
/// lies within one pixel of the radius where E equals the tick, plus the
/// radius error the interpolation's bound allows: δρ = bound / |dE/dρ| there.
/// Would catch isolines at other values than the legend's ticks, isolines
/// drawn from colours, or a shifted range.
#[test]
fn isolines_pass_at_the_radius_of_each_tick_value() {
    let scene = scene();
    let solved = pipeline::solve(&scene, |_| true).unwrap();
    let values = Quantity::Illuminance.per_vertex(scene.units, &solved.mesh, &solved.solution);
    let image = QuantityImage::new(&scene.camera, &solved.mesh, &values, Samples::ONE);
    let mapping = FalseColor::new(
        Quantity::Illuminance,
        scene.units,
        Scale::Linear,
        Some(Range {
            low: 0.0,
            high: 700.0,
        }),
        0.0,
        "--range",
    )
    .unwrap();
    let pixels = image.pixels(&mapping, true);
    let y = SIZE / 2;
    let lines: Vec<u32> = (SIZE / 2..SIZE)
        .filter(|&x| {
            let k = 3 * (y * SIZE + x) as usize;
            pixels[k..k + 3] == ISOLINE
        })
        .collect();
    let ticks = mapping.ticks();
    let interior = &ticks[1..TICK_INTERVALS];
    // Radii 0.33, 0.54, 0.75, 1.02 and 1.50 m: all on the floor (±2 m) and in
    // the view (±2.1 m), one line each.
    assert_eq!(lines.len(), interior.len(), "isoline pixels {lines:?}");
    let pixel = {
        let (a, _) = floor_point(&scene, SIZE / 2, y);
        let (b, _) = floor_point(&scene, SIZE / 2 + 1, y);
        (b - a).abs()
    };
    let bound = interpolation_bound();
    let mut checked = 0;
    // Outward from the centre the values fall, so the lines meet the ticks
    // from the highest down.
    for (&x, &tick) in lines.iter().zip(interior.iter().rev()) {
        let (px, pz) = floor_point(&scene, x, y);
        let rho = px.hypot(pz);
        let want = radius_of(tick as f64);
        let slope = 3.0 * I_CD * H * want / (H * H + want * want).powf(2.5);
        let tolerance = pixel + bound / slope;
        assert!(
            (rho - want).abs() <= tolerance,
            "tick {tick} lx: isoline at ρ = {rho:.4} m, closed form {want:.4} m, tolerance {tolerance:.4}"
        );
        checked += 1;
    }
    assert_eq!(checked, 5);
}

/// The legend: the bar shows the map from the bottom (first colour) to the
/// top (last colour), and the label column holds text (dark pixels) at the
/// default-like size; below 160 px there is no text. Would catch a legend
/// drawn upside down, labels missing (the font not drawing), or text drawn
/// into a panel too small to read.
#[test]
fn the_legend_has_a_bar_and_labels() {
    let mapping = FalseColor::new(
        Quantity::Illuminance,
        diffusor::units::Units::Photometric,
        Scale::Log,
        None,
        500.0,
        "--range",
    )
    .unwrap();
    let mut checked = 0;
    for height in [240u32, 120] {
        let width = 10;
        let blank = vec![255u8; (3 * width * height) as usize];
        let (pixels, wide) = with_legend(&blank, width, height, &mapping).unwrap();
        let layout = LegendLayout::for_height(height);
        assert_eq!(wide, width + layout.width);
        let at = |x: u32, y: u32| {
            let k = 3 * (y * wide + width + x) as usize;
            [pixels[k], pixels[k + 1], pixels[k + 2]]
        };
        let mid_bar = (layout.bar_x.0 + layout.bar_x.1) / 2;
        // Just inside the ends (the end rows carry tick marks): the bottom is
        // the map's first colour end, the top its last.
        let (top, bottom) = layout.bar_y;
        let span = (bottom - top) as f32;
        assert_eq!(at(mid_bar, bottom - 1), map_srgb(1.0 / span));
        assert_eq!(at(mid_bar, top + 1), map_srgb((span - 1.0) / span));
        let sum = |c: [u8; 3]| c.iter().map(|&v| v as u32).sum::<u32>();
        assert!(sum(at(mid_bar, bottom - 1)) < sum(at(mid_bar, top + 1)));
        // Dark pixels right of the ticks: the labels.
        let label_x = layout.tick_end() + 1;
        let dark = (label_x..layout.width)
            .flat_map(|x| (0..height).map(move |y| (x, y)))
            .filter(|&(x, y)| at(x, y).iter().all(|&c| c < 128))
            .count();
        if height >= 160 {
            assert!(
                dark > 100,
                "{dark} dark pixels in the labels at {height} px"
            );
        } else {
            assert_eq!(layout.font, 0);
            assert_eq!(dark, 0, "no text below 160 px");
        }
        checked += 1;
    }
    assert_eq!(checked, 2);
}
