//! Point and spot lights against their closed forms: E = I·cos θ / r² on a
//! black plane, the inverse-square law, a spot's cone edge, the energy
//! identity and the furnace of a point light in a closed box, and the
//! adaptive path beside an occluder.

use crate::support::{prepare, scene};
use diffusor::mesh::Mesh;
use diffusor::scene::Scene;
use diffusor::solve::{ProgressiveSolver, Solution};
use glam::DVec3;

/// A black (ρ = 0) 2 m × 2 m floor at y = 0, facing up, with `lights`.
fn black_floor(lights: &str, mesh: &str) -> Scene {
    scene(&format!(
        r#"(
        materials: {{ "black": (reflectance: (0, 0, 0)) }},
        objects: [
            (name: "floor", material: "black",
             shape: Quad([(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)])),
        ],
        lights: [{lights}],
        camera: (eye: (0, 3, 0.01), target: (0, 0, 0), fov_y_degrees: 60, width: 32, height: 32),
        mesh: {mesh},
        solver: (residual: 1e-6),
    )"#
    ))
}

fn solved(scene: &Scene) -> (Mesh, Solution) {
    let (mesh, caster) = prepare(scene);
    let s = ProgressiveSolver::new(&mesh, &caster, &scene.solver)
        .unwrap()
        .run(|_| true);
    (mesh, s)
}

/// Where vertex `v` receives (as the solver evaluates it), in f64.
fn receiver(mesh: &Mesh, v: usize) -> DVec3 {
    let vx = &mesh.vertices[v];
    mesh.evaluation_point(vx.piece, vx.position).as_dvec3()
}

/// E = I·cos θ / r² at every vertex of a black plane.
///
/// Tolerance 1e-5 relative. The closed form is evaluated in f64 at each
/// vertex's evaluation point (where the solver receives, lifted 1e-6 of the
/// diagonal and inset 1e-4 towards its element's centre, which moves E by up
/// to ~3e-5 relative at this element size, hence not at the vertex itself).
/// What is left is the solver's f32 arithmetic: r², the cosine and the
/// division, each a few ulp (6e-8), and the f32 sum E += ΔE of one shot: a
/// few 1e-7. The plane is black, so nothing else reaches it.
#[test]
fn a_point_light_gives_i_cos_over_r_squared_on_a_black_plane() {
    let i = DVec3::new(10.0, 5.0, 2.5);
    let light = DVec3::new(0.3, 0.7, -0.2);
    let scene = black_floor(
        "Point(position: (0.3, 0.7, -0.2), intensity: (10, 5, 2.5))",
        "(element_size: 0.1, meshing: Uniform)",
    );
    let (mesh, s) = solved(&scene);
    assert_eq!(s.stats.shots, 1, "one light shot, then nothing unshot");
    let mut worst = 0.0f64;
    for v in 0..mesh.vertices.len() {
        let x = receiver(&mesh, v);
        let d = light - x;
        let r2 = d.length_squared();
        let expected = i * (d.y / r2.sqrt()) / r2;
        let got = s.irradiance[v].as_dvec3();
        worst = worst.max(((got - expected) / expected).abs().max_element());
    }
    println!(
        "{} vertices: worst relative error {worst:.2e}",
        mesh.vertices.len()
    );
    assert!(worst < 1e-5, "worst relative error {worst}");
}

/// E at twice the distance is a quarter: a light straight above the plane's
/// centre at heights 0.5 and 1 m, read at the vertex under it (cos θ = 1).
#[test]
fn the_inverse_square_law_holds() {
    let below = |h: f32| {
        let scene = black_floor(
            &format!("Point(position: (0, {h}, 0), intensity: (1, 1, 1))"),
            "(element_size: 0.25, meshing: Uniform)",
        );
        let (mesh, s) = solved(&scene);
        let v = (0..mesh.vertices.len())
            .min_by(|&a, &b| {
                let d = |v: usize| mesh.vertices[v].position.length();
                d(a).total_cmp(&d(b))
            })
            .unwrap();
        assert!(mesh.vertices[v].position.length() < 1e-6);
        s.irradiance[v].x as f64
    };
    let (near, far) = (below(0.5), below(1.0));
    let ratio = near / far;
    println!("E(0.5 m) = {near}, E(1 m) = {far}, ratio {ratio}");
    // Both are 1/h² to f32 precision (and the 1e-6·diagonal lift changes
    // the ratio by ~1e-5): within 1e-4.
    assert!((near - 4.0).abs() < 4e-4 && (far - 1.0).abs() < 1e-4);
    assert!((ratio - 4.0).abs() < 4e-4, "ratio {ratio}");
}

