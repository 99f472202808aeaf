//! Real-world OBJ input: the third-party Cornell box with its quirks.

use diffusor::{pipeline, scene::Scene};
use std::f64::consts::PI;
use std::path::Path;

#[test]
fn mcguire_cornell_box_loads_repairs_and_renders() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/mcguire/CornellBox-Original.obj");
    let scene = Scene::load(&path).unwrap();
    // MTL values followed by comments parse; Ke is the light's emission.
    let light = scene
        .materials
        .iter()
        .find(|m| m.name.ends_with("/light"))
        .unwrap();
    assert_eq!(light.emission.to_array(), [17.0, 12.0, 4.0]);
    let red = scene
        .materials
        .iter()
        .find(|m| m.name.ends_with("/leftWall"))
        .unwrap();
    assert_eq!(red.reflectance.to_array(), [0.63, 0.065, 0.05]);

    let r = pipeline::render(&scene, |_| true).unwrap();
    // Each block's "Bottom Face" duplicates a side face: dropped, once each, named.
    let duplicates: Vec<_> = r
        .mesh
        .warnings
        .iter()
        .filter(|w| w.contains("coincides"))
        .collect();
    assert_eq!(duplicates.len(), 2, "{:?}", r.mesh.warnings);
    assert_eq!(r.mesh.skipped_faces, 2);

    // Emitted power is exactly π·Le·A of the light quad (0.47 × 0.38 units, in
    // the file's own units).
    let light_patch = r
        .mesh
        .patches
        .iter()
        .find(|p| p.emission.x > 0.0)
        .expect("one emitter");
    let expected = PI * 12.0 * light_patch.area as f64;
    let got = r.solution.stats.emitted_power[1];
    assert!((got - expected).abs() < 1e-9 * expected);
    assert!(
        (light_patch.area - 0.47 * 0.38).abs() < 1e-4,
        "{}",
        light_patch.area
    );

    assert!(r.image.pixels.iter().all(|p| p.is_finite()));
    assert!(r.metering.scale.is_finite());
    assert!(r.image.covered > r.image.pixels.len() / 2);
}
