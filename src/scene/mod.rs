//! Scene: what the user described, checked and in world space.
//!
//! A RON file ([`desc::SceneDesc`]), a bare OBJ or a glTF model is read, command-line
//! [`Overrides`] are written into it, every reference is resolved (OBJ paths,
//! material names), every number is checked (finite coordinates, reflectance in
//! [0, 1), emission ≥ 0, the settings' ranges in [`settings`]) and every face is
//! moved into world space. What comes out, a [`Scene`], is plain data the
//! mesher can trust; the stages read its settings as the validated types
//! re-exported here, never the description.
//!
//! The RON scene is the user's own file and is strict. Third-party models (OBJ
//! with MTL, glTF) are read as forgivingly as the best importers read them:
//! what was assumed is an [`ImportWarning`] in [`Scene::warnings`].

pub mod desc;
mod gltf;
pub mod grids;
mod import_warnings;
mod light_groups;
mod lights;
mod luminaire;
mod obj;
mod obj_scan;
mod overrides;
pub mod settings;
mod shapes;
mod sky;

pub use gltf::{PunctualKind, PunctualLight};
pub use grids::{CalculationGrid, GridSpacing, GridSurface, Side};
pub use import_warnings::{ImportWarning, WarningKind, strict_error, summary};
pub use light_groups::{DEFAULT_GROUP, LightGroups, Mix};
pub use lights::{LUMENS_PER_WATT, PointLight, SpotCone};
pub use luminaire::{
    Format as PhotometricFormat, Luminaire, MAX_NEAR_FIELD_CELLS, Opening, Photometry, Tilt, Web,
};
pub use overrides::Overrides;
pub use settings::{
    Clip, DEFAULT_ELEMENT_SIZE_FRACTION, DEFAULT_PIXEL_DIRECT_RAYS, DEFAULT_POINT_GATHER_RAYS,
    DiffusorMount, EstimatorKind, Facing, FarFieldRule, GatherSettings, MAX_ELEMENTS,
    MAX_SHADING_RAYS, Meshing, MeshingMode, MeterScalar, MeterStatistic, MeteringMode,
    MeteringSettings, Output, PlacedDiffusor, PointShading, SOFT_CLIP_KNEE, Shading,
    SolverSettings, SourceRadiosity, ViewShading,
};
pub use sky::Sky;

use crate::camera::Camera;
use crate::error::{Error, Result};
pub use crate::units::Units;
use desc::{CameraDesc, MaterialDesc, ObjectDesc, SceneDesc, ShapeDesc, TransformDesc};
use glam::{Mat4, Vec3};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The reflectance of the default material, per channel: what faces of a
/// third-party model get when their material is missing or unknown. A neutral
/// grey tints nothing; 0.5 sits mid-way between black and white in reflected
/// light, within the range of common interior surfaces (plaster, concrete,
/// wood ≈ 0.3–0.8), and, below Blender's 0.8, keeps a model made only of it
/// converging in few shots (the light left after n bounces is ρⁿ).
pub const DEFAULT_REFLECTANCE: f32 = 0.5;

/// The largest reflectance allowed: the largest f32 below 1 (reflectance is
/// in [0, 1)). A third-party `Kd` or base colour of 1 or more is clamped to it.
pub const MAX_REFLECTANCE: f32 = 1.0 - f32::EPSILON / 2.0;

/// `rgb` with every finite channel ≥ 1 set to [`MAX_REFLECTANCE`], and, if any
/// was, the original values for a warning ("1 1 1"). Other bad values are left
/// for [`Material::checked`] to refuse.
fn clamp_reflectance(rgb: [f32; 3]) -> ([f32; 3], String) {
    if !rgb.iter().any(|r| r.is_finite() && *r >= 1.0) {
        return (rgb, String::new());
    }
    let original = format!("{} {} {}", rgb[0], rgb[1], rgb[2]);
    let clamped = rgb.map(|r| {
        if r.is_finite() && r >= 1.0 {
            MAX_REFLECTANCE
        } else {
            r
        }
    });
    (clamped, original)
}

/// A Lambertian material.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Name from the scene file or the MTL file.
    pub name: String,
    /// Diffuse reflectance ρ per channel, each in [0, 1).
    pub reflectance: Vec3,
    /// Emitted radiance Le per channel, W·sr⁻¹·m⁻², each ≥ 0 and finite.
    pub emission: Vec3,
    /// Both faces receive and shoot: the mesh makes each face of it twice,
    /// back to back ([`crate::mesh::Side`]). A glTF `doubleSided` material.
    pub two_sided: bool,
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
            two_sided: false,
        })
    }

    /// The default material of a model's faces that have none
    /// ([`DEFAULT_REFLECTANCE`], no emission), named `<object>/(default grey)`.
    fn default_grey(object_name: &str) -> Self {
        Self {
            name: format!("{object_name}/(default grey)"),
            reflectance: Vec3::splat(DEFAULT_REFLECTANCE),
            emission: Vec3::ZERO,
            two_sided: false,
        }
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
    /// Every face is two-sided, whatever its material says (the RON object's
    /// `two_sided`).
    pub two_sided: bool,
    /// The name of the mesh it was read from, where that differs from the
    /// object's (a glTF node's mesh), for exports to write back.
    pub mesh_name: Option<String>,
}

