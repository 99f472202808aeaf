//! A software rasterizer: z-buffer, near-plane clipping and perspective-correct
//! interpolation of per-vertex radiance over the elements' triangles, with
//! N × N samples per pixel averaged by a box filter.
//!
//! **Coverage.** A sample belongs to a triangle when it lies strictly inside
//! it, or exactly on an edge that is a top or left edge of it (the top-left
//! rule: as if the sample were moved right by ε and down by ε²). Each edge's
//! function is evaluated once from its two end points in a fixed order, so the
//! two triangles sharing an edge see the same value with opposite signs: every
//! sample on a shared edge or vertex belongs to exactly one of them, and a
//! polygon covers the samples inside it, no more and no fewer.
//!
//! **Samples.** Sample (i, j) of a pixel, i, j ∈ 0..N, sits at
//! ((i + (j + ½)/N)/N, (j + (i + ½)/N)/N) from its top-left corner: one sample
//! in each cell of an N × N grid (stratified, as a regular grid), sheared so
//! that no two samples share a row or a column (the canonical arrangement of
//! Chiu, Shirley & Wang's multi-jittered sampling, without the jitter). A
//! regular grid locates a horizontal or vertical edge to 1/N of a pixel; this
//! pattern locates it to 1/N², and walls, floors and ceiling lights are full
//! of such edges. No randomness: the image is a function of the scene alone.
//! The pixel is the plain mean of its samples (a box filter), radiance
//! averaged before any display mapping, so the raw image is what a sensor
//! integrating over the pixel would record.

use super::projection::{faces_camera, near_crossing, near_plane, to_image};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use glam::{DVec2, Vec2, Vec3};
use rayon::prelude::*;
use std::collections::BTreeMap;

/// Rows per parallel band: bands are independent, so the image is the same for
/// any thread count.
const BAND_ROWS: usize = 16;

/// Samples per pixel along each axis: N, for N × N samples per pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Samples(u32);

impl Samples {
    /// The largest N accepted: 256 samples per pixel, far past where more
    /// samples change an 8-bit pixel.
    pub const MAX: u32 = 16;
    /// One sample per pixel, at its centre.
    pub const ONE: Samples = Samples(1);
    /// The default, 4 × 4: an edge's coverage of a pixel is resolved to 1/16.
    pub const DEFAULT: Samples = Samples(4);

    /// N × N samples per pixel; N must be in 1..=[`Samples::MAX`].
    pub fn new(per_axis: u32) -> Result<Self> {
        if (1..=Self::MAX).contains(&per_axis) {
            Ok(Self(per_axis))
        } else {
            Err(Error::invalid(
                "samples",
                format!(
                    "{per_axis} samples per axis must be between 1 and {}",
                    Self::MAX
                ),
            ))
        }
    }

    /// N.
    #[inline]
    pub fn per_axis(self) -> u32 {
        self.0
    }

    /// Offset of sample (i, j) from its pixel's top-left corner, pixels.
    #[inline]
    pub fn offset(self, i: u32, j: u32) -> DVec2 {
        let n = self.0 as f64;
        DVec2::new(
            (i as f64 + (j as f64 + 0.5) / n) / n,
            (j as f64 + (i as f64 + 0.5) / n) / n,
        )
    }
}

