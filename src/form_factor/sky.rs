//! What the sky delivers: direct sky irradiance at a point, by stratified
//! cosine-weighted rays.
//!
//! At a receiver x with unit normal n, E_sky(x) = ∫ L_sky(ω)·V(x, ω)·cos θ dω
//! over the hemisphere about n, V = 1 when the ray from x along ω meets no
//! surface (other than x's own planar patch, which cannot block it). With
//! directions of density cos θ/π, E_sky = π·mean(L_sky(ω)·V): an unoccluded
//! receiver under a uniform sky gets exactly π·L, whatever the ray count.
//!
//! The ray set is `side × side` strata of the unit square warped by
//! [`cosine_hemisphere`], `side = ⌈√rays⌉`, one jittered sample per stratum.
//! Its noise comes from the strata that the visibility boundary (or the
//! overcast sky's horizon) crosses: a stratum's sample lies within the range
//! r_k of L·V over it, so its variance is at most r_k²/4, and the strata are
//! independent: σ(E_sky) ≤ (π/side²)·√(Σ r_k²/4). About c·side strata are
//! crossed (c of order the boundary's length in the unit square), so σ falls
//! as side^(−3/2) = rays^(−3/4). `tests/accuracy/sky.rs` evaluates the bound
//! and holds every sky comparison to 4 σ of it;
//! `the_default_sky_rays_noise_is_within_its_bound` measures σ at the
//! default 256 rays (docs/scene-format.md gives the figures).
//!
//! The jitter of a point is a hash of (seed, piece, the point's coordinates'
//! bits): a vertex gets the same rays whichever thread shoots it, and a vertex
//! that a refinement adds, re-gathered at its node, gets what a solve on the
//! refined mesh would have given it.

use crate::mesh::Mesh;
use crate::random;
use crate::ray_caster::RayCaster;
use crate::sampling::{Frame, cosine_hemisphere};
use crate::scene::Sky;
use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::PI;

/// Mixed into every sky ray's key, so that no other sampler shares them.
const SKY_STREAM: u64 = 0x534b_5952;

/// The strata per side for a requested ray count: ⌈√rays⌉, at least 1.
pub fn strata_side(rays: usize) -> u32 {
    ((rays.max(1) as f64).sqrt().ceil() as u32).max(1)
}

/// The key of the sky rays at surface point `p` of `piece` (a vertex's
/// position, or any point a gather asks about).
pub fn point_key(seed: u64, piece: u32, p: Vec3) -> u64 {
    random::hash(
        seed,
        &[
            SKY_STREAM,
            piece as u64,
            p.x.to_bits() as u64,
            p.y.to_bits() as u64,
            p.z.to_bits() as u64,
        ],
    )
}

/// Direct sky irradiance (W·m⁻², RGB) at `x` with unit normal `n` on patch
/// `own` (`u32::MAX` for a point on no patch) from `side²` rays keyed by
/// `key`; also returns the rays cast (not counted on the caster).
pub fn irradiance_at(
    sky: &Sky,
    caster: &RayCaster,
    x: Vec3,
    n: Vec3,
    own: u32,
    side: u32,
    key: u64,
) -> (Vec3, u64) {
    let frame = Frame::projected_axis(n);
    let mut sum = Vec3::ZERO;
    let mut rays = 0;
    for j in 0..side {
        for i in 0..side {
            let (a, b) = random::unit_pair(key, &[(j * side + i) as u64]);
            let (u1, u2) = ((i as f32 + a) / side as f32, (j as f32 + b) / side as f32);
            let dir = frame.to_world(cosine_hemisphere(u1, u2)).normalize();
            let l = sky.radiance(dir);
            // A direction the sky is dark in needs no ray.
            if l == Vec3::ZERO {
                continue;
            }
            rays += 1;
            if !caster.occluded_ray_uncounted(x, dir, f32::INFINITY, [own, own]) {
                sum += l;
            }
        }
    }
    (sum * (PI / (side * side) as f32), rays)
}

