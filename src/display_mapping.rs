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
//! clip(x) is the per-channel clip to [0, 1] by default ([`Clip::Hard`], the
//! method's); [`Clip::Hue`] divides all channels by the largest when it exceeds
//! 1, so the hue is kept; [`Clip::Soft`] keeps the largest channel s below the
//! knee k = [`SOFT_CLIP_KNEE`] and maps s ≥ k to k + (1 − k)(1 − e^{−(s − k)/(1 − k)}),
//! all channels scaled alike: continuous with slope 1 at the knee, approaching 1
//! (reached once f32 rounds it). Negative channels are clamped to 0 in every mode.
//!
//! The mapping is chosen after rasterizing ([`Mapping::choose`]): incident
//! metering from the diffusors alone, the baselines from the raw pixels. The
//! view then applies whichever was chosen.

use crate::color::luminance;
use crate::meter::Metering;
use crate::scene::{Clip, MeteringMode, SOFT_CLIP_KNEE};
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
        /// How values above 1 are clipped.
        clip: Clip,
    },
    /// Reinhard's photographic operator on luminance, colour kept.
    Reinhard {
        /// Y → L_s, sr·m²·W⁻¹ (exposure bias included).
        scale: f32,
        /// L_w, the scaled luminance that maps to white.
        white: f32,
        /// How values above 1 are clipped.
        clip: Clip,
    },
}

impl Mapping {
    /// Display value in [0, 1] of a raw radiance.
    #[inline]
    pub fn display(&self, radiance: Vec3) -> Vec3 {
        match *self {
            Mapping::Linear { scale, clip } => clipped(clip, scale * radiance),
            Mapping::Reinhard { scale, white, clip } => {
                let y = luminance(radiance);
                if y <= 0.0 {
                    return Vec3::ZERO;
                }
                let ls = scale * y;
                let ld = ls * (1.0 + ls / (white * white)) / (1.0 + ls);
                clipped(clip, radiance * (ld / y))
            }
        }
    }

    /// This mapping with values above 1 clipped by `clip`.
    pub fn with_clip(self, clip: Clip) -> Mapping {
        match self {
            Mapping::Linear { scale, .. } => Mapping::Linear { scale, clip },
            Mapping::Reinhard { scale, white, .. } => Mapping::Reinhard { scale, white, clip },
        }
    }

    /// Incident metering's clip(c·m·L), from the diffusors' m and the exposure
    /// bias c.
    pub fn incident(metering: &Metering) -> Mapping {
        Mapping::Linear {
            scale: metering.exposure_bias * metering.scale,
            clip: metering.clip,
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
            Some(mapping) => (mapping.with_clip(metering.clip), mode),
            None => (Self::incident(metering), MeteringMode::Incident),
        }
    }

    /// The mapping of a reflected-light `mode` for raw pixels, clipping hard;
    /// `None` for `Incident`, which needs the diffusors, or pixels with no light.
    pub fn for_pixels(mode: MeteringMode, pixels: &[Vec3], bias: f32) -> Option<Mapping> {
        let ys: Vec<f32> = pixels
            .iter()
            .map(|&p| luminance(p))
            .filter(|&y| y > 0.0)
            .collect();
        if let MeteringMode::Fixed(m) = mode {
            return Some(Mapping::Linear {
                scale: bias * m,
                clip: Clip::Hard,
            });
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
                clip: Clip::Hard,
            },
            MeteringMode::LogAverage => {
                let scale = bias * REINHARD_KEY / log_average;
                let white = scale * ys.iter().copied().fold(0.0, f32::max);
                Mapping::Reinhard {
                    scale,
                    white: white.max(f32::MIN_POSITIVE),
                    clip: Clip::Hard,
                }
            }
            MeteringMode::Ward => {
                let l_wa = LUMENS_PER_WATT * log_average;
                let s = ((1.219 + (WARD_DISPLAY_MAX / 2.0).powf(0.4)) / (1.219 + l_wa.powf(0.4)))
                    .powf(2.5);
                Mapping::Linear {
                    scale: bias * s * LUMENS_PER_WATT / WARD_DISPLAY_MAX,
                    clip: Clip::Hard,
                }
            }
            MeteringMode::Incident | MeteringMode::Fixed(_) => unreachable!(),
        })
    }
}

