//! Gathering irradiance at any surface point from the shots a solve has taken:
//! what the new vertices and split probes of adaptive meshing are given.
//!
//! Why re-gather rather than replay a shot history: a replay evaluates every
//! shot for each new vertex, a re-gather every patch once; a solve takes several
//! shots per patch (docs/meshing.md gives the measured ratio), and a history would
//! also have to keep each shot's frozen radiosity field.

use crate::color::luminance;
use crate::form_factor::{EdgeCache, Shot, SourceToVertex, point_light, sky};
use crate::mesh::Mesh;
use crate::random;
use crate::ray_caster::RayCaster;
use crate::scene::{Sky, SolverSettings};
use crate::solve::SolverState;
use glam::Vec3;

/// A gather samples each reflector with this many times its shooter cells.
pub const GATHER_CELLS_FACTOR: usize = 4;

/// Shooters are dominant when they are emitters with at least this share of the
/// strongest emitter's power.
pub const DOMINANT_SHARE: f32 = 0.1;
/// Dominant shooters watched for partial visibility at most (the strongest).
pub const MAX_DOMINANT: usize = 4;
/// Gathers irradiance at any surface point from every patch's already-shot
/// radiosity Le·[shot] + ρ(E − ΔE), with the source-to-vertex estimator, plus
/// the exact direct irradiance of the point lights that have shot and the
/// direct sky irradiance, if the sky has shot (with the solve's rays and keys,
/// so a new vertex gets what the sky's shot would have given it).
pub(super) struct Gatherer<'a> {
    mesh: &'a Mesh,
    caster: &'a RayCaster,
    estimator: SourceToVertex,
    shots: Vec<Shot>,
    reachable: Vec<Vec<bool>>,
    /// Indices in `shots` of the dominant shooters: the emitters carrying at
    /// least [`DOMINANT_SHARE`] of the strongest one's power, at most
    /// [`MAX_DOMINANT`].
    dominant: Vec<usize>,
    /// The dominant shooters' shots again with other jitter: their visibility
    /// sampled anew, to measure its noise.
    resampled: Vec<Shot>,
    /// How many of the mesh's point lights have shot (their direct light is
    /// part of every gather).
    point_lights: usize,
    /// The sky, once it has shot; its strata per side and its seed.
    sky: Option<Sky>,
    sky_side: u32,
    sky_seed: u64,
    /// The seed of the sky's second sampling (its noise, like a penumbra's).
    sky_resample_seed: u64,
}

/// What a gather at a point saw of each dominant shooter: the irradiance it
/// delivered and the irradiance it would deliver unoccluded, W·m⁻² (RGB).
pub(super) type Seen = [(Vec3, Vec3); MAX_DOMINANT];