impl Default for Samples {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// A raw, linear image: radiance in W·sr⁻¹·m⁻² per pixel and channel.
#[derive(Clone, Debug)]
pub struct RadianceImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Row-major pixels, top row first: the mean of each pixel's samples.
    pub pixels: Vec<Vec3>,
    /// Pixels at least one of whose samples shows some front-facing surface.
    pub covered: usize,
    /// Samples that show some front-facing surface (of `N² · width · height`).
    pub front_samples: usize,
    /// Samples that show the back of a one-sided surface (drawn black), per
    /// scene object index, in object order, objects without any left out.
    /// A two-sided face never shows its back: its twin is drawn instead.
    pub back_samples: Vec<(u32, usize)>,
    /// Samples per pixel along each axis.
    pub samples: Samples,
    /// The z-buffer, one value per sample: row-major over the sample grid of
    /// `N · width` columns and `N · height` rows, sample (i, j) of pixel (x, y)
    /// at column `N·x + i` and row `N·y + j`. Each value is 1/z of the nearest
    /// surface drawn there (front or back face), z being camera-space depth
    /// along the view direction in metres, so m⁻¹. Larger is nearer; 0 (1/z of
    /// a point at infinity) where nothing was drawn. Surfaces are clipped at a
    /// near plane z > 0, so every value is finite and ≥ 0.
    pub depth: Vec<f32>,
    /// The mesh piece whose front is drawn at each sample, laid out as
    /// `depth`; [`NO_FRONT`] where a back face or nothing is. Kept only by
    /// [`rasterize_keeping_pieces`] (empty otherwise: as large as the
    /// z-buffer, it is not paid for by views that do not read it). The views
    /// that shade every pixel ([`super::pixel_direct`],
    /// [`super::pixel_gather`]) take their primary visibility from it instead
    /// of casting camera rays, so their coverage is this image's, edge rule
    /// included.
    pub front_pieces: Vec<u32>,
}

/// [`RadianceImage::front_pieces`] where no front face is drawn.
pub const NO_FRONT: u32 = u32::MAX;

/// The share of the surface samples showing back faces of one-sided surfaces
/// above which the view warns. A correctly wound model shows none from inside
/// a closed room or outside a closed solid; legitimate back faces (an open
/// sheet or a room's outside seen past an opening) are thin slivers or small
/// parts of a view, while a model wound the wrong way shows back faces on
/// about everything that faces the camera (50–100 %). A tenth lies well
/// between the two.
pub const BACK_FACE_WARNING_FRACTION: f64 = 0.1;

impl RadianceImage {
    /// Samples that show any surface, front or back.
    pub fn surface_samples(&self) -> usize {
        self.front_samples + self.back_samples.iter().map(|&(_, n)| n).sum::<usize>()
    }

    /// The warning when more than [`BACK_FACE_WARNING_FRACTION`] of the
    /// samples that show a surface show the back of a one-sided one, naming
    /// the (at most three) objects with the most back-face samples; `name`
    /// gives a scene object's name from its index.
    pub fn back_face_warning<'a>(&self, name: impl Fn(u32) -> &'a str) -> Option<String> {
        let back: usize = self.back_samples.iter().map(|&(_, n)| n).sum();
        let fraction = back as f64 / self.surface_samples().max(1) as f64;
        if fraction <= BACK_FACE_WARNING_FRACTION {
            return None;
        }
        let mut worst = self.back_samples.clone();
        // Most samples first; ties in object order, so the message is the same
        // in every run.
        worst.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        let named: Vec<String> = worst
            .iter()
            .take(3)
            .map(|&(o, _)| format!("'{}'", name(o)))
            .collect();
        let more = if worst.len() > 3 {
            format!(" and {} more", worst.len() - 3)
        } else {
            String::new()
        };
        Some(format!(
            "{:.0} % of the view shows back faces of one-sided surfaces (object {}{more}): the model may be wound the wrong way; flip its faces, or set `two_sided: true` on its material",
            100.0 * fraction,
            named.join(", ")
        ))
    }
}

/// One edge of a screen triangle, evaluated the same way by both triangles
/// that share it.
#[derive(Clone, Copy, Debug)]
struct Edge {
    /// The lexicographically smaller end point (x, then y).
    origin: DVec2,
    /// The other end point minus `origin`.
    direction: DVec2,
    /// ±1: makes [`Edge::value`] positive on the triangle's side.
    sign: f64,
    /// Whether a sample exactly on the edge is the triangle's (top-left rule).
    owns_ties: bool,
}

