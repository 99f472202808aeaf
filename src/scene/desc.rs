//! The scene file as written: plain serde structs that mirror the RON text.
//!
//! Nothing here is validated beyond its type; [`crate::scene::Scene::from_desc`]
//! turns a [`SceneDesc`] into a checked [`crate::scene::Scene`] (the settings
//! through [`super::settings`], whose enums these structs share). Every struct denies
//! unknown fields, so a misspelt setting is an error rather than silently ignored.
//! `docs/scene-format.md` documents every field with its unit and default.

use super::grids::GridDesc;
use super::settings::{
    Clip, EstimatorKind, Facing, FarFieldRule, GatherSettings, MeshingMode, MeterScalar,
    MeterStatistic, MeteringMode, PointShading, SourceRadiosity, ViewShading,
};
use crate::units::Units;
use serde::Deserialize;
use std::collections::BTreeMap;

/// A whole scene file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    /// Named materials that objects refer to.
    #[serde(default)]
    pub materials: BTreeMap<String, MaterialDesc>,
    /// The geometry.
    pub objects: Vec<ObjectDesc>,
    /// The view; when absent, a camera framing the scene's bounding box.
    #[serde(default)]
    pub camera: Option<CameraDesc>,
    /// How surfaces are cut into elements.
    #[serde(default)]
    pub mesh: MeshDesc,
    /// Progressive refinement settings.
    #[serde(default)]
    pub solver: SolverDesc,
    /// Incident light metering settings.
    #[serde(default)]
    pub metering: MeteringDesc,
    /// How views and probe points read the solution.
    #[serde(default)]
    pub shading: ShadingDesc,
    /// Point and spot lights (besides emitting materials).
    #[serde(default)]
    pub lights: Vec<LightDesc>,
    /// The units of the materials' emission and the lights' intensity, and
    /// of the reported results (default radiometric).
    #[serde(default)]
    pub units: Units,
    /// Calculation grids: points where illuminance is read and summarised.
    #[serde(default)]
    pub grids: Vec<GridDesc>,
    /// Light from outside the model, through its openings (see
    /// [`crate::scene::Sky`]).
    #[serde(default)]
    pub sky: Option<SkyDesc>,
    /// Luminaires from photometric files (IES LM-63, EULUMDAT).
    #[serde(default)]
    pub luminaires: Vec<LuminaireDesc>,
    /// The light group of the sky ([`crate::scene::LightGroups`]; default
    /// [`crate::scene::DEFAULT_GROUP`]).
    #[serde(default)]
    pub sky_group: Option<String>,
}

/// The sky: radiance from every direction in which a ray meets no surface.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SkyDesc {
    /// The same radiance from the whole sphere, W·sr⁻¹·m⁻² per RGB channel.
    Uniform([f32; 3]),
    /// The CIE standard overcast sky of this zenith radiance, W·sr⁻¹·m⁻² per
    /// RGB channel: L(θ) = Lz·(1 + 2 cos θ)/3 above the horizon, 0 below.
    CieOvercast([f32; 3]),
}

/// A luminaire: a photometric file placed in the scene
/// (see [`crate::scene::Luminaire`] for the frame and units).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LuminaireDesc {
    /// The `.ies` or `.ldt` file, relative to the scene file.
    pub file: String,
    /// The photometric centre, metres.
    pub position: [f32; 3],
    /// The direction of nadir (γ = 0), any length > 0. Default straight down.
    #[serde(default = "straight_down")]
    pub aim: [f32; 3],
    /// Turn about the aim of the C = 0 plane, degrees, counter-clockwise
    /// seen from behind the luminaire.
    #[serde(default)]
    pub rotation_degrees: f32,
    /// Multiplies every intensity (and so the lumens), ≥ 0.
    #[serde(default = "one")]
    pub multiplier: f32,
    /// Colour filter per RGB channel, ≥ 0; (1, 1, 1) keeps the lumens.
    #[serde(default = "white")]
    pub color: [f32; 3],
    /// The light group it switches with (default
    /// [`crate::scene::DEFAULT_GROUP`]).
    #[serde(default)]
    pub group: Option<String>,
}

fn straight_down() -> [f32; 3] {
    [0.0, -1.0, 0.0]
}

fn white() -> [f32; 3] {
    [1.0; 3]
}

