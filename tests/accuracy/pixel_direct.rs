//! The view with the direct light in every pixel and the indirect
//! light interpolated (`render --pixel-direct`, `view::pixel_direct`) against
//! closed forms: the furnace seen from inside (where the split E = D + I
//! carries all of the light through both parts), and a point light's pool
//! on a plane meshed far too coarsely for its curve, pixel by pixel against
//! the rasterized view of a fine mesh.

use crate::support::{self, scene};
use diffusor::pipeline::{self, RenderOptions};
use diffusor::view::{RadianceImage, Samples};
use glam::Vec3;

fn direct(rays: u32, samples: Samples) -> RenderOptions {
    RenderOptions {
        samples,
        pixel_direct: Some(rays),
        ..RenderOptions::default()
    }
}

/// Inside a closed box whose faces all emit Le and reflect ρ, every pixel
/// shows L = Le/(1 − ρ): the direct part πLe (every face emits; nothing
/// occludes, so the visible fraction is 1 without noise and Σ F = 1) and the
/// indirect part E − D = πLe·ρ/(1 − ρ), interpolated.
///
/// Tolerance 0.5 %: the direct parts at the vertices and at the pixels are
/// Lambert's exact factors, so the only error is the solution's, which
/// `furnace::furnace_holds` bounds by 0.5 % at every vertex.
#[test]
fn the_furnace_seen_from_inside_is_le_over_one_minus_rho_at_every_pixel() {
    let rho = 0.5f32;
    let image = support::rendered_image(
        &support::emitting_box(rho),
        &direct(4, Samples::new(2).unwrap()),
    );
    assert_eq!(image.pixels.len(), 24 * 24);
    let worst = support::worst_pixel(&image.pixels, 1.0 / (1.0 - rho));
    assert!(worst < 0.005, "worst pixel off by {:.4} %", 100.0 * worst);
}

/// A point light of intensity I at height h over a grey plane (ρ = 0.5, alone:
/// no indirect light), meshed in elements of 0.5 m: the view with per-pixel
/// direct light agrees pixel by pixel with the rasterized view of a 2 cm
/// mesh, where the rasterized view of its own coarse mesh is far off (the
/// check that the direct light is not interpolated).
///
/// Tolerance per pixel: the fine raster's interpolation error ½·M·R²
/// (R = d/√2, M = 3ρI/(πh⁴) the largest second derivative of L on the
/// plane) plus 1e-5 of the peak (`support::pool_peak_and_raster_bound`). The point
/// light's direct irradiance is exact at vertices and pixels alike, so the
/// coarse mesh's indirect part, E − D, is zero to rounding.
#[test]
fn a_point_lights_pool_on_a_coarse_mesh_matches_the_fine_rasterized_view() {
    let d = 0.02f32;
    let one = RenderOptions {
        samples: Samples::ONE,
        ..RenderOptions::default()
    };
    let fine = support::rendered_image(&support::point_light_pool(d), &one);
    let coarse_scene = support::point_light_pool(0.5);
    let coarse = support::rendered_image(&coarse_scene, &one);
    let shaded = support::rendered_image(&coarse_scene, &direct(1, Samples::ONE));
    let (peak, tolerance) = support::pool_peak_and_raster_bound(d);
    let worst = |image: &RadianceImage| {
        fine.pixels
            .iter()
            .zip(&image.pixels)
            .map(|(r, g)| (*r - *g).abs().max_element())
            .fold(0.0f32, f32::max)
    };
    assert_eq!(shaded.pixels.len(), 40 * 30);
    assert!(
        fine.pixels.iter().all(|p| p.x > 0.0),
        "the plane fills the view"
    );
    // The coarse mesh cannot show the pool: the test can tell the two apart.
    assert!(
        worst(&coarse) > 20.0 * tolerance,
        "the coarse raster is off by only {:e}",
        worst(&coarse)
    );
    assert!(
        worst(&shaded) <= tolerance,
        "worst pixel {:e} against {tolerance:e} (peak {peak})",
        worst(&shaded)
    );
}

