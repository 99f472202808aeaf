//! The whole path from a scene to a metered image, as one call.
//!
//! scene → mesh → BVH → solve → meter → raster. The command line and the
//! scene-level tests both go through here, so what is tested is what runs.

use crate::camera::Camera;
use crate::display_mapping::Mapping;
use crate::error::Result;
use crate::final_gather::FinalGather;
use crate::mesh::Mesh;
use crate::meter::{Metering, meter};
use crate::ray_caster::RayCaster;
use crate::refine::{self, RefinementStats};
use crate::report::{PhaseTimes, Report};
use crate::scene::{
    GatherSettings, MeshingMode, MeteringMode, MeteringSettings, Mix, Scene, ViewShading,
};
use crate::solve::groups::{self, MeshLights};
use crate::solve::{Progress, ProgressiveSolver, Solution, StopReason};
use crate::view::{RadianceImage, Samples, rasterize};
use glam::Vec3;
use rayon::prelude::*;
use std::time::Instant;

/// Everything a render produced, kept for writing and inspection.
pub struct Rendered {
    /// The element mesh.
    pub mesh: Mesh,
    /// The ray caster over it.
    pub caster: RayCaster,
    /// The radiosity solution.
    pub solution: Solution,
    /// What adaptive meshing did (`None` for a uniform mesh or a loaded
    /// solution).
    pub refinement: Option<RefinementStats>,
    /// The diffusors and m.
    pub metering: Metering,
    /// The display mapping applied to `image`: incident metering's clip(c·m·L)
    /// or the reflected-light baseline the scene asks for.
    pub mapping: Mapping,
    /// The mode that chose `mapping` (a baseline falls back to `Incident` on
    /// an image with no light).
    pub metering_mode: MeteringMode,
    /// The raw radiance image.
    pub image: RadianceImage,
    /// Seconds per phase (load and write are filled in by the caller).
    pub times: PhaseTimes,
}

/// A scene cut into elements with its BVH: ready to solve, or to take a saved
/// solution.
pub struct Prepared {
    /// The element mesh.
    pub mesh: Mesh,
    /// The ray caster over it.
    pub caster: RayCaster,
    /// Seconds per phase so far (mesh and bvh).
    pub times: PhaseTimes,
}

/// A scene with its radiosity solution: everything a view, an export or a saved
/// solution is made from.
pub struct Solved {
    /// The element mesh.
    pub mesh: Mesh,
    /// The ray caster over it.
    pub caster: RayCaster,
    /// The radiosity solution.
    pub solution: Solution,
    /// What adaptive meshing did (`None` for a uniform mesh or a loaded
    /// solution).
    pub refinement: Option<RefinementStats>,
    /// Seconds per phase so far (mesh, bvh and solve).
    pub times: PhaseTimes,
    /// With more than one light group, each group's solution (in the order
    /// of `mesh.light_groups.names`), of which `solution` is the mix; empty
    /// with one group, whose solution `solution` is.
    pub group_solutions: Vec<Solution>,
}

/// Meshes a scene and builds its BVH.
///
/// Errors from here on are about the scene as a whole, so they name its file.
pub fn prepare(scene: &Scene) -> Result<Prepared> {
    prepare_unnamed(scene).map_err(|e| e.in_file(&scene.source))
}

fn prepare_unnamed(scene: &Scene) -> Result<Prepared> {
    let mut times = PhaseTimes::default();
    let t = Instant::now();
    let mesh = Mesh::build(scene, scene.element_size)?;
    times.mesh = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let caster = RayCaster::new(&mesh);
    times.bvh = t.elapsed().as_secs_f64();
    Ok(Prepared {
        mesh,
        caster,
        times,
    })
}

