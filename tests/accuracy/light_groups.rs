//! Light groups: radiosity is linear in the emission, so the groups' solutions,
//! each solved with only its lights on, add up to the solve with every light
//! on; and a mix dims every part of what is read, the direct light that the
//! final gather reads from the lights included.

use crate::support::scene;
use diffusor::final_gather::FinalGather;
use diffusor::pipeline::{self, Solved};
use diffusor::scene::{GatherSettings, Mix, Scene};
use glam::Vec3;

/// A floor under two emitting plates (one per group), a point light between
/// them and a uniform sky: four groups when `grouped`, else the same lights
/// in one. Nothing occludes a surface from a shooter (the plates are
/// coplanar, facing the floor), and `PatchAverage` gives every cell of a shot
/// the patch's mean radiosity, so each shot delivers the same per vertex
/// whatever the shot's jitter: the solver is then linear in the emission, to
/// f32 rounding, once converged.
fn plates(grouped: bool, extra_solver: &str) -> Scene {
    let g = |name: &str| {
        if grouped {
            format!(", group: \"{name}\"")
        } else {
            String::new()
        }
    };
    scene(&format!(
        r#"(
        materials: {{
            "floor": (reflectance: (0.5, 0.4, 0.3)),
            "left": (reflectance: (0.5, 0.5, 0.5), emission: (2, 2, 2)),
            "right": (reflectance: (0.3, 0.5, 0.7), emission: (1, 2, 3)),
        }},
        objects: [
            (name: "floor", shape: Quad([(0,0,0), (0,0,1), (1,0,1), (1,0,0)]), material: "floor"),
            (name: "left", shape: Quad([(0,1,0), (0.5,1,0), (0.5,1,1), (0,1,1)]), material: "left"{left}),
            (name: "right", shape: Quad([(0.5,1,0), (1,1,0), (1,1,1), (0.5,1,1)]), material: "right"{right}),
        ],
        lights: [Point(position: (0.3, 0.5, 0.6), intensity: (0.5, 0.4, 0.3){lamp})],
        sky: Uniform((0.2, 0.3, 0.4)),
        {sky}
        mesh: (element_size: 0.125, meshing: Uniform),
        solver: (source_radiosity: PatchAverage, residual: 1e-9, max_shots: 100000{extra_solver}),
    )"#,
        left = g("left"),
        right = g("right"),
        lamp = g("lamp"),
        sky = if grouped {
            "sky_group: \"daylight\","
        } else {
            ""
        },
    ))
}

fn solved(scene: &Scene) -> Solved {
    pipeline::solve(scene, |_| true).expect("solves")
}

fn mix(text: &str) -> Mix {
    Mix::parse(text, "--mix").unwrap()
}

/// f32's unit roundoff: one rounding of a value x errs by at most u·|x|.
const U: f32 = f32::EPSILON / 2.0;

/// The largest unshot radiosity over the vertices, ρ·|ΔE|, W·m⁻²: no vertex
/// can still receive more than it (a surface of radiosity ≤ B gives at most
/// B·F ≤ B), and all later bounces at most 1/(1 − ρ_max) of it.
fn unshot_bound(s: &Solved) -> f32 {
    let rho_max = s
        .mesh
        .patches
        .iter()
        .map(|p| p.reflectance.max_element())
        .fold(0.0, f32::max);
    let b = (0..s.mesh.vertices.len())
        .map(|v| {
            let p =
                &s.mesh.patches[s.mesh.pieces[s.mesh.vertices[v].piece as usize].patch as usize];
            (p.reflectance * s.solution.unshot[v].abs()).max_element()
        })
        .fold(0.0, f32::max);
    b / (1.0 - rho_max)
}