/// A spot pointing straight down from 1 m: full inside its inner angle, zero
/// beyond its outer, and smoothstep in cos θ between, at every vertex.
///
/// On the plane y = 0 the angle from the axis at a point at distance ρ from
/// the foot is θ = atan(ρ/h), and cos θ is also the receiver's cosine, so
/// E = I·f(cos θ)·cos³θ/h². Tolerance as for the point light (1e-5 of the
/// on-axis value), except within 1e-4 rad of the two cone edges, where the
/// receiver's 1e-4 inset can move a vertex across the edge and the test says
/// nothing.
#[test]
fn a_spot_has_its_cone_edge_where_the_formula_says() {
    let (inner, outer) = (20.0f64, 35.0f64);
    let scene = black_floor(
        "Spot(position: (0, 1, 0), direction: (0, -3, 0), intensity: (2, 2, 2), \
         inner_angle_degrees: 20, outer_angle_degrees: 35)",
        "(element_size: 0.02, meshing: Uniform)",
    );
    let (mesh, s) = solved(&scene);
    let (ci, co) = (inner.to_radians().cos(), outer.to_radians().cos());
    let (mut inside, mut edge, mut outside) = (0, 0, 0);
    let mut worst = 0.0f64;
    for v in 0..mesh.vertices.len() {
        let x = receiver(&mesh, v);
        let d = DVec3::new(0.0, 1.0, 0.0) - x;
        let r = d.length();
        let cos = d.y / r;
        let theta = cos.acos();
        if (theta - inner.to_radians()).abs() < 1e-4 || (theta - outer.to_radians()).abs() < 1e-4 {
            continue;
        }
        let f = if cos >= ci {
            inside += 1;
            1.0
        } else if cos <= co {
            outside += 1;
            0.0
        } else {
            edge += 1;
            let t = (cos - co) / (ci - co);
            t * t * (3.0 - 2.0 * t)
        };
        let expected = 2.0 * f * cos / (r * r);
        let got = s.irradiance[v].x as f64;
        if f == 0.0 {
            assert_eq!(
                got,
                0.0,
                "beyond the outer angle at θ = {}°",
                theta.to_degrees()
            );
        }
        // Relative to the on-axis irradiance, 2 W·m⁻².
        worst = worst.max((got - expected).abs() / 2.0);
    }
    println!("{inside} inside, {edge} on the edge, {outside} outside: worst error {worst:.2e}");
    assert!(inside > 100 && edge > 100 && outside > 100);
    assert!(worst < 1e-5, "worst error {worst} of the on-axis value");
}

/// A closed unit box of reflectance `rho` with a point light inside it.
/// Elements of `h` metres.
fn lit_box(rho: f32, extra_light: &str, h: f32) -> Scene {
    scene(&format!(
        r#"(
        materials: {{ "wall": (reflectance: ({rho}, {rho}, {rho})) }},
        objects: [
            (name: "box", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: true), material: "wall"),
        ],
        lights: [Point(position: (0.4, 0.6, 0.45), intensity: (1, 2, 3)){extra_light}],
        camera: (eye: (0.5, 0.5, 0.05), target: (0.5, 0.5, 1.0), fov_y_degrees: 60, width: 32, height: 32),
        mesh: (element_size: {h}, meshing: Uniform),
        solver: (residual: 1e-6, max_shots: 100000),
    )"#
    ))
}

