//! Wavefront OBJ/MTL input through tobj, as forgiving as the best importers.
//!
//! Faces are loaded untriangulated so that planar quads and polygons stay whole
//! patches. `Kd` is the diffuse reflectance and `Ke` the emitted radiance in
//! W·sr⁻¹·m⁻²; every other MTL statement is ignored by a diffuse solver.
//!
//! What other tools accept is accepted with an [`ImportWarning`] saying what was
//! assumed: faces without a material, an unknown `usemtl` name or a missing MTL
//! file get the default grey ([`super::DEFAULT_REFLECTANCE`]); `Kd` ≥ 1 is
//! clamped to [`super::MAX_REFLECTANCE`]; bytes that are not UTF-8 are read as
//! Latin-1; points and lines are skipped. A file that cannot mean anything (an
//! index out of range, a bad number, no faces) is still refused with its line.

use super::import_warnings::{ImportWarning, WarningKind};
use super::{Face, Material, SceneObject, obj_scan};
use crate::error::{Error, Result};
use glam::Vec3;
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Loads the objects of one OBJ file. MTL materials are appended to `materials`
/// unless `forced` replaces them all or `overrides` maps them to scene materials;
/// what was assumed is appended to `warnings`.
pub(super) fn load(
    path: &Path,
    object_name: &str,
    forced: Option<usize>,
    overrides: &BTreeMap<String, usize>,
    materials: &mut Vec<Material>,
    warnings: &mut Vec<ImportWarning>,
) -> Result<Vec<SceneObject>> {
    if !path.is_file() {
        return Err(Error::Obj {
            path: path.to_owned(),
            message: "no such OBJ file".into(),
        });
    }
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })?;
    let text = obj_scan::normalised(&obj_scan::decode(path, &bytes, warnings)?);
    let parsed = parse(path, &text, forced.is_none(), warnings)?;
    let mtl_materials = match forced {
        Some(_) => Vec::new(),
        None => parsed.mtl.map_err(|e| {
            // The MTL's own error names the MTL file (and line); say what it is for.
            Error::invalid(
                format!("{}: its MTL file", path.display()),
                format!("{e}; fix it or give the object a `material`"),
            )
        })?,
    };
    let mtl_index = add_mtl_materials(
        path,
        object_name,
        &mtl_materials,
        &parsed.mtl_files,
        overrides,
        materials,
        warnings,
    )?;
    if forced.is_none() {
        let defined: Vec<&str> = mtl_materials.iter().map(|m| m.name.as_str()).collect();
        obj_scan::default_material_uses(path, &text, &defined, warnings);
    }
    obj_scan::points_and_lines(path, &text, warnings);

    let mut default_material = None;
    let mut objects = Vec::new();
    for model in &parsed.models {
        // A group without faces (only vertices, points or lines) adds nothing.
        if model.mesh.indices.is_empty() {
            continue;
        }
        let material = match (forced, model.mesh.material_id) {
            (Some(m), _) => m,
            (None, Some(id)) => *mtl_index.get(id).ok_or_else(|| Error::Obj {
                path: path.to_owned(),
                message: format!(
                    "object '{}' uses material #{id}, which the MTL does not define",
                    model.name
                ),
            })?,
            // No `usemtl` yet, or one naming no material: the scan above has
            // said which, with its line.
            (None, None) => *default_material.get_or_insert_with(|| {
                materials.push(Material::default_grey(object_name));
                materials.len() - 1
            }),
        };
        let faces = model_faces(path, &text, model, material)?;
        let name = if model.name.is_empty() || model.name == "unnamed_object" {
            format!("{object_name}#{}", objects.len())
        } else {
            format!("{object_name}/{}", model.name)
        };
        objects.push(SceneObject {
            name,
            faces,
            two_sided: false,
            mesh_name: None,
        });
    }
    if objects.iter().all(|o| o.faces.is_empty()) {
        return Err(Error::Obj {
            path: path.to_owned(),
            message: "the file has no faces".into(),
        });
    }
    Ok(objects)
}

/// What tobj made of an OBJ file and its MTL files.
struct Parsed {
    models: Vec<tobj::Model>,
    /// The MTL materials, or the first problem with an MTL file.
    mtl: Result<Vec<tobj::Material>>,
    /// Every MTL file read, with its text (to name the line of a bad material).
    mtl_files: Vec<(PathBuf, String)>,
}

/// The files of an `mtllib` statement: its whole text if that names a file
/// (names may hold spaces), else each word (the statement may list several).
fn mtllib_files(dir: &Path, names: &str) -> Vec<String> {
    if dir.join(names).is_file() || !names.contains(char::is_whitespace) {
        vec![names.to_owned()]
    } else {
        names.split_whitespace().map(str::to_owned).collect()
    }
}

