//! Shared by the benches and `examples/rays.rs`: the generated ~1 M-triangle scene
//! and the ray sets (random rays, random segments, the solver's shadow rays).
//!
//! Nothing big is committed: the scene is generated in code, deterministically
//! (counter-based hashes from `diffusor::random`).
#![allow(dead_code)]

use diffusor::camera::Camera;
use diffusor::form_factor::{Shot, receiver_point};
use diffusor::mesh::Mesh;
use diffusor::random;
use diffusor::scene::{Face, Material, Scene, SceneObject};
use diffusor::scene::{MeteringSettings, SolverSettings};
use glam::Vec3;
use std::fmt::Write;
use std::path::PathBuf;

/// The Cornell box scene file.
pub fn cornell_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.ron")
}

/// The Cornell box at the solver's defaults (`--solver-defaults`, not the
/// scene file's own route) with element size `size` (metres; default the
/// 25 mm the file held when the benches' figures were first measured).
pub fn cornell(size: Option<f32>) -> Scene {
    let overrides = diffusor::scene::Overrides::solver_defaults_at(size.unwrap_or(0.025));
    Scene::load_with(&cornell_path(), &overrides).expect("scenes/cornell-box.ron loads")
}

/// A quad `[p00, p10, p11, p01]` cut into `n × n` quads with the same winding.
fn grid(corners: [Vec3; 4], n: u32, material: usize, out: &mut Vec<Face>) {
    let [p00, p10, p11, p01] = corners;
    let at = |i: u32, j: u32| {
        let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
        (1.0 - v) * ((1.0 - u) * p00 + u * p10) + v * ((1.0 - u) * p01 + u * p11)
    };
    for j in 0..n {
        for i in 0..n {
            out.push(Face {
                vertices: vec![at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)],
                material,
            });
        }
    }
}

/// Six outward faces of an axis-aligned box.
fn cube(lo: Vec3, hi: Vec3, material: usize, out: &mut Vec<Face>) {
    let c = |x: bool, y: bool, z: bool| {
        Vec3::new(
            if x { hi.x } else { lo.x },
            if y { hi.y } else { lo.y },
            if z { hi.z } else { lo.z },
        )
    };
    let (f, t) = (false, true);
    for q in [
        [c(f, f, f), c(f, f, t), c(f, t, t), c(f, t, f)],
        [c(t, f, f), c(t, t, f), c(t, t, t), c(t, f, t)],
        [c(f, f, f), c(t, f, f), c(t, f, t), c(f, f, t)],
        [c(f, t, f), c(f, t, t), c(t, t, t), c(t, t, f)],
        [c(f, f, f), c(f, t, f), c(t, t, f), c(t, f, f)],
        [c(f, f, t), c(t, f, t), c(t, t, t), c(f, t, t)],
    ] {
        out.push(Face {
            vertices: q.to_vec(),
            material,
        });
    }
}

/// Room size, metres.
pub const ROOM: Vec3 = Vec3::new(10.0, 3.0, 10.0);

