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
