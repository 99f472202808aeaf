//! The machine-readable record of a run (`--report report.json`).

use crate::color::REC709_LUMINANCE;
use crate::display_mapping::Mapping;
use crate::mesh::Mesh;
use crate::meter::Metering;
use crate::refine::RefinementStats;
use crate::scene::{MeterScalar, MeteringMode, Scene};
use crate::solve::{Solution, SolveStats, StopReason};
use crate::units::{LUMENS_PER_WATT, Units};
use serde::Serialize;

/// Seconds spent in each phase.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PhaseTimes {
    /// Reading and validating the scene.
    pub load: f64,
    /// Cutting patches into elements.
    pub mesh: f64,
    /// Building the BVH.
    pub bvh: f64,
    /// Progressive refinement.
    pub solve: f64,
    /// Placing diffusors and computing m.
    pub meter: f64,
    /// Rasterizing the view.
    pub raster: f64,
    /// Encoding and writing files.
    pub write: f64,
}

/// What the solve did and, with adaptive meshing, what refinement did: one
/// JSON object, the solve's fields followed by `refinement`.
#[derive(Clone, Debug, Serialize)]
pub struct SolveRecord {
    /// The solve's statistics and energy bookkeeping.
    #[serde(flatten)]
    pub stats: SolveStats,
    /// What adaptive meshing did (`null` for a uniform mesh).
    pub refinement: Option<RefinementStats>,
}

/// Everything a run reports.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// diffusor's version.
    pub version: &'static str,
    /// The scene file.
    pub scene: String,
    /// Patches (shooters).
    pub patches: usize,
    /// Elements (receivers).
    pub elements: usize,
    /// Vertices (where irradiance is computed).
    pub vertices: usize,
    /// Target element edge length, metres.
    pub element_size: f32,
    /// Input faces skipped (degenerate or duplicate).
    pub skipped_faces: usize,
    /// Shots taken.
    pub shots: usize,
    /// Rays cast by the solver.
    pub rays: u64,
    /// Unshot power / emitted power at the stop.
    pub unshot_fraction: f64,
    /// Solver details, energy bookkeeping included.
    pub solve: SolveRecord,
    /// Number of diffusors used; `null` when the run did not meter (`solve`
    /// without display colours).
    pub diffusor_count: Option<usize>,
    /// Median diffusor irradiance (scalar), W·m⁻²; `null` without metering.
    pub median_irradiance: Option<f32>,
    /// Scale factor m = π / median; `null` without metering.
    pub m: Option<f32>,
    /// Metering details; `null` without metering.
    pub metering: Option<Metering>,
    /// The display mapping the image was written with; `null` without an image.
    pub display_mapping: Option<Mapping>,
    /// The metering mode that chose it (`Incident`, or a reflected-light
    /// baseline); `null` without an image.
    pub metering_mode: Option<MeteringMode>,
    /// Ambient irradiance added for display, W·m⁻².
    pub ambient: [f32; 3],
    /// The sky as the scene set it (e.g. `Uniform((1, 1, 1))`; a bare model
    /// with no light gets that one); `null` without a sky. What it delivered is
    /// `solve.sky_power`.
    pub sky: Option<String>,
    /// Sky rays per receiver vertex (`solver.sky_rays` rounded up to a
    /// square); `null` without a sky.
    pub sky_rays: Option<u32>,
    /// Seconds per phase.
    pub seconds: PhaseTimes,
    /// Peak resident memory of the process so far, bytes: `VmHWM` from
    /// /proc/self/status on Linux; `null` where that is not available.
    pub peak_memory_bytes: Option<u64>,
    /// Repairs and skipped faces, each naming its object and face.
    pub warnings: Vec<String>,
    /// Remarks about this run (e.g. an interrupted solve).
    pub notes: Vec<String>,
    /// The scene's units. Every other field is radiometric (W, W·m⁻²) as
    /// named; with `Photometric` the `photometric` field restates them.
    pub units: Units,
    /// The photometric figures of a `units: Photometric` scene (683 × Y of
    /// the radiometric ones, [`crate::units`]); `null` otherwise.
    pub photometric: Option<PhotometricFigures>,
    /// The scene's light groups (`default` for lights that name none); with
    /// several, each was solved alone and the solution reported is their mix
    /// (every group at 1 unless `--mix`, which `notes` states).
    pub light_groups: Vec<String>,
}

