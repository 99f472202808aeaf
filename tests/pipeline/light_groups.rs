//! Light groups through the pipeline: a scene of one group solves exactly as
//! before groups; a scene of several is deterministic whatever the thread
//! count, and its saved solution brings every group's solution back bit for
//! bit.

use crate::support::{self, bits};
use diffusor::pipeline;
use diffusor::scene::{Mix, Scene};

/// A box room with a ceiling panel, a spot and a block casting shadows;
/// `panel` and `spot` are spliced into the panel material and the spot.
fn room(panel: &str, spot: &str, sky: &str) -> Scene {
    support::scene(&format!(
        r#"(
        materials: {{
            "wall": (reflectance: (0.6, 0.6, 0.6)),
            "block": (reflectance: (0.3, 0.3, 0.8)),
            "panel": (reflectance: (0.8, 0.8, 0.8), emission: (10, 10, 10){panel}),
        }},
        objects: [
            (name: "room", shape: Box(min: (0, 0, 0), max: (2, 1.5, 2), inward: true), material: "wall"),
            (name: "panel", material: "panel",
             shape: Quad([(0.7, 1.49, 0.7), (1.3, 1.49, 0.7), (1.3, 1.49, 1.3), (0.7, 1.49, 1.3)])),
            (name: "block", shape: Box(min: (0.8, 0, 0.8), max: (1.2, 0.4, 1.2)), material: "block"),
        ],
        lights: [Spot(position: (1.8, 1.4, 1.8), direction: (-1, -1, -1), intensity: (2, 2, 1.8),
                      inner_angle_degrees: 20, outer_angle_degrees: 35{spot})],
        {sky}
        camera: (eye: (1.0, 0.9, 1.95), target: (1.0, 0.4, 0.0), fov_y_degrees: 70, width: 48, height: 40),
        mesh: (element_size: 0.25, meshing: Adaptive),
        solver: (residual: 0.01),
    )"#
    ))
}

#[test]
fn one_named_group_solves_and_renders_as_no_group_bit_for_bit() {
    let plain = pipeline::render(&room("", "", ""), |_| true).unwrap();
    let named =
        pipeline::render(&room(", group: \"all\"", ", group: \"all\"", ""), |_| true).unwrap();
    assert!(plain.refinement.is_some(), "the adaptive path");
    assert_eq!(plain.solution.stats.shots, named.solution.stats.shots);
    assert_eq!(
        bits(&plain.solution.irradiance),
        bits(&named.solution.irradiance)
    );
    assert_eq!(bits(&plain.image.pixels), bits(&named.image.pixels));
    assert_eq!(
        plain.metering.scale.to_bits(),
        named.metering.scale.to_bits()
    );
}

#[test]
fn several_groups_are_the_same_on_any_thread_count_and_after_a_save() {
    let scene = room(", group: \"panel\"", ", group: \"spot\"", "");
    let solve = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| pipeline::solve(&scene, |_| true).unwrap())
    };
    let (one, two) = (solve(1), solve(2));
    assert_eq!(one.mesh.light_groups.names, ["panel", "spot"]);
    assert_eq!(one.group_solutions.len(), 2);
    let mut compared = 0;
    for (a, b) in one.group_solutions.iter().zip(&two.group_solutions) {
        assert_eq!(a.stats.shots, b.stats.shots);
        assert_eq!(bits(&a.irradiance), bits(&b.irradiance));
        compared += 1;
    }
    assert_eq!(compared, 2);
    assert_eq!(
        bits(&one.solution.irradiance),
        bits(&two.solution.irradiance)
    );

    let dir = std::env::temp_dir().join(format!("diffusor-groups-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("room.solution");
    diffusor::solution_file::save(&path, &one.mesh, &one.saved_solutions()).unwrap();
    let loaded = pipeline::prepare(&scene)
        .unwrap()
        .load_solution(&path)
        .unwrap();
    for (a, b) in one.group_solutions.iter().zip(&loaded.group_solutions) {
        assert_eq!(bits(&a.irradiance), bits(&b.irradiance));
        assert_eq!(bits(&a.unshot), bits(&b.unshot));
    }
    assert_eq!(
        bits(&one.solution.irradiance),
        bits(&loaded.solution.irradiance)
    );
    // A mix of the loaded file is the mix of the solve.
    let mix = Mix::parse("spot=0.5", "--mix").unwrap();
    let (a, b) = (
        one.mixed(&mix, "--mix").unwrap(),
        loaded.mixed(&mix, "--mix").unwrap(),
    );
    assert_eq!(bits(&a.solution.irradiance), bits(&b.solution.irradiance));
    // Regrouping the lights makes the file another scene's.
    let regrouped = room(", group: \"panel\"", ", group: \"panel\"", "");
    let err = pipeline::prepare(&regrouped)
        .unwrap()
        .load_solution(&path)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        err.contains("light groups panel, spot; the scene now has panel"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Ctrl-C's anytime result with groups: the group being solved stops where
/// it is, the ones after it keep all their light unshot (shown as the
/// ambient term), and every group's books still balance.
#[test]
fn an_interrupted_solve_of_several_groups_is_an_anytime_result() {
    let mut scene = room(", group: \"panel\"", ", group: \"spot\"", "");
    scene.meshing.mode = diffusor::scene::MeshingMode::Uniform;
    let mut seen = 0;
    let solved = pipeline::solve(&scene, |_| {
        seen += 1;
        seen < 3
    })
    .unwrap();
    let [panel, spot] = solved.group_solutions.as_slice() else {
        panic!("two groups");
    };
    assert_eq!(panel.stats.shots, 3);
    assert_eq!(spot.stats.shots, 0, "not started after the interrupt");
    assert_eq!(solved.solution.stats.shots, 3);
    for s in [panel, spot, &solved.solution] {
        assert_eq!(
            s.stats.stop_reason,
            diffusor::solve::StopReason::Interrupted
        );
        let st = &s.stats;
        for c in 0..3 {
            // f64 books of f32 deliveries: 1e-6 of what was emitted.
            let residue =
                st.emitted_power[c] - st.absorbed_power[c] - st.unshot_power[c] - st.lost_power[c];
            assert!(residue.abs() <= 1e-6 * st.emitted_power[c], "{residue}");
        }
    }
    // The spot's light is all unshot: shown as ambient, never zero.
    assert!(spot.irradiance.iter().all(|e| *e == glam::Vec3::ZERO));
    assert!(spot.ambient.min_element() > 0.0);
}

/// A luminaire's `group` puts it in that group, after the file's `lights`.
#[test]
fn a_luminaire_is_in_its_group() {
    let scene = room(
        ", group: \"panel\"",
        "",
        "luminaires: [(file: \"scenes/downlight.ies\", position: (1, 1.45, 1), group: \"downlight\")],",
    );
    let g = &scene.light_groups;
    assert_eq!(g.names, ["default", "downlight", "panel"]);
    assert_eq!(scene.point_lights.len(), 2);
    assert!(scene.point_lights[1].luminaire.is_some());
    assert_eq!(g.names[g.point_light(0) as usize], "default", "the spot");
    assert_eq!(g.names[g.point_light(1) as usize], "downlight");
}
