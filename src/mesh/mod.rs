//! Mesh: patches that shoot, elements that receive, vertices that carry values.
//!
//! Each input face becomes one [`Patch`]. A patch is one or more planar
//! [`Piece`]s (a bilinear quad, or a triangle stored as a quad with a collapsed
//! edge), and each piece is cut into a regular grid of [`Element`]s no longer
//! than the target edge length. Elements of one piece share their vertices, so
//! radiance interpolated across a surface is continuous.
//!
//! Invariants:
//! - every vertex belongs to exactly one piece (and so one patch);
//! - an element's four vertex indices are `[v00, v10, v11, v01]`; for the apex row
//!   of a triangle piece `v11 == v01`;
//! - values are interpolated linearly on the two triangles (v00, v10, v11) and
//!   (v00, v11, v01) of each element, by the view, the probes, the diffusors and the
//!   energy sums alike ([`Vertex::area_weight`] is the exact integral of that
//!   interpolant's basis function).

pub mod polygon;

use crate::error::{Error, Result};
use crate::scene::Scene;
use glam::{Vec2, Vec3};
use polygon::PieceShape;
use std::collections::HashMap;

/// Hard limit on the number of elements, to turn an absurd `element_size` into a
/// clear error instead of an out-of-memory kill.
pub const MAX_ELEMENTS: usize = 20_000_000;

/// Receivers are lifted off their surface by this fraction of the scene's diagonal.
pub const RECEIVER_LIFT: f32 = 1e-6;
/// Receivers are moved this fraction of the way towards their piece's centre.
pub const RECEIVER_INSET: f32 = 1e-4;

/// A shooter: one input face.
#[derive(Clone, Debug)]
pub struct Patch {
    /// Index of the scene object it came from.
    pub object: u32,
    /// 0-based index of the face within that object.
    pub face: u32,
    /// Index into the scene's materials.
    pub material: u32,
    /// Diffuse reflectance ρ per channel.
    pub reflectance: Vec3,
    /// Emitted radiance Le per channel, W·sr⁻¹·m⁻².
    pub emission: Vec3,
    /// Area, m².
    pub area: f32,
    /// Range of its pieces in [`Mesh::pieces`].
    pub pieces: std::ops::Range<u32>,
}

/// A planar part of a patch with a regular `nu × nv` element grid.
#[derive(Clone, Debug)]
pub struct Piece {
    /// Owning patch.
    pub patch: u32,
    /// Corners p00, p10, p11, p01 (p11 == p01 for a triangle).
    pub corners: [Vec3; 4],
    /// Whether the piece is a triangle (collapsed p11 = p01 edge).
    pub triangle: bool,
    /// Unit front normal.
    pub normal: Vec3,
    /// Elements along u (p00 → p10).
    pub nu: u32,
    /// Elements along v (p00 → p01).
    pub nv: u32,
    /// First element index; the piece's elements are contiguous, row-major in v.
    pub first_element: u32,
    /// First vertex index; the piece's vertices are contiguous.
    pub first_vertex: u32,
    /// Area, m².
    pub area: f32,
}

impl Piece {
    /// Point at parameters (u, v) ∈ [0, 1]² (bilinear).
    #[inline]
    pub fn point(&self, u: f32, v: f32) -> Vec3 {
        let [p00, p10, p11, p01] = self.corners;
        (1.0 - v) * ((1.0 - u) * p00 + u * p10) + v * ((1.0 - u) * p01 + u * p11)
    }

    /// Vertex index of grid node (i, j), 0 ≤ i ≤ nu, 0 ≤ j ≤ nv.
    #[inline]
    pub fn vertex(&self, i: u32, j: u32) -> u32 {
        if self.triangle && j == self.nv {
            self.first_vertex + self.nv * (self.nu + 1)
        } else {
            self.first_vertex + j * (self.nu + 1) + i
        }
    }

