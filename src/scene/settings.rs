//! The scene's settings as the stages read them: validated, defaults resolved.
//!
//! The scene file's `mesh`, `solver`, `metering` and `shading` sections
//! ([`super::desc`]) are checked here, once, into [`Meshing`],
//! [`SolverSettings`], [`MeteringSettings`] and [`Shading`]; every range
//! check of a setting lives in this file. The enums are shared by the
//! description (they parse from RON by their variant names) and the command
//! line (they parse as `clap::ValueEnum`s, in kebab case), so that a setting
//! has one type wherever it is written.
//!
//! Every error names the setting as the scene file spells it (`solver.residual`);
//! [`super::Overrides`] adds the flag when a command-line value was at fault.

use super::desc::{DiffusorDesc, MeshDesc, MeteringDesc, ShadingDesc, SolverDesc};
use crate::error::{Error, Result};
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Hard limit on the number of elements, to turn an absurd `element_size` into a
/// clear error instead of an out-of-memory kill.
pub const MAX_ELEMENTS: usize = 20_000_000;

/// How surfaces are cut into elements. A scene that names neither gets the
/// one its output needs ([`Output::meshing`]).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq, clap::ValueEnum)]
pub enum MeshingMode {
    /// A regular grid of `element_size` on every piece. The default where the
    /// output computes the direct light itself (views shaded `PixelDirect` or
    /// `PixelGather`, gathered points): the solve then serves only the smooth
    /// indirect light.
    Uniform,
    /// Start at `element_size`; split elements where the solution departs from
    /// what they interpolate (docs/meshing.md). The default where the
    /// solution's own vertex values are shown (exported meshes, interpolated
    /// views and points): on docs/meshing.md's chart it reaches the finest
    /// uniform mesh's error with a fifth of its elements or fewer.
    Adaptive,
}

/// What a command shows of the solution. It picks the meshing of a scene
/// whose `mesh.meshing` is unset: the best time to a given error differs
/// between an output that computes its direct light itself, where a coarse
/// uniform solve serves (docs/performance.md, "Defaults by output"), and one
/// that shows the vertices' values, where the mesh must resolve the shadows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Output {
    /// An image shaded as `shading.view` says (`render`; also what a library
    /// caller that names no output gets).
    #[default]
    View,
    /// Points read as `shading.points` says (`probe`).
    Points,
    /// Points read by a final gather whatever the scene says (`grid`).
    GatheredPoints,
    /// The vertices' own values (`solve --export`).
    Vertices,
}

impl Output {
    /// Whether this output, under `shading`, shows the solution's vertex
    /// values (rather than computing the direct light itself).
    pub fn shows_vertex_values(self, shading: &Shading) -> bool {
        match self {
            Output::View => shading.view == ViewShading::Interpolated,
            Output::Points => shading.points == PointShading::Interpolated,
            Output::GatheredPoints => false,
            Output::Vertices => true,
        }
    }

    /// The meshing a scene that names none gets for this output under
    /// `shading`: adaptive where the vertices' values are shown.
    pub fn meshing(self, shading: &Shading) -> MeshingMode {
        if self.shows_vertex_values(shading) {
            MeshingMode::Adaptive
        } else {
            MeshingMode::Uniform
        }
    }

    /// The source cells per shot a scene that names none gets for this
    /// output under `shading`: where the vertices' values are shown, the
    /// light's shot draws every shadow and needs
    /// [`SolverSettings::SHOWN_SHOOTER_CELLS`]; where the output computes
    /// the direct light itself, the solve serves the smooth indirect light
    /// and [`SolverSettings::INDIRECT_SHOOTER_CELLS`] do.
    pub fn shooter_cells(self, shading: &Shading) -> usize {
        if self.shows_vertex_values(shading) {
            SolverSettings::SHOWN_SHOOTER_CELLS
        } else {
            SolverSettings::INDIRECT_SHOOTER_CELLS
        }
    }