impl<'a> Gatherer<'a> {
    /// A gatherer from the shots `state` has taken on `mesh`; `round` keys
    /// the jitter of the patches that have not shot yet and of the resampling.
    pub(super) fn new(
        mesh: &'a Mesh,
        caster: &'a RayCaster,
        settings: &SolverSettings,
        state: &SolverState,
        round: u64,
    ) -> Self {
        // Already-shot irradiance E − ΔE: with ρ (and Le where the emission was
        // shot) it is the radiosity every past shot together has sent.
        let shot_irradiance: Vec<Vec3> = state
            .irradiance
            .iter()
            .zip(&state.unshot)
            .map(|(e, de)| *e - *de)
            .collect();
        let hidden = if settings.fill_hidden {
            crate::solve::hidden::hidden_vertices(mesh, caster)
        } else {
            Vec::new()
        };
        // Patch j's already-shot radiosity as a shot of `cells` cells.
        let shot_of = |j: u32, cells: usize, seed: u64| {
            Shot::new(
                mesh,
                j,
                &shot_irradiance,
                &hidden,
                !state.emission_pending[j as usize],
                cells,
                settings.source_radiosity_used(),
                seed,
            )
        };
        let shots: Vec<Shot> = (0..mesh.patches.len() as u32)
            .filter_map(|j| {
                // An emitter is sampled as its emission shot was, so new
                // vertices see the same shadow samples as their neighbours.
                let seed = state.first_shot_seeds[j as usize].unwrap_or_else(|| {
                    random::hash(settings.seed, &[0x4e47_4154, round, j as u64])
                });
                // A reflector shot several times, each with its own jitter, so
                // the vertices it lit average several sample patterns: one
                // gather of it takes GATHER_CELLS_FACTOR times the cells to be
                // as smooth. An emitter shot its emission once, with this seed.
                let emitter = mesh.patches[j as usize].emission.max_element() > 0.0;
                let cells = if emitter {
                    settings.shooter_cells
                } else {
                    settings.shooter_cells * GATHER_CELLS_FACTOR
                };
                let shot = shot_of(j, cells, seed);
                shot.vertex_radiosity
                    .iter()
                    .any(|b| *b != Vec3::ZERO)
                    .then_some(shot)
            })
            .collect();
        let reachable = shots
            .iter()
            .map(|s| SourceToVertex::reachable(s, mesh))
            .collect();
        let emitted = |s: &Shot| {
            let p = &mesh.patches[s.patch as usize];
            luminance(p.emission) * p.area
        };
        let strongest = shots.iter().map(emitted).fold(0.0, f32::max);
        let mut dominant: Vec<usize> = (0..shots.len())
            .filter(|&k| strongest > 0.0 && emitted(&shots[k]) >= DOMINANT_SHARE * strongest)
            .collect();
        dominant.sort_by(|&a, &b| {
            emitted(&shots[b])
                .total_cmp(&emitted(&shots[a]))
                .then(a.cmp(&b))
        });
        dominant.truncate(MAX_DOMINANT);
        let resampled = dominant
            .iter()
            .map(|&k| {
                let seed = random::hash(shots[k].seed, &[0x5245_5341, round]);
                shot_of(shots[k].patch, settings.shooter_cells, seed)
            })
            .collect();
        Self {
            mesh,
            caster,
            estimator: SourceToVertex {
                far_field: settings.far_field,
                visibility_stride: settings.visibility_stride,
            },
            shots,
            reachable,
            dominant,
            resampled,
            point_lights: state.point_lights_shot,
            sky: mesh.sky.filter(|_| state.sky_shot),
            sky_side: sky::strata_side(settings.sky_rays),
            sky_seed: settings.seed,
            sky_resample_seed: random::hash(settings.seed, &[0x534b_5253, round]),
        }
    }

    /// [`Gatherer::at`], and what the point saw of each dominant shooter.
    pub(super) fn at_seeing(
        &self,
        piece: u32,
        p: Vec3,
        cache: &mut EdgeCache,
    ) -> (Vec3, u64, Seen) {
        let mut seen = [(Vec3::ZERO, Vec3::ZERO); MAX_DOMINANT];
        let mut total =
            point_light::gathered_at(self.mesh, self.caster, self.point_lights, piece, p);
        let (e_sky, sky_rays) = sky::gathered_at(
            self.mesh,
            self.caster,
            self.sky.as_ref(),
            self.sky_side,
            self.sky_seed,
            piece,
            p,
        );
        total = (total.0 + e_sky, total.1 + sky_rays);
        for (k, (shot, reach)) in self.shots.iter().zip(&self.reachable).enumerate() {
            let (e, tally) =
                self.estimator
                    .point_tally(shot, self.mesh, self.caster, reach, piece, p, cache);
            if let Some(d) = self.dominant.iter().position(|&i| i == k) {
                seen[d] = (e, tally.unoccluded);
            }
            total = (total.0 + e, total.1 + tally.rays);
        }
        (total.0, total.1, seen)
    }

    /// What a point sees of each dominant shooter (only those shots are cast),
    /// and the rays taken.
    pub(super) fn seeing(&self, piece: u32, p: Vec3, cache: &mut EdgeCache) -> (Seen, u64) {
        let mut seen = [(Vec3::ZERO, Vec3::ZERO); MAX_DOMINANT];
        let mut rays = 0;
        for (d, &k) in self.dominant.iter().enumerate() {
            let (e, tally) = self.estimator.point_tally(
                &self.shots[k],
                self.mesh,
                self.caster,
                &self.reachable[k],
                piece,
                p,
                cache,
            );
            seen[d] = (e, tally.unoccluded);
            rays += tally.rays;
        }
        (seen, rays)
    }

    /// Irradiance at surface point `p` of `piece`, W·m⁻², and the rays taken.
    pub(super) fn at(&self, piece: u32, p: Vec3, cache: &mut EdgeCache) -> (Vec3, u64) {
        let (e, rays, _) = self.at_seeing(piece, p, cache);
        (e, rays)
    }

