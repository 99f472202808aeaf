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
}
