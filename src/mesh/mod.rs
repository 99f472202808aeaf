//! Mesh: patches that shoot, elements that receive, vertices that carry values.
//!
//! Each input face becomes one [`Patch`]. A patch is one or more planar
//! [`Piece`]s (a bilinear quad, or a triangle stored as a quad with a collapsed
//! edge). Each piece is cut into a regular `nu × nv` grid of base cells no longer
//! than the starting element size, and each base cell is the root of a quadtree
//! ([`quadtree`]): its leaves are the [`Element`]s. A uniform mesh is all roots;
//! adaptive meshing splits leaves where the light changes.
//!
//! Invariants:
//! - every vertex belongs to exactly one piece (and so one patch); a piece's
//!   vertices are contiguous, its base grid nodes first in row order, and a patch's
//!   pieces are contiguous, so a patch's vertices are one index range;
//! - an element's corner indices are `[v00, v10, v11, v01]`; for the apex row of a
//!   triangle piece `v11 == v01`;
//! - neighbouring leaves of one piece differ by at most one level (2:1 balance), so
//!   an element edge carries at most one T-vertex, at its midpoint; an element
//!   with T-vertices is triangulated as a fan from its centre, so the interpolant
//!   is continuous (no cracks, no T-vertex artefacts);
//! - values are interpolated linearly on each element's triangles
//!   ([`Element::triangles`]) by one reader, [`surface`], for the view, the
//!   probes, the diffusors, the gather, the estimators and the energy sums alike
//!   ([`Vertex::area_weight`] is the exact integral of that interpolant's basis
//!   function).

pub mod enclosure;
pub mod polygon;
pub mod projection;
pub mod quadtree;
pub mod surface;

use crate::error::{Error, Result};
use crate::scene::{LightGroups, MAX_ELEMENTS, PointLight, Scene, Sky};
use glam::{Vec2, Vec3};
use polygon::PieceShape;
use quadtree::{Cell, NO_VERTEX};
use std::collections::HashMap;
pub use surface::{NORMAL_AGREEMENT, OffSurface, SurfacePoint, Weights};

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
    /// Which face of its input face it is.
    pub side: Side,
}

impl Patch {
    /// The radiance it sends under irradiance `e` (W·m⁻²): L = Le + ρ·E/π,
    /// W·sr⁻¹·m⁻² (Lambertian).
    #[inline]
    pub fn radiance(&self, e: Vec3) -> Vec3 {
        self.emission + self.reflectance * e / std::f32::consts::PI
    }
}

/// Which face of an input face a patch is.
///
/// A two-sided face (its material's or its object's `two_sided`) is meshed as
/// two one-sided patches back to back: its [`Side::Front`] with the input
/// winding, and right after it its [`Side::Back`], the same pieces wound the
/// other way (each piece's corners reordered, so the twins' triangles are the
/// same triangles, exactly coincident, with opposite normals). Each twin has
/// its own elements and vertices and receives and shoots on its own side, so
/// the one-sided estimators, solver and exports need nothing else. Occlusion
/// is unchanged (either twin blocks). Closest-hit queries, which meet both
/// twins at one distance, pass a twin seen from behind, so they take the one
/// facing the ray (`RayCaster::closest_hit`, the reference's tracer), and the
/// view draws only the twin facing the camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// A one-sided face: its back neither receives nor shoots, and shows black.
    OneSided,
    /// The front of a two-sided face: the side its vertices run
    /// counter-clockwise from.
    Front,
    /// The back of a two-sided face, the patch after its front.
    Back,
}

impl Side {
    /// How reports name the side: "" for a one-sided face, " (front)" or
    /// " (back)" to follow an object and face.
    pub fn label(self) -> &'static str {
        match self {
            Side::OneSided => "",
            Side::Front => " (front)",
            Side::Back => " (back)",
        }
    }
}

/// The area scale |∂y/∂u × ∂y/∂v| (m² per unit parameter area) of the
/// bilinear map y(u, v) over corners [p00, p10, p11, p01], a piece's or a
/// source cell's. With e_u = p10 − p00, e_v = p01 − p00 and the twist
/// w = p11 − p01 − p10 + p00, ∂y/∂u = e_u + v·w and ∂y/∂v = e_v + u·w, so the
/// cross product is linear in (u, v): e_u×e_v + u·(e_u×w) + v·(w×e_v).
#[derive(Clone, Copy, Debug)]
pub struct BilinearJacobian {
    at_origin: Vec3,
    along_u: Vec3,
    along_v: Vec3,
}