    /// How many dominant shooters the gatherer watches (at most
    /// [`MAX_DOMINANT`]): the first entries of a [`Seen`].
    pub(super) fn dominant_count(&self) -> usize {
        self.dominant.len()
    }

    /// Source cells one gather evaluates (before near-field subdivision).
    pub(super) fn cells_per_point(&self) -> u64 {
        self.shots.iter().map(|s| s.cells.len() as u64).sum()
    }

    /// What the dominant shooters partly visible from `p` deliver there with
    /// their visibility sampled afresh, subtracted from what `seen` (the
    /// gather's) says, W·m⁻² (RGB), and the rays taken.
    ///
    /// A penumbra is sampled by one shadow ray per source cell, so the
    /// gathered field there is a staircase about the true one, a step where
    /// each cell's sample goes behind the occluder; the difference of two
    /// independent samplings is √2 times that error's spread. Wholly seen or
    /// wholly hidden shooters add nothing: their cells' factors are exact.
    /// The sky's rays are sampled afresh too: each point's sky light carries
    /// its own independent noise (`form_factor::sky`), which splitting would
    /// chase as readily.
    pub(super) fn resampled_difference(
        &self,
        piece: u32,
        p: Vec3,
        seen: &Seen,
        cache: &mut EdgeCache,
    ) -> (Vec3, u64) {
        let mut difference = Vec3::ZERO;
        let mut rays = 0;
        for (d, &k) in self.dominant.iter().enumerate() {
            let (visible, unoccluded) = seen[d];
            let partly = luminance(visible) > 0.0 && luminance(visible) < luminance(unoccluded);
            if partly {
                let (e, r) = self.estimator.point_irradiance(
                    &self.resampled[d],
                    self.mesh,
                    self.caster,
                    &self.reachable[k],
                    piece,
                    p,
                    cache,
                );
                difference += visible - e;
                rays += r;
            }
        }
        if self.sky.is_some() {
            let sampled = |seed| {
                sky::gathered_at(
                    self.mesh,
                    self.caster,
                    self.sky.as_ref(),
                    self.sky_side,
                    seed,
                    piece,
                    p,
                )
            };
            let (once, r1) = sampled(self.sky_seed);
            let (again, r2) = sampled(self.sky_resample_seed);
            difference += once - again;
            rays += r1 + r2;
        }
        (difference, rays)
    }

