//! The view gathered at every pixel (`render --pixel-gather`,
//! `view::pixel_gather`) against closed forms: the furnace seen from inside,
//! and a point light's pool of light on a plane, pixel by pixel against the
//! rasterized view of a fine mesh (whose projection is written independently
//! of the camera rays the gather casts).

use crate::support;
use diffusor::pipeline::RenderOptions;
use diffusor::scene::GatherSettings;
use diffusor::view::Samples;
use glam::Vec3;

fn gathered(rays: u32, samples: Samples) -> RenderOptions {
    RenderOptions {
        samples,
        pixel_gather: Some(GatherSettings::with_indirect(rays)),
        ..RenderOptions::default()
    }
}

/// Inside a closed box whose faces all emit Le and reflect ρ, every pixel
/// shows L = Le/(1 − ρ).
///
/// Tolerance 0.5 %: the direct part is exact here (Lambert's factor of each
/// emitting piece, nothing occludes, so the visible fraction is 1 without
/// noise), and the indirect part reads ρ × the solution's reflected radiance,
/// which `furnace::furnace_holds` bounds by 0.5 % at every vertex (the
/// solution is uniform to that, so the cosine rays add no noise beyond it).
#[test]
fn the_furnace_seen_from_inside_is_le_over_one_minus_rho_at_every_pixel() {
    let rho = 0.5f32;
    let image = support::rendered_image(
        &support::emitting_box(rho),
        &gathered(64, Samples::new(2).unwrap()),
    );
    assert_eq!(image.pixels.len(), 24 * 24);
    let worst = support::worst_pixel(&image.pixels, 1.0 / (1.0 - rho));
    assert!(worst < 0.005, "worst pixel off by {:.4} %", 100.0 * worst);
}

/// A point light of intensity I at height h over a grey plane (ρ = 0.5, alone:
/// no indirect light): the gathered view and the rasterized view of a fine
/// mesh agree pixel by pixel (one sample at each pixel's centre in both).
///
/// Tolerance per pixel: the raster's linear interpolation of L = ρE/π over a
/// right triangle with legs d, at most ½·M·R² with R = d/√2 its circumradius
/// and M the largest second derivative of L on the plane, 3ρI/(πh⁴) (under the
/// light, where E = I·h/(h² + r²)^{3/2} curves most); plus 1e-5 of the peak
/// for f32 and the receivers' lift and inset (`support::pool_peak_and_raster_bound`). The light stands off the view's
/// centre, so a view flipped, mirrored or shifted by a pixel is off by far
/// more than that.
#[test]
fn a_point_lights_pool_matches_the_rasterized_closed_form_pixel_by_pixel() {
    let d = 0.02f32;
    let scene = support::point_light_pool(d);
    let raster = support::rendered_image(
        &scene,
        &RenderOptions {
            samples: Samples::ONE,
            ..RenderOptions::default()
        },
    );
    let gathered = support::rendered_image(&scene, &gathered(16, Samples::ONE));
    let (peak, tolerance) = support::pool_peak_and_raster_bound(d);
    let mut worst = 0.0f32;
    let mut brightest = 0.0f32;
    for (r, g) in raster.pixels.iter().zip(&gathered.pixels) {
        assert!(r.x > 0.0, "the plane fills the view");
        worst = worst.max((*r - *g).abs().max_element());
        brightest = brightest.max(g.x);
    }
    assert_eq!(gathered.pixels.len(), 40 * 30);
    // The pool's centre is in view: the check covers the curved part.
    assert!(brightest > 0.95 * peak, "{brightest} of {peak}");
    assert!(
        worst <= tolerance,
        "worst pixel {worst:e} against {tolerance:e} (peak {peak})"
    );
}

/// The gathered view is the same bit for bit on one thread and on two.
#[test]
fn the_gathered_view_does_not_depend_on_the_thread_count() {
    let options = gathered(32, Samples::new(2).unwrap());
    let (one, two) = (
        support::cornell_view_on(1, &options),
        support::cornell_view_on(2, &options),
    );
    assert!(one.iter().any(|p| *p != Vec3::ZERO));
    assert!(support::bits(&one) == support::bits(&two));
}
