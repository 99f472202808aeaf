//! Progressive refinement (Cohen, Chen, Wallace & Greenberg 1988).
//!
//! State per vertex: accumulated irradiance E and unshot irradiance ΔE (W·m⁻²).
//! A patch's unshot power is P = [πLe·A if its emission is unshot] + ρ·∫ΔE dA.
//! Each shot takes the patch with the largest P (summed over channels), freezes its
//! unshot radiosity into a [`Shot`], zeroes it, and adds what the estimator delivers
//! to every other vertex's E and ΔE. It stops when ΣP / Φ_emitted falls below the
//! residual, or at the shot limit, or when the caller's observer says stop.
//!
//! Energy bookkeeping (per channel, in f64): emitted = absorbed + unshot + lost,
//! where `lost` is the power a shot sent that no receiver took: what escapes
//! through openings, plus the form factors' quadrature error (in a closed scene
//! it is that error alone, and may have either sign).
//!
//! Point and spot lights ([`Mesh::point_lights`]) shoot first, once each, in
//! order: a shot that delivers every vertex the light's exact direct irradiance
//! ([`point_light`]), added to E and ΔE as a patch shot's is, so the surfaces
//! it lit shoot on. A light's power Φ = ∫ I(ω) dω is emitted, and counts as
//! unshot until it shoots; what no vertex took is lost.
//!
//! The sky ([`Mesh::sky`]) shoots before them: every vertex receives its direct
//! sky irradiance E_sky ([`sky`]), added to E and ΔE in the same way. The sky's
//! power is what it delivered, Σ E_sky·w over vertices (w the area weights),
//! booked as emitted when it shoots (its own line, `sky_power`), so nothing of
//! it is lost by definition; `lost` then counts, besides the quadrature error,
//! the light the surfaces reflect back out through the openings. Until it
//! shoots, its unoccluded bound π·L_max·ΣA stands for it, as emitted and
//! unshot, so that the first residual test shoots it.

pub mod groups;
pub mod hidden;

use crate::error::{Error, Result};
use crate::form_factor::{FormFactorEstimator, Shooting, Shot, SourceToVertex, point_light, sky};
use crate::mesh::{Mesh, projection};
use crate::random;
use crate::ray_caster::RayCaster;
use crate::scene::{EstimatorKind, SolverSettings, SourceRadiosity};
use glam::{DVec3, Vec3};
use serde::Serialize;
use std::borrow::Cow;
use std::f64::consts::PI;
use std::time::Instant;

/// Why the solve stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Unshot power fell below the residual.
    Converged,
    /// The shot limit was reached first.
    ShotLimit,
    /// The caller stopped it (the result is still a valid anytime solution).
    Interrupted,
}

/// What one solve did.
#[derive(Clone, Debug, Serialize)]
pub struct SolveStats {
    /// Shots taken.
    pub shots: usize,
    /// Rays cast (shadow rays of all shots).
    pub rays: u64,
    /// Unshot power / emitted power at the stop (channels summed).
    pub unshot_fraction: f64,
    /// Why it stopped.
    pub stop_reason: StopReason,
    /// Emitted power Φ = Σ πLe·A, W per channel.
    pub emitted_power: [f64; 3],
    /// Power absorbed by surfaces, W per channel: Σ (1 − ρ)·∫E dA.
    pub absorbed_power: [f64; 3],
    /// Unshot power at the stop, W per channel.
    pub unshot_power: [f64; 3],
    /// Power shot but received by no vertex, W per channel (see module docs).
    pub lost_power: [f64; 3],
    /// Power the sky delivered to surfaces, Σ E_sky·A, W per channel: part of
    /// `emitted_power` (zero without a sky).
    pub sky_power: [f64; 3],
    /// Wall time of the shooting loop, seconds (with adaptive meshing: of the
    /// whole refinement, re-gathers included; see [`crate::refine`]).
    pub seconds: f64,
}

/// A (possibly unconverged) radiosity solution on a mesh's vertices.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Irradiance E per vertex, W·m⁻², without the ambient term.
    pub irradiance: Vec<Vec3>,
    /// Unshot irradiance ΔE per vertex, W·m⁻².
    pub unshot: Vec<Vec3>,
    /// Per patch: whether its emission πLe is still unshot.
    pub emission_pending: Vec<bool>,
    /// Ambient irradiance added for display and metering, W·m⁻² (zero when the
    /// ambient term is off).
    pub ambient: Vec3,
    /// What the solve did.
    pub stats: SolveStats,
}

