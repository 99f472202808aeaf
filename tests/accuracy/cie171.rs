//! CIE 171:2006 analytic test cases for a Lambertian solver with point and
//! area sources, each solved by the default pipeline and compared with a
//! closed form derived here (not copied from the report's tables).
//!
//! This file is both a test module of `tests/accuracy` and the source of
//! `examples/validation_table.rs` (which includes it by path), so the table in
//! docs/validation.md is computed by exactly the code the tests assert on.
//!
//! The report's own geometry is not reproduced number for number (its tables
//! are not at hand, and some are known to be wrong: docs/validation.md); each
//! case keeps the test's intent: what is lit, by what, past what.
//!
//! | case | what | closed form |
//! |---|---|---|
//! | 5.2 (point) | isotropic point source over a horizontal plane | E = I cos³θ / h² |
//! | 5.2 (spot) | a spot's distribution I(θ) = I₀ f(cos θ) over the plane | E = I₀ f(cos θ) cos³θ / h² |
//! | 5.3/5.4 (parallel) | Lambertian rectangle, plane parallel to it | E = π L F, F by superposed corner formulas |
//! | 5.3/5.4 (perpendicular) | the same rectangle, plane perpendicular to it | E = π L F, F by Lambert's contour integral in f64 |
//! | 5.6 (strip) | the rectangle past an opaque strip | E = π L [F(lamp) − F(lamp ∩ shadow)] |
//! | 5.7 (mean) | closed room with an internal obstruction, one source | Ē = Φ / (S_T (1 − ρ)) |
//! | 5.7 (furnace) | the room with its obstruction, every surface emitting | E = π Le / (1 − ρ) at every point |
//! | 5.8 | the interreflection room (also `analytic::cie_171_room_power_closure`) | Ē = Φ / (S_T (1 − ρ)) |
//!
//! **What holds pointwise and what only on average.** In a closed room of
//! uniform ρ with one source, all power is finally absorbed: Σ (1 − ρ) E A = Φ,
//! so Ē = Φ / (S_T (1 − ρ)) needs only closure, and an internal obstruction
//! (its faces counted in S_T) changes nothing. Pointwise the field is not
//! uniform (the indirect part is uniform only in a sphere), so no point value
//! follows. It does follow pointwise when every surface emits the same Le: then
//! B = π Le / (1 − ρ) on every surface solves the radiosity equation, and since
//! the hemisphere above any point of a closed room sees surfaces only,
//! Σ_j F = 1 and E = B at every point, shadowed or not. That is the 5.7
//! furnace case: it fails if a shadow ray lets light through the obstruction
//! (Σ F > 1 under it) or loses light (Σ F < 1).
//!
//! Every case uses `units: Photometric` (cd, cd/m², lux), so the 683 lm/W
//! conversion in and out is exercised too (a white source's lux are its
//! photometric closed form exactly: the Rec. 709 weights sum to 1).

#![allow(dead_code)] // the table (examples/validation_table.rs) uses what the tests do not

use diffusor::Result;
use diffusor::analytic::{clip_convex, project_from_point};
use diffusor::pipeline;
use diffusor::probe::{ProbePoint, Status, probe_solution};
use diffusor::scene::{MeshingMode, Scene, parse_ron};
use glam::{DVec3, Vec3};
use std::f64::consts::PI;
use std::path::Path;

/// One case's outcome: the worst of its points (largest |deviation| / tolerance).
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The report's test-case number and a short name.
    pub case: &'static str,
    /// What is measured, and where.
    pub measured: String,
    /// The closed form.
    pub closed_form: &'static str,
    /// Points (or means) compared.
    pub points: usize,
    /// At the worst point: the closed form's value, lux.
    pub expected: f64,
    /// At the worst point: diffusor's value, lux.
    pub value: f64,
    /// At the worst point: the tolerance, lux (derived: see each case).
    pub tolerance: f64,
    /// Whether every point is within its tolerance.
    pub pass: bool,
    /// Where the worst point is, and how the tolerance is made up.
    pub note: String,
}

impl Outcome {
    /// Deviation of the worst point, percent of the closed form.
    pub fn deviation_percent(&self) -> f64 {
        100.0 * (self.value / self.expected - 1.0)
    }

    /// Tolerance of the worst point, percent of the closed form.
    pub fn tolerance_percent(&self) -> f64 {
        100.0 * self.tolerance / self.expected
    }
}

/// Sizes: the tests and docs/validation.md use `Full`; `Quick` coarsens
/// meshes for CI's figure check (tolerances follow the actual sizes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Size {
    /// As tested.
    Full,
    /// Coarser meshes, a few seconds in all.
    Quick,
}

/// Every case, in the report's order.
pub fn all(size: Size) -> Result<Vec<Outcome>> {
    Ok(vec![
        point_source(size)?,
        spot_source(size)?,
        area_source_parallel(size)?,
        area_source_perpendicular(size)?,
        area_source_past_a_strip(size)?,
        obstructed_room_mean(size)?,
        obstructed_room_furnace(size)?,
        interreflection_room(size)?,
    ])
}

