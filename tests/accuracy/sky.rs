//! Sky light against closed forms and independent code paths: the floor of an
//! open box sees π·L·F of a uniform sky, an open box under a uniform sky is the
//! box closed by a black lid of that radiance, a convex cube gets π·L on every
//! face, the CIE overcast sky's horizontal and vertical irradiance, the
//! reference tracer, the energy books, a closed box, adaptive meshing and a
//! free-space gather.
//!
//! **The noise bound.** The sky's shot estimates E = π·mean(L·V) from one
//! jittered direction in each of side × side strata of the unit square (warped
//! to cosine-weighted directions). Each stratum's sample is a random variable
//! within [min, max] of f = L·V over the stratum, so its variance is at most
//! (max − min)²/4 (Popoviciu), and independent strata add: σ(E) ≤
//! (π/N)·√(Σ_k r_k²/4), N = side². [`noise_bound`] takes r_k from f at the
//! stratum's four corners, which brackets f where it is monotone across the
//! stratum (visibility is a step the corners see unless the boundary enters
//! and leaves between two corners, a curvature that the fine strata used here
//! leave to the few strata at a box's corners). Tolerances are 4 σ of it.

use crate::support::{prepare, render_with_threads, scene};
use diffusor::analytic;
use diffusor::final_gather::FinalGather;
use diffusor::form_factor::sky::strata_side;
use diffusor::mesh::Mesh;
use diffusor::ray_caster::RayCaster;
use diffusor::reference::Reference;
use diffusor::sampling::{Frame, cosine_hemisphere};
use diffusor::scene::{GatherSettings, Scene, Sky};
use diffusor::solve::{ProgressiveSolver, Solution};
use glam::{DVec3, Vec3};
use std::f32::consts::PI;

/// The inward-facing quads of a unit box [0, 1]³: floor and four walls, then
/// (with `lid`) the top facing down. Materials `floor`, `wall`, `lid`.
fn box_objects(lid: bool) -> String {
    let mut o = String::from(
        r#"
        (name: "floor", material: "floor", shape: Quad([(0,0,0), (0,0,1), (1,0,1), (1,0,0)])),
        (name: "west", material: "wall", shape: Quad([(0,0,0), (0,1,0), (0,1,1), (0,0,1)])),
        (name: "east", material: "wall", shape: Quad([(1,0,0), (1,0,1), (1,1,1), (1,1,0)])),
        (name: "north", material: "wall", shape: Quad([(0,0,0), (1,0,0), (1,1,0), (0,1,0)])),
        (name: "south", material: "wall", shape: Quad([(0,0,1), (0,1,1), (1,1,1), (1,0,1)])),"#,
    );
    if lid {
        o.push_str(
            r#"
        (name: "lid", material: "lid", shape: Quad([(0,1,0), (1,1,0), (1,1,1), (0,1,1)])),"#,
        );
    }
    o
}

/// A unit box, open at the top unless `lid` is given (a black emitter of
/// radiance `lid`), floor and walls of reflectance `floor` and `wall`, with
/// `extra` fields (sky, solver, mesh).
fn unit_box(floor: f32, wall: f32, lid: Option<Vec3>, extra: &str) -> Scene {
    let lid_material = match lid {
        Some(l) => format!(
            r#""lid": (reflectance: (0, 0, 0), emission: ({}, {}, {})),"#,
            l.x, l.y, l.z
        ),
        None => String::new(),
    };
    scene(&format!(
        r#"(
        materials: {{
            "floor": (reflectance: ({floor}, {floor}, {floor})),
            "wall": (reflectance: ({wall}, {wall}, {wall})),
            {lid_material}
        }},
        objects: [{}],
        camera: (eye: (0.5, 3, 0.51), target: (0.5, 0, 0.5), fov_y_degrees: 60, width: 32, height: 32),
        {extra}
    )"#,
        box_objects(lid.is_some())
    ))
}

fn solved(scene: &Scene) -> (Mesh, RayCaster, Solution) {
    let (mesh, caster) = prepare(scene);
    let s = ProgressiveSolver::new(&mesh, &caster, &scene.solver)
        .unwrap()
        .run(|_| true);
    (mesh, caster, s)
}

