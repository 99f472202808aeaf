//! 8. Scale: every tolerance is relative to the scene's bounding-box diagonal
//!    (mesh clean-up 1e-6·d, receiver lift 1e-6·d, shadow rays stop 1e-5 short
//!    of their length and ignore their end patches), so a scene and its copy
//!    scaled by 1e-3 or 1e2 give the same irradiance (E is scale-invariant for a
//!    fixed Le), and millimetre detail in a 100 m hall behaves as centimetre
//!    detail in a 1 m room.

use crate::common::{scene_text, solve};
use crate::support::{irradiance, scene};
use glam::Vec3;

/// box-on-floor.ron with every length multiplied by `s`.
fn scaled_room(s: f32) -> diffusor::scene::Scene {
    let text = scene_text("box-on-floor.ron")
        .replace(
            "material: \"grey\")",
            &format!("material: \"grey\", transform: (scale: {s}))"),
        )
        .replace(
            "material: \"panel\",",
            &format!("material: \"panel\", transform: (scale: {s}),"),
        )
        .replace(
            "element_size: 0.125",
            &format!("element_size: {}", 0.13 * s),
        );
    scene(&text)
}

#[test]
fn a_scene_scaled_by_1e_3_or_1e2_gives_the_same_irradiance() {
    let (m1, _c, s1) = solve(&scaled_room(1.0));
    let mean = s1.irradiance.iter().map(|e| e.x).sum::<f32>() / s1.irradiance.len() as f32;
    for s in [1e-3f32, 1e2] {
        let (m, _c, sol) = solve(&scaled_room(s));
        assert_eq!(m.vertices.len(), m1.vertices.len());
        assert_eq!(sol.stats.shots, s1.stats.shots);
        let worst = s1
            .irradiance
            .iter()
            .zip(&sol.irradiance)
            .map(|(a, b)| (a.x - b.x).abs())
            .fold(0.0f32, f32::max)
            / mean;
        println!(
            "scale {s}: {} shots, worst vertex irradiance difference {:.2e} of the mean",
            sol.stats.shots, worst
        );
        // Not derived: scaling by 1e-3 or 1e2 (not powers of two) rounds every
        // coordinate anew, which moves jittered samples by an ulp and can
        // flip a sample's visibility at an edge, so no f32 bound follows;
        // 1e-3 is 20× the measured 5e-5, far below the 1.34 × the mean the
        // BVH's absolute epsilon gave (docs/stability.md, "Bounds").
        assert!(worst < 1e-3, "scale {s}: {worst}");
    }
}

/// Mean irradiance over the die's faces facing `n`.
fn die_face(mesh: &diffusor::mesh::Mesh, sol: &diffusor::solve::Solution, n: Vec3) -> f32 {
    let die = 2;
    let mut sum = 0.0;
    let mut w = 0.0;
    for (v, vertex) in mesh.vertices.iter().enumerate() {
        let piece = &mesh.pieces[vertex.piece as usize];
        if mesh.patches[piece.patch as usize].object == die && piece.normal.dot(n) > 0.99 {
            sum += sol.irradiance[v].x * vertex.area_weight;
            w += vertex.area_weight;
        }
    }
    sum / w
}

#[test]
fn millimetre_die_in_a_100_m_hall() {
    let mut ratios = Vec::new();
    for s in [1.0f32, 1e-3] {
        let text = scene_text("hall.ron")
            .replace("scale: 1.0", &format!("scale: {s}"))
            .replace("element_size: 5.3", &format!("element_size: {}", 5.3 * s));
        let scene = scene(&text);
        let (mesh, _c, sol) = solve(&scene);
        assert!(sol.irradiance.iter().all(|e| e.is_finite()));
        let floor = irradiance(&mesh, &sol, Vec3::new(40.001, 0.0, 40.001) * s, Vec3::Y).x;
        let top = die_face(&mesh, &sol, Vec3::Y);
        let side = die_face(&mesh, &sol, Vec3::Z);
        let bottom = die_face(&mesh, &sol, Vec3::NEG_Y);
        println!(
            "hall × {s}: die top / floor {:.5}, side / floor {:.5}, bottom {bottom:.2e} W/m² (floor {floor:.4})",
            top / floor,
            side / floor
        );
        assert_eq!(bottom, 0.0, "the die's bottom faces the floor");
        // The floor value is interpolated between vertices 5.3 m apart, which
        // reads the curved field 1.5 % low there; the die's own vertices are
        // exact. The 3 % is a margin over that measured 1.5 %, not derived
        // (docs/stability.md, "Bounds"); the scale check is the next one.
        assert!(
            (top / floor - 1.0).abs() < 0.03,
            "the die's top sees what the floor sees"
        );
        assert!(side > 0.0 && side.is_finite());
        ratios.push((top / floor, side / floor));
    }
    assert!((ratios[0].0 - ratios[1].0).abs() < 1e-3);
    assert!((ratios[0].1 - ratios[1].1).abs() < 1e-3);
}