/// The view is the same bit for bit on one thread and on two.
#[test]
fn the_view_with_direct_light_per_pixel_does_not_depend_on_the_thread_count() {
    let options = direct(8, Samples::new(2).unwrap());
    let (one, two) = (
        support::cornell_view_on(1, &options),
        support::cornell_view_on(2, &options),
    );
    assert!(one.iter().any(|p| *p != Vec3::ZERO));
    assert!(support::bits(&one) == support::bits(&two));
}

/// The furnace with an open-bottomed block resting on the floor, meshed so
/// that floor elements straddle the block's base: the floor vertices under
/// the block are hidden (they receive nothing), so the rasterized view's
/// interpolation darkens the floor in a band around the base, but the view
/// with per-pixel direct light fills their indirect light from their visible
/// neighbours, so every floor pixel is as right as the floor's visible
/// vertices.
///
/// Tolerance: a floor pixel shows Le + ρ(D + Σ w_v I_v)/π with weights
/// w_v ≥ 0 summing to 1 over the floor's visible vertices (hidden ones filled
/// from visible ones) and D the exact πLe up to the sampled visible fraction
/// of the walls the block hides. So its relative error is at most
/// ρ·(ε + 2δ): ε the solution's largest relative error at a visible floor
/// vertex (measured here), δ = 1 % for the visible fraction sampled with
/// 1024 shadow rays at the pixel and 64 at the vertex.
#[test]
fn a_block_resting_in_the_furnace_leaves_no_dark_band_around_its_base() {
    let rho = 0.5f32;
    let scene = scene(&format!(
        r#"(
        materials: {{ "wall": (reflectance: ({rho}, {rho}, {rho}), emission: (1, 1, 1)) }},
        objects: [
            (name: "floor", material: "wall", shape: Quad([(0, 0, 0), (0, 0, 1), (1, 0, 1), (1, 0, 0)])),
            (name: "ceiling", material: "wall", shape: Quad([(0, 1, 0), (1, 1, 0), (1, 1, 1), (0, 1, 1)])),
            (name: "wall x0", material: "wall", shape: Quad([(0, 0, 0), (0, 1, 0), (0, 1, 1), (0, 0, 1)])),
            (name: "wall x1", material: "wall", shape: Quad([(1, 0, 0), (1, 0, 1), (1, 1, 1), (1, 1, 0)])),
            (name: "wall z0", material: "wall", shape: Quad([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])),
            (name: "wall z1", material: "wall", shape: Quad([(0, 0, 1), (0, 1, 1), (1, 1, 1), (1, 0, 1)])),
            (name: "top", material: "wall", shape: Quad([(0.3, 0.4, 0.3), (0.3, 0.4, 0.6), (0.6, 0.4, 0.6), (0.6, 0.4, 0.3)])),
            (name: "front", material: "wall", shape: Quad([(0.3, 0, 0.3), (0.3, 0.4, 0.3), (0.6, 0.4, 0.3), (0.6, 0, 0.3)])),
            (name: "back", material: "wall", shape: Quad([(0.6, 0, 0.6), (0.6, 0.4, 0.6), (0.3, 0.4, 0.6), (0.3, 0, 0.6)])),
            (name: "left", material: "wall", shape: Quad([(0.3, 0, 0.6), (0.3, 0.4, 0.6), (0.3, 0.4, 0.3), (0.3, 0, 0.3)])),
            (name: "right", material: "wall", shape: Quad([(0.6, 0, 0.3), (0.6, 0.4, 0.3), (0.6, 0.4, 0.6), (0.6, 0, 0.6)])),
        ],
        camera: (eye: (0.5, 0.95, 0.05), target: (0.45, 0, 0.45), fov_y_degrees: 70, width: 32, height: 32),
        mesh: (element_size: 0.125, meshing: Uniform),
        // Every shot with all of 64 cells: the band's control below needs
        // the solution's own noise ε well under the band's depth.
        solver: (residual: 1e-6, max_shots: 100000, shooter_cells: 64, full_cells_share: 0),
    )"#
    ));
    let expected = 1.0 / (1.0 - rho);
    let e_star = std::f32::consts::PI * expected;
    let solved = pipeline::solve(&scene, |_| true).unwrap();
    let (mesh, caster) = (&solved.mesh, &solved.caster);
    let floor = mesh
        .patches
        .iter()
        .position(|p| scene.objects[p.object as usize].name == "floor")
        .unwrap() as u32;
    let hidden = diffusor::solve::hidden::hidden_vertices(mesh, caster);
    let on_floor = |v: usize| mesh.pieces[mesh.vertices[v].piece as usize].patch == floor;
    assert!(
        (0..hidden.len()).any(|v| hidden[v] && on_floor(v)),
        "the floor under the block is hidden"
    );
    let epsilon = (0..mesh.vertices.len())
        .filter(|&v| on_floor(v) && !hidden[v])
        .flat_map(|v| solved.solution.shown_irradiance(v).to_array())
        .map(|e| (e / e_star - 1.0).abs())
        .fold(0.0f32, f32::max);
    // Pixels whose area (a 3 × 3 grid of rays) shows only the floor.
    let camera = &scene.camera;
    let floor_pixels: Vec<usize> = (0..(camera.width * camera.height) as usize)
        .filter(|&p| {
            let (x, y) = (
                (p % camera.width as usize) as f32,
                (p / camera.width as usize) as f32,
            );
            (0..9).all(|k| {
                let (u, w) = (0.1 + 0.4 * (k % 3) as f32, 0.1 + 0.4 * (k / 3) as f32);
                let dir = camera.ray_direction(x + u, y + w);
                caster
                    .closest_hit(camera.eye, dir, 0.0, f32::INFINITY)
                    .is_some_and(|h| h.patch == floor)
            })
        })
        .collect();
    let worst = |image: &RadianceImage| {
        support::worst_pixel(floor_pixels.iter().map(|&p| &image.pixels[p]), expected)
    };
    // Both views of the one solution.
    let view = |options: &RenderOptions| {
        let settings = options.metering(&scene);
        let radiance = solved.raster_radiance(&scene, &settings, options);
        solved
            .view(
                &scene,
                &settings,
                camera,
                &radiance,
                options.samples,
                options.shading(),
            )
            .unwrap()
            .image
    };
    let samples = Samples::new(2).unwrap();
    let raster = view(&RenderOptions {
        samples,
        ..RenderOptions::default()
    });
    let shaded = view(&direct(1024, samples));
    let tolerance = rho * (epsilon + 2.0 * 0.01);
    assert!(
        floor_pixels.len() > 200,
        "{} floor pixels",
        floor_pixels.len()
    );
    assert!(
        worst(&raster) > 2.0 * tolerance,
        "the raster shows no band: {}",
        worst(&raster)
    );
    assert!(
        worst(&shaded) <= tolerance,
        "worst floor pixel off by {:.3} %, against {:.3} % (ε = {:.3} %)",
        100.0 * worst(&shaded),
        100.0 * tolerance,
        100.0 * epsilon
    );
}

