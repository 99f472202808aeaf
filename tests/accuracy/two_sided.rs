//! Two-sided surfaces (`two_sided: true`): each side receives and shoots as a
//! one-sided surface facing that way would, the books balance with them in a
//! closed box, no light passes through them or from one twin to the other,
//! and the reference agrees with the solver beside one.

use crate::support::{prepare, scene};
use diffusor::mesh::{Mesh, Side};
use diffusor::reference::Reference;
use diffusor::scene::Scene;
use diffusor::solve::{ProgressiveSolver, Solution};
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

fn solved(scene: &Scene) -> (Mesh, Solution) {
    let (mesh, caster) = prepare(scene);
    let s = ProgressiveSolver::new(&mesh, &caster, &scene.solver)
        .unwrap()
        .run(|_| true);
    (mesh, s)
}

/// The vertices of `patch`, in mesh order.
fn vertices_of(mesh: &Mesh, patch: u32) -> Vec<usize> {
    (0..mesh.vertices.len())
        .filter(|&v| mesh.pieces[mesh.vertices[v].piece as usize].patch == patch)
        .collect()
}

/// The only patch of object `name` on side `side`.
fn patch_of(scene: &Scene, mesh: &Mesh, name: &str, side: Side) -> u32 {
    let object = scene.objects.iter().position(|o| o.name == name).unwrap() as u32;
    let found: Vec<u32> = (0..mesh.patches.len() as u32)
        .filter(|&p| {
            mesh.patches[p as usize].object == object && mesh.patches[p as usize].side == side
        })
        .collect();
    assert_eq!(found.len(), 1, "{name} {side:?}: {found:?}");
    found[0]
}

const TOP_LAMP: [Vec3; 4] = [
    Vec3::new(0.25, 0.5, 0.25),
    Vec3::new(0.75, 0.5, 0.25),
    Vec3::new(0.75, 0.5, 0.75),
    Vec3::new(0.25, 0.5, 0.75),
];
const BOTTOM_LAMP: [Vec3; 4] = [
    Vec3::new(0.25, -0.5, 0.25),
    Vec3::new(0.25, -0.5, 0.75),
    Vec3::new(0.75, -0.5, 0.75),
    Vec3::new(0.75, -0.5, 0.25),
];