fn scene(text: &str) -> Result<Scene> {
    let path = Path::new("cie171.ron");
    Scene::from_desc(parse_ron(text, path)?, path, Path::new("."))
}

/// Quick mode: uniform meshing at twice the default element size (the
/// tolerances are derived from the element size actually used).
fn sized(mut s: Scene, size: Size) -> Scene {
    if size == Size::Quick {
        s.element_size *= 2.0;
        s.meshing.mode = MeshingMode::Uniform;
    }
    s
}

fn quad(name: &str, material: &str, c: [[f64; 3]; 4]) -> String {
    let pts: Vec<String> = c
        .iter()
        .map(|p| format!("({}, {}, {})", p[0], p[1], p[2]))
        .collect();
    format!(
        "(name: \"{name}\", material: \"{material}\", shape: Quad([{}])),\n",
        pts.join(", ")
    )
}

/// A 10 × 10 m floor of reflectance 0.5 facing up, at y = 0. A lone plane
/// cannot light itself (F_ii = 0), so with black emitters and black
/// occluders its irradiance is the direct light alone, while its reflectance
/// lets adaptive meshing refine it (refinement looks at reflected light).
fn floor() -> String {
    quad(
        "floor",
        "grey",
        [
            [-5.0, 0.0, -5.0],
            [-5.0, 0.0, 5.0],
            [5.0, 0.0, 5.0],
            [5.0, 0.0, -5.0],
        ],
    )
}

fn materials(lamp_cd_m2: f64) -> String {
    format!(
        "materials: {{ \"grey\": (reflectance: (0.5, 0.5, 0.5)), \"black\": (reflectance: (0, 0, 0)),
                       \"lamp\": (reflectance: (0, 0, 0), emission: ({l}, {l}, {l})) }},",
        l = lamp_cd_m2
    )
}

const CAMERA: &str =
    "camera: (eye: (0, 2, -8), target: (0, 0, 0), fov_y_degrees: 60, width: 16, height: 16),";

/// A closed form on a plane, sampled for the interpolation bound.
struct Plane {
    normal: DVec3,
    /// Two unit tangents spanning the plane.
    tangents: [DVec3; 2],
}

/// The derived tolerance of a value read from the solution at `p` on `plane`
/// (lux), for a field `e` (lux) that reaches the plane as direct light only:
///
/// - interpolation: the solution is linear on each element's triangles; for a
///   non-obtuse triangle of circumradius R, |f − Πf| ≤ M R²/2 with M the
///   largest second directional derivative over it (Waldron 1998). The
///   triangles are halves of (or fans inside) elements no larger than the
///   starting element (refinement only splits), so R ≤ d/2, d its diagonal
///   √2·h, and the bound is M d²/8. M is taken over the disk of radius d
///   about p (which holds p's element) from the closed form: central second
///   differences at d/8 spacing on a 17 × 17 grid, four directions 45° apart
///   (× √2: a 2 × 2 Hessian's extreme direction is within 22.5° of one of
///   them, where uᵀHu ≥ cos 45° of its extreme);
/// - receiver placement: each vertex receives at its evaluation point, lifted
///   1e-6 of the scene's diagonal and moved 1e-4 of the way to its piece's
///   centre (< 1e-4 diagonal): the closed form's gradient (same samples)
///   times 1e-4 diagonal;
/// - f32 arithmetic: 1e-5 of the largest value about p (a few ulp per step
///   and the f32 sum of the shots; `lights::a_point_light_gives…` holds
///   1e-5 at vertices);
/// - the unshot residual shown as a uniform ambient: residual × the emitted
///   flux spread over the plane, bounded by residual × the largest value.
fn tolerance(
    e: &dyn Fn(DVec3) -> f64,
    plane: &Plane,
    p: DVec3,
    element: f64,
    diagonal: f64,
    residual: f64,
) -> f64 {
    let d = element * 2f64.sqrt();
    let step = d / 8.0;
    let dirs = [
        plane.tangents[0],
        plane.tangents[1],
        (plane.tangents[0] + plane.tangents[1]).normalize(),
        (plane.tangents[0] - plane.tangents[1]).normalize(),
    ];
    let (mut curvature, mut gradient, mut largest) = (0.0f64, 0.0f64, 0.0f64);
    for i in -8..=8 {
        for j in -8..=8 {
            let q =
                p + plane.tangents[0] * (i as f64 * step) + plane.tangents[1] * (j as f64 * step);
            let f = e(q);
            largest = largest.max(f);
            for u in dirs {
                let (a, b) = (e(q + u * step), e(q - u * step));
                curvature = curvature.max((a - 2.0 * f + b).abs() / (step * step));
                gradient = gradient.max((a - b).abs() / (2.0 * step));
            }
            let (a, b) = (e(q + plane.normal * step), e(q - plane.normal * step));
            gradient = gradient.max((a - b).abs() / (2.0 * step));
        }
    }
    2f64.sqrt() * curvature * d * d / 8.0
        + gradient * 1e-4 * diagonal
        + 1e-5 * largest
        + residual * largest
}

