//! `scenes/sharp-shadow.ron` against its closed-form floor irradiance
//! ([`diffusor::analytic`]): a lamp, a black plate and a grey floor, nothing
//! else reflecting, so the floor sees direct light only.
//!
//! Inside the lit region and inside the umbra the uniform solution must match
//! the closed form to a derived tolerance; across the floor its relative RMS
//! must fall by at least √2 each time the element size halves.
//! Adaptive meshing must leave no splittable leaf across the shadow's edges.

use crate::support::scene_file;
use diffusor::analytic::LampAndOccluder;
use diffusor::color::luminance;
use diffusor::mesh::{Mesh, RECEIVER_INSET};
use diffusor::meter::irradiance_at;
use diffusor::pipeline::{self, Solved};
use diffusor::probe;
use diffusor::random;
use diffusor::scene::MeshingMode;
use glam::{Vec2, Vec3};

/// Lamp height above the floor, metres (the scene's y = 1).
const LAMP_HEIGHT: f32 = 1.0;

/// The uniform solution at element size `size`, metres.
fn solved(size: f32) -> Solved {
    let mut scene = scene_file("scenes/sharp-shadow.ron");
    scene.element_size = size;
    scene.meshing.mode = MeshingMode::Uniform;
    pipeline::solve(&scene, |_| true).expect("solves")
}

fn shadow() -> LampAndOccluder {
    LampAndOccluder::from_scene(&scene_file("scenes/sharp-shadow.ron"), "lamp", "plate").unwrap()
}

/// Floor points, one jittered point per cell of an n × n grid over the floor.
fn floor_points(n: usize, seed: u64) -> Vec<Vec3> {
    let cell = 2.0 / n as f32;
    (0..n * n)
        .map(|k| {
            let (a, b) = random::unit_pair(seed, &[k as u64]);
            Vec3::new(
                -1.0 + ((k % n) as f32 + a) * cell,
                0.0,
                -1.0 + ((k / n) as f32 + b) * cell,
            )
        })
        .collect()
}

/// The solution's shown irradiance at a floor point and the vertices it is
/// interpolated from.
fn read(s: &Solved, p: Vec3) -> (f32, Vec<Vec3>) {
    let piece = probe::locate(&s.mesh, p, Vec3::Y, 1e-4).piece.unwrap();
    let e = luminance(irradiance_at(&s.mesh, &s.solution, piece, p));
    let element = s.mesh.element_containing(piece, p);
    let vertices = s
        .mesh
        .interpolation(element, p)
        .iter()
        .map(|&(v, _)| s.mesh.vertices[v as usize].position)
        .collect();
    (e, vertices)
}

/// Whether the closed form gives the whole lamp (lit) or none of it (umbra)
/// at `q` and 2 mm around it, so the receiver's small offsets cannot change
/// the class.
fn class(shadow: &LampAndOccluder, q: Vec3) -> Option<bool> {
    let mut lit = true;
    let mut dark = true;
    for d in [Vec3::ZERO, Vec3::X, Vec3::NEG_X, Vec3::Z, Vec3::NEG_Z] {
        let x = q + 0.002 * d;
        let e = shadow.irradiance(x, Vec3::Y).unwrap().x;
        let full = shadow.unoccluded_irradiance(x, Vec3::Y).x;
        lit &= e >= full * (1.0 - 1e-6);
        dark &= e == 0.0;
    }
    match (lit, dark) {
        (true, _) => Some(true),
        (_, true) => Some(false),
        _ => None,
    }
}

