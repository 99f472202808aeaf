//! Analytic and identity tests of the solver's estimator and of the independent
//! Monte Carlo reference (docs/accuracy.md explains each tolerance).
//!
//! Every test prints its figures (`cargo test --test accuracy analytic:: -- --nocapture`).
//!
//! This file is also included by path in `examples/accuracy_tables.rs`, which
//! writes the figures the tests assert on into docs/accuracy-tables.md: each
//! test is a `pub fn …(size)` that computes its figures and a `#[test]` that
//! asserts on them at [`Size::Full`] (the example's `--quick` uses
//! [`Size::Quick`]: fewer paths, for CI's check that the tables can be made).

#![allow(dead_code)] // the example uses what the tests do not, and back

use super::cie171::Size;
use diffusor::lambert::point_to_polygon;
use diffusor::mesh::Mesh;
use diffusor::meter::irradiance_at;
use diffusor::ray_caster::RayCaster;
use diffusor::reference::Reference;
use diffusor::scene::{Scene, parse_ron};
use diffusor::solve::{ProgressiveSolver, Solution};
use glam::Vec3;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;

fn scene(text: &str) -> Scene {
    let desc = parse_ron(text, Path::new("test.ron")).unwrap();
    Scene::from_desc(desc, Path::new("test.ron"), Path::new(".")).unwrap()
}

fn solve(scene: &Scene) -> (Mesh, RayCaster, Solution) {
    let mesh = Mesh::build(scene, scene.element_size).unwrap();
    let caster = RayCaster::new(&mesh);
    let solution = ProgressiveSolver::new(&mesh, &caster, &scene.solver)
        .unwrap()
        .run(|_| true);
    (mesh, caster, solution)
}

fn quad(name: &str, material: &str, c: [[f32; 3]; 4]) -> String {
    let pts: Vec<String> = c
        .iter()
        .map(|p| format!("({}, {}, {})", p[0], p[1], p[2]))
        .collect();
    format!(
        "(name: \"{name}\", material: \"{material}\", shape: Quad([{}])),\n",
        pts.join(", ")
    )
}

/// Corner formula of the notes, signed (odd in a and b) so that rectangles add up.
fn corner_factor(a: f64, b: f64, h: f64) -> f64 {
    let (x, y) = (a / h, b / h);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
}

/// Form factor from a point (px, pz) of the floor y = 0 (normal +y) to the
/// rectangle [x0, x1] × [z0, z1] at height h facing down.
fn rect_factor(px: f64, pz: f64, [x0, x1, z0, z1]: [f64; 4], h: f64) -> f64 {
    corner_factor(x1 - px, z1 - pz, h)
        - corner_factor(x0 - px, z1 - pz, h)
        - corner_factor(x1 - px, z0 - pz, h)
        + corner_factor(x0 - px, z0 - pz, h)
}

/// A black floor (reflectance 0) with a vertex at the origin, and an emitter of
/// radiance `le` (reflectance 0) given as RON object text.
fn lamp_scene(emitter: &str, le: f32, floor_half: f32, element: f32) -> String {
    let f = floor_half;
    format!(
        "(materials: {{ \"lamp\": (reflectance: (0, 0, 0), emission: ({le}, {le}, {le})),
                        \"black\": (reflectance: (0, 0, 0)) }},
          objects: [ {floor}{emitter} ],
          camera: (eye: (0, 0.5, -3), target: (0, 0.5, 0), fov_y_degrees: 60),
          mesh: (element_size: {element}, meshing: Uniform),
        )",
        floor = quad(
            "floor",
            "black",
            [[-f, 0.0, -f], [-f, 0.0, f], [f, 0.0, f], [f, 0.0, -f]]
        ),
    )
}

/// E/(π Le) at the origin (normal +y) from the solver and from the reference.
fn factor_at_origin(text: &str, le: f32, samples: u32) -> (f64, f64, f64) {
    let s = scene(text);
    let (mesh, _, sol) = solve(&s);
    let floor = 0u32;
    assert_eq!(mesh.patches[0].object, 0);
    let e = irradiance_at(&mesh, &sol, mesh.patches[0].pieces.start, Vec3::ZERO);
    let solver = e.x as f64 / (PI * le as f64);
    let r = Reference::new(&mesh, 11).irradiance(Vec3::ZERO, Vec3::Y, Some(floor), samples, 0);
    let scale = PI * le as f64;
    (solver, r.irradiance[0] / scale, r.std_error[0] / scale)
}

/// Paths per reference point: the tests' `full`, or a sixteenth of it in
/// [`Size::Quick`] (σ four times larger).
pub fn paths(size: Size, full: u32) -> u32 {
    match size {
        Size::Full => full,
        Size::Quick => full / 16,
    }
}

/// F = E/(π Le) at a point, from the solver and from the reference, against
/// the exact factor (or the interval it is known to lie in).
#[derive(Clone, Debug)]
pub struct FactorRow {
    /// The geometry, e.g. "1, 1, 1".
    pub case: String,
    /// The exact factor lies in [lo, hi] (lo = hi for a closed form).
    pub exact: (f64, f64),
    /// The solver's factor.
    pub solver: f64,
    /// The reference's factor and its standard error.
    pub reference: (f64, f64),
}