/// Where vertex `v` receives, its normal and its patch.
fn receiver(mesh: &Mesh, v: usize) -> (Vec3, Vec3, u32) {
    let vx = &mesh.vertices[v];
    let pc = &mesh.pieces[vx.piece as usize];
    (
        mesh.evaluation_point(vx.piece, vx.position),
        pc.normal,
        pc.patch,
    )
}

/// The module docs' bound on σ of the sky's direct irradiance at `x` (normal
/// `n`, on patch `own`) from side × side strata, W·m⁻² per channel.
fn noise_bound(sky: &Sky, caster: &RayCaster, x: Vec3, n: Vec3, own: u32, side: u32) -> Vec3 {
    let frame = Frame::projected_axis(n);
    // f at the (side + 1)² stratum corners; a corner on the square's edge
    // u1 = 1 is the horizon, pulled in by a hair to stay a direction.
    let corner = |i: u32, j: u32| {
        let u1 = (i as f32 / side as f32).min(1.0 - 1e-6);
        let u2 = j as f32 / side as f32;
        let dir = frame.to_world(cosine_hemisphere(u1, u2)).normalize();
        if caster.occluded_ray_uncounted(x, dir, f32::INFINITY, [own, own]) {
            Vec3::ZERO
        } else {
            sky.radiance(dir)
        }
    };
    let grid: Vec<Vec<Vec3>> = (0..=side)
        .map(|i| (0..=side).map(|j| corner(i, j)).collect())
        .collect();
    let mut sum = Vec3::ZERO;
    for i in 0..side as usize {
        for j in 0..side as usize {
            let c = [
                grid[i][j],
                grid[i + 1][j],
                grid[i][j + 1],
                grid[i + 1][j + 1],
            ];
            let hi = c.iter().fold(Vec3::splat(f32::MIN), |a, b| a.max(*b));
            let lo = c.iter().fold(Vec3::splat(f32::MAX), |a, b| a.min(*b));
            sum += (hi - lo) * (hi - lo) / 4.0;
        }
    }
    let n_rays = (side * side) as f32;
    PI * sum.powf(0.5) / n_rays
}

/// The floor's middle vertex of a unit box: (0.5, 0, 0.5).
fn floor_centre(mesh: &Mesh) -> usize {
    mesh.vertices
        .iter()
        .position(|v| {
            mesh.pieces[v.piece as usize].patch == 0
                && v.position.distance(Vec3::new(0.5, 0.0, 0.5)) < 1e-5
        })
        .expect("a vertex at the floor's centre")
}

/// (Issue 15, test 1.) The floor's centre of a black open box under Uniform(L) receives
/// E = π·L·F, F the view factor from that point to the square opening
/// (`analytic::form_factor`, exact for a convex polygon above the point's
/// plane), since black walls reflect nothing and the opening is all it sees
/// of the sky. Tolerance 4 σ of the noise bound (module docs) plus 1e-5·E
/// for f32 sums over 4096 rays.
#[test]
fn an_open_box_floor_centre_gets_pi_l_times_its_view_factor_to_the_opening() {
    let l = Vec3::new(1.0, 2.0, 0.5);
    let scene = unit_box(
        0.0,
        0.0,
        None,
        "sky: Uniform((1, 2, 0.5)), solver: (sky_rays: 4096), mesh: (element_size: 0.1, meshing: Uniform),",
    );
    let (mesh, caster, s) = solved(&scene);
    assert_eq!(s.stats.shots, 1, "the sky shoots, then nothing is unshot");
    let v = floor_centre(&mesh);
    let (x, n, own) = receiver(&mesh, v);
    let opening = [
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(0.0, 1.0, 1.0),
    ];
    let f = analytic::form_factor(x, n, &opening) as f32;
    // Point to a coaxial parallel unit square at distance 1: F ≈ 0.2395.
    assert!((f - 0.2395).abs() < 1e-3, "F = {f}");
    let expected = PI * l * f;
    let sigma = noise_bound(scene.sky.as_ref().unwrap(), &caster, x, n, own, 64);
    let got = s.irradiance[v];
    println!("E = {got} vs π·L·F = {expected}, σ bound {sigma}");
    let tol = 4.0 * sigma + 1e-5 * expected;
    assert!(
        ((got - expected).abs() - tol).max_element() <= 0.0,
        "E = {got} vs {expected} ± {tol}"
    );
    // The bound is not vacuous: well below the signal.
    assert!(sigma.y < 0.02 * expected.y, "σ {sigma}");
}