impl SceneObject {
    /// Whether face `face` is two-sided: the object or the face's material says so.
    pub fn face_is_two_sided(&self, face: usize, materials: &[Material]) -> bool {
        self.two_sided || materials[self.faces[face].material].two_sided
    }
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
    pub solver: SolverSettings,
    /// Metering settings.
    pub metering: MeteringSettings,
    /// How `render` and `probe` read the solution where they show it.
    pub shading: Shading,
    /// What a forgiving import of an OBJ/MTL or glTF model assumed, in file
    /// order (empty for a scene of built-in shapes).
    pub warnings: Vec<ImportWarning>,
    /// A glTF model's `KHR_lights_punctual` lights, in world space, as the
    /// file gave them (the point and spot ones are also in `point_lights`).
    pub punctual_lights: Vec<PunctualLight>,
    /// Point and spot lights: the scene file's `lights`, its `luminaires`
    /// (goniometric, [`Luminaire`]), then a glTF model's
    /// point and spot lights converted to W·sr⁻¹ ([`LUMENS_PER_WATT`]).
    pub point_lights: Vec<PointLight>,
    /// The units the scene file's emitters were written in and results are
    /// reported in (everything above is radiometric already).
    pub units: Units,
    /// Calculation grids (`grids`), checked.
    pub grids: Vec<CalculationGrid>,
    /// Light from outside the model: the scene file's `sky`, or for a bare
    /// model (OBJ, glTF) in which nothing emits, [`Sky::WHITE`] with a
    /// [`WarningKind::NoLight`] warning.
    pub sky: Option<Sky>,
    /// Which lights switch together (`group`, `sky_group`): every light's
    /// group, at least one group.
    pub light_groups: LightGroups,
}

/// What a model file or a scene's objects make: faces, materials and what the
/// import assumed.
struct Model {
    materials: Vec<Material>,
    objects: Vec<SceneObject>,
    warnings: Vec<ImportWarning>,
    punctual_lights: Vec<PunctualLight>,
    /// The scene file's `luminaires`, read and placed.
    luminaires: Vec<PointLight>,
}

impl Scene {
    /// Reads a scene from a `.ron` scene file, a bare `.obj`, or a glTF model
    /// (`.gltf` or `.glb`), by extension.
    pub fn load(path: &Path) -> Result<Self> {
        Self::load_with(path, &Overrides::default())
    }