impl Solution {
    /// Irradiance at vertex `v` as displayed and metered (with ambient), W·m⁻².
    #[inline]
    pub fn shown_irradiance(&self, v: usize) -> Vec3 {
        self.irradiance[v] + self.ambient
    }

    /// Outgoing radiance at vertex `v` (with ambient), W·sr⁻¹·m⁻²:
    /// L = Le + ρ·E/π.
    #[inline]
    pub fn radiance(&self, mesh: &Mesh, v: usize) -> Vec3 {
        let patch = &mesh.patches[mesh.pieces[mesh.vertices[v].piece as usize].patch as usize];
        patch.emission + patch.reflectance * self.shown_irradiance(v) / std::f32::consts::PI
    }
}

/// Progress after a shot.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Shots taken so far.
    pub shots: usize,
    /// Current unshot fraction.
    pub unshot_fraction: f64,
    /// The stopping threshold.
    pub residual: f64,
}

/// What a solve carries over when its mesh is refined: everything per vertex
/// and per patch that the solver cannot recompute from the mesh.
///
/// This is the solver's public face to mesh refinement ([`crate::refine`]):
/// read it with [`ProgressiveSolver::state`], take it with
/// [`ProgressiveSolver::into_state`], and continue from it, on the same or a
/// refined mesh, with [`ProgressiveSolver::resume`]. Invariant: the per-vertex
/// arrays have one entry per vertex of the mesh the solver runs on, the
/// per-patch ones one per patch.
#[derive(Clone, Debug)]
pub struct SolverState {
    /// Irradiance E per vertex, W·m⁻².
    pub irradiance: Vec<Vec3>,
    /// Unshot irradiance ΔE per vertex, W·m⁻².
    pub unshot: Vec<Vec3>,
    /// Per patch: whether its emission is still unshot.
    pub emission_pending: Vec<bool>,
    /// Emitted power, W per channel.
    pub emitted: DVec3,
    /// Power shot but received by no vertex, W per channel.
    pub lost: DVec3,
    /// Shots taken since the solve began (over every mesh it ran on).
    pub shots: usize,
    /// Per patch: the jitter seed of its first shot, if it has shot (a
    /// re-gather of new vertices samples an emitter as its emission shot did,
    /// so that new and old vertices see the same shadow samples and agree).
    pub first_shot_seeds: Vec<Option<u64>>,
    /// How many of the mesh's point lights have shot (they shoot first, in
    /// order).
    pub point_lights_shot: usize,
    /// Whether the mesh's sky has shot (before the point lights).
    pub sky_shot: bool,
    /// The power the sky delivered when it shot, W per channel.
    pub sky_power: DVec3,
}

/// The progressive refinement solver.
pub struct ProgressiveSolver<'a> {
    mesh: &'a Mesh,
    caster: &'a RayCaster,
    estimator: Box<dyn FormFactorEstimator + 'a>,
    settings: SolverSettings,
    /// What a refinement carries over; the rest is recomputed from it.
    state: SolverState,
    patch_power: Vec<DVec3>,
    total_area: f64,
    /// With overshooting: per patch, [πLe·A if pending] + ρ·∫|ΔE| dA. Signed
    /// unshot can cancel within a patch, so selection and stopping use this.
    patch_magnitude: Vec<DVec3>,
    /// Per vertex: covered by a surface from every side ([`hidden`]); empty
    /// unless `fill_hidden` is on.
    hidden: Vec<bool>,
}

impl<'a> ProgressiveSolver<'a> {
    /// A solver with the estimator the settings name (`solver.estimator`).
    /// Fails when nothing in the scene emits.
    pub fn new(mesh: &'a Mesh, caster: &'a RayCaster, settings: &SolverSettings) -> Result<Self> {
        let estimator: Box<dyn FormFactorEstimator> = match settings.estimator {
            EstimatorKind::Vertex => Box::new(SourceToVertex {
                far_field: settings.far_field,
                visibility_stride: settings.visibility_stride,
            }),
            EstimatorKind::Shooting => Box::new(Shooting {
                rays: settings.shooting_rays,
            }),
        };
        Self::with_estimator(mesh, caster, settings, estimator)
    }