/// Emitted = absorbed + unshot + lost per channel to 1e-6 at every stage
/// (before the light has shot, after it, and converged), with Φ = 4π·I
/// (and a spot's closed-form power).
///
/// In a closed box `lost` is the receivers' quadrature error alone: the
/// point shot is exact at the vertices, but Σ w_v·E_v integrates their linear
/// interpolant, not the peaked 1/r² field, an O(h²) error (measured with
/// h = 1/16 m: 1.6e-3 of Φ after the light's shot, 3.3e-4 with h = 1/32, a
/// ratio of 4.7), and the walls' shots of the peaked radiosity it leaves add
/// the same kind of error, amplified by the bounces (9.2e-3 converged with
/// ρ = 0.6). Bound asserted: 2e-2 of Φ.
#[test]
fn the_energy_identity_holds_with_lights_in_a_closed_box() {
    let spot = ", Spot(position: (0.5, 0.9, 0.5), direction: (0, -1, 0), intensity: (1, 1, 1), \
                inner_angle_degrees: 30, outer_angle_degrees: 60)";
    for shots in [0, 1, 2, 5, 100000] {
        let mut scene = lit_box(0.6, spot, 0.0625);
        scene.solver.max_shots = shots;
        let cone = scene.point_lights[1].spot.unwrap();
        let phi = DVec3::new(1.0, 2.0, 3.0) * 4.0 * std::f64::consts::PI
            + DVec3::ONE * cone.solid_angle();
        let (_, s) = solved(&scene);
        let s = s.stats;
        for c in 0..3 {
            let emitted = s.emitted_power[c];
            assert!(
                (emitted - phi[c]).abs() < 1e-9 * phi[c],
                "{emitted} vs {}",
                phi[c]
            );
            let sum = s.absorbed_power[c] + s.unshot_power[c] + s.lost_power[c];
            assert!(
                (emitted - sum).abs() < 1e-6 * emitted,
                "after {shots} shots, channel {c}: {emitted} vs {sum}"
            );
            let lost = s.lost_power[c] / emitted;
            assert!(lost.abs() < 2e-2, "after {shots} shots: lost {lost}");
            if c == 0 {
                println!(
                    "after {} shots: lost fraction {lost:+.2e}, unshot {:.2e}",
                    s.shots, s.unshot_fraction
                );
            }
        }
    }
}

/// The furnace of a point light: in a closed box of uniform ρ every watt is
/// absorbed, so the mean irradiance over the walls is Φ/(S(1 − ρ)).
///
/// The identity is exact but for `lost` (the test above): the receivers'
/// O(h²) quadrature of the light's 1/r² field and of the peaked reflected
/// fields, while the residual 1e-6 is carried by the ambient term. Each
/// bounce's quadrature error is carried by the later ones, so the error grows
/// as 1/(1 − ρ). So the test asserts the quadrature's order: halving the
/// element size must cut the error at least 2.5× (h² says 4×; measured 3.7×
/// at ρ = 0.5, 2.8× at ρ = 0.8, where more of it comes from the smoother
/// later bounces) and leave (1 − ρ)·error under 1e-3 with h = 1/32 m
/// (measured 7.4e-4 at both ρ).
#[test]
fn the_furnace_of_a_point_light_holds() {
    for rho in [0.5f32, 0.8] {
        let error = |h: f32| {
            let scene = lit_box(rho, "", h);
            let (mesh, s) = solved(&scene);
            let area: f64 = mesh.patches.iter().map(|p| p.area as f64).sum();
            let mut integral = DVec3::ZERO;
            for v in 0..mesh.vertices.len() {
                integral += s.shown_irradiance(v).as_dvec3() * mesh.vertices[v].area_weight as f64;
            }
            let mean = integral / area;
            let phi = DVec3::new(1.0, 2.0, 3.0) * 4.0 * std::f64::consts::PI;
            let expected = phi / (area * (1.0 - rho as f64));
            let err = ((mean - expected) / expected).abs().max_element();
            println!(
                "ρ = {rho}, h = {h}: {} shots, mean E {:.5} vs {:.5}: {err:.2e} (lost {:+.2e})",
                s.stats.shots,
                mean.x,
                expected.x,
                s.stats.lost_power[0] / phi.x
            );
            err
        };
        let (coarse, fine) = (error(0.0625), error(0.03125));
        assert!(
            (1.0 - rho as f64) * fine < 1e-3,
            "ρ = {rho}: relative error {fine}"
        );
        assert!(
            coarse > 2.5 * fine,
            "ρ = {rho}: {coarse} → {fine}, not O(h²)"
        );
    }
}

