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
        mesh: (element_size: 0.25),
        solver: (residual: 0.01),
    )"#
    ))
}

#[test]
fn one_named_group_solves_and_renders_as_no_group_bit_for_bit() {
    let plain = pipeline::render(&room("", "", ""), |_| true).unwrap();
    let named =
        pipeline::render(&room(", group: \"all\"", ", group: \"all\"", ""), |_| true).unwrap();
    assert!(plain.refinement.is_some(), "the default adaptive path");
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
