//! 9. Normals: faces are one-sided (docs/scene-format.md). A receiver wound away
//!    from the light receives nothing on its front; an emitter wound away from
//!    every surface emits into nothing, and the mesh warns about it.

use crate::common::{UNIT_RADIOSITY_LE, solve};
use crate::support::{patch_mean, scene};
use diffusor::mesh::Mesh;

const FLOOR_UP: &str = "(-1, 0, -1), (-1, 0, 1), (1, 0, 1), (1, 0, -1)";
const FLOOR_DOWN: &str = "(-1, 0, -1), (1, 0, -1), (1, 0, 1), (-1, 0, 1)";
const PANEL_DOWN: &str = "(-0.5, 1, -0.5), (0.5, 1, -0.5), (0.5, 1, 0.5), (-0.5, 1, 0.5)";
const PANEL_UP: &str = "(-0.5, 1, -0.5), (-0.5, 1, 0.5), (0.5, 1, 0.5), (0.5, 1, -0.5)";

fn pair(panel: &str, floor: &str) -> String {
    format!(
        r#"(
        materials: {{
            "panel": (reflectance: (0, 0, 0), emission: ({le}, {le}, {le})),
            "grey": (reflectance: (0.5, 0.5, 0.5)),
        }},
        objects: [
            (name: "panel", shape: Quad([{panel}]), material: "panel"),
            (name: "floor", shape: Quad([{floor}]), material: "grey"),
        ],
        mesh: (element_size: 0.25, meshing: Uniform),
        solver: (max_shots: 4, ambient: false),
    )"#,
        le = UNIT_RADIOSITY_LE
    )
}

#[test]
fn faces_are_one_sided() {
    for (label, panel, floor, lit) in [
        ("panel down, floor up", PANEL_DOWN, FLOOR_UP, true),
        (
            "panel down, floor wound down",
            PANEL_DOWN,
            FLOOR_DOWN,
            false,
        ),
        ("panel wound up, floor up", PANEL_UP, FLOOR_UP, false),
    ] {
        let (mesh, _c, solution) = solve(&scene(&pair(panel, floor)));
        let e = patch_mean(&mesh, &solution.irradiance, &[1]).x;
        println!("{label}: floor mean irradiance {e:.4} W/m²");
        assert!(e.is_finite());
        if lit {
            assert!(e > 0.1, "{label}: {e}");
        } else {
            assert_eq!(e, 0.0, "{label}");
        }
    }
}

#[test]
fn an_emitter_facing_away_from_everything_is_warned_about() {
    let warned = |text: &str| {
        let mesh = Mesh::build(&scene(text), 0.25).unwrap();
        mesh.warnings
            .iter()
            .find(|w| w.contains("object 'panel' face 1") && w.contains("emits"))
            .cloned()
    };
    let w = warned(&pair(PANEL_UP, FLOOR_UP));
    println!("{w:?}");
    assert!(w.is_some(), "a panel facing into the void");
    assert!(warned(&pair(PANEL_DOWN, FLOOR_UP)).is_none());
    // Facing a wrongly wound floor still counts as facing a surface (the floor's
    // back absorbs the light): the warning is about emitting into nothing.
    assert!(warned(&pair(PANEL_DOWN, FLOOR_DOWN)).is_none());
}