    /// The importance share a scene that names none gets for this output
    /// under `shading`: where the vertices' values are shown every shot
    /// keeps its cells (a weak shot's noise would be shown, and adaptive
    /// meshing would split on it); where the output computes the direct
    /// light itself, [`SolverSettings::INDIRECT_FULL_CELLS_SHARE`].
    pub fn full_cells_share(self, shading: &Shading) -> f64 {
        if self.shows_vertex_values(shading) {
            0.0
        } else {
            SolverSettings::INDIRECT_FULL_CELLS_SHARE
        }
    }
}

/// Form-factor rule for source cells far from the receiver.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq, clap::ValueEnum)]
pub enum FarFieldRule {
    /// The exact point-to-polygon form factor of every source cell.
    Exact,
    /// The exact factor for cells within 6 of their longest edges of the
    /// receiver; beyond, the point-to-point kernel integrated over the cell
    /// by a 2 × 2 Gauss rule (relative error below 2·10⁻⁴ there for quads,
    /// 6·10⁻⁴ for slivers, at a fifth of the exact factor's cost).
    #[default]
    Gauss,
    /// Wallace, Elmquist & Haines' disk estimate cosθs·cosθr·ΔA/(πr² + ΔA).
    Disk,
}

/// The unshot radiosity a shooter's source sample carries.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq, clap::ValueEnum)]
pub enum SourceRadiosity {
    /// The patch's L2-projected vertex values ([`crate::mesh::projection`]),
    /// so that what the patch shoots is the power its curved light carries,
    /// not the trapezoid rule's chord of it (the solution still shows the
    /// point values), and the solver books every shot's delivery through
    /// the same projection. Each cell carries the mean and linear part of
    /// that radiosity over it ([`crate::form_factor::Shot::linear_cells`]),
    /// so a shot sends what the books took, at every seed: a closed room's
    /// power closes deterministically (docs/accuracy.md, "The closure with
    /// the projection"). The default. Taken with the `Vertex` estimator,
    /// whose vertex values are point values; the `Shooting` estimator's are
    /// basis averages already and are read as `Interpolated`.
    #[default]
    Projected,
    /// The value at each cell's jittered sample, interpolated from the
    /// vertices' point values: a wall shoots as it is lit, the chords of
    /// its curvature included. The sample gives the cell both its shadow
    /// ray and its radiosity, which keeps their correlation in a part-lit
    /// cell; the power a shot sends is a random variable about what the
    /// books took (a closed room's closure then varies over seeds by 1 %).
    Interpolated,
    /// The patch's area-weighted average (classic progressive refinement): right
    /// only when patches are small enough that their radiosity is uniform.
    PatchAverage,
}

impl SolverSettings {
    /// The source radiosity the solver uses: [`SourceRadiosity::Projected`]
    /// only with the `Vertex` estimator (see there).
    pub fn source_radiosity_used(&self) -> SourceRadiosity {
        match (self.source_radiosity, self.estimator) {
            (SourceRadiosity::Projected, EstimatorKind::Shooting) => SourceRadiosity::Interpolated,
            (s, _) => s,
        }
    }
}

/// Which form-factor estimator distributes each shot.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq, clap::ValueEnum)]
pub enum EstimatorKind {
    /// Source-to-vertex ray casting with exact near-field form factors
    /// (`form_factor::SourceToVertex`).
    #[default]
    Vertex,
    /// Monte Carlo shooting: `shooting_rays` cosine-distributed rays per shot,
    /// each carrying its share of the power to the element it hits
    /// (`form_factor::Shooting`).
    Shooting,
}

/// The scalar taken of a diffusor's RGB irradiance before the median.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq, clap::ValueEnum)]
pub enum MeterScalar {
    /// Rec. 709 luminance Y.
    #[default]
    Luminance,
    /// (r + g + b) / 3.
    Mean,
    /// max(r, g, b).
    Max,
}

/// Which statistic of the diffusors' scalars sets m = π / statistic.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq)]
pub enum MeterStatistic {
    /// The median (the method's eq. 7.8; the mean of the two middle values for
    /// an even count).
    #[default]
    Median,
    /// The mean after dropping this fraction (in [0, 0.5)) of the diffusors at
    /// each end: the method's first idea, the truncated mean.
    TrimmedMean(f32),
    /// The p-th percentile (p in [0, 100], linear between ranks): 50 is the
    /// median; a high p meters for the lit part of a mostly dark scene.
    Percentile(f32),
}

