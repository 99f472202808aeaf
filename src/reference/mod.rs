//! An independent reference: Monte Carlo gathering of irradiance at a point.
//!
//! It shares only the geometry (the mesh's pieces, their patches' reflectance and
//! emission) and the foundations [`crate::random`] and [`crate::sampling`] with
//! the solver: it casts its rays with its own [`tracer`] (not
//! [`crate::ray_caster`]), starts its paths at its own point on a surface
//! ([`tracer::Tracer::start_point`], not the mesh's receiver placement), and
//! uses no elements, vertices, shots, form factors or interpolation, nothing from
//! `form_factor`, `solve`, `final_gather` or `meter`. So when it agrees with the
//! solver, the agreement means something.
//!
//! ## The estimator
//! Irradiance at x with unit normal n is E(x) = ∫ L(x, ω) cosθ dω. Every surface
//! is Lambertian: L_out(y) = Le(y) + ρ(y)/π · E(y). One sample is a path:
//! - at x itself and at every later path vertex y_k, **next-event estimation**:
//!   pick a point z on an emitting triangle with probability density p_A(z)
//!   (triangle chosen ∝ its power, point uniform on it), cast a shadow ray, and
//!   add β · Le(z) cosθ_y cosθ_z / (|z − y|² p_A(z));
//! - then continue by a **cosine-distributed** direction (pdf cosθ/π), so the
//!   throughput β is multiplied by exactly ρ of the surface hit (π·ρ/π);
//! - when that continuation ray meets the front of an emitter, its π·Le is the
//!   *other* estimate of the same vertex's direct light: the two are combined
//!   by **multiple importance sampling** (power heuristic on the solid-angle
//!   densities), so emission is never counted twice — each vertex's direct light
//!   is w_NEE·(NEE) + w_cos·(π Le met), with w_NEE + w_cos = 1. The probe point
//!   plays the camera's role: its own emission is not part of the irradiance it
//!   receives. MIS keeps the variance finite where an emitter touches the
//!   receiving surface (area sampling alone has a 1/r⁴ second moment there);
//! - **Russian roulette** after every bounce: survive with q = min(1, max β),
//!   then β /= q (unbiased). Paths stop on a miss, on the back of a surface
//!   (surfaces are one-sided: their back is black), or after [`MAX_BOUNCES`]
//!   bounces (the only bias: at most ρ_max^MAX_BOUNCES of the indirect part).
//! - point and spot lights ([`Mesh::point_lights`]) are deltas, which no
//!   continuation ray can meet: each path vertex adds β · I(ω) cosθ_y / r²
//!   for each light it sees (one shadow ray each), written here from the
//!   light's definition, not taken from `form_factor`.
//! - the sky ([`Mesh::sky`]): a continuation ray that meets nothing reads the
//!   sky's radiance in its direction, π·L_sky(ω) times β (the cosine density
//!   again), written from the sky's definition, not taken from `form_factor`.
//!
//! ## Determinism
//! Every random number is a pure function of (seed, point index, sample index,
//! bounce, purpose) ([`crate::random`]). Samples run in fixed blocks of
//! [`BLOCK`] in parallel; block sums are reduced in block order, so the result
//! is bit-identical for any thread count.

pub mod tracer;

use crate::mesh::Mesh;
use crate::random;
use crate::sampling::{cosine_direction, uniform_triangle};
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use serde::Serialize;
use std::f32::consts::PI;
use tracer::Tracer;

/// Path length limit (bounces after the probe point). With ρ ≤ 0.95 the
/// truncated indirect fraction is below 0.95^256 ≈ 2e-6.
pub const MAX_BOUNCES: u32 = 256;
/// Samples per parallel block.
pub const BLOCK: u32 = 256;
/// Path vertices after the first, and points in free space, are lifted off
/// their surface (along its normal) by this fraction of the scene's diagonal.
///
/// This is the reference's own constant, not [`crate::mesh::RECEIVER_LIFT`],
/// on purpose: an oracle should not share the solver's placement of its
/// receivers, so that a change there cannot move both sides alike and hide. The
/// value happens to be the same scale. A path's start on a surface is also the
/// reference's own ([`Tracer::start_point`]: lifted by this and moved
/// [`tracer::START_INSET`] towards the inside of its patch).
pub const LIFT: f32 = 1e-6;

