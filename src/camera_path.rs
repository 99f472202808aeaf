//! Camera paths for walkthroughs: a RON file of key views, interpolated into
//! the cameras of numbered frames, and the temporal smoothing of the metered
//! scale factor m along them.
//!
//! The format is in docs/scene-format.md ("Camera path files"); what m does
//! along a path, measured, is in docs/walkthrough.md.

use crate::camera::Camera;
use crate::error::{Error, Result};
use glam::Vec3;
use serde::Deserialize;
use std::path::Path;

/// The most frames a path may ask for.
pub const MAX_FRAMES: u32 = 100_000;

/// A camera path file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraPathDesc {
    /// Frames to render along the keys; `None`: one frame per key.
    #[serde(default)]
    pub frames: Option<u32>,
    /// The key views, in order.
    pub keys: Vec<KeyDesc>,
}

/// One key view.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyDesc {
    /// Eye position, metres.
    pub eye: [f32; 3],
    /// Point looked at, metres.
    pub target: [f32; 3],
    /// Up direction (need not be unit or orthogonal to the view direction).
    #[serde(default)]
    pub up: Option<[f32; 3]>,
    /// Vertical field of view, degrees; `None`: the scene camera's.
    #[serde(default)]
    pub fov_y_degrees: Option<f32>,
}

/// A validated camera path: the camera of every frame.
#[derive(Clone, Debug)]
pub struct CameraPath {
    /// One camera per frame, in order.
    pub cameras: Vec<Camera>,
}

impl CameraPath {
    /// Reads and validates a camera path file. Frames take their image size,
    /// and keys without a field of view the field of view, from `base` (the
    /// scene's camera). Errors name the file, and the key or frame at fault.
    pub fn load(path: &Path, base: &Camera) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        let desc = parse(&text, path)?;
        Self::from_desc(&desc, base).map_err(|e| e.in_file(path))
    }

    /// Interpolates `desc` into frames: Catmull–Rom through the keys' eyes and
    /// targets (the end keys repeated beyond the ends), linear in up and field
    /// of view, the frames evenly spaced in the keys' parameter so that the
    /// first and last frames are the first and last keys.
    pub fn from_desc(desc: &CameraPathDesc, base: &Camera) -> Result<Self> {
        if desc.keys.is_empty() {
            return Err(Error::invalid(
                "camera path",
                "keys: at least one key is needed",
            ));
        }
        let keys: Vec<Key> = desc
            .keys
            .iter()
            .enumerate()
            .map(|(k, key)| Key::new(key, base).map_err(|e| at(e, &format!("key {}", k + 1))))
            .collect::<Result<_>>()?;
        let frames = desc.frames.unwrap_or(keys.len() as u32);
        if frames == 0 || frames > MAX_FRAMES || (keys.len() > 1 && frames < 2) {
            return Err(Error::invalid(
                "camera path",
                format!(
                    "frames = {frames} must be between {} and {MAX_FRAMES}",
                    if keys.len() > 1 { 2 } else { 1 }
                ),
            ));
        }
        let cameras = (0..frames)
            .map(|f| {
                let s = if frames > 1 {
                    f as f32 * (keys.len() - 1) as f32 / (frames - 1) as f32
                } else {
                    0.0
                };
                let key = interpolate(&keys, s);
                Camera::look_at(
                    key.eye,
                    key.target,
                    key.up,
                    key.fov,
                    base.width,
                    base.height,
                )
                .map_err(|e| at(e, &format!("frame {} (between keys)", f + 1)))
            })
            .collect::<Result<_>>()?;
        Ok(Self { cameras })
    }
}

/// A camera path file's text parsed (not yet validated).
pub fn parse(text: &str, path: &Path) -> Result<CameraPathDesc> {
    crate::scene::parse_ron_as(text, path)
}

/// `error` with `what` (a key or frame) in front of its context.
fn at(error: Error, what: &str) -> Error {
    match error {
        Error::InvalidScene { message, .. } => {
            Error::invalid(format!("camera path: {what}"), message)
        }
        other => other,
    }
}

#[derive(Clone, Copy, Debug)]
struct Key {
    eye: Vec3,
    target: Vec3,
    up: Vec3,
    fov: f32,
}

impl Key {
    fn new(desc: &KeyDesc, base: &Camera) -> Result<Self> {
        let key = Key {
            eye: desc.eye.into(),
            target: desc.target.into(),
            up: desc.up.map_or(Vec3::Y, Vec3::from),
            fov: desc.fov_y_degrees.unwrap_or(base.fov_y_degrees),
        };
        // The key itself must be a valid camera; frames between keys are
        // checked again when they are made.
        Camera::look_at(
            key.eye,
            key.target,
            key.up,
            key.fov,
            base.width,
            base.height,
        )?;
        Ok(key)
    }
}

