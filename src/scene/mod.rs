//! Scene: what the user described, checked and in world space.
//!
//! A RON file ([`desc::SceneDesc`]) or a bare OBJ is read, every reference is
//! resolved (OBJ paths, material names), every number is checked (finite
//! coordinates, reflectance in [0, 1), emission ≥ 0) and every face is moved into
//! world space. What comes out, a [`Scene`], is plain data the mesher can trust.

pub mod desc;
mod obj;
mod obj_scan;
mod shapes;

use crate::camera::Camera;
use crate::error::{Error, Result};
use desc::{MeshDesc, MeshingMode, MeteringDesc, SceneDesc, ShapeDesc, SolverDesc, TransformDesc};
use glam::{Mat4, Vec3};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A Lambertian material.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Name from the scene file or the MTL file.
    pub name: String,
    /// Diffuse reflectance ρ per channel, each in [0, 1).
    pub reflectance: Vec3,
    /// Emitted radiance Le per channel, W·sr⁻¹·m⁻², each ≥ 0 and finite.
    pub emission: Vec3,
}

impl Material {
    fn checked(name: &str, reflectance: [f32; 3], emission: [f32; 3]) -> Result<Self> {
        let ctx = format!("material '{name}'");
        for (c, &r) in ["red", "green", "blue"].iter().zip(&reflectance) {
            if !(0.0..1.0).contains(&r) {
                return Err(Error::invalid(
                    &ctx,
                    format!(
                        "{c} reflectance {r} is outside [0, 1) (a surface cannot reflect all light, or more)"
                    ),
                ));
            }
        }
        for (c, &e) in ["red", "green", "blue"].iter().zip(&emission) {
            if !(e.is_finite() && e >= 0.0) {
                return Err(Error::invalid(
                    &ctx,
                    format!("{c} emission {e} must be finite and ≥ 0 W·sr⁻¹·m⁻²"),
                ));
            }
        }
        Ok(Self {
            name: name.to_owned(),
            reflectance: Vec3::from(reflectance),
            emission: Vec3::from(emission),
        })
    }

    /// Whether the material emits light.
    pub fn is_emitter(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}

/// One input face in world space: a polygon of 3 or more vertices whose front
/// side is the one from which they run counter-clockwise.
#[derive(Clone, Debug)]
pub struct Face {
    /// Vertices in world space, metres.
    pub vertices: Vec<Vec3>,
    /// Index into [`Scene::materials`].
    pub material: usize,
}

/// A named object: a list of faces.
#[derive(Clone, Debug)]
pub struct SceneObject {
    /// Name from the scene file (or the OBJ group).
    pub name: String,
    /// Faces in input order.
    pub faces: Vec<Face>,
}

/// A checked scene in world space.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The file the scene came from (for messages).
    pub source: PathBuf,
    /// All materials; faces refer to them by index.
    pub materials: Vec<Material>,
    /// All objects.
    pub objects: Vec<SceneObject>,
    /// The view.
    pub camera: Camera,
    /// Target element edge length, metres (> 0): the uniform size, or the
    /// adaptive starting size.
    pub element_size: f32,
    /// Uniform or adaptive meshing, and the adaptive limits.
    pub meshing: Meshing,
    /// Solver settings.
    pub solver: SolverDesc,
    /// Metering settings.
    pub metering: MeteringDesc,
}

/// Meshing settings with their defaults resolved (`mesh` in the scene file).
#[derive(Clone, Debug, PartialEq)]
pub struct Meshing {
    /// Uniform or adaptive.
    pub mode: MeshingMode,
    /// Adaptive split tolerance: the largest variation of reflected radiosity
    /// across an element, as a fraction of the scene's mean (> 0).
    pub tolerance: f32,
    /// No element edge is split below this length, metres (> 0).
    pub min_element_size: f32,
    /// Element count refinement stops before; `None`: 16 × the starting count,
    /// at least [`Meshing::MIN_DEFAULT_MAX_ELEMENTS`].
    pub max_elements: Option<usize>,
}

