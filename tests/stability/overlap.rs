//! 7. Coplanar overlapping faces and back-to-back faces
//!    (scenes/stability/overlap.ron): deterministic, finite, and the emitted
//!    power counts each distinct emitting face once.

use crate::common::{solve, stability_path};
use crate::support::{irradiance, prepare};
use diffusor::scene::Scene;
use diffusor::solve::ProgressiveSolver;
use glam::Vec3;
use std::f64::consts::PI;

#[test]
fn duplicates_dropped_partial_overlaps_and_back_to_back_faces_counted_as_surfaces() {
    let scene = Scene::load(&stability_path("overlap.ron")).unwrap();
    let (mesh, _caster, solution) = solve(&scene);
    assert!(mesh.warnings.iter().any(|w| w.contains("object 'panel copy' face 1: coincides with object 'panel' face 1")));
    assert_eq!(mesh.skipped_faces, 1);
    // Kept: room 6 + panel + overlapping panel + rug + two hanging faces.
    assert_eq!(mesh.patches.len(), 11);
    // Emitted: the panel once, the overlapping panel (its overlap counted again:
    // coplanar overlapping emitters are two surfaces), and both sides of the
    // hanging panel. Le = 10 per face.
    let expected = PI * 10.0 * (0.25 + 0.25 + 2.0 * 0.16);
    let emitted = solution.stats.emitted_power[0];
    println!(
        "emitted {emitted:.4} W vs {expected:.4} W (duplicate dropped, overlap counted twice)"
    );
    assert!((emitted - expected).abs() < 1e-4 * expected);
    assert!(solution.irradiance.iter().all(|e| e.is_finite()));
    // The rug and the floor under it receive the same irradiance: coplanar
    // surfaces do not shadow each other (the receiver is lifted off its own
    // plane, and a shadow ray cannot be blocked by a plane it starts above).
    let mut worst = 0.0f32;
    for (x, z) in [(0.4, 1.2), (0.6, 1.4), (0.9, 1.6)] {
        let p = Vec3::new(x, 0.0, z);
        let rug_piece = mesh
            .pieces
            .iter()
            .position(|pc| {
                scene.materials[mesh.patches[pc.patch as usize].material as usize].name == "rug"
            })
            .unwrap();
        let rug = diffusor::meter::irradiance_at(&mesh, &solution, rug_piece as u32, p);
        let floor = irradiance(&mesh, &solution, p, Vec3::Y);
        let d = ((rug.x - floor.x) / floor.x).abs();
        worst = worst.max(d);
        // Not derived: the rug and the floor have their own element grids,
        // so each is its own linear interpolant of the same field and they
        // differ by up to the sum of two interpolation errors, which is not
        // bounded here; 2 % is a margin over the measured 0.44 %
        // (docs/stability.md, "Bounds"). What cannot happen within it is
        // shadowing: the rug would put the floor under it at 0.
        assert!(d < 0.02, "rug {rug} vs floor {floor} at {p}");
    }
    println!(
        "rug vs floor under it: worst difference {:.3} %",
        100.0 * worst
    );
}

#[test]
fn results_are_bitwise_deterministic_across_runs_and_thread_counts() {
    let scene = Scene::load(&stability_path("overlap.ron")).unwrap();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let (mesh, caster) = prepare(&scene);
                ProgressiveSolver::new(&mesh, &caster, &scene.solver)
                    .unwrap()
                    .run(|_| true)
                    .irradiance
            })
    };
    let a = run(2);
    let b = run(2);
    let c = run(1);
    assert!(
        a.iter()
            .zip(&b)
            .all(|(x, y)| x.to_array().map(f32::to_bits) == y.to_array().map(f32::to_bits))
    );
    assert!(
        a.iter()
            .zip(&c)
            .all(|(x, y)| x.to_array().map(f32::to_bits) == y.to_array().map(f32::to_bits))
    );
    println!(
        "overlap scene: {} vertices identical over 2 runs and 1 vs 2 threads",
        a.len()
    );
}