    /// A solver with a given estimator.
    pub fn with_estimator(
        mesh: &'a Mesh,
        caster: &'a RayCaster,
        settings: &SolverSettings,
        estimator: Box<dyn FormFactorEstimator + 'a>,
    ) -> Result<Self> {
        let patch_power: Vec<DVec3> = mesh
            .patches
            .iter()
            .map(|p| PI * p.emission.as_dvec3() * p.area as f64)
            .collect();
        let emitted: DVec3 = patch_power.iter().sum::<DVec3>()
            + mesh.point_lights.iter().map(|l| l.power()).sum::<DVec3>();
        if emitted.element_sum() <= 0.0 && mesh.sky.is_none() {
            return Err(Error::invalid(
                "scene",
                "nothing emits light: add a sky (`sky: Uniform((1, 1, 1))`, light from every direction the model leaves open), give a material an `emission` (or an MTL `Ke`), or add a light to `lights`",
            ));
        }
        let n = mesh.vertices.len();
        let hidden = if settings.fill_hidden {
            hidden::hidden_vertices(mesh, caster)
        } else {
            Vec::new()
        };
        Ok(Self {
            mesh,
            caster,
            estimator,
            settings: settings.clone(),
            state: SolverState {
                irradiance: vec![Vec3::ZERO; n],
                unshot: vec![Vec3::ZERO; n],
                emission_pending: mesh
                    .patches
                    .iter()
                    .map(|p| p.emission.max_element() > 0.0)
                    .collect(),
                emitted,
                lost: DVec3::ZERO,
                shots: 0,
                first_shot_seeds: vec![None; mesh.patches.len()],
                point_lights_shot: 0,
                sky_shot: false,
                sky_power: DVec3::ZERO,
            },
            total_area: mesh.patches.iter().map(|p| p.area as f64).sum(),
            patch_magnitude: patch_power.clone(),
            patch_power,
            hidden,
        })
    }

    /// Continues a solve on `mesh` from `state` (whose per-vertex arrays must
    /// match `mesh`, e.g. carried over a refinement): patch powers are
    /// recomputed from the vertices with `mesh`'s area weights.
    pub fn resume(
        mesh: &'a Mesh,
        caster: &'a RayCaster,
        settings: &SolverSettings,
        state: SolverState,
    ) -> Result<Self> {
        let mut solver = Self::new(mesh, caster, settings)?;
        if state.irradiance.len() != mesh.vertices.len()
            || state.unshot.len() != mesh.vertices.len()
            || state.emission_pending.len() != mesh.patches.len()
            || state.point_lights_shot > mesh.point_lights.len()
        {
            return Err(Error::invalid(
                "solver state",
                "does not fit the mesh it is resumed on",
            ));
        }
        let booked_unshot = solver.booked(&state.unshot).into_owned();
        for (j, patch) in mesh.patches.iter().enumerate() {
            let pending = state.emission_pending[j];
            let emission = if pending {
                PI * patch.emission.as_dvec3() * patch.area as f64
            } else {
                DVec3::ZERO
            };
            let (mut power, mut magnitude) = (emission, emission);
            let rho = patch.reflectance.as_dvec3();
            for pc in &mesh.pieces[patch.pieces.start as usize..patch.pieces.end as usize] {
                for v in pc.first_vertex..pc.first_vertex + pc.vertex_count() {
                    let (de, w) = (
                        state.unshot[v as usize],
                        mesh.vertices[v as usize].area_weight,
                    );
                    power += rho * booked_unshot[v as usize].as_dvec3() * w as f64;
                    magnitude += rho * de.abs().as_dvec3() * w as f64;
                }
            }
            solver.patch_power[j] = power;
            solver.patch_magnitude[j] = magnitude;
        }
        solver.state = state;
        Ok(solver)
    }

    /// The state to carry over a refinement of the mesh.
    pub fn into_state(self) -> SolverState {
        self.state
    }

