//! The whole path from a scene to a metered image, as one call.
//!
//! scene → mesh → BVH → solve → meter → raster. The command line and the
//! scene-level tests both go through here, so what is tested is what runs.

use crate::error::Result;
use crate::mesh::Mesh;
use crate::meter::{Metering, meter};
use crate::ray_caster::RayCaster;
use crate::report::{PhaseTimes, Report};
use crate::scene::Scene;
use crate::solve::{Progress, ProgressiveSolver, Solution, StopReason};
use crate::view::{RadianceImage, rasterize};
use glam::Vec3;
use std::time::Instant;

/// Everything a render produced, kept for writing and inspection.
pub struct Rendered {
    /// The element mesh.
    pub mesh: Mesh,
    /// The ray caster over it.
    pub caster: RayCaster,
    /// The radiosity solution.
    pub solution: Solution,
    /// The metering result.
    pub metering: Metering,
    /// The raw radiance image.
    pub image: RadianceImage,
    /// Seconds per phase (load and write are filled in by the caller).
    pub times: PhaseTimes,
}

/// Meshes, solves, meters and rasterizes a scene. `observer` sees every shot and
/// may stop the solve early by returning false (the result is then the current
/// anytime solution).
pub fn render(scene: &Scene, observer: impl FnMut(&Progress) -> bool) -> Result<Rendered> {
    // Errors from here on are about the scene as a whole: name its file.
    render_unnamed(scene, observer).map_err(|e| e.in_file(&scene.source))
}

fn render_unnamed(scene: &Scene, observer: impl FnMut(&Progress) -> bool) -> Result<Rendered> {
    let mut times = PhaseTimes::default();
    let t = Instant::now();
    let mesh = Mesh::build(scene, scene.element_size)?;
    times.mesh = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let caster = RayCaster::new(&mesh);
    times.bvh = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let solution = ProgressiveSolver::new(&mesh, &caster, &scene.solver)?.run(observer);
    times.solve = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let metering = meter(&scene.metering, &scene.camera, &mesh, &caster, &solution)?;
    times.meter = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let radiance: Vec<Vec3> = (0..mesh.vertices.len())
        .map(|v| solution.radiance(&mesh, v))
        .collect();
    let image = rasterize(&scene.camera, &mesh, &radiance);
    times.raster = t.elapsed().as_secs_f64();

    Ok(Rendered {
        mesh,
        caster,
        solution,
        metering,
        image,
        times,
    })
}

impl Rendered {
    /// The run's report.
    pub fn report(&self, scene: &Scene) -> Report {
        let s = &self.solution.stats;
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
        Report {
            version: env!("CARGO_PKG_VERSION"),
            scene: scene.source.display().to_string(),
            patches: self.mesh.patches.len(),
            elements: self.mesh.elements.len(),
            vertices: self.mesh.vertices.len(),
            element_size: self.mesh.element_size,
            skipped_faces: self.mesh.skipped_faces,
            shots: s.shots,
            rays: s.rays,
            unshot_fraction: s.unshot_fraction,
            solve: s.clone(),
            diffusor_count: self.metering.diffusors.len(),
            median_irradiance: self.metering.median_irradiance,
            m: self.metering.scale,
            metering: self.metering.clone(),
            ambient: self.solution.ambient.to_array(),
            seconds: self.times.clone(),
            warnings: self.mesh.warnings.clone(),
            notes,
        }
    }
}
