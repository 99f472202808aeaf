//! Colour arithmetic: luminance and the sRGB transfer function.
//!
//! Colours are linear RGB triples stored in [`glam::Vec3`] (x = red, y = green,
//! z = blue), in the unit of whatever quantity they carry (W·m⁻², W·sr⁻¹·m⁻², or
//! a dimensionless reflectance or display value).

use glam::Vec3;

/// Rec. 709 luminance weights for linear sRGB primaries.
pub const REC709_LUMINANCE: Vec3 = Vec3::new(0.2126, 0.7152, 0.0722);

/// Luminance-weighted scalar of a linear RGB triple (same unit as the input).
#[inline]
pub fn luminance(c: Vec3) -> f32 {
    c.dot(REC709_LUMINANCE)
}

/// The sRGB opto-electronic transfer function (IEC 61966-2-1) for one channel.
/// Input is a linear display value in [0, 1]; values outside are clamped.
#[inline]
pub fn srgb_encode(linear: f32) -> f32 {
    let x = linear.clamp(0.0, 1.0);
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// Linear display value in [0, 1] → 8-bit sRGB code value, rounded to nearest.
#[inline]
pub fn srgb_u8(linear: f32) -> u8 {
    (srgb_encode(linear) * 255.0 + 0.5) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_endpoints_and_mid_grey() {
        assert_eq!(srgb_u8(0.0), 0);
        assert_eq!(srgb_u8(1.0), 255);
        // 18 % grey encodes to about 118 (a well-known value).
        assert_eq!(srgb_u8(0.18), 118);
        assert_eq!(srgb_u8(f32::NAN.max(0.0)), 0);
    }

    #[test]
    fn luminance_of_white_is_one() {
        assert!((luminance(Vec3::ONE) - 1.0).abs() < 1e-6);
    }

    /// White alone cannot see a permutation of the weights (their sum is the
    /// same): each primary must give its own Rec. 709 weight (ITU-R BT.709-6,
    /// item 3.2), exactly as written, and the function must be linear.
    #[test]
    fn luminance_of_each_primary_is_its_rec709_weight() {
        assert_eq!(luminance(Vec3::X), 0.2126);
        assert_eq!(luminance(Vec3::Y), 0.7152);
        assert_eq!(luminance(Vec3::Z), 0.0722);
        // Linear and in the input's unit: 3 W/m² of red is 3 × 0.2126 W/m².
        assert!((luminance(Vec3::new(3.0, 0.0, 0.0)) - 0.6378).abs() < 1e-6);
        assert!((luminance(Vec3::new(2.0, 1.0, 4.0)) - (0.4252 + 0.7152 + 0.2888)).abs() < 1e-6);
    }

    /// IEC 61966-2-1: linear below 0.0031308 with slope 12.92, a 1/2.4 power
    /// law above; the two pieces meet there (continuity to 1e-4 is the
    /// standard's own rounding of the break point).
    #[test]
    fn srgb_pieces_and_their_join() {
        assert_eq!(srgb_encode(0.002), 12.92 * 0.002);
        let knee = 0.003_130_8f32;
        let below = 12.92 * knee;
        let above = 1.055 * knee.powf(1.0 / 2.4) - 0.055;
        assert!((below - above).abs() < 1e-4, "{below} vs {above}");
        assert!((srgb_encode(0.5) - (1.055 * 0.5f32.powf(1.0 / 2.4) - 0.055)).abs() < 1e-7);
        // 0.5 linear is code 188 (0.7354 × 255 = 187.5 → 188, round to nearest).
        assert_eq!(srgb_u8(0.5), 188);
        // Clamped outside [0, 1], and monotone across the knee.
        assert_eq!(srgb_encode(-1.0), 0.0);
        assert_eq!(srgb_encode(2.0), srgb_encode(1.0));
        assert!(srgb_encode(knee * 0.999) < srgb_encode(knee * 1.001));
        // Rounding to nearest, not truncation: 0.9999 encodes to 254.96.
        assert_eq!(srgb_u8(0.9999), 255);
        assert_eq!(srgb_u8(0.001), 3); // 12.92e-3 × 255 = 3.29
    }
}