/// A point or spot light (see [`crate::scene::PointLight`] for the falloff).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum LightDesc {
    /// Light from a point, the same in every direction.
    Point {
        /// Position, metres.
        position: [f32; 3],
        /// Radiant intensity per RGB channel, W·sr⁻¹, ≥ 0.
        intensity: [f32; 3],
        /// The light group it switches with.
        #[serde(default)]
        group: Option<String>,
    },
    /// A cone of light with a smooth edge.
    Spot {
        /// Position, metres.
        position: [f32; 3],
        /// The axis the spot points along (any length > 0).
        direction: [f32; 3],
        /// Radiant intensity on the axis per RGB channel, W·sr⁻¹, ≥ 0.
        intensity: [f32; 3],
        /// Half-angle of full intensity, degrees, in (0, outer].
        inner_angle_degrees: f32,
        /// Half-angle beyond which there is no light, degrees, in [inner, 90].
        outer_angle_degrees: f32,
        /// The light group it switches with.
        #[serde(default)]
        group: Option<String>,
    },
}

impl LightDesc {
    /// The light group it names, if any.
    pub fn group(&self) -> Option<&str> {
        match self {
            LightDesc::Point { group, .. } | LightDesc::Spot { group, .. } => group.as_deref(),
        }
    }
}

/// A Lambertian material.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialDesc {
    /// Diffuse reflectance per RGB channel, each in [0, 1).
    pub reflectance: [f32; 3],
    /// Emitted radiance Le per RGB channel, W·sr⁻¹·m⁻², ≥ 0.
    #[serde(default)]
    pub emission: [f32; 3],
    /// Both faces receive and shoot (paper, leaves, sheets): every face made
    /// of it is meshed twice, back to back (see [`crate::mesh::Side`]).
    #[serde(default)]
    pub two_sided: bool,
    /// The light group its emission switches with (only for an emitting
    /// material; an object's `group` wins over it).
    #[serde(default)]
    pub group: Option<String>,
}

/// One object: a shape, a transform and its materials.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectDesc {
    /// Name used in messages and reports.
    pub name: String,
    /// The geometry.
    pub shape: ShapeDesc,
    /// Object-to-world transform: scale, then rotate, then translate.
    #[serde(default)]
    pub transform: TransformDesc,
    /// Material of every face (built-in shapes need one; for an OBJ it replaces
    /// the MTL materials).
    #[serde(default)]
    pub material: Option<String>,
    /// For OBJ shapes: MTL material name → scene material name.
    #[serde(default)]
    pub material_overrides: BTreeMap<String, String>,
    /// Every face of the object is two-sided, whatever its material says.
    #[serde(default)]
    pub two_sided: bool,
    /// The light group of the object's emitting faces, whatever their
    /// materials' `group` says.
    #[serde(default)]
    pub group: Option<String>,
}

/// Geometry sources.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ShapeDesc {
    /// A Wavefront OBJ file, path relative to the scene file.
    Obj(String),
    /// One planar quadrilateral; the front side is the one from which the corners
    /// run counter-clockwise (right-handed normal).
    Quad(Vec<[f32; 3]>),
    /// One planar polygon, counter-clockwise seen from its front.
    Polygon(Vec<[f32; 3]>),
    /// An axis-aligned box between two corners. `inward: true` makes the faces
    /// front-facing towards the inside (a room); otherwise towards the outside
    /// (a block).
    Box {
        /// Minimum corner.
        min: [f32; 3],
        /// Maximum corner.
        max: [f32; 3],
        /// Whether the faces look inwards.
        #[serde(default)]
        inward: bool,
    },
}

/// Object-to-world transform.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformDesc {
    /// Uniform scale factor (e.g. 0.001 for millimetre data).
    #[serde(default = "one")]
    pub scale: f32,
    /// Rotation about x, then y, then z, in degrees.
    #[serde(default)]
    pub rotate_degrees: [f32; 3],
    /// Translation in metres, applied last.
    #[serde(default)]
    pub translate: [f32; 3],
}

impl Default for TransformDesc {
    fn default() -> Self {
        Self {
            scale: 1.0,
            rotate_degrees: [0.0; 3],
            translate: [0.0; 3],
        }
    }
}

fn one() -> f32 {
    1.0
}

