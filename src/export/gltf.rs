//! glTF 2.0: binary `.glb`, or `.gltf` JSON with a `.bin` beside it.
//!
//! The JSON is small and its shape fixed, so it is written with `serde_json`'s
//! `json!` rather than through a glTF object model. One buffer holds, in order,
//! every vertex's position, normal and display colour (VEC3 float views with an
//! explicit 12-byte stride, which glTF requires of a view shared by several
//! accessors), in raw modes the raw value too, and every object's u32 indices;
//! each scene object is one mesh (named like the model's mesh it came from,
//! else like the object) of one triangle primitive, whose accessors are
//! windows on those views, and one node named like the object, without a
//! transform (scene transforms are already applied to the positions). A
//! two-sided face is written as its two back-to-back twins, each with its own
//! normal and colours, under a material that is not `doubleSided`: a viewer
//! that culls back faces (three.js, Blender's glTF import) shows each side
//! its own light.
//!
//! COLOR_0 is always the metered display colour, linear, in [0, 1]: glTF
//! requires float colours to be clamped to [0, 1] (the validator rejects
//! anything else), so raw radiance or irradiance cannot go there. With
//! `--colors radiance|irradiance` the raw values go in an application-specific
//! attribute, `_RADIANCE` or `_IRRADIANCE` (VEC3 float, unit in `asset.extras`),
//! which viewers carry along and scripts can read. The single material is unlit
//! (`KHR_materials_unlit`) and white: the lighting is in COLOR_0, and a viewer
//! that lit the surfaces again would count the light twice.

use super::{ColorMode, ExportMesh};
use crate::error::{Error, Result};
use crate::output_file;
use glam::Vec3;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const TRIANGLES: u32 = 4;

/// Writes a self-contained binary glTF (`.glb`). The mesh must carry display
/// colours ([`ExportMesh::display`]).
pub fn write_glb(mesh: &ExportMesh, path: &Path) -> Result<Vec<PathBuf>> {
    let (json, bin) = document(mesh, None, path)?;
    let bytes = glb(&json, &bin, path)?;
    output_file::write_atomically(path, &bytes)?;
    Ok(vec![path.to_owned()])
}