impl Meshing {
    /// Default split tolerance.
    pub const DEFAULT_TOLERANCE: f32 = 0.05;
    /// Default minimum element size as a fraction of the scene's diagonal.
    pub const DEFAULT_MIN_SIZE_FRACTION: f32 = 1.0 / 400.0;
    /// The default element limit is never below this.
    pub const MIN_DEFAULT_MAX_ELEMENTS: usize = 20_000;

    /// Resolves and checks a scene file's `mesh` settings.
    pub fn checked(desc: &MeshDesc, diagonal: f32) -> Result<Self> {
        let tolerance = desc.tolerance.unwrap_or(Self::DEFAULT_TOLERANCE);
        if !(tolerance.is_finite() && tolerance > 0.0) {
            return Err(Error::invalid(
                "mesh.tolerance",
                format!("{tolerance} must be a positive fraction"),
            ));
        }
        let min_element_size = desc
            .min_element_size
            .unwrap_or(diagonal * Self::DEFAULT_MIN_SIZE_FRACTION);
        if !(min_element_size.is_finite() && min_element_size > 0.0) {
            return Err(Error::invalid(
                "mesh.min_element_size",
                format!("{min_element_size} m must be a positive length"),
            ));
        }
        if desc.max_elements == Some(0) {
            return Err(Error::invalid("mesh.max_elements", "0 must be at least 1"));
        }
        Ok(Self {
            mode: desc.meshing,
            tolerance,
            min_element_size,
            max_elements: desc.max_elements,
        })
    }

    /// The element limit for a mesh that starts with `initial` elements.
    pub fn element_limit(&self, initial: usize) -> usize {
        self.max_elements
            .unwrap_or((16 * initial).max(Self::MIN_DEFAULT_MAX_ELEMENTS))
            .min(crate::mesh::MAX_ELEMENTS)
    }
}

impl Scene {
    /// Reads a scene from a `.ron` scene file or a bare `.obj`.
    pub fn load(path: &Path) -> Result<Self> {
        let is_obj = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("obj"));
        if is_obj {
            return Self::from_bare_obj(path);
        }
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        let desc = parse_ron(&text, path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::from_desc(desc, path, base)
    }

