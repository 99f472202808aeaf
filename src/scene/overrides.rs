//! Settings given on the command line in place of the scene file's.
//!
//! They are written into the description before it is validated, so a value
//! from a flag passes the very checks a value from the file does, and an error
//! names both: `solver.residual (--residual): 2 must be in (0, 1)`.

use super::desc::{CameraDesc, SceneDesc};
use super::settings::{
    Clip, EstimatorKind, GatherSettings, MeshingMode, MeterScalar, MeterStatistic, MeteringMode,
    Output, PointShading, SourceRadiosity, ViewShading,
};
use crate::error::Error;

/// Values that replace the scene file's settings; `None` keeps the file's.
/// Each field's doc names its flag and the setting it replaces.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// `--solver-defaults`: the file's `mesh`, `solver` and `shading`
    /// sections are replaced by the built-in defaults before the other
    /// values here are written (a scene's geometry, materials, camera and
    /// metering at the solver's defaults).
    pub solver_defaults: bool,
    /// What the command shows of the solution: it picks the meshing when
    /// neither the file nor `--meshing` names one ([`Output::meshing`]).
    pub output: Output,
    /// `--element-size`: `mesh.element_size`, metres.
    pub element_size: Option<f32>,
    /// `--meshing`: `mesh.meshing`.
    pub meshing: Option<MeshingMode>,
    /// `--mesh-tolerance`: `mesh.tolerance`, a fraction of the mean irradiance.
    pub mesh_tolerance: Option<f32>,
    /// `--min-element-size`: `mesh.min_element_size`, metres.
    pub min_element_size: Option<f32>,
    /// `--max-elements`: `mesh.max_elements`.
    pub max_elements: Option<usize>,
    /// `--residual`: `solver.residual`.
    pub residual: Option<f64>,
    /// `--max-shots`: `solver.max_shots`.
    pub max_shots: Option<usize>,
    /// `--seed`: `solver.seed`.
    pub seed: Option<u64>,
    /// `--estimator`: `solver.estimator`.
    pub estimator: Option<EstimatorKind>,
    /// `--shooting-rays`: `solver.shooting_rays`.
    pub shooting_rays: Option<usize>,
    /// `--visibility-stride`: `solver.visibility_stride`.
    pub visibility_stride: Option<u32>,
    /// `--sky-rays`: `solver.sky_rays`.
    pub sky_rays: Option<usize>,
    /// `--shooter-cells`: `solver.shooter_cells`.
    pub shooter_cells: Option<usize>,
    /// `--full-cells-share`: `solver.full_cells_share`.
    pub full_cells_share: Option<f64>,
    /// `--source-radiosity`: `solver.source_radiosity`.
    pub source_radiosity: Option<SourceRadiosity>,
    /// `--fill-hidden[=true|false]`: `solver.fill_hidden`.
    pub fill_hidden: Option<bool>,
    /// `render --pixel-direct`, `--pixel-gather`, `--gather` or
    /// `--interpolated`: `shading.view`.
    pub view_shading: Option<ViewShading>,
    /// `probe --gather` or `--interpolated`: `shading.points`.
    pub point_shading: Option<PointShading>,
    /// `--metering`: `metering.mode`.
    pub metering: Option<MeteringMode>,
    /// `--exposure EV`: `metering.exposure_bias` = 2^EV.
    pub exposure_bias: Option<f32>,
    /// `--meter-grid`: `metering.grid`, columns × rows.
    pub meter_grid: Option<[u32; 2]>,
    /// `--meter-scalar`: `metering.scalar`.
    pub meter_scalar: Option<MeterScalar>,
    /// `--meter-statistic`: `metering.statistic`.
    pub meter_statistic: Option<MeterStatistic>,
    /// `--clip`: `metering.clip`.
    pub clip: Option<Clip>,
    /// `--gather`: `metering.gather` (the view and the diffusors alike).
    pub gather: Option<GatherSettings>,
    /// `--width`: `camera.width`, pixels.
    pub width: Option<u32>,
    /// `--height`: `camera.height`, pixels.
    pub height: Option<u32>,
    /// `--eye`: `camera.eye`, metres.
    pub eye: Option<[f32; 3]>,
    /// `--target`: `camera.target`, metres.
    pub target: Option<[f32; 3]>,
    /// `--fov`: `camera.fov_y_degrees`.
    pub fov_y_degrees: Option<f32>,
}

impl Overrides {
    /// `--solver-defaults --element-size h`: a scene's geometry, materials,
    /// camera and metering with the built-in mesh, solver and shading
    /// settings, meshed from `element_size` metres.
    pub fn solver_defaults_at(element_size: f32) -> Self {
        Self {
            solver_defaults: true,
            element_size: Some(element_size),
            ..Self::default()
        }
    }