impl Edge {
    fn new(from: DVec2, to: DVec2, orientation: f64) -> Self {
        let forward = (from.x, from.y) < (to.x, to.y);
        let (origin, end) = if forward { (from, to) } else { (to, from) };
        let direction = end - origin;
        let sign = if forward { orientation } else { -orientation };
        // Gradient of the signed value: moving the sample by (ε, ε²) makes the
        // value positive exactly when this is "right, or straight down".
        let gradient = sign * DVec2::new(-direction.y, direction.x);
        Self {
            origin,
            direction,
            sign,
            owns_ties: gradient.x > 0.0 || (gradient.x == 0.0 && gradient.y > 0.0),
        }
    }

    /// Twice the signed area of the triangle (edge, p): positive on the
    /// triangle's side.
    #[inline]
    fn value(&self, p: DVec2) -> f64 {
        self.sign * self.direction.perp_dot(p - self.origin)
    }

    #[inline]
    fn admits(&self, value: f64) -> bool {
        value > 0.0 || (value == 0.0 && self.owns_ties)
    }
}

/// A projected, clipped triangle ready for scan conversion.
struct ScreenTriangle {
    /// Edge k runs from corner k to corner k + 1 (mod 3), opposite corner k + 2.
    edges: [Edge; 3],
    inv_z: [f32; 3],
    /// Attribute / z at each corner.
    attr_over_z: [Vec3; 3],
    min: Vec2,
    max: Vec2,
    front: bool,
    /// The scene object it belongs to (for counting back faces).
    object: u32,
    /// The mesh piece it belongs to.
    piece: u32,
}

impl ScreenTriangle {
    /// `None` for a triangle of zero area or with a corner not finite.
    fn new(p: [Vec2; 3], inv_z: [f32; 3], attr_over_z: [Vec3; 3], front: bool) -> Option<Self> {
        let min = p[0].min(p[1]).min(p[2]);
        let max = p[0].max(p[1]).max(p[2]);
        if !(min.is_finite() && max.is_finite()) {
            return None;
        }
        let q = p.map(|c| c.as_dvec2());
        let area = (q[1] - q[0]).perp_dot(q[2] - q[0]);
        if area == 0.0 || !area.is_finite() {
            return None;
        }
        let orientation = area.signum();
        Some(Self {
            edges: [0, 1, 2].map(|k| Edge::new(q[k], q[(k + 1) % 3], orientation)),
            inv_z,
            attr_over_z,
            min,
            max,
            front,
            object: u32::MAX,
            piece: NO_FRONT,
        })
    }

    /// Barycentric weights of `p` when the triangle covers it.
    #[inline]
    fn weights(&self, p: DVec2) -> Option<[f32; 3]> {
        let e = self.edges.map(|edge| edge.value(p));
        if !(0..3).all(|k| self.edges[k].admits(e[k])) {
            return None;
        }
        // Corner k's weight is the edge opposite it, k + 1; the three sum to
        // twice the area (> 0: at most one is 0 inside a triangle of area > 0).
        let sum = e[0] + e[1] + e[2];
        Some([
            (e[1] / sum) as f32,
            (e[2] / sum) as f32,
            (e[0] / sum) as f32,
        ])
    }
}

/// Rasterizes every element with the given per-vertex radiance at `samples`
/// × `samples` per pixel. Back faces of one-sided surfaces are drawn black;
/// a two-sided face's back is its twin ([`crate::mesh::Side`]), drawn as a
/// front, and the twin seen from behind is not drawn at all (the two lie at
/// one depth, so the z-test could not choose between them).
pub fn rasterize(
    camera: &Camera,
    mesh: &Mesh,
    vertex_radiance: &[Vec3],
    samples: Samples,
) -> RadianceImage {
    rasterize_with(camera, mesh, vertex_radiance, samples, false)
}

/// [`rasterize`], keeping [`RadianceImage::front_pieces`]: for the views
/// that shade every pixel sample.
pub fn rasterize_keeping_pieces(
    camera: &Camera,
    mesh: &Mesh,
    vertex_radiance: &[Vec3],
    samples: Samples,
) -> RadianceImage {
    rasterize_with(camera, mesh, vertex_radiance, samples, true)
}