/// An emitting triangle, for next-event estimation.
#[derive(Clone, Copy, Debug)]
struct EmitterTriangle {
    corners: [Vec3; 3],
    normal: Vec3,
    emission: Vec3,
    patch: u32,
    area: f32,
    /// Probability of choosing this triangle.
    probability: f32,
}

/// An irradiance estimate with its standard error.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Estimate {
    /// Irradiance E, W·m⁻² per channel.
    pub irradiance: [f64; 3],
    /// Standard error of the mean, W·m⁻² per channel.
    pub std_error: [f64; 3],
    /// Paths traced.
    pub samples: u32,
}

impl Estimate {
    /// Irradiance as a `Vec3`.
    pub fn value(&self) -> Vec3 {
        DVec3::from(self.irradiance).as_vec3()
    }

    /// Standard error as a `Vec3`.
    pub fn error(&self) -> Vec3 {
        DVec3::from(self.std_error).as_vec3()
    }
}

/// The Monte Carlo gatherer over one mesh.
pub struct Reference<'a> {
    mesh: &'a Mesh,
    tracer: Tracer,
    emitters: Vec<EmitterTriangle>,
    /// Cumulative probabilities of `emitters`.
    cdf: Vec<f32>,
    /// Σ A·(Le_r + Le_g + Le_b) over emitters: the area density of an emitter
    /// sample on a patch of emission Le is (Le_r + Le_g + Le_b) / this.
    power_weight: f64,
    seed: u64,
}

/// Purposes, mixed into the random keys so no two decisions share a number.
const NEE_CHOICE: u64 = 1;
const NEE_POINT: u64 = 2;
const BOUNCE_DIR: u64 = 3;
const ROULETTE: u64 = 4;

impl<'a> Reference<'a> {
    /// A gatherer over `mesh`; `seed` fixes every random choice. It builds its
    /// own [`Tracer`] over the mesh's pieces.
    pub fn new(mesh: &'a Mesh, seed: u64) -> Self {
        let mut emitters = Vec::new();
        for piece in &mesh.pieces {
            let patch = &mesh.patches[piece.patch as usize];
            if patch.emission.max_element() <= 0.0 {
                continue;
            }
            let [p00, p10, p11, p01] = piece.corners;
            let mut tris = vec![[p00, p10, p11]];
            if !piece.triangle {
                tris.push([p00, p11, p01]);
            }
            for corners in tris {
                let area = 0.5
                    * (corners[1] - corners[0])
                        .cross(corners[2] - corners[0])
                        .length();
                if area > 0.0 {
                    emitters.push(EmitterTriangle {
                        corners,
                        normal: piece.normal,
                        emission: patch.emission,
                        patch: piece.patch,
                        area,
                        probability: 0.0,
                    });
                }
            }
        }
        let total: f64 = emitters
            .iter()
            .map(|e| (e.area * e.emission.element_sum()) as f64)
            .sum();
        let mut cdf = Vec::with_capacity(emitters.len());
        let mut acc = 0.0f64;
        for e in &mut emitters {
            let p = (e.area * e.emission.element_sum()) as f64 / total;
            e.probability = p as f32;
            acc += p;
            cdf.push(acc as f32);
        }
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        Self {
            mesh,
            tracer: Tracer::new(mesh, LIFT),
            emitters,
            cdf,
            power_weight: total,
            seed,
        }
    }

