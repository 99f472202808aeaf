//! Calculation grids against closed forms: a workplane and vertical grids
//! under a point light over a black floor read E = I·cos θ / r² at every
//! point; a photometric scene reads 683 × Y of its radiometric twin; a point
//! inside a closed object is flagged.

use crate::support::scene;
use diffusor::color::luminance;
use diffusor::final_gather::FinalGather;
use diffusor::grid::{self, GridLayout, GridReading};
use diffusor::pipeline;
use diffusor::scene::{GatherSettings, Scene, Units};
use glam::{DVec3, Vec3};

/// A black (ρ = 0) 2 m × 2 m floor at y = 0 facing up, with `lights`,
/// `grids`, `extra` objects and `units`.
fn black_floor(units: &str, lights: &str, grids: &str, extra: &str) -> Scene {
    scene(&format!(
        r#"(
        units: {units},
        materials: {{ "black": (reflectance: (0, 0, 0)) }},
        objects: [
            (name: "floor", material: "black",
             shape: Quad([(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)])),
            {extra}
        ],
        lights: [{lights}],
        grids: [{grids}],
        camera: (eye: (0, 3, 0.01), target: (0, 0, 0), fov_y_degrees: 60, width: 32, height: 32),
        mesh: (element_size: 0.5, meshing: Uniform),
        solver: (residual: 1e-6),
    )"#
    ))
}

/// Every grid of `scene` laid out and read by the default final gather.
fn read(scene: &Scene) -> Vec<(GridLayout, Vec<GridReading>)> {
    let solved = pipeline::prepare(scene)
        .unwrap()
        .solve(scene, |_| true)
        .unwrap();
    let gather = FinalGather::new(
        &solved.mesh,
        &solved.caster,
        &solved.solution,
        GatherSettings::default(),
        scene.solver.seed,
    );
    scene
        .grids
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let l = grid::layout(g).unwrap();
            let r = grid::evaluate(&l, &gather, &solved.caster, solved.mesh.scene_diagonal, i);
            (l, r)
        })
        .collect()
}

/// I·max(0, cos θ)/r² in f64 at `x` with normal `n` from a light at `light`.
fn point_light_irradiance(intensity: Vec3, light: Vec3, x: Vec3, n: Vec3) -> DVec3 {
    let d = light.as_dvec3() - x.as_dvec3();
    let r2 = d.length_squared();
    intensity.as_dvec3() * (n.as_dvec3().dot(d) / r2.sqrt()).max(0.0) / r2
}

/// Relative tolerance of a grid point's direct light from a point light: the
/// gather measures 1e-6 of the scene's diagonal (2.83 m) off the point along
/// its normal, which moves E = I·h/r³ (h the light's height over the grid's
/// plane) by at most 2·lift/h relative, since |∂ln E/∂h| = |1/h − 3h/r²| ≤
/// 2/h: 4.7e-6 for h = 1.2 m, 5.7e-6 for h = 1 m; f32 arithmetic of r², the
/// cosine and the quotient adds a few ulp (≈ 3e-7). 2e-5 is over 3× the sum.
const POINT_LIGHT_TOLERANCE: f64 = 2e-5;

const LIGHT: &str = "Point(position: (0.3, 2.0, -0.2), intensity: (10, 20, 5))";

/// A workplane at 0.8 m, 4 m × 4 m at 0.5 m (8 × 8 points), under a point
/// light 1.2 m above it: the floor is black and there is nothing else, so
/// the only light is the light's, exact: E = I·cos θ/r² at every point.
#[test]
fn a_workplane_under_a_point_light_reads_the_inverse_square_law() {
    let s = black_floor(
        "Radiometric",
        LIGHT,
        r#"(name: "desk", kind: Workplane(height: 0.8),
            over: Polygon([(-2, -2), (2, -2), (2, 2), (-2, 2)]), spacing: Fixed(0.5))"#,
        "",
    );
    let grids = read(&s);
    let (layout, readings) = &grids[0];
    assert_eq!(layout.points.len(), 64);
    let mut checked = 0;
    for (p, r) in layout.points.iter().zip(readings) {
        let want = point_light_irradiance(
            Vec3::new(10.0, 20.0, 5.0),
            Vec3::new(0.3, 2.0, -0.2),
            p.position,
            p.normal,
        );
        for c in 0..3 {
            let rel = (r.irradiance[c] as f64 - want[c]).abs() / want[c];
            assert!(
                rel < POINT_LIGHT_TOLERANCE,
                "{}: {} vs {want}",
                p.position,
                r.irradiance
            );
        }
        assert!(!r.inside);
        checked += 1;
    }
    assert_eq!(checked, 64);
}