/// The point under a rectangle's corner (a, b, h), F from the notes' closed
/// form: black floor, emitter facing down, one shot.
pub fn corner_factors(size: Size) -> Vec<FactorRow> {
    let le = 3.0;
    let mut rows = Vec::new();
    for &(a, b, h, f) in &[
        (1.0f32, 1.0f32, 1.0f32, 0.138532f64),
        (2.0, 1.0, 1.0, 0.167375),
        (1.0, 1.0, 2.0, 0.059864),
    ] {
        assert!((corner_factor(a as f64, b as f64, h as f64) - f).abs() < 1e-6);
        let emitter = quad(
            "lamp",
            "lamp",
            [[0.0, h, 0.0], [a, h, 0.0], [a, h, b], [0.0, h, b]],
        );
        let text = lamp_scene(&emitter, le, 3.0, 0.25);
        let (solver, reference, se) = factor_at_origin(&text, le, paths(size, 16384));
        rows.push(FactorRow {
            case: format!("{a}, {b}, {h}"),
            exact: (f, f),
            solver,
            reference: (reference, se),
        });
    }
    rows
}

fn factor_table(rows: &[FactorRow]) -> String {
    let mut table = String::new();
    for r in rows {
        writeln!(
            table,
            "{}: exact [{:.6}, {:.6}], solver {:.6}, reference {:.6} ± {:.6}",
            r.case, r.exact.0, r.exact.1, r.solver, r.reference.0, r.reference.1
        )
        .unwrap();
    }
    table
}

#[test]
fn point_under_rectangle_corner() {
    let rows = corner_factors(Size::Full);
    let table = factor_table(&rows);
    println!("{table}");
    assert_eq!(rows.len(), 3, "cases checked");
    for r in &rows {
        let (f, (reference, se)) = (r.exact.0, r.reference);
        // Solver: exact Lambert per source cell, unoccluded: f32 rounding plus the
        // receiver offset (1e-4 of the way to the floor's centre, 3e-4 m here,
        // times |∇F| < 0.2 /m) stay below 1e-4.
        assert!((r.solver - f).abs() < 1e-4, "{table}");
        // Reference: unbiased (no bounces on black surfaces): within 4 σ.
        assert!((reference - f).abs() < 4.0 * se, "{table}");
        assert!(se < 0.01 * f, "{table}");
    }
}

/// The point under a coaxial disk (R, h): a regular 256-gon of circumradius R
/// stands in for the disk; it lies between the disks of radius R cos(π/256)
/// and R, so F lies between their factors R²/(R² + h²).
pub fn disk_factors(size: Size) -> Vec<FactorRow> {
    let n = 256;
    let le = 2.0;
    let mut rows = Vec::new();
    for &(r, h, f) in &[(1.0f64, 1.0f64, 0.5f64), (0.5, 1.0, 0.2), (2.0, 1.0, 0.8)] {
        let disk = |r: f64| r * r / (r * r + h * h);
        assert!((disk(r) - f).abs() < 1e-12);
        let lo = disk(r * (PI / n as f64).cos());
        let pts: Vec<String> = (0..n)
            .map(|k| {
                let phi = 2.0 * PI * k as f64 / n as f64;
                format!("({}, {h}, {})", r * phi.cos(), r * phi.sin())
            })
            .collect();
        let emitter = format!(
            "(name: \"disk\", material: \"lamp\", shape: Polygon([{}])),",
            pts.join(", ")
        );
        let text = lamp_scene(&emitter, le, 3.0, 1.0);
        let (solver, reference, se) = factor_at_origin(&text, le, paths(size, 16384));
        rows.push(FactorRow {
            case: format!("{r}, {h}"),
            exact: (lo, f),
            solver,
            reference: (reference, se),
        });
    }
    rows
}

#[test]
fn point_under_coaxial_disk() {
    let rows = disk_factors(Size::Full);
    let table = factor_table(&rows);
    println!("{table}");
    assert_eq!(rows.len(), 3, "cases checked");
    for r in &rows {
        let ((lo, f), (reference, se)) = (r.exact, r.reference);
        assert!(r.solver > lo - 1e-4 && r.solver < f + 1e-4, "{table}");
        assert!(
            reference > lo - 4.0 * se && reference < f + 4.0 * se,
            "{table}"
        );
    }
}

/// Direct irradiance on a parallel plane: every floor vertex against π Le F,
/// and the reference at points off the vertices.
#[derive(Clone, Debug)]
pub struct ParallelPlane {
    /// Floor vertices compared.
    pub vertices: usize,
    /// Worst |E − E_exact| over them, W/m².
    pub worst: f64,
    /// The solver's tolerance, W/m².
    pub tolerance: f64,
    /// E at the floor point under the emitter's centre, W/m².
    pub e_max: f64,
    /// Reference points: (x, z), estimate, standard error, exact.
    pub reference: Vec<((f32, f32), f64, f64, f64)>,
}

/// A 1 × 0.6 m emitter at h = 0.8 over the floor; E at every floor vertex
/// against π Le F from the superposed corner formula.
pub fn parallel_plane(size: Size) -> ParallelPlane {
    let (le, h) = (5.0f32, 0.8f32);
    let rect = [-0.3f32, 0.7, -0.2, 0.4];
    let emitter = quad(
        "lamp",
        "lamp",
        [
            [rect[0], h, rect[2]],
            [rect[1], h, rect[2]],
            [rect[1], h, rect[3]],
            [rect[0], h, rect[3]],
        ],
    );
    let s = scene(&lamp_scene(&emitter, le, 1.5, 0.1));
    let (mesh, _, sol) = solve(&s);
    let floor = &mesh.pieces[0];
    let rect64 = rect.map(|x| x as f64);
    let mut worst = 0.0f64;
    let mut count = 0;
    for v in floor.first_vertex..floor.first_vertex + floor.vertex_count() {
        let p = mesh.vertices[v as usize].position;
        let exact = PI * le as f64 * rect_factor(p.x as f64, p.z as f64, rect64, h as f64);
        let got = sol.shown_irradiance(v as usize).x as f64;
        worst = worst.max((got - exact).abs());
        count += 1;
    }
    // Tolerance: f32 rounding and the receiver offset (≤ 1e-4 · 2.1 m into the
    // floor, |∇E| ≤ π Le · 1 /m) give ≤ 2e-4 · π Le.
    let tolerance = 2e-4 * PI * le as f64;
    let r = Reference::new(&mesh, 3);
    let reference = [(0.2f32, 0.1f32), (0.9, 0.5), (-0.55, -0.6), (1.3, 1.3)]
        .iter()
        .enumerate()
        .map(|(i, &(x, z))| {
            let exact = PI * le as f64 * rect_factor(x as f64, z as f64, rect64, h as f64);
            let est = r.irradiance(
                Vec3::new(x, 0.0, z),
                Vec3::Y,
                Some(0),
                paths(size, 8192),
                i as u64,
            );
            ((x, z), est.irradiance[0], est.std_error[0], exact)
        })
        .collect();
    ParallelPlane {
        vertices: count,
        worst,
        tolerance,
        e_max: PI * le as f64 * rect_factor(0.2, 0.1, rect64, h as f64),
        reference,
    }
}