impl BilinearJacobian {
    /// The Jacobian of the bilinear map over `c` = [p00, p10, p11, p01].
    pub fn of(c: &[Vec3; 4]) -> Self {
        let (e_u, e_v) = (c[1] - c[0], c[3] - c[0]);
        let twist = c[2] - c[3] - c[1] + c[0];
        Self {
            at_origin: e_u.cross(e_v),
            along_u: e_u.cross(twist),
            along_v: twist.cross(e_v),
        }
    }

    /// |∂y/∂u × ∂y/∂v| at parameters (u, v), m².
    #[inline]
    pub fn area_scale(&self, u: f32, v: f32) -> f32 {
        (self.at_origin + u * self.along_u + v * self.along_v).length()
    }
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
    /// Base cells along u (p00 → p10).
    pub nu: u32,
    /// Base cells along v (p00 → p01).
    pub nv: u32,
    /// First element index; the piece's elements are contiguous, base cell by
    /// base cell in row order, each cell's leaves in depth-first order.
    pub first_element: u32,
    /// Number of elements (quadtree leaves).
    pub element_count: u32,
    /// First vertex index; the piece's vertices are contiguous.
    pub first_vertex: u32,
    /// Number of vertices (base grid nodes first).
    pub vertex_total: u32,
    /// Index in [`Mesh::cells`] of base cell (0, 0); base cell (i, j) is at
    /// `first_cell + j·nu + i`.
    pub first_cell: u32,
    /// Deepest quadtree level allowed on this piece (node keys must fit in u32).
    pub max_level: u8,
    /// Area, m².
    pub area: f32,
}

impl Piece {
    /// The unit in-plane normal of edge k (corner k to corner k + 1, vector
    /// `d`), pointing into the piece.
    fn inward_normal(&self, k: usize, d: Vec3) -> Vec3 {
        let centre = self.corners.iter().sum::<Vec3>() / 4.0;
        let n = self.normal.cross(d).normalize_or_zero();
        if n.dot(centre - self.corners[k]) >= 0.0 {
            n
        } else {
            -n
        }
    }

    /// The unit in-plane direction into the piece from a point `p` on its
    /// outline: the inward normal of the edge `p` lies on, the normalised sum
    /// of two at a corner; zero for a point on no edge. "On" is within 10⁻⁵
    /// of the edge's length (plus the f32 rounding of `p`'s coordinates); a
    /// triangle's collapsed edge counts for nothing.
    pub fn inward_at_outline(&self, p: Vec3) -> Vec3 {
        // Every receiver, probe point and pixel of a view asks this, and
        // almost none is on an edge: the normals are made only for those.
        let rounding = 8.0 * f32::EPSILON * p.abs().max_element();
        let mut sum = Vec3::ZERO;
        for k in 0..4 {
            let a = self.corners[k];
            let d = self.corners[(k + 1) % 4] - a;
            let len2 = d.length_squared();
            if len2 <= f32::MIN_POSITIVE {
                continue;
            }
            let r = p - a;
            let along = r.dot(d);
            let tol = 1e-5 * len2.sqrt() + rounding;
            // Off the edge's line (the perpendicular as a vector: its length
            // from r² − along²/|d|² would cancel), or beyond an end
            // (along/|d| outside [−tol, |d| + tol]), compared squared.
            let off = (r - d * (along / len2)).length_squared();
            if off > tol * tol || along < 0.0 && along * along > tol * tol * len2 {
                continue;
            }
            if along > len2 && (along - len2) * (along - len2) > tol * tol * len2 {
                continue;
            }
            sum += self.inward_normal(k, d);
        }
        sum.normalize_or_zero()
    }

    /// Whether `q` (on the piece's plane) lies strictly inside every edge.
    fn strictly_inside(&self, q: Vec3) -> bool {
        (0..4).all(|k| {
            let a = self.corners[k];
            let d = self.corners[(k + 1) % 4] - a;
            d.length_squared() <= f32::MIN_POSITIVE || self.inward_normal(k, d).dot(q - a) > 0.0
        })
    }