impl Prepared {
    /// Solves with the scene's solver settings; `observer` as in [`render`].
    ///
    /// With more than one light group, the mesh is fixed first (adaptive
    /// meshing refines on the solve with every light on) and each group is
    /// then solved on it alone: `solution` is their sum, every group at 1.
    pub fn solve(self, scene: &Scene, observer: impl FnMut(&Progress) -> bool) -> Result<Solved> {
        if self.mesh.light_groups.len() > 1 {
            return self.solve_groups(scene, observer);
        }
        let mut times = self.times;
        let t = Instant::now();
        let (mesh, solution, refinement) = match scene.meshing.mode {
            MeshingMode::Uniform => {
                let solution = ProgressiveSolver::new(&self.mesh, &self.caster, &scene.solver)
                    .map_err(|e| e.in_file(&scene.source))?
                    .run(observer);
                (self.mesh, solution, None)
            }
            MeshingMode::Adaptive => {
                let refined = refine::solve(
                    self.mesh,
                    &self.caster,
                    &scene.solver,
                    &scene.meshing,
                    observer,
                )
                .map_err(|e| e.in_file(&scene.source))?;
                (refined.mesh, refined.solution, Some(refined.stats))
            }
        };
        times.solve = t.elapsed().as_secs_f64();
        Ok(Solved {
            mesh,
            caster: self.caster,
            solution,
            refinement,
            times,
            group_solutions: Vec::new(),
        })
    }

    /// [`Prepared::solve`] of a scene of several light groups: one mesh for
    /// all (the solutions are added vertex by vertex), refined, with adaptive
    /// meshing, on the solve with every light on, so that it resolves every
    /// group's shadows where they show with all lights on; then one solve per
    /// group on it, from scratch, with only that group's lights. After an
    /// interruption the groups not yet solved keep their light unshot (shown
    /// as the ambient term), as an interrupted solve's remaining power is.
    fn solve_groups(
        self,
        scene: &Scene,
        mut observer: impl FnMut(&Progress) -> bool,
    ) -> Result<Solved> {
        let mut times = self.times;
        let t = Instant::now();
        let in_file = |e: crate::Error| e.in_file(&scene.source);
        let mut interrupted = false;
        let (mut mesh, refinement) = match scene.meshing.mode {
            MeshingMode::Uniform => (self.mesh, None),
            MeshingMode::Adaptive => {
                let refined = refine::solve(
                    self.mesh,
                    &self.caster,
                    &scene.solver,
                    &scene.meshing,
                    &mut observer,
                )
                .map_err(in_file)?;
                interrupted = refined.solution.stats.stop_reason == StopReason::Interrupted;
                (refined.mesh, Some(refined.stats))
            }
        };
        let lights = MeshLights::of(&mesh);
        let count = mesh.light_groups.len();
        let mut group_solutions = Vec::with_capacity(count);
        for g in 0..count {
            let name = &mesh.light_groups.names[g];
            if !lights.group_emits(&mesh, g as u32) {
                return Err(in_file(crate::Error::invalid(
                    format!("light group '{name}'"),
                    "none of its lights emits anything on the mesh (zero intensity, or faces skipped as degenerate)",
                )));
            }
            lights.apply(&mut mesh, &groups::only(g, count));
            let solver =
                ProgressiveSolver::new(&mesh, &self.caster, &scene.solver).map_err(in_file)?;
            let solution = if interrupted {
                solver.finish(StopReason::Interrupted, 0, 0.0)
            } else {
                let s = solver.run(&mut observer);
                interrupted = s.stats.stop_reason == StopReason::Interrupted;
                s
            };
            group_solutions.push(solution);
        }
        lights.restore(&mut mesh);
        let mut solution = groups::mixed(&group_solutions, &vec![1.0; count]);
        times.solve = t.elapsed().as_secs_f64();
        // The whole solve's time, the refinement's included, as one group's
        // solve reports it; shots and rays are the groups' (the refinement's
        // own solve is summarised in `refinement`).
        solution.stats.seconds = times.solve;
        Ok(Solved {
            mesh,
            caster: self.caster,
            solution,
            refinement,
            times,
            group_solutions,
        })
    }

    /// Loads a solution saved by `solve --save` ([`crate::solution_file`]),
    /// which checks that it belongs to this scene's mesh.
    pub fn load_solution(self, path: &std::path::Path) -> Result<Solved> {
        let (mesh, mut group_solutions) = crate::solution_file::load(path, self.mesh)?;
        let solution = if group_solutions.len() == 1 {
            group_solutions.pop().expect("one solution")
        } else {
            groups::mixed(&group_solutions, &vec![1.0; group_solutions.len()])
        };
        Ok(Solved {
            mesh,
            caster: self.caster,
            solution,
            refinement: None,
            times: self.times,
            group_solutions,
        })
    }

