//! 6. Slivers and degenerate faces (scenes/stability/degenerate.obj): each face is
//!    skipped or repaired with a warning naming its object and face, counted in
//!    the report, and nothing downstream sees a NaN.

use crate::common::stability_path;
use diffusor::{pipeline, scene::Scene};

#[test]
fn degenerate_faces_are_skipped_or_repaired_with_named_warnings() {
    let scene = Scene::load(&stability_path("degenerate.ron")).unwrap();
    let r = pipeline::render(&scene, |_| true).unwrap();
    let report = r.report(&scene);
    for w in &report.warnings {
        println!("warning: {w}");
    }
    let has = |object: &str, what: &str| {
        report
            .warnings
            .iter()
            .any(|w| w.contains(&format!("object 'junk/{object}' face 1")) && w.contains(what))
    };
    assert!(has("zero_area", "skipped"), "zero-area triangle");
    assert!(
        has("repeated", "repeated vertices merged"),
        "repeated vertex"
    );
    assert!(
        has("collinear", "collinear vertices dropped"),
        "collinear vertex"
    );
    assert!(has("non_planar", "non-planar quad"), "non-planar quad");
    // A 1 m × 0.1 mm sliver is a real (thin) surface and is kept; a 1 nm one is
    // below the tolerance (1e-6 of the scene diagonal, 3 µm) and is skipped.
    assert!(!report.warnings.iter().any(|w| w.contains("'junk/sliver'")));
    assert!(has("hair", "skipped"), "hair-thin sliver");
    assert!(has(
        "duplicate",
        "coincides with object 'junk/collinear' face 1"
    ));
    assert_eq!(report.skipped_faces, 3, "zero_area, hair, duplicate");
    // room 6 + panel 1 + repeated, collinear, non_planar, sliver.
    assert_eq!(report.patches, 11);
    assert!(r.solution.irradiance.iter().all(|e| e.is_finite()));
    assert!(r.image.pixels.iter().all(|p| p.is_finite()));
    assert!(r.metering.scale.is_finite() && r.metering.scale > 0.0);
    // The report carries both numbers in its JSON form.
    let json = serde_json::to_value(&report).unwrap();
    assert_eq!(json["skipped_faces"], 3);
    assert_eq!(
        json["warnings"].as_array().unwrap().len(),
        report.warnings.len()
    );
}