/// The command line's spelling: `median`, `trimmed-mean:F` or `percentile:P`.
/// Only the syntax is checked here; the range with the scene's other settings.
impl std::str::FromStr for MeterStatistic {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        if s == "median" {
            return Ok(Self::Median);
        }
        let number = |prefix: &str| s.strip_prefix(prefix).and_then(|v| v.parse::<f32>().ok());
        if let Some(f) = number("trimmed-mean:") {
            return Ok(Self::TrimmedMean(f));
        }
        if let Some(p) = number("percentile:") {
            return Ok(Self::Percentile(p));
        }
        Err(format!(
            "'{s}': expected median, trimmed-mean:F (0 ≤ F < 0.5) or percentile:P (0 ≤ P ≤ 100)"
        ))
    }
}

/// How a display value above 1 is brought into [0, 1].
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq, clap::ValueEnum)]
pub enum Clip {
    /// Each channel clipped to 1 on its own (the method's clip): a saturated
    /// colour above 1 shifts towards the clipped channels' hue.
    #[default]
    Hard,
    /// All channels divided by the largest when it exceeds 1: the hue is kept,
    /// the brightness clipped.
    Hue,
    /// A soft shoulder: the largest channel s is kept below the knee
    /// ([`SOFT_CLIP_KNEE`]) and rolled off above it towards 1, all channels
    /// scaled alike (hue kept); continuous with a continuous slope.
    Soft,
}

/// Where [`Clip::Soft`]'s shoulder starts: display values up to this are shown
/// exactly.
pub const SOFT_CLIP_KNEE: f32 = 0.8;

/// How a free-space diffusor is oriented (`facing` of a hand-placed diffusor).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
pub enum Facing {
    /// A flat diffusor whose normal points at the camera's eye (the
    /// photographer's meter held at the subject, towards the lens).
    Camera,
    /// A flat diffusor with this normal (finite, non-zero).
    Direction([f32; 3]),
    /// A dome towards the camera: the mean irradiance over all normals in the
    /// hemisphere about the direction to the eye.
    DomeToCamera,
    /// A dome about this axis (finite, non-zero).
    Dome([f32; 3]),
    /// A sphere: the mean irradiance over all normals, (1/4)∫L dω.
    Sphere,
}

/// Where a hand-placed diffusor sits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DiffusorMount {
    /// On the surface under `position`, with this normal (finite, non-zero).
    Surface([f32; 3]),
    /// In free space, measured by a final gather.
    Free(Facing),
}

/// Which metering turns radiance into display values (the formulas are in
/// `display_mapping`).
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq)]
pub enum MeteringMode {
    /// Incident light metering with white diffusors.
    #[default]
    Incident,
    /// Reflected light: the mean pixel luminance maps to 0.5.
    Mean,
    /// Reflected light: Reinhard et al.'s log-average with key 0.18.
    LogAverage,
    /// Reflected light: Ward's contrast-based scale factor.
    Ward,
    /// A fixed scale M (sr·m²·W⁻¹, finite and > 0): display = clip(M·L).
    Fixed(f32),
}

/// The command line's spelling: `incident`, `mean`, `log-average`, `ward` or
/// `fixed:M`. `Fixed` carries a number, so this is the one enum that is not a
/// `clap::ValueEnum`. Only the syntax is checked here; M's range is checked
/// with the scene's other settings ([`MeteringSettings::checked`]).
impl std::str::FromStr for MeteringMode {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "incident" => Ok(Self::Incident),
            "mean" => Ok(Self::Mean),
            "log-average" => Ok(Self::LogAverage),
            "ward" => Ok(Self::Ward),
            _ => match s.strip_prefix("fixed:").map(str::parse::<f32>) {
                Some(Ok(m)) => Ok(Self::Fixed(m)),
                _ => Err(format!(
                    "'{s}': expected incident, mean, log-average, ward or fixed:M"
                )),
            },
        }
    }
}

