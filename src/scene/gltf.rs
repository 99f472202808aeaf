//! glTF 2.0 input (`.gltf` with external or embedded buffers, `.glb`), through
//! the `gltf` crate. The exporter is `crate::export::gltf`.
//!
//! The default scene (else the first) is walked from its root nodes; each node
//! with a mesh is one [`SceneObject`], named like the node (else its mesh),
//! whose faces are the triangles of every primitive, moved into world space by
//! the node's transform (a mirroring transform reverses the winding, so fronts
//! stay fronts). Triangle strips and fans are cut into triangles; points and
//! lines are skipped with a warning. A material's reflectance is its
//! `baseColorFactor` (rgb) times, where textured, the texture's mean linear
//! colour; its emitted radiance Le, W·sr⁻¹·m⁻², is `emissiveFactor` ×
//! `KHR_materials_emissive_strength` (times the emissive texture's mean), the
//! value OBJ's `Ke` carries. A primitive without a material gets the default
//! grey (glTF's own default, white, would be clamped to almost 1 and is no
//! model's intent). The first perspective camera met in the walk is the view;
//! `KHR_lights_punctual` lights are kept as [`PunctualLight`]s; the point and
//! spot ones are lit as [`PointLight`]s ([`PunctualLight::as_point_light`]:
//! candela / [`LUMENS_PER_WATT`] per channel), directional ones are not (a
//! warning says so).
//!
//! A model can come from anywhere: every accessor read is checked against its
//! buffer before the crate reads it, and a texture that is missing or cannot
//! be decoded (PNG and JPEG are read) is a warning, not an error. Positions
//! may be float or, as `KHR_mesh_quantization` allows (gltfpack writes it by
//! default), 8- or 16-bit integers, normalised or not, which the node's
//! transform scales back. A file that requires an extension changing what
//! its geometry is (Draco or meshopt compression) is refused, naming it;
//! `KHR_texture_transform` moves only texture coordinates, which a texture's
//! mean does not read, so requiring it is no reason to refuse a file.

use super::desc::{CameraDesc, DEFAULT_IMAGE_SIZE};
use super::import_warnings::{ImportWarning, WarningKind};
use super::lights::{LUMENS_PER_WATT, PointLight, SpotCone};
use super::{Face, Material, Model, SceneObject};
use crate::error::{Error, Result};
use glam::{Mat4, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;
use std::collections::BTreeMap;
use std::path::Path;

/// A `KHR_lights_punctual` light in world space, as the file gave it.
#[derive(Clone, Debug, PartialEq)]
pub struct PunctualLight {
    /// The light's name, else its node's, else `light#<index>`.
    pub name: String,
    /// Point, spot (with its cone) or directional.
    pub kind: PunctualKind,
    /// Position, metres (meaningless for a directional light).
    pub position: Vec3,
    /// Unit direction the light points (the node's −z), for spot and
    /// directional lights.
    pub direction: Vec3,
    /// `color` × `intensity` per channel: photometric, candela (lm·sr⁻¹) for
    /// point and spot lights, lux (lm·m⁻²) for directional ones, not
    /// diffusor's radiometric W·sr⁻¹.
    pub intensity: Vec3,
    /// Distance beyond which the light is cut off, metres; `None`: infinite.
    pub range: Option<f32>,
}

/// The kind of a [`PunctualLight`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PunctualKind {
    /// From a point in all directions.
    Point,
    /// A cone: full intensity inside `inner` radians of the axis, none
    /// outside `outer`.
    Spot {
        /// Inner cone half-angle, radians.
        inner: f32,
        /// Outer cone half-angle, radians.
        outer: f32,
    },
    /// Parallel light from infinitely far.
    Directional,
}

/// A glTF file's objects, materials and lights, and its camera if it has one.
pub(super) struct Imported {
    pub model: Model,
    pub camera: Option<CameraDesc>,
}