/// A 1 m sheet at y = 0 (its front up) between a red lamp 0.5 m above and a
/// blue one 0.5 m below, both black (ρ = 0: nothing returns from them).
/// `sheet` is the sheet's material entry, `lamps` the lamp objects kept.
fn sheet_between_lamps(sheet: &str, winding_down: bool, lamps: &[&str]) -> Scene {
    let quad = if winding_down {
        "[(0, 0, 0), (1, 0, 0), (1, 0, 1), (0, 0, 1)]"
    } else {
        "[(0, 0, 0), (0, 0, 1), (1, 0, 1), (1, 0, 0)]"
    };
    let quad_of = |c: &[Vec3; 4]| {
        c.iter()
            .map(|v| format!("({}, {}, {})", v.x, v.y, v.z))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut objects = format!(r#"(name: "sheet", material: "paper", shape: Quad({quad})),"#);
    if lamps.contains(&"top") {
        objects += &format!(
            r#"(name: "top", material: "red lamp", shape: Quad([{}])),"#,
            quad_of(&TOP_LAMP)
        );
    }
    if lamps.contains(&"bottom") {
        objects += &format!(
            r#"(name: "bottom", material: "blue lamp", shape: Quad([{}])),"#,
            quad_of(&BOTTOM_LAMP)
        );
    }
    scene(&format!(
        r#"(
        materials: {{
            "paper": {sheet},
            "red lamp": (reflectance: (0, 0, 0), emission: (10, 2, 1)),
            "blue lamp": (reflectance: (0, 0, 0), emission: (1, 2, 10)),
        }},
        objects: [{objects}],
        camera: (eye: (0.5, 2, 0.5), target: (0.5, 0, 0.5), up: (0, 0, -1), fov_y_degrees: 60, width: 32, height: 32),
        mesh: (element_size: 0.125, meshing: Uniform),
        solver: (residual: 1e-9, ambient: false),
    )"#
    ))
}

const PAPER: &str = "(reflectance: (0.6, 0.5, 0.4), two_sided: true)";
const ONE_SIDED_PAPER: &str = "(reflectance: (0.6, 0.5, 0.4))";

/// Each side of a two-sided sheet between two lamps receives exactly what a
/// one-sided sheet facing that lamp alone receives, and π·Le·F of its own
/// lamp (the closed form); its radiosity is ρ·E of its own side.
///
/// Against the one-sided solves the tolerance is 1e-5 relative: the side's
/// vertices are the one-sided sheet's (the front is meshed alike; the back is
/// the same pieces wound the other way, so its vertices may differ by the f32
/// rounding of the bilinear map, ~1e-7 m, which moves E by < 1e-6 here), the
/// other lamp lies wholly below the side's horizon, so its clipped factor is
/// 0 and adds nothing, and the twin sits behind the side's receivers, so no
/// shadow ray meets it: otherwise the same f32 arithmetic. Against the closed
/// form (f64 at the receiver's evaluation point) the tolerance is 1e-4: the
/// factor is Lambert's exact formula per source cell in f32 (a few 1e-7
/// each) summed over the lamp's 64+ cells, and the closed form is taken at the
/// vertex, 1e-4 of the element inset away from where the solver receives
/// (∂lnE/∂x ≲ 4 m⁻¹ here, so < 1e-5).
#[test]
fn each_side_of_a_sheet_receives_what_a_one_sided_sheet_facing_its_lamp_does() {
    let both = sheet_between_lamps(PAPER, false, &["top", "bottom"]);
    let (mesh, s) = solved(&both);
    let front = patch_of(&both, &mesh, "sheet", Side::Front);
    let back = patch_of(&both, &mesh, "sheet", Side::Back);
    let rho = Vec3::new(0.6, 0.5, 0.4);
    let mut checked = 0;
    for (side, lamp_name, lamp, le, one_sided) in [
        (
            front,
            "top",
            TOP_LAMP,
            DVec3::new(10.0, 2.0, 1.0),
            sheet_between_lamps(ONE_SIDED_PAPER, false, &["top"]),
        ),
        (
            back,
            "bottom",
            BOTTOM_LAMP,
            DVec3::new(1.0, 2.0, 10.0),
            sheet_between_lamps(ONE_SIDED_PAPER, true, &["bottom"]),
        ),
    ] {
        let (alone_mesh, alone) = solved(&one_sided);
        let alone_patch = patch_of(&one_sided, &alone_mesh, "sheet", Side::OneSided);
        let ours = vertices_of(&mesh, side);
        let theirs = vertices_of(&alone_mesh, alone_patch);
        assert_eq!(ours.len(), theirs.len(), "{lamp_name}");
        let (mut worst_alone, mut worst_closed) = (0.0f64, 0.0f64);
        for (&v, &w) in ours.iter().zip(&theirs) {
            let here = mesh.vertices[v].position;
            let e = s.irradiance[v].as_dvec3();
            // The same point on the one-sided sheet (its vertices may run in
            // another order when the winding differs).
            let w = theirs
                .iter()
                .copied()
                .min_by(|&a, &b| {
                    let d = |k: usize| alone_mesh.vertices[k].position.distance(here);
                    d(a).total_cmp(&d(b))
                })
                .unwrap_or(w);
            assert!(alone_mesh.vertices[w].position.distance(here) < 1e-6);
            let e_alone = alone.irradiance[w].as_dvec3();
            worst_alone = worst_alone.max(((e - e_alone) / e_alone).abs().max_element());
            let piece = mesh.vertices[v].piece;
            let x = mesh.evaluation_point(piece, here);
            let n = mesh.pieces[piece as usize].normal;
            let closed = le * PI * diffusor::analytic::form_factor(x, n, &lamp);
            worst_closed = worst_closed.max(((e - closed) / closed).abs().max_element());
            // Radiosity πL = ρ·E of its own side (no emission, no ambient).
            let b = std::f32::consts::PI * s.radiance(&mesh, v);
            let want = rho * s.irradiance[v];
            assert!(
                (b - want).abs().max_element() <= 1e-6 * want.max_element(),
                "{b} vs {want}"
            );
            checked += 1;
        }
        println!(
            "{lamp_name} side: {} vertices, worst vs one-sided {worst_alone:.2e}, vs closed form {worst_closed:.2e}",
            ours.len()
        );
        assert!(worst_alone < 1e-5, "{lamp_name}: {worst_alone}");
        assert!(worst_closed < 1e-4, "{lamp_name}: {worst_closed}");
    }
    assert_eq!(
        checked,
        2 * 81,
        "a 1 m sheet at 0.125 m has 9 × 9 vertices a side"
    );
}

/// The inward faces of the axis-aligned room `lo`..`hi` as RON objects,
/// leaving out the face at x = `open_x` (if it is one of the room's), the
/// ceiling made of `ceiling`, the others of `material`.
fn room_faces(
    name: &str,
    lo: Vec3,
    hi: Vec3,
    open_x: f32,
    material: &str,
    ceiling: &str,
) -> String {
    let mut out = String::new();
    for axis in 0..3 {
        for (end, inward) in [(lo, 1.0f32), (hi, -1.0)] {
            if axis == 0 && end.x == open_x {
                continue;
            }
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let corner = |a: f32, b: f32| {
                let mut p = end;
                p[u] = if a == 0.0 { lo[u] } else { hi[u] };
                p[v] = if b == 0.0 { lo[v] } else { hi[v] };
                p
            };
            // Counter-clockwise about +axis; reversed for the faces looking down it.
            let mut q = [
                corner(0.0, 0.0),
                corner(1.0, 0.0),
                corner(1.0, 1.0),
                corner(0.0, 1.0),
            ];
            if inward < 0.0 {
                q.reverse();
            }
            let text: Vec<String> = q
                .iter()
                .map(|p| format!("({}, {}, {})", p.x, p.y, p.z))
                .collect();
            let material = if axis == 1 && inward < 0.0 {
                ceiling
            } else {
                material
            };
            out += &format!(
                r#"(name: "{name} {axis}{}", material: "{material}", shape: Quad([{}])),"#,
                if inward > 0.0 { "-" } else { "+" },
                text.join(", ")
            );
        }
    }
    out
}

/// Two rooms side by side, x in 0..1 and 1..2, open towards each other and
/// parted by a two-sided grey sheet at x = 1; the left room's ceiling is the
/// lamp (a lamp hung below a ceiling would catch the ceiling's light on its
/// black back, which no receiver takes, and one on it would overlap it).
fn parted_rooms(sheet: &str) -> Scene {
    let left = room_faces("left", Vec3::ZERO, Vec3::ONE, 1.0, "grey", "lamp");
    let right = room_faces(
        "right",
        Vec3::X,
        Vec3::new(2.0, 1.0, 1.0),
        1.0,
        "grey",
        "grey",
    );
    scene(&format!(
        r#"(
        materials: {{
            "grey": (reflectance: (0.7, 0.7, 0.7)),
            "paper": (reflectance: (0.7, 0.7, 0.7), two_sided: true),
            "one-sided paper": (reflectance: (0.7, 0.7, 0.7)),
            "lamp": (reflectance: (0.5, 0.5, 0.5), emission: (10, 10, 10)),
        }},
        objects: [
            {left}
            {right}
            (name: "sheet", material: "{sheet}", shape: Quad([(1, 0, 0), (1, 0, 1), (1, 1, 1), (1, 1, 0)])),
        ],
        camera: (eye: (0.5, 0.5, 0.05), target: (0.5, 0.5, 1), fov_y_degrees: 60, width: 32, height: 32),
        mesh: (element_size: 0.1, meshing: Uniform),
        solver: (residual: 1e-5),
    )"#
    ))
}

