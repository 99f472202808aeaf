//! Export: the lit element mesh, for other tools (glTF 2.0, PLY, OBJ).
//!
//! Radiosity is view-independent, so the solution itself is the product: every
//! mesh vertex is written once (vertices are shared within a piece, exactly as the
//! solver and the view share them) with its position, the piece's normal and a
//! colour, and every element becomes the triangles the view and every reader
//! of values interpolate on ([`crate::mesh::Element::triangles`]): two along a
//! diagonal, a fan around the centre where a finer neighbour puts a T-vertex on
//! an edge, none that collapse (the apex row of a triangle piece). A viewer that
//! interpolates colours linearly across triangles, as all do, shows what
//! `diffusor render` shows.
//!
//! The colour is chosen by [`ColorMode`]: the metered display value, or the raw
//! radiance or irradiance. Each writer states the mode and unit in its file's
//! metadata where the format has a place for it.

pub mod gltf;
pub mod obj;
pub mod ply;

use crate::display_mapping::Mapping;
use crate::error::{Error, Result};
use crate::false_color::FalseColor;
use crate::mesh::Mesh;
use crate::meter::Metering;
use crate::scene::Scene;
use crate::solve::Solution;
use glam::Vec3;
use serde::Serialize;
use std::ops::Range;
use std::path::Path;

/// Which quantity the exported vertex colours carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum ColorMode {
    /// Metered display value clip(c·m·L, 0, 1), linear (not sRGB-encoded unless
    /// the format says so), dimensionless.
    Display,
    /// Outgoing radiance L = Le + ρE/π with ambient, W·sr⁻¹·m⁻², unclipped.
    Radiance,
    /// Irradiance E with ambient, W·m⁻², unclipped.
    Irradiance,
    /// The false colour of a quantity ([`crate::false_color`]), linear, in
    /// [0, 1]; the metadata's `false_color` gives the quantity, unit and range.
    FalseColor,
}

impl ColorMode {
    /// The unit of the values, as written into file metadata.
    pub fn unit(self) -> &'static str {
        match self {
            ColorMode::Display => "1 (display value in [0, 1])",
            ColorMode::Radiance => "W·sr⁻¹·m⁻²",
            ColorMode::Irradiance => "W·m⁻²",
            ColorMode::FalseColor => "1 (false colour in [0, 1], see false_color)",
        }
    }

    /// The unit in plain ASCII, for formats whose headers should stay ASCII (PLY).
    pub fn ascii_unit(self) -> &'static str {
        match self {
            ColorMode::Display => "1 (display value in [0, 1])",
            ColorMode::Radiance => "W/(sr m^2)",
            ColorMode::Irradiance => "W/m^2",
            ColorMode::FalseColor => "1 (false colour in [0, 1])",
        }
    }

    /// The mode's name as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ColorMode::Display => "display",
            ColorMode::Radiance => "radiance",
            ColorMode::Irradiance => "irradiance",
            ColorMode::FalseColor => "false-color",
        }
    }
}

/// The file formats, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Binary glTF 2.0 (`.glb`): one self-contained file.
    Glb,
    /// glTF 2.0 JSON (`.gltf`) with its buffer in a `.bin` beside it.
    Gltf,
    /// Binary little-endian PLY (`.ply`).
    Ply,
    /// Wavefront OBJ with `v x y z r g b` vertex colours (`.obj`) and an `.mtl`.
    Obj,
}

impl Format {
    /// The format of an output path, from its extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Self> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "glb" => Ok(Format::Glb),
            "gltf" => Ok(Format::Gltf),
            "ply" => Ok(Format::Ply),
            "obj" => Ok(Format::Obj),
            _ => Err(Error::Encode {
                path: path.to_owned(),
                message: "an export must end in .glb, .gltf, .ply or .obj".into(),
            }),
        }
    }

    /// Whether the format needs the metered display colour whatever the mode:
    /// glTF's COLOR_0 must lie in [0, 1], and PLY always carries it as
    /// `uchar red green blue`; only OBJ can hold raw values alone.
    pub fn needs_display(self) -> bool {
        self != Format::Obj
    }
}

/// One scene object's share of the export: a contiguous range of vertices and
/// triangles whose indices are relative to the range's start.
#[derive(Clone, Debug)]
pub struct ObjectPart {
    /// The scene object's name.
    pub name: String,
    /// The name of its mesh: the object's, or the model mesh's it was read
    /// from ([`crate::scene::SceneObject::mesh_name`]).
    pub mesh_name: String,
    /// Its vertices in [`ExportMesh::positions`] (and the other per-vertex lists).
    pub vertices: Range<usize>,
    /// Triangles, counter-clockwise seen from the front, indices relative to
    /// `vertices.start`.
    pub triangles: Vec<[u32; 3]>,
    /// Material index (into [`ExportMesh::materials`]) of each triangle.
    pub triangle_materials: Vec<u32>,
}