/// Lambert's contour integral for the form factor from a point `x` (unit
/// normal `n`) to a planar polygon wholly above x's tangent plane, in f64:
/// F = |Σ γ_i n·(R_i × R_{i+1})/|R_i × R_{i+1}|| / 2π. Independent of
/// `src/lambert.rs` (f32, with horizon clipping), which the solver uses.
fn lambert_f64(x: DVec3, n: DVec3, polygon: &[DVec3]) -> f64 {
    let mut sum = 0.0;
    for (i, a) in polygon.iter().enumerate() {
        let b = polygon[(i + 1) % polygon.len()];
        let (ra, rb) = (*a - x, b - x);
        let c = ra.cross(rb);
        let gamma = c.length().atan2(ra.dot(rb));
        if c.length() > 0.0 {
            sum += gamma * n.dot(c / c.length());
        }
    }
    sum.abs() / (2.0 * PI)
}

/// Corner formula (radiosity notes), signed so that rectangles superpose:
/// from a point under one corner of a parallel a × b rectangle at height h.
fn corner(a: f64, b: f64, h: f64) -> f64 {
    let (x, y) = (a / h, b / h);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
}

/// Compares the solution with `e` at `points` of one plane, and keeps the
/// worst point. Panics never: a point that lands on no surface is an error.
#[allow(clippy::too_many_arguments)]
fn compare(
    case: &'static str,
    measured: String,
    closed_form: &'static str,
    scene: &Scene,
    plane: &Plane,
    points: &[DVec3],
    e: &dyn Fn(DVec3) -> f64,
    extra: &dyn Fn(DVec3) -> (f64, &'static str),
) -> Result<Outcome> {
    let solved = pipeline::solve(scene, |_| true)?;
    let probes: Vec<ProbePoint> = points
        .iter()
        .enumerate()
        .map(|(k, p)| ProbePoint {
            line: k + 1,
            position: p.as_vec3(),
            normal: plane.normal.as_vec3(),
        })
        .collect();
    let diagonal = solved.mesh.scene_diagonal as f64;
    let read = probe_solution(
        &solved.mesh,
        &solved.solution,
        &probes,
        1e-4 * diagonal as f32,
    );
    let residual = scene.solver.residual;
    let mut worst: Option<Outcome> = None;
    let mut pass = true;
    for (p, r) in points.iter().zip(&read) {
        let value = match (r.located.status, r.irradiance) {
            (Status::Ok, Some(v)) => scene.units.illuminance(v) as f64,
            _ => {
                return Err(diffusor::Error::invalid(
                    case,
                    format!("point {p} is on no surface facing {}", plane.normal),
                ));
            }
        };
        let expected = e(*p);
        let (more, why) = extra(*p);
        let tol = tolerance(e, plane, *p, scene.element_size as f64, diagonal, residual) + more;
        let ratio = (value - expected).abs() / tol;
        pass &= ratio <= 1.0;
        let worse = worst
            .as_ref()
            .is_none_or(|w| ratio > (w.value - w.expected).abs() / w.tolerance);
        if worse {
            worst = Some(Outcome {
                case,
                measured: measured.clone(),
                closed_form,
                points: points.len(),
                expected,
                value,
                tolerance: tol,
                pass: true,
                note: format!(
                    "worst at ({:.2}, {:.2}, {:.2}); tolerance: interpolation M·d²/8 (d = {:.3} m), receiver offset, f32, residual{why}",
                    p.x,
                    p.y,
                    p.z,
                    scene.element_size as f64 * 2f64.sqrt()
                ),
            });
        }
    }
    let mut worst = worst.expect("at least one point");
    worst.pass = pass;
    Ok(worst)
}

fn floor_plane() -> Plane {
    Plane {
        normal: DVec3::Y,
        tangents: [DVec3::X, DVec3::Z],
    }
}

/// Points on the floor: along +x, and along the diagonal, out to 4.5 m (the
/// floor ends at 5 m).
fn floor_points() -> Vec<DVec3> {
    let mut p: Vec<DVec3> = (0..10)
        .map(|k| DVec3::new(0.5 * k as f64 + 0.05, 0.0, 0.1))
        .collect();
    p.extend((1..7).map(|k| DVec3::new(0.5 * k as f64, 0.0, 0.5 * k as f64 + 0.03)));
    p
}

fn no_extra(_: DVec3) -> (f64, &'static str) {
    (0.0, "")
}

/// TC 5.2-style: an isotropic point source of I = 1000 cd at h = 3 m over the
/// floor: E = I cos θ / r² = I h / r³, lux.
pub fn point_source(size: Size) -> Result<Outcome> {
    let (i, h) = (1000.0, 3.0);
    let text = format!(
        "(units: Photometric, {m} objects: [ {f} ], {CAMERA}
          lights: [Point(position: (0, {h}, 0), intensity: ({i}, {i}, {i}))] )",
        m = materials(0.0),
        f = floor()
    );
    let s = sized(scene(&text)?, size);
    let light = DVec3::new(0.0, h, 0.0);
    let e = move |x: DVec3| {
        let d = light - x;
        i * d.y / d.length().powi(3)
    };
    compare(
        "5.2 point source",
        format!("E on a horizontal plane, I = {i} cd at h = {h} m, 16 points to θ = 56°"),
        "I·cos³θ / h²",
        &s,
        &floor_plane(),
        &floor_points(),
        &e,
        &no_extra,
    )
}

