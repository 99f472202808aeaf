//! Point and spot lights: validated from the scene file's `lights` (or
//! converted from a glTF model's `KHR_lights_punctual` lights), with their
//! angular falloff and the power they emit.
//!
//! A light's radiant intensity I(ω) is in W·sr⁻¹ per channel. A luminaire
//! (from a photometric file) has I(ω) = I·w(ω), w its web over its peak
//! ([`super::luminaire`]); a point light
//! has I(ω) = I in every direction; a spot has I(ω) = I·f(cos θ), θ the angle
//! between ω and its axis, with the smooth edge of glTF and three.js:
//! f = 1 for θ ≤ inner, 0 for θ ≥ outer, and between them
//! f = smoothstep(t) = t²(3 − 2t), t = (cos θ − cos outer)/(cos inner − cos outer).

use super::desc::LightDesc;
use super::luminaire::Luminaire;
use crate::error::{Error, Result};
use glam::{DVec3, Vec3};
use std::f64::consts::PI;
use std::sync::Arc;

/// The luminous efficacy that converts a glTF light's candela to W·sr⁻¹:
/// I[W·sr⁻¹] = I[cd] / 683 per channel (683 lm/W, the definition of the
/// candela at 555 nm; glTF's `color` × `intensity` is read as such per channel).
/// One constant with the scene file's `units: Photometric` ([`crate::units`]).
pub use crate::units::LUMENS_PER_WATT;

/// A spot light's cone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotCone {
    /// Unit axis the light points along.
    pub direction: Vec3,
    /// cos of the inner half-angle (full intensity within).
    pub cos_inner: f32,
    /// cos of the outer half-angle (no light beyond); ≤ `cos_inner`.
    pub cos_outer: f32,
}

impl SpotCone {
    /// The falloff f(cos θ) in [0, 1] (module docs).
    pub fn falloff(&self, cos_theta: f32) -> f32 {
        if cos_theta >= self.cos_inner {
            1.0
        } else if cos_theta <= self.cos_outer {
            0.0
        } else {
            let t = (cos_theta - self.cos_outer) / (self.cos_inner - self.cos_outer);
            t * t * (3.0 - 2.0 * t)
        }
    }

    /// ∫ f dω over the sphere, sr: 2π·∫ f(c) dc over c = cos θ in [−1, 1]
    /// = 2π·[(1 − cos inner) + (cos inner − cos outer)/2], since smoothstep
    /// integrates to 1/2 over [0, 1].
    pub fn solid_angle(&self) -> f64 {
        let (ci, co) = (self.cos_inner as f64, self.cos_outer as f64);
        2.0 * PI * ((1.0 - ci) + 0.5 * (ci - co))
    }
}

/// A point light (a spot when it has a cone), in world space.
#[derive(Clone, Debug, PartialEq)]
pub struct PointLight {
    /// `lights[i]` for a scene file's, the glTF light's name for a model's.
    pub name: String,
    /// Position, metres.
    pub position: Vec3,
    /// Radiant intensity on the axis (everywhere for a point; a luminaire's
    /// peak), W·sr⁻¹ per channel.
    pub intensity: Vec3,
    /// The cone of a spot; `None` for a point light.
    pub spot: Option<SpotCone>,
    /// A luminaire's photometric web and placement; `None` for a point or spot.
    pub luminaire: Option<Arc<Luminaire>>,
}

impl PointLight {
    /// Radiant intensity towards unit direction `omega`, W·sr⁻¹ per channel.
    pub fn intensity_towards(&self, omega: Vec3) -> Vec3 {
        if let Some(l) = &self.luminaire {
            return self.intensity * l.relative_towards(omega);
        }
        match &self.spot {
            None => self.intensity,
            Some(cone) => self.intensity * cone.falloff(omega.dot(cone.direction)),
        }
    }

    /// Emitted power Φ = ∫ I(ω) dω, W per channel: 4π·I for a point light;
    /// for a luminaire, the exact integral of its interpolated web.
    pub fn power(&self) -> DVec3 {
        let sr = match (&self.luminaire, &self.spot) {
            (Some(l), _) => l.relative_solid_angle(),
            (None, Some(cone)) => cone.solid_angle(),
            (None, None) => 4.0 * PI,
        };
        self.intensity.as_dvec3() * sr
    }

    /// Calls `f(position, weight)` for each point source that stands for
    /// this light as seen from `x`: the light itself with weight 1, or a
    /// luminaire's opening cells when `x` is in its near field
    /// ([`Luminaire::for_each_source`]). Each source delivers
    /// weight × I(ω)·cos θ/r² along its own direction ω.
    pub fn for_each_source(&self, x: Vec3, mut f: impl FnMut(Vec3, f32)) {
        match &self.luminaire {
            Some(l) => l.for_each_source(self.position, x, f),
            None => f(self.position, 1.0),
        }
    }

