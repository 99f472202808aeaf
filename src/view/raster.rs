//! A software rasterizer: z-buffer, near-plane clipping and perspective-correct
//! interpolation of per-vertex radiance over the elements' triangles.

use super::projection::{faces_camera, near_crossing, near_plane, to_image};
use crate::camera::Camera;
use crate::mesh::Mesh;
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// Rows per parallel band: bands are independent, so the image is the same for
/// any thread count.
const BAND_ROWS: usize = 16;

/// A raw, linear image: radiance in W·sr⁻¹·m⁻² per pixel and channel.
#[derive(Clone, Debug)]
pub struct RadianceImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Row-major pixels, top row first.
    pub pixels: Vec<Vec3>,
    /// Pixels covered by some front-facing surface.
    pub covered: usize,
    /// Row-major z-buffer, one per pixel: 1/z of the nearest surface drawn there
    /// (front or back face), z being camera-space depth along the view direction
    /// in metres, so m⁻¹. Larger is nearer; 0 (1/z of a point at infinity) where
    /// nothing was drawn. Surfaces are clipped at a near plane z > 0, so every
    /// value is finite and ≥ 0.
    pub depth: Vec<f32>,
}

/// A projected, clipped triangle ready for scan conversion.
struct ScreenTriangle {
    p: [Vec2; 3],
    inv_z: [f32; 3],
    /// Attribute / z at each corner.
    attr_over_z: [Vec3; 3],
    min: Vec2,
    max: Vec2,
    front: bool,
}

/// Rasterizes every element with the given per-vertex radiance. Back faces are
/// drawn black: Lambertian surfaces here are one-sided.
pub fn rasterize(camera: &Camera, mesh: &Mesh, vertex_radiance: &[Vec3]) -> RadianceImage {
    let near = near_plane(mesh);
    let cam: Vec<Vec3> = mesh
        .vertices
        .iter()
        .map(|v| camera.to_camera_space(v.position))
        .collect();
    let mut triangles = Vec::new();
    for e in &mesh.elements {
        let front = faces_camera(camera, mesh, e);
        // The element's own triangles, T-vertices included: no cracks.
        for tri in e.triangles().as_slice() {
            let corners = tri.map(|k| (cam[k as usize], vertex_radiance[k as usize]));
            clip_and_project(camera, near, corners, front, &mut triangles);
        }
    }
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut pixels = vec![Vec3::ZERO; w * h];
    // The z-buffer is kept for depth-tested overlays: each band scans into its own
    // rows of it, as of the pixels.
    let mut depth = vec![0.0f32; w * h];
    let covered: usize = pixels
        .par_chunks_mut(BAND_ROWS * w)
        .zip(depth.par_chunks_mut(BAND_ROWS * w))
        .enumerate()
        .map(|(band, (chunk, depth))| {
            let y0 = band * BAND_ROWS;
            let rows = chunk.len() / w;
            let mut front_px = vec![false; chunk.len()];
            for t in &triangles {
                if t.max.y < y0 as f32 || t.min.y > (y0 + rows) as f32 {
                    continue;
                }
                scan(t, y0, rows, w, chunk, depth, &mut front_px);
            }
            front_px.iter().filter(|&&f| f).count()
        })
        .sum();
    RadianceImage {
        width: camera.width,
        height: camera.height,
        pixels,
        covered,
        depth,
    }
}

/// Clips a camera-space triangle against z = near and appends its projected fan.
fn clip_and_project(
    camera: &Camera,
    near: f32,
    corners: [(Vec3, Vec3); 3],
    front: bool,
    out: &mut Vec<ScreenTriangle>,
) {
    let mut poly: [(Vec3, Vec3); 4] = [(Vec3::ZERO, Vec3::ZERO); 4];
    let mut n = 0;
    for i in 0..3 {
        let (a, b) = (corners[i], corners[(i + 1) % 3]);
        let (ina, inb) = (a.0.z >= near, b.0.z >= near);
        if ina {
            poly[n] = a;
            n += 1;
        }
        if ina != inb {
            let t = near_crossing(a.0, b.0, near);
            poly[n] = (a.0.lerp(b.0, t), a.1.lerp(b.1, t));
            n += 1;
        }
    }
    for k in 1..n.saturating_sub(1) {
        let tri = [poly[0], poly[k], poly[k + 1]];
        let p = tri.map(|(c, _)| to_image(camera, c));
        let inv_z = tri.map(|(c, _)| 1.0 / c.z);
        let attr_over_z = [
            tri[0].1 * inv_z[0],
            tri[1].1 * inv_z[1],
            tri[2].1 * inv_z[2],
        ];
        let min = p[0].min(p[1]).min(p[2]);
        let max = p[0].max(p[1]).max(p[2]);
        if !(min.is_finite() && max.is_finite()) {
            continue;
        }
        out.push(ScreenTriangle {
            p,
            inv_z,
            attr_over_z,
            min,
            max,
            front,
        });
    }
}

