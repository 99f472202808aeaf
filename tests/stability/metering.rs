//! 10. Metering edge cases: every failure is a clear error, never m = ∞ or NaN.

use crate::support::scene;
use diffusor::pipeline;
use std::f32::consts::PI;

fn room(objects: &str, camera: &str, metering: &str) -> String {
    format!(
        r#"(
        materials: {{
            "grey": (reflectance: (0.5, 0.5, 0.5)),
            "panel": (reflectance: (0.5, 0.5, 0.5), emission: (10.0, 10.0, 10.0)),
        }},
        objects: [ {objects} ],
        camera: {camera},
        mesh: (element_size: 0.25, meshing: Uniform),
        solver: (residual: 0.01),
        metering: {metering},
    )"#
    )
}

const ROOM: &str = r#"(name: "room", shape: Box(min: (0, 0, 0), max: (2, 2, 2), inward: true), material: "grey"),"#;
const PANEL: &str = r#"(name: "panel", material: "panel", shape: Quad([(0.75, 1.99, 0.75), (1.25, 1.99, 0.75), (1.25, 1.99, 1.25), (0.75, 1.99, 1.25)])),"#;
const INSIDE: &str =
    "(eye: (1, 1, 0.1), target: (1, 1, 2), fov_y_degrees: 60, width: 32, height: 32)";

fn error(text: &str) -> String {
    match pipeline::render(&scene(text), |_| true) {
        Ok(r) => panic!("expected an error, got m = {}", r.metering.scale),
        Err(e) => e.to_string(),
    }
}

#[test]
fn no_emitter_is_a_clear_error() {
    let e = error(&room(ROOM, INSIDE, "()"));
    println!("{e}");
    assert!(e.contains("nothing emits light"), "{e}");
}

#[test]
fn diffusors_that_all_see_black_are_an_error_not_an_infinite_m() {
    // The only emitter faces up, away from the floor the camera sees.
    let objects = r#"
        (name: "floor", shape: Quad([(0, 0, 0), (0, 0, 2), (2, 0, 2), (2, 0, 0)]), material: "grey"),
        (name: "panel", material: "panel", shape: Quad([(0.5, 1, 0.5), (0.5, 1, 1.5), (1.5, 1, 1.5), (1.5, 1, 0.5)])),
    "#;
    let camera = "(eye: (1, 0.5, 1), target: (1, 0, 1), up: (0, 0, 1), fov_y_degrees: 40, width: 32, height: 32)";
    let e = error(&room(objects, camera, "()"));
    println!("{e}");
    assert!(
        e.contains("median diffusor irradiance is 0") && e.contains("undefined"),
        "{e}"
    );
}

#[test]
fn diffusors_on_the_emitter_measure_its_irradiance_not_its_radiance() {
    // The emitter covers the left half of the back wall the camera faces.
    let objects = format!(
        "{ROOM} (name: \"panel\", material: \"panel\", shape: Quad([(0, 0, 1.99), (0, 2, 1.99), (1, 2, 1.99), (1, 0, 1.99)])),"
    );
    let r = pipeline::render(&scene(&room(&objects, INSIDE, "()")), |_| true).unwrap();
    let on_emitter: Vec<_> = r
        .metering
        .diffusors
        .iter()
        .filter(|d| (d.position[2] - 1.99).abs() < 1e-3 && d.position[0] < 1.0)
        .collect();
    let n = r.metering.diffusors.len();
    println!(
        "{} of {n} diffusors on the emitter; their irradiance {:.3}…{:.3} W/m² (π·Le = {:.1}); median {:.3}, m = {:.4}",
        on_emitter.len(),
        on_emitter
            .iter()
            .map(|d| d.scalar)
            .fold(f32::INFINITY, f32::min),
        on_emitter.iter().map(|d| d.scalar).fold(0.0, f32::max),
        PI * 10.0,
        r.metering.median_irradiance,
        r.metering.scale
    );
    assert!(on_emitter.len() >= 30 && on_emitter.len() <= 60);
    for d in &on_emitter {
        // What the emitter receives from the room: a fraction of what it emits.
        assert!(d.scalar > 0.0 && d.scalar < 0.5 * PI * 10.0, "{}", d.scalar);
    }
    assert!(r.metering.scale.is_finite() && r.metering.scale > 0.0);
}

#[test]
fn camera_inside_a_wall_or_looking_at_nothing_is_a_clear_error() {
    // Inside a solid block: every ray meets a back face.
    let objects = format!(
        "{ROOM} {PANEL} (name: \"block\", shape: Box(min: (0.5, 0, 0.5), max: (1.5, 1, 1.5)), material: \"grey\"),"
    );
    let camera =
        "(eye: (1, 0.5, 1), target: (1, 0.5, 2), fov_y_degrees: 60, width: 32, height: 32)";
    let e = error(&room(&objects, camera, "()"));
    println!("{e}");
    assert!(
        e.contains("none of the 100 grid rays") && e.contains("inside a wall"),
        "{e}"
    );
    // Outside the room, looking away from it.
    let camera = "(eye: (1, 1, -1), target: (1, 1, -2), fov_y_degrees: 60, width: 32, height: 32)";
    let e = error(&room(&format!("{ROOM} {PANEL}"), camera, "()"));
    println!("{e}");
    assert!(e.contains("none of the 100 grid rays"), "{e}");
}

#[test]
fn manual_diffusors_off_every_surface_are_named() {
    let metering = "(diffusors: [(position: (1, 1, 1), normal: (0, 1, 0)), (position: (1, 0, 1), normal: (0, 1, 0))])";
    let text = room(&format!("{ROOM} {PANEL}"), INSIDE, metering);
    let err = pipeline::render(&scene(&text), |_| true).err().unwrap();
    println!("{err}");
    // The pipeline names the scene file in front of the metering error.
    assert!(err.to_string().contains("test.ron: metering"), "{err}");
    assert!(err.to_string().contains("metering.diffusors[0]"), "{err}");
    // A diffusor on the floor is accepted.
    let metering = "(diffusors: [(position: (1, 0, 1), normal: (0, 1, 0))])";
    let r = pipeline::render(
        &scene(&room(&format!("{ROOM} {PANEL}"), INSIDE, metering)),
        |_| true,
    )
    .unwrap();
    assert_eq!(r.metering.diffusors.len(), 1);
    assert!(r.metering.scale.is_finite());
}
