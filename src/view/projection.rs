//! What the rasterizer and the wireframe overlay must agree on: the near plane,
//! which elements face the camera, and where a camera-space segment crosses the
//! near plane. Kept in one place so that an edge is cut exactly where its
//! surface is, and drawn only where its surface is drawn front-facing.

use crate::camera::Camera;
use crate::mesh::{Element, Mesh};
use glam::{Vec2, Vec3};

/// Camera-space depth of the near plane, metres: 10⁻⁵ of the mesh's bounding-box
/// diagonal, so that clipping is scale-free and every 1/z stays finite.
pub fn near_plane(mesh: &Mesh) -> f32 {
    let (lo, hi) = mesh.vertices.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(a, b), v| (a.min(v.position), b.max(v.position)),
    );
    1e-5 * (hi - lo).length().max(1e-12)
}

/// Whether the camera sees the front of `element`. Lambertian surfaces here are
/// one-sided: the rasterizer draws back faces black and the wireframe skips
/// their edges.
pub fn faces_camera(camera: &Camera, mesh: &Mesh, element: &Element) -> bool {
    mesh.pieces[element.piece as usize]
        .normal
        .dot(camera.eye - mesh.vertices[element.vertices[0] as usize].position)
        > 0.0
}

/// The parameter t at which the camera-space segment `from + t·(to − from)`
/// crosses the near plane z = `near`. Callers pass the end behind the near
/// plane as `from` and lerp from it, so a segment is cut at the same point by
/// both triangles that share it and by the wireframe.
#[inline]
pub fn near_crossing(from: Vec3, to: Vec3, near: f32) -> f32 {
    (near - from.z) / (to.z - from.z)
}

/// Image coordinates, pixels, of a camera-space point in front of the near plane.
#[inline]
pub fn to_image(camera: &Camera, c: Vec3) -> Vec2 {
    let (x, y) = camera.project(c);
    Vec2::new(x, y)
}