    /// Number of distinct vertices.
    pub fn vertex_count(&self) -> u32 {
        if self.triangle {
            self.nv * (self.nu + 1) + 1
        } else {
            (self.nu + 1) * (self.nv + 1)
        }
    }

    /// Element index and local coordinates (s, t) ∈ [0, 1]² of parameters (u, v).
    #[inline]
    pub fn element_at(&self, u: f32, v: f32) -> (u32, f32, f32) {
        let x = (u.clamp(0.0, 1.0) * self.nu as f32).min(self.nu as f32 - 1e-4);
        let y = (v.clamp(0.0, 1.0) * self.nv as f32).min(self.nv as f32 - 1e-4);
        let (i, j) = (x as u32, y as u32);
        (
            self.first_element + j * self.nu + i,
            x - i as f32,
            y - j as f32,
        )
    }

    /// Parameters (u, v) of a point on (or near) the piece: exact for triangles,
    /// Newton's method on the bilinear map for quads.
    pub fn parameters(&self, p: Vec3) -> Vec2 {
        let [p00, p10, p11, p01] = self.corners;
        // Work in the piece's plane, dropping the normal's dominant axis.
        let drop = self.normal.abs().max_position();
        let flat = |q: Vec3| -> Vec2 {
            match drop {
                0 => Vec2::new(q.y, q.z),
                1 => Vec2::new(q.z, q.x),
                _ => Vec2::new(q.x, q.y),
            }
        };
        let (a, b, c, d, x) = (flat(p00), flat(p10), flat(p11), flat(p01), flat(p));
        if self.triangle {
            // p = (1-v)[(1-u) a + u b] + v c: barycentric (1-v)(1-u), (1-v)u, v.
            let (e1, e2, r) = (b - a, c - a, x - a);
            let det = e1.perp_dot(e2);
            let lb = r.perp_dot(e2) / det;
            let lc = e1.perp_dot(r) / det;
            let v = lc.clamp(0.0, 1.0);
            let u = if v < 1.0 {
                (lb / (1.0 - v)).clamp(0.0, 1.0)
            } else {
                0.5
            };
            return Vec2::new(u, v);
        }
        let mut uv = Vec2::splat(0.5);
        for _ in 0..12 {
            let (u, v) = (uv.x, uv.y);
            let f = (1.0 - v) * ((1.0 - u) * a + u * b) + v * ((1.0 - u) * d + u * c) - x;
            let du = (1.0 - v) * (b - a) + v * (c - d);
            let dv = (1.0 - u) * (d - a) + u * (c - b);
            let det = du.perp_dot(dv);
            if det.abs() < 1e-20 {
                break;
            }
            let step = Vec2::new(f.perp_dot(dv), du.perp_dot(f)) / det;
            uv = (uv - step).clamp(Vec2::ZERO, Vec2::ONE);
            if step.length_squared() < 1e-12 {
                break;
            }
        }
        uv
    }
}

/// A receiver: one cell of a piece's grid.
#[derive(Clone, Copy, Debug)]
pub struct Element {
    /// Owning piece.
    pub piece: u32,
    /// Vertex indices `[v00, v10, v11, v01]`.
    pub vertices: [u32; 4],
    /// Area, m².
    pub area: f32,
}

/// A mesh vertex: where irradiance is computed.
#[derive(Clone, Copy, Debug)]
pub struct Vertex {
    /// Position, metres.
    pub position: Vec3,
    /// Owning piece.
    pub piece: u32,
    /// ∫ of this vertex's interpolation basis over the surface, m²: a value v
    /// per vertex integrates to Σ v·area_weight over the mesh.
    pub area_weight: f32,
}