/// A 10 × 3 × 10 m room whose six walls are each cut into `wall_cuts²` quads, a
/// 1 × 1 m light in the ceiling and `objects` small boxes (5–20 cm) scattered
/// through it. Each quad becomes two BVH triangles, so
/// `big_room(128, 67_000)` has 6·128²·2 + 2 + 67 000·12 = 1 000 610 triangles.
pub fn big_room(wall_cuts: u32, objects: u32) -> Scene {
    let materials = vec![
        Material {
            name: "wall".into(),
            reflectance: Vec3::splat(0.6),
            emission: Vec3::ZERO,
            two_sided: false,
        },
        Material {
            name: "light".into(),
            reflectance: Vec3::splat(0.5),
            emission: Vec3::splat(20.0),
            two_sided: false,
        },
        Material {
            name: "clutter".into(),
            reflectance: Vec3::new(0.5, 0.4, 0.3),
            emission: Vec3::ZERO,
            two_sided: false,
        },
    ];
    let (lo, hi) = (Vec3::ZERO, ROOM);
    let c = |x: bool, y: bool, z: bool| {
        Vec3::new(
            if x { hi.x } else { lo.x },
            if y { hi.y } else { lo.y },
            if z { hi.z } else { lo.z },
        )
    };
    let (f, t) = (false, true);
    let mut walls = Vec::new();
    // Inward-facing walls (the outward winding reversed).
    for q in [
        [c(f, t, f), c(f, t, t), c(f, f, t), c(f, f, f)],
        [c(t, f, t), c(t, t, t), c(t, t, f), c(t, f, f)],
        [c(f, f, t), c(t, f, t), c(t, f, f), c(f, f, f)],
        [c(t, t, f), c(t, t, t), c(f, t, t), c(f, t, f)],
        [c(t, f, f), c(t, t, f), c(f, t, f), c(f, f, f)],
        [c(f, t, t), c(t, t, t), c(t, f, t), c(f, f, t)],
    ] {
        grid(q, wall_cuts, 0, &mut walls);
    }
    // The light, 1 mm below the ceiling, facing down.
    let y = ROOM.y - 0.001;
    let light = vec![Face {
        vertices: vec![
            Vec3::new(4.5, y, 4.5),
            Vec3::new(5.5, y, 4.5),
            Vec3::new(5.5, y, 5.5),
            Vec3::new(4.5, y, 5.5),
        ],
        material: 1,
    }];
    let mut clutter = Vec::new();
    for k in 0..objects as u64 {
        let h = |i: u64| random::unit_f32(random::hash(0xC1u64, &[k, i]));
        let size = 0.05 + 0.15 * h(0);
        let half = Vec3::new(size, size * (0.5 + h(1)), size * (0.5 + h(2))) * 0.5;
        let room = ROOM - 2.0 * half - 0.02;
        let centre = Vec3::splat(0.01) + half + Vec3::new(h(3), h(4) * 0.8, h(5)) * room;
        cube(centre - half, centre + half, 2, &mut clutter);
    }
    let objects = vec![
        SceneObject {
            name: "walls".into(),
            faces: walls,
            two_sided: false,
            mesh_name: None,
        },
        SceneObject {
            name: "light".into(),
            faces: light,
            two_sided: false,
            mesh_name: None,
        },
        SceneObject {
            name: "clutter".into(),
            faces: clutter,
            two_sided: false,
            mesh_name: None,
        },
    ];
    Scene {
        source: PathBuf::from("<generated big room>"),
        materials,
        objects,
        camera: Camera::framing(lo, hi, 256, 256).expect("a valid camera"),
        // One element per quad: the walls' quads are 7.8 cm, the boxes' faces ≤ 20 cm.
        element_size: 1.0,
        meshing: diffusor::scene::Meshing::checked(
            &Default::default(),
            (hi - lo).length(),
            diffusor::scene::Output::View,
            &Default::default(),
        )
        .expect("default meshing settings are valid"),
        solver: SolverSettings::default(),
        metering: MeteringSettings::default(),
        shading: Default::default(),
        warnings: Vec::new(),
        punctual_lights: Vec::new(),
        point_lights: Vec::new(),
        units: Default::default(),
        grids: Vec::new(),
        sky: None,
        light_groups: Default::default(),
    }
}

/// A ray as the caster sees it: origin, unit direction, far distance.
#[derive(Clone, Copy, Debug)]
pub struct RaySpec {
    /// Origin, metres.
    pub origin: Vec3,
    /// Unit direction.
    pub direction: Vec3,
    /// Far end of the interval (the near end is 0).
    pub t_max: f32,
    /// Patches an occlusion query ignores (`u32::MAX` for none).
    pub ignore: [u32; 2],
}