/// A pixel is the coverage-weighted mean of the pieces its samples meet: an
/// emitting, non-reflecting quad (L = Le wherever it is seen) at a slant
/// across a 16 × 16 view of nothing, its edges crossing pixels at every
/// fraction (a second such panel behind the eye, out of view, lights the
/// quad for the meter). Shading once per piece must give each pixel exactly what
/// shading every sample gives (`--pixel-gather`, which shades each sample
/// on its own, here also Le or 0): the covered fraction of Le, to float
/// rounding (1e-6), and edge pixels must be there (neither 0 nor Le).
#[test]
fn a_silhouettes_pixels_keep_their_samples_coverage() {
    let tile = scene(
        r#"(
        materials: { "tile": (reflectance: (0, 0, 0), emission: (1, 1, 1)) },
        objects: [
            (name: "tile", shape: Quad([(-0.4, 0.6, 0), (0.7, 0.4, 0), (0.5, -0.7, 0), (-0.6, -0.3, 0)]), material: "tile"),
            (name: "panel behind the eye", shape: Quad([(-2, -2, -3), (2, -2, -3), (2, 2, -3), (-2, 2, -3)]), material: "tile"),
        ],
        camera: (eye: (0.1, 0, -2), target: (0, 0, 0), fov_y_degrees: 45, width: 16, height: 16),
        mesh: (element_size: 0.25, meshing: Uniform),
    )"#,
    );
    let samples = Samples::new(4).unwrap();
    let per_piece = support::rendered_image(&tile, &direct(4, samples));
    let per_sample = support::rendered_image(
        &tile,
        &RenderOptions {
            samples,
            pixel_gather: Some(diffusor::scene::GatherSettings {
                direct_samples: 16,
                indirect_samples: 16,
            }),
            ..RenderOptions::default()
        },
    );
    let mut edges = 0;
    for (a, b) in per_piece.pixels.iter().zip(&per_sample.pixels) {
        assert!((a.x - b.x).abs() < 1e-6, "{a} against {b}");
        if a.x > 0.01 && a.x < 0.99 {
            edges += 1;
        }
    }
    assert!(edges > 8, "only {edges} pixels on the tile's edges");
}