/// (Issue 15, test 2.) The furnace-like identity: an open box under Uniform(L) is the same
/// box closed by a lid that emits Le = L and reflects nothing (a black
/// emitter in the opening sends the walls exactly what the sky sends them
/// through it), at every vertex of the floor and walls, with ρ > 0. The two
/// solves share only the reflector shots; the sky's direct light is the sky
/// estimator's, the lid's Lambert's exact factor (unoccluded inside a convex
/// box, so exact to f32). Per vertex tolerance: 4·√(σ_v² + σ_ind²), σ_v the
/// sky's noise bound there and σ_ind = ρ/(1 − ρ)·max σ/√n_p for the noise the
/// reflected light carries (each patch's radiosity averages its n_p ≥ 100
/// vertices' independent noise); plus q, the reflector shots' own quadrature
/// noise (each source cell carries the radiosity at one jittered point, and
/// the two solves shoot in different orders, so with different jitter):
/// measured, not derived, as the largest difference anywhere between two lid
/// solves that differ only in their seed; plus 1e-5·E for f32. (With black
/// walls, where only the sky's direct noise is left, the worst vertex of 605
/// sits at 2.7 σ of its bound.)
#[test]
fn an_open_box_under_a_uniform_sky_is_the_box_closed_by_a_black_lid_of_that_radiance() {
    let l = Vec3::new(1.0, 1.0, 1.0);
    let settings = "solver: (residual: 1e-6, sky_rays: 4096, shooter_cells: 256), mesh: (element_size: 0.1, meshing: Uniform),";
    let open = unit_box(
        0.4,
        0.6,
        None,
        &format!("sky: Uniform((1, 1, 1)), {settings}"),
    );
    let closed = unit_box(0.4, 0.6, Some(l), settings);
    let reseeded = unit_box(
        0.4,
        0.6,
        Some(l),
        "solver: (residual: 1e-6, sky_rays: 4096, shooter_cells: 256, seed: 1), mesh: (element_size: 0.1, meshing: Uniform),",
    );
    let (om, oc, os) = solved(&open);
    let (cm, _, cs) = solved(&closed);
    let (_, _, rs) = solved(&reseeded);
    let q = cs
        .irradiance
        .iter()
        .zip(&rs.irradiance)
        .fold(Vec3::ZERO, |m, (a, b)| m.max((*a - *b).abs()));
    println!("reflector quadrature between seeds: {q}");
    let sky = open.sky.unwrap();
    let side = strata_side(open.solver.sky_rays);
    let sigmas: Vec<Vec3> = (0..om.vertices.len())
        .map(|v| {
            let (x, n, own) = receiver(&om, v);
            noise_bound(&sky, &oc, x, n, own, side)
        })
        .collect();
    let max_sigma = sigmas.iter().fold(Vec3::ZERO, |a, b| a.max(*b));
    let per_patch = om.vertices.len() / 5;
    assert!(per_patch >= 100, "{per_patch} vertices per patch");
    let sigma_ind = max_sigma * (0.6 / 0.4) / (per_patch as f32).sqrt();
    let mut checked = 0;
    let mut worst = 0.0f32;
    for (v, sigma) in sigmas.iter().enumerate() {
        assert_eq!(om.vertices[v].position, cm.vertices[v].position);
        let (a, b) = (os.irradiance[v], cs.irradiance[v]);
        let tol = 4.0 * (*sigma * *sigma + sigma_ind * sigma_ind).powf(0.5) + q + 1e-5 * b;
        let excess = ((a - b).abs() - tol).max_element();
        worst = worst.max(((a - b).abs() / b).max_element());
        assert!(excess <= 0.0, "vertex {v}: sky {a} vs lid {b} ± {tol}");
        checked += 1;
    }
    println!("{checked} vertices, worst relative difference {worst:.4}");
    assert_eq!(checked, om.vertices.len());
    assert!(checked >= 500);
}

/// A unit cube block (faces outward) of reflectance 0.5 and `sky`.
fn cube(sky: &str) -> Scene {
    scene(&format!(
        r#"(
        materials: {{ "grey": (reflectance: (0.5, 0.5, 0.5)) }},
        objects: [(name: "cube", material: "grey", shape: Box(min: (0, 0, 0), max: (1, 1, 1)))],
        sky: {sky},
        mesh: (element_size: 0.25, meshing: Uniform),
    )"#
    ))
}