    /// The state as it stands (for reading, e.g. to gather from the shots so
    /// far; [`ProgressiveSolver::resume`] is the way to change it).
    pub fn state(&self) -> &SolverState {
        &self.state
    }

    /// Irradiance E per vertex so far, W·m⁻² (no ambient).
    pub fn irradiance(&self) -> &[Vec3] {
        &self.state.irradiance
    }

    /// The ambient irradiance the current unshot power gives (zero when the
    /// ambient term is off), W·m⁻².
    pub fn ambient(&self) -> Vec3 {
        if self.settings.ambient {
            ambient_irradiance(
                self.mesh,
                self.patch_power.iter().sum::<DVec3>() + self.pending_light_power(),
            )
        } else {
            Vec3::ZERO
        }
    }

    /// Unshot power / emitted power, channels summed. With overshooting, unshot
    /// power may be negative; its magnitude counts.
    pub fn unshot_fraction(&self) -> f64 {
        (self
            .selection_power()
            .iter()
            .map(|p| p.abs().element_sum())
            .sum::<f64>()
            + self.pending_light_power().element_sum())
            / self.emitted().element_sum().max(f64::MIN_POSITIVE)
    }

    /// The emitted power, W per channel, with a sky that has not shot yet
    /// standing at its bound ([`Self::pending_sky_power`]).
    fn emitted(&self) -> DVec3 {
        self.state.emitted + self.pending_sky_power()
    }

    /// What the sky will deliver at most while it has not shot, W per
    /// channel: π·L_max over every surface, the irradiance of an unoccluded
    /// receiver under its brightest radiance; zero once it has shot.
    fn pending_sky_power(&self) -> DVec3 {
        match &self.mesh.sky {
            Some(s) if !self.state.sky_shot => PI * s.max_radiance().as_dvec3() * self.total_area,
            _ => DVec3::ZERO,
        }
    }

    /// The power of the lights (the sky, point lights) that have not shot
    /// yet, W per channel.
    fn pending_light_power(&self) -> DVec3 {
        self.pending_sky_power()
            + self.mesh.point_lights[self.state.point_lights_shot..]
                .iter()
                .map(|l| l.power())
                .sum::<DVec3>()
    }

    /// What shooter selection and stopping look at: the unshot power, or with
    /// overshooting its magnitude.
    fn selection_power(&self) -> &[DVec3] {
        if self.settings.overshoot {
            &self.patch_magnitude
        } else {
            &self.patch_power
        }
    }

    /// Takes one shot: the sky if it has not shot, else the next point light
    /// that has not shot, else the patch with the most unshot power (in
    /// magnitude).
    pub fn shoot_once(&mut self, delta: &mut [Vec3]) {
        let mesh = self.mesh;
        if let Some(s) = mesh.sky.as_ref().filter(|_| !self.state.sky_shot) {
            let side = sky::strata_side(self.settings.sky_rays);
            sky::distribute(s, mesh, self.caster, side, self.settings.seed, delta);
            let received = self.receive(delta);
            self.state.sky_shot = true;
            self.state.sky_power = received;
            self.state.emitted += received;
            self.state.shots += 1;
            return;
        }
        if let Some(light) = mesh.point_lights.get(self.state.point_lights_shot) {
            point_light::distribute(light, mesh, self.caster, delta);
            let received = self.receive(delta);
            self.state.lost += light.power() - received;
            self.state.point_lights_shot += 1;
            self.state.shots += 1;
            return;
        }
        let (j, _) = self.selection_power().iter().enumerate().fold(
            (0, f64::NEG_INFINITY),
            |best, (i, p)| {
                let s = p.abs().element_sum();
                if s > best.1 { (i, s) } else { best }
            },
        );
        let patch = &mesh.patches[j];
        let first = mesh.pieces[patch.pieces.start as usize].first_vertex as usize;
        let last = &mesh.pieces[patch.pieces.end as usize - 1];
        let end = (last.first_vertex + last.vertex_count()) as usize;
        // Overshooting: the shooter also sends, reflected, the irradiance the
        // other patches' unshot power will bring it in their next shots
        // (estimated as the mean unshot radiosity ΣP/ΣA, the first term of the
        // ambient series), and keeps it as a negative unshot to be corrected.
        let over = if self.settings.overshoot {
            let others: DVec3 = self.patch_power.iter().sum::<DVec3>() - self.patch_power[j];
            (others / self.total_area).as_vec3()
        } else {
            Vec3::ZERO
        };
        let over_power = patch.reflectance.as_dvec3() * over.as_dvec3() * patch.area as f64;
        if over != Vec3::ZERO {
            for u in &mut self.state.unshot[first..end] {
                *u += over;
            }
        }
        let seed = random::hash(self.settings.seed, &[self.state.shots as u64]);
        self.state.first_shot_seeds[j].get_or_insert(seed);
        let shot = Shot::new(
            mesh,
            j as u32,
            &self.state.unshot,
            &self.hidden,
            self.state.emission_pending[j],
            self.settings.shooter_cells,
            self.settings.source_radiosity_used(),
            seed,
        );
        let removed = self.patch_power[j] + over_power;
        self.patch_power[j] = -over_power;
        self.patch_magnitude[j] = over_power.abs();
        self.state.emission_pending[j] = false;
        self.state.unshot[first..end].fill(Vec3::ZERO - over);

        self.estimator.distribute(&shot, mesh, self.caster, delta);
        let received = self.receive(delta);
        self.state.lost += removed - received;
        self.state.shots += 1;
    }