    /// Dims the mesh's lights as `mix` asks (what the Monte Carlo reference
    /// then reads); `flag` names the mix in errors.
    pub fn mix_lights(&mut self, mix: &Mix, flag: &str) -> Result<()> {
        let weights = mix.per_group(&self.mesh.light_groups.names, flag)?;
        MeshLights::of(&self.mesh).apply(&mut self.mesh, &weights);
        Ok(())
    }
}

/// Meshes and solves a scene; `observer` as in [`render`].
pub fn solve(scene: &Scene, observer: impl FnMut(&Progress) -> bool) -> Result<Solved> {
    prepare(scene)?.solve(scene, observer)
}

impl Solved {
    /// The solution of the light scene `mix`: each group's solution times its
    /// weight, summed, with the mesh's lights dimmed alike, so that what
    /// reads them directly (the emitters' own radiance in the view, the final
    /// gather's direct light, the sky it reads) follows the mix too. `flag`
    /// names the mix in errors (an unknown group, every weight 0).
    pub fn mixed(mut self, mix: &Mix, flag: &str) -> Result<Solved> {
        let weights = mix.per_group(&self.mesh.light_groups.names, flag)?;
        self.solution = if self.group_solutions.is_empty() {
            groups::mixed(std::slice::from_ref(&self.solution), &weights)
        } else {
            groups::mixed(&self.group_solutions, &weights)
        };
        MeshLights::of(&self.mesh).apply(&mut self.mesh, &weights);
        Ok(self)
    }

    /// The solutions to save: each group's, in the order of
    /// `mesh.light_groups.names` (one group: `solution`).
    pub fn saved_solutions(&self) -> Vec<&Solution> {
        if self.group_solutions.is_empty() {
            vec![&self.solution]
        } else {
            self.group_solutions.iter().collect()
        }
    }

    /// Places the scene's diffusors and computes m.
    pub fn meter(&self, scene: &Scene) -> Result<Metering> {
        self.meter_through(&scene.metering, scene, &scene.camera)
    }

    /// Places the diffusors `settings` asks for as seen through `camera` and
    /// computes m.
    pub fn meter_through(
        &self,
        settings: &MeteringSettings,
        scene: &Scene,
        camera: &Camera,
    ) -> Result<Metering> {
        let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
        meter(
            settings,
            camera,
            &self.mesh,
            &self.caster,
            &self.solution,
            &names,
        )
        .map_err(|e| e.in_file(&scene.source))
    }

    /// Meters and rasterizes the scene's view of this solution, shaded as
    /// its `shading.view` says ([`RenderOptions::for_scene`]).
    pub fn render(self, scene: &Scene) -> Result<Rendered> {
        self.render_with(scene, &RenderOptions::for_scene(scene))
    }

    /// [`Solved::render`] with options.
    ///
    /// One E for the view and the diffusors: with a gather (`metering.gather`,
    /// or `options.view_gather` in its place) both are gathered with it, the
    /// view at every vertex and each diffusor where it sits; without one both
    /// read the interpolated solution. So under homogeneous light a surface of
    /// albedo a displays as a either way.
    pub fn render_with(self, scene: &Scene, options: &RenderOptions) -> Result<Rendered> {
        let mut times = self.times.clone();
        let settings = options.metering(scene);
        let t = Instant::now();
        let radiance = self.raster_radiance(scene, &settings, options);
        times.raster = t.elapsed().as_secs_f64();
        let view = self.view(
            scene,
            &settings,
            &scene.camera,
            &radiance,
            options.samples,
            options.shading(),
        )?;
        times.meter = view.meter_seconds;
        times.raster += view.raster_seconds;

        Ok(Rendered {
            mesh: self.mesh,
            caster: self.caster,
            solution: self.solution,
            refinement: self.refinement,
            metering: view.metering,
            mapping: view.mapping,
            metering_mode: view.metering_mode,
            image: view.image,
            times,
        })
    }

