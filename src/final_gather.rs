//! Final gather: accurate irradiance at chosen points from a coarse solution
//! (two-pass radiosity).
//!
//! E(x) = E_direct(x) + E_indirect(x):
//! - **direct**, from every emitting piece: π·Le·F(x → piece)·V̂, with F Lambert's
//!   exact unoccluded form factor and V̂ the visible fraction estimated by
//!   stratified area samples with shadow rays, each weighted by its kernel
//!   cosθ·cosθ'/r² (so V̂ = 1 reproduces the exact unoccluded value, and no sample
//!   variance is spent on geometry). The sample count grows with the emitter's
//!   solid angle seen from x. Point and spot lights add their exact
//!   I(ω)·cosθ/r²·V, one shadow ray each ([`crate::form_factor::point_light`]).
//! - **indirect**, by stratified cosine-distributed rays: E = π·mean(L_r), where L_r
//!   is the *reflected* radiance ρ(E + ambient)/π the solution shows at the hit
//!   point. Emission is never read here: it is all in the direct term, so nothing
//!   is counted twice. The ambient term is read with the solution, so an
//!   unconverged solution is not read as if it were converged.
//! - **sky**: a ray of the indirect set that meets no surface reads the sky's
//!   radiance L_sky(ω) there, so the same rays estimate the direct sky
//!   irradiance π·mean(L_sky·V) (reported with `direct`: it is light no
//!   surface reflected).
//!
//! Every random number is a hash of (seed, point key, sample): deterministic for
//! any thread count.

use crate::form_factor::point_light;
use crate::lambert;
use crate::mesh::{Mesh, RECEIVER_LIFT, projection};
use crate::random;
use crate::ray_caster::RayCaster;
use crate::sampling::{Frame, cosine_hemisphere};
use crate::scene::GatherSettings;
use crate::solve::Solution;
use glam::{Vec2, Vec3};
use serde::Serialize;
use std::f32::consts::PI;
use std::sync::OnceLock;

/// A gathered irradiance with its parts and its standard error (W·m⁻², RGB).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Gathered {
    /// Direct + indirect.
    pub irradiance: Vec3,
    /// From emitters, point lights and the sky.
    pub direct: Vec3,
    /// From the solution's reflected radiance.
    pub indirect: Vec3,
    /// Standard error of `irradiance` (the two parts' errors combined).
    pub standard_error: Vec3,
}

/// Gathers from a solved scene.
pub struct FinalGather<'a> {
    mesh: &'a Mesh,
    caster: &'a RayCaster,
    solution: &'a Solution,
    /// The solution's irradiance as the indirect rays read it: L2-projected
    /// ([`projection`]: linear, so a mix of light groups gathers as the sum
    /// of its parts), so that a hemisphere of reads averages to the power
    /// the surfaces carry rather than to the chords between point values.
    /// Made at the first indirect read: a gather that reads none (the
    /// metering's free-space gatherer, often) costs no pass over the mesh.
    indirect_irradiance: OnceLock<Vec<Vec3>>,
    settings: GatherSettings,
    seed: u64,
    emitters: Vec<u32>,
}

impl<'a> FinalGather<'a> {
    /// A gatherer over a solution; `seed` fixes every sample.
    pub fn new(
        mesh: &'a Mesh,
        caster: &'a RayCaster,
        solution: &'a Solution,
        settings: GatherSettings,
        seed: u64,
    ) -> Self {
        let emitters = mesh
            .pieces
            .iter()
            .enumerate()
            .filter(|(_, p)| mesh.patches[p.patch as usize].emission.max_element() > 0.0)
            .map(|(i, _)| i as u32)
            .collect();
        Self {
            mesh,
            caster,
            solution,
            indirect_irradiance: OnceLock::new(),
            settings,
            seed,
            emitters,
        }
    }