/// Parses normalised OBJ text with tobj. MTL files are read here rather than
/// by tobj so that a problem can name the MTL file and line, so that what
/// would panic tobj never reaches it, and so that a missing one is a warning
/// (when `with_mtl`: an object with its own `material` reads no MTL).
fn parse(
    path: &Path,
    text: &str,
    with_mtl: bool,
    warnings: &mut Vec<ImportWarning>,
) -> Result<Parsed> {
    let options = tobj::LoadOptions {
        triangulate: false,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let missing: RefCell<Vec<ImportWarning>> = RefCell::new(Vec::new());
    let for_tobj = obj_scan::for_tobj(text, |line, names| {
        let (found, lost): (Vec<String>, Vec<String>) = mtllib_files(dir, names)
            .into_iter()
            .partition(|f| !with_mtl || dir.join(f).is_file());
        missing
            .borrow_mut()
            .extend(lost.into_iter().map(|f| ImportWarning {
                kind: WarningKind::MissingMtl,
                file: path.to_owned(),
                line: Some(line),
                detail: format!("`mtllib {f}`: no such file {}", dir.join(&f).display()),
            }));
        found
    });
    warnings.extend(missing.into_inner());
    let mtl_files: RefCell<Vec<(PathBuf, String)>> = RefCell::new(Vec::new());
    let mtl_problem: RefCell<Option<Error>> = RefCell::new(None);
    let mtl_warnings: RefCell<Vec<ImportWarning>> = RefCell::new(Vec::new());
    let load_mtl = |name: &Path| -> tobj::MTLLoadResult {
        if !with_mtl {
            return tobj::load_mtl_buf(&mut &b""[..]);
        }
        let mtl_path = dir.join(name);
        let checked = std::fs::read(&mtl_path)
            .map_err(|source| Error::Io {
                path: mtl_path.clone(),
                source,
            })
            .and_then(|b| {
                let t = obj_scan::decode(&mtl_path, &b, &mut mtl_warnings.borrow_mut())?;
                let t = obj_scan::normalised_mtl(&t);
                obj_scan::check_mtl(&mtl_path, &t)?;
                Ok(t)
            });
        match checked {
            Ok(t) => {
                let result = tobj::load_mtl_buf(&mut t.as_bytes());
                mtl_files.borrow_mut().push((mtl_path, t));
                result
            }
            Err(e) => {
                mtl_problem.borrow_mut().get_or_insert(e);
                Err(tobj::LoadError::MaterialParseError)
            }
        }
    };
    let (models, mtl) =
        tobj::load_obj_buf(&mut for_tobj.as_bytes(), &options, load_mtl).map_err(|e| {
            match obj_scan::locate_obj_error(text, &e) {
                Some((line, message)) => Error::ObjLine {
                    path: path.to_owned(),
                    line,
                    message,
                },
                None => Error::Obj {
                    path: path.to_owned(),
                    message: format!("{e}"),
                },
            }
        })?;
    warnings.extend(mtl_warnings.into_inner());
    let mtl = match (mtl, mtl_problem.into_inner()) {
        (Err(_), Some(problem)) => Err(problem),
        (Err(e), None) => Err(Error::Obj {
            path: path.to_owned(),
            message: format!("MTL: {e}"),
        }),
        (Ok(list), _) => Ok(list),
    };
    Ok(Parsed {
        models,
        mtl,
        mtl_files: mtl_files.into_inner(),
    })
}

/// Makes the MTL materials scene materials named "<object>/<mtl name>" (or
/// the scene materials `overrides` maps them to); returns the scene material
/// index of each MTL material.
fn add_mtl_materials(
    path: &Path,
    object_name: &str,
    mtl_materials: &[tobj::Material],
    mtl_files: &[(PathBuf, String)],
    overrides: &BTreeMap<String, usize>,
    materials: &mut Vec<Material>,
    warnings: &mut Vec<ImportWarning>,
) -> Result<Vec<usize>> {
    let mut mtl_index = Vec::new();
    for m in mtl_materials {
        if let Some(&scene_mat) = overrides.get(&m.name) {
            mtl_index.push(scene_mat);
            continue;
        }
        let name = format!("{object_name}/{}", m.name);
        let ke = m.emissive.unwrap_or([0.0; 3]);
        let defined_at = mtl_files
            .iter()
            .find_map(|(p, t)| Some((p, obj_scan::newmtl_line(t, &m.name)?)));
        let (kd, clamped) = super::clamp_reflectance(m.diffuse.unwrap_or([0.0; 3]));
        if !clamped.is_empty() {
            let (file, line) = match defined_at {
                Some((p, line)) => (p.clone(), Some(line)),
                None => (path.to_owned(), None),
            };
            warnings.push(ImportWarning {
                kind: WarningKind::ReflectanceClamped,
                file,
                line,
                detail: format!("material '{}': Kd {clamped}", m.name),
            });
        }
        mtl_index.push(materials.len());
        let material = Material::checked(&name, kd, ke).map_err(|e| match defined_at {
            Some((p, line)) => Error::ObjLine {
                path: p.clone(),
                line,
                message: e.to_string(),
            },
            None => e,
        })?;
        materials.push(material);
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
    Ok(mtl_index)
}

/// A model's faces (polygons as written, not triangulated), all of `material`.
fn model_faces(path: &Path, text: &str, model: &tobj::Model, material: usize) -> Result<Vec<Face>> {
    let mesh = &model.mesh;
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
                let p = positions.get(i as usize).copied();
                if p.is_some_and(|p| !p.is_finite()) {
                    let what = "coordinate is NaN, infinite or beyond ±3.4e38";
                    // A finite x y z divided by a tiny w can overflow too:
                    // then no line shows a non-finite number.
                    return Err(match obj_scan::first_nonfinite_vertex(text) {
                        Some((line, statement)) => Error::ObjLine {
                            path: path.to_owned(),
                            line,
                            message: format!("{statement}: {what}"),
                        },
                        None => Error::Obj {
                            path: path.to_owned(),
                            message: format!(
                                "object '{}' face {}: vertex {what}",
                                model.name,
                                fi + 1
                            ),
                        },
                    });
                }
                p.ok_or_else(|| Error::Obj {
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
    Ok(faces)
}