/// A uniformly random unit vector.
fn direction(h: u64) -> Vec3 {
    let (a, b) = (random::unit_f32(h), random::unit_f32(random::mix(h)));
    let z = 1.0 - 2.0 * a;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * b;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// `n` rays from uniform points in the box [lo, hi] in uniform directions,
/// unbounded: the incoherent closest-hit workload.
pub fn random_rays(lo: Vec3, hi: Vec3, n: usize, seed: u64) -> Vec<RaySpec> {
    (0..n as u64)
        .map(|i| {
            let h = random::hash(seed, &[i]);
            let p = Vec3::new(
                random::unit_f32(random::mix(h ^ 1)),
                random::unit_f32(random::mix(h ^ 2)),
                random::unit_f32(random::mix(h ^ 3)),
            );
            RaySpec {
                origin: lo + p * (hi - lo),
                direction: direction(random::mix(h ^ 4)),
                t_max: f32::INFINITY,
                ignore: [u32::MAX; 2],
            }
        })
        .collect()
}

/// `n` segments between two uniform points of the box [lo, hi]: the incoherent
/// any-hit workload.
pub fn random_segments(lo: Vec3, hi: Vec3, n: usize, seed: u64) -> Vec<RaySpec> {
    (0..n as u64)
        .map(|i| {
            let h = random::hash(seed, &[i]);
            let u = |k: u64| random::unit_f32(random::mix(h ^ k));
            let a = lo + Vec3::new(u(1), u(2), u(3)) * (hi - lo);
            let b = lo + Vec3::new(u(4), u(5), u(6)) * (hi - lo);
            segment(a, b, [u32::MAX; 2])
        })
        .collect()
}

/// The ray [`diffusor::ray_caster::RayCaster::occluded`] casts for a segment.
pub fn segment(from: Vec3, to: Vec3, ignore: [u32; 2]) -> RaySpec {
    let d = to - from;
    let len = d.length();
    RaySpec {
        origin: from,
        direction: d / len,
        t_max: len * (1.0 - 1e-5),
        ignore,
    }
}

/// The solver's own shadow rays for the first shot (the brightest emitter, its
/// emission unshot): from every receiver point that faces the shooter to every
/// source cell's sample, in the order the estimator casts them (receiver-major).
/// Near-field sub-cells are left out, so this is slightly fewer rays than the
/// shot casts. At most `limit` rays.
pub fn shadow_rays(mesh: &Mesh, cells: usize, limit: usize) -> Vec<RaySpec> {
    let light = (0..mesh.patches.len())
        .max_by(|&a, &b| {
            let p = |i: usize| mesh.patches[i].emission.element_sum() * mesh.patches[i].area;
            p(a).total_cmp(&p(b))
        })
        .unwrap() as u32;
    let unshot = vec![Vec3::ZERO; mesh.vertices.len()];
    let shot = Shot::new(
        mesh,
        light,
        &unshot,
        &[],
        true,
        cells,
        Default::default(),
        1,
    );
    let mut rays = Vec::new();
    for v in 0..mesh.vertices.len() {
        let piece = &mesh.pieces[mesh.vertices[v].piece as usize];
        if piece.patch == light {
            continue;
        }
        let (x, n) = receiver_point(mesh, v);
        for cell in &shot.cells {
            let source_normal = mesh.pieces[cell.piece as usize].normal;
            let d = cell.sample - x;
            if source_normal.dot(-d) <= 0.0 || n.dot(d) <= 0.0 {
                continue;
            }
            rays.push(segment(x, cell.sample, [piece.patch, light]));
            if rays.len() == limit {
                return rays;
            }
        }
    }
    rays
}

/// Room size (x, y, z) and the wall between rooms, metres.
const OFFICE: [f32; 3] = [4.0, 2.8, 5.0];
const OFFICE_WALL: f32 = 0.2;

/// The RON scene of a generated office building: `rooms` sealed rooms
/// (4 × 2.8 × 5 m, 0.2 m walls between them, on a square grid), each with two
/// luminaires, a desk and a two-sided partition, meshed uniformly at `size`
/// (m), solved to `residual` or `max_shots` (`examples/building.rs`).
pub fn building(rooms: usize, size: f32, residual: f64, max_shots: usize) -> String {
    let columns = (rooms as f64).sqrt().ceil() as usize;
    let [w, h, d] = OFFICE;
    let mut objects = String::new();
    for r in 0..rooms {
        let (x, z) = (
            (r % columns) as f32 * (w + OFFICE_WALL),
            (r / columns) as f32 * (d + OFFICE_WALL),
        );
        let quad = |name: &str, c: [[f32; 3]; 4], material: &str| {
            let c = c.map(|p| format!("({}, {}, {})", p[0] + x, p[1], p[2] + z));
            format!(
                "(name: \"{name} {r}\", shape: Quad([{}]), material: \"{material}\"),\n",
                c.join(", ")
            )
        };
        let _ = writeln!(
            objects,
            "(name: \"room {r}\", shape: Box(min: ({x}, 0, {z}), max: ({}, {h}, {}), inward: true), material: \"wall\"),",
            x + w,
            z + d
        );
        // Two 1.2 × 0.6 m luminaires facing down, 5 cm under the ceiling.
        for lz in [1.5, 3.5] {
            let y = h - 0.05;
            objects += &quad(
                "luminaire",
                [
                    [1.4, y, lz - 0.3],
                    [2.6, y, lz - 0.3],
                    [2.6, y, lz + 0.3],
                    [1.4, y, lz + 0.3],
                ],
                "lamp",
            );
        }
        let _ = writeln!(
            objects,
            "(name: \"desk {r}\", shape: Box(min: ({}, 0, {}), max: ({}, 0.75, {})), material: \"desk\"),",
            x + 0.6,
            z + 1.0,
            x + 2.2,
            z + 1.8
        );
        objects += &quad(
            "partition",
            [
                [2.8, 0.0, 2.2],
                [2.8, 0.0, 3.7],
                [2.8, 1.4, 3.7],
                [2.8, 1.4, 2.2],
            ],
            "screen",
        );
    }
    format!(
        r#"(
    materials: {{
        "wall": (reflectance: (0.6, 0.58, 0.55)),
        "desk": (reflectance: (0.45, 0.35, 0.25)),
        "screen": (reflectance: (0.3, 0.4, 0.5), two_sided: true),
        "lamp": (reflectance: (0.8, 0.8, 0.8), emission: (30, 30, 30)),
    }},
    objects: [
{objects}    ],
    mesh: (element_size: {size}, meshing: Uniform),
    solver: (residual: {residual}, max_shots: {max_shots}),
)
"#
    )
}