/// Inside the lit region (the point and the three vertices it is interpolated
/// from see all of the lamp) the solver's vertex values are exact: each of the
/// 64 source cells contributes its exact Lambert factor and every shadow ray
/// is free. What remains:
/// - linear interpolation of the smooth unoccluded field on the element's
///   right triangles of legs h: |E − I E| ≤ (R²/2)·M with R = h/√2 the
///   radius of the smallest circle holding the triangle, i.e. ≤ M·h²/4, where
///   M bounds E's second directional derivatives. For a small lamp at height H,
///   E = E₀ (1 + r²/H²)⁻², whose second derivative along any direction is at
///   most 4E₀/H² (radially, under the lamp; the 0.1 m lamp changes it by
///   O((0.05/H)²) ≈ 0.25 %), so the bound is E₀·h²/H²;
/// - the receiver's evaluation point, moved RECEIVER_INSET of the way to the
///   floor's centre (≤ 1e-4 × 1.42 m), times |∇E| ≤ 1.04·E₀/H: < 1.5e-4·E₀;
/// - f32 rounding, ~1e-6·E₀.
///
/// So the tolerance is E₀·(h²/H² + 2e-4). Inside the umbra every shadow ray of
/// every vertex involved is blocked and the ambient term is off, so the value
/// is exactly 0.
#[test]
fn lit_and_umbra_points_match_the_closed_form() {
    let shadow = shadow();
    let e0 = shadow.irradiance(Vec3::ZERO, Vec3::Y).unwrap().x;
    for size in [0.1f32, 0.05] {
        let s = solved(size);
        let tolerance = e0 * (size * size / (LAMP_HEIGHT * LAMP_HEIGHT) + 2.0 * RECEIVER_INSET);
        let (mut lit, mut umbra, mut worst) = (0, 0, 0.0f32);
        for p in floor_points(40, 3) {
            let (e, vertices) = read(&s, p);
            let classes: Vec<Option<bool>> = std::iter::once(p)
                .chain(vertices)
                .map(|q| class(&shadow, q))
                .collect();
            let exact = shadow.irradiance(p, Vec3::Y).unwrap().x;
            if classes.iter().all(|c| *c == Some(true)) {
                lit += 1;
                worst = worst.max((e - exact).abs());
                assert!(
                    (e - exact).abs() <= tolerance,
                    "h = {size}: lit {p}: solution {e}, closed form {exact}, tolerance {tolerance}"
                );
            } else if classes.iter().all(|c| *c == Some(false)) {
                umbra += 1;
                assert_eq!(e, 0.0, "h = {size}: umbra {p}: solution {e}");
            }
        }
        eprintln!(
            "h = {size} m: {lit} lit points, worst |ΔE| = {worst:.2e} W/m² (tolerance {tolerance:.2e}, E₀ = {e0:.4}); {umbra} umbra points at 0"
        );
        assert!(lit > 800 && umbra > 50, "{lit} lit, {umbra} umbra points");
        assert!(
            worst > 0.0,
            "interpolation error should be visible, not zero"
        );
    }
}

/// Relative RMS √(mean (v − E)²) / mean E over a 100 × 100 jittered floor
/// grid, the measure of docs/meshing.md and examples/meshing_sweep.rs.
fn floor_error(s: &Solved, shadow: &LampAndOccluder) -> f64 {
    let points = floor_points(100, 7);
    let (mut se, mut sum) = (0.0f64, 0.0f64);
    for &p in &points {
        let exact = shadow.irradiance(p, Vec3::Y).unwrap().x as f64;
        se += (read(s, p).0 as f64 - exact).powi(2);
        sum += exact;
    }
    let n = points.len() as f64;
    (se / n).sqrt() / (sum / n)
}

/// Floor (x, z) of the shadow lamp point `l` casts of plate point `q`.
fn cast(l: Vec3, q: Vec3) -> Vec2 {
    let s = l + (q - l) * (l.y / (l.y - q.y));
    Vec2::new(s.x, s.z)
}

/// Convex hull, counter-clockwise in (x, z) (Andrew's monotone chain).
fn hull(mut points: Vec<Vec2>) -> Vec<Vec2> {
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let turn = |o: Vec2, a: Vec2, b: Vec2| (a - o).perp_dot(b - o);
    let mut chain: Vec<Vec2> = Vec::new();
    for pass in [points.clone(), points.into_iter().rev().collect()] {
        let start = chain.len();
        for p in pass {
            while chain.len() >= start + 2
                && turn(chain[chain.len() - 2], chain[chain.len() - 1], p) <= 0.0
            {
                chain.pop();
            }
            chain.push(p);
        }
        chain.pop();
    }
    chain
}

/// Distance from `p` to the convex counter-clockwise `polygon` when outside
/// it, minus the distance to its boundary when inside, metres.
fn signed_distance(polygon: &[Vec2], p: Vec2) -> f32 {
    let edges = || (0..polygon.len()).map(|i| (polygon[i], polygon[(i + 1) % polygon.len()]));
    if edges().all(|(a, b)| (b - a).perp_dot(p - a) >= 0.0) {
        -edges()
            .map(|(a, b)| (b - a).perp_dot(p - a) / (b - a).length())
            .fold(f32::INFINITY, f32::min)
    } else {
        edges()
            .map(|(a, b)| {
                let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                p.distance(a + t * (b - a))
            })
            .fold(f32::INFINITY, f32::min)
    }
}