    /// [`Scene::load`] with settings that replace the file's, validated with them.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<Self> {
        let is_obj = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("obj"));
        if is_obj {
            return Self::from_desc_with(bare_obj(path), path, Path::new(""), overrides)
                .map(|s| s.lit_by_white_sky_if_dark(path));
        }
        let is_gltf = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"));
        if is_gltf {
            let imported = gltf::load(path)?;
            let mut desc = bare_model();
            desc.camera = imported.camera;
            overrides.apply(&mut desc);
            return Self::assembled(desc, path, overrides, imported.model, &[])
                .map(|s| s.lit_by_white_sky_if_dark(path))
                .map_err(|e| overrides.name_flags(e).in_file(path));
        }
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        let desc = parse_ron(&text, path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::from_desc_with(desc, path, base, overrides)
    }

    /// Validates a description. Relative OBJ paths are resolved against `base`;
    /// `source` names the scene in messages.
    pub fn from_desc(desc: SceneDesc, source: &Path, base: &Path) -> Result<Self> {
        Self::from_desc_with(desc, source, base, &Overrides::default())
    }

    /// [`Scene::from_desc`] with settings that replace the description's.
    pub fn from_desc_with(
        mut desc: SceneDesc,
        source: &Path,
        base: &Path,
        overrides: &Overrides,
    ) -> Result<Self> {
        overrides.apply(&mut desc);
        Self::checked(desc, source, base, overrides)
            .map_err(|e| overrides.name_flags(e).in_file(source))
    }

    fn checked(desc: SceneDesc, source: &Path, base: &Path, overrides: &Overrides) -> Result<Self> {
        let mut materials = Materials::checked(&desc.materials)?;
        // Only the scene file's own materials are in its units: an OBJ's MTL
        // `Ke`, appended below, stays W·sr⁻¹·m⁻².
        for m in &mut materials.list {
            m.emission *= desc.units.input_to_radiometric();
        }
        if desc.objects.is_empty() {
            return Err(Error::invalid(
                source.display().to_string(),
                "the scene has no objects",
            ));
        }
        let mut objects = Vec::new();
        let mut warnings = Vec::new();
        let mut object_groups = Vec::new();
        for o in &desc.objects {
            let made = object(o, base, &mut materials, &mut warnings)?;
            // An OBJ's groups are objects of their own; each takes the group.
            object_groups.extend(made.iter().map(|_| o.group.clone()));
            objects.extend(made);
        }
        let model = Model {
            materials: materials.list,
            objects,
            warnings,
            punctual_lights: Vec::new(),
            luminaires: desc
                .luminaires
                .iter()
                .enumerate()
                .map(|(i, l)| luminaire::checked(i, l, base))
                .collect::<Result<Vec<_>>>()?,
        };
        Self::assembled(desc, source, overrides, model, &object_groups)
    }

    /// The scene of a description's settings and camera over `model`'s
    /// objects; `object_groups` is the light group each object names (none
    /// past its end).
    fn assembled(
        desc: SceneDesc,
        source: &Path,
        overrides: &Overrides,
        model: Model,
        object_groups: &[Option<String>],
    ) -> Result<Self> {
        let scene_error = |message| Error::invalid(source.display().to_string(), message);
        let Model {
            materials,
            objects,
            warnings,
            punctual_lights,
            luminaires,
        } = model;
        let (min, max) = bounds(&objects).ok_or_else(|| scene_error("the scene has no faces"))?;
        let diagonal = (max - min).length();
        if !(diagonal.is_finite() && diagonal > 0.0) {
            return Err(scene_error("the scene's bounding box is empty or infinite"));
        }
        let camera = camera(desc.camera.as_ref(), overrides, min, max)?;
        let mut point_lights = desc
            .lights
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let mut light = PointLight::checked(i, l)?;
                light.intensity *= desc.units.input_to_radiometric();
                Ok(light)
            })
            .collect::<Result<Vec<_>>>()?;
        let grids = grids::checked(&desc.grids, &objects)?;
        point_lights.extend(luminaires);
        point_lights.extend(
            punctual_lights
                .iter()
                .filter_map(PunctualLight::as_point_light),
        );
        // The scene file's sky is in its units (cd/m² when photometric), as
        // its emitters are.
        let sky = desc
            .sky
            .as_ref()
            .map(Sky::checked)
            .transpose()?
            .map(|s| s.scaled(desc.units.input_to_radiometric()));
        let light_groups = light_groups_of(
            &desc,
            &materials,
            &objects,
            object_groups,
            point_lights.len(),
            sky.is_some(),
        )?;
        let element_size = settings::element_size(&desc.mesh, diagonal)?;
        let shading = Shading::checked(&desc.shading)?;
        let solver = SolverSettings::checked(&desc.solver, overrides.output, &shading)?;
        let mut meshing = Meshing::checked(&desc.mesh, diagonal, overrides.output, &shading)?;
        if meshing.mode == MeshingMode::Adaptive && solver.estimator != EstimatorKind::Vertex {
            if desc.mesh.meshing.is_none() {
                // Adaptive was only the output's default: the estimator
                // asked for is the user's word, so it keeps a uniform mesh.
                meshing.mode = MeshingMode::Uniform;
            } else {
                return Err(Error::invalid(
                    "solver.estimator",
                    "adaptive meshing (mesh.meshing Adaptive) re-gathers new vertices with the Vertex estimator: use it, or Uniform meshing (--meshing uniform)",
                ));
            }
        }
        Ok(Self {
            source: source.to_owned(),
            materials,
            objects,
            camera,
            element_size,
            meshing,
            solver,
            metering: MeteringSettings::checked(&desc.metering)?,
            shading,
            warnings,
            punctual_lights,
            point_lights,
            units: desc.units,
            grids,
            sky,
            light_groups,
        })
    }

    /// Whether anything lights the scene: a face with an emitting material, a
    /// point or spot light, or a sky.
    pub fn has_light(&self) -> bool {
        self.sky.is_some()
            || !self.point_lights.is_empty()
            || self
                .objects
                .iter()
                .flat_map(|o| &o.faces)
                .any(|f| self.materials[f.material].is_emitter())
    }

    /// A bare model (no scene file) in which nothing emits is lit by the
    /// white sky, so that any model renders (an ambient-occlusion-like bake),
    /// and a warning says so (`--strict` refuses it).
    fn lit_by_white_sky_if_dark(mut self, model: &Path) -> Self {
        if !self.has_light() {
            self.sky = Some(Sky::WHITE);
            self.warnings.push(ImportWarning {
                kind: WarningKind::NoLight,
                file: model.to_owned(),
                line: None,
                detail: "nothing in the model emits light (no emitting material, no point or spot light)".into(),
            });
        }
        self
    }

    /// Axis-aligned bounds of all faces, metres.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        bounds(&self.objects).expect("a validated scene has faces")
    }
}

