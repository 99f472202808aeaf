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
use crate::mesh::{BilinearJacobian, Mesh, RECEIVER_LIFT, projection};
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
        let (direct, direct_var) = self.direct(origin, n, own, key, self.settings.direct_samples);
        let (indirect, indirect_var, sky, sky_var) = self.indirect(origin, n, own, key);
        let (direct, direct_var) = (direct + sky, direct_var + sky_var);
        Gathered {
            irradiance: direct + indirect,
            direct,
            indirect,
            standard_error: (direct_var + indirect_var).max(Vec3::ZERO).powf(0.5),
        }
    }

    /// The direct irradiance from the emitters and point lights alone at a
    /// receiver's evaluation point `origin` (already lifted and inset, as
    /// [`Mesh::evaluation_point`] places it), W·m⁻² (RGB): the part of
    /// [`FinalGather::gather`] that needs no solution. The sky's direct light is
    /// not in it: the gather estimates that with its indirect rays.
    pub fn direct_irradiance_at(&self, origin: Vec3, n: Vec3, own: u32, key: u64) -> Vec3 {
        self.direct(origin, n, own, key, self.settings.direct_samples)
            .0
    }

    /// [`FinalGather::direct_irradiance_at`] with `samples` shadow rays per
    /// emitter (before their growth with its solid angle) in place of the
    /// settings': for callers whose points take different shares of a budget.
    pub fn direct_irradiance_with(
        &self,
        origin: Vec3,
        n: Vec3,
        own: u32,
        key: u64,
        samples: u32,
    ) -> Vec3 {
        self.direct(origin, n, own, key, samples).0
    }

    /// Direct irradiance and its variance, with `samples` shadow rays per
    /// emitter before their growth with its solid angle.
    fn direct(&self, x: Vec3, n: Vec3, own: u32, key: u64, samples: u32) -> (Vec3, Vec3) {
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
            // By the emitter's own plane beyond its twist, as the solver's
            // cells are (a twisted lamp's edge leaves its mean plane by more
            // than a receiver on the edge is inset).
            if piece.patch == own || !lambert::radiates_towards(&piece.corners, piece.normal, x) {
                continue;
            }
            let f = lambert::point_to_polygon(x, n, &piece.corners);
            if f <= 0.0 {
                continue;
            }
            // Solid angle ≈ 2π·F / (mean cosine ½) bounds how large it looks.
            let solid_angle = (4.0 * PI * f).min(2.0 * PI);
            let factor = (1.0 + solid_angle / (0.1 * PI)).min(16.0);
            let count = (samples.max(1) as f32 * factor).ceil() as u32;
            let side = (count as f32).sqrt().ceil() as u32;
            // Every shadow ray runs from x to a point of the piece.
            let occluders = self
                .caster
                .occluders_in_pyramid(x, &piece.corners, [own, piece.patch]);
            if occluders.as_ref().is_some_and(|list| list.ids().is_empty()) {
                // Nothing can meet a segment from x to the piece: every
                // sample would be visible, v̂ = 1 with no spread, so the
                // exact unoccluded value needs no sample at all.
                sum += PI * patch.emission * f;
                continue;
            }
            // Σw, Σw over visible samples, Σw² over visible and hidden samples:
            // all the visible fraction and its spread need, without a buffer.
            let (mut wsum, mut wv) = (0.0f32, 0.0f32);
            let (mut w2_visible, mut w2_hidden) = (0.0f32, 0.0f32);
            let jacobian_at = BilinearJacobian::of(&piece.corners);
            // The samples' keys share their prefix: hash it once.
            let prefix = random::hash(self.seed, &[key, 1, pi as u64]);
            for j in 0..side {
                for i in 0..side {
                    let (a, b) = random::unit_pair_after(prefix, (j * side + i) as u64);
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
                    let w = cos_x * cos_y / (r2 * r2) * jacobian_at.area_scale(uv.x, uv.y);
                    let visible = match &occluders {
                        Some(list) => {
                            self.caster.count_rays(1);
                            !self.caster.occluded_among(list, x, y)
                        }
                        None => !self.caster.occluded(x, y, own, piece.patch),
                    };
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic;
    use crate::mesh::tests_support::scene;
    use crate::solve::{SolveStats, StopReason};

    /// A scene from its objects (materials "m": ρ = 0.5, "black", "lamp":
    /// Le = 2, not 1, which would hide Le read as 1/Le), meshed at 0.25 m,
    /// with `extra` top-level fields.
    fn built(objects: &str, extra: &str) -> (Mesh, RayCaster) {
        let s = scene(&format!(
            r#"(
            materials: {{
                "m": (reflectance: (0.5, 0.5, 0.5)),
                "black": (reflectance: (0, 0, 0)),
                "lamp": (reflectance: (0, 0, 0), emission: (2, 2, 2)),
            }},
            objects: [ {objects} ],
            {extra}
        )"#
        ));
        let mesh = Mesh::build(&s, 0.25).unwrap();
        let caster = RayCaster::new(&mesh);
        (mesh, caster)
    }

    /// A solution that shows `e` at every vertex, plus `ambient`.
    fn uniform(mesh: &Mesh, e: Vec3, ambient: Vec3) -> Solution {
        let n = mesh.vertices.len();
        Solution {
            irradiance: vec![e; n],
            unshot: vec![Vec3::ZERO; n],
            emission_pending: vec![false; mesh.patches.len()],
            ambient,
            stats: SolveStats {
                shots: 0,
                rays: 0,
                unshot_fraction: 0.0,
                stop_reason: StopReason::Converged,
                emitted_power: [0.0; 3],
                absorbed_power: [0.0; 3],
                unshot_power: [0.0; 3],
                lost_power: [0.0; 3],
                sky_power: [0.0; 3],
                seconds: 0.0,
            },
        }
    }

    const FLOOR: &str = r#"(name: "floor", shape: Quad([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]), material: "black"),"#;
    const LAMP: &str = r#"(name: "lamp", shape: Quad([(0, 0, 1), (0, 1, 1), (1, 1, 1), (1, 0, 1)]), material: "lamp"),"#;
    const BLOCKER: [Vec3; 4] = [
        Vec3::new(0.4, 0.4, 0.5),
        Vec3::new(0.6, 0.4, 0.5),
        Vec3::new(0.6, 0.6, 0.5),
        Vec3::new(0.4, 0.6, 0.5),
    ];

    fn lamp_corners() -> [Vec3; 4] {
        [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
        ]
    }

    /// Nothing in the way: every shadow sample is visible, v̂ = 1, and the
    /// direct light is π·Le·F exactly, with no spread. Through the BVH the
    /// shadow rays are the documented count, ⌈√⌈16·min(1 + Ω/0.1π, 16)⌉⌉²
    /// with Ω = min(4πF, 2π); where the occluder list shows that nothing can
    /// meet the pyramid to the lamp there are none, and the value is the
    /// same. The indirect rays are ⌈√256⌉² = 256 either way. Tolerance: f32
    /// rounding of one Lambert factor, 1e-5 relative.
    #[test]
    fn an_unblocked_lamp_gives_pi_le_f_with_no_spread_and_the_documented_rays() {
        let mut checked = 0;
        for lists in [false, true] {
            let (mesh, caster) = built(&format!("{FLOOR} {LAMP}"), "");
            let caster = if lists {
                caster
            } else {
                caster.without_occluder_lists()
            };
            let solution = uniform(&mesh, Vec3::ZERO, Vec3::ZERO);
            let gather = FinalGather::new(&mesh, &caster, &solution, GatherSettings::default(), 3);
            for p in [
                Vec3::new(0.5, 0.5, 0.0),
                Vec3::new(0.1, 0.2, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
            ] {
                caster.take_ray_count();
                let g = gather.gather(p, Vec3::Z, 0, 17);
                let rays = caster.take_ray_count();
                let x = mesh.evaluation_point(mesh.piece_of_patch_near(0, p), p);
                let f = analytic::form_factor(x, Vec3::Z, &lamp_corners());
                let expected = 2.0 * PI * f as f32;
                assert!(
                    (g.direct - Vec3::splat(expected)).abs().max_element() < 1e-5 * expected,
                    "{p}: {} against {expected}",
                    g.direct
                );
                assert_eq!(
                    g.indirect,
                    Vec3::ZERO,
                    "{p}: a black floor and lamp reflect nothing"
                );
                assert_eq!(g.irradiance, g.direct + g.indirect);
                assert_eq!(g.standard_error, Vec3::ZERO, "{p}");
                let solid_angle = (4.0 * PI * f as f32).min(2.0 * PI);
                let count = (16.0 * (1.0 + solid_angle / (0.1 * PI)).min(16.0)).ceil();
                let side = count.sqrt().ceil() as u64;
                let shadow = if lists { 0 } else { side * side };
                assert_eq!(rays, shadow + 256, "{p}, lists {lists}");
                checked += 1;
            }
        }
        assert_eq!(checked, 6);
    }

    /// A lamp standing on the floor's edge and twisted 4 mm out of its
    /// plane at one corner (one bilinear piece) lights the floor points on
    /// that edge, a hair in front of it, with π·Le·F, F the f64 contour
    /// integral of the twisted quad (exact for the surface it bounds, seen
    /// whole from there), for both senses of the twist: by the piece's mean
    /// plane those points were behind the lamp and read nothing. Tolerance:
    /// 1e-3 relative, the mean normal's cosine at the lamp's samples against
    /// the surface's (the visible fraction is their ratio, 1 here) and f32
    /// rounding.
    #[test]
    fn a_twisted_lamp_lights_the_floor_along_its_edge() {
        for top in ["1.004", "0.996"] {
            let lamp = format!(
                r#"(name: "lamp", shape: Quad([(1, 0, 0), (1, 0, 1), ({top}, 1, 1), (1, 1, 0)]), material: "lamp"),"#
            );
            let (mesh, caster) = built(&format!("{FLOOR} {lamp}"), "");
            let solution = uniform(&mesh, Vec3::ZERO, Vec3::ZERO);
            let gather = FinalGather::new(&mesh, &caster, &solution, GatherSettings::default(), 3);
            let corners = mesh.pieces[mesh.patches[1].pieces.start as usize].corners;
            for y in [0.1f32, 0.5, 0.9] {
                let p = Vec3::new(1.0, y, 0.0);
                let x = mesh.evaluation_point(mesh.piece_of_patch_near(0, p), p);
                let expected = 2.0 * PI * analytic::form_factor(x, Vec3::Z, &corners) as f32;
                let got = gather.direct_irradiance_at(x, Vec3::Z, 0, 5).x;
                assert!(
                    (got - expected).abs() <= 1e-3 * expected,
                    "top corner x = {top}, y = {y}: {got} against {expected}"
                );
            }
        }
    }

    /// A blocker halfway: the direct light reads the closed form
    /// π·Le·[F(lamp) − F(lamp ∩ shadow)] within 4 of its own standard
    /// errors (stratified, so the stated error is an upper bound), plus the
    /// f32 rounding of the factors (1e-5·π); under its middle the penumbra
    /// has a spread, and another key gives other samples.
    #[test]
    fn a_blocked_lamp_reads_the_closed_form_within_four_standard_errors() {
        let blocker = r#"(name: "blocker", shape: Quad([(0.4, 0.4, 0.5), (0.6, 0.4, 0.5), (0.6, 0.6, 0.5), (0.4, 0.6, 0.5)]), material: "black"),"#;
        let (mesh, caster) = built(&format!("{FLOOR} {LAMP} {blocker}"), "");
        let solution = uniform(&mesh, Vec3::ZERO, Vec3::ZERO);
        let gather = FinalGather::new(&mesh, &caster, &solution, GatherSettings::default(), 3);
        let mut checked = 0;
        for p in [
            Vec3::new(0.5, 0.5, 0.0),
            Vec3::new(0.3, 0.45, 0.0),
            Vec3::new(0.7, 0.6, 0.0),
        ] {
            let g = gather.gather(p, Vec3::Z, 0, 5);
            let x = mesh.evaluation_point(mesh.piece_of_patch_near(0, p), p);
            let expected = analytic::direct_irradiance(x, Vec3::Z, 2.0, &lamp_corners(), &BLOCKER)
                .unwrap() as f32;
            let full = 2.0 * PI * analytic::form_factor(x, Vec3::Z, &lamp_corners()) as f32;
            assert!(expected < 0.95 * full, "{p} is in the shadow");
            let se = g.standard_error.x;
            assert!(se > 0.0, "{p}: a penumbra has a spread");
            assert!(
                (g.direct.x - expected).abs() < 4.0 * se + 1e-5 * PI,
                "{p}: {} against {expected} ± {se}",
                g.direct.x
            );
            let again = gather.gather(p, Vec3::Z, 0, 5);
            assert_eq!(
                again.direct.to_array(),
                g.direct.to_array(),
                "{p}: deterministic"
            );
            assert_ne!(
                gather.gather(p, Vec3::Z, 0, 6).direct.x,
                g.direct.x,
                "{p}: another key"
            );
            checked += 1;
        }
        assert_eq!(checked, 3);
    }

    /// Inside a closed box of ρ = 0.5 whose solution shows E everywhere
    /// (and an ambient A), every indirect ray reads ρ(E + A)/π, so the
    /// indirect irradiance is ρ(E + A), on the floor and at a free point,
    /// with a spread of rounding only: π·L·√(4ε/(m − 1)) for m = 256 rays.
    /// A box seen from outside its faces (outward) reflects nothing back.
    #[test]
    fn a_uniform_enclosure_gathers_rho_e_plus_ambient_and_back_faces_nothing() {
        let (e, ambient) = (Vec3::new(2.0, 1.0, 0.5), Vec3::splat(0.1));
        let mut checked = 0;
        for inward in [true, false] {
            let (mesh, caster) = built(
                &format!(
                    r#"(name: "box", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: {inward}), material: "m"),"#
                ),
                "",
            );
            let solution = uniform(&mesh, e, ambient);
            let gather = FinalGather::new(&mesh, &caster, &solution, GatherSettings::default(), 3);
            let floor = mesh
                .patches
                .iter()
                .position(|p| {
                    mesh.pieces[p.pieces.start as usize].normal.z.abs() > 0.9
                        && mesh.pieces[p.pieces.start as usize].corners[0].z < 0.5
                })
                .unwrap() as u32;
            let expected = if inward {
                0.5 * (e + ambient)
            } else {
                Vec3::ZERO
            };
            let bound = PI * 0.5 * (e + ambient).max_element() / PI
                * (4.0 * f32::EPSILON / 255.0).sqrt()
                * PI;
            let own = if inward { floor } else { u32::MAX };
            for (p, n, own) in [
                (Vec3::new(0.3, 0.6, 0.0), Vec3::Z, own),
                (
                    Vec3::splat(0.5),
                    Vec3::new(0.3, -0.4, 0.5).normalize(),
                    u32::MAX,
                ),
            ] {
                let g = gather.gather(p, n, own, 9);
                assert!(
                    (g.indirect - expected).abs().max_element()
                        < 1e-5 * expected.max_element() + 1e-9,
                    "inward {inward}, {p}: {} against {expected}",
                    g.indirect
                );
                assert_eq!(g.direct, Vec3::ZERO);
                assert!(
                    g.standard_error.max_element() <= bound,
                    "{p}: {}",
                    g.standard_error
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 4);
    }

    /// A floor point before a low wall (ρ = 0.5, showing E) under a uniform
    /// sky of radiance L_s: each cosine ray either meets the wall and reads
    /// L = ρE/π, or escapes and reads L_s. With p̂ the fraction that met the
    /// wall, indirect = πL·p̂ and the sky's part = πL_s·(1 − p̂) exactly, and
    /// the spreads are those of a two-valued sample: π·L·√(p̂(1 − p̂)/(m − 1))
    /// (m = 4096). p̂ itself is the wall's form factor within 4 σ of that
    /// spread. Also the same from a free point on the floor, lifted above it.
    /// Tolerances: f32 rounding of 256-term sums, 1e-5 relative.
    #[test]
    fn rays_that_escape_read_the_sky_and_the_rest_the_wall() {
        let wall = r#"(name: "wall", shape: Quad([(0.3, -3, 0), (0.3, -3, 0.6), (0.3, 3, 0.6), (0.3, 3, 0)]), material: "m"),"#;
        let (mesh, caster) = built(&format!("{FLOOR} {wall}"), "sky: Uniform((3, 3, 3)),");
        let e = Vec3::splat(4.0);
        let solution = uniform(&mesh, e, Vec3::ZERO);
        let gather = FinalGather::new(
            &mesh,
            &caster,
            &solution,
            GatherSettings {
                direct_samples: 16,
                indirect_samples: 4096,
            },
            3,
        );
        let l = 0.5 * 4.0 / PI;
        let l_sky = 3.0; // not 2, where L·L = L + L would hide a sum of squares
        let p = Vec3::new(0.0, 0.5, 0.0);
        let wall_corners = [
            Vec3::new(0.3, -3.0, 0.0),
            Vec3::new(0.3, -3.0, 0.6),
            Vec3::new(0.3, 3.0, 0.6),
            Vec3::new(0.3, 3.0, 0.0),
        ];
        let x = mesh.evaluation_point(mesh.piece_of_patch_near(0, p), p);
        let f = analytic::form_factor(x, Vec3::Z, &wall_corners) as f32;
        // A low wall (0.6 m at 0.3 m): F ≈ (1 − cos atan 2)/2 = 0.28, far
        // from the half that rays along the horizon would see.
        assert!(f > 0.2 && f < 0.35, "F = {f}");
        let mut checked = 0;
        for own in [0, u32::MAX] {
            let g = gather.gather(p, Vec3::Z, own, 21);
            let p_hat = g.indirect.x / (PI * l);
            assert!((g.irradiance.x - (g.direct.x + g.indirect.x)).abs() < 1e-5 * g.irradiance.x);
            assert!(g.direct.x > 0.0 && g.indirect.x > 0.0);
            assert!(
                (g.direct.x / (PI * l_sky) + p_hat - 1.0).abs() < 1e-5,
                "own {own}: every ray read one or the other"
            );
            let spread = (p_hat * (1.0 - p_hat) / 4095.0).sqrt();
            let expected_se = PI * (l * l + l_sky * l_sky).sqrt() * spread;
            assert!(
                (g.standard_error.x - expected_se).abs() < 1e-4 * expected_se,
                "own {own}: {} against {expected_se}",
                g.standard_error.x
            );
            assert!(
                (p_hat - f).abs() < 4.0 * spread,
                "own {own}: {p_hat} against F = {f}"
            );
            checked += 1;
        }
        assert_eq!(checked, 2);
        // No indirect rays: no indirect light, and no sky either.
        let none = FinalGather::new(
            &mesh,
            &caster,
            &solution,
            GatherSettings {
                direct_samples: 16,
                indirect_samples: 0,
            },
            3,
        );
        let g = none.gather(p, Vec3::Z, 0, 21);
        assert_eq!(
            (g.direct, g.indirect, g.standard_error),
            (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO)
        );
    }

    /// A point light adds its exact I·cosθ/r² (one shadow ray), nothing
    /// else lighting the floor. Tolerance: f32 rounding, 1e-5.
    #[test]
    fn a_point_light_adds_i_cos_over_r_squared() {
        let (mesh, caster) = built(
            FLOOR,
            "lights: [ Point(position: (0.2, 0.3, 0.8), intensity: (3, 2, 1)) ],",
        );
        let solution = uniform(&mesh, Vec3::ZERO, Vec3::ZERO);
        let gather = FinalGather::new(&mesh, &caster, &solution, GatherSettings::default(), 3);
        let p = Vec3::new(0.6, 0.5, 0.0);
        let d = Vec3::new(0.2, 0.3, 0.8) - mesh.evaluation_point(mesh.piece_of_patch_near(0, p), p);
        let expected = Vec3::new(3.0, 2.0, 1.0) * (d.z / d.length()) / d.length_squared();
        let g = gather.gather(p, Vec3::Z, 0, 1);
        assert!(
            (g.direct - expected).abs().max_element() < 1e-5 * expected.max_element(),
            "{} against {expected}",
            g.direct
        );
        assert_eq!(g.irradiance, g.direct);
    }

    /// In the umbra of a blocker wider than the lamp's shadow every shadow
    /// sample on the lamp is hidden: no direct light and no spread. Under a
    /// wall lamp that crosses the floor's plane (a slab under the floor
    /// hides what lies below it), only the samples above the horizon count,
    /// all of them visible: π·Le·F of the part above, exactly. f32: 1e-5.
    #[test]
    fn the_umbra_reads_nothing_and_a_lamp_below_the_horizon_counts_only_above() {
        let wide = r#"(name: "blocker", shape: Quad([(0.2, 0.2, 0.5), (0.8, 0.2, 0.5), (0.8, 0.8, 0.5), (0.2, 0.8, 0.5)]), material: "black"),"#;
        let (mesh, caster) = built(&format!("{FLOOR} {LAMP} {wide}"), "");
        let solution = uniform(&mesh, Vec3::ZERO, Vec3::ZERO);
        let gather = FinalGather::new(&mesh, &caster, &solution, GatherSettings::default(), 3);
        // From (0.5, 0.5) the blocker's shadow on the lamp's plane is
        // [−0.1, 1.1]², the whole lamp.
        let g = gather.gather(Vec3::new(0.5, 0.5, 0.0), Vec3::Z, 0, 2);
        assert_eq!((g.direct, g.standard_error), (Vec3::ZERO, Vec3::ZERO));
        let wall = r#"(name: "wall lamp", shape: Quad([(1.1, 0, -0.4), (1.1, 0, 0.6), (1.1, 1, 0.6), (1.1, 1, -0.4)]), material: "lamp"),
            (name: "slab", shape: Quad([(-1, -1, -0.02), (1.09, -1, -0.02), (1.09, 2, -0.02), (-1, 2, -0.02)]), material: "black"),"#;
        let (mesh, caster) = built(&format!("{FLOOR} {wall}"), "");
        let solution = uniform(&mesh, Vec3::ZERO, Vec3::ZERO);
        let gather = FinalGather::new(&mesh, &caster, &solution, GatherSettings::default(), 3);
        let lamp = [
            Vec3::new(1.1, 0.0, -0.4),
            Vec3::new(1.1, 0.0, 0.6),
            Vec3::new(1.1, 1.0, 0.6),
            Vec3::new(1.1, 1.0, -0.4),
        ];
        let mut checked = 0;
        for p in [
            Vec3::new(0.9, 0.5, 0.0),
            Vec3::new(0.5, 0.2, 0.0),
            Vec3::new(0.2, 0.9, 0.0),
        ] {
            let x = mesh.evaluation_point(mesh.piece_of_patch_near(0, p), p);
            let expected = 2.0 * PI * analytic::form_factor(x, Vec3::Z, &lamp) as f32;
            let g = gather.gather(p, Vec3::Z, 0, 4);
            assert!(
                (g.direct.x - expected).abs() < 1e-5 * expected,
                "{p}: {} against {expected}",
                g.direct.x
            );
            checked += 1;
        }
        assert_eq!(checked, 3);
    }

    /// The penumbra check ([`penumbra_holds`]) under two lamps.
    #[test]
    fn a_penumbra_is_unbiased_over_keys_and_its_stated_error_bounds_the_scatter() {
        // A trapezoid lamp parallel to the floor (a non-uniform Jacobian).
        let corners = [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
            Vec3::new(1.0, 0.8, 1.0),
            Vec3::new(1.0, 0.2, 1.0),
        ];
        penumbra_holds(corners, BLOCKER, Vec3::new(0.35, 0.45, 0.0));
        // A square lamp tilted 45° towards the receiver: cos θ ≠ cos θ' over
        // it, so the kernel's two cosines are told apart.
        let (c, hu, hv) = (
            Vec3::new(0.5, 0.5, 1.2),
            Vec3::new(0.3, 0.0, 0.0),
            Vec3::new(0.0, 0.212_132, 0.212_132),
        );
        let tilted = [c - hu - hv, c - hu + hv, c + hu + hv, c + hu - hv];
        // Its shadow edge runs along u, so the rows the cosines weight
        // differently are lit differently.
        let blocker = [
            Vec3::new(-0.2, 0.38, 0.5),
            Vec3::new(1.2, 0.38, 0.5),
            Vec3::new(1.2, 0.46, 0.5),
            Vec3::new(-0.2, 0.46, 0.5),
        ];
        penumbra_holds(tilted, blocker, Vec3::new(0.5, 0.3, 0.0));
    }

    fn quad_text(name: &str, material: &str, c: &[Vec3; 4]) -> String {
        let c = c.map(|v| format!("({}, {}, {})", v.x, v.y, v.z));
        format!(
            "(name: \"{name}\", shape: Quad([{}]), material: \"{material}\"),",
            c.join(", ")
        )
    }

    /// Over K = 10 000 independent keys at penumbra point `p` of `lamp`
    /// behind `blocker`: the mean direct light is the closed form within 4
    /// standard errors of that mean (sd/√K, sd the keys' scatter: 4 % of
    /// sd), so the visibility weights (kernel × the bilinear map's Jacobian)
    /// and the strata carry no bias that large; and the stated standard
    /// error, an upper bound under stratification, is at least the scatter,
    /// within the scatter's own noise (3/√(2(K − 1)) of it, 2 %). K was 200,
    /// with the parallel lamp alone, until mutation testing showed weight and
    /// strata mutants biasing the mean by less than that resolved.
    fn penumbra_holds(lamp: [Vec3; 4], blocker: [Vec3; 4], p: Vec3) {
        let objects = format!(
            "{FLOOR} {} {}",
            quad_text("lamp", "lamp", &lamp),
            quad_text("blocker", "black", &blocker)
        );
        let (mesh, caster) = built(&objects, "");
        let solution = uniform(&mesh, Vec3::ZERO, Vec3::ZERO);
        let settings = GatherSettings {
            direct_samples: 16,
            indirect_samples: 0,
        };
        let gather = FinalGather::new(&mesh, &caster, &solution, settings, 3);
        let x = mesh.evaluation_point(mesh.piece_of_patch_near(0, p), p);
        let expected = analytic::direct_irradiance(x, Vec3::Z, 2.0, &lamp, &blocker).unwrap();
        let full = 2.0 * std::f64::consts::PI * analytic::form_factor(x, Vec3::Z, &lamp);
        assert!(
            expected > 0.2 * full && expected < 0.9 * full,
            "a penumbra: {expected} of {full}"
        );
        let k = 10_000;
        let (mut sum, mut sum2, mut stated) = (0.0f64, 0.0f64, 0.0f64);
        for key in 0..k {
            let g = gather.gather(p, Vec3::Z, 0, 1000 + key);
            sum += g.direct.x as f64;
            sum2 += (g.direct.x as f64).powi(2);
            stated += g.standard_error.x as f64;
        }
        let k = k as f64;
        let mean = sum / k;
        let sd = ((sum2 / k - mean * mean).max(0.0) * k / (k - 1.0)).sqrt();
        assert!(sd > 0.0);
        assert!(
            (mean - expected).abs() < 4.0 * sd / k.sqrt() + 1e-5 * full,
            "mean {mean} against {expected} (sd {sd})"
        );
        let stated = stated / k;
        assert!(
            stated > sd * (1.0 - 3.0 / (2.0 * (k - 1.0)).sqrt()),
            "stated {stated} against scatter {sd}"
        );
    }

    /// A small lamp 2 m above the receiver, half hidden by a blocker whose
    /// edge (at y = 0.5, 1 m up) throws its shadow exactly on the lamp's
    /// u = ½ line. With `direct_samples` 3 the lamp gets 2 × 2 strata
    /// (count ⌈3·(1 + 40F)⌉ = 4 for its F ≈ 8e-4), so the visible strata
    /// are exactly those with u < ½: v̂ = ½ for every key, and the stated
    /// error is that of four two-valued samples, √(Σw²(V − v̂)²)/Σw = ¼ for
    /// equal weights. The weights (cos·cos'/r⁴) vary by at most 0.4 % over
    /// the lamp (r² = 4 + d², d ≤ 0.07 m), which bounds both departures:
    /// tolerances 0.5 % of the light for v̂, 1 % of ¼ for the error.
    #[test]
    fn a_lamp_half_hidden_along_its_strata_reads_half_with_the_two_valued_error() {
        let lamp = r#"(name: "lamp", shape: Quad([(0.45, 0.45, 2), (0.45, 0.55, 2), (0.55, 0.55, 2), (0.55, 0.45, 2)]), material: "lamp"),"#;
        let blocker = r#"(name: "blocker", shape: Quad([(-0.5, 0.5, 1), (1.5, 0.5, 1), (1.5, 1.5, 1), (-0.5, 1.5, 1)]), material: "black"),"#;
        let (mesh, caster) = built(&format!("{FLOOR} {lamp} {blocker}"), "");
        let solution = uniform(&mesh, Vec3::ZERO, Vec3::ZERO);
        let settings = GatherSettings {
            direct_samples: 3,
            indirect_samples: 0,
        };
        let gather = FinalGather::new(&mesh, &caster, &solution, settings, 3);
        let corners = [
            Vec3::new(0.45, 0.45, 2.0),
            Vec3::new(0.45, 0.55, 2.0),
            Vec3::new(0.55, 0.55, 2.0),
            Vec3::new(0.55, 0.45, 2.0),
        ];
        let p = Vec3::new(0.5, 0.5, 0.0);
        let x = mesh.evaluation_point(mesh.piece_of_patch_near(0, p), p);
        let full =
            (2.0 * std::f64::consts::PI * analytic::form_factor(x, Vec3::Z, &corners)) as f32;
        let mut checked = 0;
        for key in 0..32 {
            let g = gather.gather(p, Vec3::Z, 0, 500 + key);
            assert!(
                (g.direct.x - 0.5 * full).abs() < 0.005 * full,
                "key {key}: {} against half of {full}",
                g.direct.x
            );
            assert!(
                (g.standard_error.x - 0.25 * full).abs() < 0.01 * 0.25 * full,
                "key {key}: stated error {} against {}",
                g.standard_error.x,
                0.25 * full
            );
            checked += 1;
        }
        assert_eq!(checked, 32);
    }

    /// A free point (on no patch) lying on a surface 100 m from the origin is
    /// lifted off it by `RECEIVER_LIFT` of the scene's diagonal (1.4e-4 m
    /// here), well above f32's spacing at 100 m (7.6e-6 m), so its shadow
    /// rays leave the surface and an unblocked lamp reads its exact π·Le·F.
    /// A lift that did not scale with the scene (1e-6 m or less) would be
    /// lost in the rounding, and the rays would start on the floor; the
    /// closed form is taken where the point receives, lifted (the lift moves
    /// E by 2.8e-4 here, more than the tolerance). Tolerance: f32, 1e-4.
    #[test]
    fn a_free_point_on_a_surface_far_from_the_origin_still_sees_its_lamp() {
        let s = scene(
            r#"(
            materials: {
                "black": (reflectance: (0, 0, 0)),
                "lamp": (reflectance: (0, 0, 0), emission: (2, 2, 2)),
            },
            objects: [
                (name: "floor", shape: Quad([(-50, -50, 100), (50, -50, 100), (50, 50, 100), (-50, 50, 100)]), material: "black"),
                (name: "lamp", shape: Quad([(0, 0, 101), (0, 1, 101), (1, 1, 101), (1, 0, 101)]), material: "lamp"),
            ],
        )"#,
        );
        let mesh = Mesh::build(&s, 25.0).unwrap();
        let caster = RayCaster::new(&mesh);
        let solution = uniform(&mesh, Vec3::ZERO, Vec3::ZERO);
        let gather = FinalGather::new(&mesh, &caster, &solution, GatherSettings::default(), 3);
        let lamp = [
            Vec3::new(0.0, 0.0, 101.0),
            Vec3::new(0.0, 1.0, 101.0),
            Vec3::new(1.0, 1.0, 101.0),
            Vec3::new(1.0, 0.0, 101.0),
        ];
        let mut checked = 0;
        for p in [Vec3::new(0.5, 0.5, 100.0), Vec3::new(0.2, 0.7, 100.0)] {
            // Where the free point receives: lifted along its normal.
            let x = p + Vec3::Z * (crate::mesh::RECEIVER_LIFT * mesh.scene_diagonal);
            assert!(x.z - p.z > 10.0 * 7.6e-6, "lifted by {}", x.z - p.z);
            let expected = 2.0 * PI * analytic::form_factor(x, Vec3::Z, &lamp) as f32;
            let g = gather.gather(p, Vec3::Z, u32::MAX, 9);
            assert!(
                (g.direct.x - expected).abs() < 1e-4 * expected,
                "{p}: {} against {expected}",
                g.direct.x
            );
            checked += 1;
        }
        assert_eq!(checked, 2);
    }
}
