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
        patch.radiance(self.shown_irradiance(v))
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
    /// Top-level source cells over every patch shot so far (what replaying
    /// the shots at one point would cost, in cells).
    pub cells_shot: u64,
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
                cells_shot: 0,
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
        let j = self.next_shooter();
        let patch = &mesh.patches[j];
        let first = mesh.pieces[patch.pieces.start as usize].first_vertex as usize;
        let last = &mesh.pieces[patch.pieces.end as usize - 1];
        let end = (last.first_vertex + last.vertex_count()) as usize;
        // Overshooting: the shooter also sends, reflected, the irradiance the
        // other patches' unshot power will bring it in their next shots
        // (estimated as the mean unshot radiosity ΣP/ΣA, the first term of the
        // ambient series), and keeps it as a negative unshot to be corrected.
        // A patch whose unshot is such a correction (negative) shoots it as
        // it is: overshot again, a correction equal to its overshoot would
        // send nothing and leave the same correction behind, and the solve
        // would pick that patch again for ever (box-on-floor at ρ = 0.9 with
        // 32 cells stalled at 14 % unshot, `tests/stability/bright.rs`).
        let over = if self.settings.overshoot && self.patch_power[j].element_sum() > 0.0 {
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
        let cells = self.shot_cells(j);
        let shot = Shot::with_sign_rule(
            mesh,
            j as u32,
            &self.state.unshot,
            &self.hidden,
            self.state.emission_pending[j],
            cells,
            self.settings.source_radiosity_used(),
            seed,
            self.settings.overshoot,
        )
        .keeping_near_field();
        self.state.cells_shot += shot.cells.len() as u64;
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

    /// The patch that shoots next: the one with the most unshot power (in
    /// magnitude, channels summed; the first of equals).
    fn next_shooter(&self) -> usize {
        let (j, _) = self.selection_power().iter().enumerate().fold(
            (0, f64::NEG_INFINITY),
            |best, (i, p)| {
                let s = p.abs().element_sum();
                if s > best.1 { (i, s) } else { best }
            },
        );
        j
    }

    /// Top-level source cells asked of patch `j`'s shot now. An emission
    /// shot draws every shadow its light casts, penumbrae included, so it
    /// keeps all `shooter_cells`; a reflector's shot is sized by its power
    /// ([`importance_cells`]).
    fn shot_cells(&self, j: usize) -> usize {
        if self.state.emission_pending[j] {
            return self.settings.shooter_cells;
        }
        importance_cells(
            self.settings.shooter_cells,
            self.selection_power()[j].abs().element_sum()
                / self.emitted().element_sum().max(f64::MIN_POSITIVE),
            self.settings.full_cells_share,
        )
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

/// The fewest top-level source cells an importance-sized shot casts: one
/// per quadrant, so that its samples still span the shooter.
pub const MIN_SHOT_CELLS: usize = 4;

/// Source cells for a reflector shot that carries `share` of the emitted
/// power (unshot power / Φ, ≥ 0), at most `shooter_cells`.
///
/// Importance per shot: a shot's sampling error at a receiver (the
/// visibility and radiosity its cells stand for) is about c·P/n for a shot
/// of power P in n cells, so a fixed sum of the shots' errors costs the
/// fewest cells when n ∝ √P (minimise Σn subject to Σ c·P/n = const). A
/// shot carrying at least `full_share` of Φ keeps all `shooter_cells`;
/// weaker shots get `shooter_cells`·√(share / full_share), rounded up, and
/// never fewer than [`MIN_SHOT_CELLS`]. `full_share` = 0 turns it off.
pub fn importance_cells(shooter_cells: usize, share: f64, full_share: f64) -> usize {
    if full_share <= 0.0 || share >= full_share {
        return shooter_cells;
    }
    let scaled = (shooter_cells as f64 * (share.max(0.0) / full_share).sqrt()).ceil() as usize;
    scaled.clamp(MIN_SHOT_CELLS.min(shooter_cells), shooter_cells)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::scene;
    use crate::scene::Scene;

    /// A closed unit box whose six inward faces (1 m² each) all emit Le = 1
    /// and reflect ρ, meshed at 0.5 m, with 16 cells a shot and the exact
    /// rule; `solver` is spliced into the solver settings.
    fn furnace(rho: f32, solver: &str) -> Scene {
        scene(&format!(
            r#"(
            materials: {{ "wall": (reflectance: ({rho}, {rho}, {rho}), emission: (1, 1, 1)) }},
            objects: [ (name: "box", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: true), material: "wall") ],
            mesh: (element_size: 0.5, meshing: Uniform),
            solver: (shooter_cells: 16, residual: 1e-4, max_shots: 10000, {solver}),
        )"#
        ))
    }

    fn prepared(s: &Scene) -> (Mesh, RayCaster) {
        let mesh = Mesh::build(s, s.element_size).unwrap();
        let caster = RayCaster::new(&mesh);
        (mesh, caster)
    }

    /// The furnace with patch-average source radiosity: every patch shoots
    /// a uniform radiosity, and since Σ_k F(x → k) = 1 at every receiver the
    /// discrete solution is the continuous one, B = πLe/(1 − ρ) at every
    /// vertex. Bound: the unshot power U ≤ residual·Φ left at the stop
    /// (Φ = 6π) gives a patch (1 m²) an unshot radiosity ≤ U, whose light
    /// the ambient term only approximates: ≤ U/(1 − ρ) at a point, 6·residual
    /// of B; plus f32 rounding of the factors, ≤ 1e-4 relative (≤ 1 024
    /// edge terms per cell and receiver at ε ≈ 1.2e-7). With overshooting
    /// the same fixed point is reached.
    #[test]
    fn the_furnace_reaches_pi_le_over_one_minus_rho_at_every_vertex() {
        let mut checked = 0;
        for (rho, overshoot) in [(0.5f32, false), (0.5, true), (0.8, false)] {
            let s = furnace(
                rho,
                &format!("source_radiosity: PatchAverage, overshoot: {overshoot}"),
            );
            let (mesh, caster) = prepared(&s);
            let solution = solve(&mesh, &caster, &s.solver).unwrap();
            let stats = &solution.stats;
            assert_eq!(stats.stop_reason, StopReason::Converged);
            assert!(stats.unshot_fraction < 1e-4);
            let b = PI / (1.0 - rho as f64);
            let bound = (6.0 * 1e-4 + 1e-4) * b;
            for v in 0..mesh.vertices.len() {
                let e = solution.shown_irradiance(v);
                let radiosity = std::f32::consts::PI * solution.radiance(&mesh, v);
                for (c, r) in e.to_array().into_iter().zip(radiosity.to_array()) {
                    assert!(
                        (c as f64 - b).abs() < bound,
                        "ρ {rho}: vertex {v} E {c}, B {b}"
                    );
                    assert!(
                        (r as f64 - b).abs() < bound,
                        "ρ {rho}: vertex {v} radiosity {r}"
                    );
                }
                checked += 1;
            }
            // Φ = Σ πLe·A, six faces of 1 m² (f32 areas: 1e-6).
            for c in 0..3 {
                assert!((stats.emitted_power[c] - 6.0 * PI).abs() < 1e-6 * 6.0 * PI);
                // Bookkeeping (true by construction): emitted = absorbed +
                // unshot + lost, f32 per-vertex terms summed in f64 (1e-6).
                let books = stats.absorbed_power[c] + stats.unshot_power[c] + stats.lost_power[c];
                assert!(
                    (books - stats.emitted_power[c]).abs() < 1e-6 * stats.emitted_power[c],
                    "{books} against {}",
                    stats.emitted_power[c]
                );
                // The physics it stands for: a closed box loses only the
                // factors' rounding, 1e-4 of what was shot (≤ Φ/(1 − ρ)).
                assert!(stats.lost_power[c].abs() < 1e-4 * 6.0 * PI / (1.0 - rho as f64));
                // What is left unshot is shown as the ambient:
                // U/ΣA/(1 − ρ̄), ΣA = 6 m².
                let ambient = stats.unshot_power[c] / 6.0 / (1.0 - rho as f64);
                assert!((solution.ambient[c] as f64 - ambient).abs() < 1e-6 * b);
            }
            assert!(
                stats.unshot_power[0] > 0.0,
                "the solve stops before every last watt is shot"
            );
        }
        assert_eq!(checked, 3 * 54);
    }

    /// The ambient term's formula on two patches of different areas and
    /// reflectances: ΣP/ΣA/(1 − ρ̄) with ρ̄ area-weighted.
    #[test]
    fn the_ambient_is_the_unshot_power_over_the_area_and_one_minus_the_mean_reflectance() {
        let s = scene(
            r#"(
            materials: { "a": (reflectance: (0.2, 0.2, 0.2)), "b": (reflectance: (0.8, 0.8, 0.8)) },
            objects: [
                (name: "small", shape: Quad([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]), material: "a"),
                (name: "large", shape: Quad([(0, 0, 1), (0, 3, 1), (1, 3, 1), (1, 0, 1)]), material: "b"),
            ],
        )"#,
        );
        let mesh = Mesh::build(&s, 0.5).unwrap();
        // ρ̄ = (0.2·1 + 0.8·3)/4 = 0.65: 4 W over 4 m² shows as 1/0.35.
        let e = ambient_irradiance(&mesh, DVec3::new(4.0, 8.0, 0.0));
        let expected = [1.0 / 0.35, 2.0 / 0.35, 0.0];
        for (c, x) in e.to_array().into_iter().zip(expected) {
            assert!(
                (c - x as f32).abs() < 1e-6 * x as f32 + 1e-9,
                "{c} against {x}"
            );
        }
    }

    /// A floor of ρ = 0 under a point light of intensity I at height h:
    /// E = I cos³θ/h² at every vertex after the light's one shot, and what
    /// no vertex took is lost: Φ = 4πI = absorbed + lost. The light shoots
    /// first; tolerance: f32 rounding of a handful of operations, 1e-5.
    #[test]
    fn a_point_light_delivers_i_cos_cubed_over_h_squared_and_loses_what_misses_the_floor() {
        let s = scene(
            r#"(
            materials: { "black": (reflectance: (0, 0, 0)) },
            objects: [ (name: "floor", shape: Quad([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]), material: "black") ],
            lights: [ Point(position: (0.3, 0.6, 0.8), intensity: (2, 1, 0.5)) ],
            mesh: (element_size: 0.25, meshing: Uniform),
        )"#,
        );
        let (mesh, caster) = prepared(&s);
        let solver = ProgressiveSolver::new(&mesh, &caster, &s.solver).unwrap();
        assert!(
            (solver.unshot_fraction() - 1.0).abs() < 1e-12,
            "nothing shot yet"
        );
        // Unshot, the light's power stands as ambient: Φ/ΣA/(1 − 0), 1 m².
        let ambient = solver.ambient();
        for (c, i) in [2.0f32, 1.0, 0.5].into_iter().enumerate() {
            let phi = 4.0 * std::f32::consts::PI * i;
            assert!(
                (ambient[c] - phi).abs() < 1e-6 * phi,
                "{ambient} against {phi}"
            );
        }
        let solution = solver.run(|_| true);
        let stats = &solution.stats;
        assert_eq!((stats.shots, stats.stop_reason), (1, StopReason::Converged));
        assert_eq!(solution.ambient, Vec3::ZERO);
        let light = Vec3::new(0.3, 0.6, 0.8);
        for v in 0..mesh.vertices.len() {
            let (x, _) = crate::form_factor::receiver_point(&mesh, v);
            let d = light - x;
            let cos = d.z / d.length();
            let expected = Vec3::new(2.0, 1.0, 0.5) * cos.powi(3) / (0.8 * 0.8);
            let e = solution.irradiance[v];
            assert!(
                (e - expected).abs().max_element() < 1e-5 * expected.max_element(),
                "vertex {v}: {e} against {expected}"
            );
        }
        for (c, i) in [2.0, 1.0, 0.5].into_iter().enumerate() {
            let phi = 4.0 * PI * i;
            assert!((stats.emitted_power[c] - phi).abs() < 1e-6 * phi);
            assert_eq!(stats.unshot_power[c], 0.0);
            // The floor takes less than half the light (it is one side of
            // the light), and what it took is absorbed (ρ = 0).
            assert!(stats.absorbed_power[c] > 0.0 && stats.absorbed_power[c] < 0.5 * phi);
            let books = stats.absorbed_power[c] + stats.lost_power[c];
            assert!((books - phi).abs() < 1e-6 * phi);
        }
    }

    /// Under a uniform sky of radiance L an open floor receives πL at every
    /// vertex (it sees the whole sky); the sky's power is what it delivered,
    /// πL·A, booked as emitted. Until it shoots it stands at the same bound
    /// π·L·ΣA, as emitted and unshot, so the fraction starts at 1.
    #[test]
    fn a_uniform_sky_gives_an_open_floor_pi_l_and_books_what_it_delivered() {
        let s = scene(
            r#"(
            materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
            objects: [ (name: "floor", shape: Quad([(0, 0, 0), (2, 0, 0), (2, 1, 0), (0, 1, 0)]), material: "m") ],
            sky: Uniform((1, 2, 3)),
            mesh: (element_size: 0.5, meshing: Uniform),
            solver: (max_shots: 1),
        )"#,
        );
        let (mesh, caster) = prepared(&s);
        let solver = ProgressiveSolver::new(&mesh, &caster, &s.solver).unwrap();
        assert!((solver.unshot_fraction() - 1.0).abs() < 1e-12);
        // Standing at π·L·ΣA, the sky shows as the ambient πL/(1 − ρ).
        let ambient = solver.ambient();
        for (c, l) in [1.0f32, 2.0, 3.0].into_iter().enumerate() {
            let expected = std::f32::consts::PI * l / 0.5;
            assert!((ambient[c] - expected).abs() < 1e-6 * expected, "{ambient}");
        }
        let solution = solver.run(|_| true);
        let stats = &solution.stats;
        assert_eq!((stats.shots, stats.stop_reason), (1, StopReason::ShotLimit));
        let l = Vec3::new(1.0, 2.0, 3.0);
        for v in 0..mesh.vertices.len() {
            let e = solution.irradiance[v];
            assert!(
                (e - PI as f32 * l).abs().max_element() < 1e-5 * 3.0 * PI as f32,
                "vertex {v}: {e}"
            );
        }
        for c in 0..3 {
            let delivered = PI * l[c] as f64 * 2.0;
            assert!((stats.sky_power[c] - delivered).abs() < 1e-5 * delivered);
            assert_eq!(stats.emitted_power[c], stats.sky_power[c]);
            // The floor now holds ρ·E·A unshot; nothing was lost.
            assert!((stats.unshot_power[c] - 0.5 * delivered).abs() < 1e-5 * delivered);
            assert!((stats.absorbed_power[c] - 0.5 * delivered).abs() < 1e-5 * delivered);
            assert!(stats.lost_power[c].abs() < 1e-5 * delivered);
        }
        assert!((stats.unshot_fraction - 0.5).abs() < 1e-5);
    }

    /// Two lamps, 3 : 1 in power (Le = 6 and 2: not 1, which would hide a
    /// factor Le read as 1/Le), over a floor and a wall meeting at an open
    /// corner.
    fn room(solver: &str) -> Scene {
        scene(&room_text(solver))
    }

    fn room_text(solver: &str) -> String {
        format!(
            r#"(
            materials: {{
                "m": (reflectance: (0.6, 0.5, 0.4)),
                "dim": (reflectance: (0, 0, 0), emission: (2, 2, 2)),
                "bright": (reflectance: (0, 0, 0), emission: (6, 6, 6)),
            }},
            objects: [
                (name: "floor", shape: Quad([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]), material: "m"),
                (name: "wall", shape: Quad([(0, 0, 0), (0, 1, 0), (0, 1, 1), (0, 0, 1)]), material: "m"),
                (name: "dim", shape: Quad([(0.6, 0.1, 1), (0.6, 0.4, 1), (0.9, 0.4, 1), (0.9, 0.1, 1)]), material: "dim"),
                (name: "bright", shape: Quad([(0.2, 0.6, 1), (0.2, 0.9, 1), (0.5, 0.9, 1), (0.5, 0.6, 1)]), material: "bright"),
            ],
            mesh: (element_size: 0.25, meshing: Uniform),
            solver: (shooter_cells: 16, residual: 1e-3, max_shots: 200, {solver}),
        )"#
        )
    }

    fn patch_of(s: &Scene, mesh: &Mesh, name: &str) -> usize {
        let object = s.objects.iter().position(|o| o.name == name).unwrap() as u32;
        mesh.patches
            .iter()
            .position(|p| p.object == object)
            .unwrap()
    }

    #[test]
    fn the_patch_with_the_most_unshot_power_shoots_first() {
        let s = room("");
        let (mesh, caster) = prepared(&s);
        let mut solver = ProgressiveSolver::new(&mesh, &caster, &s.solver).unwrap();
        let (bright, dim) = (patch_of(&s, &mesh, "bright"), patch_of(&s, &mesh, "dim"));
        let mut delta = vec![Vec3::ZERO; mesh.vertices.len()];
        solver.shoot_once(&mut delta);
        let seeds = &solver.state().first_shot_seeds;
        assert!(seeds[bright].is_some() && seeds.iter().flatten().count() == 1);
        assert!(solver.state().emission_pending[dim] && !solver.state().emission_pending[bright]);
        solver.shoot_once(&mut delta);
        assert!(
            solver.state().first_shot_seeds[dim].is_some(),
            "then the dim lamp (3× less power than the bright one, more than any reflection)"
        );
        assert_eq!(solver.state().shots, 2);
    }

    /// The rule's shape: all cells at and above the full share, √ of the
    /// share below it (a quarter of the share, half the cells), never fewer
    /// than four nor more than asked, and off at a full share of 0.
    #[test]
    fn a_shots_cells_grow_as_the_root_of_its_share_of_the_power() {
        assert_eq!(importance_cells(64, 0.1, 0.1), 64);
        assert_eq!(importance_cells(64, 0.7, 0.1), 64);
        assert_eq!(importance_cells(64, 0.025, 0.1), 32);
        assert_eq!(importance_cells(64, 0.1 / 16.0, 0.1), 16);
        assert_eq!(importance_cells(64, 0.1 / 64.0, 0.1), 8);
        // √½ of 64 is 45.25: rounded up.
        assert_eq!(importance_cells(64, 0.05, 0.1), 46);
        assert_eq!(importance_cells(64, 1e-9, 0.1), MIN_SHOT_CELLS);
        assert_eq!(importance_cells(64, 0.0, 0.1), MIN_SHOT_CELLS);
        assert_eq!(
            importance_cells(64, 1e-9, 0.0),
            64,
            "a full share of 0 is off"
        );
        assert_eq!(importance_cells(2, 1e-9, 0.1), 2, "never more than asked");
        let mut last = 0;
        for k in 0..=200 {
            let n = importance_cells(64, k as f64 * 1e-3, 0.1);
            assert!(
                n >= last && n <= 64,
                "share {}: {n} after {last}",
                k as f64 * 1e-3
            );
            last = n;
        }
    }

    /// Shot by shot through a solve: each lamp's emission shot casts every
    /// cell; each reflector shot casts the cells its share of the power
    /// asks (the cells of a shot built with that count), fewer once it is
    /// weak; `cells_shot` adds them up. At a full share of 0.5 the dim
    /// lamp's emission (a quarter of Φ) still casts every cell. With a full
    /// share of 0 every shot casts all of them.
    #[test]
    fn emission_shots_keep_every_cell_and_weak_reflections_cast_fewer() {
        for (share, fewer) in [(0.1, true), (0.5, true), (0.0, false)] {
            let mut s = room("");
            s.solver.full_cells_share = share;
            let (mesh, caster) = prepared(&s);
            let mut solver = ProgressiveSolver::new(&mesh, &caster, &s.solver).unwrap();
            let mut delta = vec![Vec3::ZERO; mesh.vertices.len()];
            let (mut reflections, mut reduced) = (0, 0);
            while solver.unshot_fraction() >= s.solver.residual {
                let j = solver.next_shooter();
                let pending = solver.state.emission_pending[j];
                let asked = if pending || share == 0.0 {
                    16
                } else {
                    let p = solver.patch_power[j].element_sum() / solver.emitted().element_sum();
                    importance_cells(16, p, share)
                };
                let expected = Shot::new(
                    &mesh,
                    j as u32,
                    &solver.state.unshot,
                    &solver.hidden,
                    pending,
                    asked,
                    s.solver.source_radiosity_used(),
                    0,
                )
                .cells
                .len() as u64;
                let before = solver.state.cells_shot;
                solver.shoot_once(&mut delta);
                assert_eq!(solver.state.cells_shot - before, expected, "shot {j}");
                if !pending {
                    reflections += 1;
                    reduced += usize::from(asked < 16);
                }
            }
            assert!(reflections > 2);
            assert_eq!(
                reduced > 0,
                fewer,
                "{reduced} of {reflections} reflections reduced"
            );
        }
    }

    #[test]
    fn the_solve_stops_at_the_residual_the_shot_limit_or_when_the_observer_says() {
        let s = room("");
        let (mesh, caster) = prepared(&s);
        let converged = solve(&mesh, &caster, &s.solver).unwrap();
        assert_eq!(converged.stats.stop_reason, StopReason::Converged);
        assert!(converged.stats.unshot_fraction < 1e-3);
        assert!(converged.stats.shots > 2 && converged.stats.rays > 0);
        let mut limited = s.solver.clone();
        limited.max_shots = 3;
        let stats = solve(&mesh, &caster, &limited).unwrap().stats;
        assert_eq!((stats.shots, stats.stop_reason), (3, StopReason::ShotLimit));
        assert!(stats.unshot_fraction > 1e-3);
        let mut seen = Vec::new();
        let stopped = ProgressiveSolver::new(&mesh, &caster, &s.solver)
            .unwrap()
            .run(|p| {
                seen.push((p.shots, p.unshot_fraction));
                p.shots < 2
            });
        assert_eq!(
            (stopped.stats.shots, stopped.stats.stop_reason),
            (2, StopReason::Interrupted)
        );
        assert_eq!(seen.len(), 2);
        assert!(seen[1].1 < seen[0].1 && seen[0].1 < 1.0, "{seen:?}");
        assert_eq!(seen[1].1, stopped.stats.unshot_fraction);
    }

    /// A solve taken apart after a few shots and resumed on the same mesh
    /// recomputes its patches' unshot power from the vertices: the same
    /// unshot fraction and ambient as the solver it came from, to the f32
    /// rounding of the per-vertex values summed in f64 (a few ε = 6e-8:
    /// 1e-6), with and without overshooting
    /// (which selects by the magnitude). A state that does not fit is
    /// refused.
    #[test]
    fn a_resumed_solve_recomputes_the_same_books() {
        let mut checked = 0;
        // After one shot the dim lamp's emission is still pending; after
        // five every lamp has shot.
        for (overshoot, shots) in [(false, 1), (true, 1), (false, 5), (true, 5)] {
            let s = room(&format!("overshoot: {overshoot}"));
            let (mesh, caster) = prepared(&s);
            let mut solver = ProgressiveSolver::new(&mesh, &caster, &s.solver).unwrap();
            let mut delta = vec![Vec3::ZERO; mesh.vertices.len()];
            for _ in 0..shots {
                solver.shoot_once(&mut delta);
            }
            let (fraction, ambient) = (solver.unshot_fraction(), solver.ambient());
            let irradiance = solver.irradiance().to_vec();
            let mut resumed =
                ProgressiveSolver::resume(&mesh, &caster, &s.solver, solver.state().clone())
                    .unwrap();
            assert!(
                (resumed.unshot_fraction() - fraction).abs() < 1e-6 * fraction,
                "overshoot {overshoot}: {} against {fraction}",
                resumed.unshot_fraction()
            );
            assert!(
                (resumed.ambient() - ambient).abs().max_element() < 1e-6 * ambient.max_element()
            );
            assert!(ambient.max_element() > 0.0);
            assert_eq!(resumed.irradiance(), &irradiance[..]);
            assert_eq!(irradiance, resumed.state().irradiance);
            assert_eq!(irradiance.len(), mesh.vertices.len());
            assert_eq!(resumed.state().shots, shots);
            // Both go on alike: the same shooter, the same books after it.
            let mut other = vec![Vec3::ZERO; mesh.vertices.len()];
            solver.shoot_once(&mut delta);
            resumed.shoot_once(&mut other);
            assert_eq!(
                delta, other,
                "overshoot {overshoot}, after {shots}: the same shot"
            );
            let (a, b) = (solver.unshot_fraction(), resumed.unshot_fraction());
            assert!(
                (a - b).abs() < 1e-6 * a,
                "overshoot {overshoot}, after {shots} + 1: {b} against {a}"
            );
            let mut bad = resumed.state().clone();
            bad.unshot.pop();
            assert!(ProgressiveSolver::resume(&mesh, &caster, &s.solver, bad).is_err());
            let mut bad = resumed.state().clone();
            bad.irradiance.push(Vec3::ZERO);
            assert!(ProgressiveSolver::resume(&mesh, &caster, &s.solver, bad).is_err());
            let mut bad = resumed.state().clone();
            bad.emission_pending.push(false);
            assert!(ProgressiveSolver::resume(&mesh, &caster, &s.solver, bad).is_err());
            let mut bad = resumed.state().clone();
            bad.point_lights_shot = 1;
            assert!(ProgressiveSolver::resume(&mesh, &caster, &s.solver, bad).is_err());
            checked += 1;
        }
        assert_eq!(checked, 4);
    }

    /// The books with every source-radiosity rule: emitted = absorbed +
    /// unshot + lost (bookkeeping), and `booked_power` of the state at the
    /// stop is absorbed plus the patches' unshot power, as the solver booked
    /// them (through the projection with `Projected`), to the f32 rounding
    /// of the per-vertex terms summed in f64 (1e-6). The physics: a lamp
    /// over an open corner loses light, so lost is positive and under the
    /// lamps' power.
    #[test]
    fn booked_power_is_what_the_solver_booked_under_every_source_rule() {
        let mut checked = 0;
        // With overshooting too, on a room whose wall is 1.5 m² (the
        // overshot power is ρ·ΔB·A: a unit area would hide a wrong A).
        for (rule, overshoot) in [
            ("Interpolated", false),
            ("Projected", false),
            ("PatchAverage", false),
            ("Interpolated", true),
        ] {
            // A block on the floor casts an umbra, where a shot delivers
            // nothing to a vertex that the projection still books some of.
            let mut text = room_text(&format!("source_radiosity: {rule}, overshoot: {overshoot}"))
                .replace(
                    "objects: [",
                    r#"objects: [ (name: "block", shape: Box(min: (0.25, 0.55, 0), max: (0.45, 0.8, 0.3)), material: "m"),"#,
                );
            if overshoot {
                text = text.replace("(0, 1, 1), (0, 0, 1)", "(0, 1, 1.5), (0, 0, 1.5)");
            }
            let s = scene(&text);
            let (mesh, caster) = prepared(&s);
            let mut solver = ProgressiveSolver::new(&mesh, &caster, &s.solver).unwrap();
            let stop = solver.run_until(|p| p.shots < 6);
            assert_eq!(stop, StopReason::Interrupted);
            let booked = booked_power(&mesh, &s.solver, solver.state());
            let stats = solver.finish(stop, 0, 0.0).stats;
            for c in 0..3 {
                let emitted = stats.emitted_power[c];
                let books = stats.absorbed_power[c] + stats.unshot_power[c] + stats.lost_power[c];
                assert!((books - emitted).abs() < 1e-6 * emitted, "{rule}");
                let held = stats.absorbed_power[c] + stats.unshot_power[c];
                assert!(
                    (booked[c] - held).abs() < 1e-6 * emitted,
                    "{rule}: {} against {held}",
                    booked[c]
                );
                assert!(
                    stats.lost_power[c] > 0.0 && stats.lost_power[c] < emitted,
                    "{rule}"
                );
                // Overshooting leaves a negative unshot to be corrected.
                assert!(overshoot || stats.unshot_power[c] > 0.0, "{rule}");
            }
            checked += 1;
        }
        assert_eq!(checked, 4);
    }

    #[test]
    fn the_same_solution_at_one_and_two_threads() {
        let s = room("");
        let (mesh, caster) = prepared(&s);
        let at = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| solve(&mesh, &caster, &s.solver).unwrap())
        };
        let (one, two) = (at(1), at(2));
        assert_eq!(one.stats.shots, two.stats.shots);
        for (a, b) in one.irradiance.iter().zip(&two.irradiance) {
            assert_eq!(
                a.to_array().map(f32::to_bits),
                b.to_array().map(f32::to_bits)
            );
        }
    }

    #[test]
    fn a_scene_where_nothing_emits_is_refused_with_what_to_add() {
        let s = scene(
            r#"(
            materials: { "m": (reflectance: (0.5, 0.5, 0.5)) },
            objects: [ (name: "floor", shape: Quad([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]), material: "m") ],
        )"#,
        );
        let (mesh, caster) = prepared(&s);
        let error = ProgressiveSolver::new(&mesh, &caster, &s.solver)
            .err()
            .unwrap()
            .to_string();
        assert!(error.contains("nothing emits light"), "{error}");
    }

    /// What is shown and metered is E + ambient, and the outgoing radiance
    /// Le + ρ(E + ambient)/π; only emitters have emission to shoot. On an
    /// unconverged solve (3 shots), where the ambient is large. f32: 1e-6.
    #[test]
    fn shown_irradiance_and_radiance_add_the_ambient() {
        let s = room("");
        let (mesh, caster) = prepared(&s);
        let mut settings = s.solver.clone();
        settings.max_shots = 3;
        let solver = ProgressiveSolver::new(&mesh, &caster, &settings).unwrap();
        let pending: Vec<bool> = mesh.patches.iter().map(|p| p.emission.x > 0.0).collect();
        assert_eq!(solver.state().emission_pending, pending);
        let solution = solver.run(|_| true);
        assert!(
            solution.ambient.x > 0.1 * solution.irradiance.iter().map(|e| e.x).fold(0.0, f32::max)
        );
        let mut lamps = 0;
        for v in 0..mesh.vertices.len() {
            let patch = &mesh.patches[mesh.pieces[mesh.vertices[v].piece as usize].patch as usize];
            let shown = solution.irradiance[v] + solution.ambient;
            assert_eq!(solution.shown_irradiance(v), shown);
            let l = patch.emission + patch.reflectance * shown / std::f32::consts::PI;
            assert!(
                (solution.radiance(&mesh, v) - l).abs().max_element() < 1e-6 * l.max_element(),
                "vertex {v}"
            );
            lamps += usize::from(patch.emission.x > 0.0);
        }
        assert!(lamps > 0);
    }

    /// Stopped after the first of two point lights has shot, the second's
    /// power Φ = 4πI is unshot, shown as the ambient Φ/ΣA/(1 − 0) on the
    /// black floor (1 m²), and the books hold. f32 sums in f64: 1e-6.
    #[test]
    fn a_light_that_has_not_shot_is_unshot_power() {
        let s = scene(
            r#"(
            materials: { "black": (reflectance: (0, 0, 0)) },
            objects: [ (name: "floor", shape: Quad([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]), material: "black") ],
            lights: [
                Point(position: (0.3, 0.6, 0.8), intensity: (2, 2, 2)),
                Point(position: (0.7, 0.4, 0.5), intensity: (1, 1, 1)),
            ],
            mesh: (element_size: 0.5, meshing: Uniform),
        )"#,
        );
        let (mesh, caster) = prepared(&s);
        let solution = ProgressiveSolver::new(&mesh, &caster, &s.solver)
            .unwrap()
            .run(|p| p.shots < 1);
        let stats = &solution.stats;
        assert_eq!(
            (stats.shots, stats.stop_reason),
            (1, StopReason::Interrupted)
        );
        let phi = 4.0 * PI;
        for c in 0..3 {
            assert!(
                (stats.unshot_power[c] - phi).abs() < 1e-6 * phi,
                "{:?}",
                stats.unshot_power
            );
            assert!((solution.ambient[c] as f64 - phi).abs() < 1e-6 * phi);
            let books = stats.absorbed_power[c] + stats.unshot_power[c] + stats.lost_power[c];
            assert!((books - stats.emitted_power[c]).abs() < 1e-6 * stats.emitted_power[c]);
        }
        assert!((stats.unshot_fraction - 1.0 / 3.0).abs() < 1e-6);
    }

    /// The books read each rule's values: with `Interpolated`
    /// the absorbed power is Σ (1 − ρ)·w·E over the vertices' own point
    /// values (to the f32 rounding of each (1 − ρ)·E, 6e-8); with `Projected`
    /// it is the same sum over their L2 projection, which under a lamp's
    /// curved light differs from the point values' (the projection moves a
    /// hump's integral by O(h²): here by more than 1e-4 of it).
    #[test]
    fn the_books_read_point_values_unless_the_source_rule_is_projected() {
        let text = |rule: &str| {
            scene(&format!(
                r#"(
                materials: {{
                    "grey": (reflectance: (0.5, 0.5, 0.5)),
                    "lamp": (reflectance: (0, 0, 0), emission: (5, 5, 5)),
                }},
                objects: [
                    (name: "floor", shape: Quad([(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0)]), material: "grey"),
                    (name: "lamp", shape: Quad([(0.8, 0.8, 0.5), (0.8, 1.2, 0.5), (1.2, 1.2, 0.5), (1.2, 0.8, 0.5)]), material: "lamp"),
                ],
                mesh: (element_size: 0.25, meshing: Uniform),
                solver: (source_radiosity: {rule}, shooter_cells: 16, residual: 1e-3),
            )"#
            ))
        };
        let absorbed_of = |s: &Scene| {
            let (mesh, caster) = prepared(s);
            let solution = solve(&mesh, &caster, &s.solver).unwrap();
            let point: f64 = mesh
                .vertices
                .iter()
                .zip(&solution.irradiance)
                .map(|(v, e)| {
                    let patch = mesh.pieces[v.piece as usize].patch as usize;
                    let rho = mesh.patches[patch].reflectance.x as f64;
                    (1.0 - rho) * e.x as f64 * v.area_weight as f64
                })
                .sum();
            (solution.stats.absorbed_power[0], point)
        };
        let (booked, point) = absorbed_of(&text("Interpolated"));
        assert!(point > 0.0);
        assert!(
            (booked - point).abs() <= 1e-7 * point,
            "Interpolated: books {booked} against the point values' {point}"
        );
        let (booked, point) = absorbed_of(&text("Projected"));
        assert!(
            (booked - point).abs() > 1e-4 * point,
            "Projected: books {booked} read the point values {point}"
        );
    }
}