/// A display value (negative channels clamped to 0) brought into [0, 1] by
/// `clip` (the formulas are in the module's documentation).
#[inline]
pub fn clipped(clip: Clip, value: Vec3) -> Vec3 {
    let v = value.max(Vec3::ZERO);
    match clip {
        Clip::Hard => v.min(Vec3::ONE),
        Clip::Hue => {
            let s = v.max_element();
            if s > 1.0 { v / s } else { v }
        }
        Clip::Soft => {
            let s = v.max_element();
            let k = SOFT_CLIP_KNEE;
            if s <= k {
                v
            } else {
                let shoulder = k + (1.0 - k) * (1.0 - (-(s - k) / (1.0 - k)).exp());
                // ≤ 1 as well in f32, where the exponential underflows.
                v * (shoulder.min(1.0) / s)
            }
        }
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

    /// Away from s = 1 the scale follows Ward's formula: a world adaptation
    /// of 1 cd/m² gives s = [(1.219 + 50^0.4)/(1.219 + 1)]^2.5 = 12.03, and the
    /// display scale c·s·683/100 (to f32 rounding of the powers, 1e-5 relative).
    #[test]
    fn ward_scale_follows_the_contrast_formula() {
        let l = 1.0 / LUMENS_PER_WATT;
        let s = ((1.219f32 + 50f32.powf(0.4)) / (1.219 + 1.0)).powf(2.5);
        assert!((s - 12.03).abs() < 0.01, "{s}");
        for bias in [1.0f32, 0.5] {
            match Mapping::for_pixels(MeteringMode::Ward, &image(&[l]), bias) {
                Some(Mapping::Linear { scale, .. }) => {
                    let expected = bias * s * LUMENS_PER_WATT / WARD_DISPLAY_MAX;
                    assert!(
                        (scale - expected).abs() < 1e-5 * expected,
                        "{scale} vs {expected}"
                    );
                }
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn hard_clip_is_per_channel_and_shifts_hue() {
        let v = clipped(Clip::Hard, Vec3::new(4.2, 0.5, 0.1));
        assert_eq!(v, Vec3::new(1.0, 0.5, 0.1));
        assert_eq!(
            clipped(Clip::Hard, Vec3::new(-1.0, 0.3, 2.0)),
            Vec3::new(0.0, 0.3, 1.0)
        );
    }

    #[test]
    fn hue_clip_keeps_the_channel_ratios() {
        let x = Vec3::new(4.2, 0.42, 0.21);
        let v = clipped(Clip::Hue, x);
        assert!((v.x - 1.0).abs() < 1e-6);
        // Ratios kept to f32 rounding (a few ulps).
        assert!((v.y / v.x - 0.1).abs() < 1e-6 && (v.z / v.x - 0.05).abs() < 1e-6);
        // Below 1 nothing changes.
        assert_eq!(
            clipped(Clip::Hue, Vec3::new(0.9, 0.5, 0.1)),
            Vec3::new(0.9, 0.5, 0.1)
        );
    }

    #[test]
    fn soft_clip_is_exact_below_the_knee_smooth_at_it_and_below_one_above() {
        let k = SOFT_CLIP_KNEE;
        let below = Vec3::new(k, 0.4, 0.2);
        assert_eq!(clipped(Clip::Soft, below), below);
        // Slope 1 at the knee: a step h above it rises by h − O(h²/(1 − k)).
        let h = 1e-3;
        let up = clipped(Clip::Soft, Vec3::splat(k + h)).x;
        assert!((up - (k + h)).abs() < h * h / (1.0 - k), "{up}");
        // Rising, and at most 1 however bright (below it until f32 rounds the
        // shoulder to 1, about 15·(1 − k) above the knee), hue kept.
        let mut last = k;
        for s in [0.9f32, 1.0, 2.0, 10.0, 1e6] {
            let v = clipped(Clip::Soft, Vec3::new(s, 0.5 * s, 0.0));
            assert!(v.x >= last && v.x <= 1.0, "{s} → {v}");
            assert!(s > 2.0 || v.x < 1.0, "{s} → {v}");
            assert!((v.y / v.x - 0.5).abs() < 1e-6);
            last = v.x;
        }
    }

    #[test]
    fn the_mapping_applies_its_clip() {
        let red = Vec3::new(4.2, 0.42, 0.0);
        let hard = Mapping::Linear {
            scale: 1.0,
            clip: Clip::Hard,
        };
        assert_eq!(hard.display(red), Vec3::new(1.0, 0.42, 0.0));
        let hue = hard.with_clip(Clip::Hue).display(red);
        assert!((hue - Vec3::new(1.0, 0.1, 0.0)).length() < 1e-6, "{hue}");
    }

    fn metering(scale: f32, exposure_bias: f32) -> Metering {
        let e = std::f32::consts::PI / scale;
        Metering {
            diffusors: Vec::new(),
            missed: 0,
            excluded: 0,
            dark: 0,
            median_irradiance: e,
            statistic: crate::scene::MeterStatistic::Median,
            statistic_irradiance: e,
            statistic_interval: [e, e],
            scale,
            exposure_bias,
            clip: Clip::Hard,
            warnings: Vec::new(),
        }
    }

    /// Incident metering is clip(c·m·L): the exposure bias c multiplies the
    /// scale, so c = 2 doubles every display value below the clip and c = 1
    /// leaves m alone.
    #[test]
    fn incident_mapping_is_c_times_m() {
        let radiance = Vec3::new(0.01, 0.02, 0.04);
        let plain = Mapping::incident(&metering(10.0, 1.0));
        assert_eq!(
            plain,
            Mapping::Linear {
                scale: 10.0,
                clip: Clip::Hard
            }
        );
        let biased = Mapping::incident(&metering(10.0, 2.0));
        assert_eq!(
            biased,
            Mapping::Linear {
                scale: 20.0,
                clip: Clip::Hard
            }
        );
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
                (Mapping::Linear { scale: a, .. }, Mapping::Linear { scale: b, .. }) => {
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
            Some(Mapping::Linear { scale, .. }) => scale,
            other => panic!("{other:?}"),
        };
        assert!((scale(&red) - 1.0 / (2.0 * 0.2126)).abs() < 1e-4);
        assert!((scale(&blue) / scale(&red) - 0.2126 / 0.0722).abs() < 1e-4);
    }

    /// The reflected-light modes read lit pixels only (luminance > 0): adding
    /// unlit pixels (background, back faces, shadow) or pixels whose luminance
    /// is negative changes no mode's scale, bit for bit.
    #[test]
    fn baselines_leave_unlit_pixels_out() {
        let lit = image(&[0.5, 1.0, 2.0]);
        let mut with_dark = lit.clone();
        with_dark.extend([
            Vec3::ZERO,
            Vec3::ZERO,
            Vec3::ZERO,
            Vec3::new(-1.0, 0.0, 0.0),
        ]);
        let mut checked = 0;
        for mode in [
            MeteringMode::Mean,
            MeteringMode::LogAverage,
            MeteringMode::Ward,
        ] {
            assert_eq!(
                Mapping::for_pixels(mode, &lit, 1.0),
                Mapping::for_pixels(mode, &with_dark, 1.0),
                "{mode:?}"
            );
            checked += 1;
        }
        assert_eq!(checked, 3);
    }

    /// `Fixed(M)` is clip(c·M·L): the scale is the product c·M (1.5 × 3 =
    /// 4.5, exact in f32), not a ratio that merely doubles with c.
    #[test]
    fn fixed_mapping_is_c_times_m() {
        assert_eq!(
            Mapping::for_pixels(MeteringMode::Fixed(3.0), &image(&[1.0]), 1.5),
            Some(Mapping::Linear {
                scale: 4.5,
                clip: Clip::Hard
            })
        );
    }

    /// Reinhard's operator depends on the image only through Y/L̃ and L_w, so
    /// the same image 4× brighter displays the same: its log-average pixel
    /// shows at the key's 0.3644 (see the test above) and its brightest at 1,
    /// to f32 rounding (the offset δ = 1e-6·mean scales with the image, so
    /// it moves L̃ by the same factor at every level).
    #[test]
    fn reinhard_does_not_depend_on_the_image_level() {
        let base = image(&[0.5, 1.0, 2.0]);
        let a = Mapping::for_pixels(MeteringMode::LogAverage, &base, 1.0).unwrap();
        let mut checked = 0;
        for level in [0.01f32, 4.0, 300.0] {
            let bright: Vec<Vec3> = base.iter().map(|&p| p * level).collect();
            let b = Mapping::for_pixels(MeteringMode::LogAverage, &bright, 1.0).unwrap();
            for &p in &base {
                let (x, y) = (a.display(p).x, b.display(p * level).x);
                assert!((x - y).abs() < 1e-5, "level {level}, pixel {p}: {x} vs {y}");
                checked += 1;
            }
        }
        assert_eq!(checked, 9);
    }

    /// Incident metering needs the diffusors: asked of the pixels alone it
    /// gives no mapping, however lit they are (`choose` then uses the
    /// diffusors' m).
    #[test]
    fn incident_mode_is_not_a_pixel_mapping() {
        assert_eq!(
            Mapping::for_pixels(MeteringMode::Incident, &image(&[0.5, 1.0]), 1.0),
            None
        );
        let (chosen, mode) = Mapping::choose(
            MeteringMode::Incident,
            &metering(10.0, 1.0),
            &image(&[0.5, 1.0]),
        );
        assert_eq!(
            (chosen, mode),
            (
                Mapping::incident(&metering(10.0, 1.0)),
                MeteringMode::Incident
            )
        );
    }
}