/// The view at parameter `s` ∈ [0, keys − 1].
fn interpolate(keys: &[Key], s: f32) -> Key {
    let last = keys.len() - 1;
    if last == 0 {
        return keys[0];
    }
    let k = (s.floor() as usize).min(last - 1);
    let t = s - k as f32;
    let at = |i: isize| keys[i.clamp(0, last as isize) as usize];
    let (p0, p1, p2, p3) = (
        at(k as isize - 1),
        at(k as isize),
        at(k as isize + 1),
        at(k as isize + 2),
    );
    let spline = |a: Vec3, b: Vec3, c: Vec3, d: Vec3| {
        // Uniform Catmull–Rom: passes through b at t = 0 and c at t = 1.
        let t2 = t * t;
        let t3 = t2 * t;
        0.5 * (2.0 * b
            + (c - a) * t
            + (2.0 * a - 5.0 * b + 4.0 * c - d) * t2
            + (3.0 * b - a - 3.0 * c + d) * t3)
    };
    Key {
        eye: spline(p0.eye, p1.eye, p2.eye, p3.eye),
        target: spline(p0.target, p1.target, p2.target, p3.target),
        up: p1.up.lerp(p2.up, t),
        fov: p1.fov + (p2.fov - p1.fov) * t,
    }
}

/// Temporal smoothing of per-frame scale factors m for an animation: a
/// centred Gaussian moving average of ln m over `sigma_frames` (its standard
/// deviation, frames), cut at 3σ and renormalised at the ends of the path.
/// Geometric, because exposure is a ratio (a step from m to 2m and back
/// smooths to the same stops either way); centred, because the whole path is
/// known before rendering, so it has no lag, unlike a camera's auto-exposure.
/// `sigma_frames` ≤ 0 returns `m` unchanged. Every m must be finite and > 0.
pub fn smooth_scale(m: &[f32], sigma_frames: f32) -> Vec<f32> {
    if sigma_frames.is_nan() || sigma_frames <= 0.0 || m.len() < 2 {
        return m.to_vec();
    }
    let reach = (3.0 * sigma_frames).ceil() as isize;
    let logs: Vec<f64> = m.iter().map(|&x| (x as f64).ln()).collect();
    (0..m.len() as isize)
        .map(|i| {
            let (mut sum, mut weight) = (0.0f64, 0.0f64);
            for j in (i - reach).max(0)..=(i + reach).min(m.len() as isize - 1) {
                let d = (j - i) as f64 / sigma_frames as f64;
                let w = (-0.5 * d * d).exp();
                sum += w * logs[j as usize];
                weight += w;
            }
            (sum / weight).exp() as f32
        })
        .collect()
}

/// Coefficient of variation σ/μ (population σ) of a sequence: 0 for fewer than
/// two values.
pub fn coefficient_of_variation(values: &[f32]) -> f64 {
    if values.len() < 2 {
        return 0.0;
    }
    let n = values.len() as f64;
    let mean = values.iter().map(|&v| v as f64).sum::<f64>() / n;
    let var = values
        .iter()
        .map(|&v| (v as f64 - mean).powi(2))
        .sum::<f64>()
        / n;
    var.sqrt() / mean
}