/// The same scene written in photometric units with every intensity × 683
/// (candela) is the same light: its grid reads 683 × Y(E) lux of the
/// radiometric one. Tolerance 1e-6 relative: 6830 cd × (1/683) is 10 W/sr to
/// about one f32 ulp (1.2e-7) and the two reports' products round once more
/// each; 1e-6 is 8 ulp.
#[test]
fn a_photometric_scene_reads_683_times_the_luminance_of_its_twin() {
    let grid = r#"(name: "desk", kind: Workplane(height: 0.8),
        over: Polygon([(-2, -2), (2, -2), (2, 2), (-2, 2)]), spacing: Auto)"#;
    let radiometric = black_floor("Radiometric", LIGHT, grid, "");
    let photometric = black_floor(
        "Photometric",
        "Point(position: (0.3, 2.0, -0.2), intensity: (6830, 13660, 3415))",
        grid,
        "",
    );
    let (a, b) = (read(&radiometric), read(&photometric));
    // Auto over 4 m: p = 0.2 × 5^log10(4) = 0.527 m, ⌈4/0.527⌉ = 8 per side.
    assert_eq!(a[0].0.cells, [8, 8]);
    assert_eq!(a[0].1.len(), b[0].1.len());
    let mut checked = 0;
    for (ra, rb) in a[0].1.iter().zip(&b[0].1) {
        let lux = Units::Photometric.illuminance(rb.irradiance);
        let want = 683.0 * luminance(ra.irradiance);
        assert!(((lux - want) / want).abs() < 1e-6, "{lux} vs {want}");
        checked += 1;
    }
    assert_eq!(checked, 64);
}

/// A vertical grid on the plane z = 0 (x from −1 to 1, y from 0.5 to 2.5,
/// 0.5 m: 4 × 4 points) facing +z (`Right` of +x) towards a lamp on the wall
/// opposite, 1 m out, reads I·cos θ/r² on its horizontal normal; the same
/// grid facing `Left` (−z) has the lamp behind it and reads exactly 0.
#[test]
fn a_vertical_grid_facing_a_wall_lamp_reads_it_and_its_back_reads_nothing() {
    let lamp = Vec3::new(0.2, 1.4, 1.0);
    let s = black_floor(
        "Radiometric",
        "Point(position: (0.2, 1.4, 1.0), intensity: (3, 3, 3))",
        r#"(name: "facing", kind: Vertical(from: (-1, 0), to: (1, 0), bottom: 0.5, top: 2.5, facing: Right), spacing: Fixed(0.5)),
           (name: "away", kind: Vertical(from: (-1, 0), to: (1, 0), bottom: 0.5, top: 2.5, facing: Left), spacing: Fixed(0.5))"#,
        "",
    );
    let grids = read(&s);
    let mut checked = 0;
    for (p, r) in grids[0].0.points.iter().zip(&grids[0].1) {
        assert_eq!(p.normal, Vec3::Z);
        assert_eq!(p.position.z, 0.0);
        let want = point_light_irradiance(Vec3::splat(3.0), lamp, p.position, p.normal);
        let rel = (r.irradiance.x as f64 - want.x).abs() / want.x;
        assert!(
            rel < POINT_LIGHT_TOLERANCE,
            "{}: {} vs {want}",
            p.position,
            r.irradiance
        );
        checked += 1;
    }
    assert_eq!(checked, 16);
    assert_eq!(grids[1].1.len(), 16);
    assert!(grids[1].0.points.iter().all(|p| p.normal == Vec3::NEG_Z));
    assert!(grids[1].1.iter().all(|r| r.irradiance == Vec3::ZERO));
}

/// A closed block from y = 0.5 to 1 over |x|, |z| ≤ 0.5 holds the four
/// central points of a 0.5 m workplane at 0.8 m over 2 m × 2 m (centres at
/// ±0.25, ±0.75): those are flagged inside and read nothing (the block's top
/// is between them and the light); the twelve outside are not flagged.
#[test]
fn points_inside_a_closed_object_are_flagged() {
    let s = black_floor(
        "Radiometric",
        LIGHT,
        r#"(name: "desk", kind: Workplane(height: 0.8),
            over: Polygon([(-1, -1), (1, -1), (1, 1), (-1, 1)]), spacing: Fixed(0.5))"#,
        r#"(name: "block", material: "black", shape: Box(min: (-0.5, 0.5, -0.5), max: (0.5, 1.0, 0.5))),"#,
    );
    let grids = read(&s);
    let (layout, readings) = &grids[0];
    let inside: Vec<bool> = readings.iter().map(|r| r.inside).collect();
    assert_eq!(inside.iter().filter(|&&b| b).count(), 4);
    for (p, r) in layout.points.iter().zip(readings) {
        let central = p.position.x.abs() < 0.5 && p.position.z.abs() < 0.5;
        assert_eq!(r.inside, central, "{}", p.position);
        if central {
            assert_eq!(r.irradiance, Vec3::ZERO);
        }
    }
    assert_eq!(layout.points.len(), 16);
}