/// Adaptive meshing with a point light over a grey floor and an occluder
/// facing up: new vertices are given the light's exact direct term, so every
/// lit vertex of the refined floor still matches I·cos θ/r² (1e-5, as on the
/// plain plane), shadowed ones read 0, and the floor was refined. Nothing
/// faces the floor (the occluder's front is up, its back receives nothing),
/// so its light is the point light's alone; it is grey because refinement
/// measures errors in reflected luminance, which a black floor has none of.
#[test]
fn adaptive_meshing_keeps_the_closed_form_in_the_light() {
    let text = r#"(
        materials: { "black": (reflectance: (0, 0, 0)), "grey": (reflectance: (0.5, 0.5, 0.5)) },
        objects: [
            (name: "floor", material: "grey",
             shape: Quad([(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)])),
            (name: "occluder", material: "black",
             shape: Quad([(-0.2, 0.5, -0.2), (-0.2, 0.5, 0.2), (0.2, 0.5, 0.2), (0.2, 0.5, -0.2)])),
        ],
        lights: [Point(position: (0.1, 1.2, 0.05), intensity: (3, 3, 3))],
        camera: (eye: (0, 3, 0.01), target: (0, 0, 0), fov_y_degrees: 60, width: 32, height: 32),
        mesh: (element_size: 0.25, meshing: Adaptive),
        solver: (residual: 1e-4),
    )"#;
    let scene = scene(text);
    let (mesh, caster) = prepare(&scene);
    let floor_vertices = |m: &Mesh| {
        (0..m.vertices.len())
            .filter(|&v| m.pieces[m.vertices[v].piece as usize].patch == 0)
            .count()
    };
    let before = floor_vertices(&mesh);
    let refined =
        diffusor::refine::solve(mesh, &caster, &scene.solver, &scene.meshing, |_| true).unwrap();
    let (mesh, s) = (&refined.mesh, &refined.solution);
    println!(
        "{before} → {} floor vertices in {} rounds",
        floor_vertices(mesh),
        refined.stats.rounds
    );
    assert!(
        floor_vertices(mesh) > 2 * before,
        "the floor was hardly refined"
    );
    let light = DVec3::new(0.1, 1.2, 0.05);
    let floor = 0u32;
    let (mut lit, mut dark, mut worst) = (0, 0, 0.0f64);
    for v in 0..mesh.vertices.len() {
        let piece = &mesh.pieces[mesh.vertices[v].piece as usize];
        if piece.patch != floor {
            continue;
        }
        let x = receiver(mesh, v);
        let d = light - x;
        // Whether the segment to the light passes through the occluder (y = 0.5).
        let t = (0.5 - x.y) / d.y;
        let at = x + d * t;
        let margin = 1e-3;
        let shadowed = at.x.abs() < 0.2 - margin && at.z.abs() < 0.2 - margin;
        let clear = at.x.abs() > 0.2 + margin || at.z.abs() > 0.2 + margin;
        let got = s.irradiance[v].x as f64;
        if shadowed {
            dark += 1;
            assert_eq!(got, 0.0, "lit in the umbra at {x}");
        } else if clear {
            lit += 1;
            let r2 = d.length_squared();
            let expected = 3.0 * (d.y / r2.sqrt()) / r2;
            worst = worst.max((got - expected).abs() / expected);
        }
    }
    println!("{lit} lit and {dark} shadowed floor vertices: worst relative error {worst:.2e}");
    assert!(lit > 50 && dark > 4);
    assert!(worst < 1e-5, "worst relative error {worst}");
}

/// The bundled scene lit by lights alone loads, and its power is theirs.
#[test]
fn the_bundled_point_light_scene_is_lit_by_its_lights_alone() {
    let scene = crate::support::scene_file("scenes/point-light.ron");
    assert_eq!(scene.point_lights.len(), 2);
    assert!(scene.materials.iter().all(|m| !m.is_emitter()));
    let (mesh, caster) = prepare(&scene);
    let solver = ProgressiveSolver::new(&mesh, &caster, &scene.solver).unwrap();
    let phi: DVec3 = scene.point_lights.iter().map(|l| l.power()).sum();
    assert!(phi.x > 0.0);
    assert!((solver.unshot_fraction() - 1.0).abs() < 1e-12);
}