fn rasterize_with(
    camera: &Camera,
    mesh: &Mesh,
    vertex_radiance: &[Vec3],
    samples: Samples,
    keep_pieces: bool,
) -> RadianceImage {
    let near = near_plane(mesh);
    let cam: Vec<Vec3> = mesh
        .vertices
        .iter()
        .map(|v| camera.to_camera_space(v.position))
        .collect();
    let mut triangles = Vec::new();
    for e in &mesh.elements {
        let front = faces_camera(camera, mesh, e);
        if !front && mesh.twin_piece(e.piece).is_some() {
            continue;
        }
        let object = mesh.patches[mesh.pieces[e.piece as usize].patch as usize].object;
        let first = triangles.len();
        // The element's own triangles, T-vertices included: no cracks.
        for tri in e.triangles().as_slice() {
            let corners = tri.map(|k| (cam[k as usize], vertex_radiance[k as usize]));
            clip_and_project(camera, near, corners, front, &mut triangles);
        }
        for t in &mut triangles[first..] {
            t.object = object;
            t.piece = e.piece;
        }
    }
    rasterize_triangles(
        camera.width,
        camera.height,
        &triangles,
        samples,
        keep_pieces,
    )
}

fn rasterize_triangles(
    width: u32,
    height: u32,
    triangles: &[ScreenTriangle],
    samples: Samples,
    keep_pieces: bool,
) -> RadianceImage {
    let n = samples.per_axis() as usize;
    let (w, h) = (width as usize, height as usize);
    let offsets: Vec<DVec2> = (0..n * n)
        .map(|k| samples.offset((k % n) as u32, (k / n) as u32))
        .collect();
    let mut pixels = vec![Vec3::ZERO; w * h];
    // The z-buffer is kept for depth-tested overlays: each band scans into its own
    // rows of it, as of the pixels.
    let mut depth = vec![0.0f32; w * h * n * n];
    let bands: Vec<_> = pixels
        .par_chunks_mut(BAND_ROWS * w)
        .zip(depth.par_chunks_mut(BAND_ROWS * w * n * n))
        .enumerate()
        .map(|(band, (chunk, depth))| {
            let y0 = band * BAND_ROWS;
            let rows = chunk.len() / w;
            let mut radiance = vec![Vec3::ZERO; depth.len()];
            let mut front = vec![false; depth.len()];
            let mut object = vec![u32::MAX; depth.len()];
            let mut front_pieces = vec![NO_FRONT; depth.len()];
            let mut target = Band {
                y0,
                rows,
                width: w,
                n,
                offsets: &offsets,
                radiance: &mut radiance,
                depth,
                front: &mut front,
                object: &mut object,
                front_pieces: &mut front_pieces,
            };
            for t in triangles {
                if t.max.y < y0 as f32 || t.min.y > (y0 + rows) as f32 {
                    continue;
                }
                target.scan(t);
            }
            let (covered, front_samples) = resolve(chunk, &radiance, &front, w, n);
            let mut back = BTreeMap::new();
            for (k, &o) in object.iter().enumerate() {
                if o != u32::MAX && !front[k] {
                    *back.entry(o).or_insert(0usize) += 1;
                }
            }
            if !keep_pieces {
                front_pieces = Vec::new();
            }
            (covered, front_samples, back, front_pieces)
        })
        .collect();
    // In band order: the same image for any thread count.
    let (mut covered, mut front_samples) = (0, 0);
    let mut back = BTreeMap::new();
    let mut front_pieces = Vec::with_capacity(if keep_pieces { w * h * n * n } else { 0 });
    for (band_covered, band_front, band_back, band_pieces) in bands {
        covered += band_covered;
        front_samples += band_front;
        for (o, count) in band_back {
            *back.entry(o).or_insert(0usize) += count;
        }
        front_pieces.extend(band_pieces);
    }
    RadianceImage {
        width,
        height,
        pixels,
        covered,
        front_samples,
        back_samples: back.into_iter().collect(),
        samples,
        depth,
        front_pieces,
    }
}