/// The GLB header's length must cover at least the 12-byte header itself:
/// the gltf crate subtracts 12 from it unchecked, which panics in a build
/// with overflow checks (found by the `scene_gltf` fuzz target). Text glTF
/// (no `glTF` magic) passes through.
fn check_glb_header(bytes: &[u8]) -> std::result::Result<(), String> {
    const HEADER: usize = 12;
    if bytes.len() < 4 || &bytes[..4] != b"glTF" {
        return Ok(());
    }
    let Some(field) = bytes.get(8..HEADER) else {
        return Err(format!(
            "GLB file of {} bytes is shorter than its 12-byte header",
            bytes.len()
        ));
    };
    let length = u32::from_le_bytes([field[0], field[1], field[2], field[3]]) as usize;
    if length < HEADER {
        return Err(format!(
            "GLB header gives a total length of {length} bytes, less than the 12-byte header"
        ));
    }
    Ok(())
}

/// Required extensions read here rather than by the `gltf` crate:
/// quantized positions ([`positions_of`]), and texture transforms, which move
/// only texture coordinates that a texture's mean does not read.
const READ_REQUIRED_EXTENSIONS: &[&str] = &["KHR_mesh_quantization", "KHR_texture_transform"];

/// Reads a glTF or GLB file.
pub(super) fn load(path: &Path) -> Result<Imported> {
    let fail = |message: String| Error::Obj {
        path: path.to_owned(),
        message,
    };
    if !path.is_file() {
        return Err(fail("no such glTF file".into()));
    }
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })?;
    let invalid = |e: String| fail(format!("not a valid glTF 2.0 file: {e}"));
    check_glb_header(&bytes).map_err(invalid)?;
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice_without_validation(&bytes).map_err(|e| invalid(e.to_string()))?;
    let mut json = document.into_json();
    // Required extensions this importer reads itself, or whose effect it
    // does not need, leave the list before the crate's validation, which
    // would refuse them; any other is refused here, by name.
    let mut unread = Vec::new();
    json.extensions_required.retain(|ext| {
        let handled = READ_REQUIRED_EXTENSIONS.contains(&ext.as_str());
        let crate_reads = gltf::json::extensions::ENABLED_EXTENSIONS.contains(&ext.as_str());
        if !handled && !crate_reads {
            unread.push(ext.clone());
        }
        !handled
    });
    if !unread.is_empty() {
        return Err(fail(format!(
            "it requires the glTF extension{} {}, which diffusor does not read (it reads {}); \
             re-export the model without it (Blender's glTF exporter, or gltf-transform)",
            if unread.len() > 1 { "s" } else { "" },
            unread
                .iter()
                .map(|e| format!("'{e}'"))
                .collect::<Vec<_>>()
                .join(", "),
            READ_REQUIRED_EXTENSIONS
                .iter()
                .chain(gltf::json::extensions::ENABLED_EXTENSIONS)
                .copied()
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    // gltf-json's validation indexes the accessors with a primitive's POSITION
    // without a bounds check (a panic on a bad index): check every attribute
    // first.
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            if let Some(index) = primitive
                .attributes
                .values()
                .find(|i| i.value() >= json.accessors.len())
            {
                return Err(invalid(format!(
                    "mesh {m} primitive {p}: accessor {} does not exist ({} accessors)",
                    index.value(),
                    json.accessors.len()
                )));
            }
        }
    }
    let document = gltf::Document::from_json(json).map_err(|e| invalid(e.to_string()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let buffers = gltf::import_buffers(&document, Some(dir), blob)
        .map_err(|e| fail(format!("its buffers cannot be read: {e}")))?;
    for view in document.views() {
        let fits = view
            .offset()
            .checked_add(view.length())
            .is_some_and(|end| end <= buffers[view.buffer().index()].len());
        if !fits {
            return Err(fail(format!(
                "buffer view {} runs past the end of buffer {}",
                view.index(),
                view.buffer().index()
            )));
        }
    }
    let mut reader = Reader {
        path,
        dir,
        stem: path
            .file_stem()
            .map_or_else(|| "model".into(), |s| s.to_string_lossy().into_owned()),
        buffers: &buffers,
        json: document.as_json(),
        materials: Vec::new(),
        by_gltf_material: BTreeMap::new(),
        default_material: None,
        warnings: Vec::new(),
    };
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or_else(|| fail("the file has no scene".into()))?;

    let mut objects = Vec::new();
    let mut lights = Vec::new();
    let mut camera = None;
    let mut seen = vec![false; document.nodes().len()];
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    stack.reverse();
    while let Some((node, parent)) = stack.pop() {
        if std::mem::replace(&mut seen[node.index()], true) {
            return Err(fail(format!(
                "node {} is reached twice: the node hierarchy is not a tree",
                node.index()
            )));
        }
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        let world = parent * local;
        if !world.is_finite() {
            return Err(fail(format!(
                "node '{}': its transform is not finite",
                node_name(&node)
            )));
        }
        if let Some(mesh) = node.mesh() {
            let name = node.name().or(mesh.name()).map_or_else(
                || format!("{}#{}", reader.stem, node.index()),
                str::to_owned,
            );
            let faces = reader.faces(&mesh, world)?;
            if !faces.is_empty() {
                // Kept so that an export writes the mesh's own name back.
                let mesh_name = mesh.name().filter(|m| *m != name).map(str::to_owned);
                objects.push(SceneObject {
                    name,
                    faces,
                    two_sided: false,
                    mesh_name,
                });
            }
        }
        if let Some(c) = node.camera()
            && camera.is_none()
        {
            camera = reader.camera(&c, world);
        }
        if let Some(light) = node.light() {
            lights.push(punctual_light(&light, &node, world));
        }
        let children: Vec<_> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, world)));
    }
    if objects.is_empty() {
        return Err(fail(
            "the default scene has no triangles (no node with a triangle mesh)".into(),
        ));
    }
    let unlit: Vec<&PunctualLight> = lights
        .iter()
        .filter(|l| l.as_point_light().is_none())
        .collect();
    if !unlit.is_empty() {
        reader.warnings.push(ImportWarning {
            kind: WarningKind::PunctualLightsUnused,
            file: path.to_owned(),
            line: None,
            detail: format!(
                "{} KHR_lights_punctual lights ({})",
                unlit.len(),
                unlit
                    .iter()
                    .map(|l| l.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }
    Ok(Imported {
        model: Model {
            materials: reader.materials,
            objects,
            warnings: reader.warnings,
            punctual_lights: lights,
            luminaires: Vec::new(),
        },
        camera,
    })
}

fn node_name(node: &gltf::Node) -> String {
    node.name()
        .map_or_else(|| format!("#{}", node.index()), str::to_owned)
}

/// The state of one file's import: its buffers and the scene materials made
/// so far.
struct Reader<'a> {
    path: &'a Path,
    dir: &'a Path,
    stem: String,
    buffers: &'a [gltf::buffer::Data],
    json: &'a gltf::json::Root,
    materials: Vec<Material>,
    by_gltf_material: BTreeMap<usize, usize>,
    default_material: Option<usize>,
    warnings: Vec<ImportWarning>,
}

impl Reader<'_> {
    fn warn(&mut self, kind: WarningKind, detail: String) {
        self.warnings.push(ImportWarning {
            kind,
            file: self.path.to_owned(),
            line: None,
            detail,
        });
    }

    fn fail(&self, message: String) -> Error {
        Error::Obj {
            path: self.path.to_owned(),
            message,
        }
    }

    /// The world-space triangles of every primitive of `mesh`.
    fn faces(&mut self, mesh: &gltf::Mesh, world: Mat4) -> Result<Vec<Face>> {
        let mesh_name = mesh
            .name()
            .map_or_else(|| format!("#{}", mesh.index()), str::to_owned);
        let mirrored = world.determinant() < 0.0;
        let mut faces = Vec::new();
        for primitive in mesh.primitives() {
            let what = format!("mesh '{mesh_name}' primitive {}", primitive.index());
            let mode = primitive.mode();
            if !matches!(
                mode,
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
            ) {
                self.warn(WarningKind::NotSurfaces, format!("{what}: {mode:?}"));
                continue;
            }
            let Some(positions) = primitive.get(&gltf::Semantic::Positions) else {
                return Err(self.fail(format!("{what} has no POSITION attribute")));
            };
            self.check_accessor(&positions, &what, "POSITION")?;
            let quantized = matches!(
                positions.data_type(),
                DataType::I8 | DataType::U8 | DataType::I16 | DataType::U16
            );
            if positions.dimensions() != Dimensions::Vec3
                || !(positions.data_type() == DataType::F32 || quantized)
            {
                return Err(self.fail(format!(
                    "{what}: POSITION must be VEC3 float, or 8- or 16-bit integers \
                     (KHR_mesh_quantization), not {:?} {:?}",
                    positions.dimensions(),
                    positions.data_type()
                )));
            }
            if let Some(indices) = primitive.indices() {
                self.check_accessor(&indices, &what, "indices")?;
                let integer = matches!(
                    indices.data_type(),
                    DataType::U8 | DataType::U16 | DataType::U32
                );
                if indices.dimensions() != Dimensions::Scalar || !integer {
                    return Err(self.fail(format!(
                        "{what}: indices must be unsigned integer scalars, not {:?} {:?}",
                        indices.dimensions(),
                        indices.data_type()
                    )));
                }
            }
            let buffers = self.buffers;
            let read = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let points: Vec<Vec3> = positions_of(&positions, buffers)
                .ok_or_else(|| self.fail(format!("{what}: POSITION cannot be read")))?
                .into_iter()
                .map(|p| world.transform_point3(p))
                .collect();
            if let Some(i) = points.iter().position(|p| !p.is_finite()) {
                return Err(self.fail(format!("{what}: vertex {i} is not finite in world space")));
            }
            let indices: Vec<u32> = match read.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..points.len() as u32).collect(),
            };
            if let Some(&bad) = indices.iter().find(|&&i| i as usize >= points.len()) {
                return Err(self.fail(format!(
                    "{what}: index {bad} is out of range ({} vertices)",
                    points.len()
                )));
            }
            let material = self.material(primitive.material(), &what)?;
            for [a, b, c] in triangles(mode, &indices) {
                let (b, c) = if mirrored { (c, b) } else { (b, c) };
                faces.push(Face {
                    vertices: vec![points[a as usize], points[b as usize], points[c as usize]],
                    material,
                });
            }
        }
        Ok(faces)
    }

    /// Refuses an accessor the crate's reader could not read safely: without
    /// a view (and not sparse), running past a view, or sparse with indices
    /// that are not strictly increasing below its count (the reader would
    /// skip the substitutions after the first out of order, silently).
    fn check_accessor(&self, a: &gltf::Accessor, what: &str, role: &str) -> Result<()> {
        let size = a.size();
        let problem = match (a.view(), a.sparse()) {
            (None, None) => Some("has no buffer view".to_owned()),
            (view, sparse) => view
                .and_then(|v| view_problem(&v, a.offset(), a.count(), size))
                .or_else(|| sparse.and_then(|sp| self.sparse_problem(a, &sp))),
        };
        match problem {
            Some(p) => Err(self.fail(format!("{what}: {role} accessor {}: {p}", a.index()))),
            None => Ok(()),
        }
    }

    /// What is wrong with the sparse substitutions of accessor `a`, if anything.
    fn sparse_problem(
        &self,
        a: &gltf::Accessor,
        sparse: &gltf::accessor::sparse::Sparse,
    ) -> Option<String> {
        let n = sparse.count();
        if n == 0 || n > a.count() {
            return Some(format!(
                "sparse count {n} is not in 1..={} (the accessor's count)",
                a.count()
            ));
        }
        let indices = sparse.indices();
        let index_size = indices.index_type().size();
        let view = indices.view();
        if let Some(p) = view_problem(&view, indices.offset(), n, index_size) {
            return Some(format!("sparse indices: {p}"));
        }
        let values = sparse.values();
        if let Some(p) = view_problem(&values.view(), values.offset(), n, a.size()) {
            return Some(format!("sparse values: {p}"));
        }
        // In range by the check above and the load's check of every view.
        let data = &self.buffers[view.buffer().index()].0;
        let stride = view.stride().unwrap_or(index_size);
        let mut previous: Option<usize> = None;
        for k in 0..n {
            let at = view.offset() + indices.offset() + k * stride;
            let bytes = &data[at..at + index_size];
            let index = match index_size {
                1 => usize::from(bytes[0]),
                2 => usize::from(u16::from_le_bytes([bytes[0], bytes[1]])),
                _ => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as usize,
            };
            if index >= a.count() || previous.is_some_and(|p| index <= p) {
                return Some(format!(
                    "sparse index {k} is {index}: indices must increase strictly and stay below {}",
                    a.count()
                ));
            }
            previous = Some(index);
        }
        None
    }

    /// The scene material of a glTF material, made the first time it is met.
    fn material(&mut self, m: gltf::Material, what: &str) -> Result<usize> {
        let Some(index) = m.index() else {
            if self.default_material.is_none() {
                self.warn(
                    WarningKind::NoMaterial,
                    format!("{what} has no material (and any others)"),
                );
                self.materials.push(Material::default_grey(&self.stem));
                self.default_material = Some(self.materials.len() - 1);
            }
            return Ok(self.default_material.expect("just made"));
        };
        if let Some(&scene_index) = self.by_gltf_material.get(&index) {
            return Ok(scene_index);
        }
        let name = m
            .name()
            .map_or_else(|| format!("material#{index}"), str::to_owned);
        let pbr = m.pbr_metallic_roughness();
        let [r, g, b, _] = pbr.base_color_factor();
        let mut base = Vec3::new(r, g, b);
        if let Some(t) = pbr.base_color_texture() {
            base *= self.texture_mean(&t.texture(), &name, "baseColorTexture");
        }
        let mut emission = Vec3::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
        if emission.max_element() > 0.0
            && let Some(t) = m.emissive_texture()
        {
            emission *= self.texture_mean(&t.texture(), &name, "emissiveTexture");
        }
        let (reflectance, clamped) = super::clamp_reflectance(base.to_array());
        if !clamped.is_empty() {
            self.warn(
                WarningKind::ReflectanceClamped,
                format!("material '{name}': base colour {clamped}"),
            );
        }
        let scene_name = format!("{}/{name}", self.stem);
        // Out-of-range factors (negative, NaN) are refused by the material
        // check, which names the material.
        let mut material = Material::checked(&scene_name, reflectance, emission.to_array())
            .map_err(|e| self.fail(e.to_string()))?;
        // glTF §3.9.5: a doubleSided material's back face is lit with the
        // reversed normal, which is what a back-to-back twin is.
        material.two_sided = m.double_sided();
        self.materials.push(material);
        let scene_index = self.materials.len() - 1;
        self.by_gltf_material.insert(index, scene_index);
        Ok(scene_index)
    }

    /// The mean linear colour of a texture; white (the factor alone) with a
    /// warning when it cannot be read.
    fn texture_mean(&mut self, texture: &gltf::Texture, material: &str, slot: &str) -> Vec3 {
        let image = texture.source();
        // `Image::source` panics on an image with a view but no mimeType, or
        // with neither a view nor a URI: those are unreadable textures too.
        let json = &self.json.images[image.index()];
        let readable = match (&json.buffer_view, &json.uri) {
            (Some(_), _) => json.mime_type.is_some(),
            (None, uri) => uri.is_some(),
        };
        let decoded = readable
            .then(|| gltf::image::Data::from_source(image.source(), Some(self.dir), self.buffers))
            .and_then(|d| d.ok());
        match decoded.and_then(|d| mean_linear_colour(&d)) {
            Some(mean) => mean,
            None => {
                let which = image
                    .name()
                    .map(str::to_owned)
                    .or_else(|| json.uri.clone())
                    .unwrap_or_else(|| format!("#{}", image.index()));
                self.warn(
                    WarningKind::TextureUnread,
                    format!("material '{material}': {slot} image '{which}' is missing or cannot be decoded"),
                );
                Vec3::ONE
            }
        }
    }

    /// The first perspective camera as a camera description; an orthographic
    /// one is a warning.
    fn camera(&mut self, c: &gltf::Camera, world: Mat4) -> Option<CameraDesc> {
        let gltf::camera::Projection::Perspective(p) = c.projection() else {
            self.warn(
                WarningKind::CameraUnused,
                format!(
                    "camera '{}' is orthographic",
                    c.name().unwrap_or("(unnamed)")
                ),
            );
            return None;
        };
        let eye = world.transform_point3(Vec3::ZERO);
        let forward = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
        let up = world.transform_vector3(Vec3::Y).normalize_or_zero();
        let height = DEFAULT_IMAGE_SIZE;
        // An absent or absurd aspect ratio keeps the square default; the
        // camera check refuses what is left over.
        let aspect = p
            .aspect_ratio()
            .filter(|a| a.is_finite() && (0.1..10.0).contains(a));
        let width = aspect.map_or(height, |a| (a * height as f32).round() as u32);
        Some(CameraDesc {
            eye: eye.to_array(),
            target: (eye + forward).to_array(),
            up: up.to_array(),
            fov_y_degrees: p.yfov().to_degrees(),
            width,
            height,
        })
    }
}