    /// The radiance L = Le + ρ·E/π the view shows at every vertex: the
    /// solution's, or a final gather's when `settings` (from
    /// [`RenderOptions::metering`]) gathers, as its diffusors then do.
    pub fn vertex_radiance(&self, scene: &Scene, settings: &MeteringSettings) -> Vec<Vec3> {
        match settings.gather {
            None => (0..self.mesh.vertices.len())
                .map(|v| self.solution.radiance(&self.mesh, v))
                .collect(),
            Some(gather) => gathered_radiance(
                &self.mesh,
                &self.caster,
                &self.solution,
                gather,
                scene.solver.seed,
            ),
        }
    }

    /// The vertex radiance the rasterizer gets for a view with `options`:
    /// [`Solved::vertex_radiance`], or the solution's own when the view is
    /// gathered per pixel (the raster then only places the surfaces: coverage,
    /// back faces, the z-buffer the wireframe is tested against).
    pub fn raster_radiance(
        &self,
        scene: &Scene,
        settings: &MeteringSettings,
        options: &RenderOptions,
    ) -> Vec<Vec3> {
        if options.shading() != PixelShading::Interpolated {
            let own = MeteringSettings {
                gather: None,
                ..settings.clone()
            };
            self.vertex_radiance(scene, &own)
        } else {
            self.vertex_radiance(scene, settings)
        }
    }

    /// Meters (with `settings`) and rasterizes one view of this solution
    /// through `camera` (the scene's, or a camera path's frame), showing
    /// `radiance` per vertex, or shading every pixel sample as `shading` says.
    pub fn view(
        &self,
        scene: &Scene,
        settings: &MeteringSettings,
        camera: &Camera,
        radiance: &[Vec3],
        samples: Samples,
        shading: PixelShading,
    ) -> Result<View> {
        let t = Instant::now();
        let mut metering = self.meter_through(settings, scene, camera)?;
        let meter_seconds = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let mut image = if shading == PixelShading::Interpolated {
            rasterize(camera, &self.mesh, radiance, samples)
        } else {
            crate::view::rasterize_keeping_pieces(camera, &self.mesh, radiance, samples)
        };
        match shading {
            PixelShading::Interpolated => {}
            PixelShading::Gather(per_pixel) => {
                image.pixels = crate::view::pixel_gather::gather_pixels(
                    camera,
                    &self.mesh,
                    &self.caster,
                    &self.solution,
                    per_pixel,
                    &image,
                    scene.solver.seed,
                );
            }
            PixelShading::Direct(rays) => {
                image.pixels = crate::view::pixel_direct::direct_pixels(
                    camera,
                    &self.mesh,
                    &self.caster,
                    &self.solution,
                    rays,
                    &image,
                    scene.solver.seed,
                );
            }
        }
        // Printed and reported with the view's other warnings.
        metering
            .warnings
            .extend(image.back_face_warning(|o| scene.objects[o as usize].name.as_str()));
        let (mapping, metering_mode) = Mapping::choose(settings.mode, &metering, &image.pixels);
        Ok(View {
            metering,
            mapping,
            metering_mode,
            image,
            meter_seconds,
            raster_seconds: t.elapsed().as_secs_f64(),
        })
    }
}

/// One metered, rasterized view of a solution.
pub struct View {
    /// The diffusors and m, for this view's camera.
    pub metering: Metering,
    /// The display mapping chosen for `image`.
    pub mapping: Mapping,
    /// The mode that chose `mapping`.
    pub metering_mode: MeteringMode,
    /// The raw radiance image.
    pub image: RadianceImage,
    /// Seconds spent metering.
    pub meter_seconds: f64,
    /// Seconds spent rasterizing and choosing the mapping.
    pub raster_seconds: f64,
}

/// Meshes, solves, meters and rasterizes a scene. `observer` sees every shot and
/// may stop the solve early by returning false (the result is then the current
/// anytime solution).
pub fn render(scene: &Scene, observer: impl FnMut(&Progress) -> bool) -> Result<Rendered> {
    solve(scene, observer)?.render(scene)
}

