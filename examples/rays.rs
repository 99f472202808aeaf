//! Exports the BVH's triangles and benchmark ray sets to a binary file, and times
//! diffusor's ray caster on the rays of such a file, single-threaded; see
//! `benches/embree_compare.py`, which runs both and Embree on the same file.
//!
//! ```text
//! cargo run --release --example rays -- export cornell|room FILE [RAYS]
//! cargo run --release --example rays -- time cornell|room FILE [REPEATS]
//! ```
//!
//! File layout (little endian): b"DFRAYS01", u32 triangle count, then per
//! triangle 9 f32 (v0, v1, v2); u32 set count, then per set: u32 name length,
//! the name (UTF-8), u8 kind (0 closest hit, 1 occluded), u32 ray count, then per
//! ray 7 f32 (origin, unit direction, t_max; t_min is 0) and 2 u32 (the patches
//! an occlusion query ignores, u32::MAX for none).

#[path = "../benches/support/mod.rs"]
mod support;

use diffusor::mesh::Mesh;
use diffusor::ray_caster::RayCaster;
use glam::Vec3;
use std::io::{Read, Write};
use std::time::Instant;
use support::RaySpec;

struct RaySet {
    name: String,
    occlusion: bool,
    rays: Vec<RaySpec>,
}

fn scene(name: &str) -> diffusor::scene::Scene {
    match name {
        "cornell" => support::cornell(None),
        "room" => support::big_room(128, 67_000),
        other => panic!("unknown scene {other}: cornell or room"),
    }
}

fn bounds(name: &str, s: &diffusor::scene::Scene) -> (Vec3, Vec3) {
    if name == "room" {
        (Vec3::ZERO, support::ROOM)
    } else {
        s.bounds()
    }
}

fn export(name: &str, path: &str, n: usize) {
    let s = scene(name);
    let mesh = Mesh::build(&s, s.element_size).unwrap();
    let caster = RayCaster::new(&mesh);
    let (lo, hi) = bounds(name, &s);
    let sets = [
        RaySet {
            name: "random closest hit".into(),
            occlusion: false,
            rays: support::random_rays(lo, hi, n, 1),
        },
        RaySet {
            name: "random segments occluded".into(),
            occlusion: true,
            rays: support::random_segments(lo, hi, n, 2),
        },
        RaySet {
            name: "solver shadow rays occluded".into(),
            occlusion: true,
            rays: support::shadow_rays(&mesh, s.solver.shooter_cells, n),
        },
    ];
    let mut out = Vec::new();
    out.extend_from_slice(b"DFRAYS01");
    let tris: Vec<[Vec3; 3]> = caster.triangles().collect();
    out.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in &tris {
        for v in t {
            for c in v.to_array() {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    out.extend_from_slice(&(sets.len() as u32).to_le_bytes());
    for set in &sets {
        out.extend_from_slice(&(set.name.len() as u32).to_le_bytes());
        out.extend_from_slice(set.name.as_bytes());
        out.push(set.occlusion as u8);
        out.extend_from_slice(&(set.rays.len() as u32).to_le_bytes());
        for r in &set.rays {
            for c in r
                .origin
                .to_array()
                .into_iter()
                .chain(r.direction.to_array())
            {
                out.extend_from_slice(&c.to_le_bytes());
            }
            out.extend_from_slice(&r.t_max.to_le_bytes());
            for i in r.ignore {
                out.extend_from_slice(&i.to_le_bytes());
            }
        }
    }
    std::fs::File::create(path)
        .and_then(|mut f| f.write_all(&out))
        .unwrap();
    eprintln!(
        "{name}: {} triangles, {} ray sets, {} bytes -> {path}",
        tris.len(),
        sets.len(),
        out.len()
    );
}

fn read(path: &str) -> Vec<RaySet> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .unwrap();
    assert_eq!(&bytes[..8], b"DFRAYS01");
    let mut at = 8;
    let u32_ = |at: &mut usize| {
        let v = u32::from_le_bytes(bytes[*at..*at + 4].try_into().unwrap());
        *at += 4;
        v
    };
    let tris = u32_(&mut at) as usize;
    at += tris * 36;
    let count = u32_(&mut at);
    let mut sets = Vec::new();
    for _ in 0..count {
        let len = u32_(&mut at) as usize;
        let name = String::from_utf8(bytes[at..at + len].to_vec()).unwrap();
        at += len;
        let occlusion = bytes[at] == 1;
        at += 1;
        let n = u32_(&mut at) as usize;
        let mut rays = Vec::with_capacity(n);
        for _ in 0..n {
            let f: Vec<f32> = (0..7).map(|_| f32::from_bits(u32_(&mut at))).collect();
            let ignore = [u32_(&mut at), u32_(&mut at)];
            rays.push(RaySpec {
                origin: Vec3::new(f[0], f[1], f[2]),
                direction: Vec3::new(f[3], f[4], f[5]),
                t_max: f[6],
                ignore,
            });
        }
        sets.push(RaySet {
            name,
            occlusion,
            rays,
        });
    }
    sets
}

fn time(name: &str, path: &str, repeats: usize) {
    let s = scene(name);
    let mesh = Mesh::build(&s, s.element_size).unwrap();
    let caster = RayCaster::new(&mesh);
    let sets = read(path);
    let mut results = Vec::new();
    for set in &sets {
        let mut times = Vec::new();
        let mut hits = 0;
        for _ in 0..repeats {
            let t = Instant::now();
            hits = if set.occlusion {
                set.rays
                    .iter()
                    .filter(|r| caster.occluded_ray(r.origin, r.direction, r.t_max, r.ignore))
                    .count()
            } else {
                set.rays
                    .iter()
                    .filter(|r| {
                        caster
                            .closest_hit(r.origin, r.direction, 0.0, r.t_max)
                            .is_some()
                    })
                    .count()
            };
            times.push(t.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        results.push(format!(
            "{{\"name\": \"{}\", \"rays\": {}, \"hits\": {hits}, \"median_seconds\": {median}, \"rays_per_second\": {}}}",
            set.name,
            set.rays.len(),
            set.rays.len() as f64 / median
        ));
    }
    println!("[{}]", results.join(", "));
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize| args.get(i).map(String::as_str);
    match (arg(0), arg(1), arg(2)) {
        (Some("export"), Some(scene), Some(path)) => {
            export(scene, path, arg(3).map_or(200_000, |n| n.parse().unwrap()))
        }
        (Some("time"), Some(scene), Some(path)) => {
            time(scene, path, arg(3).map_or(5, |n| n.parse().unwrap()))
        }
        _ => eprintln!("usage: rays export|time cornell|room FILE [RAYS|REPEATS]"),
    }
}