/// Scan-converts one triangle into a band of rows starting at `y0`.
fn scan(
    t: &ScreenTriangle,
    y0: usize,
    rows: usize,
    width: usize,
    chunk: &mut [Vec3],
    depth: &mut [f32],
    front_px: &mut [bool],
) {
    let edge = |a: Vec2, b: Vec2, p: Vec2| (b - a).perp_dot(p - a);
    let area = edge(t.p[0], t.p[1], t.p[2]);
    if area == 0.0 || !area.is_finite() {
        return;
    }
    let x_lo = (t.min.x - 0.5).ceil().max(0.0) as usize;
    let x_hi = ((t.max.x - 0.5).floor() as i64).min(width as i64 - 1);
    let y_lo = ((t.min.y - 0.5).ceil().max(y0 as f32) as usize).max(y0);
    let y_hi = ((t.max.y - 0.5).floor() as i64).min((y0 + rows) as i64 - 1);
    if x_hi < x_lo as i64 || y_hi < y_lo as i64 {
        return;
    }
    for y in y_lo..=y_hi as usize {
        for x in x_lo..=x_hi as usize {
            let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            let w0 = edge(t.p[1], t.p[2], p) / area;
            let w1 = edge(t.p[2], t.p[0], p) / area;
            let w2 = 1.0 - w0 - w1;
            if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                continue;
            }
            let inv_z = w0 * t.inv_z[0] + w1 * t.inv_z[1] + w2 * t.inv_z[2];
            let k = (y - y0) * width + x;
            if inv_z <= depth[k] {
                continue;
            }
            depth[k] = inv_z;
            front_px[k] = t.front;
            chunk[k] = if t.front {
                (w0 * t.attr_over_z[0] + w1 * t.attr_over_z[1] + w2 * t.attr_over_z[2]) / inv_z
            } else {
                Vec3::ZERO
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::two_quads;

    #[test]
    fn interpolates_perspective_correctly_and_keeps_the_nearest() {
        let mesh = two_quads();
        // Radiance = x coordinate: a linear function must come out exact.
        let radiance: Vec<Vec3> = mesh
            .vertices
            .iter()
            .map(|v| Vec3::splat(v.position.x))
            .collect();
        // Look up from below at the ceiling (z = 1, facing −z) through the floor's
        // gap: the camera sits under the floor (z = −1) — the floor is seen from
        // its back and must hide the ceiling.
        let cam = Camera::look_at(
            Vec3::new(0.5, 0.5, 0.5),
            Vec3::new(0.5, 0.5, 2.0),
            Vec3::Y,
            60.0,
            64,
            64,
        )
        .unwrap();
        let img = rasterize(&cam, &mesh, &radiance);
        assert!(img.covered > 0);
        for y in 0..64 {
            for x in 0..64 {
                let d = cam.ray_direction(x as f32 + 0.5, y as f32 + 0.5);
                let t = 0.5 / d.z;
                let p = cam.eye + t * d;
                let px = img.pixels[y * 64 + x];
                if (0.0..=1.0).contains(&p.x) && (0.0..=1.0).contains(&p.y) {
                    assert!((px.x - p.x).abs() < 2e-3, "({x},{y}): {} vs {}", px.x, p.x);
                }
            }
        }
        // From below the floor, the floor's back is black and hides the ceiling.
        let below = Camera::look_at(
            Vec3::new(0.5, 0.5, -1.0),
            Vec3::new(0.5, 0.5, 1.0),
            Vec3::Y,
            20.0,
            16,
            16,
        )
        .unwrap();
        let img = rasterize(&below, &mesh, &radiance);
        assert_eq!(img.covered, 0);
        assert!(img.pixels.iter().all(|p| *p == Vec3::ZERO));
    }

    #[test]
    fn keeps_the_depth_of_the_nearest_surface_front_or_back() {
        let mesh = two_quads();
        let radiance = vec![Vec3::ONE; mesh.vertices.len()];
        // Looking straight up from z = 0.5: the ceiling (z = 1) is 0.5 m away
        // where it is seen, and nothing is drawn outside it.
        let up = Camera::look_at(
            Vec3::new(0.5, 0.5, 0.5),
            Vec3::new(0.5, 0.5, 2.0),
            Vec3::Y,
            120.0,
            32,
            32,
        )
        .unwrap();
        let img = rasterize(&up, &mesh, &radiance);
        assert_eq!(img.depth.len(), img.pixels.len());
        for (d, p) in img.depth.iter().zip(&img.pixels) {
            if *p == Vec3::ZERO {
                assert_eq!(*d, 0.0);
            } else {
                assert!((d - 2.0).abs() < 1e-4, "{d}");
            }
        }
        // From below the floor, its back face is drawn black but still has a
        // depth: 1 m away, 1/z = 1.
        let below = Camera::look_at(
            Vec3::new(0.5, 0.5, -1.0),
            Vec3::new(0.5, 0.5, 1.0),
            Vec3::Y,
            20.0,
            16,
            16,
        )
        .unwrap();
        let img = rasterize(&below, &mesh, &radiance);
        assert!(img.depth.iter().all(|d| (d - 1.0).abs() < 1e-4));
    }
}
