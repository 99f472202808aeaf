//! The units a scene is written in and its results reported in.
//!
//! Inside, everything is radiometric RGB: Le in W·sr⁻¹·m⁻², I in W·sr⁻¹,
//! E in W·m⁻², per channel. A scene with `units: Photometric` is converted
//! once at its edges, with one convention (docs/scene-format.md, "Units"):
//!
//! - **in**: an emission in cd/m² or an intensity in cd, per channel, is
//!   divided by [`LUMENS_PER_WATT`] (683 lm/W, the candela's definition at
//!   555 nm) to give W·sr⁻¹·m⁻² or W·sr⁻¹ per channel;
//! - **out**: a reported photometric quantity is 683 × Y(rgb), Y the Rec. 709
//!   luminance weights of [`crate::color::luminance`]: lux for an
//!   irradiance, cd/m² for a radiance. Each RGB channel reported beside it is
//!   683 × that channel (its own column, named with the unit), so that their
//!   Rec. 709 sum is the photometric value.
//!
//! So a white light of 683 cd (1 W·sr⁻¹ per channel) gives 683 lx at 1 m
//! head-on. This is not RADIANCE's 179 lm/W (its equal-energy white): a
//! photometric figure here is what the green-weighted Y of the RGB triple
//! would be if each channel's watts were at 555 nm.

use crate::color::luminance;
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Luminous efficacy that converts between the photometric and the
/// radiometric channel: 683 lm/W (the definition of the candela at 555 nm).
pub const LUMENS_PER_WATT: f32 = 683.0;

/// The units of a scene's emitters and of its reported results.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
pub enum Units {
    /// Le in W·sr⁻¹·m⁻², I in W·sr⁻¹, E in W·m⁻², L in W·sr⁻¹·m⁻², per channel.
    #[default]
    Radiometric,
    /// Le in cd/m², I in cd per channel; E reported in lux, L in cd/m².
    Photometric,
}

impl Units {
    /// The factor from a number in the scene file to the internal radiometric
    /// value: 1, or 1/683 for photometric emitters.
    pub fn input_to_radiometric(self) -> f32 {
        match self {
            Units::Radiometric => 1.0,
            Units::Photometric => 1.0 / LUMENS_PER_WATT,
        }
    }

    /// The factor from an internal radiometric channel to the reported one:
    /// 1, or 683.
    pub fn reported_per_channel(self) -> f32 {
        match self {
            Units::Radiometric => 1.0,
            Units::Photometric => LUMENS_PER_WATT,
        }
    }

    /// An irradiance per channel as reported (W·m⁻², or 683 × W·m⁻²).
    pub fn irradiance_channels(self, e: Vec3) -> Vec3 {
        e * self.reported_per_channel()
    }

    /// The luminance-weighted irradiance as reported: Y(E) in W·m⁻², or the
    /// illuminance 683·Y(E) in lux.
    pub fn illuminance(self, e: Vec3) -> f32 {
        luminance(e) * self.reported_per_channel()
    }

    /// The unit of a reported irradiance, as printed: `W/m²` or `lx`.
    pub fn irradiance_unit(self) -> &'static str {
        match self {
            Units::Radiometric => "W/m²",
            Units::Photometric => "lx",
        }
    }

    /// The unit of a reported irradiance as a CSV column or JSON key suffix
    /// (ASCII): `W_m2` or `lx`.
    pub fn irradiance_suffix(self) -> &'static str {
        match self {
            Units::Radiometric => "W_m2",
            Units::Photometric => "lx",
        }
    }

    /// The name of the luminance-weighted irradiance column: `E_W_m2`, or
    /// `E_lux` for the illuminance.
    pub fn weighted_irradiance_column(self) -> &'static str {
        match self {
            Units::Radiometric => "E_W_m2",
            Units::Photometric => "E_lux",
        }
    }

    /// The unit of a reported radiance: `W/(sr·m²)` or `cd/m²`.
    pub fn radiance_unit(self) -> &'static str {
        match self {
            Units::Radiometric => "W/(sr·m²)",
            Units::Photometric => "cd/m²",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The round trip in and out is the identity up to f32 rounding (two
    /// roundings of a factor 683, a few ulp: 1e-6 relative), and white light
    /// of 683 cd per channel is 1 W·sr⁻¹ per channel: E = 1 W/m² at 1 m,
    /// reported as 683 lx (Y of white is 1 by the weights' sum).
    #[test]
    fn photometric_in_and_out_are_the_683_convention() {
        let u = Units::Photometric;
        let watts = 683.0 * u.input_to_radiometric();
        assert!((watts - 1.0).abs() < 1e-6, "{watts}");
        let lux = u.illuminance(Vec3::splat(watts));
        assert!((lux - 683.0).abs() < 683.0 * 1e-6, "{lux}");
        // A pure green watt: 683 × 0.7152 lx, and its channel column 683.
        assert!((u.illuminance(Vec3::Y) - 488.4816).abs() < 1e-3);
        assert_eq!(u.irradiance_channels(Vec3::Y), Vec3::new(0.0, 683.0, 0.0));
        // Radiometric changes nothing.
        let r = Units::Radiometric;
        assert_eq!(r.input_to_radiometric(), 1.0);
        assert_eq!(
            r.irradiance_channels(Vec3::new(1.0, 2.0, 3.0)),
            Vec3::new(1.0, 2.0, 3.0)
        );
        assert_eq!(r.weighted_irradiance_column(), "E_W_m2");
        assert_eq!(u.weighted_irradiance_column(), "E_lux");
    }
}