#[test]
fn direct_irradiance_on_a_parallel_plane() {
    let p = parallel_plane(Size::Full);
    println!(
        "parallel plane: {} vertices, worst |E − E_exact| = {:.2e} W/m² (tolerance {:.2e}, E_max = {:.3})",
        p.vertices, p.worst, p.tolerance, p.e_max
    );
    // The 3 × 3 m floor at 0.1 m: 31 × 31 vertices.
    assert_eq!(p.vertices, 31 * 31, "vertices checked");
    assert!(p.worst < p.tolerance);
    assert_eq!(p.reference.len(), 4, "reference points checked");
    for &((x, z), e, se, exact) in &p.reference {
        println!("  reference at ({x}, {z}): {e:.4} ± {se:.4}, exact {exact:.4}");
        assert!((e - exact).abs() < 4.0 * se + 1e-9);
    }
}

/// A wall (x = 0, facing +x) stands on the edge of a floor lamp x ∈ [0, 1],
/// z ∈ [1, 2] (Le = 1); nothing else. At the wall's foot the lamp fills the
/// lower quarter-space beside z ∈ (1, 2): E → π·Le/2 there as the height
/// goes to 0, 0 beside it, and at the lamp's ends z = 1, 2 — where the
/// irradiance along the foot steps — the mean of the two, π·Le/4, the value
/// the trapezoid rule of the interpolant needs for the step's integral.
/// A receiver on the wall's outline moved towards the wall's centre read
/// 65 % of π·Le/2 at z = 1 (`Mesh::evaluation_point`).
///
/// Tolerance 0.1 % of π·Le/2: the receiver sits δ ≈ 1e-4 m up (the inset),
/// where the lamp misses the directions below atan(δ / 1 m) of the horizon,
/// a relative 1e-4; its lift off the wall (5e-6 m) hides a fraction ~1e-3
/// of that, and the near-field factors are exact.
#[test]
fn a_crease_vertex_where_a_lamp_ends_reads_the_mean_of_its_two_sides() {
    let objects = quad(
        "wall",
        "black",
        [
            [0.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [0.0, 2.0, 3.0],
            [0.0, 0.0, 3.0],
        ],
    ) + &quad(
        "lamp",
        "lamp",
        [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, 2.0],
            [1.0, 0.0, 2.0],
            [1.0, 0.0, 1.0],
        ],
    );
    let text = format!(
        "(materials: {{ \"black\": (reflectance: (0, 0, 0)),
                        \"lamp\": (reflectance: (0, 0, 0), emission: (1, 1, 1)) }},
          objects: [ {objects} ],
          camera: (eye: (2, 1, 1.5), target: (0, 0.5, 1.5), fov_y_degrees: 60),
          mesh: (element_size: 0.25, meshing: Uniform))"
    );
    let (mesh, _, sol) = solve(&scene(&text));
    let wall = &mesh.pieces[0];
    assert!(wall.normal.x > 0.99, "the wall faces the lamp");
    let half = PI / 2.0;
    let mut checked = 0;
    for v in wall.first_vertex..wall.first_vertex + wall.vertex_count() {
        let p = mesh.vertices[v as usize].position;
        if p.y != 0.0 {
            continue;
        }
        let expected = match p.z {
            z if z == 1.0 || z == 2.0 => half / 2.0,
            z if z > 1.0 && z < 2.0 => half,
            _ => continue,
        };
        let got = sol.irradiance[v as usize].x as f64;
        println!(
            "wall foot z = {}: E = {got:.5}, expected {expected:.5}",
            p.z
        );
        assert!(
            (got - expected).abs() < 1e-3 * half,
            "wall foot at z = {}: E = {got}, expected {expected}",
            p.z
        );
        checked += 1;
    }
    // z = 1, 1.25, 1.5, 1.75, 2.
    assert_eq!(checked, 5, "foot vertices checked");
}