#[test]
fn the_groups_mixed_at_one_are_the_solve_with_every_light_on() {
    let (all, grouped) = (solved(&plates(false, "")), solved(&plates(true, "")));
    assert_eq!(
        grouped.mesh.light_groups.names,
        ["daylight", "lamp", "left", "right"]
    );
    assert_eq!(grouped.group_solutions.len(), 4);
    assert!(all.group_solutions.is_empty(), "one group: one solve");
    // One mesh for all: the same vertices.
    assert_eq!(all.mesh.vertices.len(), grouped.mesh.vertices.len());
    let mixed = grouped
        .mixed(&mix("daylight=1,lamp=1,left=1,right=1"), "--mix")
        .unwrap();
    // Tolerance, per vertex and channel: f32 rounding of sums of positive
    // terms, at most (terms − 1)·u of the sum each: every shot adds one
    // delivery to E (shots of both solves, plus the 4 terms of the mix), and
    // every delivery is itself a sum over at most shooter_cells × 4³
    // near-field sub-cells; plus what the unshot radiosity left at the stop
    // could still bring either side (`unshot_bound`).
    let terms = (all.solution.stats.shots + mixed.solution.stats.shots + 4 + 64 * 64) as f32;
    // (Every emitter has shot, so nothing but ΔE is left to bring.)
    for s in [&all, &mixed] {
        assert!(s.solution.emission_pending.iter().all(|p| !p));
    }
    let remainder = unshot_bound(&all) + unshot_bound(&mixed);
    let mut worst = 0.0f32;
    for v in 0..all.mesh.vertices.len() {
        let (a, m) = (
            all.solution.shown_irradiance(v),
            mixed.solution.shown_irradiance(v),
        );
        let tolerance = terms * U * a.abs().max(m.abs()) + Vec3::splat(remainder);
        let ratio = ((a - m).abs() / tolerance).max_element();
        worst = worst.max(ratio);
        assert!(
            ratio <= 1.0,
            "vertex {v}: all on {a}, mixed {m}, tolerance {tolerance}"
        );
    }
    assert!(worst > 0.0 || all.solution.irradiance == mixed.solution.irradiance);
    // The energy books add up as well: what the groups emitted is what all
    // the lights emitted, to the rounding of the f64 sums and the sky's
    // (keyed, identical) rays.
    for c in 0..3 {
        let (a, m) = (
            all.solution.stats.emitted_power[c],
            mixed.solution.stats.emitted_power[c],
        );
        assert!((a - m).abs() <= 1e-5 * a, "channel {c}: {a} vs {m}");
    }
    eprintln!(
        "{} vertices; worst |all − mix| / tolerance {worst:.3e}; shots all-on {}, groups {}",
        all.mesh.vertices.len(),
        all.solution.stats.shots,
        mixed.solution.stats.shots
    );
}

/// The final gather reads the lights themselves (the plates' factors, the
/// point light's ray, the sky where its rays escape) and the solution for
/// the rest: with the mix's weights on both, a gather of the mix is the
/// weighted sum of the gathers of each group alone, the same rays with the
/// same keys.
#[test]
fn a_mix_scales_the_final_gather_direct_light_included() {
    let grouped = plates(true, "");
    let settings = GatherSettings::with_indirect(64);
    let points = [
        (Vec3::new(0.25, 0.3, 0.5), Vec3::Y),
        (Vec3::new(0.7, 0.5, 0.2), Vec3::NEG_Y),
        (Vec3::new(0.5, 0.4, 0.9), Vec3::X),
    ];
    let gathered = |text: &str| -> Vec<Vec3> {
        let s = solved(&grouped).mixed(&mix(text), "--mix").unwrap();
        let g = FinalGather::new(&s.mesh, &s.caster, &s.solution, settings, 7);
        points
            .iter()
            .enumerate()
            .map(|(k, (x, n))| g.gather(*x, *n, u32::MAX, k as u64).irradiance)
            .collect()
    };
    let lamp = gathered("lamp=1");
    let daylight = gathered("daylight=1");
    let left = gathered("left=1");
    let right = gathered("right=1");
    let mixed = gathered("lamp=0.5,daylight=2,left=1,right=0.25");
    let mut checked = 0;
    for k in 0..points.len() {
        let expected = 0.5 * lamp[k] + 2.0 * daylight[k] + left[k] + 0.25 * right[k];
        // Tolerance: the gather sums 64 indirect rays, the lights' direct
        // terms and their parts (< 100 terms each side), each sum's rounding
        // at most (terms − 1)·u of its value; powers of two scale exactly.
        let tolerance = 100.0 * U * expected.abs().max(mixed[k].abs()) + Vec3::splat(1e-12);
        assert!(
            ((mixed[k] - expected).abs() - tolerance).max_element() <= 0.0,
            "point {k}: mix {} vs Σ w·group {expected}",
            mixed[k]
        );
        // Each group lights the point: the check would see a group left out.
        for part in [lamp[k], daylight[k], left[k], right[k]] {
            assert!(part.min_element() > 0.0, "point {k}: {part}");
        }
        checked += 1;
    }
    assert_eq!(checked, 3);
}