/// How `render` shades a view's pixels from the solution (`shading.view`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
pub enum ViewShading {
    /// The vertices' radiance, interpolated by the rasterizer: the solution
    /// itself, as fine as its mesh.
    Interpolated,
    /// The direct light computed in every pixel with this many shadow rays
    /// per emitter per pixel, the indirect light interpolated from the
    /// solution (`render --pixel-direct`). The default, with
    /// [`DEFAULT_PIXEL_DIRECT_RAYS`].
    PixelDirect(u32),
    /// A final gather at every pixel sample with this many indirect rays
    /// per pixel (`render --pixel-gather`).
    PixelGather(u32),
}

impl Default for ViewShading {
    fn default() -> Self {
        ViewShading::PixelDirect(DEFAULT_PIXEL_DIRECT_RAYS)
    }
}

/// How `probe` reads irradiance at its points (`shading.points`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
pub enum PointShading {
    /// Interpolated from the solution's vertices.
    Interpolated,
    /// A final gather from the solution with this many indirect rays per
    /// point: direct light exact with shadow rays (`probe --gather`). The
    /// default, with [`DEFAULT_POINT_GATHER_RAYS`].
    Gather(u32),
}

impl Default for PointShading {
    fn default() -> Self {
        PointShading::Gather(DEFAULT_POINT_GATHER_RAYS)
    }
}

/// Shadow rays per emitter per pixel of the default view: the 128 × 128
/// Cornell image read 1.373 % with 32 against 1.468 % with 16
/// (docs/performance.md, "A whole image").
pub const DEFAULT_PIXEL_DIRECT_RAYS: u32 = 32;

/// Indirect rays per point of the default gather: the bundled scenes'
/// route (docs/performance.md, "The bundled scene's route").
pub const DEFAULT_POINT_GATHER_RAYS: u32 = 1024;

/// The most rays a `shading` setting may ask for per pixel or point: a
/// misplaced digit is refused rather than run for days.
pub const MAX_SHADING_RAYS: u32 = 1 << 20;

/// How the solution is read where it is shown: the final stage of `render`
/// and `probe` (`shading` in the scene file). A scene whose solve serves only
/// the indirect light (coarse, `fill_hidden`) states here that its views and
/// points compute the direct light themselves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Shading {
    /// How `render` shades its pixels.
    pub view: ViewShading,
    /// How `probe` reads its points.
    pub points: PointShading,
}

impl Shading {
    /// Checks a scene file's `shading` settings: every ray count in
    /// 1 ..= [`MAX_SHADING_RAYS`].
    pub fn checked(d: &ShadingDesc) -> Result<Self> {
        let rays_ok = |n: u32| (1..=MAX_SHADING_RAYS).contains(&n);
        match d.view {
            ViewShading::PixelDirect(n) | ViewShading::PixelGather(n) if !rays_ok(n) => {
                return Err(Error::invalid(
                    "shading.view",
                    format!(
                        "{:?}: the rays per pixel must be 1 to {MAX_SHADING_RAYS}",
                        d.view
                    ),
                ));
            }
            _ => {}
        }
        if let PointShading::Gather(n) = d.points
            && !rays_ok(n)
        {
            return Err(Error::invalid(
                "shading.points",
                format!("Gather({n}): the rays per point must be 1 to {MAX_SHADING_RAYS}"),
            ));
        }
        Ok(Self {
            view: d.view,
            points: d.points,
        })
    }
}

/// How many rays a final gather spends.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GatherSettings {
    /// Shadow rays per emitter piece for an emitter subtending up to 0.1π sr; more
    /// (up to 16×) for emitters that look larger.
    #[serde(default = "default_direct")]
    pub direct_samples: u32,
    /// Cosine-distributed rays for the indirect part (rounded to a square).
    #[serde(default = "default_indirect")]
    pub indirect_samples: u32,
}

fn default_direct() -> u32 {
    16
}
fn default_indirect() -> u32 {
    256
}

impl GatherSettings {
    /// `indirect` cosine rays and a sixteenth as many shadow rays per emitter
    /// (at least 16): the split the command line's `--gather N` uses.
    pub fn with_indirect(indirect: u32) -> Self {
        Self {
            direct_samples: (indirect / 16).max(16),
            indirect_samples: indirect,
        }
    }
}