/// (Issue 15, test 2b.) A convex cube under Uniform(L): no face sees another, so every ray of
/// every vertex escapes and E = π·L on every face, from the sky alone (what
/// the faces reflect leaves, and is booked as lost: ρ·π·L·A). Tolerance: f32,
/// the sum of 256 equal radiances is exact and ×π/N rounds once (1e-6).
#[test]
fn a_cube_under_a_uniform_sky_gets_pi_l_on_every_face() {
    let scene = cube("Uniform((1, 2, 3))");
    let (mesh, _, s) = solved(&scene);
    let expected = PI * Vec3::new(1.0, 2.0, 3.0);
    let mut faces = std::collections::BTreeSet::new();
    for (v, e) in s.irradiance.iter().enumerate() {
        assert!(
            ((*e - expected).abs() / expected).max_element() < 1e-6,
            "vertex {v}: {e}"
        );
        faces.insert(mesh.pieces[mesh.vertices[v].piece as usize].patch);
    }
    assert_eq!(faces.len(), 6, "every face checked");
    // Reflected light all escapes: lost = ρ·ΣE·A = 0.5·π·L·6 m².
    let lost = DVec3::from(s.stats.lost_power);
    let reflected = 0.5 * expected.as_dvec3() * 6.0;
    assert!(
        ((lost - reflected) / reflected).abs().max_element() < 1e-5,
        "lost {lost} vs {reflected}"
    );
    assert!(
        ((DVec3::from(s.stats.sky_power) - 2.0 * reflected) / reflected)
            .abs()
            .max_element()
            < 1e-5
    );
}

/// (Issue 15, test 3.) The CIE overcast sky L(θ) = Lz(1 + 2cosθ)/3 over an unobstructed plane.
///
/// Horizontal (normal +y): E = ∫₀^{2π}∫₀^{π/2} Lz(1 + 2cosθ)/3 · cosθ sinθ dθ dφ
/// = (2π Lz/3)·(1/2 + 2/3) = (7π/9)·Lz.
///
/// Vertical (normal +x), only the upper half of its hemisphere lit: with
/// ω = (sinθ cosφ, cosθ, sinθ sinφ), cos to the normal = sinθ cosφ > 0 for
/// φ ∈ (−π/2, π/2): E = ∫₀^{π/2} Lz(1 + 2cosθ)/3 · sin²θ dθ · ∫ cosφ dφ
/// = (2Lz/3)·(π/4 + 2/3) = Lz·(π/6 + 4/9) ≈ 0.9680·Lz (0.396 of the
/// horizontal, the classic ratio for this sky).
///
/// The vertical quad sits below the horizontal one's plane and beyond its
/// edge, facing away from it, so neither sees the other. Tolerance 4 σ of the
/// noise bound at each vertex (the horizon crosses the vertical plane's
/// strata) plus 1e-5·E for f32.
#[test]
fn the_overcast_sky_gives_seven_ninths_pi_lz_on_a_horizontal_plane_and_its_closed_form_on_a_vertical_one()
 {
    let lz = Vec3::new(1.0, 2.0, 4.0);
    let scene = scene(
        r#"(
        materials: { "grey": (reflectance: (0.5, 0.5, 0.5)) },
        objects: [
            (name: "ground", material: "grey", shape: Quad([(-1, 0, -1), (-1, 0, 1), (1, 0, 1), (1, 0, -1)])),
            (name: "facade", material: "grey", shape: Quad([(5, -2, -1), (5, -1, -1), (5, -1, 1), (5, -2, 1)])),
        ],
        sky: CieOvercast((1, 2, 4)),
        solver: (sky_rays: 1024),
        mesh: (element_size: 0.5, meshing: Uniform),
    )"#,
    );
    let (mesh, caster, s) = solved(&scene);
    let horizontal = lz * (7.0 * PI / 9.0);
    let vertical = lz * (PI / 6.0 + 4.0 / 9.0);
    let sky = scene.sky.unwrap();
    let mut counts = [0, 0];
    for (v, e) in s.irradiance.iter().enumerate() {
        let (x, n, own) = receiver(&mesh, v);
        let (expected, k) = if n.y > 0.5 {
            (horizontal, 0)
        } else {
            assert!(n.x > 0.99, "the facade faces +x: {n}");
            (vertical, 1)
        };
        let sigma = noise_bound(&sky, &caster, x, n, own, 32);
        let tol = 4.0 * sigma + 1e-5 * expected;
        assert!(
            ((*e - expected).abs() - tol).max_element() <= 0.0,
            "vertex {v} (normal {n}): {e} vs {expected} ± {tol}"
        );
        counts[k] += 1;
    }
    println!("{counts:?} vertices checked");
    assert!(counts[0] >= 25 && counts[1] >= 15, "{counts:?}");
}