/// TC 5.2-style with a distribution: a spot (I₀ = 1000 cd on its axis, full
/// to 25°, none beyond 50°, smoothstep in cos θ between) pointing down from
/// 3 m. A cosine distribution I₀ cos θ cannot be written as a spot (its edge
/// is a smoothstep) nor a point light, so the spot's own distribution is
/// the non-isotropic case: E = I₀ f(cos θ) cos³θ / h².
pub fn spot_source(size: Size) -> Result<Outcome> {
    let (i, h, inner, outer) = (1000.0, 3.0, 25.0f64, 50.0f64);
    let text = format!(
        "(units: Photometric, {m} objects: [ {f} ], {CAMERA}
          lights: [Spot(position: (0, {h}, 0), direction: (0, -1, 0), intensity: ({i}, {i}, {i}),
                        inner_angle_degrees: {inner}, outer_angle_degrees: {outer})] )",
        m = materials(0.0),
        f = floor()
    );
    let s = sized(scene(&text)?, size);
    let light = DVec3::new(0.0, h, 0.0);
    let (ci, co) = (inner.to_radians().cos(), outer.to_radians().cos());
    let e = move |x: DVec3| {
        let d = light - x;
        let c = d.y / d.length();
        let t = ((c - co) / (ci - co)).clamp(0.0, 1.0);
        i * t * t * (3.0 - 2.0 * t) * c / d.length_squared()
    };
    let points: Vec<DVec3> = (0..14)
        .map(|k| DVec3::new(0.27 * k as f64 + 0.02, 0.0, 0.05))
        .collect();
    compare(
        "5.2 spot distribution",
        format!(
            "E on a horizontal plane, I₀ = {i} cd, cone {inner}°–{outer}° at h = {h} m, 14 points to just inside the outer edge"
        ),
        "I₀·f(cos θ)·cos³θ / h²",
        &s,
        &floor_plane(),
        &points,
        &e,
        &no_extra,
    )
}

/// The 2 × 1 m lamp of the area-source cases: L = 1000 cd/m², at y = 3 m,
/// x ∈ [−0.5, 1.5], z ∈ [−0.5, 0.5], facing down.
const LAMP: [[f64; 3]; 4] = [
    [-0.5, 3.0, -0.5],
    [1.5, 3.0, -0.5],
    [1.5, 3.0, 0.5],
    [-0.5, 3.0, 0.5],
];
const LAMP_L: f64 = 1000.0;

fn lamp() -> String {
    quad("lamp", "lamp", LAMP)
}

fn lamp_polygon() -> Vec<DVec3> {
    LAMP.iter().map(|&p| DVec3::from_array(p)).collect()
}

/// TC 5.3/5.4-style: a Lambertian rectangle over a parallel plane:
/// E = π L F with F the four superposed corner formulas.
pub fn area_source_parallel(size: Size) -> Result<Outcome> {
    let text = format!(
        "(units: Photometric, {m} objects: [ {f} {l} ], {CAMERA} )",
        m = materials(LAMP_L),
        f = floor(),
        l = lamp()
    );
    let s = sized(scene(&text)?, size);
    let e = |x: DVec3| {
        let (x0, x1, z0, z1, h) = (-0.5 - x.x, 1.5 - x.x, -0.5 - x.z, 0.5 - x.z, 3.0 - x.y);
        PI * LAMP_L
            * (corner(x1, z1, h) - corner(x0, z1, h) - corner(x1, z0, h) + corner(x0, z0, h))
    };
    // The f64 contour integral used for the perpendicular plane agrees with
    // the corner formulas here (both exact: only rounding between them).
    for p in floor_points() {
        let f = lambert_f64(p, DVec3::Y, &lamp_polygon());
        assert!((PI * LAMP_L * f - e(p)).abs() < 1e-9 * e(p), "{p}");
    }
    compare(
        "5.3/5.4 area source, parallel plane",
        format!(
            "E on the floor 3 m below a 2 × 1 m Lambertian rectangle of L = {LAMP_L} cd/m², 16 points"
        ),
        "π·L·F, F = Σ ± corner formulas",
        &s,
        &floor_plane(),
        &floor_points(),
        &e,
        &no_extra,
    )
}

