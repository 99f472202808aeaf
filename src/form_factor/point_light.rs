//! What a point or spot light delivers: exact direct irradiance at a point.
//!
//! A point light is a delta in position, so its shot needs no source cells:
//! at a receiver x with unit normal n, E = I(ω)·max(0, cos θ)/r² · V, where
//! ω is the unit direction from the light to x, cos θ = n·(light − x)/r and V
//! is one shadow ray from x to the light. The light lies on no patch, so the
//! ray ignores only the receiver's own patch (passed as both of the caster's
//! ignored patches). A luminaire in its near field is several such points,
//! each with its weight and its own ray ([`PointLight::for_each_source`]).

use crate::mesh::Mesh;
use crate::ray_caster::RayCaster;
use crate::scene::PointLight;
use glam::Vec3;
use rayon::prelude::*;

/// Irradiance (W·m⁻², RGB) that `light` delivers at `x` (normal `n`) on
/// patch `receiver`, and the number of shadow rays cast.
#[inline]
pub fn irradiance_at(
    light: &PointLight,
    caster: &RayCaster,
    x: Vec3,
    n: Vec3,
    receiver: u32,
) -> (Vec3, u32) {
    let mut e = Vec3::ZERO;
    let mut rays = 0;
    light.for_each_source(x, |at, weight| {
        let (d, cast) = from_source(light, at, caster, x, n, receiver);
        e += d * weight;
        rays += cast as u32;
    });
    (e, rays)
}

/// What one point source of `light`, at `at`, delivers at `x`.
#[inline]
fn from_source(
    light: &PointLight,
    at: Vec3,
    caster: &RayCaster,
    x: Vec3,
    n: Vec3,
    receiver: u32,
) -> (Vec3, bool) {
    let to_light = at - x;
    let r2 = to_light.length_squared();
    if r2.is_nan() || r2 <= 0.0 {
        return (Vec3::ZERO, false);
    }
    let r = r2.sqrt();
    let l = to_light / r;
    let cos = n.dot(l);
    if cos <= 0.0 {
        return (Vec3::ZERO, false);
    }
    let i = light.intensity_towards(-l);
    if i == Vec3::ZERO {
        return (Vec3::ZERO, false);
    }
    if caster.occluded_uncounted(x, at, receiver, receiver) {
        return (Vec3::ZERO, true);
    }
    (i * (cos / r2), true)
}

/// Irradiance at a surface point `p` of `piece` from the lights of
/// `mesh.point_lights[..count]`, read at its [`Mesh::evaluation_point`] as
/// a vertex there would be, and the rays cast.
pub fn gathered_at(
    mesh: &Mesh,
    caster: &RayCaster,
    count: usize,
    piece: u32,
    p: Vec3,
) -> (Vec3, u64) {
    let pc = &mesh.pieces[piece as usize];
    let x = mesh.evaluation_point(piece, p);
    let mut e = Vec3::ZERO;
    let mut rays = 0;
    for light in &mesh.point_lights[..count] {
        let (d, cast) = irradiance_at(light, caster, x, pc.normal, pc.patch);
        e += d;
        rays += cast as u64;
    }
    (e, rays)
}

/// Writes into `out[v]` the irradiance `light` delivers to every vertex v of
/// `mesh`; counts its rays on `caster`.
pub fn distribute(light: &PointLight, mesh: &Mesh, caster: &RayCaster, out: &mut [Vec3]) {
    // Receivers an enclosure seals off from the light get nothing, without
    // a ray (`mesh::enclosure`: only what every ray would find occluded).
    let regions = mesh.enclosures.point(light.position);
    let rays: u64 = out
        .par_iter_mut()
        .enumerate()
        .map(|(v, o)| {
            let vertex = &mesh.vertices[v];
            if !mesh.enclosures.reaches(&regions, vertex.piece as usize) {
                *o = Vec3::ZERO;
                return 0;
            }
            let pc = &mesh.pieces[vertex.piece as usize];
            let x = mesh.evaluation_point(vertex.piece, vertex.position);
            let (e, cast) = irradiance_at(light, caster, x, pc.normal, pc.patch);
            *o = e;
            cast as u64
        })
        .sum();
    caster.count_rays(rays);
}