/// (Issue 15, test 4.) The reference tracer (own ray casting, paths that escape read the sky)
/// agrees with the solver on an open box under a uniform sky, at the floor's
/// centre and a wall's centre. Per channel |E_solver − E_ref| ≤
/// 4·√(σ_ref² + σ_sky²) + 4.4 % of the solver's indirect part; the indirect
/// part is E minus the same solve with black walls and floor. The 4.4 % is a
/// measured allowance, not a derived one: the solver's indirect deficit on
/// the Cornell box at 25 mm was 2.2–4.4 % of the indirect part when this was
/// written, and is 0.2–4.1 % (± 1.3–3.2 %) at 20 points regenerated in
/// docs/accuracy-tables.md ("The solver's indirect deficit"). Its cause is
/// the vertex estimator's quadrature (docs/performance.md, "The low bias
/// found"), which grows with h; this box is meshed at 50 mm.
#[test]
fn the_reference_tracer_agrees_with_the_solver_under_a_sky() {
    let extra = "sky: Uniform((1, 1, 1)), solver: (residual: 1e-5, sky_rays: 4096), mesh: (element_size: 0.05, meshing: Uniform),";
    let lit = unit_box(0.5, 0.5, None, extra);
    let black = unit_box(0.0, 0.0, None, extra);
    let (mesh, caster, s) = solved(&lit);
    let (bmesh, _, bs) = solved(&black);
    let reference = Reference::new(&mesh, 7);
    let sky = lit.sky.unwrap();
    let points = [
        (Vec3::new(0.5, 0.0, 0.5), 0u32),
        (Vec3::new(0.0, 0.5, 0.5), 1),
        (Vec3::new(0.5, 0.9, 0.0), 3),
    ];
    let mut checked = 0;
    for (k, (p, patch)) in points.iter().enumerate() {
        let v = mesh
            .vertices
            .iter()
            .position(|vx| {
                mesh.pieces[vx.piece as usize].patch == *patch && vx.position.distance(*p) < 1e-5
            })
            .expect("a vertex there");
        assert_eq!(bmesh.vertices[v].position, mesh.vertices[v].position);
        let (x, n, own) = receiver(&mesh, v);
        let r = reference.irradiance(mesh.vertices[v].position, n, Some(own), 1 << 15, k as u64);
        let sigma_sky = noise_bound(&sky, &caster, x, n, own, 64);
        let indirect = (s.irradiance[v] - bs.irradiance[v]).max(Vec3::ZERO);
        let tol =
            4.0 * (r.error() * r.error() + sigma_sky * sigma_sky).powf(0.5) + 0.044 * indirect;
        let got = s.irradiance[v];
        println!(
            "{p}: solver {got} (direct {}), reference {} ± {}",
            bs.irradiance[v],
            r.value(),
            r.error()
        );
        assert!(
            ((got - r.value()).abs() - tol).max_element() <= 0.0,
            "{p}: solver {got} vs reference {} ± {tol}",
            r.value()
        );
        checked += 1;
    }
    assert_eq!(checked, 3);
}