/// A 4 × 4 m floor of 16 one-metre tiles in a black 4 m box, some tiles
/// emitting (Le = 1), every surface black: each lamp tile's one shot must
/// land on the five walls and the other tiles, so the books' `lost` is the
/// receivers' quadrature error alone. With `source_radiosity: Projected`
/// (its books read the receivers through the L2 projection, O(h³) on curved
/// light) the central, edge and corner tiles each close within 0.1 % at
/// h = 0.25 m; measured 0.009 %, 0.009 % and −0.026 % (docs/accuracy.md,
/// "What the tiles beside a wall had"). With a receiver on an edge moved
/// towards its piece's centre the edge tiles read −0.18 % and the corner
/// tiles +0.36 %: the wall-foot vertices at a tile's end read one side of
/// its step.
#[test]
fn lamp_tiles_beside_a_wall_close_their_power_with_the_projection() {
    let walls = [
        (
            "x0",
            [
                [0.0, 0.0, 0.0],
                [0.0, 4.0, 0.0],
                [0.0, 4.0, 4.0],
                [0.0, 0.0, 4.0],
            ],
        ),
        (
            "x4",
            [
                [4.0, 0.0, 0.0],
                [4.0, 0.0, 4.0],
                [4.0, 4.0, 4.0],
                [4.0, 4.0, 0.0],
            ],
        ),
        (
            "z0",
            [
                [0.0, 0.0, 0.0],
                [4.0, 0.0, 0.0],
                [4.0, 4.0, 0.0],
                [0.0, 4.0, 0.0],
            ],
        ),
        (
            "z4",
            [
                [0.0, 0.0, 4.0],
                [0.0, 4.0, 4.0],
                [4.0, 4.0, 4.0],
                [4.0, 0.0, 4.0],
            ],
        ),
        (
            "ceiling",
            [
                [0.0, 4.0, 0.0],
                [4.0, 4.0, 0.0],
                [4.0, 4.0, 4.0],
                [0.0, 4.0, 4.0],
            ],
        ),
    ];
    // A tile (i, j) is in the outer ring along i, j, both or neither.
    let outer = |k: i32| k == 0 || k == 3;
    for (class, ring) in [("central", 0), ("edge", 1), ("corner", 2)] {
        let emits = |i: i32, j: i32| i32::from(outer(i)) + i32::from(outer(j)) == ring;
        let mut objects: String = walls.iter().map(|(n, c)| quad(n, "black", *c)).collect();
        let mut lamps = 0;
        for i in 0..4 {
            for j in 0..4 {
                let (x, z) = (i as f32, j as f32);
                let material = if emits(i, j) { "lamp" } else { "black" };
                lamps += usize::from(emits(i, j));
                objects += &quad(
                    &format!("f{i}{j}"),
                    material,
                    [
                        [x, 0.0, z],
                        [x, 0.0, z + 1.0],
                        [x + 1.0, 0.0, z + 1.0],
                        [x + 1.0, 0.0, z],
                    ],
                );
            }
        }
        let text = format!(
            "(materials: {{ \"black\": (reflectance: (0, 0, 0)),
                            \"lamp\": (reflectance: (0, 0, 0), emission: (1, 1, 1)) }},
              objects: [ {objects} ],
              camera: (eye: (2, 2, 0.5), target: (2, 2, 4), fov_y_degrees: 90),
              mesh: (element_size: 0.25, meshing: Uniform),
              solver: (residual: 0.0005, source_radiosity: Projected))"
        );
        let (_, _, sol) = solve(&scene(&text));
        let st = &sol.stats;
        let lost = st.lost_power[0] / st.emitted_power[0];
        println!("{class} tiles ({lamps}): lost {:+.4} %", 100.0 * lost);
        assert_eq!(lamps, if class == "edge" { 8 } else { 4 });
        assert!(
            lost.abs() < 1e-3,
            "{class} tiles lose {:+.4} %",
            100.0 * lost
        );
    }
}

// The CIE 171 TC 5.8 room (`cie_room`) is shared with the other CIE 171
// cases and the validation table (tests/accuracy/cie171.rs).
use super::cie171::cie_room;

/// One ρ of the CIE 171 TC 5.8 room.
#[derive(Clone, Debug)]
pub struct RoomRow {
    /// Reflectance of every surface.
    pub rho: f32,
    /// Element size, m.
    pub h: f32,
    /// Φ/(S_T(1 − ρ)), W/m².
    pub closed: f64,
    /// Area-weighted mean E with the ambient, and without it.
    pub mean: f64,
    /// Without the ambient.
    pub raw: f64,
    /// Shots taken.
    pub shots: usize,
    /// Unshot fraction at the stop.
    pub unshot: f64,
    /// Lost power / emitted.
    pub lost: f64,
}

/// The room at each ρ. Element sizes from the measured O(h²) closure error
/// of the vertex estimator (docs/accuracy.md): per-shot loss ≈ 0.054·h², Ē
/// error ≤ loss/(1 − ρ), so h = 0.25, 0.2, 0.125 m keep it below 0.45 %
/// (twice those in [`Size::Quick`]).
pub fn cie_room_rows(size: Size) -> Vec<RoomRow> {
    let scale = if size == Size::Quick { 2.0 } else { 1.0 };
    [(0.2f32, 0.25f32), (0.5, 0.2), (0.8, 0.125)]
        .iter()
        .map(|&(rho, h)| {
            let h = h * scale;
            let s = scene(&cie_room(rho, h, ""));
            let (mesh, _, sol) = solve(&s);
            let centre = Vec3::splat(2.0);
            for p in &mesh.pieces {
                assert!(
                    p.normal.dot(centre - p.corners[0]) > 0.0,
                    "faces look inwards"
                );
            }
            assert!((mesh.area() - 96.0).abs() < 1e-3);
            let (mut sum, mut sum_raw, mut weight) = (0.0f64, 0.0f64, 0.0f64);
            for (v, vert) in mesh.vertices.iter().enumerate() {
                let w = vert.area_weight as f64;
                sum += w * sol.shown_irradiance(v).x as f64;
                sum_raw += w * sol.irradiance[v].x as f64;
                weight += w;
            }
            let st = &sol.stats;
            RoomRow {
                rho,
                h,
                closed: 10_000.0 / (96.0 * (1.0 - rho as f64)),
                mean: sum / weight,
                raw: sum_raw / weight,
                shots: st.shots,
                unshot: st.unshot_fraction,
                lost: st.lost_power[0] / st.emitted_power[0],
            }
        })
        .collect()
}