impl Default for GatherSettings {
    fn default() -> Self {
        Self {
            direct_samples: default_direct(),
            indirect_samples: default_indirect(),
        }
    }
}

/// Meshing settings with their defaults resolved (`mesh` in the scene file).
#[derive(Clone, Debug, PartialEq)]
pub struct Meshing {
    /// Uniform or adaptive.
    pub mode: MeshingMode,
    /// Whether the scene file or a flag named `mode`; if not, the output's
    /// default ([`Output::meshing`]) chose it.
    pub named: bool,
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

    /// Resolves and checks a scene file's `mesh` settings for a scene whose
    /// bounding box has this diagonal (metres), read by `output` through
    /// `shading` (which pick the meshing when the file names none).
    pub fn checked(
        desc: &MeshDesc,
        diagonal: f32,
        output: Output,
        shading: &Shading,
    ) -> Result<Self> {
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
            mode: desc.meshing.unwrap_or(output.meshing(shading)),
            named: desc.meshing.is_some(),
            tolerance,
            min_element_size,
            max_elements: desc.max_elements,
        })
    }

    /// The element limit for a mesh that starts with `initial` elements.
    pub fn element_limit(&self, initial: usize) -> usize {
        self.max_elements
            .unwrap_or((16 * initial).max(Self::MIN_DEFAULT_MAX_ELEMENTS))
            .min(MAX_ELEMENTS)
    }
}

/// The default element size as a fraction of the scene's diagonal (the
/// bundled Cornell file's 35 mm is 1/27). At 1/30 both scenes of
/// docs/performance.md's "Defaults by output" read their points through
/// the default gather as well as at 1/40 (measured with the hidden fill)
/// in 0.65–0.7× the time; an export's adaptive solve from 1/30 reads
/// within 10 % of one from 1/40 in 0.6–0.7× the time.
pub const DEFAULT_ELEMENT_SIZE_FRACTION: f32 = 1.0 / 30.0;

/// The scene file's `mesh.element_size` with its default (the diagonal ×
/// [`DEFAULT_ELEMENT_SIZE_FRACTION`]) resolved: metres, finite and > 0.
pub fn element_size(desc: &MeshDesc, diagonal: f32) -> Result<f32> {
    let size = desc
        .element_size
        .unwrap_or(diagonal * DEFAULT_ELEMENT_SIZE_FRACTION);
    if size.is_finite() && size > 0.0 {
        Ok(size)
    } else {
        Err(Error::invalid(
            "mesh.element_size",
            format!("{size} m must be a positive length"),
        ))
    }
}

/// Progressive refinement settings, checked (`solver` in the scene file).
#[derive(Clone, Debug, PartialEq)]
pub struct SolverSettings {
    /// Stop when the unshot power is below this fraction of the emitted power,
    /// in (0, 1).
    pub residual: f64,
    /// Stop after this many shots even if the residual is not reached.
    pub max_shots: usize,
    /// Source cells (shadow-ray targets) per shot before near-field
    /// subdivision, 1 … 65 536.
    pub shooter_cells: usize,
    /// A reflector shot carrying less than this share of the emitted power
    /// casts fewer cells ([`crate::solve::importance_cells`]), in [0, 1]; 0:
    /// every shot casts `shooter_cells`.
    pub full_cells_share: f64,
    /// Rule for far source cells.
    pub far_field: FarFieldRule,
    /// What unshot radiosity a source sample carries.
    pub source_radiosity: SourceRadiosity,
    /// Add the ambient term (the estimated effect of unshot power) to what is
    /// displayed and metered.
    pub ambient: bool,
    /// Seed of every random choice (sample jitter).
    pub seed: u64,
    /// Overshooting: each shot also sends the shooter's estimated share of the
    /// ambient light, leaving it a negative unshot that later shots correct.
    pub overshoot: bool,
    /// Form-factor estimator.
    pub estimator: EstimatorKind,
    /// Rays per shot of the `Shooting` estimator, 1 … 2²⁶.
    pub shooting_rays: usize,
    /// Base-grid stride of the coarse nodes whose shadow rays the other
    /// vertices reuse in reflector shots, 1 … 64 (1: none reused; see
    /// `form_factor::vertex`).
    pub visibility_stride: u32,
    /// Hidden receivers (covered by a surface from every side) take their
    /// visible neighbours' values in the solution shown, and with
    /// [`SourceRadiosity::Projected`] in what the shots read
    /// ([`crate::solve::hidden`]); off by default (docs/performance.md).
    pub fill_hidden: bool,
    /// Rays per receiver for the sky's direct light, 1 … 65 536 (a square
    /// number of strata is cast: the next square at or above it; see
    /// `form_factor::sky`).
    pub sky_rays: usize,
}

