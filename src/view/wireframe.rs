//! Wireframe overlay: the outline of every element drawn over the display
//! pixels, so that a user sees where the mesh put its elements.
//!
//! Each element edge (corner to corner) is projected, clipped against the near
//! plane and the image, and drawn as a line one pixel wide, antialiased on the
//! rasterizer's own samples: a sample is marked when it lies within half a
//! pixel of the edge and the edge there is not behind the sample's nearest
//! surface in the z-buffer kept by [`rasterize`](super::rasterize). Each pixel
//! is then blended once with [`LINE_RGB`], by [`LINE_ALPHA`] times the fraction
//! of its samples marked, so crossing edges and shared corners do not darken
//! twice and the result does not depend on the order of the edges.

use super::RadianceImage;
use super::projection::{faces_camera, near_crossing, near_plane, to_image};
use crate::camera::Camera;
use crate::mesh::Mesh;
use glam::{DVec2, Vec2, Vec3};

/// Line colour, 8-bit sRGB: a neutral dark grey. Blended at [`LINE_ALPHA`] it
/// takes white (255) down to 135 and lifts black (shadows, back faces, the
/// background) to 55, so a line reads on light and dark surfaces alike; only
/// surfaces near code value 80 (deep shadow) hide it. Grey has no hue to be
/// mistaken for a coloured wall.
pub const LINE_RGB: [u8; 3] = [80, 80, 80];

/// Weight of [`LINE_RGB`] in a pixel all of whose samples are on a line, in
/// 256ths, applied to the sRGB code values (a blend as the eye sees it on
/// screen, not in linear light): a line covering a fraction f of a pixel of
/// code value s makes it s + (line − s)·f·LINE_ALPHA/256.
pub const LINE_ALPHA: u16 = 176;

/// Half the line's width, pixels: lines are one pixel wide.
const HALF_WIDTH: f64 = 0.5;

/// How far behind the z-buffer's surface an edge may be and still be drawn, as
/// a multiple of one pixel's angular size (tan of the angle a pixel subtends,
/// i.e. its height at 1 m distance).
///
/// A sample within half a pixel of an edge is tested at the nearest point of
/// the edge, but the z-buffer holds the depth of the sample, up to half a
/// pixel away. On the edge's own surface seen at a grazing angle θ, depth
/// changes by about (pixel angle) / tan θ of itself per pixel, so the edge can
/// seem slightly behind its own surface. A tolerance of 8 pixel angles keeps
/// edges unbroken on surfaces down to θ ≈ atan(½ / 8) ≈ 3.6° at any
/// resolution, while an edge hidden behind another surface stays hidden
/// unless that surface is within 8 pixel angles (≈ 1.1 % at 512 px and 40°) of
/// its depth in front of it.
const DEPTH_TOLERANCE_PIXELS: f32 = 8.0;

/// Floor of the relative depth tolerance: f32 rounding of 1/z interpolated by
/// the scan and along the line, for very small pixels.
const DEPTH_TOLERANCE_FLOOR: f32 = 1e-4;

/// Draws the element outlines of `mesh` over `pixels`, the 8-bit sRGB display
/// pixels (RGB, row-major, top row first) of `image` as rasterized by `camera`.
///
/// Only edges of front-facing elements are drawn, each once (by its unordered
/// pair of corner vertices), and only where they are not hidden by a nearer
/// surface. Pixels that no edge reaches are left byte for byte as they were.
///
/// Panics when the sizes of `pixels`, `image` (its z-buffer included) and
/// `camera` disagree.
pub fn draw_wireframe(pixels: &mut [u8], image: &RadianceImage, camera: &Camera, mesh: &Mesh) {
    assert_eq!(
        pixels.len(),
        3 * image.pixels.len(),
        "display pixels vs image"
    );
    let n = image.samples.per_axis();
    let all = n * n;
    for (k, &marked) in edge_coverage(image, camera, mesh)
        .iter()
        .enumerate()
        .filter(|(_, m)| **m > 0)
    {
        for (c, &line) in pixels[3 * k..3 * k + 3].iter_mut().zip(&LINE_RGB) {
            *c = blend(*c, line, marked as u32, all);
        }
    }
}

/// s + (line − s)·(marked/all)·LINE_ALPHA/256, rounded to nearest: with one
/// sample per pixel, exactly the 8-bit blend of a whole pixel.
#[inline]
fn blend(s: u8, line: u8, marked: u32, all: u32) -> u8 {
    let a = LINE_ALPHA as u32 * marked;
    let den = 256 * all;
    ((s as u32 * (den - a) + line as u32 * a + den / 2) / den) as u8
}