    /// Adds what a shot delivered (`delta`, per vertex) to E and ΔE and to the
    /// receiving patches' unshot power; returns the power received.
    fn receive(&mut self, delta: &[Vec3]) -> DVec3 {
        let mesh = self.mesh;
        let booked = self.booked(delta);
        let mut received = DVec3::ZERO;
        for (v, (d, b)) in delta.iter().zip(booked.iter()).enumerate() {
            if *d == Vec3::ZERO && *b == Vec3::ZERO {
                continue;
            }
            let vertex = &mesh.vertices[v];
            let patch = mesh.pieces[vertex.piece as usize].patch as usize;
            self.state.irradiance[v] += *d;
            let before = self.state.unshot[v];
            self.state.unshot[v] += *d;
            let power = b.as_dvec3() * vertex.area_weight as f64;
            received += power;
            let rho = mesh.patches[patch].reflectance.as_dvec3();
            self.patch_power[patch] += rho * power;
            if self.settings.overshoot {
                let change = self.state.unshot[v].abs().as_dvec3() - before.abs().as_dvec3();
                self.patch_magnitude[patch] += rho * change * vertex.area_weight as f64;
            }
        }
        received
    }

    /// [`booked_values`] with this solver's mesh and settings.
    fn booked<'v>(&self, values: &'v [Vec3]) -> Cow<'v, [Vec3]> {
        booked_values(self.mesh, &self.settings, values)
    }

    /// Shoots until the residual, the shot limit, or until `observer` returns
    /// false after a shot; returns the solution.
    pub fn run(mut self, observer: impl FnMut(&Progress) -> bool) -> Solution {
        let start = Instant::now();
        self.caster.take_ray_count();
        let stop_reason = self.run_until(observer);
        let rays = self.caster.take_ray_count();
        self.finish(stop_reason, rays, start.elapsed().as_secs_f64())
    }

    /// Shoots until the residual, the shot limit (counting every shot since the
    /// solve began), or until `observer` returns false; says which.
    pub fn run_until(&mut self, mut observer: impl FnMut(&Progress) -> bool) -> StopReason {
        let mut delta = vec![Vec3::ZERO; self.mesh.vertices.len()];
        loop {
            if self.unshot_fraction() < self.settings.residual {
                return StopReason::Converged;
            }
            if self.state.shots >= self.settings.max_shots {
                return StopReason::ShotLimit;
            }
            self.shoot_once(&mut delta);
            let progress = Progress {
                shots: self.state.shots,
                unshot_fraction: self.unshot_fraction(),
                residual: self.settings.residual,
            };
            if !observer(&progress) {
                return StopReason::Interrupted;
            }
        }
    }

    /// The solution as it stands, with the given stop reason, ray count and time.
    pub fn finish(self, stop_reason: StopReason, rays: u64, seconds: f64) -> Solution {
        let mesh = self.mesh;
        let mut absorbed = DVec3::ZERO;
        for (v, e) in self.booked(&self.state.irradiance).iter().enumerate() {
            let vertex = &mesh.vertices[v];
            let rho = mesh.patches[mesh.pieces[vertex.piece as usize].patch as usize].reflectance;
            absorbed += ((Vec3::ONE - rho) * *e).as_dvec3() * vertex.area_weight as f64;
        }
        let unshot: DVec3 = self.patch_power.iter().sum::<DVec3>() + self.pending_light_power();
        let unshot_fraction = self.unshot_fraction();
        let emitted = self.emitted();
        let ambient = if self.settings.ambient {
            ambient_irradiance(mesh, unshot)
        } else {
            Vec3::ZERO
        };
        // What is shown are the vertices' point values (the bookkeeping
        // above is on them too), the hidden ones filled when asked.
        let irradiance = if self.hidden.is_empty() {
            self.state.irradiance
        } else {
            projection::filled_hidden(mesh, &self.state.irradiance, &self.hidden)
        };
        Solution {
            irradiance,
            unshot: self.state.unshot,
            emission_pending: self.state.emission_pending,
            ambient,
            stats: SolveStats {
                shots: self.state.shots,
                rays,
                unshot_fraction,
                stop_reason,
                emitted_power: emitted.to_array(),
                absorbed_power: absorbed.to_array(),
                unshot_power: unshot.to_array(),
                lost_power: self.state.lost.to_array(),
                sky_power: self.state.sky_power.to_array(),
                seconds,
            },
        }
    }
}