/// Weights scale linearly: the mix at (0.5, 2) is half one group and twice
/// the other, vertex by vertex, and the view shows each emitter at its
/// weight (its own radiance Le dimmed with its light).
#[test]
fn weights_scale_the_solution_and_the_emitters_radiance() {
    let grouped = plates(true, "");
    let lamp = solved(&grouped).mixed(&mix("lamp=1"), "--mix").unwrap();
    let left = solved(&grouped).mixed(&mix("left=1"), "--mix").unwrap();
    let both = solved(&grouped)
        .mixed(&mix("lamp=0.5,left=2"), "--mix")
        .unwrap();
    let n = both.mesh.vertices.len();
    for v in 0..n {
        // 0.5 and 2 are powers of two: each product is exact and the sum
        // of the two rounds once, as `mixed` computes it (no other group
        // adds to it but zeros).
        let expected =
            0.5 * lamp.solution.shown_irradiance(v) + 2.0 * left.solution.shown_irradiance(v);
        let got = both.solution.shown_irradiance(v);
        assert!(
            ((got - expected).abs() - U * expected.abs() * 4.0).max_element() <= 0.0,
            "vertex {v}: {got} vs {expected}"
        );
    }
    let left_patch = both
        .mesh
        .patches
        .iter()
        .position(|p| {
            both.mesh.light_groups.names[both.mesh.light_groups.face(p.object, p.material) as usize]
                == "left"
        })
        .unwrap();
    assert_eq!(both.mesh.patches[left_patch].emission, Vec3::splat(4.0));
    assert_eq!(lamp.mesh.patches[left_patch].emission, Vec3::ZERO);
    assert_eq!(
        both.mesh.point_lights[0].intensity,
        Vec3::new(0.25, 0.2, 0.15)
    );
    assert_eq!(
        left.mesh.point_lights.len(),
        0,
        "a light at weight 0 is left out"
    );
    assert!(left.mesh.sky.is_none());
    assert!(n > 100);
}

/// Adaptive meshing refines on the solve with every light on, then solves
/// each group on that mesh: the mesh is the one the ungrouped scene refines
/// to, vertex for vertex.
#[test]
fn adaptive_meshing_gives_the_groups_the_mesh_of_every_light_on() {
    let (all, grouped) = (solved(&blocked(false)), solved(&blocked(true)));
    let refined = all.refinement.as_ref().expect("adaptive");
    assert!(refined.elements > refined.initial_elements, "it refined");
    assert_eq!(grouped.mesh.vertices.len(), all.mesh.vertices.len());
    for (a, b) in all.mesh.vertices.iter().zip(&grouped.mesh.vertices) {
        assert_eq!(a.position, b.position);
    }
    assert_eq!(grouped.group_solutions.len(), 4);
}

/// The plates with a block on the floor (shadows for refinement to
/// follow), meshed adaptively with the default solver settings.
fn blocked(grouped: bool) -> Scene {
    let g = |name: &str| {
        if grouped {
            format!(", group: \"{name}\"")
        } else {
            String::new()
        }
    };
    scene(&format!(
        r#"(
        materials: {{
            "floor": (reflectance: (0.5, 0.4, 0.3)),
            "left": (reflectance: (0.5, 0.5, 0.5), emission: (2, 2, 2)),
            "right": (reflectance: (0.3, 0.5, 0.7), emission: (1, 2, 3)),
        }},
        objects: [
            (name: "floor", shape: Quad([(0,0,0), (0,0,1), (1,0,1), (1,0,0)]), material: "floor"),
            (name: "block", shape: Box(min: (0.4, 0, 0.4), max: (0.6, 0.2, 0.6)), material: "floor"),
            (name: "left", shape: Quad([(0,1,0), (0.5,1,0), (0.5,1,1), (0,1,1)]), material: "left"{left}),
            (name: "right", shape: Quad([(0.5,1,0), (1,1,0), (1,1,1), (0.5,1,1)]), material: "right"{right}),
        ],
        lights: [Point(position: (0.3, 0.5, 0.6), intensity: (0.5, 0.4, 0.3){lamp})],
        sky: Uniform((0.2, 0.3, 0.4)),
        {sky}
        mesh: (element_size: 0.25, meshing: Adaptive),
        solver: (residual: 1e-3),
    )"#,
        left = g("left"),
        right = g("right"),
        lamp = g("lamp"),
        sky = if grouped {
            "sky_group: \"daylight\","
        } else {
            ""
        },
    ))
}