/// The element mesh of a whole scene.
#[derive(Clone, Debug)]
pub struct Mesh {
    /// Shooters, one per kept input face.
    pub patches: Vec<Patch>,
    /// Planar parts of patches.
    pub pieces: Vec<Piece>,
    /// Receivers.
    pub elements: Vec<Element>,
    /// Where values live.
    pub vertices: Vec<Vertex>,
    /// Repairs and skipped faces, each naming its object and face.
    pub warnings: Vec<String>,
    /// Faces skipped (degenerate or duplicate).
    pub skipped_faces: usize,
    /// Length of the scene's bounding-box diagonal, metres: the scale of every
    /// geometric tolerance.
    pub scene_diagonal: f32,
    /// Target element edge length used, metres.
    pub element_size: f32,
}

impl Mesh {
    /// Cuts a scene into patches and elements of edge length ≤ `element_size`.
    pub fn build(scene: &Scene, element_size: f32) -> Result<Self> {
        let (lo, hi) = scene.bounds();
        let diagonal = (hi - lo).length();
        let tolerance = 1e-6 * diagonal;
        let mut mesh = Mesh {
            patches: Vec::new(),
            pieces: Vec::new(),
            elements: Vec::new(),
            vertices: Vec::new(),
            warnings: Vec::new(),
            skipped_faces: 0,
            scene_diagonal: diagonal,
            element_size,
        };
        // Exact duplicates (same vertex set) are kept once: two coincident patches
        // would each shoot and receive, doubling that surface's power.
        let mut seen: HashMap<Vec<[i64; 3]>, (usize, usize)> = HashMap::new();
        let quantum = tolerance.max(f32::MIN_POSITIVE);
        for (oi, object) in scene.objects.iter().enumerate() {
            for (fi, face) in object.faces.iter().enumerate() {
                let who = format!("object '{}' face {}", object.name, fi + 1);
                let mut key: Vec<[i64; 3]> = face
                    .vertices
                    .iter()
                    .map(|v| (*v / quantum).round().as_i64vec3().to_array())
                    .collect();
                key.sort_unstable();
                key.dedup();
                // Back-to-back faces (opposite windings) are both kept.
                let n = polygon::newell(&face.vertices);
                let axis = n.abs().max_position();
                key.push([i64::MAX, axis as i64, n[axis].signum() as i64]);
                if let Some(&(o2, f2)) = seen.get(&key) {
                    mesh.warnings.push(format!(
                        "{who}: coincides with object '{}' face {}: skipped",
                        scene.objects[o2].name,
                        f2 + 1
                    ));
                    mesh.skipped_faces += 1;
                    continue;
                }
                seen.insert(key, (oi, fi));
                let cleaned = polygon::clean(&face.vertices, tolerance);
                for note in &cleaned.notes {
                    mesh.warnings.push(format!("{who}: {note}"));
                }
                if cleaned.skipped {
                    mesh.skipped_faces += 1;
                    continue;
                }
                let material = &scene.materials[face.material];
                let patch = mesh.patches.len() as u32;
                let first_piece = mesh.pieces.len() as u32;
                let mut area = 0.0;
                for shape in &cleaned.pieces {
                    area += mesh.add_piece(patch, shape, element_size)?;
                }
                mesh.patches.push(Patch {
                    object: oi as u32,
                    face: fi as u32,
                    material: face.material as u32,
                    reflectance: material.reflectance,
                    emission: material.emission,
                    area,
                    pieces: first_piece..mesh.pieces.len() as u32,
                });
            }
        }
        if mesh.patches.is_empty() {
            return Err(Error::invalid(
                scene.source.display().to_string(),
                "no usable faces (all degenerate or duplicate)",
            ));
        }
        mesh.warn_about_emitters_facing_nothing(scene, tolerance);
        Ok(mesh)
    }