    /// Irradiance at point `x` with unit normal `n` on patch `own` (ignored by
    /// the rays; `u32::MAX` for a point on no patch). `key` distinguishes points
    /// so that their samples are independent.
    pub fn gather(&self, x: Vec3, n: Vec3, own: u32, key: u64) -> Gathered {
        let origin = if own == u32::MAX {
            x + n * (RECEIVER_LIFT * self.mesh.scene_diagonal)
        } else {
            self.mesh
                .evaluation_point(self.mesh.piece_of_patch_near(own, x), x)
        };
        let (direct, direct_var) = self.direct(origin, n, own, key);
        let (indirect, indirect_var, sky, sky_var) = self.indirect(origin, n, own, key);
        let (direct, direct_var) = (direct + sky, direct_var + sky_var);
        Gathered {
            irradiance: direct + indirect,
            direct,
            indirect,
            standard_error: (direct_var + indirect_var).max(Vec3::ZERO).powf(0.5),
        }
    }

    /// Direct irradiance and its variance.
    fn direct(&self, x: Vec3, n: Vec3, own: u32, key: u64) -> (Vec3, Vec3) {
        let mut sum = Vec3::ZERO;
        let mut var = Vec3::ZERO;
        for light in &self.mesh.point_lights {
            let (e, cast) = point_light::irradiance_at(light, self.caster, x, n, own);
            self.caster.count_rays(cast as u64);
            sum += e;
        }
        for &pi in &self.emitters {
            let piece = &self.mesh.pieces[pi as usize];
            let patch = &self.mesh.patches[piece.patch as usize];
            if piece.patch == own || piece.normal.dot(x - piece.corners[0]) <= 0.0 {
                continue;
            }
            let f = lambert::point_to_polygon(x, n, &piece.corners);
            if f <= 0.0 {
                continue;
            }
            // Solid angle ≈ 2π·F / (mean cosine ½) bounds how large it looks.
            let solid_angle = (4.0 * PI * f).min(2.0 * PI);
            let factor = (1.0 + solid_angle / (0.1 * PI)).min(16.0);
            let count = (self.settings.direct_samples.max(1) as f32 * factor).ceil() as u32;
            let side = (count as f32).sqrt().ceil() as u32;
            // Σw, Σw over visible samples, Σw² over visible and hidden samples:
            // all the visible fraction and its spread need, without a buffer.
            let (mut wsum, mut wv) = (0.0f32, 0.0f32);
            let (mut w2_visible, mut w2_hidden) = (0.0f32, 0.0f32);
            for j in 0..side {
                for i in 0..side {
                    let (a, b) =
                        random::unit_pair(self.seed, &[key, 1, pi as u64, (j * side + i) as u64]);
                    let uv = Vec2::new((i as f32 + a) / side as f32, (j as f32 + b) / side as f32);
                    let y = piece.point(uv.x, uv.y);
                    let d = y - x;
                    let r2 = d.length_squared();
                    let cos_x = n.dot(d);
                    let cos_y = -piece.normal.dot(d);
                    if cos_x <= 0.0 || cos_y <= 0.0 || r2 <= 0.0 {
                        continue;
                    }
                    // Kernel × Jacobian of the bilinear map (uniform in uv).
                    let du = (1.0 - uv.y) * (piece.corners[1] - piece.corners[0])
                        + uv.y * (piece.corners[2] - piece.corners[3]);
                    let dv = (1.0 - uv.x) * (piece.corners[3] - piece.corners[0])
                        + uv.x * (piece.corners[2] - piece.corners[1]);
                    let w = cos_x * cos_y / (r2 * r2) * du.cross(dv).length();
                    let visible = !self.caster.occluded(x, y, own, piece.patch);
                    wsum += w;
                    if visible {
                        wv += w;
                        w2_visible += w * w;
                    } else {
                        w2_hidden += w * w;
                    }
                }
            }
            if wsum <= 0.0 {
                continue;
            }
            let v_hat = wv / wsum;
            // Σ w²(V − v̂)² with V = 1 for visible samples and 0 for hidden ones.
            let spread = w2_visible * (1.0 - v_hat).powi(2) + w2_hidden * v_hat * v_hat;
            let se_v = spread.sqrt() / wsum;
            let full = PI * patch.emission * f;
            sum += full * v_hat;
            var += (full * se_v).powf(2.0);
        }
        (sum, var)
    }