    /// A bare OBJ as a scene: MTL materials, default settings, a framing camera.
    pub fn from_bare_obj(path: &Path) -> Result<Self> {
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "model".into());
        let desc = SceneDesc {
            materials: BTreeMap::new(),
            objects: vec![desc::ObjectDesc {
                name,
                shape: ShapeDesc::Obj(path.to_string_lossy().into_owned()),
                transform: TransformDesc::default(),
                material: None,
                material_overrides: BTreeMap::new(),
            }],
            camera: None,
            mesh: Default::default(),
            solver: Default::default(),
            metering: Default::default(),
        };
        Self::from_desc(desc, path, Path::new(""))
    }

    /// Validates a description. Relative OBJ paths are resolved against `base`;
    /// `source` names the scene in messages.
    pub fn from_desc(desc: SceneDesc, source: &Path, base: &Path) -> Result<Self> {
        Self::checked(desc, source, base).map_err(|e| e.in_file(source))
    }

    fn checked(desc: SceneDesc, source: &Path, base: &Path) -> Result<Self> {
        let mut materials = Vec::new();
        let mut by_name = BTreeMap::new();
        for (name, m) in &desc.materials {
            by_name.insert(name.clone(), materials.len());
            materials.push(Material::checked(name, m.reflectance, m.emission)?);
        }
        let lookup = |name: &str, who: &str| -> Result<usize> {
            by_name.get(name).copied().ok_or_else(|| {
                Error::invalid(
                    who,
                    format!(
                        "unknown material '{name}' (defined: {})",
                        desc.materials
                            .keys()
                            .cloned()
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })
        };

        let mut objects = Vec::new();
        if desc.objects.is_empty() {
            return Err(Error::invalid(
                source.display().to_string(),
                "the scene has no objects",
            ));
        }
        for o in &desc.objects {
            let who = format!("object '{}'", o.name);
            let transform = transform_matrix(&o.transform, &who)?;
            let forced = o.material.as_deref().map(|m| lookup(m, &who)).transpose()?;
            let mut produced = match &o.shape {
                ShapeDesc::Obj(rel) => {
                    let path = base.join(rel);
                    let mut overrides = BTreeMap::new();
                    for (mtl, scene_mat) in &o.material_overrides {
                        overrides.insert(mtl.clone(), lookup(scene_mat, &who)?);
                    }
                    obj::load(&path, &o.name, forced, &overrides, &mut materials)?
                }
                other => {
                    let material = forced.ok_or_else(|| {
                        Error::invalid(&who, "a built-in shape needs `material: Some(\"name\")`")
                    })?;
                    if !o.material_overrides.is_empty() {
                        return Err(Error::invalid(
                            &who,
                            "material_overrides apply to OBJ shapes only",
                        ));
                    }
                    vec![SceneObject {
                        name: o.name.clone(),
                        faces: shapes::faces(other, material, &who)?,
                    }]
                }
            };
            for obj in &mut produced {
                for (i, f) in obj.faces.iter_mut().enumerate() {
                    for v in &mut f.vertices {
                        if !v.is_finite() {
                            return Err(Error::invalid(
                                format!("object '{}' face {}", obj.name, i + 1),
                                "vertex coordinate is NaN or infinite",
                            ));
                        }
                        *v = transform.transform_point3(*v);
                        if !v.is_finite() {
                            return Err(Error::invalid(
                                format!("object '{}' face {}", obj.name, i + 1),
                                "vertex coordinate overflows after the transform",
                            ));
                        }
                    }
                }
            }
            objects.extend(produced);
        }

        let (min, max) = bounds(&objects).ok_or_else(|| {
            Error::invalid(source.display().to_string(), "the scene has no faces")
        })?;
        let diagonal = (max - min).length();
        if !(diagonal.is_finite() && diagonal > 0.0) {
            return Err(Error::invalid(
                source.display().to_string(),
                "the scene's bounding box is empty or infinite",
            ));
        }

        let camera = match &desc.camera {
            Some(c) => Camera::look_at(
                c.eye.into(),
                c.target.into(),
                c.up.into(),
                c.fov_y_degrees,
                c.width,
                c.height,
            )?,
            None => Camera::framing(min, max, 512, 512)?,
        };
        let element_size = desc.mesh.element_size.unwrap_or(diagonal / 40.0);
        if !(element_size.is_finite() && element_size > 0.0) {
            return Err(Error::invalid(
                "mesh.element_size",
                format!("{element_size} m must be a positive length"),
            ));
        }
        let meshing = Meshing::checked(&desc.mesh, diagonal)?;
        check_solver(&desc.solver)?;
        check_metering(&desc.metering)?;
        Ok(Self {
            source: source.to_owned(),
            materials,
            objects,
            camera,
            element_size,
            meshing,
            solver: desc.solver,
            metering: desc.metering,
        })
    }

    /// Axis-aligned bounds of all faces, metres.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        bounds(&self.objects).expect("a validated scene has faces")
    }
}