/// CIE 171:2006 TC 5.8. The mean with the ambient is **bookkeeping** as far as
/// the ambient goes: Ē = (Φ − lost)/(S_T(1 − ρ)) algebraically (the ambient adds
/// back exactly the unshot power), so it checks |lost|, the estimator's power
/// closure, and nothing about where the light lands. The physics it stands for
/// — power finally absorbed, and put in the right places — is checked
/// pointwise by `furnace_box` (uniform field), `sphere_interior_with_interreflection`
/// (closed form with interreflection) and the reference comparisons.
#[test]
fn cie_171_room_power_closure() {
    let rows = cie_room_rows(Size::Full);
    let mut table = String::new();
    for r in &rows {
        writeln!(
            table,
            "ρ = {}, h = {} m: mean E with ambient {:.2} (without {:.2}), closed form {:.3}; {} shots, unshot {:.4} %, lost {:.4} %",
            r.rho,
            r.h,
            r.mean,
            r.raw,
            r.closed,
            r.shots,
            100.0 * r.unshot,
            100.0 * r.lost
        )
        .unwrap();
    }
    println!("{table}");
    assert_eq!(rows.len(), 3, "reflectances checked");
    for (r, expected) in rows.iter().zip([130.21f64, 208.33, 520.83]) {
        assert!((r.closed - expected).abs() < 0.01);
        // With the ambient, Ē = (Φ − lost)/(S_T(1 − ρ)) exactly (see
        // docs/accuracy.md), so this checks the estimator's power closure.
        assert!((r.mean / r.closed - 1.0).abs() < 0.005, "{table}");
        // Without it the deficit is the unshot fraction plus the loss: also small.
        assert!((r.raw / r.closed - 1.0).abs() < 0.005 + r.unshot, "{table}");
    }
}

/// The vertex estimator's power closure against the element size: the
/// fraction of Φ the first shot of the ρ = 0.2 room loses, at h = 1, 0.5,
/// 0.25, 0.125 m (the last left out in [`Size::Quick`]). Not asserted by a
/// test (the per-shot loss is what `cie_171_room_power_closure` bounds through
/// the mean); the figures behind the element sizes chosen there.
pub fn first_shot_loss(size: Size) -> Vec<(f32, f64)> {
    let sizes: &[f32] = match size {
        Size::Full => &[1.0, 0.5, 0.25, 0.125],
        Size::Quick => &[1.0, 0.5, 0.25],
    };
    sizes
        .iter()
        .map(|&h| {
            let mut s = scene(&cie_room(0.2, h, ""));
            s.solver.max_shots = 1;
            let (_, _, sol) = solve(&s);
            let st = &sol.stats;
            assert_eq!(st.shots, 1);
            (h, st.lost_power[0] / st.emitted_power[0])
        })
        .collect()
}

/// A UV sphere of radius `r` with `rings` × `segments` faces looking inwards;
/// `pick` chooses a face's material.
fn sphere(
    r: f32,
    rings: usize,
    segments: usize,
    pick: impl Fn(usize, usize) -> &'static str,
) -> String {
    let at = |i: usize, j: usize| {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        let phi = 2.0 * std::f32::consts::PI * j as f32 / segments as f32;
        Vec3::new(
            r * theta.sin() * phi.cos(),
            r * theta.cos(),
            r * theta.sin() * phi.sin(),
        )
    };
    let mut objects = String::new();
    for i in 0..rings {
        for j in 0..segments {
            let mut vs = vec![at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
            if i == 0 {
                vs.remove(0); // apex
                vs[2] = at(0, 0);
                vs.rotate_left(2);
            } else if i == rings - 1 {
                vs.remove(1);
            }
            if i == 0 {
                vs = vec![at(0, 0), at(1, j), at(1, j + 1)];
            }
            let c = vs.iter().sum::<Vec3>() / vs.len() as f32;
            let n = (vs[1] - vs[0]).cross(vs[2] - vs[0]);
            if n.dot(c) > 0.0 {
                vs.reverse();
            }
            let pts: Vec<String> = vs
                .iter()
                .map(|p| format!("({}, {}, {})", p.x, p.y, p.z))
                .collect();
            let shape = if vs.len() == 4 { "Quad" } else { "Polygon" };
            writeln!(
                objects,
                "(name: \"f{i}_{j}\", material: \"{}\", shape: {shape}([{}])),",
                pick(i, j),
                pts.join(", ")
            )
            .unwrap();
        }
    }
    format!(
        "(materials: {{ \"lamp\": (reflectance: (0, 0, 0), emission: (1, 1, 1)),
                        \"black\": (reflectance: (0, 0, 0)) }},
          objects: [ {objects} ],
          camera: (eye: (0, 0, 0), target: (0, 0, 1), fov_y_degrees: 90),
          mesh: (element_size: 10, meshing: Uniform),
          solver: (residual: 1e-9),
        )"
    )
}

/// The sphere interior's two identities.
#[derive(Clone, Debug)]
pub struct SphereIdentities {
    /// Patches of the all-emitting sphere.
    pub closure_patches: usize,
    /// Worst |E/(π Le) − 1| = |Σ_j F − 1| over its vertices.
    pub closure_worst: f64,
    /// Faces at ≥ 90° from the one emitting face.
    pub identity_faces: usize,
    /// Worst relative deviation of F from A_j/(4πR'²) over them.
    pub identity_worst: f64,
}