/// Box-filters a band's samples into its pixels; returns the band's covered
/// pixels and front-facing samples.
fn resolve(
    pixels: &mut [Vec3],
    radiance: &[Vec3],
    front: &[bool],
    width: usize,
    n: usize,
) -> (usize, usize) {
    let weight = 1.0 / (n * n) as f32;
    let (mut covered, mut front_samples) = (0, 0);
    for (k, pixel) in pixels.iter_mut().enumerate() {
        let (x, y) = (k % width, k / width);
        let (mut sum, mut seen) = (Vec3::ZERO, 0);
        for j in 0..n {
            let row = (y * n + j) * width * n + x * n;
            for s in row..row + n {
                sum += radiance[s];
                seen += front[s] as usize;
            }
        }
        *pixel = sum * weight;
        covered += (seen > 0) as usize;
        front_samples += seen;
    }
    (covered, front_samples)
}

/// The sample rows of one band of pixel rows, being scanned into.
struct Band<'a> {
    /// First pixel row.
    y0: usize,
    /// Pixel rows.
    rows: usize,
    /// Image width, pixels.
    width: usize,
    /// Samples per pixel along each axis.
    n: usize,
    /// Sample offsets within a pixel, sample (i, j) at `i + n·j`.
    offsets: &'a [DVec2],
    radiance: &'a mut [Vec3],
    depth: &'a mut [f32],
    front: &'a mut [bool],
    /// Scene object of the surface drawn at each sample (`u32::MAX`: none).
    object: &'a mut [u32],
    /// Piece of the front face drawn at each sample ([`NO_FRONT`]: none).
    front_pieces: &'a mut [u32],
}

