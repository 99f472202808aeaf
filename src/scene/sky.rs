//! Sky light: radiance arriving from outside the model, from every direction
//! in which a ray meets no surface.
//!
//! Radiance is in W·sr⁻¹·m⁻² per RGB channel; y is up and θ is the angle of a
//! direction ω from the zenith (+y), so cos θ = ω·ŷ.
//! - `Uniform(L)`: L from every direction of the whole sphere, below the
//!   horizon too, so a bare model is lit from all sides (the ambient-occlusion
//!   bake of game tools).
//! - `CieOvercast(Lz)`: the CIE standard overcast sky (Moon & Spencer 1942),
//!   L(θ) = Lz·(1 + 2 cos θ)/3 above the horizon, Lz its zenith radiance;
//!   nothing below the horizon (there is no ground: a model that wants one
//!   models it).

use super::desc::SkyDesc;
use crate::error::{Error, Result};
use glam::Vec3;

/// The sky, validated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sky {
    /// The same radiance from every direction, W·sr⁻¹·m⁻² per channel.
    Uniform(Vec3),
    /// The CIE overcast sky of this zenith radiance, W·sr⁻¹·m⁻² per channel.
    CieOvercast(Vec3),
}

impl Sky {
    /// The white sky a bare model with no light of its own is lit by.
    pub const WHITE: Sky = Sky::Uniform(Vec3::ONE);

    /// Radiance arriving along the unit direction `omega` (pointing away from
    /// the receiver, towards the sky), W·sr⁻¹·m⁻² per channel.
    #[inline]
    pub fn radiance(&self, omega: Vec3) -> Vec3 {
        match *self {
            Sky::Uniform(l) => l,
            Sky::CieOvercast(lz) => {
                let c = omega.y;
                if c <= 0.0 {
                    Vec3::ZERO
                } else {
                    lz * ((1.0 + 2.0 * c) / 3.0)
                }
            }
        }
    }

    /// The largest radiance in any direction, W·sr⁻¹·m⁻² per channel (the
    /// zenith's for the overcast sky).
    pub fn max_radiance(&self) -> Vec3 {
        match *self {
            Sky::Uniform(l) | Sky::CieOvercast(l) => l,
        }
    }

    /// A short name for messages and reports, e.g. `Uniform((1, 1, 1))`.
    pub fn describe(&self) -> String {
        let (kind, l) = match self {
            Sky::Uniform(l) => ("Uniform", l),
            Sky::CieOvercast(l) => ("CieOvercast", l),
        };
        format!("{kind}(({}, {}, {}))", l.x, l.y, l.z)
    }

    /// The same sky with every radiance multiplied by `k` (the scene's units'
    /// conversion: cd/m² → W·sr⁻¹·m⁻² is k = 1/683).
    pub fn scaled(self, k: f32) -> Self {
        match self {
            Sky::Uniform(l) => Sky::Uniform(l * k),
            Sky::CieOvercast(l) => Sky::CieOvercast(l * k),
        }
    }

    /// A tag and the radiance, for fingerprints of what lights a mesh.
    pub fn key(&self) -> (u8, Vec3) {
        match *self {
            Sky::Uniform(l) => (1, l),
            Sky::CieOvercast(l) => (2, l),
        }
    }

    /// Validates the scene file's `sky`: finite radiances ≥ 0, not all zero.
    pub fn checked(desc: &SkyDesc) -> Result<Self> {
        let (rgb, sky) = match desc {
            SkyDesc::Uniform(l) => (*l, Sky::Uniform(Vec3::from(*l))),
            SkyDesc::CieOvercast(l) => (*l, Sky::CieOvercast(Vec3::from(*l))),
        };
        if !rgb.iter().all(|c| c.is_finite() && *c >= 0.0) {
            return Err(Error::invalid(
                "sky",
                format!("radiance {rgb:?} must be finite and ≥ 0 W·sr⁻¹·m⁻² per channel"),
            ));
        }
        if rgb.iter().all(|c| *c == 0.0) {
            return Err(Error::invalid(
                "sky",
                "radiance (0, 0, 0) lights nothing: give a channel a radiance > 0, or leave `sky` out",
            ));
        }
        Ok(sky)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_overcast_sky_is_a_third_as_bright_at_the_horizon_and_dark_below() {
        let sky = Sky::CieOvercast(Vec3::new(3.0, 6.0, 9.0));
        assert_eq!(sky.radiance(Vec3::Y), Vec3::new(3.0, 6.0, 9.0));
        // cos θ → 0⁺: L → Lz/3.
        let horizon = sky.radiance(Vec3::new(1.0, 1e-7, 0.0).normalize());
        assert!((horizon - Vec3::new(1.0, 2.0, 3.0)).abs().max_element() < 1e-5);
        assert_eq!(sky.radiance(Vec3::NEG_Y), Vec3::ZERO);
        assert_eq!(sky.radiance(Vec3::new(1.0, -1e-3, 0.0)), Vec3::ZERO);
        let uniform = Sky::Uniform(Vec3::splat(2.0));
        assert_eq!(uniform.radiance(Vec3::NEG_Y), Vec3::splat(2.0));
    }

    #[test]
    fn bad_skies_are_refused_naming_sky() {
        for bad in [
            SkyDesc::Uniform([1.0, -1.0, 0.0]),
            SkyDesc::CieOvercast([f32::NAN, 1.0, 1.0]),
            SkyDesc::Uniform([f32::INFINITY, 1.0, 1.0]),
            SkyDesc::CieOvercast([0.0, 0.0, 0.0]),
        ] {
            let e = Sky::checked(&bad).unwrap_err().to_string();
            assert!(e.contains("sky") && e.contains("radiance"), "{e}");
        }
        assert_eq!(
            Sky::checked(&SkyDesc::CieOvercast([0.0, 1.0, 0.0])).unwrap(),
            Sky::CieOvercast(Vec3::Y)
        );
    }
}