/// 1. Every face emits: from any point inside a closed polyhedron the
///    hemisphere sees only its faces, so Σ_j F = 1 and E = π Le exactly.
/// 2. One face j emits: F(x → j) = A_j / (4πR'²) at the centroid x of every
///    face far from j (central angle ≥ 90°), R' the centroids' radius.
///
/// No reference paths, so [`Size`] changes nothing here.
pub fn sphere_identities(_size: Size) -> SphereIdentities {
    let s = scene(&sphere(1.0, 12, 24, |_, _| "lamp"));
    let (mesh, _, sol) = solve(&s);
    let closure_worst = (0..mesh.vertices.len())
        .map(|v| (sol.irradiance[v].x as f64 / PI - 1.0).abs())
        .fold(0.0, f64::max);
    let closure_patches = mesh.patches.len();

    let (rings, segments) = (24, 48);
    let s = scene(&sphere(1.0, rings, segments, |i, j| {
        if i == rings / 2 && j == 0 {
            "lamp"
        } else {
            "black"
        }
    }));
    let (mesh, _, sol) = solve(&s);
    let j = mesh
        .patches
        .iter()
        .position(|p| p.emission.x > 0.0)
        .unwrap();
    let pj = &mesh.pieces[mesh.patches[j].pieces.start as usize];
    let cj = pj.corners.iter().sum::<Vec3>() / 4.0;
    let aj = mesh.patches[j].area as f64;
    let (mut worst, mut count) = (0.0f64, 0);
    for (pi, piece) in mesh.pieces.iter().enumerate() {
        let k = if piece.triangle { 3 } else { 4 };
        let c = piece.corners[..k].iter().sum::<Vec3>() / k as f32;
        if c.normalize().dot(cj.normalize()) > 0.0 || piece.triangle {
            continue;
        }
        let f = irradiance_at(&mesh, &sol, pi as u32, c).x as f64 / PI;
        let r2 = (0.5 * (c.length() + cj.length())) as f64;
        let identity = aj / (4.0 * PI * r2 * r2);
        // The exact factor of the flat face from the flat centroid, for reference.
        let exact = point_to_polygon(c, piece.normal, &pj.corners) as f64;
        worst = worst.max((f / identity - 1.0).abs());
        assert!((exact / identity - 1.0).abs() < 0.01, "{exact} {identity}");
        count += 1;
    }
    SphereIdentities {
        closure_patches,
        closure_worst,
        identity_faces: count,
        identity_worst: worst,
    }
}

#[test]
fn sphere_interior_closure_and_uniform_form_factors() {
    let s = sphere_identities(Size::Full);
    println!(
        "sphere closure: {} patches, worst |Σ_j F − 1| = {:.2e}",
        s.closure_patches, s.closure_worst
    );
    assert!(s.closure_worst < 1e-3);
    println!(
        "sphere identity: {} faces, worst relative deviation from A_j/(4πR'²) = {:.4}",
        s.identity_faces, s.identity_worst
    );
    // Every quad face of the far hemisphere was checked: 22 quad rings (the
    // two polar rings are triangle caps) × 48 segments, half of them at ≥ 90°
    // from j, which sits on the equator.
    assert_eq!(s.identity_faces, 22 * 48 / 2, "faces checked");
    assert!(s.identity_worst < 0.01);
}

/// One Cornell-box probe point: solver and reference, per channel.
#[derive(Clone, Debug)]
pub struct ProbeRow {
    /// Where, metres.
    pub position: Vec3,
    /// The solver's E, W/m².
    pub solver: Vec3,
    /// The reference's E and its standard error, W/m².
    pub reference: Vec3,
    /// Standard error of `reference`.
    pub se: Vec3,
}

/// The Cornell box at the solver's defaults
/// ([`crate::support::cornell_at_solver_defaults`]) on a uniform mesh at its
/// 25 mm element size (×4 in [`Size::Quick`]) against the reference at the 20 points of
/// `docs/cornell-probe-points.csv`.
pub fn cornell_probe_rows(size: Size) -> Vec<ProbeRow> {
    use diffusor::probe::{Status, probe_reference, probe_solution, read_points};
    let mut s = crate::support::cornell_at_solver_defaults();
    if size == Size::Quick {
        s.element_size *= 4.0;
    }
    let points = read_points(Path::new("docs/cornell-probe-points.csv")).unwrap();
    assert_eq!(points.len(), 20);
    let (mesh, _, sol) = solve(&s);
    let tol = 1e-3 * mesh.scene_diagonal;
    let solved = probe_solution(&mesh, &sol, &points, tol);
    let reference = Reference::new(&mesh, 1);
    let gathered = probe_reference(&reference, &points, tol, paths(size, 16384));
    solved
        .iter()
        .zip(&gathered)
        .map(|(a, b)| {
            assert_eq!(a.located.status, Status::Ok, "{:?}", a.point);
            ProbeRow {
                position: a.point.position,
                solver: a.irradiance.unwrap(),
                reference: b.irradiance.unwrap(),
                se: b.std_error.unwrap(),
            }
        })
        .collect()
}

#[test]
fn reference_and_solver_agree_in_the_cornell_box() {
    let rows = cornell_probe_rows(Size::Full);
    let mut table = String::new();
    let mut bad = 0;
    for r in &rows {
        let (es, er, se) = (r.solver, r.reference, r.se);
        for c in 0..3 {
            let allowed = 4.0 * se[c] + ALLOWANCE * er[c];
            let ok = (es[c] - er[c]).abs() <= allowed;
            bad += !ok as usize;
            if c == 0 || !ok {
                writeln!(
                    table,
                    "{:?} ch{c}: solver {:.4} reference {:.4} ± {:.4} ({:+.2} σ, {:+.2} %){}",
                    r.position.to_array(),
                    es[c],
                    er[c],
                    se[c],
                    (es[c] - er[c]) / se[c],
                    100.0 * (es[c] / er[c] - 1.0),
                    if ok { "" } else { "  FAIL" }
                )
                .unwrap();
            }
        }
    }
    println!("{table}");
    assert_eq!(rows.len(), 20, "points checked");
    assert_eq!(bad, 0, "{table}");
}