/// The shaded views take each sample's surface from the rasterizer's
/// z-buffer and its point from the camera ray's crossing of that piece
/// (`RadianceImage::front_pieces`, `Piece::traced_point`), where they once
/// cast a camera ray per sample. On the Cornell box at 48 × 48 pixels of
/// 4 × 4 samples (36 864 samples, two blocks' silhouettes, every wall's
/// corners) the two must agree: the same piece (or nothing / a back face)
/// at every sample except where the rasterizer's top-left rule and the
/// ray caster's edge slack split a sample lying on an edge between two
/// pieces, which is at most one sample in a thousand here (an edge crosses
/// ~ 4·48 samples per silhouette row, and a tie needs the sample on the
/// edge to f32 rounding); and the same point, to 1e-5 of the scene's size.
#[test]
fn the_rasterizers_samples_show_what_camera_rays_hit() {
    use diffusor::mesh::Mesh;
    use diffusor::ray_caster::RayCaster;
    use diffusor::view::{NO_FRONT, rasterize_keeping_pieces};
    let mut scene = support::cornell_at_solver_defaults();
    scene.meshing.mode = diffusor::scene::MeshingMode::Uniform;
    scene.camera.width = 48;
    scene.camera.height = 48;
    let mesh = Mesh::build(&scene, 0.1).unwrap();
    let caster = RayCaster::new(&mesh);
    let camera = &scene.camera;
    let samples = Samples::new(4).unwrap();
    let image = rasterize_keeping_pieces(
        camera,
        &mesh,
        &vec![Vec3::ONE; mesh.vertices.len()],
        samples,
    );
    let n = 4usize;
    let row_len = 48 * n;
    let (mut disagree, mut worst_point, mut shown) = (0usize, 0.0f32, 0usize);
    for y in 0..48usize {
        for x in 0..48usize {
            for j in 0..n {
                for i in 0..n {
                    let offset = samples.offset(i as u32, j as u32);
                    let dir = camera
                        .ray_direction((x as f64 + offset.x) as f32, (y as f64 + offset.y) as f32);
                    let hit = caster
                        .closest_hit(camera.eye, dir, 0.0, f32::INFINITY)
                        .filter(|h| h.front);
                    let drawn = image.front_pieces[(y * n + j) * row_len + x * n + i];
                    match hit {
                        Some(h) if h.piece == drawn => {
                            shown += 1;
                            let p = mesh.pieces[drawn as usize]
                                .traced_point(camera.eye, dir)
                                .unwrap();
                            worst_point = worst_point.max(p.distance(h.point));
                        }
                        None if drawn == NO_FRONT => {}
                        _ => disagree += 1,
                    }
                }
            }
        }
    }
    let total = 48 * 48 * n * n;
    assert!(
        shown > total / 2,
        "{shown} of {total} samples show a front face"
    );
    assert!(
        disagree * 1000 <= total,
        "{disagree} of {total} samples show another surface than their camera ray hits"
    );
    assert!(
        worst_point <= 1e-5 * mesh.scene_diagonal,
        "traced points {worst_point} m from the ray's hits"
    );
}
