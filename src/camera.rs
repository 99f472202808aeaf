//! A pinhole camera: the view of the image and the placement of automatic diffusors.

use crate::error::{Error, Result};
use glam::Vec3;

/// A right-handed pinhole camera. Image x grows to the right, image y downwards;
/// pixel (0, 0)'s top-left corner is at image coordinates (0, 0).
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Eye position, metres.
    pub eye: Vec3,
    /// Unit view direction.
    pub forward: Vec3,
    /// Unit vector to the image's right.
    pub right: Vec3,
    /// Unit vector to the image's top, orthogonal to `forward` and `right`.
    pub up: Vec3,
    /// Vertical field of view, degrees.
    pub fov_y_degrees: f32,
    /// Image width, pixels (≥ 1).
    pub width: u32,
    /// Image height, pixels (≥ 1).
    pub height: u32,
}

impl Camera {
    /// A camera at `eye` looking at `target`.
    ///
    /// Fails when the view direction is zero or parallel to `up`, the field of
    /// view is not in (0°, 180°), or the image is empty.
    pub fn look_at(
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        fov_y_degrees: f32,
        width: u32,
        height: u32,
    ) -> Result<Self> {
        let ctx = "camera";
        if !(eye.is_finite() && target.is_finite() && up.is_finite()) {
            return Err(Error::invalid(ctx, "eye, target and up must be finite"));
        }
        let forward = (target - eye)
            .try_normalize()
            .ok_or_else(|| Error::invalid(ctx, "eye and target are the same point"))?;
        let right = forward
            .cross(up)
            .try_normalize()
            .ok_or_else(|| Error::invalid(ctx, "up is zero or parallel to the view direction"))?;
        if !(fov_y_degrees > 0.0 && fov_y_degrees < 180.0) {
            return Err(Error::invalid(
                ctx,
                format!("fov_y_degrees = {fov_y_degrees} is outside (0, 180)"),
            ));
        }
        if width == 0 || height == 0 || width > 32_768 || height > 32_768 {
            return Err(Error::invalid(
                ctx,
                format!("image size {width} × {height} must be between 1 and 32768 pixels"),
            ));
        }
        Ok(Self {
            eye,
            forward,
            right,
            up: right.cross(forward),
            fov_y_degrees,
            width,
            height,
        })
    }

    /// A 40° camera in front of the +z side of a bounding box, framing all of it.
    pub fn framing(min: Vec3, max: Vec3, width: u32, height: u32) -> Result<Self> {
        let center = 0.5 * (min + max);
        let fov = 40.0f32;
        let aspect = width as f32 / height.max(1) as f32;
        let half_h = 0.5 * (max.y - min.y);
        let half_w = 0.5 * (max.x - min.x);
        let tan = (0.5 * fov).to_radians().tan();
        let fit = (half_h / tan).max(half_w / (tan * aspect)).max(1e-6);
        let eye = Vec3::new(center.x, center.y, max.z + 1.05 * fit);
        Self::look_at(eye, center, Vec3::Y, fov, width, height)
    }

    /// tan(fov_y / 2).
    #[inline]
    pub fn tan_half_fov(&self) -> f32 {
        (0.5 * self.fov_y_degrees).to_radians().tan()
    }

    /// Width / height.
    #[inline]
    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }

    /// Unit direction of the ray through image coordinates (`sx`, `sy`) in pixels.
    pub fn ray_direction(&self, sx: f32, sy: f32) -> Vec3 {
        let t = self.tan_half_fov();
        let x = (2.0 * sx / self.width as f32 - 1.0) * t * self.aspect();
        let y = (1.0 - 2.0 * sy / self.height as f32) * t;
        (self.forward + x * self.right + y * self.up).normalize()
    }

    /// World point → camera space (x right, y up, z along the view direction).
    #[inline]
    pub fn to_camera_space(&self, p: Vec3) -> Vec3 {
        let d = p - self.eye;
        Vec3::new(d.dot(self.right), d.dot(self.up), d.dot(self.forward))
    }

    /// Camera-space point with z > 0 → image coordinates in pixels.
    #[inline]
    pub fn project(&self, c: Vec3) -> (f32, f32) {
        let t = self.tan_half_fov();
        let x = c.x / (c.z * t * self.aspect());
        let y = c.y / (c.z * t);
        (
            0.5 * (x + 1.0) * self.width as f32,
            0.5 * (1.0 - y) * self.height as f32,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_inverts_ray_direction() {
        let cam = Camera::look_at(
            Vec3::new(0.3, 0.2, -1.0),
            Vec3::new(0.3, 0.25, 0.0),
            Vec3::Y,
            39.3,
            640,
            480,
        )
        .unwrap();
        for &(sx, sy) in &[(0.0, 0.0), (320.0, 240.0), (600.5, 17.25)] {
            let p = cam.eye + 2.5 * cam.ray_direction(sx, sy);
            let (x, y) = cam.project(cam.to_camera_space(p));
            assert!((x - sx).abs() < 1e-3 && (y - sy).abs() < 1e-3, "{x} {y}");
        }
    }

    #[test]
    fn right_handed_looking_along_plus_z_puts_plus_x_on_the_left() {
        let cam = Camera::look_at(Vec3::ZERO, Vec3::Z, Vec3::Y, 40.0, 10, 10).unwrap();
        assert!(cam.right.x < -0.99);
        assert!(cam.up.y > 0.99);
    }

    #[test]
    fn rejects_degenerate_views() {
        assert!(Camera::look_at(Vec3::ZERO, Vec3::ZERO, Vec3::Y, 40.0, 8, 8).is_err());
        assert!(Camera::look_at(Vec3::ZERO, Vec3::Y, Vec3::Y, 40.0, 8, 8).is_err());
        assert!(Camera::look_at(Vec3::ZERO, Vec3::Z, Vec3::Y, 180.0, 8, 8).is_err());
        assert!(Camera::look_at(Vec3::ZERO, Vec3::Z, Vec3::Y, 40.0, 0, 8).is_err());
    }
}