/// A two-sided sheet that closes the opening between two rooms lets no light
/// through: the sheet's right side receives exactly 0, and the right room
/// next to nothing, while the left side is lit.
///
/// The right twin exactly, because everything in the left room lies behind
/// its horizon (its receivers are lifted off the sheet to the right, never
/// behind their twin). The right room to 1e-4 of the lit side's least
/// irradiance: a ray from the right room to the left crosses the sheet's
/// plane inside it, where either twin blocks it; only where it crosses at the
/// sheet's very edge, next to the walls it meets, may it graze past, and a
/// receiver is inset at most 1e-4 × 0.5 m from an edge, a slit that passes
/// well under 1e-4 of what the lit side gets. Light through the sheet would
/// bring the right room to a good fraction of that instead.
///
/// The books balance (emitted = absorbed + unshot + lost to 1e-6, by
/// construction), and the power lost (the quadrature error of the closed left
/// room) is that of a one-sided sheet facing the left room in its place, to
/// 1e-6 of the emitted power: the right twin receives nothing and so shoots
/// nothing, and the left twin is that one-sided sheet, so the same shots
/// send the same light (a twin that lost light, or made some, would differ).
#[test]
fn a_two_sided_sheet_closing_an_opening_blocks_it_and_the_books_balance() {
    let scene = parted_rooms("paper");
    let (mesh, s) = solved(&scene);
    let (_, one_sided) = solved(&parted_rooms("one-sided paper"));
    let front = patch_of(&scene, &mesh, "sheet", Side::Front);
    let back = patch_of(&scene, &mesh, "sheet", Side::Back);
    // The sheet's front is wound to face -x (into the left room).
    assert!(
        mesh.pieces[mesh.patches[front as usize].pieces.start as usize]
            .normal
            .x
            < -0.99
    );
    let lit = vertices_of(&mesh, front)
        .iter()
        .map(|&v| s.irradiance[v].min_element())
        .fold(f32::INFINITY, f32::min);
    let mut right_vertices = 0;
    let mut brightest = 0.0f32;
    for v in 0..mesh.vertices.len() {
        let patch = mesh.pieces[mesh.vertices[v].piece as usize].patch;
        let object = &scene.objects[mesh.patches[patch as usize].object as usize].name;
        if patch == back {
            assert_eq!(
                s.irradiance[v],
                Vec3::ZERO,
                "sheet's right side, vertex {v}"
            );
        } else if object.starts_with("right") {
            brightest = brightest.max(s.irradiance[v].max_element());
            right_vertices += 1;
        }
    }
    println!(
        "right room: {right_vertices} vertices, brightest {brightest:.2e} W/m² ({:.1e} of the sheet's lit side's least, {lit:.3} W/m²)",
        brightest / lit
    );
    // 5 faces of 11 × 11 vertices.
    assert_eq!(right_vertices, 5 * 121);
    assert!(lit > 0.1, "the left side is lit: {lit}");
    assert!(brightest < 1e-4 * lit, "the right room gets {brightest}");
    for c in 0..3 {
        let emitted = s.stats.emitted_power[c];
        let sum = s.stats.absorbed_power[c] + s.stats.unshot_power[c] + s.stats.lost_power[c];
        assert!((emitted - sum).abs() < 1e-6 * emitted, "{emitted} vs {sum}");
        let lost = s.stats.lost_power[c] / emitted;
        let lost_one_sided = one_sided.stats.lost_power[c] / emitted;
        println!(
            "channel {c}: lost fraction {lost:+.3e}, with a one-sided sheet {lost_one_sided:+.3e}"
        );
        assert!(
            (lost - lost_one_sided).abs() < 1e-6,
            "lost {lost} vs {lost_one_sided}"
        );
    }
}