impl PunctualLight {
    /// The point or spot light this is, in W·sr⁻¹: `color` × `intensity` (cd)
    /// / [`LUMENS_PER_WATT`] per channel; a spot's cone angles are clamped to
    /// 0 ≤ inner ≤ outer ≤ π/2 as glTF requires. `range` is not used: the
    /// light falls off as 1/r² everywhere. `None` for a directional light and
    /// for a light whose numbers are not finite and ≥ 0 (or whose spot axis
    /// is zero).
    pub fn as_point_light(&self) -> Option<PointLight> {
        let intensity = self.intensity / LUMENS_PER_WATT;
        if !(self.position.is_finite() && intensity.is_finite() && intensity.min_element() >= 0.0) {
            return None;
        }
        let spot = match self.kind {
            PunctualKind::Directional => return None,
            PunctualKind::Point => None,
            PunctualKind::Spot { inner, outer } => {
                if !(inner.is_finite() && outer.is_finite() && self.direction.length() > 0.5) {
                    return None;
                }
                let outer = outer.clamp(0.0, std::f32::consts::FRAC_PI_2);
                let inner = inner.clamp(0.0, outer);
                Some(SpotCone {
                    direction: self.direction.normalize(),
                    cos_inner: inner.cos(),
                    cos_outer: outer.cos(),
                })
            }
        };
        Some(PointLight {
            name: self.name.clone(),
            position: self.position,
            intensity,
            spot,
            luminaire: None,
        })
    }
}