/// Sky irradiance at surface point `p` of `piece`, read at its
/// [`Mesh::evaluation_point`] as a vertex there would be, and the rays cast
/// (zero without a sky).
pub fn gathered_at(
    mesh: &Mesh,
    caster: &RayCaster,
    sky: Option<&Sky>,
    side: u32,
    seed: u64,
    piece: u32,
    p: Vec3,
) -> (Vec3, u64) {
    let Some(sky) = sky else {
        return (Vec3::ZERO, 0);
    };
    let pc = &mesh.pieces[piece as usize];
    let x = mesh.evaluation_point(piece, p);
    irradiance_at(
        sky,
        caster,
        x,
        pc.normal,
        pc.patch,
        side,
        point_key(seed, piece, p),
    )
}

/// Writes into `out[v]` the direct sky irradiance of every vertex v of
/// `mesh` from `side²` rays each; counts the rays on `caster`.
pub fn distribute(
    sky: &Sky,
    mesh: &Mesh,
    caster: &RayCaster,
    side: u32,
    seed: u64,
    out: &mut [Vec3],
) {
    let rays: u64 = out
        .par_iter_mut()
        .enumerate()
        .map(|(v, o)| {
            let vertex = &mesh.vertices[v];
            let (e, rays) = gathered_at(
                mesh,
                caster,
                Some(sky),
                side,
                seed,
                vertex.piece,
                vertex.position,
            );
            *o = e;
            rays
        })
        .sum();
    caster.count_rays(rays);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::scene;

    /// One 1 m² quad at y = 0 facing up, nothing else.
    fn open_plane() -> (Mesh, RayCaster) {
        let s = scene(
            r#"(
            materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
            objects: [(name: "floor", shape: Quad([(0,0,0), (0,0,1), (1,0,1), (1,0,0)]), material: "m")],
        )"#,
        );
        let mesh = Mesh::build(&s, 0.5).unwrap();
        let caster = RayCaster::new(&mesh);
        (mesh, caster)
    }

    #[test]
    fn the_ray_count_rounds_up_to_a_square() {
        let sides: Vec<u32> = [0, 1, 2, 4, 5, 256, 257].map(strata_side).to_vec();
        assert_eq!(sides, [1, 1, 2, 2, 3, 16, 17]);
    }

    /// Every ray of an unobstructed upward plane escapes: π·L exactly (one
    /// f32 rounding of the sum × π/N), whatever the ray count; facing down
    /// under the overcast sky, every direction is below the horizon: no ray
    /// is cast and nothing arrives.
    #[test]
    fn an_open_plane_gets_pi_l_and_the_dark_half_costs_no_rays() {
        let (_, caster) = open_plane();
        let sky = Sky::Uniform(Vec3::new(1.0, 2.0, 3.0));
        let x = Vec3::new(0.5, 1e-6, 0.5);
        for side in [1, 3, 16] {
            let (e, rays) = irradiance_at(&sky, &caster, x, Vec3::Y, 0, side, 7);
            assert_eq!(rays, (side * side) as u64);
            let rel = ((e - PI * Vec3::new(1.0, 2.0, 3.0)) / e)
                .abs()
                .max_element();
            assert!(rel < 1e-6, "side {side}: {e}");
        }
        let overcast = Sky::CieOvercast(Vec3::ONE);
        let below = Vec3::new(0.5, -1.0, 0.5);
        let (e, rays) = irradiance_at(&overcast, &caster, below, Vec3::NEG_Y, u32::MAX, 8, 7);
        assert_eq!((e, rays), (Vec3::ZERO, 0));
    }

    /// A vertex's rays depend on its piece and position only: the shot gives
    /// every vertex what a gather at its position gives, and two vertices
    /// get different jitter.
    #[test]
    fn a_vertex_gets_what_a_gather_at_its_position_gets() {
        let (mesh, caster) = open_plane();
        let sky = Sky::CieOvercast(Vec3::ONE);
        let mut shot = vec![Vec3::ZERO; mesh.vertices.len()];
        distribute(&sky, &mesh, &caster, 4, 3, &mut shot);
        assert!(mesh.vertices.len() >= 9);
        for (v, e) in shot.iter().enumerate() {
            let vx = &mesh.vertices[v];
            let (g, _) = gathered_at(&mesh, &caster, Some(&sky), 4, 3, vx.piece, vx.position);
            assert_eq!(e.to_array(), g.to_array(), "vertex {v}");
        }
        let p = mesh.vertices[0].position;
        assert_ne!(point_key(3, 0, p), point_key(3, 0, p + Vec3::X * 1e-3));
        assert_ne!(point_key(3, 0, p), point_key(4, 0, p));
    }
}