    /// Faces are one-sided: an emitter whose front half-space holds no other
    /// surface sends all its power into the void, which is almost always a face
    /// wound the wrong way. Such emitters get a warning (they are kept).
    fn warn_about_emitters_facing_nothing(&mut self, scene: &Scene, tolerance: f32) {
        for (pi, patch) in self.patches.iter().enumerate() {
            if patch.emission.max_element() <= 0.0 {
                continue;
            }
            let own = &self.pieces[patch.pieces.start as usize..patch.pieces.end as usize];
            let faces_something = self.pieces.iter().any(|other| {
                other.patch as usize != pi
                    && own.iter().any(|sp| {
                        other
                            .corners
                            .iter()
                            .any(|c| sp.normal.dot(*c - sp.corners[0]) > tolerance)
                    })
            });
            if !faces_something {
                self.warnings.push(format!(
                    "object '{}' face {}: emits light but no surface lies in front of it (faces are one-sided, their front is the side from which the vertices run counter-clockwise): its power is lost",
                    scene.objects[patch.object as usize].name,
                    patch.face + 1
                ));
            }
        }
    }

    /// Adds one piece with its grid of elements and vertices; returns its area.
    fn add_piece(&mut self, patch: u32, shape: &PieceShape, size: f32) -> Result<f32> {
        let [p00, p10, p11, p01] = shape.corners;
        let steps = |len: f32| ((len / size).ceil() as u32).max(1);
        let nu = steps(p00.distance(p10).max(p01.distance(p11)));
        let nv = steps(p00.distance(p01).max(p10.distance(p11)));
        if self.elements.len() + (nu as usize) * (nv as usize) > MAX_ELEMENTS {
            return Err(Error::invalid(
                "mesh.element_size",
                format!(
                    "{size} m would make more than {MAX_ELEMENTS} elements; choose a larger element size"
                ),
            ));
        }
        let normal = polygon::newell(&shape.corners).normalize();
        let mut piece = Piece {
            patch,
            corners: shape.corners,
            triangle: shape.triangle,
            normal,
            nu,
            nv,
            first_element: self.elements.len() as u32,
            first_vertex: self.vertices.len() as u32,
            area: 0.0,
        };
        let piece_index = self.pieces.len() as u32;
        for j in 0..=nv {
            let row = if shape.triangle && j == nv { 1 } else { nu + 1 };
            for i in 0..row {
                let (u, v) = (i as f32 / nu as f32, j as f32 / nv as f32);
                self.vertices.push(Vertex {
                    position: piece.point(if row == 1 { 0.5 } else { u }, v),
                    piece: piece_index,
                    area_weight: 0.0,
                });
            }
        }
        debug_assert_eq!(
            self.vertices.len() as u32 - piece.first_vertex,
            piece.vertex_count()
        );
        for j in 0..nv {
            for i in 0..nu {
                let vs = [
                    piece.vertex(i, j),
                    piece.vertex(i + 1, j),
                    piece.vertex(i + 1, j + 1),
                    piece.vertex(i, j + 1),
                ];
                let p = vs.map(|k| self.vertices[k as usize].position);
                let a1 = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length();
                let a2 = 0.5 * (p[2] - p[0]).cross(p[3] - p[0]).length();
                for (k, w) in [(0, a1 + a2), (1, a1), (2, a1 + a2), (3, a2)] {
                    self.vertices[vs[k] as usize].area_weight += w / 3.0;
                }
                piece.area += a1 + a2;
                self.elements.push(Element {
                    piece: piece_index,
                    vertices: vs,
                    area: a1 + a2,
                });
            }
        }
        let area = piece.area;
        self.pieces.push(piece);
        Ok(area)
    }

