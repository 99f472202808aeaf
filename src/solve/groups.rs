//! Light groups in the solver ([`crate::scene::LightGroups`]): a mesh with
//! each group's lights dimmed by a weight, and the weighted sum of the
//! groups' solutions.
//!
//! Radiosity is linear in the emission: the solution of the scene whose
//! group g shines at w_g × its power is Σ_g w_g·S_g, S_g the solution with
//! only group g on. Every per-vertex array of a [`Solution`] (E, ΔE, the
//! ambient term, which is linear in the unshot power) and every power of its
//! energy books is such a sum, so the books still balance per channel.
//! How close Σ_g S_g comes to one solve with every light on is the solver's
//! own business: exactly (to f32 rounding) where its form factors do not
//! depend on the order of the shots (`PatchAverage` source radiosity, no
//! occlusion) and both are converged; else within the noise of its jittered
//! source samples and the residual.

use super::{Solution, SolveStats, StopReason};
use crate::mesh::Mesh;
use crate::scene::{PointLight, Sky};
use glam::{DVec3, Vec3};

/// Everything that lights a mesh, kept so that groups can be dimmed and
/// restored: each patch's emitted radiance, the point lights, the sky.
#[derive(Clone, Debug)]
pub struct MeshLights {
    emission: Vec<Vec3>,
    point_lights: Vec<PointLight>,
    sky: Option<Sky>,
}

impl MeshLights {
    /// The lights of `mesh` as they are.
    pub fn of(mesh: &Mesh) -> Self {
        Self {
            emission: mesh.patches.iter().map(|p| p.emission).collect(),
            point_lights: mesh.point_lights.clone(),
            sky: mesh.sky,
        }
    }

    /// Sets `mesh`'s lights to these with each group's scaled by its weight
    /// (`weights[g]`, one per group of `mesh.light_groups`). A point light or
    /// sky at weight 0 is left out (it would shoot, or cast rays, for
    /// nothing); a patch at weight 0 emits nothing. At weight 1 every value
    /// is the original bit for bit.
    pub fn apply(&self, mesh: &mut Mesh, weights: &[f32]) {
        let groups = &mesh.light_groups;
        for (patch, &emission) in mesh.patches.iter_mut().zip(&self.emission) {
            patch.emission = emission * weights[groups.face(patch.object, patch.material) as usize];
        }
        mesh.point_lights = self
            .point_lights
            .iter()
            .enumerate()
            .filter_map(|(i, l)| {
                let w = weights[groups.point_light(i) as usize];
                (w > 0.0).then(|| PointLight {
                    intensity: l.intensity * w,
                    ..l.clone()
                })
            })
            .collect();
        let sky_weight = weights[groups.sky() as usize];
        mesh.sky = self
            .sky
            .filter(|_| sky_weight > 0.0)
            .map(|s| s.scaled(sky_weight));
    }

    /// Puts `mesh`'s lights back as they were.
    pub fn restore(&self, mesh: &mut Mesh) {
        for (patch, &emission) in mesh.patches.iter_mut().zip(&self.emission) {
            patch.emission = emission;
        }
        mesh.point_lights = self.point_lights.clone();
        mesh.sky = self.sky;
    }

    /// Whether any light of group `g` has power on `mesh` (a group of
    /// lights of zero intensity, or of faces the mesher skipped, has none).
    pub fn group_emits(&self, mesh: &Mesh, g: u32) -> bool {
        let groups = &mesh.light_groups;
        mesh.patches
            .iter()
            .zip(&self.emission)
            .any(|(p, e)| e.max_element() > 0.0 && groups.face(p.object, p.material) == g)
            || self
                .point_lights
                .iter()
                .enumerate()
                .any(|(i, l)| groups.point_light(i) == g && l.power().max_element() > 0.0)
            || (self.sky.is_some() && groups.sky() == g)
    }
}

/// One weight per group: 1 for group `g`, 0 for the others.
pub fn only(g: usize, groups: usize) -> Vec<f32> {
    (0..groups)
        .map(|k| if k == g { 1.0 } else { 0.0 })
        .collect()
}