impl Band<'_> {
    /// Scan-converts one triangle into the band's samples.
    fn scan(&mut self, t: &ScreenTriangle) {
        let n = self.n;
        // Pixels whose samples may be covered; the edge test decides.
        let x_lo = t.min.x.floor().max(0.0) as usize;
        let x_hi = (t.max.x.floor() as i64).min(self.width as i64 - 1);
        let y_lo = (t.min.y.floor().max(self.y0 as f32) as usize).max(self.y0);
        let y_hi = (t.max.y.floor() as i64).min((self.y0 + self.rows) as i64 - 1);
        if x_hi < x_lo as i64 || y_hi < y_lo as i64 {
            return;
        }
        let row_len = self.width * n;
        for y in y_lo..=y_hi as usize {
            for x in x_lo..=x_hi as usize {
                let corner = DVec2::new(x as f64, y as f64);
                for (k, offset) in self.offsets.iter().enumerate() {
                    let Some(w) = t.weights(corner + *offset) else {
                        continue;
                    };
                    let (i, j) = (k % n, k / n);
                    let s = ((y - self.y0) * n + j) * row_len + x * n + i;
                    let inv_z = w[0] * t.inv_z[0] + w[1] * t.inv_z[1] + w[2] * t.inv_z[2];
                    if inv_z <= self.depth[s] {
                        continue;
                    }
                    self.depth[s] = inv_z;
                    self.front[s] = t.front;
                    self.object[s] = t.object;
                    self.front_pieces[s] = if t.front { t.piece } else { NO_FRONT };
                    self.radiance[s] = if t.front {
                        (w[0] * t.attr_over_z[0]
                            + w[1] * t.attr_over_z[1]
                            + w[2] * t.attr_over_z[2])
                            / inv_z
                    } else {
                        Vec3::ZERO
                    };
                }
            }
        }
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
            // Cut from the outside end, whichever way this triangle runs along
            // the edge: its neighbour across the edge gets the same point.
            let (out, inside) = if ina { (b, a) } else { (a, b) };
            let t = near_crossing(out.0, inside.0, near);
            poly[n] = (out.0.lerp(inside.0, t), out.1.lerp(inside.1, t));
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
        out.extend(ScreenTriangle::new(p, inv_z, attr_over_z, front));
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
        let img = rasterize(&cam, &mesh, &radiance, Samples::ONE);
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
        let img = rasterize(&below, &mesh, &radiance, Samples::ONE);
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
        let img = rasterize(&up, &mesh, &radiance, Samples::ONE);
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
        let img = rasterize(&below, &mesh, &radiance, Samples::ONE);
        assert!(img.depth.iter().all(|d| (d - 1.0).abs() < 1e-4));
    }

    /// A screen triangle of radiance 1 from image points, pixels.
    fn flat(p: [Vec2; 3]) -> Option<ScreenTriangle> {
        ScreenTriangle::new(p, [1.0; 3], [Vec3::ONE; 3], true)
    }

    /// Twice the signed area and the perimeter of a polygon, pixels.
    fn shoelace(poly: &[DVec2]) -> (f64, f64) {
        let n = poly.len();
        (0..n)
            .map(|k| (poly[k], poly[(k + 1) % n]))
            .fold((0.0, 0.0), |(a, l), (p, q)| {
                (a + p.perp_dot(q), l + p.distance(q))
            })
    }

    /// The part of a convex polygon inside the pixel square at (x, y)
    /// (Sutherland–Hodgman).
    fn clip_to_pixel(poly: &[DVec2], x: f64, y: f64) -> Vec<DVec2> {
        let mut out = poly.to_vec();
        // Inside when `normal · p ≤ limit`.
        for (normal, limit) in [
            (DVec2::X, x + 1.0),
            (-DVec2::X, -x),
            (DVec2::Y, y + 1.0),
            (-DVec2::Y, -y),
        ] {
            let input = std::mem::take(&mut out);
            for k in 0..input.len() {
                let (a, b) = (input[k], input[(k + 1) % input.len()]);
                let (da, db) = (normal.dot(a) - limit, normal.dot(b) - limit);
                if da <= 0.0 {
                    out.push(a);
                }
                if (da < 0.0) != (db < 0.0) && da != 0.0 && db != 0.0 {
                    out.push(a + (b - a) * (da / (da - db)));
                }
            }
        }
        out
    }

    #[test]
    fn every_sample_on_shared_edges_and_vertices_belongs_to_one_triangle() {
        // An 8 × 8 grid of cells with corners at (a + 1/32, b + 1/32): at 4 × 4
        // samples, sample (0, 0) of pixel (a, b) is exactly a corner, the
        // cells' horizontal and vertical edges run through samples, and a
        // diagonal from (a, b) to (a + 1, b + 1) through samples (i, i). Cells
        // alternate diagonals; every third is a fan around its centre.
        let samples = Samples::new(4).unwrap();
        let corner = |a: usize, b: usize| Vec2::new(a as f32, b as f32) + Vec2::splat(1.0 / 32.0);
        let mut triangles = Vec::new();
        for b in 0..8 {
            for a in 0..8 {
                let q = [
                    corner(a, b),
                    corner(a + 1, b),
                    corner(a + 1, b + 1),
                    corner(a, b + 1),
                ];
                let fans: &[[Vec2; 3]] = &match (a + 2 * b) % 3 {
                    0 => vec![[q[0], q[1], q[2]], [q[0], q[2], q[3]]],
                    1 => vec![[q[0], q[1], q[3]], [q[1], q[2], q[3]]],
                    _ => {
                        let c = 0.25 * (q[0] + q[1] + q[2] + q[3]);
                        // Mixed windings: the rule must not depend on them.
                        vec![
                            [c, q[0], q[1]],
                            [c, q[2], q[1]],
                            [c, q[2], q[3]],
                            [c, q[0], q[3]],
                        ]
                    }
                };
                triangles.extend(fans.iter().map(|&t| flat(t).unwrap()));
            }
        }
        let (lo, hi) = (1.0 / 32.0, 8.0 + 1.0 / 32.0);
        let mut ties = 0;
        for y in 0..10 {
            for x in 0..10 {
                for j in 0..4 {
                    for i in 0..4 {
                        let p = DVec2::new(x as f64, y as f64) + samples.offset(i, j);
                        let claims = triangles.iter().filter(|t| t.weights(p).is_some()).count();
                        // The union is [lo, hi)²: its top and left edges are
                        // top-left edges, its bottom and right edges are not.
                        let inside = (lo..hi).contains(&p.x) && (lo..hi).contains(&p.y);
                        assert_eq!(claims, inside as usize, "sample {p}");
                        let on_edge = triangles
                            .iter()
                            .any(|t| t.edges.iter().any(|e| e.value(p) == 0.0));
                        ties += on_edge as usize;
                    }
                }
            }
        }
        // The test means something only if many samples are exact ties: the
        // 81 corners, and samples (1, 1) to (3, 3) of each of the 22 cells cut
        // from (a, b) to (a + 1, b + 1), 147 at least, besides what the fans'
        // edges pass through.
        assert!(ties >= 81 + 3 * 22, "{ties} samples on edges");
    }

    #[test]
    fn pixels_along_edges_match_the_box_filtered_polygon() {
        // Random convex quads (two triangles each, some along the other
        // diagonal): each pixel against the exact area of the quad inside it.
        // Bound: in one pixel, a straight edge cuts at most 2N − 1 of the
        // N × N cells holding one sample each; every other cell is all in or
        // all out, and its sample says which. So a pixel that no corner falls
        // in is off by at most (2N − 1)/N² of its area: 1 at N = 1, 7/16 at
        // N = 4, wherever the edge passes.
        let size = 48u32;
        for n in [1u32, 4] {
            let samples = Samples::new(n).unwrap();
            let bound = (2 * n - 1) as f64 / (n * n) as f64;
            let (mut worst, mut sum, mut count) = (0.0f64, 0.0f64, 0usize);
            for q in 0..40u64 {
                let r = |k: u64| crate::random::unit_f32(crate::random::hash(7, &[q, k])) as f64;
                let c = DVec2::new(8.0 + 32.0 * r(0), 8.0 + 32.0 * r(1));
                let (a, b) = (4.0 + 10.0 * r(2), 4.0 + 10.0 * r(3));
                let angle = std::f64::consts::TAU * r(4);
                // An affine image of a square: convex, corners counter-clockwise.
                let (u, v) = (
                    DVec2::from_angle(angle) * a,
                    DVec2::from_angle(angle + 0.3 + 1.2 * r(5)) * b,
                );
                let poly = [c - u - v, c + u - v, c + u + v, c - u + v];
                let p = poly.map(|d| d.as_vec2());
                let tris = if q % 2 == 0 {
                    [[p[0], p[1], p[2]], [p[0], p[2], p[3]]]
                } else {
                    [[p[0], p[1], p[3]], [p[1], p[2], p[3]]]
                };
                let triangles: Vec<_> = tris.iter().filter_map(|&t| flat(t)).collect();
                let img = rasterize_triangles(size, size, &triangles, samples, false);
                let poly: Vec<DVec2> = p.iter().map(|c| c.as_dvec2()).collect();
                for y in 0..size as usize {
                    for x in 0..size as usize {
                        let exact =
                            0.5 * shoelace(&clip_to_pixel(&poly, x as f64, y as f64)).0.abs();
                        if exact == 0.0 || exact == 1.0 {
                            continue;
                        }
                        let has_corner = poly
                            .iter()
                            .any(|c| c.floor() == DVec2::new(x as f64, y as f64));
                        let error = (img.pixels[y * size as usize + x].x as f64 - exact).abs();
                        if !has_corner {
                            assert!(
                                error <= bound + 1e-6,
                                "N = {n}, quad {q}, pixel ({x}, {y}): {error}"
                            );
                            worst = worst.max(error);
                        }
                        sum += error;
                        count += 1;
                    }
                }
            }
            eprintln!(
                "N = {n}: {count} edge pixels, mean |error| {:.4}, max {:.4} (bound {bound:.4})",
                sum / count as f64,
                worst
            );
            if n == 4 {
                // What the issue asked: no edge pixel off by half or more.
                assert!(worst < 0.5, "{worst}");
            }
        }
    }

    #[test]
    fn a_rasterized_polygon_covers_its_projected_area() {
        // Random quads seen in perspective through the whole path (camera,
        // near plane, facing test, the element mesh's shared edges): the
        // covered samples against the analytic area of the projected quad.
        //
        // Bound, derived: give each sample the cell of the N × N grid it lies
        // in (side h = 1/N px, the sample at most d = √2·h·(1 − 1/(2N)) from
        // any point of it). Cells whose sample is covered lie within d of the
        // quad, and every point deeper than d inside has its cell's sample
        // covered, so for a convex quad of area A and perimeter P
        // −P·d ≤ covered·h² − A ≤ P·d + π·d². Sampling is unbiased, so over
        // M quads placed at random the mean of (covered·h² − A)/P is 0 with a
        // standard deviation ≤ d/√M: it must stay within 4·d/√M. A rasterizer
        // that lost a third of a pixel along every edge would miss by 1/3.
        let m = 120u64;
        for n in [1u32, 4] {
            let samples = Samples::new(n).unwrap();
            let h = 1.0 / n as f64;
            let d = std::f64::consts::SQRT_2 * h * (1.0 - 0.5 / n as f64);
            let mut normalized = 0.0;
            for q in 0..m {
                let r = |k: u64| crate::random::unit_f32(crate::random::hash(11, &[q, k]));
                let centre = Vec3::new(0.4 * (r(0) - 0.5), 0.4 * (r(1) - 0.5), -1.5 - r(2));
                let normal = Vec3::new(r(3) - 0.5, r(4) - 0.5, 1.0).normalize();
                let u = normal.any_orthonormal_vector();
                let v = normal.cross(u);
                let (a, b) = (0.05 + 0.1 * r(5), 0.05 + 0.1 * r(6));
                let corners = [
                    centre - a * u - b * v,
                    centre + a * u - b * v,
                    centre + a * u + b * v,
                    centre - a * u + b * v,
                ];
                let text = corners
                    .iter()
                    .map(|c| format!("({}, {}, {})", c.x, c.y, c.z))
                    .collect::<Vec<_>>()
                    .join(", ");
                let mesh = Mesh::build(
                    &crate::mesh::tests_support::scene(&format!(
                        r#"(materials: {{ "m": (reflectance: (0.5, 0.5, 0.5)) }},
                            objects: [(name: "q", shape: Quad([{text}]), material: "m")])"#
                    )),
                    0.1,
                )
                .unwrap();
                let cam = Camera::look_at(Vec3::ZERO, -Vec3::Z, Vec3::Y, 60.0, 128, 128).unwrap();
                let img = rasterize(&cam, &mesh, &vec![Vec3::ONE; mesh.vertices.len()], samples);
                let projected: Vec<DVec2> = corners
                    .iter()
                    .map(|&c| to_image(&cam, cam.to_camera_space(c)).as_dvec2())
                    .collect();
                let (area2, perimeter) = shoelace(&projected);
                let area = 0.5 * area2.abs();
                let covered = img.front_samples as f64 * h * h;
                let error = covered - area;
                assert!(
                    error >= -perimeter * d
                        && error <= perimeter * d + std::f64::consts::PI * d * d,
                    "N = {n}, quad {q}: covered {covered} px², analytic {area} px², perimeter {perimeter} px"
                );
                normalized += error / perimeter;
            }
            let mean = normalized / m as f64;
            assert!(
                mean.abs() <= 4.0 * d / (m as f64).sqrt(),
                "N = {n}: mean (covered − area)/perimeter {mean} px"
            );
        }
    }
}