/// A material as the scene gave it, for formats that carry materials (OBJ's MTL).
#[derive(Clone, Debug)]
pub struct ExportMaterial {
    /// Its name.
    pub name: String,
    /// Diffuse reflectance ρ.
    pub reflectance: Vec3,
    /// Emitted radiance Le, W·sr⁻¹·m⁻².
    pub emission: Vec3,
}

/// What the files say about themselves.
#[derive(Clone, Debug, Serialize)]
pub struct ExportMetadata {
    /// The program and version that wrote it.
    pub generator: String,
    /// The scene file.
    pub scene: String,
    /// What the vertex colours carry.
    pub colors: ColorMode,
    /// Their unit.
    pub color_unit: &'static str,
    /// The metering scale m (sr·W⁻¹·m²), when display colours were computed.
    pub m: Option<f32>,
    /// The exposure bias c, when display colours were computed.
    pub exposure_bias: Option<f32>,
    /// Length unit of positions.
    pub length_unit: &'static str,
    /// With [`ColorMode::FalseColor`]: the quantity, its unit, the scale and
    /// the range A..B the colours span (clamped outside).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub false_color: Option<FalseColor>,
}

/// The lit mesh, ready for any writer.
#[derive(Clone, Debug)]
pub struct ExportMesh {
    /// Vertex positions, metres, world space (scene transforms are applied).
    pub positions: Vec<Vec3>,
    /// Unit front normals (the owning piece's normal).
    pub normals: Vec<Vec3>,
    /// Colours in the chosen [`ColorMode`].
    pub colors: Vec<Vec3>,
    /// Metered linear display colours in [0, 1], when they were computed (always
    /// for [`ColorMode::Display`]).
    pub display: Option<Vec<Vec3>>,
    /// Objects in scene order; objects all of whose faces were skipped are absent.
    pub objects: Vec<ObjectPart>,
    /// The scene's materials.
    pub materials: Vec<ExportMaterial>,
    /// What the files say about themselves.
    pub metadata: ExportMetadata,
}

impl ExportMesh {
    /// Collects the lit mesh. `metering` is needed for [`ColorMode::Display`] and
    /// gives [`ExportMesh::display`] whenever it is present.
    pub fn new(
        scene: &Scene,
        mesh: &Mesh,
        solution: &Solution,
        mode: ColorMode,
        metering: Option<&Metering>,
    ) -> Result<Self> {
        let n = mesh.vertices.len();
        let radiance: Vec<Vec3> = (0..n).map(|v| solution.radiance(mesh, v)).collect();
        let display: Option<Vec<Vec3>> = metering.map(|m| {
            let mapping = Mapping::incident(m);
            radiance.iter().map(|&l| mapping.display(l)).collect()
        });
        let colors = match mode {
            ColorMode::Display => display.clone().ok_or_else(|| {
                Error::Metering("display colours need the metering scale m".into())
            })?,
            ColorMode::Radiance => radiance,
            ColorMode::Irradiance => (0..n).map(|v| solution.shown_irradiance(v)).collect(),
            ColorMode::FalseColor => {
                return Err(Error::Metering(
                    "false colours need their mapping: use ExportMesh::false_color".into(),
                ));
            }
        };
        let positions = mesh.vertices.iter().map(|v| v.position).collect();
        let normals = mesh
            .vertices
            .iter()
            .map(|v| mesh.pieces[v.piece as usize].normal)
            .collect();

        // Patches are made object by object, pieces patch by patch and vertices
        // piece by piece, so each object's vertices form one contiguous range.
        let mut objects: Vec<(usize, ObjectPart)> = Vec::new();
        for element in &mesh.elements {
            let piece = &mesh.pieces[element.piece as usize];
            let patch = &mesh.patches[piece.patch as usize];
            let object = patch.object as usize;
            if objects.last().is_none_or(|(o, _)| *o != object) {
                let first = piece.first_vertex as usize;
                objects.push((
                    object,
                    ObjectPart {
                        name: scene.objects[object].name.clone(),
                        mesh_name: scene.objects[object]
                            .mesh_name
                            .clone()
                            .unwrap_or_else(|| scene.objects[object].name.clone()),
                        vertices: first..first,
                        triangles: Vec::new(),
                        triangle_materials: Vec::new(),
                    },
                ));
            }
            let part = &mut objects.last_mut().expect("pushed above").1;
            let end = (piece.first_vertex + piece.vertex_count()) as usize;
            part.vertices.end = part.vertices.end.max(end);
            let base = part.vertices.start as u32;
            // The triangles the view draws and values are interpolated on.
            for t in element.triangles().as_slice() {
                part.triangles.push(t.map(|k| k - base));
                part.triangle_materials.push(patch.material);
            }
        }
        let objects = objects.into_iter().map(|(_, part)| part).collect();
        let materials = scene
            .materials
            .iter()
            .map(|m| ExportMaterial {
                name: m.name.clone(),
                reflectance: m.reflectance,
                emission: m.emission,
            })
            .collect();
        Ok(Self {
            positions,
            normals,
            colors,
            display,
            objects,
            materials,
            metadata: ExportMetadata {
                generator: format!("diffusor {}", env!("CARGO_PKG_VERSION")),
                scene: scene.source.display().to_string(),
                colors: mode,
                color_unit: mode.unit(),
                m: metering.map(|m| m.scale),
                exposure_bias: metering.map(|m| m.exposure_bias),
                length_unit: "metre",
                false_color: None,
            },
        })
    }