impl SolverSettings {
    /// Default source cells per shot where the solution's vertex values are
    /// shown: at 32 the exported Cornell box read 1.38–1.55 % at the probe
    /// points against 1.20–1.21 % (docs/performance.md, "Defaults by output").
    pub const SHOWN_SHOOTER_CELLS: usize = 64;
    /// Default source cells per shot where the output computes the direct
    /// light itself (the bundled scenes' route).
    pub const INDIRECT_SHOOTER_CELLS: usize = 32;
    /// Default importance share where the output computes the direct light
    /// itself (the bundled scenes' route, docs/performance.md, "Importance
    /// per shot").
    pub const INDIRECT_FULL_CELLS_SHARE: f64 = 0.1;

    /// Checks a scene file's `solver` settings for a scene read by `output`
    /// through `shading` (which pick the source cells when the file names
    /// none).
    pub fn checked(s: &SolverDesc, output: Output, shading: &Shading) -> Result<Self> {
        let shooter_cells = s
            .shooter_cells
            .unwrap_or_else(|| output.shooter_cells(shading));
        let full_cells_share = s
            .full_cells_share
            .unwrap_or_else(|| output.full_cells_share(shading));
        if !(s.residual.is_finite() && s.residual > 0.0 && s.residual < 1.0) {
            return Err(Error::invalid(
                "solver.residual",
                format!("{} must be in (0, 1)", s.residual),
            ));
        }
        if shooter_cells == 0 || shooter_cells > 1 << 16 {
            return Err(Error::invalid(
                "solver.shooter_cells",
                format!("{shooter_cells} must be between 1 and 65536"),
            ));
        }
        if !(full_cells_share.is_finite() && (0.0..=1.0).contains(&full_cells_share)) {
            return Err(Error::invalid(
                "solver.full_cells_share",
                format!(
                    "{} must be a share of the emitted power in [0, 1] (0: every shot casts all its cells)",
                    full_cells_share
                ),
            ));
        }
        if s.shooting_rays == 0 || s.shooting_rays > 1 << 26 {
            return Err(Error::invalid(
                "solver.shooting_rays",
                format!("{} must be between 1 and 67108864", s.shooting_rays),
            ));
        }
        if s.visibility_stride == 0 || s.visibility_stride > 64 {
            return Err(Error::invalid(
                "solver.visibility_stride",
                format!("{} must be between 1 and 64", s.visibility_stride),
            ));
        }
        if s.sky_rays == 0 || s.sky_rays > 1 << 16 {
            return Err(Error::invalid(
                "solver.sky_rays",
                format!("{} must be between 1 and 65536", s.sky_rays),
            ));
        }
        Ok(Self {
            residual: s.residual,
            max_shots: s.max_shots,
            shooter_cells,
            full_cells_share,
            far_field: s.far_field,
            source_radiosity: s.source_radiosity,
            ambient: s.ambient,
            seed: s.seed,
            overshoot: s.overshoot,
            estimator: s.estimator,
            shooting_rays: s.shooting_rays,
            visibility_stride: s.visibility_stride,
            fill_hidden: s.fill_hidden,
            sky_rays: s.sky_rays,
        })
    }
}

impl Default for SolverSettings {
    /// The scene file's defaults, for a view under the default shading.
    fn default() -> Self {
        Self::checked(&SolverDesc::default(), Output::View, &Shading::default())
            .expect("the default solver settings are valid")
    }
}

