//! Adaptive meshing on whole scenes: where it refines, that it keeps the energy
//! books, that it is deterministic, and that its mesh has no cracks.

use crate::support;

use crate::support::bits;
use diffusor::mesh::Mesh;
use diffusor::pipeline;
use diffusor::scene::MeshingMode;
use diffusor::scene::Scene;
use glam::{Vec2, Vec3};

/// The Cornell box, adaptive from 50 mm elements.
fn adaptive_cornell() -> Scene {
    let mut scene = support::cornell_at_solver_defaults();
    scene.element_size = 0.05;
    scene.meshing.mode = MeshingMode::Adaptive;
    scene.camera.width = 96;
    scene.camera.height = 96;
    scene
}

/// Footprints (x, z) of the Cornell box's short and tall blocks, metres.
const FOOTPRINTS: [[Vec2; 4]; 2] = [
    [
        Vec2::new(0.130, 0.065),
        Vec2::new(0.082, 0.225),
        Vec2::new(0.240, 0.272),
        Vec2::new(0.290, 0.114),
    ],
    [
        Vec2::new(0.423, 0.247),
        Vec2::new(0.265, 0.296),
        Vec2::new(0.314, 0.456),
        Vec2::new(0.472, 0.406),
    ],
];

/// Distance from `p` to the nearest edge of a block footprint, metres.
fn distance_to_footprints(p: Vec2) -> f32 {
    FOOTPRINTS
        .iter()
        .flat_map(|f| (0..4).map(move |k| (f[k], f[(k + 1) % 4])))
        .map(|(a, b)| {
            let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
            p.distance(a + t * (b - a))
        })
        .fold(f32::INFINITY, f32::min)
}

fn centre(mesh: &Mesh, e: usize) -> Vec3 {
    mesh.elements[e]
        .vertices
        .iter()
        .map(|&v| mesh.vertices[v as usize].position)
        .sum::<Vec3>()
        / 4.0
}

fn patch_of_object(scene: &Scene, mesh: &Mesh, name: &str) -> u32 {
    let object = scene
        .objects
        .iter()
        .position(|o| o.name == name)
        .unwrap_or_else(|| panic!("no object {name}")) as u32;
    mesh.patches
        .iter()
        .position(|p| p.object == object)
        .expect("the object has a patch") as u32
}

#[test]
fn cornell_refines_along_the_block_contacts_and_not_on_the_open_back_wall() {
    let scene = adaptive_cornell();
    let solved = pipeline::solve(&scene, |_| true).unwrap();
    let mesh = &solved.mesh;
    let stats = solved.refinement.as_ref().expect("adaptive stats");
    eprintln!("{stats:?}");
    assert!(mesh.elements.len() > stats.initial_elements);

    let floor = patch_of_object(&scene, mesh, "floor");
    let back = patch_of_object(&scene, mesh, "back wall");
    let (mut near, mut near_refined) = (0, 0);
    let mut back_middle = Vec::new();
    for e in 0..mesh.elements.len() {
        let element = &mesh.elements[e];
        let patch = mesh.pieces[element.piece as usize].patch;
        let c = centre(mesh, e);
        if patch == floor && distance_to_footprints(Vec2::new(c.x, c.z)) < 0.01 {
            near += 1;
            near_refined += (element.level >= 2) as usize;
        }
        // The back wall above the tall block's shadow (whose penumbra ends at
        // y = 0.23 m: the light's far edge seen over the block's top corner at
        // (0.314, 0.33, 0.456)), one 50 mm element clear of it, and below the
        // grazing light under the ceiling.
        if patch == back && (0.3..0.45).contains(&c.y) && (0.1..0.45).contains(&c.x) {
            back_middle.push(element.level);
        }
    }
    let share = near_refined as f64 / near as f64;
    eprintln!(
        "floor elements within 10 mm of a block's edge: {near}, {:.1} % refined twice or more; back wall middle: {} elements, levels {:?}",
        100.0 * share,
        back_middle.len(),
        back_middle.iter().max()
    );
    assert!(near > 50, "{near}");
    assert!(share > 0.9, "{share}");
    assert!(!back_middle.is_empty());
    assert!(back_middle.iter().all(|&l| l == 0), "{back_middle:?}");
}

#[test]
fn refinement_keeps_the_energy_books() {
    for (name, scene) in [
        ("cornell", adaptive_cornell()),
        ("closed room", {
            let mut s = support::scene(CLOSED_ROOM);
            s.meshing.mode = MeshingMode::Adaptive;
            s
        }),
    ] {
        let solved = pipeline::solve(&scene, |_| true).unwrap();
        let s = &solved.solution.stats;
        let r = solved.refinement.as_ref().unwrap();
        assert!(r.splits > 0, "{name}: nothing was refined");
        // Bookkeeping (true by construction: lost is the remainder); the
        // physics, that the closed room's loss shrinks, is checked below.
        for c in 0..3 {
            let books = s.absorbed_power[c] + s.unshot_power[c] + s.lost_power[c];
            let error = (s.emitted_power[c] - books) / s.emitted_power[c];
            eprintln!(
                "{name} channel {c}: (emitted − absorbed − unshot − lost)/emitted = {error:.2e}, lost/emitted = {:.2e}",
                s.lost_power[c] / s.emitted_power[c]
            );
            assert!(error.abs() < 1e-6, "{name} channel {c}: {error}");
        }
        if name == "closed room" {
            // Nothing escapes a closed room: lost is the form factors'
            // quadrature error alone. Refinement shrinks it where it refines
            // and leaves it elsewhere: it must end smaller than on the
            // starting mesh, never inflated.
            let mut uniform = scene.clone();
            uniform.meshing.mode = MeshingMode::Uniform;
            let start = pipeline::solve(&uniform, |_| true).unwrap();
            for c in 0..3 {
                let lost = s.lost_power[c] / s.emitted_power[c];
                let before = start.solution.stats.lost_power[c] / s.emitted_power[c];
                eprintln!("{name}: lost/emitted {before:.2e} uniform start, {lost:.2e} adaptive");
                assert!(lost.abs() < before.abs(), "{name}: lost {lost} vs {before}");
            }
        }
        let _ = r;
    }
}

