//! How raw radiance becomes a display value: incident metering and the
//! reflected-light baselines it is compared with.
//!
//! | mode | display value n (before sRGB) |
//! |---|---|
//! | `Incident` (default) | clip(c·m·L), m = π / median(E_diffusor) |
//! | `Mean` | clip(c·L / (2·L̄)), L̄ the mean pixel luminance |
//! | `LogAverage` (Reinhard et al. 2002, key 0.18) | L_s = c·0.18·Y/L̃, L_d = L_s(1 + L_s/L_w²)/(1 + L_s), n = clip(L·L_d/Y); L̃ = exp(mean ln(δ + Y)), L_w the largest L_s |
//! | `Ward` (Ward 1994, contrast-based) | clip(c·s·L / L_dmax), s = [(1.219 + (L_dmax/2)^0.4)/(1.219 + L_wa^0.4)]^2.5 |
//! | `Fixed(M)` | clip(c·M·L) |
//!
//! Ward's formula needs absolute luminance in cd/m²: the scene's radiance is
//! taken as W·sr⁻¹·m⁻² of 555 nm light (683 lm/W, [`LUMENS_PER_WATT`]) and the
//! display maximum is [`WARD_DISPLAY_MAX`] = 100 cd/m²; L_wa is the pixels'
//! log-average luminance. The reflected-light modes read only lit pixels
//! (luminance > 0): the background, back faces and unlit surfaces are left out.
//!
//! The mapping is chosen after rasterizing ([`Mapping::choose`]): incident
//! metering from the diffusors alone, the baselines from the raw pixels. The
//! view then applies whichever was chosen.

use crate::color::luminance;
use crate::meter::Metering;
use crate::scene::MeteringMode;
use glam::Vec3;
use serde::Serialize;

/// Luminous efficacy assumed for Ward's absolute units, lm/W.
pub const LUMENS_PER_WATT: f32 = 683.0;
/// Display maximum luminance assumed by Ward's scale factor, cd/m².
pub const WARD_DISPLAY_MAX: f32 = 100.0;
/// Reinhard's key value.
pub const REINHARD_KEY: f32 = 0.18;

/// A display mapping fixed for one image.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub enum Mapping {
    /// n = clip(scale·L).
    Linear {
        /// Radiance → display value, sr·m²·W⁻¹ (exposure bias included).
        scale: f32,
    },
    /// Reinhard's photographic operator on luminance, colour kept.
    Reinhard {
        /// Y → L_s, sr·m²·W⁻¹ (exposure bias included).
        scale: f32,
        /// L_w, the scaled luminance that maps to white.
        white: f32,
    },
}

impl Mapping {
    /// Display value in [0, 1] of a raw radiance.
    #[inline]
    pub fn display(&self, radiance: Vec3) -> Vec3 {
        match *self {
            Mapping::Linear { scale } => (scale * radiance).clamp(Vec3::ZERO, Vec3::ONE),
            Mapping::Reinhard { scale, white } => {
                let y = luminance(radiance);
                if y <= 0.0 {
                    return Vec3::ZERO;
                }
                let ls = scale * y;
                let ld = ls * (1.0 + ls / (white * white)) / (1.0 + ls);
                (radiance * (ld / y)).clamp(Vec3::ZERO, Vec3::ONE)
            }
        }
    }

    /// Incident metering's clip(c·m·L), from the diffusors' m and the exposure
    /// bias c.
    pub fn incident(metering: &Metering) -> Mapping {
        Mapping::Linear {
            scale: metering.exposure_bias * metering.scale,
        }
    }

    /// The mapping `mode` asks for: incident metering from `metering`, a
    /// reflected-light baseline from the raw `pixels` (W·sr⁻¹·m⁻²). Returns the
    /// mode actually used with it: a baseline falls back to incident metering
    /// when no pixel is lit.
    pub fn choose(
        mode: MeteringMode,
        metering: &Metering,
        pixels: &[Vec3],
    ) -> (Mapping, MeteringMode) {
        match Self::for_pixels(mode, pixels, metering.exposure_bias) {
            Some(mapping) => (mapping, mode),
            None => (Self::incident(metering), MeteringMode::Incident),
        }
    }