/// A photometric scene's report figures in photometric units.
#[derive(Clone, Debug, Serialize)]
pub struct PhotometricFigures {
    /// Luminous flux emitted, lm: 683 × Y of the emitted power.
    pub emitted_flux_lm: f64,
    /// The diffusors' median irradiance as an illuminance, lx (683 × the
    /// median of their Y); `null` without metering or with a
    /// `metering.scalar` other than `Luminance`.
    pub median_illuminance_lx: Option<f32>,
    /// The ambient term as an illuminance, lx.
    pub ambient_lx: f32,
}

impl Report {
    /// The report of a run that solved `scene` into `mesh` and `solution`, and
    /// metered it if `metering` is given.
    pub fn new(
        scene: &Scene,
        mesh: &Mesh,
        solution: &Solution,
        refinement: Option<&RefinementStats>,
        metering: Option<&Metering>,
        seconds: PhaseTimes,
    ) -> Self {
        let s = &solution.stats;
        let mut notes = Vec::new();
        if s.stop_reason == StopReason::Interrupted {
            notes.push(format!(
                "interrupted after {} shots: this is the anytime solution with {:.3} % of the emitted power unshot",
                s.shots,
                100.0 * s.unshot_fraction
            ));
        }
        if s.stop_reason == StopReason::ShotLimit {
            notes.push(format!(
                "stopped at the shot limit ({}) before the residual {}",
                scene.solver.max_shots, scene.solver.residual
            ));
        }
        if let Some(m) = metering {
            notes.extend(m.warnings.iter().cloned());
        }
        Report {
            version: env!("CARGO_PKG_VERSION"),
            scene: scene.source.display().to_string(),
            patches: mesh.patches.len(),
            elements: mesh.elements.len(),
            vertices: mesh.vertices.len(),
            element_size: mesh.element_size,
            skipped_faces: mesh.skipped_faces,
            shots: s.shots,
            rays: s.rays,
            unshot_fraction: s.unshot_fraction,
            solve: SolveRecord {
                stats: s.clone(),
                refinement: refinement.cloned(),
            },
            diffusor_count: metering.map(|m| m.diffusors.len()),
            median_irradiance: metering.map(|m| m.median_irradiance),
            m: metering.map(|m| m.scale),
            metering: metering.cloned(),
            display_mapping: None,
            metering_mode: None,
            ambient: solution.ambient.to_array(),
            sky: scene.sky.map(|s| s.describe()),
            sky_rays: scene.sky.map(|_| {
                let side = crate::form_factor::sky::strata_side(scene.solver.sky_rays);
                side * side
            }),
            seconds,
            peak_memory_bytes: peak_memory_bytes(),
            warnings: mesh.warnings.clone(),
            notes,
            units: scene.units,
            photometric: (scene.units == Units::Photometric).then(|| PhotometricFigures {
                emitted_flux_lm: LUMENS_PER_WATT as f64
                    * glam::DVec3::from(s.emitted_power).dot(REC709_LUMINANCE.as_dvec3()),
                median_illuminance_lx: metering
                    .filter(|_| scene.metering.scalar == MeterScalar::Luminance)
                    .map(|m| LUMENS_PER_WATT * m.median_irradiance),
                ambient_lx: scene.units.illuminance(solution.ambient),
            }),
            light_groups: mesh.light_groups.names.clone(),
        }
    }
}

impl Report {
    /// The report of a run that wrote an image with `mapping`, chosen by `mode`.
    pub fn with_display(mut self, mapping: Mapping, mode: MeteringMode) -> Self {
        self.display_mapping = Some(mapping);
        self.metering_mode = Some(mode);
        self
    }
}

/// Peak resident set size of this process so far ("high water mark"), bytes:
/// the `VmHWM` line of /proc/self/status on Linux. `None` on other systems or
/// when the file cannot be read.
pub fn peak_memory_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line
        .trim_start_matches("VmHWM:")
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    #[test]
    fn peak_memory_is_read_on_linux() {
        let peak = super::peak_memory_bytes();
        if cfg!(target_os = "linux") {
            assert!(peak.is_some_and(|b| b > 1 << 20), "{peak:?}");
        }
    }
}
