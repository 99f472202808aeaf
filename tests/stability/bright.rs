//! 4. High reflectance: the furnace at ρ = 0.95 and 0.99. Progressive
//!    refinement (Southwell relaxation) needs about ln(residual)/ln(1 − (1 − ρ)/6)
//!    shots in a six-patch box (an upper bound: `southwell_shots`): the tests
//!    bound the shot counts by it, and check the converged furnace value and
//!    the shot limit.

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
    /// Lost power / emitted (red channel).
    lost: f64,
    /// Patches in the box (each a face: the Southwell bound's n).
    patches: usize,
}

/// Most shots Southwell relaxation can need in a closed box of `n` flat
/// patches that all start unshot: the shooter holds the most unshot power P ≥
/// U/n; a flat patch sees none of itself, so what it sends lands on the
/// others, where a fraction ρ of what they receive becomes unshot again. A
/// shot that delivers exactly what it sends leaves U ← U − (1 − ρ)·P ≤
/// U·(1 − (1 − ρ)/n). The estimator's quadrature makes a shot deliver a
/// little more or less than it sends (`lost`, O(h²): docs/accuracy.md); what
/// is delivered beyond what was sent, summed over the shots, is δ of the
/// emitted power, and adds at most ρ·δ to the unshot fraction. Starting from 1,
/// the fraction is then below `residual` after at most
/// ⌈ln(residual − ρδ)/ln(1 − (1 − ρ)/n)⌉ shots. δ is taken as the run's net
/// over-delivery, −lost/emitted when lost < 0: exact if every shot errs the
/// same way, which the box's six identical faces suggest but which is not
/// checked shot by shot.
fn southwell_shots(rho: f64, n: usize, residual: f64, over_delivered: f64) -> usize {
    let floor = residual - rho * over_delivered.max(0.0);
    assert!(floor > 0.0, "over-delivery {over_delivered} ≥ the residual");
    (floor.ln() / (1.0 - (1.0 - rho) / n as f64).ln()).ceil() as usize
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
        lost: s.lost_power[0] / s.emitted_power[0],
        patches: mesh.patches.len(),
    }
}

#[test]
fn furnace_converges_at_rho_095_and_099() {
    let residual = 1e-3; // bright-box.ron's
    for rho in [0.95, 0.99] {
        let o = run(rho, "");
        let bound = southwell_shots(rho, o.patches, residual, -o.lost);
        println!(
            "ρ = {rho}: {} shots ({:?}; Southwell bound {bound} for {} patches), unshot {:.2e}, lost {:+.2e}, worst vertex B error with ambient {:.3} %, mean E without ambient {:+.3} %",
            o.shots,
            o.stop,
            o.patches,
            o.unshot,
            o.lost,
            100.0 * o.worst_with_ambient,
            100.0 * o.mean_without_ambient
        );
        assert_eq!(o.stop, StopReason::Converged);
        assert!(o.unshot < residual);
        assert_eq!(o.patches, 6, "the box's six faces");
        assert!(o.shots <= bound, "{} shots, bound {bound}", o.shots);
        // The CIE criterion (0.5 %) on a field that is uniform: what is left is
        // the estimator's power closure.
        assert!(o.worst_with_ambient < 0.005, "{}", o.worst_with_ambient);
        // Without the ambient term the mean is short by what is still unshot
        // and what was lost: absorbed = (1 − ρ)·Σ w·E = emitted − unshot − lost,
        // so the relative error is −(unshot + lost)/emitted exactly
        // (bookkeeping; f32 vertex values summed in f64: 1e-5). The physics in
        // it is the loss, held to the closed-box bound |lost| < 1e-3 of the
        // emitted power that docs/testing.md states for closed boxes (a
        // project bound, not derived here; measured −4.3e-4 and −8.0e-4).
        assert!(
            (o.mean_without_ambient + o.unshot + o.lost).abs() < 1e-5,
            "{} vs −({} + {})",
            o.mean_without_ambient,
            o.unshot,
            o.lost
        );
        assert!(o.lost.abs() < 1e-3, "lost {}", o.lost);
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
/// At the default 32 source cells the room's overshooting solve once stalled
/// at 14 % unshot: a patch whose correction equalled its overshoot was
/// overshot again, sent nothing and was picked again, for ever. Once that
/// was mended, the corrections' negative cells, clamped like the
/// projection's ringing, were sent as nothing and left the faces 2.2 % off
/// (`Shot::with_sign_rule`).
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
        // Not derived (docs/stability.md, "Bounds"): measured 0.11 % plain (it
        // shares its first 273 shots with the reference) and 1.1 %
        // overshooting at 64 cells (0.47 % at the default 32 since the
        // corrections are sent signed); 2 % was set between that and the 2.6 % a solve with
        // another seed differs by, which is one sample of the jitter noise,
        // not a σ. A derived bound would be k·σ of that noise over several
        // seeds; until then this only catches overshooting going badly wrong.
        assert!(worst < 0.02, "{worst}");
        room_shots[k] = st.shots;
    }
    // Overshooting cuts the shot count by a third or more at ρ = 0.9. Not
    // derived: it is the gain claimed in docs/stability.md, and the furnace's
    // measured gain (200 → 133 shots, 33.5 %) is just above it; the Southwell
    // bound above says how many shots plain shooting may need, nothing about
    // what overshooting saves. A failure here means the gain fell below the
    // claim, not that a result is wrong.
    assert!(3 * furnace_shots[1] < 2 * furnace_shots[0]);
    assert!(3 * room_shots[1] < 2 * room_shots[0]);
}