/// TC 5.3/5.4-style: the same rectangle and a vertical wall (x = 3 m, facing
/// −x, y ∈ [0, 3]) perpendicular to it; the lamp lies wholly in front of
/// the wall, so F is Lambert's contour integral without clipping.
pub fn area_source_perpendicular(size: Size) -> Result<Outcome> {
    let wall = quad(
        "wall",
        "grey",
        [
            [3.0, 0.0, -5.0],
            [3.0, 0.0, 5.0],
            [3.0, 3.0, 5.0],
            [3.0, 3.0, -5.0],
        ],
    );
    let text = format!(
        "(units: Photometric, {m} objects: [ {wall} {l} ], {CAMERA} )",
        m = materials(LAMP_L),
        l = lamp()
    );
    let s = sized(scene(&text)?, size);
    let polygon = lamp_polygon();
    let e = move |x: DVec3| PI * LAMP_L * lambert_f64(x, DVec3::NEG_X, &polygon);
    let mut points = Vec::new();
    for y in [0.3, 1.0, 1.7, 2.4] {
        for z in [-2.02, -0.98, 0.03, 1.01] {
            points.push(DVec3::new(3.0, y, z));
        }
    }
    let plane = Plane {
        normal: DVec3::NEG_X,
        tangents: [DVec3::Y, DVec3::Z],
    };
    compare(
        "5.3/5.4 area source, perpendicular plane",
        "E on a vertical wall 1.5 m beside the rectangle's edge, 16 points".to_string(),
        "π·L·F, F by Lambert's contour integral",
        &s,
        &plane,
        &points,
        &e,
        &no_extra,
    )
}

/// The solver's source cells for the strip case: each shadow ray samples one
/// of about this many cells of the lamp. Pinned (the default is 64) so that
/// the penumbra's visibility noise is small against the closed form.
const STRIP_CELLS: usize = 4096;

/// TC 5.6-style: a 1 × 1 m lamp (L = 1000 cd/m², h = 3 m) seen past an opaque
/// black strip 0.4 m wide at 1.5 m (x ∈ [0.1, 0.5], 8 m long): the hidden part
/// of the lamp is lamp ∩ P, P the strip's central projection from the point
/// onto the lamp's plane (`analytic`), so E = π L [F(lamp) − F(lamp ∩ P)].
///
/// Besides the terms of [`tolerance`], the visibility noise of one shadow
/// ray per source cell: a cell v-visible adds variance ≤ F_c²·v(1 − v) ≤
/// F_c²/4, only cells crossed by a shadow edge are partly visible, and each
/// of the strip's two long edges crosses at most 2k − 1 cells of the k × k
/// grid (k = 64); F_c ≤ A_c/(π h²). So σ ≤ ½ √(2(2k − 1)) A_c/(π h²), and
/// 4σ (× π L) is allowed, at every point (a vertex's noise is the same
/// bound, and an interpolated value is a convex combination of vertices).
pub fn area_source_past_a_strip(size: Size) -> Result<Outcome> {
    let lamp: [[f64; 3]; 4] = [
        [-0.5, 3.0, -0.5],
        [0.5, 3.0, -0.5],
        [0.5, 3.0, 0.5],
        [-0.5, 3.0, 0.5],
    ];
    let strip: [[f64; 3]; 4] = [
        [0.1, 1.5, -4.0],
        [0.5, 1.5, -4.0],
        [0.5, 1.5, 4.0],
        [0.1, 1.5, 4.0],
    ];
    let text = format!(
        "(units: Photometric, {m} objects: [ {f} {l} {o} ], {CAMERA}
          solver: (shooter_cells: {STRIP_CELLS}) )",
        m = materials(LAMP_L),
        f = floor(),
        l = quad("lamp", "lamp", lamp),
        o = quad("strip", "black", strip),
    );
    let s = sized(scene(&text)?, size);
    let lamp_v: Vec<Vec3> = lamp
        .iter()
        .map(|&p| DVec3::from_array(p).as_vec3())
        .collect();
    let strip_v: Vec<Vec3> = strip
        .iter()
        .map(|&p| DVec3::from_array(p).as_vec3())
        .collect();
    let lamp_d: Vec<DVec3> = lamp.iter().map(|&p| DVec3::from_array(p)).collect();
    let e = move |x: DVec3| {
        let full = lambert_f64(x, DVec3::Y, &lamp_d);
        let hidden = project_from_point(x.as_vec3(), &strip_v, lamp_v[0], Vec3::NEG_Y)
            .map(|shadow| clip_convex(&lamp_v, &shadow))
            .filter(|part| part.len() >= 3)
            .map(|part| {
                let part: Vec<DVec3> = part.iter().map(|v| v.as_dvec3()).collect();
                lambert_f64(x, DVec3::Y, &part)
            })
            .unwrap_or(0.0);
        PI * LAMP_L * (full - hidden).max(0.0)
    };
    let k = (STRIP_CELLS as f64).sqrt();
    let cell_factor = (1.0 / STRIP_CELLS as f64) / (PI * 3.0 * 3.0);
    let noise = 4.0 * 0.5 * (2.0 * (2.0 * k - 1.0)).sqrt() * cell_factor * PI * LAMP_L;
    let extra = move |_: DVec3| (noise, ", 4σ visibility noise");
    // Lit, penumbra and umbra: the strip's shadow of the lamp's centre falls
    // at x ∈ [0.2, 1.0] on the floor.
    let points: Vec<DVec3> = (0..17)
        .map(|k| DVec3::new(-1.0 + 0.17 * k as f64, 0.0, 0.07))
        .collect();
    compare(
        "5.6 area source past an obstruction",
        format!(
            "E on the floor under a 1 × 1 m lamp past a 0.4 m opaque strip at half height, 17 points through lit, penumbra and umbra ({STRIP_CELLS} source cells)"
        ),
        "π·L·[F(lamp) − F(lamp ∩ shadow)]",
        &s,
        &floor_plane(),
        &points,
        &e,
        &extra,
    )
}