/// A furnace holding a two-sided sheet: a closed unit box whose walls and
/// both sides of a sheet hanging inside it all emit Le = 1 and reflect
/// ρ = 0.5. Every surface then has radiosity πLe/(1 − ρ), both twins
/// included: a twin that shadowed its own receivers, or took light from the
/// other side, would read too low or too high (by up to ρ·B/B = 50 %).
///
/// The twins are held to 0.5 %, the furnace tests' bound (exact geometry per
/// source cell; the residual 1e-6 adds < 1e-5). The walls are held to 2 %:
/// the sheet hides part of some of each shot's 64 source cells from them,
/// and one shadow ray per cell counts such a cell wholly seen or wholly
/// hidden; the sheet's own shots make up the hidden part only on average.
/// The outline crosses a few cells of a shooter that gives a wall vertex
/// about a fifth of its light, each cell ~1/64 of that: a few × 0.3 %.
#[test]
fn both_sides_of_a_sheet_in_a_furnace_read_the_furnace_value() {
    let scene = scene(
        r#"(
        materials: {
            "wall": (reflectance: (0.5, 0.5, 0.5), emission: (1, 1, 1)),
            "sheet": (reflectance: (0.5, 0.5, 0.5), emission: (1, 1, 1), two_sided: true),
        },
        objects: [
            (name: "box", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: true), material: "wall"),
            (name: "sheet", material: "sheet",
             shape: Quad([(0.2, 0.2, 0.3), (0.8, 0.2, 0.7), (0.8, 0.8, 0.7), (0.2, 0.8, 0.3)])),
        ],
        camera: (eye: (0.5, 0.5, 0.05), target: (0.5, 0.5, 1), fov_y_degrees: 60, width: 32, height: 32),
        mesh: (element_size: 0.125, meshing: Uniform),
        solver: (residual: 1e-6, max_shots: 100000),
    )"#,
    );
    let (mesh, s) = solved(&scene);
    let expected = std::f32::consts::PI / 0.5;
    let (mut worst_sheet, mut worst_walls) = (0.0f32, 0.0f32);
    let mut sheet_vertices = [0usize; 2];
    for v in 0..mesh.vertices.len() {
        let b = std::f32::consts::PI * s.radiance(&mesh, v);
        let patch = &mesh.patches[mesh.pieces[mesh.vertices[v].piece as usize].patch as usize];
        let error = b
            .to_array()
            .iter()
            .map(|c| (c - expected).abs() / expected)
            .fold(0.0, f32::max);
        match patch.side {
            Side::Front => sheet_vertices[0] += 1,
            Side::Back => sheet_vertices[1] += 1,
            Side::OneSided => {}
        }
        if patch.object == 1 {
            worst_sheet = worst_sheet.max(error);
        } else {
            worst_walls = worst_walls.max(error);
        }
    }
    println!(
        "furnace with a two-sided sheet: {} shots, worst radiosity error: sheet {:.4} %, walls {:.4} %",
        s.stats.shots,
        100.0 * worst_sheet,
        100.0 * worst_walls
    );
    // The 0.72 × 0.6 m sheet at 0.125 m: 6 × 5 elements, 7 × 6 vertices a side.
    assert_eq!(sheet_vertices, [42, 42]);
    assert!(worst_sheet < 0.005, "sheet: worst {worst_sheet}");
    assert!(worst_walls < 0.02, "walls: worst {worst_walls}");
}