/// A light's world placement and photometric intensity.
fn punctual_light(
    light: &gltf::khr_lights_punctual::Light,
    node: &gltf::Node,
    world: Mat4,
) -> PunctualLight {
    use gltf::khr_lights_punctual::Kind;
    let kind = match light.kind() {
        Kind::Point => PunctualKind::Point,
        Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } => PunctualKind::Spot {
            inner: inner_cone_angle,
            outer: outer_cone_angle,
        },
        Kind::Directional => PunctualKind::Directional,
    };
    PunctualLight {
        name: light
            .name()
            .or(node.name())
            .map_or_else(|| format!("light#{}", light.index()), str::to_owned),
        kind,
        position: world.transform_point3(Vec3::ZERO),
        direction: world.transform_vector3(Vec3::NEG_Z).normalize_or_zero(),
        intensity: Vec3::from(light.color()) * light.intensity(),
        range: light.range(),
    }
}

/// What keeps `count` elements of `size` bytes at `offset` of `view` (its
/// stride, else `size`, apart) from being read, if anything.
fn view_problem(
    view: &gltf::buffer::View,
    offset: usize,
    count: usize,
    size: usize,
) -> Option<String> {
    let stride = view.stride().unwrap_or(size);
    let end = count.checked_sub(1).and_then(|last| {
        stride
            .checked_mul(last)?
            .checked_add(size)?
            .checked_add(offset)
    });
    match end {
        _ if stride < size => Some(format!("byteStride {stride} < element size {size}")),
        Some(end) if end <= view.length() => None,
        Some(_) => Some("runs past the end of its buffer view".to_owned()),
        None => Some("has no elements".to_owned()),
    }
}