/// A hand-placed diffusor, checked: a finite position; a finite, non-zero (not
/// necessarily unit) normal or direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlacedDiffusor {
    /// Position, metres: on (or within a few millimetres of) a surface for
    /// [`DiffusorMount::Surface`], anywhere for [`DiffusorMount::Free`].
    pub position: [f32; 3],
    /// On a surface or in free space.
    pub mount: DiffusorMount,
}

/// Incident light metering settings, checked (`metering` in the scene file).
#[derive(Clone, Debug, PartialEq)]
pub struct MeteringSettings {
    /// Automatic diffusor grid on the image plane, columns × rows, each 1 … 1024.
    pub grid: [u32; 2],
    /// Jitter seed of the automatic grid: one ray per cell through the point
    /// `random::unit_pair(seed, &[col, row])` of the cell; `None` = the
    /// cells' centres.
    pub jitter: Option<u64>,
    /// Exposure bias c (finite, > 0): the display value is clip(c·m·L).
    pub exposure_bias: f32,
    /// Scalar of the RGB irradiance used for the median.
    pub scalar: MeterScalar,
    /// Hand-placed diffusors; when given they replace the automatic grid.
    pub diffusors: Option<Vec<PlacedDiffusor>>,
    /// Measure each diffusor by a final gather instead of reading the
    /// interpolated solution.
    pub gather: Option<GatherSettings>,
    /// Incident metering, or a reflected-light baseline to compare.
    pub mode: MeteringMode,
    /// The statistic of the diffusors' scalars that sets m.
    pub statistic: MeterStatistic,
    /// Spot metering: the automatic grid covers only this part of the image,
    /// (left, top, right, bottom) as fractions of its width and height,
    /// 0 ≤ left < right ≤ 1, 0 ≤ top < bottom ≤ 1.
    pub region: Option<[f32; 4]>,
    /// Subject metering: only automatic diffusors on these objects count
    /// (names checked against the scene's objects when metering).
    pub objects: Option<Vec<String>>,
    /// How display values above 1 are clipped.
    pub clip: Clip,
}

impl MeteringSettings {
    /// Checks a scene file's `metering` settings.
    pub fn checked(m: &MeteringDesc) -> Result<Self> {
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
        if let MeteringMode::Fixed(scale) = m.mode
            && !(scale.is_finite() && scale > 0.0)
        {
            return Err(Error::invalid(
                "metering.mode",
                format!("Fixed({scale}): the scale M must be finite and > 0"),
            ));
        }
        match m.statistic {
            MeterStatistic::TrimmedMean(f) if !(0.0..0.5).contains(&f) => {
                return Err(Error::invalid(
                    "metering.statistic",
                    format!(
                        "TrimmedMean({f}): the fraction dropped at each end must be in [0, 0.5)"
                    ),
                ));
            }
            MeterStatistic::Percentile(p) if !(0.0..=100.0).contains(&p) => {
                return Err(Error::invalid(
                    "metering.statistic",
                    format!("Percentile({p}): p must be in [0, 100]"),
                ));
            }
            _ => {}
        }
        if let Some(r @ [left, top, right, bottom]) = m.region
            && !(r.iter().all(|v| v.is_finite())
                && 0.0 <= left
                && left < right
                && right <= 1.0
                && 0.0 <= top
                && top < bottom
                && bottom <= 1.0)
        {
            return Err(Error::invalid(
                "metering.region",
                format!(
                    "{r:?} must be (left, top, right, bottom) fractions of the image with 0 ≤ left < right ≤ 1 and 0 ≤ top < bottom ≤ 1"
                ),
            ));
        }
        if m.jitter.is_some() && m.diffusors.is_some() {
            return Err(Error::invalid(
                "metering.jitter",
                "jitters the automatic grid, which hand-placed metering.diffusors replace: give one or the other",
            ));
        }
        if let Some(objects) = &m.objects
            && objects.is_empty()
        {
            return Err(Error::invalid(
                "metering.objects",
                "the list is empty: name at least one object, or leave it out to meter every object",
            ));
        }
        let diffusors = match &m.diffusors {
            None => None,
            Some(list) => Some(
                list.iter()
                    .enumerate()
                    .map(|(i, d)| checked_diffusor(i, d))
                    .collect::<Result<Vec<_>>>()?,
            ),
        };
        Ok(Self {
            grid: m.grid,
            jitter: m.jitter,
            exposure_bias: m.exposure_bias,
            scalar: m.scalar,
            diffusors,
            gather: m.gather,
            mode: m.mode,
            statistic: m.statistic,
            region: m.region,
            objects: m.objects.clone(),
            clip: m.clip,
        })
    }
}

