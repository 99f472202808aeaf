//! Wavefront OBJ/MTL input through tobj.
//!
//! Faces are loaded untriangulated so that planar quads and polygons stay whole
//! patches. `Kd` is the diffuse reflectance and `Ke` the emitted radiance in
//! W·sr⁻¹·m⁻²; every other MTL statement is ignored by a diffuse solver.

use super::{Face, Material, SceneObject};
use crate::error::{Error, Result};
use glam::Vec3;
use std::collections::BTreeMap;
use std::path::Path;

/// Loads the objects of one OBJ file. MTL materials are appended to `materials`
/// unless `forced` replaces them all or `overrides` maps them to scene materials.
pub(super) fn load(
    path: &Path,
    object_name: &str,
    forced: Option<usize>,
    overrides: &BTreeMap<String, usize>,
    materials: &mut Vec<Material>,
) -> Result<Vec<SceneObject>> {
    if !path.is_file() {
        return Err(Error::Obj {
            path: path.to_owned(),
            message: "no such OBJ file".into(),
        });
    }
    let options = tobj::LoadOptions {
        triangulate: false,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, mtl) = tobj::load_obj(path, &options).map_err(|e| Error::Obj {
        path: path.to_owned(),
        message: format!("{e}"),
    })?;

    // MTL materials become scene materials named "<object>/<mtl name>".
    let mut mtl_index = Vec::new();
    let mtl_materials = match (&mtl, forced) {
        (_, Some(_)) => Vec::new(),
        (Ok(list), None) => list.clone(),
        (Err(e), None) => {
            return Err(Error::Obj {
                path: path.to_owned(),
                message: format!(
                    "its MTL file could not be read ({e}); fix it or give the object a `material`"
                ),
            });
        }
    };
    for m in &mtl_materials {
        if let Some(&scene_mat) = overrides.get(&m.name) {
            mtl_index.push(scene_mat);
            continue;
        }
        let name = format!("{object_name}/{}", m.name);
        let kd = m.diffuse.unwrap_or([0.0; 3]);
        let ke = m.emissive.unwrap_or([0.0; 3]);
        mtl_index.push(materials.len());
        materials.push(Material::checked(&name, kd, ke)?);
    }
    for name in overrides.keys() {
        if !mtl_materials.iter().any(|m| &m.name == name) {
            return Err(Error::invalid(
                format!("object '{object_name}'"),
                format!(
                    "material_overrides names '{name}', which {} does not define",
                    path.display()
                ),
            ));
        }
    }

    let mut objects = Vec::new();
    for model in &models {
        let mesh = &model.mesh;
        let who = format!("{}: object '{}'", path.display(), model.name);
        let material = match (forced, mesh.material_id) {
            (Some(m), _) => m,
            (None, Some(id)) => *mtl_index.get(id).ok_or_else(|| Error::Obj {
                path: path.to_owned(),
                message: format!(
                    "object '{}' uses material #{id}, which the MTL does not define",
                    model.name
                ),
            })?,
            (None, None) => {
                return Err(Error::invalid(
                    who,
                    "faces have no material (no `usemtl`); give the object a `material`",
                ));
            }
        };
        let positions: Vec<Vec3> = mesh
            .positions
            .chunks_exact(3)
            .map(|p| Vec3::new(p[0], p[1], p[2]))
            .collect();
        let arities: Vec<u32> = if mesh.face_arities.is_empty() {
            vec![3; mesh.indices.len() / 3]
        } else {
            mesh.face_arities.clone()
        };
        let mut faces = Vec::with_capacity(arities.len());
        let mut next = 0usize;
        for (fi, &n) in arities.iter().enumerate() {
            let idx = mesh
                .indices
                .get(next..next + n as usize)
                .ok_or_else(|| Error::Obj {
                    path: path.to_owned(),
                    message: format!(
                        "object '{}' face {}: index list is truncated",
                        model.name,
                        fi + 1
                    ),
                })?;
            next += n as usize;
            let vertices = idx
                .iter()
                .map(|&i| {
                    positions
                        .get(i as usize)
                        .copied()
                        .ok_or_else(|| Error::Obj {
                            path: path.to_owned(),
                            message: format!(
                                "object '{}' face {}: vertex index {} is out of range",
                                model.name,
                                fi + 1,
                                i + 1
                            ),
                        })
                })
                .collect::<Result<Vec<_>>>()?;
            faces.push(Face { vertices, material });
        }
        let name = if model.name.is_empty() || model.name == "unnamed_object" {
            format!("{object_name}#{}", objects.len())
        } else {
            format!("{object_name}/{}", model.name)
        };
        objects.push(SceneObject { name, faces });
    }
    if objects.iter().all(|o| o.faces.is_empty()) {
        return Err(Error::Obj {
            path: path.to_owned(),
            message: "the file has no faces".into(),
        });
    }
    Ok(objects)
}
