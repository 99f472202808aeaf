//! Incident metering against reflected-light baselines: the same room, dark
//! ("coal", reflectance 0.2) and bright ("snow", 0.9), under the same light (a
//! ceiling lamp behind the camera, so that no view is dominated by the lamp
//! itself). Only incident metering keeps the first dark and the second bright.

use crate::support;

use diffusor::color::luminance;
use diffusor::pipeline;
use diffusor::scene::MeteringMode;

fn room(rho: f32, mode: &str) -> String {
    format!(
        r#"(
        materials: {{
            "surface": (reflectance: ({rho}, {rho}, {rho})),
            "lamp": (reflectance: ({rho}, {rho}, {rho}), emission: (20, 20, 20)),
        }},
        objects: [
            (name: "room", shape: Box(min: (0, 0, 0), max: (3, 2.5, 4), inward: true), material: "surface"),
            (name: "lamp", shape: Quad([(1.2, 2.49, 3.2), (1.8, 2.49, 3.2), (1.8, 2.49, 3.8), (1.2, 2.49, 3.8)]), material: "lamp"),
            (name: "table", shape: Box(min: (0.8, 0, 0.8), max: (1.6, 0.7, 1.6)), material: "surface"),
        ],
        camera: (eye: (1.5, 1.4, 3.0), target: (1.5, 0.8, 0), fov_y_degrees: 70, width: 48, height: 48),
        mesh: (element_size: 0.2, meshing: Uniform),
        solver: (residual: 0.01),
        metering: (mode: {mode}),
    )"#
    )
}

/// Mean display luminance (before sRGB) over the covered pixels.
fn mean_display(rho: f32, mode: &str) -> f32 {
    let r = pipeline::render(&support::scene(&room(rho, mode)), |_| true).unwrap();
    let shown: Vec<f32> = r
        .image
        .pixels
        .iter()
        .filter(|p| p.max_element() > 0.0)
        .map(|&p| luminance(r.mapping.display(p)))
        .collect();
    shown.iter().sum::<f32>() / shown.len() as f32
}

#[test]
fn incident_metering_keeps_coal_dark_and_reflected_metering_does_not() {
    let coal = mean_display(0.2, "Incident");
    let snow = mean_display(0.9, "Incident");
    println!(
        "incident: coal {coal:.3}, snow {snow:.3}, ratio {:.3}",
        coal / snow
    );
    assert!(coal < 0.4 * snow, "incident: coal {coal} vs snow {snow}");
    let coal = mean_display(0.2, "Mean");
    let snow = mean_display(0.9, "Mean");
    println!(
        "mean: coal {coal:.3}, snow {snow:.3}, ratio {:.3}",
        coal / snow
    );
    assert!(
        (coal - snow).abs() < 0.1 * snow,
        "mean: coal {coal} vs snow {snow}"
    );
    for mode in ["LogAverage", "Ward", "Fixed(0.5)"] {
        let (c, s) = (mean_display(0.2, mode), mean_display(0.9, mode));
        println!("{mode}: coal {c:.3}, snow {s:.3}, ratio {:.3}", c / s);
        assert!(c.is_finite() && s.is_finite() && c > 0.0);
    }
}

#[test]
fn cli_metering_flag_parses_every_mode() {
    for m in ["incident", "mean", "log-average", "ward", "fixed:3"] {
        assert!(m.parse::<MeteringMode>().is_ok(), "{m}");
    }
}