/// The positions of a POSITION accessor, in its node's space: float, or 8-
/// or 16-bit integers (`KHR_mesh_quantization`), as integers or, normalised,
/// as the glTF specification maps them (c / 255 and c / 65535 unsigned,
/// max(c / 127, −1) and max(c / 32767, −1) signed). `None` for any other
/// component type or an accessor the crate's reader refuses.
fn positions_of(a: &gltf::Accessor, buffers: &[gltf::buffer::Data]) -> Option<Vec<Vec3>> {
    use gltf::accessor::{Item, Iter};
    fn read<T: Item + Copy>(
        a: &gltf::Accessor,
        buffers: &[gltf::buffer::Data],
        to_f32: impl Fn(T) -> f32,
    ) -> Option<Vec<Vec3>> {
        let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| &d.0[..]);
        Some(
            Iter::<[T; 3]>::new(a.clone(), get)?
                .map(|p| Vec3::from(p.map(&to_f32)))
                .collect(),
        )
    }
    let normalized = a.normalized();
    let scale = |c: f32, max: f32| if normalized { (c / max).max(-1.0) } else { c };
    match a.data_type() {
        DataType::F32 => read::<f32>(a, buffers, |c| c),
        DataType::I8 => read::<i8>(a, buffers, |c| scale(f32::from(c), 127.0)),
        DataType::U8 => read::<u8>(a, buffers, |c| scale(f32::from(c), 255.0)),
        DataType::I16 => read::<i16>(a, buffers, |c| scale(f32::from(c), 32767.0)),
        DataType::U16 => read::<u16>(a, buffers, |c| scale(f32::from(c), 65535.0)),
        _ => None,
    }
}