/// A pinhole camera.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    /// Eye position, metres.
    pub eye: [f32; 3],
    /// Point looked at, metres.
    pub target: [f32; 3],
    /// Up direction (need not be unit or orthogonal to the view direction).
    #[serde(default = "y_up")]
    pub up: [f32; 3],
    /// Vertical field of view, degrees, in (0, 180).
    pub fov_y_degrees: f32,
    /// Image width, pixels.
    #[serde(default = "default_size")]
    pub width: u32,
    /// Image height, pixels.
    #[serde(default = "default_size")]
    pub height: u32,
}

fn y_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}

fn default_size() -> u32 {
    DEFAULT_IMAGE_SIZE
}

/// Image width and height when the scene file gives none, pixels.
pub const DEFAULT_IMAGE_SIZE: u32 = 512;

/// Meshing settings.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshDesc {
    /// Target element edge length, metres: the uniform size, or the adaptive
    /// starting size. Default: the scene's bounding-box diagonal / 30.
    #[serde(default)]
    pub element_size: Option<f32>,
    /// Uniform elements, or elements refined where the light changes.
    /// Default: what the output needs ([`crate::scene::Output::meshing`]):
    /// uniform where it computes the direct light itself, adaptive where it
    /// shows the vertices' values.
    #[serde(default)]
    pub meshing: Option<MeshingMode>,
    /// Adaptive: an element is split when the reflected light ρE at a node its
    /// split would add differs from what it interpolates there by more than
    /// this fraction of the scene's mean irradiance (luminance), or a shadow
    /// edge across it makes a step that large (docs/meshing.md).
    #[serde(default)]
    pub tolerance: Option<f32>,
    /// Adaptive: no element edge is split below this length, metres. Default:
    /// the scene's diagonal / 400.
    #[serde(default)]
    pub min_element_size: Option<f32>,
    /// Adaptive: refinement stops before the mesh has more elements than this.
    /// Default: 16 × the starting element count, at least 20 000.
    #[serde(default)]
    pub max_elements: Option<usize>,
}

/// Progressive refinement settings.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverDesc {
    /// Stop when the unshot power is below this fraction of the emitted power
    /// (default 0.001; the ambient term stands for the rest).
    #[serde(default = "default_residual")]
    pub residual: f64,
    /// Stop after this many shots even if the residual is not reached.
    #[serde(default = "default_max_shots")]
    pub max_shots: usize,
    /// Source cells (shadow-ray targets) per shot, before near-field
    /// subdivision. Default: what the output needs
    /// ([`crate::scene::Output::shooter_cells`]): 64 where it shows the
    /// vertices' values, 32 where it computes the direct light itself.
    #[serde(default)]
    pub shooter_cells: Option<usize>,
    /// Importance per shot: a reflector shot whose unshot power P is below
    /// this share of the emitted power Φ casts `shooter_cells`·√(P / (share·Φ))
    /// source cells, at least 4, instead of all of them; 0 gives every shot
    /// all its cells. An emitter's emission shot always has all of them.
    /// Default: what the output needs
    /// ([`crate::scene::Output::full_cells_share`]): 0 where it shows the
    /// vertices' values, 0.1 where it computes the direct light itself.
    #[serde(default)]
    pub full_cells_share: Option<f64>,
    /// Rule for far source cells.
    #[serde(default)]
    pub far_field: FarFieldRule,
    /// What unshot radiosity a source sample carries.
    #[serde(default)]
    pub source_radiosity: SourceRadiosity,
    /// Add the ambient term (the estimated effect of unshot power) to what is
    /// displayed and metered.
    #[serde(default = "yes")]
    pub ambient: bool,
    /// Seed of every random choice (sample jitter).
    #[serde(default)]
    pub seed: u64,
    /// Overshooting (Gortler, Cohen & Slusallek; Feda & Purgathofer): each shot
    /// also sends the shooter's estimated share of the ambient light, leaving
    /// it a negative unshot that later shots correct.
    #[serde(default)]
    pub overshoot: bool,
    /// Form-factor estimator (default `Vertex`).
    #[serde(default)]
    pub estimator: EstimatorKind,
    /// Rays per shot of the `Shooting` estimator (default 65536).
    #[serde(default = "default_shooting_rays")]
    pub shooting_rays: usize,
    /// Reflector shots cast shadow rays from every `visibility_stride`-th node
    /// of each base grid and let the vertices between take the visibility
    /// their four coarse corners agree on (1: every vertex casts its own).
    #[serde(default = "default_visibility_stride")]
    pub visibility_stride: u32,
    /// Receivers a surface covers from every side take their visible
    /// neighbours' values in the solution shown, and with `Projected`
    /// source radiosity in what the shots read (`solve::hidden`). Off by
    /// default: a vertex on a partition's foot, hidden, takes the lit side's
    /// light across it, and the floor shoots it into the dark room
    /// (docs/performance.md, "Defaults by output").
    #[serde(default)]
    pub fill_hidden: bool,
    /// Rays per receiver for the sky's direct light (stratified, rounded up
    /// to a square number).
    #[serde(default = "default_sky_rays")]
    pub sky_rays: usize,
}