    /// Point at parameters (u, v) ∈ [0, 1]² (bilinear).
    #[inline]
    pub fn point(&self, u: f32, v: f32) -> Vec3 {
        let [p00, p10, p11, p01] = self.corners;
        (1.0 - v) * ((1.0 - u) * p00 + u * p10) + v * ((1.0 - u) * p01 + u * p11)
    }

    /// Where the line `origin + t·direction` meets the piece as the ray
    /// caster traces it: the plane of its triangle (p00, p10, p11), or for a
    /// quad of (p00, p11, p01) when the point falls on that one's side of
    /// the diagonal (the two differ only for a slightly non-planar quad).
    /// `None` when the line runs parallel to the plane or `t` is not finite.
    /// For a line already known to meet the piece (a sample it was drawn
    /// at), whatever side of `origin`.
    pub fn traced_point(&self, origin: Vec3, direction: Vec3) -> Option<Vec3> {
        let [p00, p10, p11, p01] = self.corners;
        let on_plane = |a: Vec3, b: Vec3, c: Vec3| {
            let n = (b - a).cross(c - a);
            let t = n.dot(a - origin) / n.dot(direction);
            t.is_finite().then(|| origin + t * direction)
        };
        let first = on_plane(p00, p10, p11)?;
        if self.triangle {
            return Some(first);
        }
        // p10's side of the diagonal p00 → p11 is the first triangle's.
        let diagonal = p11 - p00;
        let side = |q: Vec3| diagonal.cross(q - p00).dot(self.normal);
        if side(first) * side(p10) >= 0.0 {
            Some(first)
        } else {
            on_plane(p00, p11, p01).or(Some(first))
        }
    }

    /// Vertex index of base grid node (i, j), 0 ≤ i ≤ nu, 0 ≤ j ≤ nv.
    #[inline]
    pub fn vertex(&self, i: u32, j: u32) -> u32 {
        if self.triangle && j == self.nv {
            self.first_vertex + self.nv * (self.nu + 1)
        } else {
            self.first_vertex + j * (self.nu + 1) + i
        }
    }

    /// Number of base grid nodes (the first vertices of the piece).
    pub fn base_vertex_count(&self) -> u32 {
        if self.triangle {
            self.nv * (self.nu + 1) + 1
        } else {
            (self.nu + 1) * (self.nv + 1)
        }
    }