/// The triangles of a primitive's index list: as they are, or cut from a strip
/// or fan as glTF 2.0 §3.7.2.1 orders them (each counter-clockwise).
fn triangles(mode: Mode, indices: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::TriangleStrip => (0..indices.len().saturating_sub(2))
            .map(|i| {
                let odd = i % 2;
                [indices[i], indices[i + 1 + odd], indices[i + 2 - odd]]
            })
            .collect(),
        Mode::TriangleFan => (1..indices.len().saturating_sub(1))
            .map(|i| [indices[i], indices[i + 1], indices[0]])
            .collect(),
        _ => indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect(),
    }
}

/// sRGB-encoded [0, 1] → linear (IEC 61966-2-1): base colour and emissive
/// textures are sRGB, factors linear.
fn srgb_decode(encoded: f32) -> f32 {
    if encoded <= 0.04045 {
        encoded / 12.92
    } else {
        ((encoded + 0.055) / 1.055).powf(2.4)
    }
}

/// The mean linear rgb of a decoded image (alpha ignored; grey for one- and
/// two-channel images); `None` for an empty one.
fn mean_linear_colour(data: &gltf::image::Data) -> Option<Vec3> {
    use gltf::image::Format as F;
    let (channels, bytes_per): (usize, usize) = match data.format {
        F::R8 => (1, 1),
        F::R8G8 => (2, 1),
        F::R8G8B8 => (3, 1),
        F::R8G8B8A8 => (4, 1),
        F::R16 => (1, 2),
        F::R16G16 => (2, 2),
        F::R16G16B16 => (3, 2),
        F::R16G16B16A16 => (4, 2),
        // Float images are linear already: no decode.
        F::R32G32B32FLOAT => (3, 4),
        F::R32G32B32A32FLOAT => (4, 4),
    };
    let value = |b: &[u8]| -> f64 {
        match bytes_per {
            1 => f64::from(srgb_decode(f32::from(b[0]) / 255.0)),
            2 => f64::from(srgb_decode(
                f32::from(u16::from_le_bytes([b[0], b[1]])) / 65535.0,
            )),
            _ => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        }
    };
    let pixel = channels * bytes_per;
    let mut sum = [0f64; 3];
    let mut n = 0usize;
    for p in data.pixels.chunks_exact(pixel) {
        let c: Vec<f64> = (0..channels.min(3))
            .map(|k| value(&p[k * bytes_per..]))
            .collect();
        let rgb = match c.as_slice() {
            [r, g, b] => [*r, *g, *b],
            [grey, ..] => [*grey; 3],
            [] => unreachable!("at least one channel"),
        };
        for (s, v) in sum.iter_mut().zip(rgb) {
            *s += v;
        }
        n += 1;
    }
    let mean = Vec3::from(sum.map(|s| (s / n as f64) as f32));
    (n > 0 && mean.is_finite()).then_some(mean)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A GLB header whose total length is below its own 12 bytes (the
    /// `scene_gltf` fuzz target's first crash, also in tests/corpus/broken/)
    /// is refused before the gltf crate's unchecked subtraction; text glTF
    /// and a sane header pass.
    #[test]
    fn a_glb_header_shorter_than_itself_is_refused() {
        let glb = |length: u32| {
            let mut b = b"glTF".to_vec();
            b.extend_from_slice(&2u32.to_le_bytes());
            b.extend_from_slice(&length.to_le_bytes());
            b
        };
        for length in [0, 2, 11] {
            let e = check_glb_header(&glb(length)).unwrap_err();
            assert!(e.contains(&format!("{length} bytes")), "{e}");
        }
        assert!(check_glb_header(&glb(12)).is_ok());
        assert!(check_glb_header(b"glTF\x02\0").is_err());
        assert!(check_glb_header(br#"{"asset": {"version": "2.0"}}"#).is_ok());
    }

    #[test]
    fn strips_and_fans_become_counter_clockwise_triangles() {
        // A strip 0 1 2 3 is the quad 0-1-3-2: triangles 012 and 132, both
        // turning the same way.
        assert_eq!(
            triangles(Mode::TriangleStrip, &[0, 1, 2, 3]),
            [[0, 1, 2], [1, 3, 2]]
        );
        assert_eq!(
            triangles(Mode::TriangleFan, &[0, 1, 2, 3]),
            [[1, 2, 0], [2, 3, 0]]
        );
        assert_eq!(triangles(Mode::Triangles, &[0, 1, 2, 3]), [[0, 1, 2]]);
        assert!(triangles(Mode::TriangleStrip, &[0, 1]).is_empty());
    }

    #[test]
    fn srgb_decode_inverts_the_encoding() {
        for x in [0.0, 0.002, 0.18, 0.5, 1.0] {
            let back = srgb_decode(crate::color::srgb_encode(x));
            // Both branches are closed forms; f32 powf keeps ~1e-6 relative.
            assert!((back - x).abs() <= 1e-5 * x.max(1e-3), "{x} → {back}");
        }
    }
}