/// The light groups of a scene: its materials' (the scene file's come first,
/// in name order), its objects', its point lights' (the file's `lights`, then
/// its `luminaires`, then any a model brings, which name none) and its sky's.
fn light_groups_of<'a>(
    desc: &'a SceneDesc,
    materials: &'a [Material],
    objects: &'a [SceneObject],
    object_groups: &'a [Option<String>],
    point_lights: usize,
    has_sky: bool,
) -> Result<LightGroups> {
    let file_materials: Vec<Option<&str>> = desc
        .materials
        .values()
        .map(|m| m.group.as_deref())
        .collect();
    let emitting_faces: Vec<Vec<usize>> = objects
        .iter()
        .map(|o| {
            o.faces
                .iter()
                .map(|f| f.material)
                .filter(|&m| materials[m].is_emitter())
                .collect()
        })
        .collect();
    let mut lights: Vec<(String, Option<&str>)> = desc
        .lights
        .iter()
        .enumerate()
        .map(|(i, l)| (format!("lights[{i}]"), l.group()))
        .chain(
            desc.luminaires
                .iter()
                .enumerate()
                .map(|(i, l)| (format!("luminaires[{i}]"), l.group.as_deref())),
        )
        .collect();
    while lights.len() < point_lights {
        lights.push((format!("light {}", lights.len()), None));
    }
    light_groups::LightGroups::resolved(&light_groups::GroupNames {
        materials: materials
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let group = file_materials.get(i).copied().flatten();
                (m.name.as_str(), m.is_emitter(), group)
            })
            .collect(),
        objects: objects
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let group = object_groups.get(i).and_then(|g| g.as_deref());
                (o.name.as_str(), !emitting_faces[i].is_empty(), group)
            })
            .collect(),
        point_lights: lights,
        sky: (has_sky, desc.sky_group.as_deref()),
        emitting_faces,
    })
}

/// A bare OBJ as a scene description: its MTL materials, default settings, no
/// camera (so a framing one).
fn bare_obj(path: &Path) -> SceneDesc {
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "model".into());
    SceneDesc {
        objects: vec![ObjectDesc {
            name,
            shape: ShapeDesc::Obj(path.to_string_lossy().into_owned()),
            transform: TransformDesc::default(),
            material: None,
            material_overrides: BTreeMap::new(),
            two_sided: false,
            group: None,
        }],
        ..bare_model()
    }
}

/// The description around a model file: no materials or objects of its own,
/// default settings, no camera.
fn bare_model() -> SceneDesc {
    SceneDesc {
        materials: BTreeMap::new(),
        objects: Vec::new(),
        camera: None,
        mesh: Default::default(),
        solver: Default::default(),
        metering: Default::default(),
        shading: Default::default(),
        lights: Vec::new(),
        units: Units::default(),
        grids: Vec::new(),
        sky: None,
        luminaires: Vec::new(),
        sky_group: None,
    }
}

/// The scene file's materials, checked, and the index of each name; OBJ
/// loading appends its MTL materials.
struct Materials {
    list: Vec<Material>,
    by_name: BTreeMap<String, usize>,
}

impl Materials {
    fn checked(descs: &BTreeMap<String, MaterialDesc>) -> Result<Self> {
        let mut list = Vec::new();
        let mut by_name = BTreeMap::new();
        for (name, m) in descs {
            by_name.insert(name.clone(), list.len());
            let mut material = Material::checked(name, m.reflectance, m.emission)?;
            material.two_sided = m.two_sided;
            list.push(material);
        }
        Ok(Self { list, by_name })
    }

    /// The index of the scene material `name`, which `who` refers to.
    fn index(&self, name: &str, who: &str) -> Result<usize> {
        self.by_name.get(name).copied().ok_or_else(|| {
            Error::invalid(
                who,
                format!(
                    "unknown material '{name}' (defined: {})",
                    self.by_name.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            )
        })
    }
}

/// The objects one scene-file object makes (several for an OBJ with groups),
/// in world space.
fn object(
    o: &ObjectDesc,
    base: &Path,
    materials: &mut Materials,
    warnings: &mut Vec<ImportWarning>,
) -> Result<Vec<SceneObject>> {
    let who = format!("object '{}'", o.name);
    let transform = transform_matrix(&o.transform, &who)?;
    let forced = o
        .material
        .as_deref()
        .map(|m| materials.index(m, &who))
        .transpose()?;
    let mut produced = match &o.shape {
        ShapeDesc::Obj(rel) => {
            let path = base.join(rel);
            let mut overrides = BTreeMap::new();
            for (mtl, scene_mat) in &o.material_overrides {
                overrides.insert(mtl.clone(), materials.index(scene_mat, &who)?);
            }
            obj::load(
                &path,
                &o.name,
                forced,
                &overrides,
                &mut materials.list,
                warnings,
            )?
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
                two_sided: false,
                mesh_name: None,
            }]
        }
    };
    for obj in &mut produced {
        to_world(obj, transform)?;
        obj.two_sided |= o.two_sided;
    }
    Ok(produced)
}

