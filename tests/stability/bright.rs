//! 4. High reflectance: the furnace at ρ = 0.95 and 0.99. Progressive
//!    refinement (Southwell relaxation) needs about ln(residual)/ln(1 − (1 − ρ)/6)
//!    shots in a six-patch box: the tests pin the shot counts, the converged
//!    furnace value, and the shot limit.

use crate::common::{scene_text, solve};
use crate::support::{patch_mean, scene};
use diffusor::solve::StopReason;
use glam::Vec3;
use std::f64::consts::PI;

fn bright_box(rho: f64, extra_solver: &str) -> diffusor::scene::Scene {
    let text = scene_text("bright-box.ron")
        .replace("0.95, 0.95, 0.95", &format!("{rho}, {rho}, {rho}"))
        .replace(
            "max_shots: 10000)",
            &format!("max_shots: 10000{extra_solver})"),
        );
    scene(&text)
}

struct Outcome {
    shots: usize,
    stop: StopReason,
    unshot: f64,
    /// Worst relative error of B = πLe + ρ(E + ambient) over vertices.
    worst_with_ambient: f64,
    /// Relative error of the area-mean E without ambient.
    mean_without_ambient: f64,
}

fn run(rho: f64, extra_solver: &str) -> Outcome {
    let scene = bright_box(rho, extra_solver);
    let (mesh, _caster, solution) = solve(&scene);
    let expected = PI / (1.0 - rho);
    let mut worst = 0.0f64;
    for v in 0..mesh.vertices.len() {
        let b = std::f64::consts::PI * solution.radiance(&mesh, v).x as f64;
        assert!(b.is_finite());
        worst = worst.max(((b - expected) / expected).abs());
    }
    let all: Vec<u32> = (0..mesh.patches.len() as u32).collect();
    let mean: Vec3 = patch_mean(&mesh, &solution.irradiance, &all);
    let s = &solution.stats;
    // The energy identity holds whatever the stop.
    for c in 0..3 {
        let sum = s.absorbed_power[c] + s.unshot_power[c] + s.lost_power[c];
        assert!((sum - s.emitted_power[c]).abs() < 1e-6 * s.emitted_power[c]);
    }
    Outcome {
        shots: s.shots,
        stop: s.stop_reason,
        unshot: s.unshot_fraction,
        worst_with_ambient: worst,
        mean_without_ambient: (mean.x as f64 - expected) / expected,
    }
}

#[test]
fn furnace_converges_at_rho_095_and_099() {
    for (rho, max_expected_shots) in [(0.95, 1200), (0.99, 6000)] {
        let o = run(rho, "");
        println!(
            "ρ = {rho}: {} shots ({:?}), unshot {:.2e}, worst vertex B error with ambient {:.3} %, mean E without ambient {:+.3} %",
            o.shots,
            o.stop,
            o.unshot,
            100.0 * o.worst_with_ambient,
            100.0 * o.mean_without_ambient
        );
        assert_eq!(o.stop, StopReason::Converged);
        assert!(o.unshot < 1e-3);
        assert!(o.shots <= max_expected_shots, "{} shots", o.shots);
        assert!(o.worst_with_ambient < 0.005, "{}", o.worst_with_ambient);
        // Without the ambient term the solution is short by the unshot fraction
        // (it is what would still be reflected), plus quadrature.
        assert!(o.mean_without_ambient < 0.0 && o.mean_without_ambient > -(1e-3 + 2e-3));
    }
}

#[test]
fn shot_limit_is_never_exceeded() {
    let scene = bright_box(0.99, "").clone();
    let mut solver = scene.solver.clone();
    solver.max_shots = 300;
    let (mesh, caster) = crate::support::prepare(&scene);
    let mut observed = 0;
    let solution = diffusor::solve::ProgressiveSolver::new(&mesh, &caster, &solver)
        .unwrap()
        .run(|p| {
            observed = p.shots;
            true
        });
    let s = &solution.stats;
    println!(
        "ρ = 0.99, max_shots 300: {} shots, {:?}, unshot {:.3}",
        s.shots, s.stop_reason, s.unshot_fraction
    );
    assert_eq!(s.shots, 300);
    assert_eq!(observed, 300);
    assert_eq!(s.stop_reason, StopReason::ShotLimit);
    assert!(s.unshot_fraction > 1e-3);
}

/// Overshooting at ρ = 0.9 (`solver.overshoot`): shot counts with and without,
/// on the furnace and on a room with a box (ρ = 0.9 everywhere, one ceiling
/// panel), and the room faces' means against a tight plain solve. (Against a
/// reference with another seed even the plain solve differs by 2.6 % on a room
/// face here: at ρ = 0.9 the jitter noise of h = 0.25 elements is amplified by
/// 1/(1 − ρ). Same seed, so the comparison isolates what overshooting changes.)
#[test]
fn overshooting_at_rho_09() {
    let mut furnace_shots = [0; 2];
    for (k, overshoot) in [false, true].into_iter().enumerate() {
        let o = run(0.9, &format!(", overshoot: {overshoot}"));
        println!(
            "furnace ρ = 0.9, overshoot {overshoot}: {} shots ({:?}), worst vertex B error {:.3} %",
            o.shots,
            o.stop,
            100.0 * o.worst_with_ambient
        );
        assert_eq!(o.stop, StopReason::Converged);
        assert!(o.worst_with_ambient < 0.005);
        furnace_shots[k] = o.shots;
    }
    let room = |solver: &str| {
        scene(
            &scene_text("box-on-floor.ron")
                .replace("0.5, 0.5, 0.5", "0.9, 0.9, 0.9")
                .replace("element_size: 0.125", "element_size: 0.25")
                .replace("solver: (residual: 0.001, ambient: false)", solver),
        )
    };
    let (_m, _c, reference) = solve(&room("solver: (residual: 1e-5, ambient: false)"));
    let mut room_shots = [0; 2];
    for (k, overshoot) in [false, true].into_iter().enumerate() {
        let (mesh, _c, s) = solve(&room(&format!(
            "solver: (residual: 0.001, ambient: false, overshoot: {overshoot})"
        )));
        let st = &s.stats;
        assert_eq!(st.stop_reason, StopReason::Converged);
        for c in 0..3 {
            let sum = st.absorbed_power[c] + st.unshot_power[c] + st.lost_power[c];
            assert!((sum - st.emitted_power[c]).abs() < 1e-6 * st.emitted_power[c]);
        }
        let mut worst = 0.0f32;
        // The room's six faces (the box's small faces carry the seed's
        // penumbra noise, a few % between seeds with or without overshooting).
        for p in 0..6u32 {
            let b = patch_mean(&mesh, &reference.irradiance, &[p]).x;
            if b > 0.0 {
                worst = worst.max((patch_mean(&mesh, &s.irradiance, &[p]).x - b).abs() / b);
            }
        }
        println!(
            "room ρ = 0.9, overshoot {overshoot}: {} shots (reference {}), worst room-face mean difference {:.3} %",
            st.shots,
            reference.stats.shots,
            100.0 * worst
        );
        // Measured: 0.11 % plain (it shares its first 273 shots with the
        // reference), 1.1 % overshooting: below the 2.6 % seed-to-seed noise.
        assert!(worst < 0.02, "{worst}");
        room_shots[k] = st.shots;
    }
    // Overshooting cuts the shot count by a third or more at ρ = 0.9.
    assert!(3 * furnace_shots[1] < 2 * furnace_shots[0]);
    assert!(3 * room_shots[1] < 2 * room_shots[0]);
}