/// Choices of a render beyond the scene file.
#[derive(Clone, Debug, Default)]
pub struct RenderOptions {
    /// Gather with these settings in place of `metering.gather`: the view at
    /// every vertex and the diffusors alike.
    pub view_gather: Option<GatherSettings>,
    /// Samples per pixel along each axis (default 4 × 4, box-filtered).
    pub samples: Samples,
    /// Shade the view by a final gather at every pixel sample with these
    /// rays per pixel, and meter the diffusors by the same gather (in place
    /// of `view_gather` and `metering.gather`).
    pub pixel_gather: Option<GatherSettings>,
    /// Shade the view with the direct light at every pixel sample (this many
    /// shadow rays per emitter per pixel) and the indirect light interpolated
    /// from the solution ([`crate::view::pixel_direct`]); the diffusors are
    /// metered as without it. Ignored when `pixel_gather` is set.
    pub pixel_direct: Option<u32>,
}

/// How a view's pixels get their radiance.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum PixelShading {
    /// The vertices' radiance, interpolated by the rasterizer.
    #[default]
    Interpolated,
    /// A final gather at every pixel sample, with these rays per pixel
    /// ([`crate::view::pixel_gather`]).
    Gather(GatherSettings),
    /// The direct light at every pixel sample, with this many shadow rays per
    /// emitter per pixel, the indirect light interpolated
    /// ([`crate::view::pixel_direct`]).
    Direct(u32),
}

impl RenderOptions {
    /// The options the scene's `shading.view` asks for, with 4 × 4 samples:
    /// `PixelDirect(n)` is `pixel_direct: Some(n)`, `PixelGather(n)` a
    /// `pixel_gather` of n indirect rays split as `render --pixel-gather n`
    /// splits them ([`GatherSettings::with_indirect`]).
    pub fn for_scene(scene: &Scene) -> Self {
        let (pixel_direct, pixel_gather) = match scene.shading.view {
            ViewShading::Interpolated => (None, None),
            ViewShading::PixelDirect(rays) => (Some(rays), None),
            ViewShading::PixelGather(rays) => (None, Some(GatherSettings::with_indirect(rays))),
        };
        Self {
            pixel_direct,
            pixel_gather,
            ..Self::default()
        }
    }

    /// How these options shade the view's pixels.
    pub fn shading(&self) -> PixelShading {
        match (self.pixel_gather, self.pixel_direct) {
            (Some(g), _) => PixelShading::Gather(g),
            (None, Some(rays)) => PixelShading::Direct(rays),
            (None, None) => PixelShading::Interpolated,
        }
    }

    /// The scene's metering settings with these options' gather in place of
    /// `metering.gather`: what the view and its diffusors both use.
    pub fn metering(&self, scene: &Scene) -> MeteringSettings {
        MeteringSettings {
            gather: self
                .pixel_gather
                .or(self.view_gather)
                .or(scene.metering.gather),
            ..scene.metering.clone()
        }
    }
}

/// [`render`] with options.
pub fn render_with(
    scene: &Scene,
    options: &RenderOptions,
    observer: impl FnMut(&Progress) -> bool,
) -> Result<Rendered> {
    solve(scene, observer)?.render_with(scene, options)
}

/// Radiance L = Le + ρ·E/π at every vertex with E from a final gather there.
pub fn gathered_radiance(
    mesh: &Mesh,
    caster: &RayCaster,
    solution: &Solution,
    settings: GatherSettings,
    seed: u64,
) -> Vec<Vec3> {
    let gather = FinalGather::new(mesh, caster, solution, settings, seed);
    mesh.vertices
        .par_iter()
        .enumerate()
        .map(|(v, vertex)| {
            let piece = &mesh.pieces[vertex.piece as usize];
            let patch = &mesh.patches[piece.patch as usize];
            let e = gather
                .gather(vertex.position, piece.normal, piece.patch, v as u64)
                .irradiance;
            patch.radiance(e)
        })
        .collect()
}

impl Rendered {
    /// The run's report.
    pub fn report(&self, scene: &Scene) -> Report {
        Report::new(
            scene,
            &self.mesh,
            &self.solution,
            self.refinement.as_ref(),
            Some(&self.metering),
            self.times.clone(),
        )
        .with_display(self.mapping, self.metering_mode)
    }
}