    /// Interpolation weights of the (up to) three vertices whose values give the
    /// value at a point of `element`, on the element's triangle that holds it.
    pub fn interpolation(&self, element: u32, p: Vec3) -> [(u32, f32); 3] {
        let e = &self.elements[element as usize];
        let pos = |k: usize| self.vertices[e.vertices[k] as usize].position;
        let (v0, v2) = (pos(0), pos(2));
        let n = self.pieces[e.piece as usize].normal;
        // Which side of the diagonal v00–v11: triangle (0,1,2) or (0,2,3).
        let side = (v2 - v0).cross(p - v0).dot(n);
        let tri = if side <= 0.0 { [0, 1, 2] } else { [0, 2, 3] };
        let (a, b, c) = (pos(tri[0]), pos(tri[1]), pos(tri[2]));
        let area2 = (b - a).cross(c - a).dot(n);
        if area2.abs() < 1e-30 {
            return tri.map(|k| (e.vertices[k], 1.0 / 3.0));
        }
        let wa = (b - p).cross(c - p).dot(n) / area2;
        let wb = (c - p).cross(a - p).dot(n) / area2;
        let mut w = [wa.max(0.0), wb.max(0.0), (1.0 - wa - wb).max(0.0)];
        let sum = w[0] + w[1] + w[2];
        if sum > 0.0 {
            w = w.map(|x| x / sum);
        } else {
            w = [1.0 / 3.0; 3];
        }
        [
            (e.vertices[tri[0]], w[0]),
            (e.vertices[tri[1]], w[1]),
            (e.vertices[tri[2]], w[2]),
        ]
    }

    /// Where a receiver at surface point `p` of `piece` is evaluated: lifted off
    /// the surface by [`RECEIVER_LIFT`] of the scene's diagonal and moved
    /// [`RECEIVER_INSET`] of the way towards the piece's centre, so that a point on
    /// an edge shared with another surface lies inside its own surface and off the
    /// neighbour's plane (a ray from it cannot start *on* the neighbour).
    pub fn evaluation_point(&self, piece: u32, p: Vec3) -> Vec3 {
        let pc = &self.pieces[piece as usize];
        let centre = pc.corners.iter().sum::<Vec3>() / 4.0;
        p + (centre - p) * RECEIVER_INSET + pc.normal * (RECEIVER_LIFT * self.scene_diagonal)
    }

    /// The piece of `patch` nearest to point `p`.
    pub fn piece_of_patch_near(&self, patch: u32, p: Vec3) -> u32 {
        let range = self.patches[patch as usize].pieces.clone();
        range
            .min_by(|&a, &b| {
                let d = |i: u32| {
                    let pc = &self.pieces[i as usize];
                    let uv = pc.parameters(p);
                    pc.point(uv.x, uv.y).distance_squared(p)
                };
                d(a).total_cmp(&d(b))
            })
            .expect("a patch has pieces")
    }

    /// The element of `piece` that holds point `p` (on or near the piece).
    pub fn element_containing(&self, piece: u32, p: Vec3) -> u32 {
        let pc = &self.pieces[piece as usize];
        let uv = pc.parameters(p);
        pc.element_at(uv.x, uv.y).0
    }

    /// Total area, m².
    pub fn area(&self) -> f32 {
        self.patches.iter().map(|p| p.area).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::tests_support::scene;
    use super::*;

    const SCENE: &str = r#"(
        materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
        objects: [
            (name: "quad", shape: Quad([(0,0,0), (2,0,0), (2,1,0), (0,1,0)]), material: "m"),
            (name: "tri", shape: Polygon([(0,0,1), (1,0,1), (0,1,1)]), material: "m"),
        ],
    )"#;

    #[test]
    fn grid_sizes_areas_and_weights_add_up() {
        let mesh = Mesh::build(&scene(SCENE), 0.25).unwrap();
        assert_eq!(mesh.patches.len(), 2);
        let quad = &mesh.pieces[0];
        assert_eq!((quad.nu, quad.nv), (8, 4));
        assert!((mesh.patches[0].area - 2.0).abs() < 1e-5);
        assert!((mesh.patches[1].area - 0.5).abs() < 1e-5);
        let weights: f32 = mesh.vertices.iter().map(|v| v.area_weight).sum();
        assert!((weights - 2.5).abs() < 1e-4, "{weights}");
        // Every element is no longer than the target size.
        for e in &mesh.elements {
            let p = e.vertices.map(|k| mesh.vertices[k as usize].position);
            for k in 0..4 {
                assert!(p[k].distance(p[(k + 1) % 4]) <= 0.25 + 1e-5);
            }
        }
    }