/// The solver's own error allowance at the Cornell probe points, as a fraction
/// of E (docs/accuracy.md). Derived: linear interpolation of the direct light,
/// h²/(2d²) ≤ 0.65 % at the point nearest the light (h = 0.025 m, d = 0.22 m).
/// **Measured, not derived**: the solver's indirect deficit, taken as 1.6 %
/// of E (2–4 % of the indirect part at three points, times "≤ 40 % of E
/// indirect"); the remaining 0.25 % is margin. That argument does not hold
/// at every point: the ceiling's four points are lit only indirectly, and
/// regenerated at all 20 (docs/accuracy-tables.md, "The solver's indirect
/// deficit") the deficit × indirect share reaches 2.4 % of E (−2.4 % ± 1.6 %
/// at a ceiling point), inside the 4 σ_ref the bound adds. Left as it was
/// (not re-fitted to today's figure); the shipped default pipeline's test
/// (`default_pipeline.rs`) has a fully derived bound instead.
pub const ALLOWANCE: f32 = 0.025;

/// Tessellation error of the sphere identity for 15° faces. Partly measured:
/// the flat-face deviation from A_j/(4πR'²) is measured at 0.65 % for 7.5°
/// faces (`sphere_interior_closure_and_uniform_form_factors`), and scaled by
/// the O(Δ²) law to 15° faces (× 4 = 2.6 %), rounded up to 3 %.
const TESSELLATION: f64 = 0.03;

/// One face of the interreflecting sphere: expected, solver, reference ± σ.
#[derive(Clone, Debug)]
pub struct SphereFace {
    /// Piece index.
    pub piece: usize,
    /// Φ/(4πR'²(1 − ρ)), W/m².
    pub expected: f64,
    /// The solver's E at the face's centroid.
    pub solver: f64,
    /// The reference's E and its standard error.
    pub reference: (f64, f64),
}

/// One emitting face (power Φ = π Le A_j) in a sphere of reflectance ρ: E =
/// Φ/(4πR²(1 − ρ)) everywhere (direct Φ/(4πR²) plus uniform indirect). At
/// every 11th quad face at ≥ 90° from the emitter.
pub fn sphere_interreflection(size: Size) -> Vec<SphereFace> {
    let (rings, segments, rho) = (12usize, 24usize, 0.5f32);
    let text = sphere(1.0, rings, segments, |i, j| {
        if i == rings / 2 && j == 0 {
            "lamp"
        } else {
            "black"
        }
    })
    .replace(
        "\"black\": (reflectance: (0, 0, 0))",
        &format!("\"black\": (reflectance: ({rho}, {rho}, {rho}))"),
    )
    .replace(
        "\"lamp\": (reflectance: (0, 0, 0)",
        &format!("\"lamp\": (reflectance: ({rho}, {rho}, {rho})"),
    )
    .replace("residual: 1e-9", "residual: 1e-4");
    let s = scene(&text);
    let (mesh, _, sol) = solve(&s);
    let j = mesh
        .patches
        .iter()
        .position(|p| p.emission.x > 0.0)
        .unwrap();
    let phi = PI * mesh.patches[j].area as f64;
    let cj = mesh.pieces[mesh.patches[j].pieces.start as usize]
        .corners
        .iter()
        .sum::<Vec3>()
        / 4.0;
    let reference = Reference::new(&mesh, 9);
    let mut faces = Vec::new();
    for (k, (pi, piece)) in mesh
        .pieces
        .iter()
        .enumerate()
        .filter(|(_, p)| !p.triangle)
        .step_by(11)
        .enumerate()
    {
        let c = piece.corners.iter().sum::<Vec3>() / 4.0;
        if c.normalize().dot(cj.normalize()) > 0.0 {
            continue;
        }
        let r = (0.5 * (c.length() + cj.length())) as f64;
        let est = reference.irradiance(
            c,
            piece.normal,
            Some(piece.patch),
            paths(size, 8192),
            k as u64,
        );
        faces.push(SphereFace {
            piece: pi,
            expected: phi / (4.0 * PI * r * r * (1.0 - rho as f64)),
            solver: irradiance_at(&mesh, &sol, pi as u32, c).x as f64,
            reference: (est.irradiance[0], est.std_error[0]),
        });
    }
    faces
}

#[test]
fn sphere_interior_with_interreflection() {
    let faces = sphere_interreflection(Size::Full);
    let mut table = String::new();
    for f in &faces {
        writeln!(
            table,
            "face {}: expected {:.5}, solver {:.5} ({:+.2} %), reference {:.5} ± {:.5} ({:+.2} %)",
            f.piece,
            f.expected,
            f.solver,
            100.0 * (f.solver / f.expected - 1.0),
            f.reference.0,
            f.reference.1,
            100.0 * (f.reference.0 / f.expected - 1.0)
        )
        .unwrap();
    }
    println!("{table}");
    for f in &faces {
        // The identity holds for a true sphere; for 15° flat faces it is off by
        // up to 0.65 % × (15/7.5)² ≈ 2.6 % (the 7.5° figure is measured by the
        // exact flat-face factor in the test above; the error is O(Δ²)): 3 %.
        assert!(
            (f.solver / f.expected - 1.0).abs() < TESSELLATION,
            "{table}"
        );
        assert!(
            (f.reference.0 - f.expected).abs() < 4.0 * f.reference.1 + TESSELLATION * f.expected,
            "{table}"
        );
    }
    // Every 11th of the 10 × 24 quads is 22 faces, 11 of them at ≥ 90° from
    // the emitter: a filter that skipped them all would pass unseen otherwise.
    assert_eq!(faces.len(), 11, "faces checked\n{table}");
}