/// The reference (its own paths and ray casting) agrees with the solver on
/// both sides of a two-sided sheet between two lamps in a grey room, at
/// points on each side. Bound 4σ of the reference's noise plus 5 % of its
/// value for the solver's own error: the bottom side's light is all
/// indirect, and the solver's indirect deficit on the Cornell box at 25 mm
/// is 0.2–4.1 % (± 1.3–3.2 %) of the indirect part (docs/accuracy-tables.md,
/// "The solver's indirect deficit"; 2.2–4.4 % when this was written): a
/// measured allowance, not a derived one; the lit side's direct part is exact per cell
/// (under 1e-4, `each_side_of_a_sheet_…` above).
#[test]
fn the_reference_agrees_with_the_solver_on_both_sides_of_a_sheet() {
    let scene = scene(
        r#"(
        materials: {
            "grey": (reflectance: (0.5, 0.5, 0.5)),
            "paper": (reflectance: (0.6, 0.6, 0.6), two_sided: true),
            "lamp": (reflectance: (0, 0, 0), emission: (10, 10, 10)),
        },
        objects: [
            (name: "room", shape: Box(min: (-1, -1, -1), max: (2, 1, 2), inward: true), material: "grey"),
            (name: "sheet", material: "paper", shape: Quad([(0, 0, 0), (0, 0, 1), (1, 0, 1), (1, 0, 0)])),
            (name: "top", material: "lamp",
             shape: Quad([(0.25, 0.999, 0.25), (0.75, 0.999, 0.25), (0.75, 0.999, 0.75), (0.25, 0.999, 0.75)])),
        ],
        camera: (eye: (0.5, 0.5, -0.9), target: (0.5, 0, 0.5), fov_y_degrees: 60, width: 32, height: 32),
        mesh: (element_size: 0.1, meshing: Uniform),
        solver: (residual: 1e-4),
    )"#,
    );
    let (mesh, s) = solved(&scene);
    let reference = Reference::new(&mesh, 7);
    let mut checked = 0;
    for (x, z) in [(0.5f32, 0.5f32), (0.2, 0.7)] {
        for n in [Vec3::Y, Vec3::NEG_Y] {
            let p = Vec3::new(x, 0.0, z);
            let piece = crate::support::piece_at(&mesh, p, n, 1e-3);
            let patch = mesh.pieces[piece as usize].patch;
            let ours = diffusor::meter::irradiance_at(&mesh, &s, piece, p).x as f64;
            let est = reference.irradiance(p, n, Some(patch), 4096, checked as u64);
            let (value, sigma) = (est.value().x as f64, est.error().x as f64);
            let bound = 4.0 * sigma + 0.05 * value;
            println!(
                "({x}, 0, {z}) facing {n}: solver {ours:.4}, reference {value:.4} ± {sigma:.4}"
            );
            assert!(value > 0.0, "the side facing {n} is lit");
            assert!((ours - value).abs() < bound, "{ours} vs {value} ± {sigma}");
            checked += 1;
        }
    }
    assert_eq!(checked, 4);
}