/// The largest ratio between consecutive values (≥ 1): how far one frame's
/// exposure jumps from the last, 1 for fewer than two values.
pub fn largest_step(values: &[f32]) -> f64 {
    values
        .windows(2)
        .map(|w| {
            let r = w[1] as f64 / w[0] as f64;
            r.max(1.0 / r)
        })
        .fold(1.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Camera {
        Camera::look_at(Vec3::ZERO, Vec3::Z, Vec3::Y, 40.0, 64, 48).unwrap()
    }

    fn path(text: &str) -> Result<CameraPath> {
        CameraPath::from_desc(&parse(text, Path::new("p.ron"))?, &base())
    }

    #[test]
    fn frames_pass_through_the_keys_and_move_smoothly() {
        let p = path(
            "(frames: 9, keys: [
                (eye: (0, 0, 0), target: (0, 0, 1)),
                (eye: (1, 0, 0), target: (1, 0, 1), fov_y_degrees: 60),
                (eye: (2, 1, 0), target: (2, 1, 1)),
            ])",
        )
        .unwrap();
        assert_eq!(p.cameras.len(), 9);
        // Frames 0, 4 and 8 are the keys (parameters 0, 1 and 2).
        for (f, eye, fov) in [
            (0, Vec3::ZERO, 40.0),
            (4, Vec3::X, 60.0),
            (8, Vec3::new(2.0, 1.0, 0.0), 40.0),
        ] {
            let c = &p.cameras[f];
            assert!(c.eye.distance(eye) < 1e-6, "frame {f}: {}", c.eye);
            assert!((c.fov_y_degrees - fov).abs() < 1e-4);
            assert_eq!((c.width, c.height), (64, 48));
        }
        // Between keys, fov is linear and the eye is on the spline: frame 2
        // is t = ½ of the first segment, whose control points are keys 1, 1
        // (repeated beyond the start), 2 and 3, so
        // ½·(2b + (c − a)/2 + (2a − 5b + 4c − d)/4 + (3b − a − 3c + d)/8)
        // = (0.4375, −0.0625, 0).
        assert!((p.cameras[2].fov_y_degrees - 50.0).abs() < 1e-4);
        let mid = p.cameras[2].eye;
        assert!(
            mid.distance(Vec3::new(0.4375, -0.0625, 0.0)) < 1e-6,
            "{mid}"
        );
        // No frame jumps: consecutive eyes are close to the mean step.
        let steps: Vec<f32> = p
            .cameras
            .windows(2)
            .map(|w| w[0].eye.distance(w[1].eye))
            .collect();
        let mean = steps.iter().sum::<f32>() / steps.len() as f32;
        assert!(
            steps.iter().all(|&s| s < 1.6 * mean && s > 0.4 * mean),
            "{steps:?}"
        );
    }

    #[test]
    fn without_frames_each_key_is_a_frame() {
        let p = path(
            "(keys: [(eye: (0, 0, 0), target: (0, 0, 1)), (eye: (0, 0, 5), target: (1, 0, 5))])",
        )
        .unwrap();
        assert_eq!(p.cameras.len(), 2);
        assert!(p.cameras[1].forward.distance(Vec3::X) < 1e-6);
    }

    #[test]
    fn bad_paths_are_refused_with_what_is_wrong() {
        let message = |text: &str| path(text).unwrap_err().to_string();
        let m = message("(keys: [])");
        assert!(m.contains("at least one key"), "{m}");
        let m = message("(keys: [(eye: (0, 0, 0), target: (0, 0, 0))])");
        assert!(m.contains("key 1") && m.contains("same point"), "{m}");
        let m = message(
            "(frames: 1, keys: [(eye: (0,0,0), target: (0,0,1)), (eye: (1,0,0), target: (1,0,1))])",
        );
        assert!(m.contains("frames = 1"), "{m}");
        let m = message("(keys: [(eye: (0, 0, 0), target: (0, 0, 1), fov: 3)])");
        assert!(m.starts_with("p.ron:1:"), "{m}");
        let m = message("(keys: [(eye: (0,0,0), target: (0,0,1), fov_y_degrees: 200)])");
        assert!(m.contains("key 1") && m.contains("200"), "{m}");
        // A frame between valid keys can still be degenerate: here the
        // spline's eye passes through the target's path.
        let m = message(
            "(frames: 3, keys: [(eye: (0,0,0), target: (1,0,0)), (eye: (1,0,0), target: (0,0,0))])",
        );
        assert!(m.contains("frame 2"), "{m}");
    }

    #[test]
    fn smoothing_keeps_constants_and_damps_flicker() {
        assert_eq!(smooth_scale(&[2.0; 5], 3.0), vec![2.0; 5]);
        assert_eq!(smooth_scale(&[1.0, 4.0], 0.0), vec![1.0, 4.0]);
        // Alternating exposure, ×2 and ÷2: σ = 2 frames leaves a ratio between
        // neighbours far nearer 1, and the geometric mean (1) in the middle.
        let flicker: Vec<f32> = (0..40)
            .map(|i| if i % 2 == 0 { 2.0 } else { 0.5 })
            .collect();
        let smooth = smooth_scale(&flicker, 2.0);
        assert!(largest_step(&flicker) == 4.0);
        assert!(
            largest_step(&smooth[6..34]) < 1.01,
            "{}",
            largest_step(&smooth[6..34])
        );
        assert!((smooth[20] - 1.0).abs() < 0.01, "{}", smooth[20]);
        assert!(coefficient_of_variation(&smooth) < 0.1 * coefficient_of_variation(&flicker));
    }

    #[test]
    fn variation_measures() {
        assert_eq!(coefficient_of_variation(&[3.0]), 0.0);
        // Values 1 and 3: mean 2, σ 1.
        assert!((coefficient_of_variation(&[1.0, 3.0]) - 0.5).abs() < 1e-12);
        assert!((largest_step(&[1.0, 3.0, 1.5]) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn the_documented_example_and_the_bundled_walkthrough_are_valid() {
        let doc = include_str!("../docs/scene-format.md");
        let section = &doc[doc.find("## Camera path files").expect("section")..];
        let start = section.find("```ron\n").expect("example") + 7;
        let end = start + section[start..].find("```").unwrap();
        assert_eq!(path(&section[start..end]).unwrap().cameras.len(), 24);
        let bundled = include_str!("../scenes/cornell-box-walkthrough.ron");
        // Issue 16 asks for a walkthrough of at least 20 views.
        assert!(path(bundled).unwrap().cameras.len() >= 20);
    }
}