/// Moves an object's faces into world space, refusing non-finite coordinates
/// before and after.
fn to_world(obj: &mut SceneObject, transform: Mat4) -> Result<()> {
    for (i, f) in obj.faces.iter_mut().enumerate() {
        for v in &mut f.vertices {
            let problem = if !v.is_finite() {
                "vertex coordinate is NaN or infinite"
            } else {
                *v = transform.transform_point3(*v);
                if v.is_finite() {
                    continue;
                }
                "vertex coordinate overflows after the transform"
            };
            return Err(Error::invalid(
                format!("object '{}' face {}", obj.name, i + 1),
                problem,
            ));
        }
    }
    Ok(())
}

/// The scene file's camera with the command line's values in it; without one,
/// the 40° camera framing the scene's bounds (`min`, `max`), from which the
/// command line may move the eye, the target or the field of view.
fn camera(
    file: Option<&CameraDesc>,
    overrides: &Overrides,
    min: Vec3,
    max: Vec3,
) -> Result<Camera> {
    let mut desc = match file {
        Some(c) => c.clone(),
        None => {
            let width = overrides.width.unwrap_or(desc::DEFAULT_IMAGE_SIZE);
            let height = overrides.height.unwrap_or(desc::DEFAULT_IMAGE_SIZE);
            let framing = Camera::framing(min, max, width, height)?;
            if !overrides.moves_camera() {
                return Ok(framing);
            }
            CameraDesc {
                eye: framing.eye.into(),
                target: (0.5 * (min + max)).into(),
                up: Vec3::Y.into(),
                fov_y_degrees: framing.fov_y_degrees,
                width,
                height,
            }
        }
    };
    overrides.apply_to_camera(&mut desc);
    Camera::look_at(
        desc.eye.into(),
        desc.target.into(),
        desc.up.into(),
        desc.fov_y_degrees,
        desc.width,
        desc.height,
    )
}

/// Parses RON text, mapping errors to file:line:column.
pub fn parse_ron(text: &str, path: &Path) -> Result<SceneDesc> {
    parse_ron_as(text, path)
}

