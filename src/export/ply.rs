//! PLY, binary little-endian: the format MeshLab reads best.
//!
//! Vertices carry `float x y z`, `float nx ny nz` and the metered display colour
//! as `uchar red green blue`, sRGB-encoded — the convention MeshLab and Blender
//! read as a vertex colour. With `--colors radiance` or `irradiance` the raw
//! values follow as three more float properties named after the quantity (e.g.
//! `radiance_red`), their unit stated in a header comment. Faces are triangles,
//! `list uchar uint vertex_indices`.

use super::{ColorMode, ExportMesh, ascii_text, one_line};
use crate::color::srgb_u8;
use crate::error::{Error, Result};
use crate::output_file;
use glam::Vec3;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Writes the mesh as a binary little-endian PLY. The mesh must carry display
/// colours ([`ExportMesh::display`]).
pub fn write(mesh: &ExportMesh, path: &Path) -> Result<Vec<PathBuf>> {
    let display = mesh.display.as_ref().ok_or_else(|| Error::Encode {
        path: path.to_owned(),
        message: "PLY carries the metered display colour: meter before exporting".into(),
    })?;
    let meta = &mesh.metadata;
    let raw = match meta.colors {
        ColorMode::Display | ColorMode::FalseColor => None,
        mode => Some(mode),
    };
    let faces: usize = mesh.objects.iter().map(|o| o.triangles.len()).sum();
    let mut header = String::new();
    let mut line = |s: String| {
        header.push_str(&s);
        header.push('\n');
    };
    line("ply".into());
    line("format binary_little_endian 1.0".into());
    line(format!("comment generator {}", meta.generator));
    line(format!("comment scene {}", one_line(&meta.scene, "?")));
    line("comment positions in metres, right-handed, y up".into());
    let mut exposure = String::new();
    if let (Some(m), Some(c)) = (meta.m, meta.exposure_bias) {
        let _ = write!(exposure, " with m = {m} sr m^2/W, exposure bias c = {c}");
    }
    match &meta.false_color {
        Some(f) => line(format!(
            "comment red green blue: false colour (viridis), sRGB-encoded: {}",
            ascii_text(&f.describe())
        )),
        None => line(format!(
            "comment red green blue: metered display value clip(c m L, 0, 1){exposure}, sRGB-encoded"
        )),
    }
    if let Some(mode) = raw {
        line(format!(
            "comment {0}_red {0}_green {0}_blue: {1}, unit {2}",
            mode.name(),
            if mode == ColorMode::Radiance {
                "outgoing radiance L = Le + rho E / pi (with ambient)"
            } else {
                "irradiance E (with ambient)"
            },
            mode.ascii_unit()
        ));
    }
    line(format!("element vertex {}", mesh.positions.len()));
    for p in ["x", "y", "z", "nx", "ny", "nz"] {
        line(format!("property float {p}"));
    }
    for p in ["red", "green", "blue"] {
        line(format!("property uchar {p}"));
    }
    if let Some(mode) = raw {
        for p in ["red", "green", "blue"] {
            line(format!("property float {}_{p}", mode.name()));
        }
    }
    line(format!("element face {faces}"));
    line("property list uchar uint vertex_indices".into());
    line("end_header".into());

    let per_vertex = 24 + 3 + if raw.is_some() { 12 } else { 0 };
    let mut bytes = header.into_bytes();
    bytes.reserve(mesh.positions.len() * per_vertex + faces * 13);
    let put = |bytes: &mut Vec<u8>, v: Vec3| {
        for c in v.to_array() {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    };
    for (v, &p) in mesh.positions.iter().enumerate() {
        put(&mut bytes, p);
        put(&mut bytes, mesh.normals[v]);
        bytes.extend(display[v].to_array().map(srgb_u8));
        if raw.is_some() {
            put(&mut bytes, mesh.colors[v]);
        }
    }
    for object in &mesh.objects {
        let base = object.vertices.start as u32;
        for t in &object.triangles {
            bytes.push(3);
            for k in t {
                bytes.extend_from_slice(&(base + k).to_le_bytes());
            }
        }
    }
    output_file::write_atomically(path, &bytes)?;
    Ok(vec![path.to_owned()])
}