/// (Issue 15, test 6.) The books balance with a sky (bookkeeping: lost is the remainder), the
/// sky's line is what it delivered, Σ E_sky·w (bookkeeping), and what is lost
/// is ≥ 0 and below what the surfaces reflected (physics: light reflected
/// out through the opening is part of what was reflected).
#[test]
fn the_energy_books_balance_with_a_sky() {
    let scene = unit_box(
        0.5,
        0.7,
        None,
        "sky: CieOvercast((2, 1, 1)), solver: (residual: 1e-6), mesh: (element_size: 0.1, meshing: Uniform),",
    );
    let (mesh, _, s) = solved(&scene);
    let st = &s.stats;
    let (emitted, absorbed, unshot, lost, sky) = (
        DVec3::from(st.emitted_power),
        DVec3::from(st.absorbed_power),
        DVec3::from(st.unshot_power),
        DVec3::from(st.lost_power),
        DVec3::from(st.sky_power),
    );
    println!("emitted {emitted}, absorbed {absorbed}, unshot {unshot}, lost {lost}, sky {sky}");
    assert!(
        ((emitted - (absorbed + unshot + lost)) / emitted)
            .abs()
            .max_element()
            < 1e-6
    );
    assert_eq!(emitted, sky, "the sky is the only source");
    let reflected: DVec3 = s
        .irradiance
        .iter()
        .enumerate()
        .map(|(v, e)| {
            let vx = &mesh.vertices[v];
            let rho = mesh.patches[mesh.pieces[vx.piece as usize].patch as usize].reflectance;
            (rho * *e).as_dvec3() * vx.area_weight as f64
        })
        .sum();
    assert!(lost.min_element() > 0.0, "light leaves through the opening");
    assert!(
        (lost - reflected).max_element() < 0.0,
        "lost {lost} vs reflected {reflected}"
    );
}

/// (Issue 15, test 6b.) A closed box under a sky gets no sky light: no ray from inside escapes,
/// so every vertex's E is exactly 0 and the sky delivered nothing (a real
/// check of "meets no surface": a leak through an edge would show).
#[test]
fn a_closed_box_under_a_sky_gets_no_sky_light() {
    let scene = scene(
        r#"(
        materials: { "grey": (reflectance: (0.5, 0.5, 0.5)) },
        objects: [(name: "room", material: "grey", shape: Box(min: (0, 0, 0), max: (1, 0.8, 0.6), inward: true))],
        sky: Uniform((1, 1, 1)),
        mesh: (element_size: 0.1, meshing: Uniform),
    )"#,
    );
    let (mesh, _, s) = solved(&scene);
    assert!(mesh.vertices.len() > 100);
    assert!(s.irradiance.iter().all(|e| *e == Vec3::ZERO));
    assert_eq!(s.stats.sky_power, [0.0; 3]);
    assert_eq!(s.stats.unshot_power, [0.0; 3]);
}

/// Adaptive meshing re-gathers the sky on the vertices its splits add: on a
/// grey floor between black walls, E is the sky's direct light alone, so every
/// floor vertex, old or new, must read π·L·F of the opening (as test 1, within
/// 4 σ of its noise bound plus 1e-5·E). Without the re-gather a new vertex
/// would read only what it interpolates or nothing.
#[test]
fn adaptive_meshing_gives_new_vertices_the_sky() {
    let adaptive = unit_box(
        0.8,
        0.0,
        None,
        "sky: Uniform((1, 1, 1)), solver: (sky_rays: 1024), mesh: (element_size: 0.25, meshing: Adaptive, tolerance: 0.02),",
    );
    let uniform_elements = {
        let (m, _) = prepare(&adaptive);
        m.elements.len()
    };
    let solved = diffusor::pipeline::prepare(&adaptive)
        .unwrap()
        .solve(&adaptive, |_| true)
        .unwrap();
    let (mesh, caster, s) = (&solved.mesh, &solved.caster, &solved.solution);
    assert!(
        mesh.elements.len() > uniform_elements,
        "refinement split something: {} elements from {uniform_elements}",
        mesh.elements.len()
    );
    let sky = adaptive.sky.unwrap();
    let opening = [
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(0.0, 1.0, 1.0),
    ];
    let mut checked = 0;
    for v in 0..mesh.vertices.len() {
        let (x, n, own) = receiver(mesh, v);
        if own != 0 {
            continue;
        }
        let expected = PI * analytic::form_factor(x, n, &opening) as f32;
        let sigma = noise_bound(&sky, caster, x, n, own, 32).x;
        let got = s.irradiance[v].x;
        assert!(
            (got - expected).abs() <= 4.0 * sigma + 1e-5 * expected,
            "floor vertex {v} at {}: {got} vs {expected} ± {}",
            mesh.vertices[v].position,
            4.0 * sigma
        );
        checked += 1;
    }
    println!(
        "{checked} floor vertices on {} elements",
        mesh.elements.len()
    );
    assert!(checked > 25);
}