/// Parses RON text into any description type (a scene, a camera path) with
/// the scene file's extensions, mapping errors to file:line:column.
pub fn parse_ron_as<T: serde::de::DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    // A UTF-8 byte-order mark (Windows editors write one) is no RON token.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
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
        assert!((s.element_size - 2f32.sqrt() / 30.0).abs() < 1e-6);
        assert_eq!(s.metering.grid, [10, 10]);
    }

    /// Unset, the meshing and the source cells are the output's: a coarse
    /// uniform solve where the output computes the direct light itself, an
    /// adaptive one with the light's full cells where it shows the vertices;
    /// a setting the file or a flag names wins over both.
    #[test]
    fn the_output_picks_the_meshing_and_cells_the_scene_leaves_unset() {
        let load = |text: &str, overrides: Overrides| {
            let desc = parse_ron(text, Path::new("t.ron")).unwrap();
            Scene::from_desc_with(desc, Path::new("t.ron"), Path::new("."), &overrides).unwrap()
        };
        let of = |output: Output| {
            let s = load(
                QUAD,
                Overrides {
                    output,
                    ..Default::default()
                },
            );
            (
                s.meshing.mode,
                s.meshing.named,
                s.solver.shooter_cells,
                s.solver.full_cells_share,
            )
        };
        use MeshingMode::{Adaptive, Uniform};
        assert_eq!(of(Output::View), (Uniform, false, 32, 0.1));
        assert_eq!(of(Output::Points), (Uniform, false, 32, 0.1));
        assert_eq!(of(Output::GatheredPoints), (Uniform, false, 32, 0.1));
        assert_eq!(of(Output::Vertices), (Adaptive, false, 64, 0.0));
        // The shading decides for views and points.
        let interpolated = QUAD.replace(
            "objects:",
            "shading: (view: Interpolated, points: Interpolated), objects:",
        );
        for output in [Output::View, Output::Points] {
            let s = load(
                &interpolated,
                Overrides {
                    output,
                    ..Default::default()
                },
            );
            assert_eq!(
                (
                    s.meshing.mode,
                    s.solver.shooter_cells,
                    s.solver.full_cells_share
                ),
                (Adaptive, 64, 0.0)
            );
        }
        let gathered = load(
            &interpolated,
            Overrides {
                output: Output::GatheredPoints,
                ..Default::default()
            },
        );
        assert_eq!(gathered.meshing.mode, Uniform);
        // Named in the file, or by a flag, the setting is kept.
        let named = QUAD.replace(
            "objects:",
            "mesh: (meshing: Uniform), solver: (shooter_cells: 16, full_cells_share: 0.2), objects:",
        );
        let s = load(
            &named,
            Overrides {
                output: Output::Vertices,
                ..Default::default()
            },
        );
        assert_eq!(
            (
                s.meshing.mode,
                s.meshing.named,
                s.solver.shooter_cells,
                s.solver.full_cells_share
            ),
            (Uniform, true, 16, 0.2)
        );
        let s = load(
            QUAD,
            Overrides {
                meshing: Some(Adaptive),
                shooter_cells: Some(8),
                ..Default::default()
            },
        );
        assert_eq!((s.meshing.mode, s.solver.shooter_cells), (Adaptive, 8));
        // A Shooting estimator keeps the uniform mesh adaptive meshing can't
        // take, where adaptive was only the output's default.
        let s = load(
            QUAD,
            Overrides {
                output: Output::Vertices,
                estimator: Some(EstimatorKind::Shooting),
                ..Default::default()
            },
        );
        assert_eq!(s.meshing.mode, Uniform);
    }

    /// A scene file saved with a UTF-8 byte-order mark (Windows editors
    /// write one) reads as without it; its error lines stay the file's.
    #[test]
    fn a_byte_order_mark_is_no_token() {
        let s = parse(&format!("\u{feff}{QUAD}")).unwrap();
        assert_eq!(s.objects[0].faces.len(), 1);
        match parse("\u{feff}(\n objects: [],\n colour: 3,\n)") {
            Err(Error::SceneSyntax { line, .. }) => assert_eq!(line, 3),
            other => panic!("expected a syntax error, got {other:?}"),
        }
    }

    #[test]
    fn two_sided_is_read_from_materials_and_objects() {
        let s = parse(QUAD).unwrap();
        assert!(!s.objects[0].face_is_two_sided(0, &s.materials));
        let on_material =
            parse(&QUAD.replace("(0.5, 0.5, 0.5))", "(0.5, 0.5, 0.5), two_sided: true)")).unwrap();
        assert!(on_material.materials[0].two_sided);
        assert!(on_material.objects[0].face_is_two_sided(0, &on_material.materials));
        let on_object =
            parse(&QUAD.replace("material: \"grey\"", "material: \"grey\", two_sided: true"))
                .unwrap();
        assert!(!on_object.materials[0].two_sided);
        assert!(on_object.objects[0].two_sided);
        assert!(on_object.objects[0].face_is_two_sided(0, &on_object.materials));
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

    fn with(overrides: Overrides) -> Result<Scene> {
        let desc = parse_ron(QUAD, Path::new("t.ron"))?;
        Scene::from_desc_with(desc, Path::new("t.ron"), Path::new("."), &overrides)
    }

    #[test]
    fn a_bad_override_is_named_by_setting_and_flag() {
        let err = with(Overrides {
            residual: Some(2.0),
            ..Default::default()
        })
        .unwrap_err()
        .to_string();
        assert_eq!(
            err,
            "t.ron: solver.residual (--residual): 2 must be in (0, 1)"
        );
        let o = Overrides::default;
        for (overrides, named) in [
            (
                Overrides {
                    element_size: Some(-1.0),
                    ..o()
                },
                "mesh.element_size (--element-size)",
            ),
            (
                Overrides {
                    mesh_tolerance: Some(0.0),
                    ..o()
                },
                "mesh.tolerance (--mesh-tolerance)",
            ),
            (
                Overrides {
                    min_element_size: Some(f32::NAN),
                    ..o()
                },
                "mesh.min_element_size (--min-element-size)",
            ),
            (
                Overrides {
                    max_elements: Some(0),
                    ..o()
                },
                "mesh.max_elements (--max-elements)",
            ),
            (
                Overrides {
                    shooting_rays: Some(0),
                    ..o()
                },
                "solver.shooting_rays (--shooting-rays)",
            ),
            (
                Overrides {
                    sky_rays: Some(0),
                    ..o()
                },
                "solver.sky_rays (--sky-rays)",
            ),
            (
                Overrides {
                    estimator: Some(EstimatorKind::Shooting),
                    meshing: Some(MeshingMode::Adaptive),
                    ..o()
                },
                "solver.estimator (--estimator)",
            ),
            (
                Overrides {
                    shooter_cells: Some(0),
                    ..o()
                },
                "solver.shooter_cells (--shooter-cells)",
            ),
            (
                Overrides {
                    metering: Some(MeteringMode::Fixed(-1.0)),
                    ..o()
                },
                "metering.mode (--metering)",
            ),
            (
                Overrides {
                    width: Some(0),
                    ..o()
                },
                "camera (--width)",
            ),
            (
                Overrides {
                    fov_y_degrees: Some(180.0),
                    ..o()
                },
                "camera (--fov)",
            ),
            (
                Overrides {
                    eye: Some([1.0; 3]),
                    target: Some([1.0; 3]),
                    ..o()
                },
                "camera (--eye, --target)",
            ),
        ] {
            let err = with(overrides.clone()).unwrap_err().to_string();
            assert!(
                err.starts_with(&format!("t.ron: {named}: ")),
                "{overrides:?}: {err}"
            );
        }
        // The same value from the file names only the setting.
        let text = QUAD.replace("objects:", "solver: (residual: 2), objects:");
        let err = parse(&text).unwrap_err().to_string();
        assert!(err.starts_with("t.ron: solver.residual: 2"), "{err}");
    }

    #[test]
    fn solver_overrides_replace_the_files_source_rule_cells_and_fill() {
        let s = with(Overrides {
            shooter_cells: Some(48),
            source_radiosity: Some(SourceRadiosity::Projected),
            fill_hidden: Some(true),
            ..Default::default()
        })
        .unwrap();
        assert_eq!(
            (
                s.solver.shooter_cells,
                s.solver.source_radiosity,
                s.solver.fill_hidden
            ),
            (48, SourceRadiosity::Projected, true)
        );
        // None keeps the file's (here the defaults, for a view).
        let s = with(Overrides::default()).unwrap();
        assert_eq!(
            (
                s.solver.shooter_cells,
                s.solver.source_radiosity,
                s.solver.fill_hidden
            ),
            (32, SourceRadiosity::Projected, false)
        );
    }

    #[test]
    fn overrides_replace_the_file_and_the_framing_camera() {
        let s = with(Overrides {
            element_size: Some(0.5),
            meshing: Some(MeshingMode::Uniform),
            seed: Some(7),
            width: Some(64),
            height: Some(32),
            ..Default::default()
        })
        .unwrap();
        assert_eq!(
            (s.element_size, s.meshing.mode, s.solver.seed),
            (0.5, MeshingMode::Uniform, 7)
        );
        let framing = Camera::framing(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), 64, 32).unwrap();
        assert_eq!(s.camera, framing);
        // Without a camera in the file, a moved eye keeps the framing's target.
        let s = with(Overrides {
            eye: Some([0.5, 0.5, 3.0]),
            fov_y_degrees: Some(30.0),
            ..Default::default()
        })
        .unwrap();
        assert_eq!(s.camera.eye, Vec3::new(0.5, 0.5, 3.0));
        assert_eq!(s.camera.fov_y_degrees, 30.0);
        assert!((s.camera.forward - Vec3::NEG_Z).length() < 1e-6);
    }

    /// A room of every kind of light, each naming a group or not.
    const GROUPED: &str = r#"(
        materials: {
            "grey": (reflectance: (0.5, 0.5, 0.5)),
            "panel": (reflectance: (0.5, 0.5, 0.5), emission: (1, 1, 1), group: "ceiling"),
            "strip": (reflectance: (0.5, 0.5, 0.5), emission: (1, 1, 1)),
        },
        objects: [
            (name: "room", shape: Box(min: (0,0,0), max: (4,3,4), inward: true), material: "grey"),
            (name: "panel", shape: Quad([(1,2.9,1), (2,2.9,1), (2,2.9,2), (1,2.9,2)]), material: "panel"),
            (name: "desk lamp", shape: Quad([(3,1,1), (3.5,1,1), (3.5,1,1.5), (3,1,1.5)]), material: "panel", group: "desk"),
            (name: "strip", shape: Quad([(0,1,1), (0.5,1,1), (0.5,1,1.5), (0,1,1.5)]), material: "strip"),
        ],
        lights: [
            Point(position: (2, 2, 2), intensity: (1, 1, 1), group: "desk"),
            Spot(position: (1, 2, 1), direction: (0, -1, 0), intensity: (1, 1, 1),
                 inner_angle_degrees: 10, outer_angle_degrees: 20),
        ],
        sky: Uniform((1, 1, 1)),
        sky_group: "daylight",
    )"#;

    #[test]
    fn every_light_is_in_its_group_the_objects_before_the_materials() {
        let s = parse(GROUPED).unwrap();
        let g = &s.light_groups;
        assert_eq!(g.names, ["ceiling", "daylight", "default", "desk"]);
        let object = |name: &str| s.objects.iter().position(|o| o.name == name).unwrap() as u32;
        let material = |name: &str| s.materials.iter().position(|m| m.name == name).unwrap() as u32;
        let name = |i: u32| g.names[i as usize].as_str();
        assert_eq!(name(g.face(object("panel"), material("panel"))), "ceiling");
        assert_eq!(name(g.face(object("desk lamp"), material("panel"))), "desk");
        assert_eq!(name(g.face(object("strip"), material("strip"))), "default");
        assert_eq!(name(g.point_light(0)), "desk");
        assert_eq!(name(g.point_light(1)), "default");
        assert_eq!(name(g.sky()), "daylight");
        // Without any group, one: the default.
        assert_eq!(
            parse(
                QUAD.replace("(0.5, 0.5, 0.5))", "(0.5, 0.5, 0.5), emission: (1, 1, 1))")
                    .as_str()
            )
            .unwrap()
            .light_groups
            .names,
            [DEFAULT_GROUP]
        );
    }

    #[test]
    fn bad_groups_are_refused_naming_what_names_them() {
        let cases = [
            (
                GROUPED.replace("group: \"desk\")", "group: \"a=b\")"),
                "t.ron: object 'desk lamp': group name 'a=b'",
            ),
            (
                GROUPED.replace("group: \"ceiling\"", "group: \"\""),
                "t.ron: material 'panel': group name '' is empty",
            ),
            (
                GROUPED.replace("(1, 1, 1), group: \"desk\")", "(1, 1, 1), group: \"x,y\")"),
                "t.ron: lights[0]: group name 'x,y'",
            ),
            (
                GROUPED.replace("sky_group: \"daylight\"", "sky_group: \" sun\""),
                "t.ron: sky_group: group name ' sun'",
            ),
            (
                GROUPED.replace(
                    "material: \"grey\")",
                    "material: \"grey\", group: \"walls\")",
                ),
                "t.ron: object 'room': group 'walls': none of the object's faces emits",
            ),
            (
                GROUPED.replace(
                    "\"grey\": (reflectance: (0.5, 0.5, 0.5))",
                    "\"grey\": (reflectance: (0.5, 0.5, 0.5), group: \"walls\")",
                ),
                "t.ron: material 'grey': group 'walls': the material emits nothing",
            ),
            (
                GROUPED.replace("sky: Uniform((1, 1, 1)),", ""),
                "t.ron: sky_group: group 'daylight' for a sky the scene does not have",
            ),
        ];
        for (text, says) in &cases {
            assert_ne!(text, GROUPED, "{says}");
            let err = parse(text).unwrap_err().to_string();
            assert!(err.starts_with(says), "{err}");
        }
        assert_eq!(cases.len(), 7);
    }

    /// `units: Photometric` divides the scene file's emission (cd/m²),
    /// intensity (cd) and sky radiance (cd/m²) by 683 per channel; radiometric leaves them. Tolerance:
    /// one f32 rounding of 1/683 and one of the product, 2.4e-7 relative.
    #[test]
    fn photometric_emitters_are_divided_by_683() {
        let text = |units: &str| {
            format!(
                r#"(
                units: {units},
                materials: {{ "lamp": (reflectance: (0.5, 0.5, 0.5), emission: (683, 1366, 0)) }},
                objects: [ (name: "q", shape: Quad([(0,0,0), (1,0,0), (1,1,0), (0,1,0)]), material: "lamp") ],
                lights: [Point(position: (0, 0, 1), intensity: (6830, 0, 341.5))],
                sky: CieOvercast((1366, 683, 0)),
            )"#
            )
        };
        let s = parse(&text("Photometric")).unwrap();
        assert_eq!(s.units, Units::Photometric);
        let close =
            |a: Vec3, b: Vec3| ((a - b) / b.max(Vec3::splat(1e-30))).abs().max_element() < 2.4e-7;
        assert!(
            close(s.materials[0].emission, Vec3::new(1.0, 2.0, 0.0)),
            "{}",
            s.materials[0].emission
        );
        assert!(close(
            s.point_lights[0].intensity,
            Vec3::new(10.0, 0.0, 0.5)
        ));
        assert!(close(
            s.sky.unwrap().max_radiance(),
            Vec3::new(2.0, 1.0, 0.0)
        ));
        let r = parse(&text("Radiometric")).unwrap();
        assert_eq!(r.sky, Some(Sky::CieOvercast(Vec3::new(1366.0, 683.0, 0.0))));
        assert_eq!(r.materials[0].emission, Vec3::new(683.0, 1366.0, 0.0));
        assert_eq!(r.point_lights[0].intensity, Vec3::new(6830.0, 0.0, 341.5));
        // The default is radiometric.
        assert_eq!(parse(QUAD).unwrap().units, Units::Radiometric);
    }
}