    /// Number of distinct vertices, base grid and refinement.
    #[inline]
    pub fn vertex_count(&self) -> u32 {
        self.vertex_total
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

/// A receiver: one leaf of a piece's quadtree.
#[derive(Clone, Copy, Debug)]
pub struct Element {
    /// Owning piece.
    pub piece: u32,
    /// Corner vertex indices `[v00, v10, v11, v01]`.
    pub vertices: [u32; 4],
    /// Area, m².
    pub area: f32,
    /// Quadtree level: 0 for a base cell, each level halves both sides.
    pub level: u8,
    /// Cell (i, j) on the piece's level-`level` grid of `nu·2^level × nv·2^level`.
    pub cell: [u32; 2],
    /// Whether the triangles split along v10–v01 instead of v00–v11: children
    /// (1, 0) and (0, 1) of a split cell do, so that all four children's
    /// diagonals meet at the parent's centre and every new triangle lies inside
    /// one of the parent's (refinement keeps the interpolant, and so the energy).
    pub anti_diagonal: bool,
    /// T-vertex on edge k (corner k → corner k + 1), or [`NO_VERTEX`].
    pub midpoints: [u32; 4],
    /// Centre vertex when the element has T-vertices (then it is a fan of
    /// triangles around it), else [`NO_VERTEX`].
    pub centre: u32,
}

/// An element's triangles: up to eight vertex triples, counter-clockwise seen
/// from the front.
#[derive(Clone, Copy, Debug)]
pub struct Triangles {
    triangles: [[u32; 3]; 8],
    len: usize,
}

impl Triangles {
    /// The triangles as a slice.
    pub fn as_slice(&self) -> &[[u32; 3]] {
        &self.triangles[..self.len]
    }
}

impl Element {
    /// Whether the element is two triangles (no T-vertices).
    #[inline]
    pub fn is_plain(&self) -> bool {
        self.centre == NO_VERTEX
    }

    /// The triangles values are interpolated on: two along the diagonal, or a fan
    /// around the centre through every corner and T-vertex. Triangles with a
    /// repeated vertex (the collapsed apex edge of a triangle piece) are left out.
    pub fn triangles(&self) -> Triangles {
        let [a, b, c, d] = self.vertices;
        let mut out = Triangles {
            triangles: [[0; 3]; 8],
            len: 0,
        };
        let mut push = |t: [u32; 3]| {
            if t[0] != t[1] && t[1] != t[2] && t[2] != t[0] {
                out.triangles[out.len] = t;
                out.len += 1;
            }
        };
        if self.is_plain() {
            if self.anti_diagonal {
                push([a, b, d]);
                push([b, c, d]);
            } else {
                push([a, b, c]);
                push([a, c, d]);
            }
            return out;
        }
        let mut ring = [0u32; 8];
        let mut n = 0;
        for k in 0..4 {
            for v in [self.vertices[k], self.midpoints[k]] {
                if v != NO_VERTEX && (n == 0 || ring[n - 1] != v) {
                    ring[n] = v;
                    n += 1;
                }
            }
        }
        if n > 1 && ring[n - 1] == ring[0] {
            n -= 1;
        }
        for k in 0..n {
            push([self.centre, ring[k], ring[(k + 1) % n]]);
        }
        out
    }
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
    /// Its node on the piece's finest grid ([`quadtree::node_key`]): the same
    /// point keeps the same key through refinement.
    pub node: u64,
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
    /// Quadtree cells of every piece (roots first, piece by piece; children
    /// appended as cells are split).
    pub cells: Vec<Cell>,
    /// Repairs and skipped faces, each naming its object and face.
    pub warnings: Vec<String>,
    /// Faces skipped (degenerate or duplicate).
    pub skipped_faces: usize,
    /// Length of the scene's bounding-box diagonal, metres: the scale of every
    /// geometric tolerance.
    pub scene_diagonal: f32,
    /// Target element edge length used, metres.
    pub element_size: f32,
    /// The scene's point and spot lights ([`Scene::point_lights`]): on no
    /// patch, they shoot first ([`crate::form_factor::point_light`]).
    pub point_lights: Vec<PointLight>,
    /// The scene's sky ([`Scene::sky`]): it shoots before everything else
    /// ([`crate::form_factor::sky`]).
    pub sky: Option<Sky>,
    /// The scene's light groups ([`Scene::light_groups`]): a patch's is
    /// [`LightGroups::face`] of its object and material, a point light's
    /// [`LightGroups::point_light`] of its index.
    pub light_groups: LightGroups,
    /// Closed shells no light crosses, and each piece's side of them
    /// ([`enclosure`]): a shot skips the receivers it cannot reach.
    pub enclosures: enclosure::Enclosures,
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
            cells: Vec::new(),
            warnings: Vec::new(),
            skipped_faces: 0,
            scene_diagonal: diagonal,
            element_size,
            point_lights: scene.point_lights.clone(),
            sky: scene.sky,
            light_groups: scene.light_groups.clone(),
            enclosures: enclosure::Enclosures::none(),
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
                seen.insert(key.clone(), (oi, fi));
                let cleaned = polygon::clean(&face.vertices, tolerance);
                for note in &cleaned.notes {
                    mesh.warnings.push(format!("{who}: {note}"));
                }
                if cleaned.skipped {
                    mesh.skipped_faces += 1;
                    continue;
                }
                let two_sided = object.face_is_two_sided(fi, &scene.materials);
                if two_sided {
                    // A separate face wound the other way would duplicate the back.
                    let mut back = key.clone();
                    back.last_mut().expect("pushed above")[2] *= -1;
                    seen.insert(back, (oi, fi));
                }
                let sides: &[Side] = if two_sided {
                    &[Side::Front, Side::Back]
                } else {
                    &[Side::OneSided]
                };
                let material = &scene.materials[face.material];
                for &side in sides {
                    let patch = mesh.patches.len() as u32;
                    let first_piece = mesh.pieces.len() as u32;
                    let mut area = 0.0;
                    for shape in &cleaned.pieces {
                        let shape = if side == Side::Back {
                            shape.reversed()
                        } else {
                            *shape
                        };
                        area += mesh.add_piece(patch, &shape, element_size)?;
                    }
                    mesh.patches.push(Patch {
                        object: oi as u32,
                        face: fi as u32,
                        material: face.material as u32,
                        reflectance: material.reflectance,
                        emission: material.emission,
                        area,
                        pieces: first_piece..mesh.pieces.len() as u32,
                        side,
                    });
                }
            }
        }
        if mesh.patches.is_empty() {
            return Err(Error::invalid(
                scene.source.display().to_string(),
                "no usable faces (all degenerate or duplicate)",
            ));
        }
        mesh.warn_about_emitters_facing_nothing(scene, tolerance);
        mesh.enclosures = enclosure::Enclosures::find(&mesh);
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
                    "{}: emits light but no surface lies in front of it (faces are one-sided unless `two_sided`, their front is the side from which the vertices run counter-clockwise): its power is lost",
                    self.patch_label(scene, pi as u32)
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
        let piece_index = self.pieces.len() as u32;
        self.pieces.push(Piece {
            patch,
            corners: shape.corners,
            triangle: shape.triangle,
            normal,
            nu,
            nv,
            first_element: self.elements.len() as u32,
            element_count: 0,
            first_vertex: self.vertices.len() as u32,
            vertex_total: 0,
            first_cell: self.cells.len() as u32,
            max_level: quadtree::max_level(nu, nv),
            area: 0.0,
        });
        self.cells
            .extend(std::iter::repeat_n(Cell::LEAF, (nu * nv) as usize));
        self.assemble_piece(piece_index);
        Ok(self.pieces[piece_index as usize].area)
    }

    /// Where a receiver at surface point `p` of `piece` is evaluated: lifted off
    /// the surface by [`RECEIVER_LIFT`] of the scene's diagonal and moved
    /// [`RECEIVER_INSET`] of its distance to the piece's centre into the piece,
    /// so that a point on an edge shared with another surface lies inside its
    /// own surface and off the neighbour's plane (a ray from it cannot start
    /// *on* the neighbour).
    ///
    /// A point on the piece's outline moves straight in, along the inward
    /// normal of the edge it lies on (their bisector at a corner), not
    /// towards the centre: where a neighbour's shot ends at that point (a
    /// lamp, a patch or a tile ending at a crease), the irradiance along the
    /// edge steps there, and only a point moved square to the edge reads the
    /// mean of the two sides, the value the interpolant's integral needs. Moved
    /// towards the centre it read one side's share of the step (65 % at a
    /// 4 m wall's foot, 1 m from its corner: a tiled floor's edge tiles gained
    /// and its corner tiles lost power on the walls). Points inside the piece
    /// keep the move towards the centre: they are on no edge; so do points on
    /// the edge of a sliver thinner than the move, which it would cross.
    pub fn evaluation_point(&self, piece: u32, p: Vec3) -> Vec3 {
        let pc = &self.pieces[piece as usize];
        let centre = pc.corners.iter().sum::<Vec3>() / 4.0;
        let towards_centre = centre - p;
        let inward = pc.inward_at_outline(p);
        let square = p + inward * (towards_centre.length() * RECEIVER_INSET);
        // A sliver thinner than the move would be crossed: move towards the
        // centre there, which stays inside any convex piece.
        let moved = if inward != Vec3::ZERO && pc.strictly_inside(square) {
            square
        } else {
            p + towards_centre * RECEIVER_INSET
        };
        moved + pc.normal * (RECEIVER_LIFT * self.scene_diagonal)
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

    /// The piece back to back with `piece` (same triangles, opposite normal)
    /// when it belongs to a two-sided face.
    pub fn twin_piece(&self, piece: u32) -> Option<u32> {
        let patch = self.pieces[piece as usize].patch;
        let own = &self.patches[patch as usize];
        let other = match own.side {
            Side::OneSided => return None,
            Side::Front => patch + 1,
            Side::Back => patch - 1,
        };
        Some(self.patches[other as usize].pieces.start + (piece - own.pieces.start))
    }

    /// "object 'name' face n", with " (front)" or " (back)" for a two-sided
    /// face: how messages name a patch.
    pub fn patch_label(&self, scene: &Scene, patch: u32) -> String {
        let p = &self.patches[patch as usize];
        format!(
            "object '{}' face {}{}",
            scene.objects[p.object as usize].name,
            p.face + 1,
            p.side.label()
        )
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

    use super::tests_support::QUAD_AND_TRIANGLE as SCENE;

    /// A point on a piece's outline moves straight in (the inward normal of
    /// its edge, the bisector at a corner), one inside moves towards the
    /// centre, and every evaluation point lies inside its piece: the 2 × 1
    /// quad and the right triangle of [`SCENE`].
    #[test]
    fn receivers_on_an_outline_move_square_to_it() {
        let mesh = Mesh::build(&scene(SCENE), 0.25).unwrap();
        let quad = 0;
        let pc = &mesh.pieces[quad];
        assert!(pc.normal.z > 0.99);
        let close = |a: Vec3, b: Vec3| (a - b).length() < 1e-6;
        let s = std::f32::consts::FRAC_1_SQRT_2;
        for (p, inward) in [
            (Vec3::new(0.5, 0.0, 0.0), Vec3::Y),
            (Vec3::new(2.0, 0.7, 0.0), -Vec3::X),
            (Vec3::new(1.25, 1.0, 0.0), -Vec3::Y),
            (Vec3::new(0.0, 0.0, 0.0), Vec3::new(s, s, 0.0)),
            (Vec3::new(2.0, 1.0, 0.0), Vec3::new(-s, -s, 0.0)),
            (Vec3::new(0.5, 0.5, 0.0), Vec3::ZERO),
        ] {
            let got = pc.inward_at_outline(p);
            assert!(close(got, inward), "{p}: {got}, expected {inward}");
            let x = mesh.evaluation_point(quad as u32, p);
            let step = x - p;
            assert!(step.z > 0.0, "{p} is lifted off the quad");
            let along = step - step.z * Vec3::Z;
            let expected = if inward == Vec3::ZERO {
                (Vec3::new(1.0, 0.5, 0.0) - p).normalize()
            } else {
                inward
            };
            assert!(
                close(along.normalize(), expected),
                "{p} moves {along}, expected along {expected}"
            );
            let uv = pc.parameters(x);
            assert!(
                uv.min_element() > 0.0 && uv.max_element() < 1.0,
                "{x} inside"
            );
        }
        // The triangle (0,0,1), (1,0,1), (0,1,1): on its hypotenuse the
        // move is along (−1, −1)/√2, and its collapsed edge counts for nothing.
        let tri = mesh
            .pieces
            .iter()
            .position(|p| p.triangle)
            .expect("a triangle piece");
        let got = mesh.pieces[tri].inward_at_outline(Vec3::new(0.5, 0.5, 1.0));
        assert!(close(got, Vec3::new(-s, -s, 0.0)), "hypotenuse: {got}");
        let apex = mesh.pieces[tri].corners[2];
        let got = mesh.pieces[tri].inward_at_outline(apex);
        assert!(got.length() > 0.99 && got.z.abs() < 1e-6, "apex: {got}");
        // A 2 m × 50 μm sliver: 1 mm from its corner, the square move
        // (10⁻⁴ · 1 m) would cross it; the point moves towards the centre.
        let mut sliver = mesh.clone();
        sliver.pieces[quad].corners = [
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 5e-5, 0.0),
            Vec3::new(0.0, 5e-5, 0.0),
        ];
        let p = Vec3::new(1e-3, 0.0, 0.0);
        assert!(close(sliver.pieces[quad].inward_at_outline(p), Vec3::Y));
        let x = sliver.evaluation_point(quad as u32, p);
        let flat = x - x.z * Vec3::Z;
        assert!(
            sliver.pieces[quad].strictly_inside(flat),
            "{x} inside the sliver"
        );
    }

    /// A two-sided quad and triangle each become a front and a back patch
    /// whose pieces are the same triangles in the opposite order (so every
    /// ray caster sees them coincide), with opposite normals, twins of each
    /// other; a one-sided face wound like a back is skipped as its duplicate.
    #[test]
    fn two_sided_faces_are_meshed_as_coincident_twins() {
        let text = SCENE
            .replace(
                r#""m": (reflectance: (0.5, 0.5, 0.5))"#,
                r#""m": (reflectance: (0.5, 0.5, 0.5), two_sided: true)"#,
            )
            .replace(
                "objects: [",
                r#"objects: [ (name: "copy", shape: Quad([(0,1,0), (2,1,0), (2,0,0), (0,0,0)]), material: "m"),"#,
            );
        let mesh = Mesh::build(&scene(&text), 0.25).unwrap();
        let sides: Vec<Side> = mesh.patches.iter().map(|p| p.side).collect();
        // "copy" (two-sided, its front down), then the quad, which coincides
        // with copy's back and is skipped, then the triangle's two sides.
        assert_eq!(sides, [Side::Front, Side::Back, Side::Front, Side::Back]);
        assert_eq!(mesh.skipped_faces, 1);
        assert!(
            mesh.warnings
                .iter()
                .any(|w| w.contains("object 'quad' face 1: coincides with object 'copy' face 1"))
        );
        let mut checked = 0;
        for (front, back) in [(0usize, 1usize), (2, 3)] {
            let (f, b) = (&mesh.patches[front], &mesh.patches[back]);
            assert_eq!(f.pieces.len(), b.pieces.len());
            assert_eq!(f.area, b.area);
            for (pf, pb) in f.pieces.clone().zip(b.pieces.clone()) {
                assert_eq!(mesh.twin_piece(pf), Some(pb));
                assert_eq!(mesh.twin_piece(pb), Some(pf));
                let (a, c) = (&mesh.pieces[pf as usize], &mesh.pieces[pb as usize]);
                assert_eq!(a.triangle, c.triangle);
                assert!(
                    (a.normal + c.normal).length() < 1e-6,
                    "{} {}",
                    a.normal,
                    c.normal
                );
                let tris = |p: &Piece| {
                    let [p00, p10, p11, p01] = p.corners;
                    let mut t = vec![[p00, p10, p11]];
                    if !p.triangle {
                        t.push([p00, p11, p01]);
                    }
                    t
                };
                // Each of the front's triangles, reversed, is one of the back's.
                for [x, y, z] in tris(a) {
                    let reversed = tris(c)
                        .iter()
                        .any(|t| [[z, y, x], [y, x, z], [x, z, y]].contains(t));
                    assert!(reversed, "{:?} vs {:?}", a.corners, c.corners);
                    checked += 1;
                }
            }
        }
        // The quad's 2 triangles and the triangle's 1.
        assert_eq!(checked, 3);
        assert_eq!(
            mesh.patch_label(&scene(&text), 1),
            "object 'copy' face 1 (back)"
        );
    }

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

    /// A mesh refined in a few places, with balance splits and T-vertices, on
    /// the quad and at the triangle's apex.
    fn refined() -> Mesh {
        let mesh = Mesh::build(&scene(SCENE), 0.5).unwrap();
        let apex = |m: &Mesh| {
            m.elements
                .iter()
                .rposition(|e| e.vertices[2] == e.vertices[3])
                .expect("the triangle has an apex row") as u32
        };
        let (mesh, _) = mesh.refined(&[0, apex(&mesh)]);
        let (mesh, _) = mesh.refined(&[0, 1, apex(&mesh)]);
        let (mesh, _) = mesh.refined(&[0]);
        assert!(
            mesh.pieces[1].element_count > 4,
            "the triangle was not refined"
        );
        mesh
    }

    #[test]
    fn refinement_keeps_areas_positions_and_linear_interpolation() {
        let base = Mesh::build(&scene(SCENE), 0.5).unwrap();
        let mesh = refined();
        assert!(mesh.elements.len() > base.elements.len() + 6);
        let weights: f32 = mesh.vertices.iter().map(|v| v.area_weight).sum();
        assert!((weights - 2.5).abs() < 1e-4, "{weights}");
        let areas: f32 = mesh.elements.iter().map(|e| e.area).sum();
        assert!((areas - 2.5).abs() < 1e-4, "{areas}");
        assert!(
            mesh.elements.iter().any(|e| !e.is_plain()),
            "no T-vertices made"
        );
        for v in &mesh.vertices {
            let piece = &mesh.pieces[v.piece as usize];
            let uv = piece.node_parameters(v.node);
            assert!(piece.point(uv.x, uv.y).distance(v.position) < 1e-6);
        }
        let f = |p: Vec3| 2.0 * p.x - p.y + 0.5;
        for (piece_index, piece) in mesh.pieces.iter().enumerate() {
            for k in 0..200 {
                let (u, v) = ((k % 20) as f32 / 19.0, (k / 20) as f32 / 9.0);
                let p = piece.point(u, v);
                let e = mesh.element_containing(piece_index as u32, p);
                let value: f32 = mesh
                    .interpolation(e, p)
                    .iter()
                    .map(|&(k, w)| w * f(mesh.vertices[k as usize].position))
                    .sum();
                assert!(
                    (value - f(p)).abs() < 1e-4,
                    "{value} vs {} at {u},{v}",
                    f(p)
                );
            }
        }
    }

    #[test]
    fn neighbouring_leaves_stay_within_one_level() {
        let mesh = refined();
        for e in &mesh.elements {
            for (di, dj) in [(1i64, 0i64), (0, 1)] {
                let (i, j) = (e.cell[0] as i64 + di, e.cell[1] as i64 + dj);
                // The neighbour's region at this level is either one leaf at this
                // level or one level finer, or covered by a leaf one level up.
                let here = mesh.cell_at(e.piece, e.level, i, j);
                match here {
                    Some(c) => {
                        let children = mesh.cells[c as usize].children;
                        if children != quadtree::NO_CHILDREN {
                            // The two children along the shared edge (the
                            // neighbour's left column or bottom row) are leaves.
                            let along = if di == 1 { [0, 2] } else { [0, 1] };
                            for k in along {
                                let child = mesh.cells[(children + k) as usize];
                                assert_eq!(
                                    child.children,
                                    quadtree::NO_CHILDREN,
                                    "two levels apart at {:?}",
                                    e.cell
                                );
                            }
                        }
                    }
                    None if e.level > 0 => {
                        let up = mesh.cell_at(e.piece, e.level - 1, i / 2, j / 2);
                        let inside = mesh.pieces[e.piece as usize].nu << e.level > i as u32
                            && mesh.pieces[e.piece as usize].nv << e.level > j as u32;
                        assert!(!inside || up.is_some(), "two levels apart at {:?}", e.cell);
                    }
                    None => {}
                }
            }
        }
    }

    #[test]
    fn refining_interpolated_values_keeps_their_integral() {
        // Children triangulate inside their parent's triangles, so values
        // interpolated onto new vertices integrate to what they did.
        let base = Mesh::build(&scene(SCENE), 0.5).unwrap();
        let value = |p: Vec3| (3.0 * p.x).sin() + p.y * p.y + p.z;
        let values: Vec<f32> = base.vertices.iter().map(|v| value(v.position)).collect();
        let integral = |mesh: &Mesh, values: &[f32]| -> f64 {
            mesh.vertices
                .iter()
                .zip(values)
                .map(|(v, x)| (v.area_weight * x) as f64)
                .sum()
        };
        let mut mesh = base.clone();
        let mut current = values.clone();
        for split in [vec![0u32, 3], vec![1, 2, 5], vec![0, 7, 9]] {
            let (next, old_to_new) = mesh.refined(&split);
            let mut moved = vec![f32::NAN; next.vertices.len()];
            for (v, &w) in old_to_new.iter().enumerate() {
                moved[w as usize] = current[v];
            }
            for (k, vertex) in next.vertices.iter().enumerate() {
                if moved[k].is_nan() {
                    let uv = next.pieces[vertex.piece as usize].node_parameters(vertex.node);
                    let (e, _, _) = mesh.leaf_at(vertex.piece, uv);
                    moved[k] = mesh
                        .interpolation(e, vertex.position)
                        .iter()
                        .map(|&(i, w)| w * current[i as usize])
                        .sum();
                }
            }
            let (a, b) = (integral(&mesh, &current), integral(&next, &moved));
            assert!((a - b).abs() < 1e-5 * a.abs(), "{a} vs {b}");
            mesh = next;
            current = moved;
        }
    }

    #[test]
    fn element_triangles_leave_out_the_collapsed_apex() {
        let mesh = Mesh::build(&scene(SCENE), 0.25).unwrap();
        let apex = mesh
            .elements
            .iter()
            .find(|e| e.vertices[2] == e.vertices[3])
            .expect("the triangle has an apex row");
        assert_eq!(apex.triangles().as_slice().len(), 1);
        assert_eq!(mesh.elements[0].triangles().as_slice().len(), 2);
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
    use std::path::Path;

    /// A 2 × 1 quad at z = 0 and a right triangle at z = 1, both facing +z.
    pub const QUAD_AND_TRIANGLE: &str = r#"(
        materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
        objects: [
            (name: "quad", shape: Quad([(0,0,0), (2,0,0), (2,1,0), (0,1,0)]), material: "m"),
            (name: "tri", shape: Polygon([(0,0,1), (1,0,1), (0,1,1)]), material: "m"),
        ],
    )"#;

    /// A scene from RON text (panics on error: for tests only).
    pub fn scene(text: &str) -> Scene {
        let desc = crate::scene::parse_ron(text, Path::new("t.ron")).unwrap();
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