/// The final gather's direct term includes a point light exactly: on the
/// black plane (no indirect light) a gathered point reads I·cos θ/r² at its
/// evaluation point, 1e-5 relative as for the solver: one exact shadow ray,
/// no sampling noise (the indirect part reads the black floor: zero).
#[test]
fn the_final_gather_adds_a_point_light_exactly() {
    use diffusor::final_gather::FinalGather;
    use diffusor::scene::GatherSettings;
    use glam::Vec3;
    let scene = black_floor(
        "Point(position: (0.3, 0.7, -0.2), intensity: (10, 5, 2.5))",
        "(element_size: 0.25, meshing: Uniform)",
    );
    let (mesh, caster) = prepare(&scene);
    let solution = ProgressiveSolver::new(&mesh, &caster, &scene.solver)
        .unwrap()
        .run(|_| true);
    let g = FinalGather::new(
        &mesh,
        &caster,
        &solution,
        GatherSettings::with_indirect(64),
        1,
    );
    let floor = 0u32;
    for (k, p) in [(0.1f32, 0.2f32), (-0.7, 0.6), (0.9, -0.9)]
        .iter()
        .enumerate()
    {
        let p = Vec3::new(p.0, 0.0, p.1);
        let got = g.gather(p, Vec3::Y, floor, k as u64);
        let x = mesh
            .evaluation_point(mesh.piece_of_patch_near(floor, p), p)
            .as_dvec3();
        let d = DVec3::new(0.3, 0.7, -0.2) - x;
        let r2 = d.length_squared();
        let expected = 10.0 * (d.y / r2.sqrt()) / r2;
        let err = (got.irradiance.x as f64 - expected).abs() / expected;
        assert!(err < 1e-5, "at {p}: {} vs {expected}", got.irradiance.x);
        assert_eq!(got.indirect, Vec3::ZERO);
    }
}

/// The Monte Carlo reference sees point lights too: on the black plane its
/// paths end at the first vertex, so it reads I·cos θ/r² exactly (1e-5, as
/// the solver), and in the lit box (ρ = 0.5) it agrees with the solver.
///
/// Box tolerance: 4 standard errors of the reference (σ ≈ 1 % of E with 4096
/// paths) plus 0.5 % of E for the solver's own mesh error at h = 1/32 m,
/// whose mean the furnace test above bounds at 1.5e-3. Measured: −1.2 … +1.1 %,
/// each within 1.3 σ, so the reference cannot resolve the solver's error
/// here; what the test checks is that neither misses or doubles the light.
#[test]
fn the_reference_agrees_with_the_solver_under_a_point_light() {
    use diffusor::reference::Reference;
    use glam::Vec3;
    let scene = black_floor(
        "Point(position: (0.3, 0.7, -0.2), intensity: (10, 5, 2.5))",
        "(element_size: 0.25, meshing: Uniform)",
    );
    let (mesh, _) = prepare(&scene);
    let reference = Reference::new(&mesh, 5);
    let p = Vec3::new(-0.4, 0.0, 0.3);
    let got = reference.irradiance(p, Vec3::Y, Some(0), 16, 0);
    // Where the reference starts its path (its own start point, not the
    // solver's evaluation point): the closed form is evaluated there.
    let x = diffusor::reference::tracer::Tracer::new(&mesh, diffusor::reference::LIFT)
        .start_point(0, p, Vec3::Y)
        .expect("the floor faces up")
        .as_dvec3();
    let d = DVec3::new(0.3, 0.7, -0.2) - x;
    let r2 = d.length_squared();
    let expected = 10.0 * (d.y / r2.sqrt()) / r2;
    assert!((got.irradiance[0] - expected).abs() < 1e-5 * expected);
    assert_eq!(got.std_error[0], 0.0);

    let scene = lit_box(0.5, "", 0.03125);
    let (mesh, s) = solved(&scene);
    let reference = Reference::new(&mesh, 5);
    for (k, (p, n)) in [
        (Vec3::new(0.5, 0.0, 0.5), Vec3::Y),
        (Vec3::new(0.2, 1.0, 0.7), Vec3::NEG_Y),
        (Vec3::new(1.0, 0.3, 0.2), Vec3::NEG_X),
        (Vec3::new(0.6, 0.8, 0.0), Vec3::Z),
    ]
    .into_iter()
    .enumerate()
    {
        let solver = crate::support::irradiance(&mesh, &s, p, n).as_dvec3();
        let piece = crate::support::piece_at(&mesh, p, n, 1e-4);
        let patch = mesh.pieces[piece as usize].patch;
        let r = reference.irradiance(p, n, Some(patch), 4096, k as u64);
        for c in 0..3 {
            let (e, sigma) = (r.irradiance[c], r.std_error[c]);
            let diff = (solver[c] - e).abs();
            if c == 0 {
                println!(
                    "at {p}: solver {:.4}, reference {e:.4} ± {sigma:.4}: {:+.2} %",
                    solver[c],
                    100.0 * (solver[c] - e) / e
                );
            }
            assert!(
                diff < 4.0 * sigma + 0.005 * e,
                "at {p}, channel {c}: {} vs {e} ± {sigma}",
                solver[c]
            );
        }
    }
}