/// An absolute bound on [`floor_error`] at element size `h` from the geometry
/// alone, point by point over the same 100 × 100 grid. A point p is
/// interpolated on a triangle of legs h, within d = √2·h (plus 2 mm for the
/// receiver's offsets and the cells' jittered samples, as in [`class`]) of p.
/// - When no point within d of p is in the shadow (p further than d from
///   the outer penumbra, the Minkowski sum of the cast plate and the
///   lamp, i.e. the hull of every lamp corner's cast of every plate
///   corner), the lit bound of [`lit_and_umbra_points_match_the_closed_form`]
///   holds: E₀·(h²/H² + 2e-4).
/// - When every point within d is in the umbra (inside every lamp corner's
///   cast by more than d: the umbra is their intersection), the error is 0.
/// - Otherwise, the vertex values (Σ over cells of exact factor × V, V in
///   {0, 1}) and the closed form both lie in [0, unoccluded], so the error
///   is at most the largest unoccluded irradiance within d of p:
///   E_u(p) + d·max|∇E_u|, with |∇E_u| ≤ 1.04·E₀/H (see the lit bound), plus
///   the evaluation point's 2e-4·E₀.
///
/// The relative RMS is then at most √(mean B²) / mean E. Loose: it takes the
/// whole penumbra band, a few elements wide, at the largest error it could
/// have; the rate below is the tight check.
fn floor_error_bound(h: f32, shadow: &LampAndOccluder) -> (f64, [usize; 3]) {
    let e0 = shadow.irradiance(Vec3::ZERO, Vec3::Y).unwrap().x;
    let casts: Vec<Vec<Vec2>> = shadow
        .lamp
        .iter()
        .map(|&l| hull(shadow.occluder.iter().map(|&q| cast(l, q)).collect()))
        .collect();
    let outer = hull(casts.concat());
    let d = std::f32::consts::SQRT_2 * h + 0.002;
    let inset = 2.0 * RECEIVER_INSET * e0;
    let (mut b2, mut exact, mut classes) = (0.0f64, 0.0f64, [0usize; 3]);
    let points = floor_points(100, 7);
    for &p in &points {
        let q = Vec2::new(p.x, p.z);
        let b = if signed_distance(&outer, q) > d {
            classes[0] += 1;
            e0 * h * h / (LAMP_HEIGHT * LAMP_HEIGHT) + inset
        } else if casts.iter().all(|c| signed_distance(c, q) < -d) {
            classes[1] += 1;
            0.0
        } else {
            classes[2] += 1;
            shadow.unoccluded_irradiance(p, Vec3::Y).x + 1.04 * e0 * d / LAMP_HEIGHT + inset
        };
        b2 += (b as f64).powi(2);
        exact += shadow.irradiance(p, Vec3::Y).unwrap().x as f64;
    }
    let n = points.len() as f64;
    ((b2 / n).sqrt() / (exact / n), classes)
}

#[test]
fn floor_error_falls_as_the_uniform_mesh_is_refined() {
    let shadow = shadow();
    let errors: Vec<(f32, usize, f64)> = [0.1f32, 0.05, 0.025]
        .iter()
        .map(|&h| {
            let s = solved(h);
            let m: &Mesh = &s.mesh;
            (h, m.elements.len(), floor_error(&s, &shadow))
        })
        .collect();
    for (h, elements, e) in &errors {
        let (bound, [lit, umbra, band]) = floor_error_bound(*h, &shadow);
        eprintln!(
            "h = {h} m: {elements} elements, floor relative RMS {:.3} % (bound {:.2} %; {lit} lit, {umbra} umbra, {band} band points)",
            100.0 * e,
            100.0 * bound
        );
        assert_eq!(lit + umbra + band, 10_000);
        assert!(lit > 0 && umbra > 0 && band > 0, "{lit} {umbra} {band}");
        assert!(
            *e <= bound,
            "h = {h}: relative RMS {e} above its geometric bound {bound}"
        );
    }
    // Rate: while h is wider than the 25 mm penumbra, the error lives in a band
    // about one element wide along the shadow's edges, where linear elements
    // interpolate a step: the squared error there is ≤ E₀²/3 per unit area
    // (the mean of (x/h − step)² over an element), so the band's share of the
    // mean-square error is ∝ h and the RMS falls at least as √h: by √2 per
    // halving (the smooth lit field's h² error and a resolved penumbra only
    // fall faster). Measured: ÷1.9 and ÷2.2 (docs/meshing.md).
    for w in errors.windows(2) {
        assert!(
            w[1].2 * std::f64::consts::SQRT_2 < w[0].2,
            "error fell slower than √h: {errors:?}"
        );
    }
}

