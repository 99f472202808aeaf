//! Enclosure culling (`mesh::enclosure`) skips receivers a shot cannot reach
//! through a closed shell, and changes nothing else: every skipped receiver
//! would have found all its shadow rays occluded.

use crate::support::{bits, prepare, scene};
use diffusor::mesh::enclosure::Enclosures;
use diffusor::ray_caster::RayCaster;
use diffusor::solve;

/// Three sealed rooms in a row, 0.2 m walls between them; a lamp in the first
/// two and a point light in the first, an outward block in the first and a
/// two-sided partition in the third.
const ROOMS: &str = r#"(
    materials: {
        "wall": (reflectance: (0.6, 0.5, 0.4)),
        "lamp": (reflectance: (0, 0, 0), emission: (10, 9, 8)),
        "two": (reflectance: (0.5, 0.5, 0.5), two_sided: true),
    },
    objects: [
        (name: "room a", shape: Box(min: (0, 0, 0), max: (3, 2.5, 3), inward: true), material: "wall"),
        (name: "room b", shape: Box(min: (3.2, 0, 0), max: (6.2, 2.5, 3), inward: true), material: "wall"),
        (name: "room c", shape: Box(min: (6.4, 0, 0), max: (9.4, 2.5, 3), inward: true), material: "wall"),
        (name: "lamp a", shape: Quad([(1, 2.4, 1), (2, 2.4, 1), (2, 2.4, 2), (1, 2.4, 2)]), material: "lamp"),
        (name: "lamp b", shape: Quad([(4.2, 2.4, 1), (5.2, 2.4, 1), (5.2, 2.4, 2), (4.2, 2.4, 2)]), material: "lamp"),
        (name: "block", shape: Box(min: (0.5, 0, 0.5), max: (1.2, 0.8, 1.2)), material: "wall"),
        (name: "partition", shape: Quad([(7.9, 0, 0.5), (7.9, 0, 2.5), (7.9, 2, 2.5), (7.9, 2, 0.5)]), material: "two"),
    ],
    lights: [Point(position: (1.5, 2.2, 2.5), intensity: (3, 3, 3))],
    mesh: (element_size: 0.25, meshing: Uniform),
    // Every shot with all of 64 cells, so that the rays a shot casts are its
    // receivers' (the share of them culled is the building's, below).
    solver: (residual: 1e-4, shooter_cells: 64, full_cells_share: 0),
)"#;

#[test]
fn culling_by_enclosure_changes_no_value_and_saves_rays() {
    let scene = scene(ROOMS);
    let (mut mesh, caster) = prepare(&scene);
    assert_eq!(
        mesh.enclosures.count(),
        3,
        "three rooms (the block is a solid)"
    );
    let culled = solve::solve(&mesh, &caster, &scene.solver).unwrap();
    mesh.enclosures = Enclosures::none();
    let caster_all = RayCaster::new(&mesh);
    let full = solve::solve(&mesh, &caster_all, &scene.solver).unwrap();

    assert_eq!(culled.stats.shots, full.stats.shots);
    assert!(
        bits(&culled.irradiance) == bits(&full.irradiance),
        "culling changed a delivered value"
    );
    // Room c has no lamp and sees none: exactly dark, culled or not.
    let room_c = |v: &diffusor::mesh::Vertex| v.position.x > 6.3;
    let dark = mesh.vertices.iter().filter(|v| room_c(v)).count();
    assert!(dark > 100, "{dark} vertices in room c");
    for (v, e) in mesh.vertices.iter().zip(&culled.irradiance) {
        if room_c(v) {
            assert_eq!(*e, glam::Vec3::ZERO, "room c at {}", v.position);
        }
    }
    // A shot from room a or b reaches a third of the building or less, so
    // culling removes well over half of the rays (all of them occluded).
    assert!(
        2 * culled.stats.rays < full.stats.rays,
        "{} rays culled against {} in full",
        culled.stats.rays,
        full.stats.rays
    );
}