/// The CIE 171 TC 5.8 room: 4 × 4 × 4 m, every surface (emitter included)
/// reflectance ρ, a 0.5 × 0.5 m emitter in the ceiling of power Φ = 10 000 W;
/// `extra` is more RON objects (an obstruction). Radiometric units.
pub fn cie_room(rho: f32, element: f32, extra: &str) -> String {
    let phi = 10_000.0f64;
    let le = phi / (PI * 0.25);
    let q = |name: &str, m: &str, c: [[f32; 3]; 4]| quad(name, m, c.map(|p| p.map(|x| x as f64)));
    let mut objects = String::new();
    let w = "wall";
    objects += &q(
        "floor",
        w,
        [
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 4.0],
            [4.0, 0.0, 4.0],
            [4.0, 0.0, 0.0],
        ],
    );
    objects += &q(
        "x0",
        w,
        [
            [0.0, 0.0, 0.0],
            [0.0, 4.0, 0.0],
            [0.0, 4.0, 4.0],
            [0.0, 0.0, 4.0],
        ],
    );
    objects += &q(
        "x4",
        w,
        [
            [4.0, 0.0, 0.0],
            [4.0, 0.0, 4.0],
            [4.0, 4.0, 4.0],
            [4.0, 4.0, 0.0],
        ],
    );
    objects += &q(
        "z0",
        w,
        [
            [0.0, 0.0, 0.0],
            [4.0, 0.0, 0.0],
            [4.0, 4.0, 0.0],
            [0.0, 4.0, 0.0],
        ],
    );
    objects += &q(
        "z4",
        w,
        [
            [0.0, 0.0, 4.0],
            [0.0, 4.0, 4.0],
            [4.0, 4.0, 4.0],
            [4.0, 0.0, 4.0],
        ],
    );
    // Ceiling (facing down) around the emitter, which fills [1.75, 2.25]².
    let ceiling = |name: &str, m: &str, x0: f32, x1: f32, z0: f32, z1: f32| {
        q(
            name,
            m,
            [[x0, 4.0, z0], [x1, 4.0, z0], [x1, 4.0, z1], [x0, 4.0, z1]],
        )
    };
    objects += &ceiling("c1", w, 0.0, 4.0, 0.0, 1.75);
    objects += &ceiling("c2", w, 0.0, 4.0, 2.25, 4.0);
    objects += &ceiling("c3", w, 0.0, 1.75, 1.75, 2.25);
    objects += &ceiling("c4", w, 2.25, 4.0, 1.75, 2.25);
    objects += &ceiling("lamp", "lamp", 1.75, 2.25, 1.75, 2.25);
    format!(
        "(materials: {{ \"wall\": (reflectance: ({rho}, {rho}, {rho})),
                        \"lamp\": (reflectance: ({rho}, {rho}, {rho}), emission: ({le}, {le}, {le})) }},
          objects: [ {objects} {extra} ],
          camera: (eye: (2, 2, 0.5), target: (2, 2, 4), fov_y_degrees: 90),
          mesh: (element_size: {element}, meshing: Uniform),
          solver: (residual: 0.0005),
        )"
    )
}

/// The obstruction of the 5.7 cases: a 1 m cube floating in the room's middle
/// (x, z ∈ [1.5, 2.5], y ∈ [1, 2]), its faces outward, 6 m² more of S_T. It
/// floats so that no contact line (where refinement stops at its minimum
/// size, docs/stability.md) enters the case.
const CUBE: &str = "(name: \"cube\", material: \"wall\", shape: Box(min: (1.5, 1, 1.5), max: (2.5, 2, 2.5), inward: false)),";

