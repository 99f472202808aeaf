//! The complete example in docs/scene-format.md parses (with its OBJ object
//! removed, as that file is not shipped) and validates.

use crate::support;

#[test]
fn documented_example_is_valid() {
    let doc = include_str!("../../docs/scene-format.md");
    let start = doc.find("```ron\n").expect("example block") + 7;
    let end = start + doc[start..].find("```").unwrap();
    let example: String = doc[start..end]
        .lines()
        .filter(|l| !l.contains("chair") && !l.contains("transform: (scale: 0.01"))
        .collect::<Vec<_>>()
        .join("\n");
    let scene = support::scene(&example);
    assert_eq!(scene.objects.len(), 3);
    assert_eq!(scene.camera.width, 640);
    assert_eq!(scene.solver.seed, 1);
    assert!((scene.element_size - 0.1).abs() < 1e-7);
    assert_eq!(scene.point_lights.len(), 1);
    assert!(scene.point_lights[0].spot.is_some());
}