/// Adaptive meshing from 50 mm at tolerance 0.1 leaves no splittable floor
/// leaf across which the lamp goes from seen to hidden: wherever the closed
/// form's seen fraction f = E / E_unoccluded ranges over Δf ≥ 0.75 across a
/// leaf's corners and the step it makes, half of Δf · ρ · max E_unoccluded,
/// is over twice the split threshold, the leaf must be at the minimum size.
///
/// The margins: the solver decides on the fraction it samples with 64 source
/// cells (±1/64 and the shadow rays' jitter) at a split gate of Δf ≥ 0.5, so
/// 0.75 is a boundary it sees whatever the sampling; the threshold is
/// tolerance × the mean irradiance of the round that decided, which moves by
/// less than a few per cent between rounds, well inside the factor 2. Probes
/// find many such leaves by their interpolation error; the shadow-boundary
/// test finds those whose boundary passes between the probes.
#[test]
fn adaptive_meshing_resolves_every_shadow_boundary_that_matters() {
    let shadow = shadow();
    let mut scene = scene_file("scenes/sharp-shadow.ron");
    scene.element_size = 0.05;
    scene.meshing.mode = MeshingMode::Adaptive;
    scene.meshing.tolerance = 0.1;
    let s = pipeline::solve(&scene, |_| true).expect("solves");
    let refinement = s.refinement.as_ref().expect("adaptive");
    let mesh = &s.mesh;
    let (mut sum, mut area) = (0.0f64, 0.0f64);
    for (v, vertex) in mesh.vertices.iter().enumerate() {
        sum += (luminance(s.solution.irradiance[v]) * vertex.area_weight) as f64;
        area += vertex.area_weight as f64;
    }
    let threshold = refinement.tolerance * (sum / area) as f32;
    let straddling = |mesh: &Mesh| {
        let floor = mesh
            .pieces
            .iter()
            .position(|p| p.normal.y > 0.99 && p.corners[0].y.abs() < 1e-6)
            .expect("a floor piece") as u32;
        let piece = &mesh.pieces[floor as usize];
        let rho = luminance(mesh.patches[piece.patch as usize].reflectance);
        let mut found = Vec::new();
        for (e, el) in mesh.elements.iter().enumerate() {
            if el.piece != floor {
                continue;
            }
            let (mut lo, mut hi, mut full_max) = (f32::INFINITY, f32::NEG_INFINITY, 0.0f32);
            for &v in &el.vertices {
                let x = mesh.vertices[v as usize].position;
                let full = shadow.unoccluded_irradiance(x, Vec3::Y).x;
                let f = shadow.irradiance(x, Vec3::Y).unwrap().x / full;
                (lo, hi, full_max) = (lo.min(f), hi.max(f), full_max.max(full));
            }
            let step = 0.5 * (hi - lo) * rho * full_max;
            let size = mesh.element_extent(e as u32);
            let splittable =
                el.level < piece.max_level && size >= 2.0 * refinement.min_element_size;
            if hi - lo >= 0.75 && step > 2.0 * threshold {
                found.push((e, size, hi - lo, step / threshold, splittable));
            }
        }
        found
    };
    let start = straddling(&Mesh::build(&scene, scene.element_size).unwrap());
    let after = straddling(mesh);
    let unresolved: Vec<_> = after.iter().filter(|l| l.4).collect();
    eprintln!(
        "{} → {} elements, {} leaves marked for a shadow boundary alone; floor leaves across a boundary: {} at the start, {} after ({} splittable)",
        refinement.initial_elements,
        mesh.elements.len(),
        refinement.shadow_marked,
        start.len(),
        after.len(),
        unresolved.len()
    );
    assert!(start.len() > 20, "the plate casts a shadow: {start:?}");
    assert!(
        unresolved.is_empty(),
        "splittable leaves across a shadow boundary (element, size m, Δf, step/threshold, splittable): {unresolved:?}"
    );
}