fn default_sky_rays() -> usize {
    256
}

fn default_visibility_stride() -> u32 {
    1
}

fn default_shooting_rays() -> usize {
    65_536
}

fn default_residual() -> f64 {
    1e-3
}
fn default_max_shots() -> usize {
    10_000
}
fn yes() -> bool {
    true
}

impl Default for SolverDesc {
    fn default() -> Self {
        Self {
            residual: default_residual(),
            max_shots: default_max_shots(),
            shooter_cells: None,
            full_cells_share: None,
            far_field: FarFieldRule::default(),
            source_radiosity: SourceRadiosity::default(),
            ambient: true,
            seed: 0,
            overshoot: false,
            estimator: EstimatorKind::default(),
            shooting_rays: default_shooting_rays(),
            visibility_stride: default_visibility_stride(),
            fill_hidden: false,
            sky_rays: default_sky_rays(),
        }
    }
}

/// A hand-placed diffusor.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiffusorDesc {
    /// Position, metres: on (or within a few millimetres of) a surface when
    /// `normal` is given, anywhere when `facing` is.
    pub position: [f32; 3],
    /// Normal of the white diffusing surface, for a diffusor on a surface.
    #[serde(default)]
    pub normal: Option<[f32; 3]>,
    /// Orientation of a diffusor in free space (measured by a final gather).
    #[serde(default)]
    pub facing: Option<Facing>,
}

/// Incident light metering settings.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeteringDesc {
    /// Automatic diffusor grid on the image plane, columns × rows.
    #[serde(default = "default_grid")]
    pub grid: [u32; 2],
    /// Jitter seed of the automatic grid: each cell's ray passes through a
    /// random point of the cell instead of its centre.
    #[serde(default)]
    pub jitter: Option<u64>,
    /// Exposure bias c: the display value is clip(c·m·L).
    #[serde(default = "one")]
    pub exposure_bias: f32,
    /// Scalar of the RGB irradiance used for the median.
    #[serde(default)]
    pub scalar: MeterScalar,
    /// Hand-placed diffusors; when given they replace the automatic grid.
    #[serde(default)]
    pub diffusors: Option<Vec<DiffusorDesc>>,
    /// Measure each diffusor by a final gather (the thesis's metering patches)
    /// instead of reading the interpolated solution.
    #[serde(default)]
    pub gather: Option<GatherSettings>,
    /// Incident metering (default) or a reflected-light baseline to compare.
    #[serde(default)]
    pub mode: MeteringMode,
    /// The statistic of the diffusors' scalars that sets m.
    #[serde(default)]
    pub statistic: MeterStatistic,
    /// Spot metering: the automatic grid covers only this image rectangle,
    /// (left, top, right, bottom) as fractions of the image.
    #[serde(default)]
    pub region: Option<[f32; 4]>,
    /// Subject metering: only automatic diffusors on these named objects count.
    #[serde(default)]
    pub objects: Option<Vec<String>>,
    /// How display values above 1 are clipped.
    #[serde(default)]
    pub clip: Clip,
}

fn default_grid() -> [u32; 2] {
    [10, 10]
}

impl Default for MeteringDesc {
    fn default() -> Self {
        Self {
            grid: default_grid(),
            jitter: None,
            exposure_bias: 1.0,
            scalar: MeterScalar::default(),
            diffusors: None,
            gather: None,
            mode: Default::default(),
            statistic: Default::default(),
            region: None,
            objects: None,
            clip: Default::default(),
        }
    }
}

/// How the solution is read where it is shown (`shading`).
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShadingDesc {
    /// How `render` shades its pixels.
    #[serde(default)]
    pub view: ViewShading,
    /// How `probe` reads its points.
    #[serde(default)]
    pub points: PointShading,
}