    /// Validates the scene file's `lights[index]`.
    pub fn checked(index: usize, desc: &LightDesc) -> Result<Self> {
        let name = format!("lights[{index}]");
        let fail = |m: String| Err(Error::invalid(&name, m));
        let (position, intensity) = match desc {
            LightDesc::Point {
                position,
                intensity,
                ..
            }
            | LightDesc::Spot {
                position,
                intensity,
                ..
            } => (*position, *intensity),
        };
        if !position.iter().all(|c| c.is_finite()) {
            return fail(format!("position {position:?} must be finite"));
        }
        if !intensity.iter().all(|c| c.is_finite() && *c >= 0.0) {
            return fail(format!(
                "intensity {intensity:?} must be finite and ≥ 0 W·sr⁻¹ per channel"
            ));
        }
        let spot = match desc {
            LightDesc::Point { .. } => None,
            LightDesc::Spot {
                direction,
                inner_angle_degrees: inner,
                outer_angle_degrees: outer,
                ..
            } => {
                let d = Vec3::from(*direction);
                if !(d.is_finite() && d.length() > 0.0) {
                    return fail(format!(
                        "direction {direction:?} must be finite and non-zero"
                    ));
                }
                if !(inner.is_finite()
                    && outer.is_finite()
                    && 0.0 < *inner
                    && inner <= outer
                    && *outer <= 90.0)
                {
                    return fail(format!(
                        "angles must satisfy 0 < inner_angle_degrees ≤ outer_angle_degrees ≤ 90 (got {inner} and {outer})"
                    ));
                }
                Some(SpotCone {
                    direction: d.normalize(),
                    cos_inner: inner.to_radians().cos(),
                    cos_outer: outer.to_radians().cos(),
                })
            }
        };
        Ok(Self {
            name,
            position: Vec3::from(position),
            intensity: Vec3::from(intensity),
            spot,
            luminaire: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spot(inner: f32, outer: f32) -> PointLight {
        PointLight::checked(
            0,
            &LightDesc::Spot {
                position: [0.0; 3],
                direction: [0.0, 0.0, -2.0],
                intensity: [1.0, 2.0, 3.0],
                inner_angle_degrees: inner,
                outer_angle_degrees: outer,
                group: None,
            },
        )
        .unwrap()
    }

    #[test]
    fn the_falloff_is_full_inside_zero_outside_and_smooth_between() {
        let l = spot(20.0, 40.0);
        let cone = l.spot.unwrap();
        let at = |deg: f32| cone.falloff(deg.to_radians().cos());
        assert_eq!(at(0.0), 1.0);
        assert_eq!(at(19.9), 1.0);
        assert_eq!(at(40.1), 0.0);
        assert_eq!(at(89.0), 0.0);
        // Half-way in cos θ, smoothstep is 1/2.
        let mid = 0.5 * (20f32.to_radians().cos() + 40f32.to_radians().cos());
        assert!((cone.falloff(mid) - 0.5).abs() < 1e-6);
        // Monotone across the edge.
        let mut last = 1.0;
        for k in 0..=200 {
            let f = at(20.0 + 0.1 * k as f32);
            assert!(f <= last + 1e-7, "{k}");
            last = f;
        }
        // The intensity follows the axis (normalised).
        assert_eq!(l.intensity_towards(Vec3::NEG_Z), Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(l.intensity_towards(Vec3::X), Vec3::ZERO);
    }

    #[test]
    fn the_closed_form_power_matches_a_numerical_integral() {
        for (inner, outer) in [(20.0, 40.0), (10.0, 10.0), (45.0, 90.0), (1.0, 89.0)] {
            let l = spot(inner, outer);
            let cone = l.spot.unwrap();
            // Midpoint rule in θ: ∫ f(cos θ)·2π·sin θ dθ over [0, π].
            let n = 200_000;
            let h = std::f64::consts::PI / n as f64;
            let numeric: f64 = (0..n)
                .map(|k| {
                    let t = (k as f64 + 0.5) * h;
                    cone.falloff(t.cos() as f32) as f64 * 2.0 * PI * t.sin() * h
                })
                .sum();
            let closed = cone.solid_angle();
            assert!(
                ((numeric - closed) / closed).abs() < 1e-4,
                "{inner}..{outer}: {numeric} vs {closed}"
            );
            assert!((l.power().y - 2.0 * closed).abs() < 1e-9);
        }
        let point = PointLight {
            name: "p".into(),
            position: Vec3::ZERO,
            intensity: Vec3::ONE,
            spot: None,
            luminaire: None,
        };
        assert!((point.power().x - 4.0 * PI).abs() < 1e-12);
    }

    #[test]
    fn bad_lights_are_refused_by_name() {
        let bad = |d: LightDesc| PointLight::checked(2, &d).unwrap_err().to_string();
        let e = bad(LightDesc::Point {
            position: [0.0; 3],
            intensity: [1.0, -1.0, 0.0],
            group: None,
        });
        assert!(e.contains("lights[2]") && e.contains("intensity"), "{e}");
        let e = bad(LightDesc::Point {
            position: [f32::NAN, 0.0, 0.0],
            intensity: [1.0; 3],
            group: None,
        });
        assert!(e.contains("lights[2]") && e.contains("position"), "{e}");
        for (inner, outer) in [(0.0, 10.0), (20.0, 10.0), (10.0, 91.0), (f32::NAN, 10.0)] {
            let e = bad(LightDesc::Spot {
                position: [0.0; 3],
                direction: [0.0, 1.0, 0.0],
                intensity: [1.0; 3],
                inner_angle_degrees: inner,
                outer_angle_degrees: outer,
                group: None,
            });
            assert!(e.contains("lights[2]") && e.contains("angle"), "{e}");
        }
        let e = bad(LightDesc::Spot {
            position: [0.0; 3],
            direction: [0.0; 3],
            intensity: [1.0; 3],
            inner_angle_degrees: 10.0,
            outer_angle_degrees: 20.0,
            group: None,
        });
        assert!(e.contains("lights[2]") && e.contains("direction"), "{e}");
    }
}