/// Writes a `.gltf` and its buffer as a `.bin` of the same stem beside it.
pub fn write_gltf(mesh: &ExportMesh, path: &Path) -> Result<Vec<PathBuf>> {
    let (bin_path, bin_name) = super::sibling(path, "bin")?;
    let (json, bin) = document(mesh, Some(&uri_escape(&bin_name)), path)?;
    let text = serde_json::to_vec_pretty(&json).map_err(|e| Error::Encode {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    // The buffer first: a .gltf is never left pointing at a missing .bin.
    output_file::write_atomically(&bin_path, &bin)?;
    output_file::write_atomically(path, &text)?;
    Ok(vec![path.to_owned(), bin_path])
}

/// The glTF JSON and its binary buffer; `uri` names the external buffer file
/// (`None` for the GLB-stored buffer).
fn document(mesh: &ExportMesh, uri: Option<&str>, path: &Path) -> Result<(Value, Vec<u8>)> {
    let display = mesh.display.as_ref().ok_or_else(|| Error::Encode {
        path: path.to_owned(),
        message: "glTF COLOR_0 is the metered display colour: meter before exporting".into(),
    })?;
    let raw = match mesh.metadata.colors {
        ColorMode::Display | ColorMode::FalseColor => None,
        ColorMode::Radiance => Some("_RADIANCE"),
        ColorMode::Irradiance => Some("_IRRADIANCE"),
    };
    let n = mesh.positions.len();
    let mut lists = vec![&mesh.positions, &mesh.normals, display];
    if raw.is_some() {
        lists.push(&mesh.colors);
    }
    let mut bin = Vec::with_capacity(n * 12 * lists.len());
    for list in &lists {
        for v in list.iter() {
            for c in v.to_array() {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    let index_start = bin.len();
    for object in &mesh.objects {
        for t in &object.triangles {
            for k in t {
                bin.extend_from_slice(&k.to_le_bytes());
            }
        }
    }
    let vec3_bytes = n * 12;
    let mut buffer_views: Vec<Value> = (0..lists.len())
        .map(|k| {
            json!({"buffer": 0, "byteOffset": k * vec3_bytes, "byteLength": vec3_bytes,
                   "byteStride": 12, "target": ARRAY_BUFFER})
        })
        .collect();
    let index_view = buffer_views.len();
    buffer_views.push(json!({"buffer": 0, "byteOffset": index_start,
        "byteLength": bin.len() - index_start, "target": ELEMENT_ARRAY_BUFFER}));

    let mut accessors = Vec::new();
    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    let mut first_index = 0usize;
    for object in &mesh.objects {
        let range = object.vertices.clone();
        let count = range.len();
        let offset = range.start * 12;
        let (lo, hi) = mesh.positions[range].iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        );
        let a = accessors.len();
        accessors.push(
            json!({"bufferView": 0, "byteOffset": offset, "componentType": FLOAT,
            "count": count, "type": "VEC3", "min": lo.to_array(), "max": hi.to_array()}),
        );
        accessors.push(
            json!({"bufferView": 1, "byteOffset": offset, "componentType": FLOAT,
            "count": count, "type": "VEC3"}),
        );
        accessors.push(
            json!({"bufferView": 2, "byteOffset": offset, "componentType": FLOAT,
            "count": count, "type": "VEC3"}),
        );
        let mut attributes = json!({"POSITION": a, "NORMAL": a + 1, "COLOR_0": a + 2});
        if let Some(name) = raw {
            attributes[name] = json!(accessors.len());
            accessors.push(json!({"bufferView": 3, "byteOffset": offset,
                "componentType": FLOAT, "count": count, "type": "VEC3"}));
        }
        let indices = 3 * object.triangles.len();
        let index_accessor = accessors.len();
        accessors.push(
            json!({"bufferView": index_view, "byteOffset": first_index * 4,
            "componentType": UNSIGNED_INT, "count": indices, "type": "SCALAR"}),
        );
        first_index += indices;
        meshes.push(json!({
            "name": object.mesh_name,
            "primitives": [{
                "attributes": attributes,
                "indices": index_accessor,
                "material": 0,
                "mode": TRIANGLES,
            }],
        }));
        nodes.push(json!({"name": object.name, "mesh": meshes.len() - 1}));
    }
    let mut buffer = json!({"byteLength": bin.len()});
    if let Some(uri) = uri {
        buffer["uri"] = json!(uri);
    }
    let mut metadata = serde_json::to_value(&mesh.metadata).expect("plain data serializes");
    metadata["COLOR_0"] = match &mesh.metadata.false_color {
        Some(f) => json!(format!("false colour (viridis), linear: {}", f.describe())),
        None => json!("metered display value clip(c·m·L, 0, 1), linear"),
    };
    if let Some(name) = raw {
        metadata["raw_attribute"] = json!(name);
    }
    let json = json!({
        "asset": {
            "version": "2.0",
            "generator": mesh.metadata.generator,
            "extras": metadata,
        },
        "extensionsUsed": ["KHR_materials_unlit"],
        "scene": 0,
        "scenes": [{"name": "diffusor", "nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": [{
            "name": format!("lit vertex colours ({})", mesh.metadata.colors.name()),
            "pbrMetallicRoughness": {
                "baseColorFactor": [1.0, 1.0, 1.0, 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": 1.0,
            },
            "extensions": {"KHR_materials_unlit": {}},
        }],
        "accessors": accessors,
        "bufferViews": buffer_views,
        "buffers": [buffer],
    });
    Ok((json, bin))
}

/// The GLB container: 12-byte header, a JSON chunk padded with spaces and a BIN
/// chunk padded with zeros, each to 4 bytes (glTF 2.0 §4.4).
fn glb(json: &Value, bin: &[u8], path: &Path) -> Result<Vec<u8>> {
    let mut text = serde_json::to_vec(json).map_err(|e| Error::Encode {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let total = u32::try_from(total).map_err(|_| Error::Encode {
        path: path.to_owned(),
        message: format!("{total} bytes is more than a GLB file can hold (4 GiB): use .gltf"),
    })?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    Ok(out)
}

/// Percent-encodes a file name for a relative URI (RFC 3986: everything but the
/// unreserved characters), so names with spaces or `#` still resolve.
fn uri_escape(name: &str) -> String {
    let mut out = String::new();
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uri_escapes_spaces_and_keeps_plain_names() {
        assert_eq!(uri_escape("lit.bin"), "lit.bin");
        assert_eq!(uri_escape("my box#1.bin"), "my%20box%231.bin");
        assert_eq!(uri_escape("é.bin"), "%C3%A9.bin");
    }
}