/// A 1 m sheet at y = 0 lit from below by a lamp 0.5 m under it, seen from
/// 0.4 m below (between the lamp and the sheet, looking up): the camera sees
/// only the sheet's underside. `paper` is the sheet's material, `quad` its
/// corners.
fn sheet_seen_from_below(paper: &str, quad: &str) -> Scene {
    scene(&format!(
        r#"(
        materials: {{
            "paper": {paper},
            "lamp": (reflectance: (0, 0, 0), emission: (1, 2, 10)),
        }},
        objects: [
            (name: "sheet", material: "paper", shape: Quad({quad})),
            (name: "lamp", material: "lamp",
             shape: Quad([(0, -0.5, 0), (0, -0.5, 1), (1, -0.5, 1), (1, -0.5, 0)])),
        ],
        camera: (eye: (0.5, -0.4, 0.5), target: (0.5, 0, 0.5), up: (0, 0, 1), fov_y_degrees: 60, width: 32, height: 32),
        mesh: (element_size: 0.125, meshing: Uniform),
        // In free space facing the lamp: the one-sided sheet's view shows no
        // front for the automatic grid to meter, and nothing lit.
        metering: (diffusors: [(position: (0.5, -0.3, 0.5), facing: Direction((0, -1, 0)))]),
        solver: (residual: 1e-6),
    )"#
    ))
}

const FACING_UP: &str = "[(0, 0, 0), (0, 0, 1), (1, 0, 1), (1, 0, 0)]";

