//! The CIE 171 TC 5.8 room as a user brings it: a bare OBJ/MTL, no scene
//! file, every setting at its default: the defaults of a view or gathered
//! points (a uniform mesh at the size the model implies, 32 cells, weak
//! shots with fewer) and, where the closure test says so, those of an
//! export (adaptive meshing, every shot with all of 64 cells).
//!
//! Issue 14 asked that the room's mean irradiance at ρ = 0.8 read within
//! 0.5 % of Φ/(S(1 − ρ)) at the defaults: a per-bounce power-closure error δ
//! of the estimator shows in the mean as δ/(1 − ρ) = 5δ here, so the bound
//! holds the default pipeline's closure to 0.1 % per bounce. The mean is read
//! two ways: as the solution integrates (Σ w·E over the vertices, ambient
//! included) and as a user's probes see it (the mean of E at points
//! stratified over every face, interpolated), which shares no weights with
//! the books.

use diffusor::pipeline;
use diffusor::scene::{Output, Overrides, Scene};
use glam::Vec3;
use std::f64::consts::PI;
use std::fmt::Write as _;

/// The room's faces (4 × 4 × 4 m, a 0.5 × 0.5 m lamp set into the
/// ceiling), each wound to face the room's centre.
fn room_obj(rho: f64) -> (String, String) {
    let le = 10_000.0 / (PI * 0.25);
    let ceiling = |x0: f64, x1: f64, z0: f64, z1: f64| {
        [[x0, 4.0, z0], [x1, 4.0, z0], [x1, 4.0, z1], [x0, 4.0, z1]]
    };
    let faces: Vec<(&str, [[f64; 3]; 4])> = vec![
        (
            "floor",
            [
                [0.0, 0.0, 0.0],
                [0.0, 0.0, 4.0],
                [4.0, 0.0, 4.0],
                [4.0, 0.0, 0.0],
            ],
        ),
        (
            "x0",
            [
                [0.0, 0.0, 0.0],
                [0.0, 4.0, 0.0],
                [0.0, 4.0, 4.0],
                [0.0, 0.0, 4.0],
            ],
        ),
        (
            "x4",
            [
                [4.0, 0.0, 0.0],
                [4.0, 0.0, 4.0],
                [4.0, 4.0, 4.0],
                [4.0, 4.0, 0.0],
            ],
        ),
        (
            "z0",
            [
                [0.0, 0.0, 0.0],
                [4.0, 0.0, 0.0],
                [4.0, 4.0, 0.0],
                [0.0, 4.0, 0.0],
            ],
        ),
        (
            "z4",
            [
                [0.0, 0.0, 4.0],
                [0.0, 4.0, 4.0],
                [4.0, 4.0, 4.0],
                [4.0, 0.0, 4.0],
            ],
        ),
        ("c1", ceiling(0.0, 4.0, 0.0, 1.75)),
        ("c2", ceiling(0.0, 4.0, 2.25, 4.0)),
        ("c3", ceiling(0.0, 1.75, 1.75, 2.25)),
        ("c4", ceiling(2.25, 4.0, 1.75, 2.25)),
        ("lamp", ceiling(1.75, 2.25, 1.75, 2.25)),
    ];
    let mut obj = String::from("mtllib room.mtl\n");
    let mut n = 0;
    for (name, mut q) in faces {
        let [a, b, c] = [q[0], q[1], q[2]].map(glam::DVec3::from_array);
        let normal = (b - a).cross(c - a);
        if normal.dot(glam::DVec3::splat(2.0) - a) < 0.0 {
            q.reverse();
        }
        let m = if name == "lamp" { "lamp" } else { "wall" };
        writeln!(obj, "o {name}\nusemtl {m}").unwrap();
        for p in q {
            writeln!(obj, "v {} {} {}", p[0], p[1], p[2]).unwrap();
        }
        writeln!(obj, "f {} {} {} {}", n + 1, n + 2, n + 3, n + 4).unwrap();
        n += 4;
    }
    let mtl = format!(
        "newmtl wall\nKd {rho} {rho} {rho}\nnewmtl lamp\nKd {rho} {rho} {rho}\nKe {le} {le} {le}\n"
    );
    (obj, mtl)
}