/// A closed grey room with a ceiling lamp and a block on the floor.
const CLOSED_ROOM: &str = r#"(
    materials: {
        "wall": (reflectance: (0.5, 0.5, 0.5)),
        "lamp": (reflectance: (0, 0, 0), emission: (1, 1, 1)),
        "block": (reflectance: (0.3, 0.3, 0.3)),
    },
    objects: [
        (name: "room", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: true), material: "wall"),
        (name: "lamp", shape: Quad([(0.4, 0.99, 0.4), (0.6, 0.99, 0.4), (0.6, 0.99, 0.6), (0.4, 0.99, 0.6)]), material: "lamp"),
        (name: "block", shape: Box(min: (0.3, 0, 0.3), max: (0.5, 0.3, 0.5)), material: "block"),
    ],
    camera: (eye: (0.5, 0.5, 0.95), target: (0.5, 0.3, 0.0), fov_y_degrees: 70, width: 64, height: 64),
    mesh: (element_size: 0.125, meshing: Adaptive),
)"#;

#[test]
fn adaptive_results_do_not_depend_on_the_thread_count() {
    let scene = support::scene(CLOSED_ROOM);
    let (a, b) = (
        support::render_with_threads(&scene, 1),
        support::render_with_threads(&scene, 2),
    );
    assert!(a.refinement.as_ref().unwrap().splits > 0);
    assert_eq!(a.mesh.elements.len(), b.mesh.elements.len());
    assert_eq!(bits(&a.solution.irradiance), bits(&b.solution.irradiance));
    assert_eq!(bits(&a.image.pixels), bits(&b.image.pixels));
    assert_eq!(a.solution.stats.rays, b.solution.stats.rays);
}

#[test]
fn a_refined_wall_seen_face_on_has_no_cracks() {
    // A wall filling the whole view, lit by a small close lamp just outside the
    // view: refinement makes T-vertices all over it, and every pixel must still
    // be covered by the wall's front.
    let scene = support::scene(
        r#"(
        materials: {
            "wall": (reflectance: (0.7, 0.7, 0.7)),
            "lamp": (reflectance: (0, 0, 0), emission: (20, 20, 20)),
        },
        objects: [
            (name: "wall", shape: Quad([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)]), material: "wall"),
            (name: "lamp", shape: Quad([(0.55, 0.55, 0.15), (0.55, 0.6, 0.15), (0.6, 0.6, 0.15), (0.6, 0.55, 0.15)]), material: "lamp"),
        ],
        camera: (eye: (0, 0, 1.5), target: (0, 0, 0), fov_y_degrees: 40, width: 160, height: 160),
        mesh: (element_size: 0.25, meshing: Adaptive),
    )"#,
    );
    let rendered = pipeline::render(&scene, |_| true).unwrap();
    let mesh = &rendered.mesh;
    let fans = mesh.elements.iter().filter(|e| !e.is_plain()).count();
    assert!(fans > 10, "only {fans} elements with T-vertices");
    let levels = mesh.elements.iter().map(|e| e.level).max().unwrap();
    assert!(levels >= 3, "{levels}");
    let (w, h) = (scene.camera.width, scene.camera.height);
    assert_eq!(
        rendered.image.covered,
        (w * h) as usize,
        "pixels left uncovered"
    );
    assert!(
        rendered
            .image
            .pixels
            .iter()
            .all(|p| p.is_finite() && p.min_element() > 0.0)
    );
}

/// In `scenes/stability/box-on-floor.ron` the lamp's edge and the box's edge
/// line up, so the box's penumbra on the floor is a straight band parallel to
/// the lamp's cell columns, and the vertex estimator's field there climbs in
/// the stairs of its shadow rays (several of one column's samples flip within
/// a few millimetres). Refinement must not chase those stairs: it has to stop
/// because the mesh is within tolerance, not at the round limit, as it did
/// before the split test learnt the visibility sampling's noise (13 rounds,
/// `RoundLimit`).
#[test]
fn refinement_does_not_chase_the_penumbra_sampling() {
    use diffusor::refine::{MAX_ROUNDS, RefinementStop};
    let scene = support::scene_file_exported("scenes/stability/box-on-floor.ron");
    assert_eq!(
        scene.meshing.mode,
        MeshingMode::Adaptive,
        "the default for an export"
    );
    let solved = pipeline::solve(&scene, |_| true).unwrap();
    let r = solved.refinement.as_ref().unwrap();
    eprintln!(
        "{} → {} elements in {} rounds; {} leaves held as noise; {:?}",
        r.initial_elements, r.elements, r.rounds, r.noise_held, r.stop
    );
    assert_eq!(r.stop, RefinementStop::WithinTolerance, "{r:?}");
    // `rounds <= MAX_ROUNDS` would hold by construction (the loop stops
    // there); what matters is that it stopped well before: chasing the stairs
    // ran into the limit.
    assert!(r.rounds < MAX_ROUNDS, "{r:?}");
    assert!(r.elements > r.initial_elements, "it still refines: {r:?}");
}