/// Seen from its back, a two-sided sheet shows the back's own radiance: the
/// pixel through which the camera looks at a point shows ρ·E/π of the
/// underside there, read from the solution. One sample per pixel at its
/// centre, so the pixel is the perspective-correct interpolant at exactly the
/// point its centre ray meets: tolerance 1e-4 relative, f32 rounding of the
/// projection and the interpolation. The same sheet one-sided (its front up,
/// away from the camera and the lamp) shows black there, and the view warns
/// that it shows back faces, naming the sheet; the two-sided one does not.
#[test]
fn the_view_shows_a_two_sided_sheets_back_and_warns_of_a_one_sided_back() {
    let options = diffusor::pipeline::RenderOptions {
        samples: diffusor::view::Samples::ONE,
        ..Default::default()
    };
    let render = |scene: &Scene| {
        diffusor::pipeline::solve(scene, |_| true)
            .unwrap()
            .render_with(scene, &options)
            .unwrap()
    };
    let two = sheet_seen_from_below(PAPER, FACING_UP);
    let r = render(&two);
    let camera = &two.camera;
    let mut checked = 0;
    for (px, py) in [(16u32, 16u32), (5, 9), (27, 20)] {
        let dir = camera.ray_direction(px as f32 + 0.5, py as f32 + 0.5);
        let t = -camera.eye.y / dir.y;
        let hit = camera.eye + t * dir;
        let piece = crate::support::piece_at(&r.mesh, hit, Vec3::NEG_Y, 1e-4);
        assert_eq!(
            r.mesh.patches[r.mesh.pieces[piece as usize].patch as usize].side,
            Side::Back
        );
        let e = diffusor::meter::irradiance_at(&r.mesh, &r.solution, piece, hit);
        let want = Vec3::new(0.6, 0.5, 0.4) * e / std::f32::consts::PI;
        let got = r.image.pixels[(py * camera.width + px) as usize];
        assert!(want.min_element() > 0.0);
        assert!(
            ((got - want) / want).abs().max_element() < 1e-4,
            "pixel ({px}, {py}): {got} vs {want}"
        );
        checked += 1;
    }
    assert_eq!(checked, 3);
    assert!(
        r.image.back_samples.is_empty(),
        "{:?}",
        r.image.back_samples
    );
    assert!(
        !r.metering.warnings.iter().any(|w| w.contains("back faces")),
        "{:?}",
        r.metering.warnings
    );

    let one = sheet_seen_from_below(ONE_SIDED_PAPER, FACING_UP);
    let r = render(&one);
    assert_eq!(
        r.image.pixels[(16 * one.camera.width + 16) as usize],
        Vec3::ZERO
    );
    let warning = r
        .metering
        .warnings
        .iter()
        .find(|w| w.contains("of the view shows back faces of one-sided surfaces"))
        .unwrap_or_else(|| panic!("no back-face warning: {:?}", r.metering.warnings));
    println!("{warning}");
    // The sheet fills the view: every sample shows its back.
    assert!(warning.starts_with("100 % of the view"), "{warning}");
    assert!(warning.contains("(object 'sheet')"), "{warning}");
    assert!(warning.contains("two_sided: true"), "{warning}");
}

/// A closed box seen from inside: wound inwards, the view shows no back
/// faces and does not warn; wound outwards (a room modelled as a block), it
/// shows nothing but back faces and warns, naming the box.
#[test]
fn a_room_wound_the_wrong_way_warns_and_one_wound_right_does_not() {
    let mut checked = 0;
    for inward in [true, false] {
        let scene = scene(&format!(
            r#"(
            materials: {{
                "grey": (reflectance: (0.5, 0.5, 0.5)),
                "lamp": (reflectance: (0, 0, 0), emission: (10, 10, 10)),
            }},
            objects: [
                (name: "room", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: {inward}), material: "grey"),
                (name: "lamp", material: "lamp",
                 shape: Quad([(0.4, 0.6, 0.4), (0.6, 0.6, 0.4), (0.6, 0.6, 0.6), (0.4, 0.6, 0.6)])),
            ],
            camera: (eye: (0.5, 0.3, 0.05), target: (0.5, 0.3, 1), fov_y_degrees: 60, width: 32, height: 32),
            mesh: (element_size: 0.25, meshing: Uniform),
            // In free space facing the lamp: the room wound outwards shows no
            // front for the automatic grid to meter, and nothing lit.
            metering: (diffusors: [(position: (0.5, 0.3, 0.5), facing: Direction((0, 1, 0)))]),
        )"#
        ));
        let r = diffusor::pipeline::render(&scene, |_| true).unwrap();
        let warned: Vec<&String> = r
            .metering
            .warnings
            .iter()
            .filter(|w| w.contains("back faces"))
            .collect();
        let back: usize = r.image.back_samples.iter().map(|&(_, n)| n).sum();
        println!(
            "inward {inward}: {back} of {} samples show back faces; {warned:?}",
            r.image.surface_samples()
        );
        if inward {
            assert_eq!(back, 0);
            assert!(warned.is_empty(), "{warned:?}");
        } else {
            assert_eq!(warned.len(), 1, "{:?}", r.metering.warnings);
            assert!(warned[0].contains("(object 'room')"), "{}", warned[0]);
        }
        checked += 1;
    }
    assert_eq!(checked, 2);
}