/// Area-weighted mean irradiance (with the ambient) over every vertex, and
/// the solve's lost fraction.
fn room_mean(s: &Scene) -> Result<(f64, f64, f64)> {
    let solved = pipeline::solve(s, |_| true)?;
    let (mut sum, mut weight) = (0.0f64, 0.0f64);
    for (v, vert) in solved.mesh.vertices.iter().enumerate() {
        let w = vert.area_weight as f64;
        sum += w * solved.solution.shown_irradiance(v).x as f64;
        weight += w;
    }
    let st = &solved.solution.stats;
    Ok((sum / weight, weight, st.lost_power[0] / st.emitted_power[0]))
}

/// The closure tolerance of a room mean, relative: the vertex estimator's
/// per-bounce loss is O(h²), measured 0.054·h² (h in m; docs/accuracy.md),
/// carried through the bounces as 1/(1 − ρ); twice that is allowed. With the
/// ambient the mean is (Φ − lost)/(S_T(1 − ρ)) identically, so this is
/// **bookkeeping** for the power closure (as in `cie_171_room_power_closure`);
/// the pointwise physics is the furnace case.
fn closure_tolerance(h: f64, rho: f64) -> f64 {
    2.0 * 0.054 * h * h / (1.0 - rho) + 5e-4
}

/// TC 5.7-style, the mean: the TC 5.8 room at ρ = 0.5 with the floating cube;
/// Ē = Φ / (S_T (1 − ρ)), S_T = 96 + 6 m². Uniform meshing is pinned: the
/// mean is Σ w_v E_v over any mesh, and refinement would only add cost.
pub fn obstructed_room_mean(size: Size) -> Result<Outcome> {
    let (rho, h) = (0.5f32, if size == Size::Quick { 0.5 } else { 0.25 });
    let s = scene(&cie_room(rho, h, CUBE))?;
    let (mean, area, lost) = room_mean(&s)?;
    let expected = 10_000.0 / (102.0 * (1.0 - rho as f64));
    let tol = closure_tolerance(h as f64, rho as f64) * expected;
    Ok(Outcome {
        case: "5.7 obstruction, room mean",
        measured: format!(
            "area-weighted mean E over all {area:.1} m² of a 4 m cube room with a floating 1 m cube, ρ = {rho}, Φ = 10 000 W (uniform mesh, h = {h} m)"
        ),
        closed_form: "Φ / (S_T·(1 − ρ))",
        points: 1,
        expected,
        value: mean,
        tolerance: tol,
        pass: (mean - expected).abs() <= tol && (area - 102.0).abs() < 1e-3,
        note: format!(
            "bookkeeping for power closure (lost {:+.3} % of Φ); tolerance 2 × 0.054·h²/(1 − ρ) + residual",
            100.0 * lost
        ),
    })
}