/// Checks one hand-placed diffusor: a finite position and exactly one of a
/// surface normal or a free-space facing, its vector finite and non-zero.
fn checked_diffusor(i: usize, d: &DiffusorDesc) -> Result<PlacedDiffusor> {
    let context = || format!("metering.diffusors[{i}]");
    let usable = |v: [f32; 3]| {
        let v = Vec3::from(v);
        v.is_finite() && v.length_squared() > 0.0
    };
    if !Vec3::from(d.position).is_finite() {
        return Err(Error::invalid(context(), "position must be finite"));
    }
    let mount = match (d.normal, d.facing) {
        (Some(n), None) if usable(n) => DiffusorMount::Surface(n),
        (Some(_), None) => {
            return Err(Error::invalid(
                context(),
                "normal must be finite and non-zero",
            ));
        }
        (None, Some(f @ (Facing::Direction(v) | Facing::Dome(v)))) if !usable(v) => {
            return Err(Error::invalid(
                context(),
                format!("facing {f:?}: the direction must be finite and non-zero"),
            ));
        }
        (None, Some(f)) => DiffusorMount::Free(f),
        (Some(_), Some(_)) => {
            return Err(Error::invalid(
                context(),
                "give either normal (a diffusor on a surface) or facing (a diffusor in free space), not both",
            ));
        }
        (None, None) => {
            return Err(Error::invalid(
                context(),
                "give normal (a diffusor on a surface) or facing (a diffusor in free space)",
            ));
        }
    };
    Ok(PlacedDiffusor {
        position: d.position,
        mount,
    })
}

impl Default for MeteringSettings {
    /// The scene file's defaults.
    fn default() -> Self {
        Self::checked(&MeteringDesc::default()).expect("the default metering settings are valid")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(SolverSettings::default().residual, 1e-3);
        assert_eq!(MeteringSettings::default().grid, [10, 10]);
    }

    #[test]
    fn shading_ray_counts_are_checked() {
        let ok = ShadingDesc {
            view: ViewShading::PixelDirect(32),
            points: PointShading::Gather(1024),
        };
        assert_eq!(
            Shading::checked(&ok).unwrap().view,
            ViewShading::PixelDirect(32)
        );
        let zero = ShadingDesc {
            view: ViewShading::PixelGather(0),
            ..ok
        };
        let err = Shading::checked(&zero).unwrap_err().to_string();
        assert!(err.starts_with("shading.view: PixelGather(0)"), "{err}");
        let huge = ShadingDesc {
            points: PointShading::Gather(MAX_SHADING_RAYS + 1),
            ..ok
        };
        let err = Shading::checked(&huge).unwrap_err().to_string();
        assert!(err.starts_with("shading.points: Gather("), "{err}");
    }

    #[test]
    fn metering_modes_parse_and_the_scale_is_checked_with_the_settings() {
        assert_eq!("ward".parse::<MeteringMode>(), Ok(MeteringMode::Ward));
        assert_eq!(
            "fixed:2.5".parse::<MeteringMode>(),
            Ok(MeteringMode::Fixed(2.5))
        );
        assert!("median".parse::<MeteringMode>().is_err());
        let desc = MeteringDesc {
            mode: "fixed:-1".parse().unwrap(),
            ..Default::default()
        };
        let err = MeteringSettings::checked(&desc).unwrap_err().to_string();
        assert!(err.starts_with("metering.mode: Fixed(-1)"), "{err}");
    }
}