    /// Collects the mesh coloured by `mapping` of `values` (one per vertex,
    /// in the mapping's unit, as from [`crate::false_color::Quantity::per_vertex`]):
    /// the colours, and the display colour every format shows, are the map's
    /// linear colours.
    pub fn false_color(
        scene: &Scene,
        mesh: &Mesh,
        solution: &Solution,
        mapping: &FalseColor,
        values: &[f32],
    ) -> Result<Self> {
        let mut lit = Self::new(scene, mesh, solution, ColorMode::Irradiance, None)?;
        let colors: Vec<Vec3> = values.iter().map(|&q| mapping.linear(q)).collect();
        lit.display = Some(colors.clone());
        lit.colors = colors;
        lit.metadata.colors = ColorMode::FalseColor;
        lit.metadata.color_unit = ColorMode::FalseColor.unit();
        lit.metadata.false_color = Some(mapping.clone());
        Ok(lit)
    }

    /// Writes the mesh in the format its extension names (atomically; a `.gltf`
    /// gets its `.bin` and an `.obj` its `.mtl` beside it, same stem). Returns
    /// every file written.
    pub fn write(&self, path: &Path) -> Result<Vec<std::path::PathBuf>> {
        let format = Format::from_path(path)?;
        if format.needs_display() && self.display.is_none() {
            return Err(Error::Encode {
                path: path.to_owned(),
                message: "PLY carries the metered display colour: meter before exporting".into(),
            });
        }
        match format {
            Format::Glb => gltf::write_glb(self, path),
            Format::Gltf => gltf::write_gltf(self, path),
            Format::Ply => ply::write(self, path),
            Format::Obj => obj::write(self, path),
        }
    }
}

/// A sibling of `path` with another extension (the `.bin` of a `.gltf`, the
/// `.mtl` of an `.obj`), and its bare file name for the reference inside.
pub(crate) fn sibling(path: &Path, extension: &str) -> Result<(std::path::PathBuf, String)> {
    let sibling = path.with_extension(extension);
    let name = sibling
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| Error::Encode {
            path: path.to_owned(),
            message: "not a file name".into(),
        })?;
    Ok((sibling, name))
}

/// `text` with the units' non-ASCII signs spelt out (m² → m^2, sr·m² →
/// sr m^2, ≥ → >=), and any other non-ASCII character as `?`, for headers
/// that stay ASCII (PLY, OBJ).
pub(crate) fn ascii_text(text: &str) -> String {
    text.replace('²', "^2")
        .replace('·', " ")
        .replace('≥', ">=")
        .replace('≤', "<=")
        .chars()
        .map(|c| if c.is_ascii() { c } else { '?' })
        .collect()
}

/// A name that fits on one line of a text format: control characters (newlines
/// above all) become spaces, and an empty name becomes `fallback`.
pub(crate) fn one_line(name: &str, fallback: &str) -> String {
    let cleaned: String = name
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    let trimmed = cleaned.trim();
    if trimmed.is_empty() {
        fallback.to_owned()
    } else {
        trimmed.to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_by_extension() {
        assert_eq!(
            Format::from_path(Path::new("a/b.GLB")).unwrap(),
            Format::Glb
        );
        assert_eq!(Format::from_path(Path::new("x.ply")).unwrap(), Format::Ply);
        let err = Format::from_path(Path::new("x.fbx")).unwrap_err();
        assert!(err.to_string().contains("x.fbx"), "{err}");
    }

    #[test]
    fn names_fit_one_line() {
        assert_eq!(one_line("a\nb", "x"), "a b");
        assert_eq!(one_line(" \t", "x"), "x");
    }
}