/// A diffusor in free space facing up, above everything, reads the sky by a
/// final gather: all its rays escape, so E = π·L exactly (f32).
#[test]
fn a_free_space_gather_reads_the_sky() {
    let scene = unit_box(
        0.5,
        0.5,
        None,
        "sky: Uniform((2, 2, 2)), mesh: (element_size: 0.25, meshing: Uniform),",
    );
    let (mesh, caster, s) = solved(&scene);
    let gather = FinalGather::new(&mesh, &caster, &s, GatherSettings::default(), 3);
    let g = gather.gather(Vec3::new(0.5, 1.5, 0.5), Vec3::Y, u32::MAX, 0);
    assert!(
        (g.irradiance - Vec3::splat(2.0 * PI)).abs().max_element() < 1e-5,
        "{g:?}"
    );
    assert!(g.indirect == Vec3::ZERO, "nothing above reflects: {g:?}");
    // Facing down into the box: it sees the floor and walls, not the sky.
    let g = gather.gather(Vec3::new(0.5, 1.5, 0.5), Vec3::NEG_Y, u32::MAX, 1);
    assert!(g.indirect.x > 0.0, "{g:?}");
}

/// The bundled sky scene renders, and the same on 1 and 2 threads (the sky
/// rays are keyed by vertex, not by the thread that casts them).
#[test]
fn the_bundled_sky_scene_renders_the_same_on_any_thread_count() {
    let scene = crate::support::scene_file("scenes/open-box-sky.ron");
    assert!(scene.sky.is_some());
    let one = render_with_threads(&scene, 1);
    let two = render_with_threads(&scene, 2);
    assert_eq!(
        crate::support::bits(&one.solution.irradiance),
        crate::support::bits(&two.solution.irradiance)
    );
    assert!(one.solution.stats.sky_power[1] > 0.0);
}

/// The noise of the default ray count, measured: σ of E_sky over 400 keys at
/// the floor's centre of the black open box (where E = π·L·F, F ≈ 0.24), at
/// `solver.sky_rays`' default (256, 16 × 16 strata). It must not exceed the
/// module docs' bound there (with 3 standard errors of a σ estimated from
/// n = 400 draws, σ/√(2n)), and the mean must be π·L·F within 4 σ/√n: the
/// estimator is unbiased. docs/scene-format.md quotes the printed figures.
#[test]
fn the_default_sky_rays_noise_is_within_its_bound() {
    let scene = unit_box(
        0.0,
        0.0,
        None,
        "sky: Uniform((1, 1, 1)), mesh: (element_size: 0.1, meshing: Uniform),",
    );
    let (mesh, caster) = prepare(&scene);
    let sky = scene.sky.unwrap();
    let side = strata_side(scene.solver.sky_rays);
    assert_eq!(side, 16);
    let (x, n, own) = receiver(&mesh, floor_centre(&mesh));
    let draws = 400;
    let values: Vec<f64> = (0..draws)
        .map(|k| {
            diffusor::form_factor::sky::irradiance_at(&sky, &caster, x, n, own, side, k)
                .0
                .x as f64
        })
        .collect();
    let mean = values.iter().sum::<f64>() / draws as f64;
    let sigma =
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (draws - 1) as f64).sqrt();
    let expected = std::f64::consts::PI
        * analytic::form_factor(
            x,
            n,
            &[
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(1.0, 1.0, 1.0),
                Vec3::new(0.0, 1.0, 1.0),
            ],
        );
    let bound = noise_bound(&sky, &caster, x, n, own, side).x as f64;
    println!(
        "{side}² rays: σ = {sigma:.5} W·m⁻² = {:.2} % of E = {expected:.5} (bound {bound:.5}, {:.2} %); mean {mean:.5}",
        100.0 * sigma / expected,
        100.0 * bound / expected
    );
    assert!(
        sigma <= bound * (1.0 + 3.0 / (2.0 * draws as f64).sqrt()),
        "σ {sigma} > bound {bound}"
    );
    assert!(
        (mean - expected).abs() <= 4.0 * sigma / (draws as f64).sqrt(),
        "mean {mean} vs {expected}"
    );
}