#[test]
fn the_cie_room_as_a_bare_obj_closes_its_power_at_the_defaults() {
    let rho = 0.8;
    let dir = std::env::temp_dir().join(format!("diffusor-bare-room-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (obj, mtl) = room_obj(rho);
    std::fs::write(dir.join("room.obj"), obj).unwrap();
    std::fs::write(dir.join("room.mtl"), mtl).unwrap();
    let scenes = [Output::View, Output::Vertices].map(|output| {
        let overrides = Overrides {
            output,
            ..Overrides::default()
        };
        (
            output,
            Scene::load_with(&dir.join("room.obj"), &overrides).unwrap(),
        )
    });
    std::fs::remove_dir_all(&dir).ok();
    for (output, scene) in scenes {
        closes_at_the_defaults(rho, output, &scene);
    }
}

fn closes_at_the_defaults(rho: f64, output: Output, scene: &Scene) {
    let solved = pipeline::solve(scene, |_| true).unwrap();
    assert_eq!(
        solved.refinement.is_some(),
        output == Output::Vertices,
        "{output:?}: adaptive exactly for an export"
    );
    let closed = 10_000.0 / (96.0 * (1.0 - rho));

    // As the solution integrates.
    let (mut sum, mut weight) = (0.0f64, 0.0f64);
    for (v, vertex) in solved.mesh.vertices.iter().enumerate() {
        let w = vertex.area_weight as f64;
        sum += w * solved.solution.shown_irradiance(v).x as f64;
        weight += w;
    }
    assert!((weight - 96.0).abs() < 1e-3, "area {weight}");
    let integrated = sum / weight / closed - 1.0;

    // As probes see it: 20 × 20 stratified points on each of the six faces
    // (the lamp's face included), E read where the mesh shows it.
    let faces = [
        (1usize, 0.0f32, Vec3::Y),
        (1, 4.0, Vec3::NEG_Y),
        (0, 0.0, Vec3::X),
        (0, 4.0, Vec3::NEG_X),
        (2, 0.0, Vec3::Z),
        (2, 4.0, Vec3::NEG_Z),
    ];
    let (mut probed, mut count) = (0.0f64, 0);
    for (axis, at, n) in faces {
        for i in 0..20 {
            for j in 0..20 {
                let (a, b) = ((i as f32 + 0.5) * 0.2, (j as f32 + 0.5) * 0.2);
                let p = match axis {
                    0 => Vec3::new(at, a, b),
                    1 => Vec3::new(a, at, b),
                    _ => Vec3::new(a, b, at),
                };
                let e = crate::support::irradiance(&solved.mesh, &solved.solution, p, n);
                probed += e.x as f64;
                count += 1;
            }
        }
    }
    assert_eq!(count, 2400);
    let probed = probed / count as f64 / closed - 1.0;
    println!(
        "bare OBJ room, ρ = {rho}, {output:?}: {} elements, {} shots; mean E {:+.3} % integrated, {:+.3} % at 2400 points",
        solved.mesh.elements.len(),
        solved.solution.stats.shots,
        100.0 * integrated,
        100.0 * probed
    );
    assert!(
        integrated.abs() < 0.005,
        "{output:?}: integrated mean {integrated}"
    );
    assert!(probed.abs() < 0.005, "{output:?}: probed mean {probed}");
}

/// The same room at the defaults at three solver seeds. A shot's cells
/// carry the mean and linear part of the projected radiosity over them
/// (`source_radiosity: Projected`, `Shot::linear_cells`), so what a shot
/// sends is what the books took and the closure is the same at every seed;
/// the bound is the 0.5 % (0.1 % per bounce at ρ = 0.8), and the
/// seeds must agree within 0.05 % of the mean, where the sampled value's
/// spread (`Interpolated`, the default before) was 1.4 %.
#[test]
fn the_bare_obj_room_closes_its_power_at_every_seed_at_the_defaults() {
    let rho = 0.8;
    let dir = std::env::temp_dir().join(format!("diffusor-bare-room-seeds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (obj, mtl) = room_obj(rho);
    std::fs::write(dir.join("room.obj"), obj).unwrap();
    std::fs::write(dir.join("room.mtl"), mtl).unwrap();
    let base = Scene::load(&dir.join("room.obj")).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let closed = 10_000.0 / (96.0 * (1.0 - rho));
    let mut means = Vec::new();
    for seed in 0..3 {
        let mut scene = base.clone();
        scene.solver.seed = seed;
        let solved = pipeline::solve(&scene, |_| true).unwrap();
        let (mut sum, mut weight) = (0.0f64, 0.0f64);
        for (v, vertex) in solved.mesh.vertices.iter().enumerate() {
            let w = vertex.area_weight as f64;
            sum += w * solved.solution.shown_irradiance(v).x as f64;
            weight += w;
        }
        let mean = sum / weight / closed - 1.0;
        println!(
            "seed {seed}: mean E {:+.3} %, lost {:.1} W",
            100.0 * mean,
            solved.solution.stats.lost_power[0]
        );
        assert!(mean.abs() < 0.005, "seed {seed}: mean {mean}");
        means.push(mean);
    }
    let spread = means.iter().cloned().fold(f64::MIN, f64::max)
        - means.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread < 5e-4, "the seeds disagree by {spread}: {means:?}");
}

/// One wall lit from above shoots once into a black room (the CIE room's
/// lamp, the wall x = 0 white, every other face black, so all the wall
/// sends is absorbed where it lands): with `Projected` what the receivers
/// take is what the wall sent, within 0.1 % — the budget per bounce that
/// the 0.5 % at ρ = 0.8 leaves, 0.5 %·(1 − ρ). The wall's light
/// rises from 0 at the ceiling, and so does the ceiling's kernel, so the
/// cells' linear part carries the ceiling's share: cells read as uniform
/// (means only, or the linear part skipped for receivers lifted just off
/// the ceiling's plane) lost 0.5 % and 0.34 %.
#[test]
fn a_wall_lit_from_above_delivers_what_it_sends() {
    let le = 10_000.0 / (PI * 0.25);
    let (obj, _) = room_obj(0.0);
    // The same faces, the wall x = 0 white.
    let obj = obj.replace("o x0\nusemtl wall", "o x0\nusemtl white");
    let mtl = format!(
        "newmtl wall\nKd 0 0 0\nnewmtl white\nKd 0.9 0.9 0.9\nnewmtl lamp\nKd 0 0 0\nKe {le} {le} {le}\n"
    );
    let dir = std::env::temp_dir().join(format!("diffusor-lit-wall-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("room.obj"), obj).unwrap();
    std::fs::write(dir.join("room.mtl"), mtl).unwrap();
    let mut scene = Scene::load(&dir.join("room.obj")).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    scene.solver.source_radiosity = diffusor::scene::SourceRadiosity::Projected;
    scene.meshing.mode = diffusor::scene::MeshingMode::Uniform;
    scene.element_size = 0.125;
    let run = |shots: usize| {
        let mut s = scene.clone();
        s.solver.max_shots = shots;
        pipeline::solve(&s, |_| true).unwrap().solution.stats
    };
    let (lamp, both) = (run(1), run(2));
    let received = both.absorbed_power[0] - lamp.absorbed_power[0];
    let lost = both.lost_power[0] - lamp.lost_power[0];
    let sent = received + lost;
    println!(
        "the wall sent {sent:.2} W, the room took {received:.2} W: lost {:+.3} %",
        100.0 * lost / sent
    );
    assert!(sent > 1000.0, "the wall shot {sent} W");
    assert!(lost.abs() < 1e-3 * sent, "lost {lost} of {sent}");
}