    /// Source cells of the dominant shooters (one [`Gatherer::seeing`]).
    pub(super) fn dominant_cells(&self) -> u64 {
        self.dominant
            .iter()
            .map(|&k| self.shots[k].cells.len() as u64)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::scene;
    use crate::solve::ProgressiveSolver;

    const ROOM: &str = r#"(
        materials: {
            "wall": (reflectance: (0.5, 0.5, 0.5)),
            "lamp": (reflectance: (0, 0, 0), emission: (1, 1, 1)),
            "block": (reflectance: (0.3, 0.3, 0.3)),
        },
        objects: [
            (name: "room", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: true), material: "wall"),
            (name: "lamp", shape: Quad([(0.4, 0.99, 0.4), (0.6, 0.99, 0.4), (0.6, 0.99, 0.6), (0.4, 0.99, 0.6)]), material: "lamp"),
            (name: "block", shape: Box(min: (0.3, 0, 0.3), max: (0.5, 0.3, 0.5)), material: "block"),
        ],
        mesh: (element_size: 0.125),
    )"#;

    /// The ROOM's floor: the up-facing piece at y = 0.
    fn floor_piece(mesh: &Mesh) -> u32 {
        mesh.pieces
            .iter()
            .position(|p| p.normal.y > 0.99 && p.corners[0].y.abs() < 1e-6)
            .unwrap() as u32
    }

    /// Runs `check` with the solved ROOM, its solver and a gatherer over it.
    fn with_solved_room(check: impl FnOnce(&Mesh, &ProgressiveSolver, &Gatherer)) {
        let s = scene(ROOM);
        let mesh = Mesh::build(&s, s.element_size).unwrap();
        let caster = RayCaster::new(&mesh);
        let mut solver = ProgressiveSolver::new(&mesh, &caster, &s.solver).unwrap();
        solver.run_until(|_| true);
        let gatherer = Gatherer::new(&mesh, &caster, &s.solver, solver.state(), 1);
        check(&mesh, &solver, &gatherer);
    }

    #[test]
    fn a_gather_at_existing_vertices_reproduces_their_irradiance() {
        with_solved_room(|mesh, solver, gatherer| {
            let mut cache = EdgeCache::default();
            let (mut solved, mut gathered) = (0.0f64, 0.0f64);
            for (v, vertex) in mesh.vertices.iter().enumerate() {
                let (e, _) = gatherer.at(vertex.piece, vertex.position, &mut cache);
                gathered += (e.x * vertex.area_weight) as f64;
                solved += (solver.irradiance()[v].x * vertex.area_weight) as f64;
            }
            // The solve stopped at 0.1 % unshot, and the gather samples each
            // reflector once where the solve sampled it in every shot it took: the
            // two integrals agree to well under 1 %.
            let error = (gathered - solved) / solved;
            assert!(error.abs() < 0.01, "{error}");
        });
    }

    #[test]
    fn the_lamp_is_seen_whole_in_the_open_and_not_at_all_in_the_umbra() {
        with_solved_room(|mesh, _, gatherer| {
            assert_eq!(gatherer.dominant_count(), 1, "one lamp");
            let floor = floor_piece(mesh);
            let mut cache = EdgeCache::default();
            let fraction = |p: Vec3, cache: &mut EdgeCache| {
                let (e, _, seen) = gatherer.at_seeing(floor, p, cache);
                let (visible, unoccluded) = seen[0];
                // The dominant shooter's part is a part of the whole gather.
                assert!(luminance(visible) <= luminance(e) + 1e-6);
                luminance(visible) / luminance(unoccluded)
            };
            // Nothing stands between the far corner of the floor and the lamp.
            assert_eq!(fraction(Vec3::new(0.9, 0.0, 0.9), &mut cache), 1.0);
            // Every segment from the lamp (x, z in [0.4, 0.6] at y 0.99) to
            // (0.28, 0, 0.4) crosses the block's face x = 0.3 below y 0.17.
            assert_eq!(fraction(Vec3::new(0.28, 0.0, 0.4), &mut cache), 0.0);
            // Halfway out of the block's shadow, some of the lamp shows.
            let f = fraction(Vec3::new(0.2, 0.0, 0.4), &mut cache);
            assert!(f > 0.0 && f < 1.0, "{f}");
            // `seeing` casts the dominant shots alone and agrees with `at_seeing`.
            let p = Vec3::new(0.2, 0.0, 0.4);
            let (seen, _) = gatherer.seeing(floor, p, &mut cache);
            assert_eq!(seen[0], gatherer.at_seeing(floor, p, &mut cache).2[0]);
        });
    }

    #[test]
    fn resampling_adds_nothing_where_the_lamp_is_wholly_seen_or_hidden() {
        with_solved_room(|mesh, _, gatherer| {
            let floor = floor_piece(mesh);
            let mut cache = EdgeCache::default();
            let mut difference = |p: Vec3| {
                let (_, _, seen) = gatherer.at_seeing(floor, p, &mut cache);
                gatherer.resampled_difference(floor, p, &seen, &mut cache)
            };
            // Open floor and umbra (as in the test above): every cell's factor
            // is exact and every shadow ray agrees, whatever the jitter.
            assert_eq!(difference(Vec3::new(0.9, 0.0, 0.9)), (Vec3::ZERO, 0));
            assert_eq!(difference(Vec3::new(0.28, 0.0, 0.4)), (Vec3::ZERO, 0));
            // Along a line out of the umbra into the open, the lamp is sampled
            // again where it is partly seen, and there the two samplings of
            // its visibility disagree somewhere, by whole cells: one brings
            // 1/64 of the unoccluded E, π·Le·F ≈ 0.033 W/m² for the 0.2 m lamp
            // 1 m away, so 5e-4 W/m², well over the 1e-4 asked.
            let across: Vec<(Vec3, u64)> = (0..24)
                .map(|k| difference(Vec3::new(0.28 - 0.005 * k as f32, 0.0, 0.4)))
                .collect();
            let resampled = across.iter().filter(|d| d.1 > 0).count();
            assert!(resampled >= 8, "{across:?}");
            assert!(across.iter().any(|d| d.0.x.abs() > 1e-4), "{across:?}");
        });
    }
}