/// Per pixel (row-major), how many of its samples lie on a visible element
/// edge: what [`draw_wireframe`] blends by. Panics as it does.
pub fn edge_coverage(image: &RadianceImage, camera: &Camera, mesh: &Mesh) -> Vec<u16> {
    let (w, h) = (image.width as usize, image.height as usize);
    assert!(
        camera.width == image.width && camera.height == image.height,
        "camera and image sizes differ"
    );
    let samples = image.samples;
    let n = samples.per_axis() as usize;
    assert_eq!(image.depth.len(), w * h * n * n, "image without a z-buffer");
    let offsets: Vec<DVec2> = (0..n * n)
        .map(|k| samples.offset((k % n) as u32, (k / n) as u32))
        .collect();
    // The rasterizer's near plane, so edges are cut where their surfaces are.
    let near = near_plane(mesh);
    let pixel_angle = 2.0 * camera.tan_half_fov() / camera.height as f32;
    let tolerance = (DEPTH_TOLERANCE_PIXELS * pixel_angle).max(DEPTH_TOLERANCE_FLOOR);

    let mut marked = vec![false; image.depth.len()];
    for (a, b) in front_facing_edges(camera, mesh) {
        let (pa, pb) = (
            camera.to_camera_space(mesh.vertices[a as usize].position),
            camera.to_camera_space(mesh.vertices[b as usize].position),
        );
        let Some((p0, iz0, p1, iz1)) = clip_and_project(camera, near, pa, pb) else {
            continue;
        };
        let (p0, p1) = (p0.as_dvec2(), p1.as_dvec2());
        let d = p1 - p0;
        let length2 = d.length_squared();
        // Every pixel within half a pixel of the segment, by its bounding box
        // row by row: on each pixel row the segment's own x range, widened.
        let (y_lo, y_hi) = (
            ((p0.y.min(p1.y) - HALF_WIDTH).floor().max(0.0)) as usize,
            ((p0.y.max(p1.y) + HALF_WIDTH).floor().min(h as f64 - 1.0)) as i64,
        );
        for y in y_lo as i64..=y_hi {
            let (row_top, row_bottom) = (y as f64 - HALF_WIDTH, y as f64 + 1.0 + HALF_WIDTH);
            let (x_min, x_max) = x_range(p0, p1, row_top, row_bottom);
            let x_lo = (x_min - HALF_WIDTH).floor().max(0.0) as usize;
            let x_hi = ((x_max + HALF_WIDTH).floor()).min(w as f64 - 1.0) as i64;
            for x in x_lo as i64..=x_hi {
                let corner = DVec2::new(x as f64, y as f64);
                for (k, offset) in offsets.iter().enumerate() {
                    let p = corner + *offset;
                    let t = if length2 > 0.0 {
                        ((p - p0).dot(d) / length2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    if p.distance_squared(p0 + t * d) > HALF_WIDTH * HALF_WIDTH {
                        continue;
                    }
                    let (i, j) = (k % n, k / n);
                    let s = (y as usize * n + j) * w * n + x as usize * n + i;
                    // 1/z is affine in image coordinates along a projected line.
                    let inv_z = iz0 + t as f32 * (iz1 - iz0);
                    // Drawn unless the nearest surface is nearer than the edge
                    // by more than the tolerance: z_edge ≤ z_surface · (1 + tolerance).
                    if inv_z * (1.0 + tolerance) >= image.depth[s] {
                        marked[s] = true;
                    }
                }
            }
        }
    }
    (0..w * h)
        .map(|k| {
            let (x, y) = (k % w, k / w);
            (0..n)
                .map(|j| {
                    let row = (y * n + j) * w * n + x * n;
                    marked[row..row + n].iter().filter(|&&m| m).count() as u16
                })
                .sum()
        })
        .collect()
}

/// The x range of the segment p0–p1 within the horizontal band
/// `top ≤ y ≤ bottom` (the whole segment's x range if it is horizontal).
fn x_range(p0: DVec2, p1: DVec2, top: f64, bottom: f64) -> (f64, f64) {
    let d = p1 - p0;
    if d.y == 0.0 {
        return (p0.x.min(p1.x), p0.x.max(p1.x));
    }
    let (mut t0, mut t1) = ((top - p0.y) / d.y, (bottom - p0.y) / d.y);
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    let (t0, t1) = (t0.clamp(0.0, 1.0), t1.clamp(0.0, 1.0));
    let (xa, xb) = (p0.x + t0 * d.x, p0.x + t1 * d.x);
    (xa.min(xb), xa.max(xb))
}

/// The corner-to-corner edges of front-facing elements as sorted, distinct
/// vertex pairs (a < b), zero-length edges left out.
fn front_facing_edges(camera: &Camera, mesh: &Mesh) -> Vec<(u32, u32)> {
    let mut edges = Vec::with_capacity(4 * mesh.elements.len());
    for e in &mesh.elements {
        let v = e.vertices;
        // Back faces are drawn black, their edges not.
        if !faces_camera(camera, mesh, e) {
            continue;
        }
        for i in 0..4 {
            let (a, b) = (v[i], v[(i + 1) % 4]);
            // The apex row of a triangle piece repeats a corner (v11 == v01).
            if a == b || mesh.vertices[a as usize].position == mesh.vertices[b as usize].position {
                continue;
            }
            edges.push((a.min(b), a.max(b)));
        }
    }
    edges.sort_unstable();
    edges.dedup();
    edges
}

/// Clips a camera-space segment against z = near, projects it and clips it to
/// the image rectangle: the image-space end points and their 1/z, or `None`
/// when nothing of it is in view.
fn clip_and_project(
    camera: &Camera,
    near: f32,
    mut a: Vec3,
    mut b: Vec3,
) -> Option<(Vec2, f32, Vec2, f32)> {
    if a.z < near && b.z < near {
        return None;
    }
    if a.z < near {
        a = a.lerp(b, near_crossing(a, b, near));
    } else if b.z < near {
        b = b.lerp(a, near_crossing(b, a, near));
    }
    let (p0, p1) = (to_image(camera, a), to_image(camera, b));
    let (iz0, iz1) = (1.0 / a.z, 1.0 / b.z);
    if !(p0.is_finite() && p1.is_finite()) {
        return None;
    }
    // Liang–Barsky against [0, width] × [0, height], so that an edge reaching
    // far outside the view (near the near plane) is not walked pixel by pixel.
    let d = p1 - p0;
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for (q, r) in [
        (-d.x, p0.x),
        (d.x, camera.width as f32 - p0.x),
        (-d.y, p0.y),
        (d.y, camera.height as f32 - p0.y),
    ] {
        if q == 0.0 {
            if r < 0.0 {
                return None;
            }
        } else {
            let t = r / q;
            if q < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    Some((
        p0 + t0 * d,
        iz0 + t0 * (iz1 - iz0),
        p0 + t1 * d,
        iz0 + t1 * (iz1 - iz0),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::srgb_u8;
    use crate::mesh::tests_support::scene;
    use crate::view::{Samples, rasterize};

    /// Image size, pixels.
    const SIZE: u32 = 96;

    /// A 2 m square at z = 0 facing +z, 8 × 8 elements; with `occluder`, also a
    /// 0.6 m square at z = 1 facing +z in front of its middle (3 × 3 elements).
    fn mesh(occluder: bool) -> Mesh {
        let near = if occluder {
            r#"(name: "near", shape: Quad([(-0.3,-0.3,1), (0.3,-0.3,1), (0.3,0.3,1), (-0.3,0.3,1)]), material: "m"),"#
        } else {
            ""
        };
        let s = scene(&format!(
            r#"(
            materials: {{ "m": (reflectance: (0.5, 0.5, 0.5)) }},
            objects: [
                (name: "far", shape: Quad([(-1,-1,0), (1,-1,0), (1,1,0), (-1,1,0)]), material: "m"),
                {near}
            ],
        )"#
        ));
        Mesh::build(&s, 0.25).unwrap()
    }

    /// Looking down −z from 3 m, slightly off-axis so that no edge projects onto
    /// a pixel boundary.
    fn camera() -> Camera {
        let eye = Vec3::new(0.013, 0.021, 3.0);
        Camera::look_at(eye, eye - Vec3::Z, Vec3::Y, 60.0, SIZE, SIZE).unwrap()
    }

    /// Rasterized radiance 0.5 everywhere at the default 4 × 4 samples and its
    /// display pixels (sRGB of the radiance clipped to 1: any bytes do, as
    /// long as they are not the line's).
    fn render(mesh: &Mesh, cam: &Camera) -> (RadianceImage, Vec<u8>) {
        render_at(mesh, cam, Samples::DEFAULT)
    }

    fn render_at(mesh: &Mesh, cam: &Camera, samples: Samples) -> (RadianceImage, Vec<u8>) {
        let image = rasterize(
            cam,
            mesh,
            &vec![Vec3::splat(0.5); mesh.vertices.len()],
            samples,
        );
        let pixels = image
            .pixels
            .iter()
            .flat_map(|l| l.to_array().map(|c| srgb_u8(c.min(1.0))))
            .collect();
        (image, pixels)
    }

    fn projected(cam: &Camera, p: Vec3) -> Vec2 {
        let (x, y) = cam.project(cam.to_camera_space(p));
        Vec2::new(x, y)
    }

    /// Index of the pixel containing image point `p`.
    fn pixel(p: Vec2) -> usize {
        p.y.floor() as usize * SIZE as usize + p.x.floor() as usize
    }

    /// Every element edge of `patch` as world-space end points.
    fn edges(mesh: &Mesh, patch: u32) -> Vec<(Vec3, Vec3)> {
        mesh.elements
            .iter()
            .filter(|e| mesh.pieces[e.piece as usize].patch == patch)
            .flat_map(|e| {
                let v = e.vertices.map(|k| mesh.vertices[k as usize].position);
                (0..4).map(move |i| (v[i], v[(i + 1) % 4]))
            })
            .filter(|(a, b)| a != b)
            .collect()
    }

    /// Distance in pixels from image point `p` to the nearest projected edge.
    fn distance_to_edges(cam: &Camera, edges: &[(Vec3, Vec3)], p: Vec2) -> f32 {
        edges
            .iter()
            .map(|&(a, b)| {
                let (a, b) = (projected(cam, a), projected(cam, b));
                let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                p.distance(a + t * (b - a))
            })
            .fold(f32::INFINITY, f32::min)
    }

    fn changed(before: &[u8], after: &[u8], k: usize) -> bool {
        before[3 * k..3 * k + 3] != after[3 * k..3 * k + 3]
    }

    #[test]
    fn draws_element_edges_and_leaves_element_interiors() {
        let (mesh, cam) = (mesh(false), camera());
        let (image, plain) = render(&mesh, &cam);
        let mut wired = plain.clone();
        draw_wireframe(&mut wired, &image, &cam, &mesh);
        for (a, b) in edges(&mesh, 0) {
            for t in [0.25, 0.5, 0.75] {
                let p = projected(&cam, a.lerp(b, t));
                assert!(changed(&plain, &wired, pixel(p)), "edge point {p}");
            }
        }
        for e in &mesh.elements {
            let centre = e
                .vertices
                .iter()
                .map(|&k| mesh.vertices[k as usize].position)
                .sum::<Vec3>()
                / 4.0;
            let k = pixel(projected(&cam, centre));
            assert!(!changed(&plain, &wired, k), "element centre {centre}");
        }
        // The line colour is blended in by the pixel's coverage, not written
        // over the surface.
        let coverage = edge_coverage(&image, &cam, &mesh);
        let all = (image.samples.per_axis().pow(2)) as u16;
        let mut partial = 0;
        for (k, &marked) in coverage.iter().enumerate() {
            partial += (marked > 0 && marked < all) as usize;
            for c in 0..3 {
                let (s, line) = (plain[3 * k + c] as u32, LINE_RGB[c] as u32);
                let a = LINE_ALPHA as u32 * marked as u32;
                let expected =
                    (s * (256 * all as u32 - a) + line * a + 128 * all as u32) / (256 * all as u32);
                assert_eq!(
                    wired[3 * k + c] as u32,
                    expected,
                    "pixel {k}, {marked} marked"
                );
            }
        }
        // Antialiased: lines that fall between pixel centres are partly there.
        assert!(partial > 100, "{partial} partly covered pixels");
    }

    #[test]
    fn a_line_is_one_pixel_wide_across_its_length() {
        // Seen straight down, the square's element edges are horizontal and
        // vertical in the image. Summed down a pixel column that crosses one
        // horizontal edge away from every other, the marked fraction is the
        // line's width, 1 px: the samples of a column sit on N² distinct rows
        // per pixel, 1/N² apart, so a band one pixel high holds N² of them,
        // give or take one: 1 ± 1/N².
        let (mesh, cam) = (mesh(false), camera());
        for samples in [Samples::ONE, Samples::DEFAULT, Samples::new(8).unwrap()] {
            let (image, _) = render_at(&mesh, &cam, samples);
            let coverage = edge_coverage(&image, &cam, &mesh);
            let all = samples.per_axis().pow(2) as f32;
            // The horizontal edge y = 0 between x = 0.25 and 0.5 (world).
            let (a, b) = (
                projected(&cam, Vec3::new(0.3, 0.0, 0.0)),
                projected(&cam, Vec3::new(0.45, 0.0, 0.0)),
            );
            let row = a.y.floor() as i64;
            for x in a.x.ceil() as usize..b.x.floor() as usize {
                let width: f32 = (row - 2..=row + 2)
                    .map(|y| coverage[y as usize * SIZE as usize + x] as f32 / all)
                    .sum();
                assert!(
                    (width - 1.0).abs() <= 1.0 / all + 1e-6,
                    "{samples:?}, column {x}: {width} px"
                );
            }
        }
    }

    #[test]
    fn edges_on_a_surface_seen_at_a_grazing_angle_are_unbroken() {
        let mesh = mesh(false);
        // 10° above the square's plane, looking at its middle: with a
        // tolerance of 1 pixel angle or less, edges here break up.
        let eye = Vec3::new(0.013, -3.0, 3.0 * 10f32.to_radians().tan());
        let cam = Camera::look_at(eye, Vec3::ZERO, Vec3::Z, 60.0, SIZE, SIZE).unwrap();
        let (image, plain) = render(&mesh, &cam);
        let mut wired = plain.clone();
        draw_wireframe(&mut wired, &image, &cam, &mesh);
        for (a, b) in edges(&mesh, 0) {
            for i in 1..20 {
                let p = projected(&cam, a.lerp(b, i as f32 / 20.0));
                // A slanted line steps one pixel along its major axis, so the
                // pixel drawn in p's column or row may be p's neighbour.
                let near_p = (-1..=1)
                    .flat_map(|dy| (-1..=1).map(move |dx| p + Vec2::new(dx as f32, dy as f32)))
                    .any(|q| changed(&plain, &wired, pixel(q)));
                assert!(near_p, "edge point {p}");
            }
        }
    }

    #[test]
    fn edges_behind_a_nearer_surface_are_hidden() {
        let (mesh, cam) = (mesh(true), camera());
        let (image, plain) = render(&mesh, &cam);
        let mut wired = plain.clone();
        draw_wireframe(&mut wired, &image, &cam, &mesh);
        let near_edges = edges(&mesh, 1);
        let (lo, hi) = (
            projected(&cam, Vec3::new(-0.3, 0.3, 1.0)),
            projected(&cam, Vec3::new(0.3, -0.3, 1.0)),
        );
        let (mut hidden, mut shown) = (0, 0);
        for (a, b) in edges(&mesh, 0) {
            for i in 1..20 {
                let p = projected(&cam, a.lerp(b, i as f32 / 20.0));
                // Far from the near square's own edges, which are drawn.
                if distance_to_edges(&cam, &near_edges, p) < 3.0 {
                    continue;
                }
                let behind = p.x > lo.x && p.x < hi.x && p.y > lo.y && p.y < hi.y;
                assert_eq!(changed(&plain, &wired, pixel(p)), !behind, "{p}");
                if behind {
                    hidden += 1;
                } else {
                    shown += 1;
                }
            }
        }
        assert!(hidden > 20 && shown > 100, "{hidden} hidden, {shown} shown");

        // From behind, both squares show their backs: no edge is drawn, though
        // each lies on the nearest surface drawn (black) there.
        let eye = Vec3::new(0.013, 0.021, -3.0);
        let back = Camera::look_at(eye, eye + Vec3::Z, Vec3::Y, 60.0, SIZE, SIZE).unwrap();
        let (image, plain) = render(&mesh, &back);
        assert!(image.depth.iter().any(|&d| d > 0.0));
        let mut wired = plain.clone();
        draw_wireframe(&mut wired, &image, &back, &mesh);
        assert_eq!(wired, plain);
    }

    #[test]
    fn only_pixels_on_visible_edges_change() {
        let (mesh, cam) = (mesh(true), camera());
        let (image, plain) = render(&mesh, &cam);
        let mut wired = plain.clone();
        draw_wireframe(&mut wired, &image, &cam, &mesh);
        let mask: Vec<bool> = edge_coverage(&image, &cam, &mesh)
            .iter()
            .map(|&m| m > 0)
            .collect();
        let all_edges = [edges(&mesh, 0), edges(&mesh, 1)].concat();
        let mut touched = 0;
        for (k, &marked) in mask.iter().enumerate() {
            assert_eq!(changed(&plain, &wired, k), marked, "pixel {k}");
            if marked {
                touched += 1;
                // A marked sample is within ½ px of an edge and within
                // √2·(½ − 1/32) px of its pixel's centre (4 × 4 samples).
                let (x, y) = (k % SIZE as usize, k / SIZE as usize);
                let centre = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let d = distance_to_edges(&cam, &all_edges, centre);
                assert!(
                    d <= 0.5 + 0.67,
                    "pixel ({x}, {y}) is {d} px from every edge"
                );
            }
        }
        // Lines, not fills: most of the image is left byte for byte.
        assert!(touched > 0 && touched < mask.len() / 3, "{touched}");
    }
}