    #[test]
    fn interpolation_reproduces_linear_functions() {
        let mesh = Mesh::build(&scene(SCENE), 0.3).unwrap();
        let f = |p: Vec3| 2.0 * p.x - p.y + 0.5;
        for (piece_index, piece) in mesh.pieces.iter().enumerate() {
            for &(u, v) in &[(0.1, 0.2), (0.77, 0.5), (0.5, 0.95), (0.0, 0.0)] {
                let p = piece.point(u, v);
                let e = mesh.element_containing(piece_index as u32, p);
                let value: f32 = mesh
                    .interpolation(e, p)
                    .iter()
                    .map(|&(k, w)| w * f(mesh.vertices[k as usize].position))
                    .sum();
                assert!((value - f(p)).abs() < 1e-4, "{value} vs {}", f(p));
            }
        }
    }

    #[test]
    fn an_emitter_facing_away_from_every_surface_is_warned_about() {
        let text = |panel: &str| {
            format!(
                r#"(
                materials: {{ "m": (reflectance: (0.5, 0.5, 0.5)), "e": (reflectance: (0, 0, 0), emission: (1, 1, 1)) }},
                objects: [
                    (name: "floor", shape: Quad([(0,0,0), (0,0,1), (1,0,1), (1,0,0)]), material: "m"),
                    (name: "lamp", shape: Quad([{panel}]), material: "e"),
                ],
            )"#
            )
        };
        let up = "(0,1,0), (0,1,1), (1,1,1), (1,1,0)";
        let down = "(0,1,0), (1,1,0), (1,1,1), (0,1,1)";
        let mesh = Mesh::build(&scene(&text(up)), 0.5).unwrap();
        assert!(
            mesh.warnings.iter().any(|w| w
                .contains("object 'lamp' face 1: emits light but no surface lies in front of it")),
            "{:?}",
            mesh.warnings
        );
        let mesh = Mesh::build(&scene(&text(down)), 0.5).unwrap();
        assert!(mesh.warnings.is_empty(), "{:?}", mesh.warnings);
    }

    #[test]
    fn duplicate_faces_are_dropped_once_with_a_warning() {
        let text = SCENE.replace(
            "(name: \"tri\"",
            "(name: \"again\", shape: Quad([(0,0,0), (2,0,0), (2,1,0), (0,1,0)]), material: \"m\"),\n(name: \"tri\"",
        );
        let mesh = Mesh::build(&scene(&text), 0.5).unwrap();
        assert_eq!(mesh.patches.len(), 2);
        assert_eq!(mesh.skipped_faces, 1);
        assert!(mesh.warnings[0].contains("object 'again' face 1"));
    }
}

/// Small meshes shared by unit tests across the crate.
#[cfg(test)]
pub(crate) mod tests_support {
    use super::*;
    use crate::scene::desc::SceneDesc;
    use std::path::Path;

    /// A scene from RON text (panics on error: for tests only).
    pub fn scene(text: &str) -> Scene {
        let desc: SceneDesc = crate::scene::parse_ron(text, Path::new("t.ron")).unwrap();
        Scene::from_desc(desc, Path::new("t.ron"), Path::new(".")).unwrap()
    }

    /// Patch 0: unit square at z = 0 facing +z; patch 1: unit square at z = 1
    /// facing −z.
    pub fn two_quads() -> Mesh {
        let s = scene(
            r#"(
            materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
            objects: [
                (name: "floor", shape: Quad([(0,0,0), (1,0,0), (1,1,0), (0,1,0)]), material: "m"),
                (name: "ceiling", shape: Quad([(0,0,1), (0,1,1), (1,1,1), (1,0,1)]), material: "m"),
            ],
        )"#,
        );
        Mesh::build(&s, 0.25).unwrap()
    }
}