    /// Irradiance at point `x` with normal `n` (any length) from `samples` paths.
    /// `patch` is the patch `x` lies on, if any (ignored by its shadow rays);
    /// `index` keys the random numbers, so different points get independent
    /// samples.
    pub fn irradiance(
        &self,
        x: Vec3,
        n: Vec3,
        patch: Option<u32>,
        samples: u32,
        index: u64,
    ) -> Estimate {
        let n = n.normalize();
        let samples = samples.max(2);
        let blocks = samples.div_ceil(BLOCK);
        let sums: Vec<(DVec3, DVec3)> = (0..blocks)
            .into_par_iter()
            .map(|b| {
                let mut s = DVec3::ZERO;
                let mut s2 = DVec3::ZERO;
                for k in b * BLOCK..((b + 1) * BLOCK).min(samples) {
                    let v = self.path(x, n, patch, index, k).as_dvec3();
                    s += v;
                    s2 += v * v;
                }
                (s, s2)
            })
            .collect();
        let (s, s2) = sums
            .iter()
            .fold((DVec3::ZERO, DVec3::ZERO), |(a, b), (c, d)| {
                (a + *c, b + *d)
            });
        let nf = samples as f64;
        let mean = s / nf;
        let var = ((s2 - s * s / nf) / (nf - 1.0)).max(DVec3::ZERO);
        Estimate {
            irradiance: mean.to_array(),
            std_error: (var / nf).map(f64::sqrt).to_array(),
            samples,
        }
    }

    /// One path's irradiance estimate.
    fn path(&self, x: Vec3, n: Vec3, patch: Option<u32>, index: u64, sample: u32) -> Vec3 {
        let key = |bounce: u32, purpose: u64| {
            random::hash(self.seed, &[index, sample as u64, bounce as u64, purpose])
        };
        let none = u32::MAX;
        // On a surface, start just inside it: a point on an edge shared with
        // another surface would otherwise start its rays on the neighbour's
        // plane, and those rays would leave the scene through it.
        let mut y = patch
            .and_then(|p| self.tracer.start_point(p, x, n))
            .unwrap_or_else(|| self.tracer.lifted(x, n));
        let mut normal = n;
        let mut on = patch.unwrap_or(none);
        let mut beta = Vec3::ONE;
        let mut total = Vec3::ZERO;
        for bounce in 0..=MAX_BOUNCES {
            total += beta * self.next_event(y, normal, on, key(bounce, NEE_CHOICE));
            total += beta * self.point_lights(y, normal, on);
            if bounce == MAX_BOUNCES {
                break;
            }
            let (a, b) = random::unit_pair(key(bounce, BOUNCE_DIR), &[]);
            let dir = cosine_direction(normal, a, b);
            let Some(hit) = self.tracer.closest_hit(y, dir) else {
                // The path escapes: with the cosine density, π·L_sky(ω) is
                // this vertex's estimate of the sky light it receives (the
                // sky has no next-event estimate, so no MIS weight).
                if let Some(sky) = &self.mesh.sky {
                    total += beta * sky.radiance(dir) * PI;
                }
                break;
            };
            if !hit.front {
                break;
            }
            let patch = &self.mesh.patches[hit.patch as usize];
            let hit_normal = self.mesh.pieces[hit.piece as usize].normal;
            if patch.emission.max_element() > 0.0 {
                // The cosine-sampled estimate of y's direct light, π·Le, with its
                // MIS weight against next-event estimation.
                let cos_y = normal.dot(dir);
                let cos_z = -hit_normal.dot(dir);
                let w = self.bsdf_weight(patch.emission, cos_y, cos_z, hit.t);
                total += beta * patch.emission * (PI * w);
            }
            let rho = patch.reflectance;
            beta *= rho;
            let q = beta.max_element().min(1.0);
            if q <= 0.0 || random::unit_f32(key(bounce, ROULETTE)) >= q {
                break;
            }
            beta /= q;
            normal = hit_normal;
            y = self.tracer.lifted(hit.point, normal);
            on = hit.patch;
        }
        total
    }

    /// Direct irradiance at `y` (normal `n`, on patch `on`) from every point
    /// and spot light: I(ω)·cosθ_y/r², if the segment to it is free.
    fn point_lights(&self, y: Vec3, n: Vec3, on: u32) -> Vec3 {
        let mut e = Vec3::ZERO;
        for light in &self.mesh.point_lights {
            light.for_each_source(y, |at, weight| {
                let d = at - y;
                let r2 = d.length_squared();
                if r2 <= 0.0 {
                    return;
                }
                let cos_y = n.dot(d) / r2.sqrt();
                if cos_y <= 0.0 || self.tracer.occluded(y, at, on, on) {
                    return;
                }
                e += light.intensity_towards(-d / r2.sqrt()) * (weight * cos_y / r2);
            });
        }
        e
    }

