//! Wavefront OBJ with `v x y z r g b` vertex colours, and its MTL.
//!
//! The colour extension after the position is the one MeshLab, Blender and tobj
//! read. Those tools take the triple as a display colour, so in `display` mode it
//! is sRGB-encoded (in [0, 1]), like a PNG pixel; in `radiance` and `irradiance`
//! mode the raw linear values are written unchanged, and the header comment says
//! so. Every vertex has its own `vn` (its piece's normal) so that `f a//a ...`
//! keeps one index per vertex. The MTL beside it (same stem) holds the scene's
//! materials: `Kd` = reflectance and `Ke` = emitted radiance in W·sr⁻¹·m⁻², the
//! convention diffusor reads, so the export is itself a loadable scene.

use super::{ColorMode, ExportMesh, ascii_text, one_line, sibling};
use crate::color::srgb_encode;
use crate::error::Result;
use crate::output_file;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Writes `path` (.obj) and the .mtl of the same stem beside it.
pub fn write(mesh: &ExportMesh, path: &Path) -> Result<Vec<PathBuf>> {
    let (mtl_path, mtl_name) = sibling(path, "mtl")?;
    let meta = &mesh.metadata;
    let mut material_names: Vec<String> = Vec::new();
    for (i, m) in mesh.materials.iter().enumerate() {
        let mut name = material_name(&m.name, i);
        if material_names.contains(&name) {
            name = format!("{name}_{i}");
        }
        material_names.push(name);
    }

    let mut mtl = String::new();
    let _ = writeln!(
        mtl,
        "# {}: materials of {}",
        meta.generator,
        one_line(&meta.scene, "?")
    );
    let _ = writeln!(
        mtl,
        "# Kd = diffuse reflectance, Ke = emitted radiance in W/(sr m^2)"
    );
    for (m, name) in mesh.materials.iter().zip(&material_names) {
        let [r, g, b] = m.reflectance.to_array();
        let [er, eg, eb] = m.emission.to_array();
        let _ = writeln!(
            mtl,
            "\nnewmtl {name}\nKd {r} {g} {b}\nKe {er} {eg} {eb}\nillum 1"
        );
    }

    let mut obj = String::new();
    let _ = writeln!(
        obj,
        "# {}: lit mesh of {}",
        meta.generator,
        one_line(&meta.scene, "?")
    );
    let _ = writeln!(obj, "# positions in metres, right-handed, y up");
    match meta.colors {
        ColorMode::Display => {
            let _ = write!(
                obj,
                "# vertex colours: metered display value clip(c m L, 0, 1), sRGB-encoded"
            );
            if let (Some(m), Some(c)) = (meta.m, meta.exposure_bias) {
                let _ = write!(obj, " (m = {m} sr m^2/W, c = {c})");
            }
            obj.push('\n');
        }
        ColorMode::FalseColor => {
            let describe = meta.false_color.as_ref().map(|f| ascii_text(&f.describe()));
            let _ = writeln!(
                obj,
                "# vertex colours: false colour (viridis), sRGB-encoded: {}",
                describe.unwrap_or_default()
            );
        }
        mode => {
            let _ = writeln!(
                obj,
                "# vertex colours: raw linear {} in {}, not a display colour",
                mode.name(),
                mode.ascii_unit()
            );
        }
    }
    let _ = writeln!(obj, "mtllib {mtl_name}");
    for v in 0..mesh.positions.len() {
        let [x, y, z] = mesh.positions[v].to_array();
        let [r, g, b] = match meta.colors {
            ColorMode::Display | ColorMode::FalseColor => {
                mesh.colors[v].to_array().map(srgb_encode)
            }
            _ => mesh.colors[v].to_array(),
        };
        let _ = writeln!(obj, "v {x} {y} {z} {r} {g} {b}");
    }
    for n in &mesh.normals {
        let [x, y, z] = n.to_array();
        let _ = writeln!(obj, "vn {x} {y} {z}");
    }
    for object in &mesh.objects {
        let _ = writeln!(obj, "o {}", one_line(&object.name, "object"));
        // OBJ indices are 1-based and global.
        let base = object.vertices.start as u32 + 1;
        let mut current = None;
        for (t, &material) in object.triangles.iter().zip(&object.triangle_materials) {
            if current != Some(material) {
                let _ = writeln!(obj, "usemtl {}", material_names[material as usize]);
                current = Some(material);
            }
            let [a, b, c] = t.map(|k| k + base);
            let _ = writeln!(obj, "f {a}//{a} {b}//{b} {c}//{c}");
        }
    }
    // The MTL first: the OBJ never names a material library that is not there.
    output_file::write_atomically(&mtl_path, mtl.as_bytes())?;
    output_file::write_atomically(path, obj.as_bytes())?;
    Ok(vec![path.to_owned(), mtl_path])
}

/// A material name MTL readers accept: one line, no surrounding spaces (readers
/// differ on inner spaces, so they become underscores), and unique by index when
/// empty.
fn material_name(name: &str, index: usize) -> String {
    one_line(name, &format!("material_{index}")).replace(' ', "_")
}