/// Parses RON text, mapping errors to file:line:column.
pub fn parse_ron(text: &str, path: &Path) -> Result<SceneDesc> {
    ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str(text)
        .map_err(|e: ron::error::SpannedError| Error::SceneSyntax {
            path: path.to_owned(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })
}

fn transform_matrix(t: &TransformDesc, who: &str) -> Result<Mat4> {
    let ok = t.scale.is_finite()
        && t.scale > 0.0
        && t.rotate_degrees.iter().all(|x| x.is_finite())
        && t.translate.iter().all(|x| x.is_finite());
    if !ok {
        return Err(Error::invalid(
            who,
            "transform: scale must be finite and > 0, rotation and translation finite",
        ));
    }
    let [rx, ry, rz] = t.rotate_degrees.map(f32::to_radians);
    Ok(Mat4::from_translation(t.translate.into())
        * Mat4::from_rotation_z(rz)
        * Mat4::from_rotation_y(ry)
        * Mat4::from_rotation_x(rx)
        * Mat4::from_scale(Vec3::splat(t.scale)))
}

fn bounds(objects: &[SceneObject]) -> Option<(Vec3, Vec3)> {
    let mut it = objects
        .iter()
        .flat_map(|o| &o.faces)
        .flat_map(|f| &f.vertices);
    let first = *it.next()?;
    Some(it.fold((first, first), |(lo, hi), &v| (lo.min(v), hi.max(v))))
}

fn check_solver(s: &SolverDesc) -> Result<()> {
    if !(s.residual.is_finite() && s.residual > 0.0 && s.residual < 1.0) {
        return Err(Error::invalid(
            "solver.residual",
            format!("{} must be in (0, 1)", s.residual),
        ));
    }
    if s.shooter_cells == 0 || s.shooter_cells > 1 << 16 {
        return Err(Error::invalid(
            "solver.shooter_cells",
            format!("{} must be between 1 and 65536", s.shooter_cells),
        ));
    }
    if s.shooting_rays == 0 || s.shooting_rays > 1 << 26 {
        return Err(Error::invalid(
            "solver.shooting_rays",
            format!("{} must be between 1 and 67108864", s.shooting_rays),
        ));
    }
    Ok(())
}

fn check_metering(m: &MeteringDesc) -> Result<()> {
    if m.grid[0] == 0 || m.grid[1] == 0 || m.grid[0] > 1024 || m.grid[1] > 1024 {
        return Err(Error::invalid(
            "metering.grid",
            format!("{:?} must have 1 to 1024 columns and rows", m.grid),
        ));
    }
    if !(m.exposure_bias.is_finite() && m.exposure_bias > 0.0) {
        return Err(Error::invalid(
            "metering.exposure_bias",
            format!("{} must be finite and > 0", m.exposure_bias),
        ));
    }
    for (i, d) in m.diffusors.iter().flatten().enumerate() {
        let n = Vec3::from(d.normal);
        if !Vec3::from(d.position).is_finite() || !n.is_finite() || n.length_squared() == 0.0 {
            return Err(Error::invalid(
                format!("metering.diffusors[{i}]"),
                "position must be finite and normal finite and non-zero",
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scene> {
        let desc = parse_ron(text, Path::new("t.ron"))?;
        Scene::from_desc(desc, Path::new("t.ron"), Path::new("."))
    }

    const QUAD: &str = r#"(
        materials: { "grey": (reflectance: (0.5, 0.5, 0.5)) },
        objects: [ (name: "q", shape: Quad([(0,0,0), (1,0,0), (1,1,0), (0,1,0)]), material: "grey") ],
    )"#;

    #[test]
    fn minimal_scene_parses_with_defaults() {
        let s = parse(QUAD).unwrap();
        assert_eq!(s.objects[0].faces.len(), 1);
        assert!((s.element_size - 2f32.sqrt() / 40.0).abs() < 1e-6);
        assert_eq!(s.metering.grid, [10, 10]);
    }

    #[test]
    fn unknown_field_is_an_error_with_its_line() {
        let text = "(\n objects: [],\n colour: 3,\n)";
        match parse(text) {
            Err(Error::SceneSyntax { line, message, .. }) => {
                assert_eq!(line, 3, "{message}");
                assert!(message.contains("colour"), "{message}");
            }
            other => panic!("expected a syntax error, got {other:?}"),
        }
    }

    #[test]
    fn reflectance_of_one_is_rejected_by_name() {
        let text = QUAD.replace("0.5, 0.5, 0.5", "0.5, 1.0, 0.5");
        let err = parse(&text).unwrap_err().to_string();
        assert!(
            err.contains("material 'grey'") && err.contains("green"),
            "{err}"
        );
    }

    #[test]
    fn negative_emission_and_unknown_material_are_rejected() {
        let text = QUAD.replace("(0.5, 0.5, 0.5))", "(0.5, 0.5, 0.5), emission: (1, -1, 0))");
        assert!(parse(&text).unwrap_err().to_string().contains("emission"));
        let text = QUAD.replace("material: \"grey\"", "material: \"gray\"");
        assert!(
            parse(&text)
                .unwrap_err()
                .to_string()
                .contains("unknown material 'gray'")
        );
    }

    #[test]
    fn transform_scales_then_translates() {
        let text = QUAD.replace(
            "material: \"grey\"",
            "material: \"grey\", transform: (scale: 0.001, translate: (1, 0, 0))",
        );
        let s = parse(&text).unwrap();
        let v = &s.objects[0].faces[0].vertices;
        assert!((v[1] - Vec3::new(1.001, 0.0, 0.0)).length() < 1e-6);
    }
}