/// Per-vertex values as the books read them: the projection a shooter
/// reads its radiosity through ([`SourceRadiosity::Projected`]), linear, so
/// that what a patch is booked to hold is what it will shoot and the books
/// of many shots are the sum of theirs; else the values themselves. (With
/// `fill_hidden` the shots also fill hidden vertices; the books do not, and
/// `lost` takes the difference.)
fn booked_values<'v>(
    mesh: &Mesh,
    settings: &SolverSettings,
    values: &'v [Vec3],
) -> Cow<'v, [Vec3]> {
    if settings.source_radiosity_used() == SourceRadiosity::Projected {
        Cow::Owned(projection::projected_all(mesh, values, &[]))
    } else {
        Cow::Borrowed(values)
    }
}

/// What the books hold on the surfaces of `mesh` in `state`, W per channel:
/// absorbed plus reflected-unshot power, Σ w·[(1 − ρ)·E + ρ·ΔE], read as the
/// solver books them (through the projection with
/// [`SourceRadiosity::Projected`]). A refinement that changes the mesh
/// changes what the same light is booked as; the refiner moves the
/// difference to `lost` so that emitted = absorbed + unshot + lost holds.
pub fn booked_power(mesh: &Mesh, settings: &SolverSettings, state: &SolverState) -> DVec3 {
    let e = booked_values(mesh, settings, &state.irradiance);
    let de = booked_values(mesh, settings, &state.unshot);
    let mut total = DVec3::ZERO;
    for (v, vertex) in mesh.vertices.iter().enumerate() {
        let rho = mesh.patches[mesh.pieces[vertex.piece as usize].patch as usize].reflectance;
        total += ((Vec3::ONE - rho) * e[v] + rho * de[v]).as_dvec3() * vertex.area_weight as f64;
    }
    total
}

/// The ambient term: unshot power spread over all surfaces and reflected
/// indefinitely at the mean reflectance, as an irradiance (W·m⁻²):
/// ΣP / ΣA · 1/(1 − ρ̄), ρ̄ the area-weighted mean reflectance.
pub fn ambient_irradiance(mesh: &Mesh, unshot: DVec3) -> Vec3 {
    let area: f64 = mesh.patches.iter().map(|p| p.area as f64).sum();
    let rho: DVec3 = mesh
        .patches
        .iter()
        .map(|p| p.reflectance.as_dvec3() * p.area as f64)
        .sum::<DVec3>()
        / area;
    (unshot / area / (DVec3::ONE - rho)).as_vec3()
}

/// Solves a mesh with the scene's settings, without progress reporting.
pub fn solve(mesh: &Mesh, caster: &RayCaster, settings: &SolverSettings) -> Result<Solution> {
    Ok(ProgressiveSolver::new(mesh, caster, settings)?.run(|_| true))
}