/// Σ_g weights[g]·solutions[g], every per-vertex value and every power of
/// the energy books (module docs); shots, rays and seconds are summed over
/// the groups solved, the stop reason is the worst of theirs (interrupted,
/// then the shot limit). `solutions` is non-empty, all on one mesh.
pub fn mixed(solutions: &[Solution], weights: &[f32]) -> Solution {
    let first = &solutions[0];
    let n = first.irradiance.len();
    let mut irradiance = vec![Vec3::ZERO; n];
    let mut unshot = vec![Vec3::ZERO; n];
    let mut ambient = Vec3::ZERO;
    let mut emission_pending = vec![false; first.emission_pending.len()];
    let mut power = [DVec3::ZERO; 5];
    let (mut shots, mut rays, mut seconds, mut unshot_sum) = (0, 0, 0.0, 0.0);
    let mut stop_reason = StopReason::Converged;
    for (s, &w) in solutions.iter().zip(weights) {
        for (sum, e) in irradiance.iter_mut().zip(&s.irradiance) {
            *sum += w * *e;
        }
        for (sum, e) in unshot.iter_mut().zip(&s.unshot) {
            *sum += w * *e;
        }
        ambient += w * s.ambient;
        if w > 0.0 {
            for (any, &p) in emission_pending.iter_mut().zip(&s.emission_pending) {
                *any |= p;
            }
        }
        let st = &s.stats;
        for (sum, p) in power.iter_mut().zip([
            st.emitted_power,
            st.absorbed_power,
            st.unshot_power,
            st.lost_power,
            st.sky_power,
        ]) {
            *sum += w as f64 * DVec3::from_array(p);
        }
        // The unshot fraction is unshot over emitted, channels summed: its
        // mix weighs each group's by the power it emits in the mix.
        unshot_sum += w as f64 * st.unshot_fraction * st.emitted_power.iter().sum::<f64>();
        shots += st.shots;
        rays += st.rays;
        seconds += st.seconds;
        stop_reason = match (stop_reason, st.stop_reason) {
            (StopReason::Interrupted, _) | (_, StopReason::Interrupted) => StopReason::Interrupted,
            (StopReason::ShotLimit, _) | (_, StopReason::ShotLimit) => StopReason::ShotLimit,
            _ => StopReason::Converged,
        };
    }
    let emitted = power[0].element_sum();
    Solution {
        irradiance,
        unshot,
        emission_pending,
        ambient,
        stats: SolveStats {
            shots,
            rays,
            unshot_fraction: if emitted > 0.0 {
                unshot_sum / emitted
            } else {
                0.0
            },
            stop_reason,
            emitted_power: power[0].to_array(),
            absorbed_power: power[1].to_array(),
            unshot_power: power[2].to_array(),
            lost_power: power[3].to_array(),
            sky_power: power[4].to_array(),
            seconds,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::two_quads;

    fn solution(n: usize, k: f32, reason: StopReason) -> Solution {
        Solution {
            irradiance: (0..n).map(|i| Vec3::new(k, i as f32, 1.0)).collect(),
            unshot: vec![Vec3::splat(k); n],
            emission_pending: vec![k > 1.0, false],
            ambient: Vec3::splat(0.5 * k),
            stats: SolveStats {
                shots: 3,
                rays: 10,
                unshot_fraction: 0.01,
                stop_reason: reason,
                emitted_power: [k as f64; 3],
                absorbed_power: [0.5 * k as f64; 3],
                unshot_power: [0.01 * k as f64; 3],
                lost_power: [0.49 * k as f64; 3],
                sky_power: [0.0; 3],
                seconds: 1.0,
            },
        }
    }

    /// Weights 0.5 and 2 are powers of two, so each product is exact and
    /// the one sum of two terms rounds once: the mix is compared exactly
    /// with the sum computed the same way.
    #[test]
    fn a_mix_is_the_weighted_sum_of_everything_linear() {
        let (a, b) = (
            solution(4, 1.0, StopReason::Converged),
            solution(4, 3.0, StopReason::ShotLimit),
        );
        let m = mixed(&[a.clone(), b.clone()], &[0.5, 2.0]);
        for v in 0..4 {
            assert_eq!(
                m.irradiance[v],
                0.5 * a.irradiance[v] + 2.0 * b.irradiance[v]
            );
            assert_eq!(m.unshot[v], 0.5 * a.unshot[v] + 2.0 * b.unshot[v]);
        }
        assert_eq!(m.ambient, Vec3::splat(0.25 + 3.0));
        assert_eq!(m.emission_pending, vec![true, false]);
        assert_eq!(m.stats.emitted_power, [6.5; 3]);
        assert_eq!(m.stats.shots, 6);
        assert_eq!(m.stats.stop_reason, StopReason::ShotLimit);
        // The books balance for the mix as for each group.
        let s = &m.stats;
        let residue =
            s.emitted_power[0] - s.absorbed_power[0] - s.unshot_power[0] - s.lost_power[0];
        assert!(residue.abs() < 1e-12, "{residue}");
        // Both groups had unshot fraction 0.01: so has any mix of them.
        assert!((s.unshot_fraction - 0.01).abs() < 1e-15);
        // A group at weight 0 adds nothing, and does not hold its emission pending.
        let off = mixed(&[a.clone(), b.clone()], &[1.0, 0.0]);
        assert_eq!(off.irradiance, a.irradiance);
        assert_eq!(off.emission_pending, vec![false, false]);
    }

    #[test]
    fn dimmed_lights_are_restored_bit_for_bit() {
        let mut mesh = two_quads();
        mesh.patches[0].emission = Vec3::new(1.0, 2.0, 3.0);
        mesh.sky = Some(Sky::Uniform(Vec3::ONE));
        let lights = MeshLights::of(&mesh);
        lights.apply(&mut mesh, &[0.25]);
        assert_eq!(mesh.patches[0].emission, Vec3::new(0.25, 0.5, 0.75));
        assert_eq!(mesh.sky, Some(Sky::Uniform(Vec3::splat(0.25))));
        lights.apply(&mut mesh, &[0.0]);
        assert_eq!((mesh.patches[0].emission, mesh.sky), (Vec3::ZERO, None));
        lights.restore(&mut mesh);
        assert_eq!(mesh.patches[0].emission, Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(mesh.sky, Some(Sky::Uniform(Vec3::ONE)));
        assert!(lights.group_emits(&mesh, 0));
    }
}