    /// Writes the mesh, solver and metering values into `desc` (the camera's
    /// are applied by [`Overrides::apply_to_camera`], as a scene without a
    /// camera gets its framing camera only once its bounds are known).
    pub(super) fn apply(&self, desc: &mut SceneDesc) {
        if self.solver_defaults {
            desc.mesh = Default::default();
            desc.solver = Default::default();
            desc.shading = Default::default();
        }
        let mesh = &mut desc.mesh;
        set_some(&mut mesh.element_size, self.element_size);
        set_some(&mut mesh.meshing, self.meshing);
        set_some(&mut mesh.tolerance, self.mesh_tolerance);
        set_some(&mut mesh.min_element_size, self.min_element_size);
        set_some(&mut mesh.max_elements, self.max_elements);
        let solver = &mut desc.solver;
        set(&mut solver.residual, self.residual);
        set(&mut solver.max_shots, self.max_shots);
        set(&mut solver.seed, self.seed);
        set(&mut solver.estimator, self.estimator);
        set(&mut solver.shooting_rays, self.shooting_rays);
        set(&mut solver.visibility_stride, self.visibility_stride);
        set(&mut solver.sky_rays, self.sky_rays);
        set_some(&mut solver.shooter_cells, self.shooter_cells);
        set_some(&mut solver.full_cells_share, self.full_cells_share);
        set(&mut solver.source_radiosity, self.source_radiosity);
        set(&mut solver.fill_hidden, self.fill_hidden);
        let metering = &mut desc.metering;
        set(&mut metering.mode, self.metering);
        set(&mut metering.exposure_bias, self.exposure_bias);
        set(&mut metering.grid, self.meter_grid);
        set(&mut metering.scalar, self.meter_scalar);
        set(&mut metering.statistic, self.meter_statistic);
        set(&mut metering.clip, self.clip);
        set_some(&mut metering.gather, self.gather);
        set(&mut desc.shading.view, self.view_shading);
        set(&mut desc.shading.points, self.point_shading);
    }

    /// Writes the camera values into `camera`.
    pub(super) fn apply_to_camera(&self, camera: &mut CameraDesc) {
        set(&mut camera.width, self.width);
        set(&mut camera.height, self.height);
        set(&mut camera.eye, self.eye);
        set(&mut camera.target, self.target);
        set(&mut camera.fov_y_degrees, self.fov_y_degrees);
    }

    /// Whether the view itself (not only the image size) is overridden.
    pub(super) fn moves_camera(&self) -> bool {
        self.eye.is_some() || self.target.is_some() || self.fov_y_degrees.is_some()
    }

    /// (setting, flag) of every value given. The camera's checks name the
    /// camera as a whole, so its flags all answer to `camera`.
    fn given(&self) -> Vec<(&'static str, &'static str)> {
        [
            (
                self.element_size.is_some(),
                "mesh.element_size",
                "--element-size",
            ),
            (self.meshing.is_some(), "mesh.meshing", "--meshing"),
            (
                self.mesh_tolerance.is_some(),
                "mesh.tolerance",
                "--mesh-tolerance",
            ),
            (
                self.min_element_size.is_some(),
                "mesh.min_element_size",
                "--min-element-size",
            ),
            (
                self.max_elements.is_some(),
                "mesh.max_elements",
                "--max-elements",
            ),
            (self.residual.is_some(), "solver.residual", "--residual"),
            (self.max_shots.is_some(), "solver.max_shots", "--max-shots"),
            (self.seed.is_some(), "solver.seed", "--seed"),
            (self.estimator.is_some(), "solver.estimator", "--estimator"),
            (
                self.shooting_rays.is_some(),
                "solver.shooting_rays",
                "--shooting-rays",
            ),
            (
                self.visibility_stride.is_some(),
                "solver.visibility_stride",
                "--visibility-stride",
            ),
            (self.sky_rays.is_some(), "solver.sky_rays", "--sky-rays"),
            (
                self.shooter_cells.is_some(),
                "solver.shooter_cells",
                "--shooter-cells",
            ),
            (
                self.full_cells_share.is_some(),
                "solver.full_cells_share",
                "--full-cells-share",
            ),
            (
                self.source_radiosity.is_some(),
                "solver.source_radiosity",
                "--source-radiosity",
            ),
            (
                self.fill_hidden.is_some(),
                "solver.fill_hidden",
                "--fill-hidden",
            ),
            (
                self.view_shading.is_some(),
                "shading.view",
                "--pixel-direct, --pixel-gather, --gather or --interpolated",
            ),
            (
                self.point_shading.is_some(),
                "shading.points",
                "--gather or --interpolated",
            ),
            (self.metering.is_some(), "metering.mode", "--metering"),
            (
                self.exposure_bias.is_some(),
                "metering.exposure_bias",
                "--exposure",
            ),
            (self.meter_grid.is_some(), "metering.grid", "--meter-grid"),
            (
                self.meter_statistic.is_some(),
                "metering.statistic",
                "--meter-statistic",
            ),
            (self.width.is_some(), "camera", "--width"),
            (self.height.is_some(), "camera", "--height"),
            (self.eye.is_some(), "camera", "--eye"),
            (self.target.is_some(), "camera", "--target"),
            (self.fov_y_degrees.is_some(), "camera", "--fov"),
        ]
        .into_iter()
        .filter(|&(given, _, _)| given)
        .map(|(_, setting, flag)| (setting, flag))
        .collect()
    }

    /// Adds the flags that set the setting an error is about:
    /// `solver.residual: …` becomes `solver.residual (--residual): …`.
    pub(super) fn name_flags(&self, error: Error) -> Error {
        match error {
            Error::InvalidScene { context, message } => {
                let flags: Vec<&str> = self
                    .given()
                    .into_iter()
                    .filter(|&(setting, _)| setting == context)
                    .map(|(_, flag)| flag)
                    .collect();
                let context = if flags.is_empty() {
                    context
                } else {
                    format!("{context} ({})", flags.join(", "))
                };
                Error::InvalidScene { context, message }
            }
            other => other,
        }
    }
}

fn set<T>(setting: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *setting = v;
    }
}

fn set_some<T>(setting: &mut Option<T>, value: Option<T>) {
    if value.is_some() {
        *setting = value;
    }
}