    /// Direct irradiance estimate at `y` (normal `n`, on patch `on`) from one
    /// emitter sample: Le cosθ_y cosθ_z / (r² p_A).
    fn next_event(&self, y: Vec3, n: Vec3, on: u32, key: u64) -> Vec3 {
        if self.emitters.is_empty() {
            return Vec3::ZERO;
        }
        let u = random::unit_f32(key);
        let i = self
            .cdf
            .partition_point(|&c| c <= u)
            .min(self.emitters.len() - 1);
        let e = &self.emitters[i];
        let (a, b) = random::unit_pair(key, &[NEE_POINT]);
        let z = uniform_triangle(&e.corners, a, b);
        let d = z - y;
        let r2 = d.length_squared();
        if r2 <= 0.0 {
            return Vec3::ZERO;
        }
        let r = r2.sqrt();
        let cos_y = n.dot(d) / r;
        let cos_z = -e.normal.dot(d) / r;
        if cos_y <= 0.0 || cos_z <= 0.0 {
            return Vec3::ZERO;
        }
        if self.tracer.occluded(y, z, on, e.patch) {
            return Vec3::ZERO;
        }
        let pdf_area = e.probability / e.area;
        // Power-heuristic MIS weight against cosine sampling (solid-angle pdfs).
        let p_light = pdf_area * r2 / cos_z;
        let p_bsdf = cos_y / PI;
        let w = p_light * p_light / (p_light * p_light + p_bsdf * p_bsdf);
        e.emission * (w * cos_y * cos_z / (r2 * pdf_area))
    }

    /// MIS weight of a cosine-sampled direction that met an emitter of radiance
    /// `le` at distance `t` (cosines at the receiver and at the emitter).
    fn bsdf_weight(&self, le: Vec3, cos_y: f32, cos_z: f32, t: f32) -> f32 {
        if cos_z <= 0.0 || cos_y <= 0.0 {
            return 0.0;
        }
        let pdf_area = (le.element_sum() as f64 / self.power_weight) as f32;
        let p_light = pdf_area * t * t / cos_z;
        let p_bsdf = cos_y / PI;
        p_bsdf * p_bsdf / (p_light * p_light + p_bsdf * p_bsdf)
    }

    /// Rays its paths cast since construction (or the last call).
    pub fn take_ray_count(&self) -> u64 {
        self.tracer.take_ray_count()
    }

    /// The mesh it gathers over.
    pub fn mesh(&self) -> &Mesh {
        self.mesh
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::scene;

    /// An emitting unit square at height 1 facing down over a black floor.
    const LAMP: &str = r#"(
        materials: {
            "lamp": (reflectance: (0, 0, 0), emission: (1, 2, 3)),
            "black": (reflectance: (0, 0, 0)),
        },
        objects: [
            (name: "lamp", shape: Quad([(0,1,0), (1,1,0), (1,1,1), (0,1,1)]), material: "lamp"),
            (name: "floor", shape: Quad([(-1,0,-1), (-1,0,2), (2,0,2), (2,0,-1)]), material: "black"),
        ],
    )"#;

    #[test]
    fn corner_of_a_lamp_matches_lambert_and_is_deterministic() {
        let mesh = Mesh::build(&scene(LAMP), 0.5).unwrap();
        let r = Reference::new(&mesh, 7);
        // Under the lamp's corner at h = 1: F = 0.138532, E = π Le F.
        let est = r.irradiance(Vec3::ZERO, Vec3::Y, Some(1), 8192, 0);
        for c in 0..3 {
            let exact = PI as f64 * (c + 1) as f64 * 0.138532;
            let err = (est.irradiance[c] - exact).abs();
            assert!(err < 4.0 * est.std_error[c], "{c}: {est:?} vs {exact}");
            assert!(est.std_error[c] < 0.03 * exact, "{est:?}");
        }
        // Same numbers on one thread.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let again = pool.install(|| r.irradiance(Vec3::ZERO, Vec3::Y, Some(1), 8192, 0));
        assert_eq!(est.irradiance, again.irradiance);
        assert_eq!(est.std_error, again.std_error);
    }
}