/// The furnace box: the solver's worst vertex and the reference at four points.
#[derive(Clone, Debug)]
pub struct Furnace {
    /// π Le/(1 − ρ), W/m².
    pub exact: f64,
    /// Vertices compared.
    pub vertices: usize,
    /// Worst relative error over them.
    pub worst: f64,
    /// Reference points: position, estimate, standard error.
    pub reference: Vec<(Vec3, f64, f64)>,
}

/// Every surface of a closed box emits Le and reflects ρ: E = π Le/(1 − ρ)
/// at every vertex.
pub fn furnace(size: Size) -> Furnace {
    let (le, rho) = (1.0f64, 0.5f32);
    let text = format!(
        "(materials: {{ \"m\": (reflectance: ({rho}, {rho}, {rho}), emission: (1, 1, 1)) }},
          objects: [ (name: \"box\", material: \"m\", shape: Box(min: (0, 0, 0), max: (1, 0.8, 0.6), inward: true)) ],
          camera: (eye: (0.5, 0.4, 0.05), target: (0.5, 0.4, 0.6), fov_y_degrees: 90),
          mesh: (element_size: 0.1, meshing: Uniform),
          solver: (residual: 1e-5),
        )"
    );
    let s = scene(&text);
    let (mesh, _, sol) = solve(&s);
    let exact = PI * le / (1.0 - rho as f64);
    let worst = (0..mesh.vertices.len())
        .map(|v| (sol.shown_irradiance(v).x as f64 / exact - 1.0).abs())
        .fold(0.0, f64::max);
    let reference = Reference::new(&mesh, 2);
    let points = [
        (Vec3::new(0.5, 0.0, 0.3), Vec3::Y),
        (Vec3::new(0.02, 0.0, 0.02), Vec3::Y),
        (Vec3::new(1.0, 0.4, 0.3), Vec3::NEG_X),
        (Vec3::new(0.3, 0.8, 0.55), Vec3::NEG_Y),
    ];
    let reference = points
        .iter()
        .enumerate()
        .map(|(k, &(p, n))| {
            let piece = diffusor::probe::locate(&mesh, p, n, 1e-4).piece.unwrap();
            let patch = mesh.pieces[piece as usize].patch;
            let est = reference.irradiance(p, n, Some(patch), paths(size, 16384), k as u64);
            (p, est.irradiance[0], est.std_error[0])
        })
        .collect();
    Furnace {
        exact,
        vertices: mesh.vertices.len(),
        worst,
        reference,
    }
}

#[test]
fn furnace_box() {
    // The field is uniform, so interpolation is exact and the error left is
    // the estimator's power closure (O(h²), see the CIE test): held to the CIE
    // criterion, 0.5 %. The reference (MIS of next-event and cosine sampling,
    // needed here: every emitter touches the receiver) must be within 4 σ at
    // four points, one near a corner.
    let f = furnace(Size::Full);
    let mut table = format!(
        "furnace: exact {:.5}; solver worst relative error over {} vertices {:.2e}\n",
        f.exact, f.vertices, f.worst
    );
    let mut bad = 0;
    for &(p, e, se) in &f.reference {
        bad += ((e - f.exact).abs() > 4.0 * se) as usize;
        writeln!(
            table,
            "  reference at {p}: {e:.5} ± {se:.5} ({:+.2} σ)",
            (e - f.exact) / se
        )
        .unwrap();
    }
    println!("{table}");
    assert_eq!(f.reference.len(), 4, "reference points checked");
    assert!(f.worst < 5e-3, "{table}");
    assert_eq!(bad, 0, "{table}");
}

/// The CIE room with ρ = 0.5 solved by Monte Carlo shooting (16 384 rays per
/// shot; 4 096 and h = 0.5 m in [`Size::Quick`]): (mean Ē, closed form,
/// shots, rays, lost / emitted), and whether one thread gives the same
/// irradiance bit for bit.
pub fn shooting_room(size: Size) -> (f64, f64, usize, u64, f64, bool) {
    use diffusor::scene::EstimatorKind;
    let (h, rays) = match size {
        Size::Full => (0.25, 16384),
        Size::Quick => (0.5, 4096),
    };
    let mut s = scene(&cie_room(0.5, h, ""));
    s.solver.estimator = EstimatorKind::Shooting;
    s.solver.shooting_rays = rays;
    let (mesh, caster, sol) = solve(&s);
    let (mut sum, mut weight) = (0.0f64, 0.0f64);
    for (v, vert) in mesh.vertices.iter().enumerate() {
        sum += vert.area_weight as f64 * sol.shown_irradiance(v).x as f64;
        weight += vert.area_weight as f64;
    }
    let closed = 10_000.0 / (96.0 * 0.5);
    let st = &sol.stats;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let again = pool.install(|| {
        ProgressiveSolver::new(&mesh, &caster, &s.solver)
            .unwrap()
            .run(|_| true)
    });
    (
        sum / weight,
        closed,
        st.shots,
        st.rays,
        st.lost_power[0] / st.emitted_power[0],
        sol.irradiance == again.irradiance,
    )
}

#[test]
fn shooting_estimator_conserves_power_and_is_deterministic() {
    // In a closed room every ray delivers its power, so the mean is
    // Φ/(S_T(1 − ρ)) up to the noise of the rays' origin sampling
    // (stratified, 16384 rays per shot: < 0.1 %).
    let (mean, closed, shots, rays, lost, same_on_one_thread) = shooting_room(Size::Full);
    println!(
        "shooting, CIE room ρ = 0.5: mean {mean:.3} vs {closed:.3} ({:+.3} %), {shots} shots, {rays} rays, lost {:.4} %",
        100.0 * (mean / closed - 1.0),
        100.0 * lost
    );
    assert!((mean / closed - 1.0).abs() < 0.005);
    // Same result on one thread.
    assert!(same_on_one_thread);
}