    /// The mapping of a reflected-light `mode` for raw pixels; `None` for
    /// `Incident`, which needs the diffusors, or pixels with no light.
    pub fn for_pixels(mode: MeteringMode, pixels: &[Vec3], bias: f32) -> Option<Mapping> {
        let ys: Vec<f32> = pixels
            .iter()
            .map(|&p| luminance(p))
            .filter(|&y| y > 0.0)
            .collect();
        if let MeteringMode::Fixed(m) = mode {
            return Some(Mapping::Linear { scale: bias * m });
        }
        if ys.is_empty() || mode == MeteringMode::Incident {
            return None;
        }
        let n = ys.len() as f64;
        let mean = (ys.iter().map(|&y| y as f64).sum::<f64>() / n) as f32;
        let delta = 1e-6 * mean;
        let log_average =
            (ys.iter().map(|&y| ((delta + y) as f64).ln()).sum::<f64>() / n).exp() as f32;
        Some(match mode {
            MeteringMode::Mean => Mapping::Linear {
                scale: bias / (2.0 * mean),
            },
            MeteringMode::LogAverage => {
                let scale = bias * REINHARD_KEY / log_average;
                let white = scale * ys.iter().copied().fold(0.0, f32::max);
                Mapping::Reinhard {
                    scale,
                    white: white.max(f32::MIN_POSITIVE),
                }
            }
            MeteringMode::Ward => {
                let l_wa = LUMENS_PER_WATT * log_average;
                let s = ((1.219 + (WARD_DISPLAY_MAX / 2.0).powf(0.4)) / (1.219 + l_wa.powf(0.4)))
                    .powf(2.5);
                Mapping::Linear {
                    scale: bias * s * LUMENS_PER_WATT / WARD_DISPLAY_MAX,
                }
            }
            MeteringMode::Incident | MeteringMode::Fixed(_) => unreachable!(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(values: &[f32]) -> Vec<Vec3> {
        values.iter().map(|&v| Vec3::splat(v)).collect()
    }

    #[test]
    fn mean_maps_the_mean_to_one_half_whatever_the_level() {
        for level in [0.01f32, 1.0, 300.0] {
            let img = image(&[level, 2.0 * level, 3.0 * level]);
            let m = Mapping::for_pixels(MeteringMode::Mean, &img, 1.0).unwrap();
            assert!((m.display(Vec3::splat(2.0 * level)).x - 0.5).abs() < 1e-5);
        }
    }

    #[test]
    fn reinhard_maps_the_log_average_near_the_key_and_the_brightest_to_white() {
        let img = image(&[0.5, 1.0, 2.0]);
        let m = Mapping::for_pixels(MeteringMode::LogAverage, &img, 1.0).unwrap();
        // Log-average 1.0 → L_s = 0.18, L_w = 0.36 → L_d = 0.18(1 + 0.18/0.36²)/1.18
        // = 0.3644.
        assert!((m.display(Vec3::ONE).x - 0.3644).abs() < 1e-3);
        assert!((m.display(Vec3::splat(2.0)).x - 1.0).abs() < 1e-5);
    }

    #[test]
    fn ward_scale_is_one_at_half_the_display_maximum() {
        // World adaptation = L_dmax/2 gives s = 1: n = L / L_dmax in cd/m².
        let l = WARD_DISPLAY_MAX / 2.0 / LUMENS_PER_WATT;
        let m = Mapping::for_pixels(MeteringMode::Ward, &image(&[l]), 1.0).unwrap();
        assert!((m.display(Vec3::splat(l)).x - 0.5).abs() < 1e-4);
    }

    fn metering(scale: f32, exposure_bias: f32) -> Metering {
        Metering {
            diffusors: Vec::new(),
            missed: 0,
            median_irradiance: std::f32::consts::PI / scale,
            scale,
            exposure_bias,
        }
    }

    /// Incident metering is clip(c·m·L): the exposure bias c multiplies the
    /// scale, so c = 2 doubles every display value below the clip and c = 1
    /// leaves m alone.
    #[test]
    fn incident_mapping_is_c_times_m() {
        let radiance = Vec3::new(0.01, 0.02, 0.04);
        let plain = Mapping::incident(&metering(10.0, 1.0));
        assert_eq!(plain, Mapping::Linear { scale: 10.0 });
        let biased = Mapping::incident(&metering(10.0, 2.0));
        assert_eq!(biased, Mapping::Linear { scale: 20.0 });
        let (a, b) = (plain.display(radiance), biased.display(radiance));
        assert!((b - 2.0 * a).abs().max_element() < 1e-7, "{a} {b}");
        // Clipped at 1 per channel.
        assert_eq!(biased.display(Vec3::splat(1.0)), Vec3::ONE);
        // `choose` in incident mode is the same mapping, and a baseline with no
        // lit pixel falls back to it, bias included.
        let (chosen, mode) = Mapping::choose(MeteringMode::Incident, &metering(10.0, 2.0), &[]);
        assert_eq!((chosen, mode), (biased, MeteringMode::Incident));
        let (fallback, mode) =
            Mapping::choose(MeteringMode::Mean, &metering(10.0, 2.0), &[Vec3::ZERO]);
        assert_eq!((fallback, mode), (biased, MeteringMode::Incident));
    }

    /// Every baseline honours the exposure bias too: c = 2 doubles the linear
    /// modes' scale and Reinhard's pre-scale.
    #[test]
    fn baselines_scale_with_the_exposure_bias() {
        let img = image(&[0.5, 1.0, 2.0]);
        for mode in [
            MeteringMode::Mean,
            MeteringMode::Ward,
            MeteringMode::Fixed(3.0),
        ] {
            let one = Mapping::for_pixels(mode, &img, 1.0).unwrap();
            let two = Mapping::for_pixels(mode, &img, 2.0).unwrap();
            match (one, two) {
                (Mapping::Linear { scale: a }, Mapping::Linear { scale: b }) => {
                    assert!((b - 2.0 * a).abs() <= 1e-6 * b, "{mode:?}: {a} {b}")
                }
                other => panic!("{mode:?}: {other:?}"),
            }
        }
        let one = Mapping::for_pixels(MeteringMode::LogAverage, &img, 1.0).unwrap();
        let two = Mapping::for_pixels(MeteringMode::LogAverage, &img, 2.0).unwrap();
        match (one, two) {
            (Mapping::Reinhard { scale: a, .. }, Mapping::Reinhard { scale: b, .. }) => {
                assert!((b - 2.0 * a).abs() <= 1e-6 * b, "{a} {b}")
            }
            other => panic!("{other:?}"),
        }
    }

    /// The baselines read luminance with the Rec. 709 weights: a pure red
    /// image and a pure blue one of the same radiance have mean luminances in
    /// the ratio 0.2126 / 0.0722, so mean-value metering scales blue
    /// 0.2126/0.0722 = 2.94 × more (a red/blue swap of the weights would invert
    /// that ratio).
    #[test]
    fn mean_metering_weighs_channels_by_luminance() {
        let red = [Vec3::new(1.0, 0.0, 0.0)];
        let blue = [Vec3::new(0.0, 0.0, 1.0)];
        let scale = |px: &[Vec3]| match Mapping::for_pixels(MeteringMode::Mean, px, 1.0) {
            Some(Mapping::Linear { scale }) => scale,
            other => panic!("{other:?}"),
        };
        assert!((scale(&red) - 1.0 / (2.0 * 0.2126)).abs() < 1e-4);
        assert!((scale(&blue) / scale(&red) - 0.2126 / 0.0722).abs() < 1e-4);
    }
}