/// TC 5.7-style, pointwise: the same room and cube, every surface emitting
/// Le = 1/π W·sr⁻¹·m⁻² (B = 1/(1 − ρ) = 2 W·m⁻², ρ = 0.5), read at points
/// on the floor under the cube, beside it, on the cube's faces and on the
/// walls. Tolerance: the residual shown as the ambient, ≤ residual/(1 − ρ)
/// of E; and the solver's visibility noise (shadow rays past the cube) read
/// as 5 σ, σ pooled over the points from the difference of two seeds
/// (σ = rms(E₁ − E₂)/√2), plus f32 (1e-5). Radiometric, since a furnace has
/// no photometric meaning beyond the factor.
pub fn obstructed_room_furnace(size: Size) -> Result<Outcome> {
    let rho = 0.5f64;
    let h = if size == Size::Quick { 0.5 } else { 0.25 };
    let text = cie_room(rho as f32, h, CUBE).replace(
        "\"wall\": (reflectance: (0.5, 0.5, 0.5))",
        &format!(
            "\"wall\": (reflectance: (0.5, 0.5, 0.5), emission: ({l}, {l}, {l}))",
            l = 1.0 / PI
        ),
    );
    let text = {
        // Every surface emits the same: the lamp's own emission is replaced.
        let le = 10_000.0f64 / (PI * 0.25);
        text.replace(
            &format!("emission: ({le}, {le}, {le})"),
            &format!("emission: ({l}, {l}, {l})", l = 1.0 / PI),
        )
    };
    // Uniform meshing is pinned: the field is uniform, so refinement has
    // nothing to resolve, and the two seeds' noise estimate needs one mesh.
    let s = scene(&text)?;
    let points: [(DVec3, DVec3); 8] = [
        (DVec3::new(2.03, 0.0, 1.97), DVec3::Y), // floor under the cube
        (DVec3::new(1.41, 0.0, 2.1), DVec3::Y),  // floor beside it
        (DVec3::new(0.52, 0.0, 0.47), DVec3::Y), // floor in a corner
        (DVec3::new(2.1, 2.0, 1.9), DVec3::Y),   // cube top
        (DVec3::new(2.1, 1.0, 1.9), DVec3::NEG_Y), // cube bottom, facing the floor
        (DVec3::new(1.5, 1.5, 2.2), DVec3::NEG_X), // cube side
        (DVec3::new(0.0, 1.5, 2.05), DVec3::X),  // wall facing the cube
        (DVec3::new(1.9, 4.0, 2.6), DVec3::NEG_Y), // ceiling over the cube, by the lamp
    ];
    let read = |seed: u64| -> Result<Vec<f64>> {
        let mut s = s.clone();
        s.solver.seed = seed;
        let solved = pipeline::solve(&s, |_| true)?;
        let probes: Vec<ProbePoint> = points
            .iter()
            .enumerate()
            .map(|(k, (p, n))| ProbePoint {
                line: k + 1,
                position: p.as_vec3(),
                normal: n.as_vec3(),
            })
            .collect();
        probe_solution(&solved.mesh, &solved.solution, &probes, 1e-3)
            .iter()
            .map(|r| match (r.located.status, r.irradiance) {
                (Status::Ok, Some(v)) => Ok(v.x as f64),
                _ => Err(diffusor::Error::invalid(
                    "5.7 furnace",
                    format!("point {} on no surface", r.point.position),
                )),
            })
            .collect()
    };
    let (a, b) = (read(0)?, read(1)?);
    let sigma =
        (a.iter().zip(&b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64 / 2.0).sqrt();
    let expected = 1.0 / (1.0 - rho);
    let tol = s.solver.residual / (1.0 - rho) * expected + 5.0 * sigma + 1e-5 * expected;
    let (k, value) = a
        .iter()
        .copied()
        .enumerate()
        .max_by(|x, y| (x.1 - expected).abs().total_cmp(&(y.1 - expected).abs()))
        .expect("points");
    Ok(Outcome {
        case: "5.7 obstruction, furnace",
        measured: format!(
            "E at 8 points (under, beside and on a floating 1 m cube, walls) of the 4 m room, every surface emitting Le = 1/π and reflecting ρ = {rho}"
        ),
        closed_form: "π·Le / (1 − ρ) at every point",
        points: points.len(),
        expected,
        value,
        tolerance: tol,
        pass: a.iter().all(|v| (v - expected).abs() <= tol),
        note: format!(
            "worst at {:?}; tolerance residual/(1 − ρ) + 5σ (σ = {sigma:.2e} W/m² from two seeds) + f32",
            points[k].0.to_array()
        ),
    })
}

/// TC 5.8, the interreflection room (tested, with its derivation, by
/// `analytic::cie_171_room_power_closure`; here for the table): ρ = 0.5,
/// h = 0.2 m as there (0.5 m quick).
pub fn interreflection_room(size: Size) -> Result<Outcome> {
    let (rho, h) = (0.5f32, if size == Size::Quick { 0.5 } else { 0.2 });
    let s = scene(&cie_room(rho, h, ""))?;
    let (mean, _, lost) = room_mean(&s)?;
    let expected = 10_000.0 / (96.0 * (1.0 - rho as f64));
    let tol = closure_tolerance(h as f64, rho as f64) * expected;
    Ok(Outcome {
        case: "5.8 interreflection room",
        measured: format!(
            "area-weighted mean E, 4 × 4 × 4 m room, ρ = {rho}, Φ = 10 000 W (uniform mesh, h = {h} m)"
        ),
        closed_form: "Φ / (S_T·(1 − ρ))",
        points: 1,
        expected,
        value: mean,
        tolerance: tol,
        pass: (mean - expected).abs() <= tol,
        note: format!(
            "bookkeeping for power closure (lost {:+.3} % of Φ), as in analytic::cie_171_room_power_closure",
            100.0 * lost
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(o: Outcome, points: usize) {
        println!(
            "{}: {} points, expected {:.4}, got {:.4} ({:+.3} %), tolerance {:.3} %; {}",
            o.case,
            o.points,
            o.expected,
            o.value,
            o.deviation_percent(),
            o.tolerance_percent(),
            o.note
        );
        assert_eq!(o.points, points, "points checked");
        assert!(o.pass, "{o:?}");
    }

    #[test]
    fn cie_5_2_point_source_over_a_plane() {
        check(point_source(Size::Full).unwrap(), 16);
    }

    #[test]
    fn cie_5_2_spot_distribution_over_a_plane() {
        check(spot_source(Size::Full).unwrap(), 14);
    }

    #[test]
    fn cie_5_4_area_source_on_a_parallel_plane() {
        check(area_source_parallel(Size::Full).unwrap(), 16);
    }

    #[test]
    fn cie_5_4_area_source_on_a_perpendicular_plane() {
        check(area_source_perpendicular(Size::Full).unwrap(), 16);
    }

    #[test]
    fn cie_5_6_area_source_past_an_opaque_strip() {
        check(area_source_past_a_strip(Size::Full).unwrap(), 17);
    }

    #[test]
    fn cie_5_7_obstructed_room_mean() {
        check(obstructed_room_mean(Size::Full).unwrap(), 1);
    }

    #[test]
    fn cie_5_7_obstructed_room_furnace_holds_pointwise() {
        check(obstructed_room_furnace(Size::Full).unwrap(), 8);
    }
}