    /// Indirect irradiance and its variance, and the sky irradiance its
    /// escaping rays read and that one's variance (the two are estimated by
    /// the same rays; adding their variances bounds the sum's, since a ray
    /// that escapes reflects nothing).
    fn indirect(&self, x: Vec3, n: Vec3, own: u32, key: u64) -> (Vec3, Vec3, Vec3, Vec3) {
        let side = (self.settings.indirect_samples as f32)
            .sqrt()
            .ceil()
            .max(1.0) as u32;
        let count = side * side;
        if self.settings.indirect_samples == 0 {
            return (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, Vec3::ZERO);
        }
        let frame = Frame::projected_axis(n);
        let mut sum = Vec3::ZERO;
        let mut sum2 = Vec3::ZERO;
        let (mut sky_sum, mut sky_sum2) = (Vec3::ZERO, Vec3::ZERO);
        for j in 0..side {
            for i in 0..side {
                let (a, c) = random::unit_pair(self.seed, &[key, 2, (j * side + i) as u64]);
                let (u1, u2) = ((i as f32 + a) / side as f32, (j as f32 + c) / side as f32);
                let dir = frame.to_world(cosine_hemisphere(u1, u2));
                let (l, sky) = self.radiance_along(x, dir, own);
                sum += l;
                sum2 += l * l;
                sky_sum += sky;
                sky_sum2 += sky * sky;
            }
        }
        let m = count as f32;
        let mean = sum / m;
        // Stratification makes this variance an upper bound.
        let variance = |sum: Vec3, sum2: Vec3| {
            let mean = sum / m;
            ((sum2 / m - mean * mean).max(Vec3::ZERO)) / (m - 1.0).max(1.0)
        };
        let var = variance(sum, sum2);
        let sky_var = variance(sky_sum, sky_sum2);
        (
            PI * mean,
            PI * PI * var,
            PI * sky_sum / m,
            PI * PI * sky_var,
        )
    }

    /// Reflected radiance the solution shows where a ray first lands (zero for a
    /// miss or a surface's back), and the sky's radiance if it meets nothing.
    fn radiance_along(&self, x: Vec3, dir: Vec3, own: u32) -> (Vec3, Vec3) {
        let mut origin = x;
        // Skip hits on the gathering point's own (planar) patch: they can only be
        // numerical grazes.
        for _ in 0..4 {
            match self.caster.closest_hit(origin, dir, 0.0, f32::INFINITY) {
                Some(h) if h.patch == own => {
                    origin = h.point + dir * (RECEIVER_LIFT * self.mesh.scene_diagonal)
                }
                Some(h) if h.front => {
                    let rho = self.mesh.patches[h.patch as usize].reflectance;
                    let indirect = self.indirect_irradiance.get_or_init(|| {
                        projection::projected_all(self.mesh, &self.solution.irradiance, &[])
                    });
                    let e = self
                        .mesh
                        .value_at(h.piece, h.point, |v| indirect[v as usize])
                        + self.solution.ambient;
                    return (rho * e / PI, Vec3::ZERO);
                }
                Some(_) => return (Vec3::ZERO, Vec3::ZERO),
                None => {
                    let sky = self
                        .mesh
                        .sky
                        .as_ref()
                        .map_or(Vec3::ZERO, |s| s.radiance(dir));
                    return (Vec3::ZERO, sky);
                }
            }
        }
        (Vec3::ZERO, Vec3::ZERO)
    }
}
