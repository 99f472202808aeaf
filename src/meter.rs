//! Incident light metering (Matkovic 1997): white Lambertian diffusors, their
//! irradiance, and the scale factor m = π / statistic(E), the statistic the
//! median by default.
//!
//! A diffusor is a white (albedo 1), non-emitting metering surface: its radiance
//! is E/π, so the scale that shows it at display value 1 is m = π/E (eq. 7.7). A
//! Lambertian surface of albedo a under the same light then shows as exactly a.
//! With many diffusors the median of their scalar irradiance is used (eq. 7.8),
//! or a trimmed mean or a percentile ([`MeterStatistic`]). Diffusors only
//! measure: nothing in the solution or the image changes.
//!
//! **One E.** A diffusor on a surface reads the same irradiance the view shows
//! there: the final gather when `metering.gather` is set (the view then gathers
//! at every vertex too, [`crate::pipeline`]), the interpolated solution with
//! ambient otherwise. A diffusor in free space has no solution value to read, so
//! it is always measured by a final gather (with `metering.gather`'s settings,
//! or the defaults); its direct light is exact either way and its indirect light
//! reads the solution, so under homogeneous light it reads what a surface
//! diffusor reads.
//!
//! **Domes and spheres.** A dome about the unit axis d averages the irradiance
//! over all normals n in the hemisphere n·d > 0:
//! E_dome = (1/2π)∫ E(n) dn = ∫ L(ω)·(1 + ω·d)/4 dω; a sphere averages over all
//! normals: E_sphere = (1/4π)∫ E(n) dn = ¼∫ L(ω) dω. Both are πL under
//! homogeneous radiance L, as a flat diffusor is. They are measured as the mean
//! of gathers at [`ORIENTATIONS`] normals of a Fibonacci set spread evenly over
//! the hemisphere or the sphere; that set's response (1/K)Σ max(0, n_k·ω)
//! differs from the exact kernel by at most [`ORIENTATION_KERNEL_ERROR`] of its
//! peak for any direction ω (a unit test checks it).

use crate::camera::Camera;
use crate::color::luminance;
use crate::error::{Error, Result};
use crate::final_gather::{FinalGather, Gathered};
use crate::mesh::{Mesh, OffSurface};
use crate::random;
use crate::ray_caster::RayCaster;
use crate::scene::{
    Clip, DiffusorMount, Facing, GatherSettings, MeterScalar, MeterStatistic, MeteringSettings,
    PlacedDiffusor,
};
use crate::solve::Solution;
use glam::Vec3;
use serde::Serialize;
use std::f32::consts::PI;

/// Seed of the diffusors' gathers: metering is a measurement, fixed once.
const DIFFUSOR_SEED: u64 = 0x6d65_7465_7269_6e67;

/// A hand-placed diffusor on a surface must lie within this fraction of the
/// scene's diagonal of a surface facing its normal ([`Mesh::locate`], the rule
/// the probes use): looser than a probe's default, as positions typed into a
/// scene file are.
pub const DIFFUSOR_REACH: f32 = 1e-2;

/// Normals averaged for a dome or a sphere diffusor.
pub const ORIENTATIONS: usize = 64;

/// Largest difference between the [`ORIENTATIONS`]-normal set's response and
/// the exact dome or sphere kernel, as a fraction of the kernel's peak (½ for
/// a dome, ¼ for a sphere): 1.5 % for 64 normals on the sphere, 1.5 % on the
/// hemisphere.
pub const ORIENTATION_KERNEL_ERROR: f32 = 0.02;

/// A diffusor "reads almost nothing" below this fraction of the brightest one.
pub const DARK_FRACTION: f32 = 0.01;

/// Bootstrap resamples for the statistic's confidence interval.
pub const BOOTSTRAP_RESAMPLES: usize = 1000;

/// One metering diffusor.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Diffusor {
    /// Position, metres: on a surface, or in free space.
    pub position: [f32; 3],
    /// Unit normal of the diffusing surface (a dome's axis; for a sphere, the
    /// first of its normals).
    pub normal: [f32; 3],
    /// Irradiance it receives (with ambient when shown), W·m⁻² per channel.
    pub irradiance: [f32; 3],
    /// The scalar of that irradiance used for the statistic, W·m⁻².
    pub scalar: f32,
    /// Measured by a final gather (else read from the interpolated solution).
    pub gathered: bool,
    /// The gather's standard error of `irradiance`, W·m⁻² (0 when read from
    /// the solution).
    pub standard_error: [f32; 3],
    /// The gather's indirect part of `irradiance` (light reflected by the
    /// solution's surfaces), W·m⁻²; 0 when read from the solution.
    pub indirect: [f32; 3],
}

/// The result of metering.
#[derive(Clone, Debug, Serialize)]
pub struct Metering {
    /// The diffusors that found a surface (or were placed in free space).
    pub diffusors: Vec<Diffusor>,
    /// Automatic grid rays that hit nothing or a surface's back.
    pub missed: usize,
    /// Automatic grid diffusors left out because they fell on objects that
    /// `metering.objects` does not name.
    pub excluded: usize,
    /// Diffusors that read under [`DARK_FRACTION`] of the brightest.
    pub dark: usize,
    /// Median scalar irradiance, W·m⁻².
    pub median_irradiance: f32,
    /// The statistic that sets m.
    pub statistic: MeterStatistic,
    /// Its value, W·m⁻² (m = π / this).
    pub statistic_irradiance: f32,
    /// 95 % bootstrap confidence interval of the statistic (2.5th and 97.5th
    /// percentiles over [`BOOTSTRAP_RESAMPLES`] resamples of the diffusors),
    /// W·m⁻².
    pub statistic_interval: [f32; 2],
    /// Scale factor m = π / statistic, sr·W⁻¹·m² (radiance → display value).
    pub scale: f32,
    /// Exposure bias c: incident metering displays clip(c·m·L)
    pub exposure_bias: f32,
    /// How display values above 1 are clipped.
    pub clip: Clip,
    /// What a reader should know: most diffusors dark or missed.
    pub warnings: Vec<String>,
}

/// The scalar f(r, g, b) of a diffusor's irradiance.
pub fn scalar(kind: MeterScalar, e: Vec3) -> f32 {
    match kind {
        MeterScalar::Luminance => luminance(e),
        MeterScalar::Mean => e.element_sum() / 3.0,
        MeterScalar::Max => e.max_element(),
    }
}

/// Irradiance shown at surface point `p` of `piece` (interpolated like the view,
/// with ambient), W·m⁻².
pub fn irradiance_at(mesh: &Mesh, solution: &Solution, piece: u32, p: Vec3) -> Vec3 {
    mesh.value_at(piece, p, |v| solution.irradiance[v as usize]) + solution.ambient
}

/// Places the diffusors and computes m. `object_names` are the scene's objects
/// in order (for `metering.objects`).
pub fn meter(
    settings: &MeteringSettings,
    camera: &Camera,
    mesh: &Mesh,
    caster: &RayCaster,
    solution: &Solution,
    object_names: &[&str],
) -> Result<Metering> {
    let gather = settings
        .gather
        .map(|g| FinalGather::new(mesh, caster, solution, g, DIFFUSOR_SEED));
    // Free-space diffusors are gathered even when the surfaces are not.
    let free_gather = gather.is_none().then(|| {
        FinalGather::new(
            mesh,
            caster,
            solution,
            GatherSettings::default(),
            DIFFUSOR_SEED,
        )
    });
    let free_gather = gather
        .as_ref()
        .or(free_gather.as_ref())
        .expect("one of them");
    let (placed, missed, excluded) = match &settings.diffusors {
        Some(list) => (placed_diffusors(list, camera, mesh)?, 0, 0),
        None => {
            let wanted = wanted_objects(settings.objects.as_deref(), object_names)?;
            grid_diffusors(settings, camera, mesh, caster, wanted.as_deref())?
        }
    };
    let diffusors: Vec<Diffusor> = placed
        .iter()
        .map(|d| {
            let (e, gathered) = match (d.piece, &gather) {
                (Some(piece), Some(g)) => (
                    Some(g.gather(
                        d.point,
                        d.normals[0],
                        mesh.pieces[piece as usize].patch,
                        d.key,
                    )),
                    true,
                ),
                (Some(_), None) => (None, false),
                (None, _) => (Some(orientation_mean(free_gather, d)), true),
            };
            let e = e.unwrap_or_default();
            let irradiance = match d.piece {
                Some(piece) if !gathered => irradiance_at(mesh, solution, piece, d.point),
                _ => e.irradiance,
            };
            Diffusor {
                position: d.point.to_array(),
                normal: d.normals[0].to_array(),
                irradiance: irradiance.to_array(),
                scalar: scalar(settings.scalar, irradiance),
                gathered,
                standard_error: e.standard_error.to_array(),
                indirect: e.indirect.to_array(),
            }
        })
        .collect();
    let mut values: Vec<f32> = diffusors.iter().map(|d| d.scalar).collect();
    let median = median(&mut values);
    let value = statistic(settings.statistic, &mut values);
    if !(value.is_finite() && value > 0.0) {
        let dark = values.iter().filter(|&&v| v <= 0.0).count();
        return Err(Error::Metering(format!(
            "the {} diffusor irradiance is {value} W/m² ({dark} of {} diffusors receive no light): m = π/{} is undefined",
            statistic_name(settings.statistic),
            values.len(),
            statistic_name(settings.statistic),
        )));
    }
    let brightest = values.iter().copied().fold(0.0, f32::max);
    let dark = values
        .iter()
        .filter(|&&v| v < DARK_FRACTION * brightest)
        .count();
    let mut warnings = Vec::new();
    let total = diffusors.len() + missed;
    if 2 * (dark + missed) > total {
        warnings.push(format!(
            "{} of {total} diffusors missed every surface ({missed}) or read under {} % of the brightest ({dark}): the {} meters the dark part and the lit part will clip; meter a region or named objects (metering.region, metering.objects) or a higher percentile (metering.statistic)",
            dark + missed,
            100.0 * DARK_FRACTION,
            statistic_name(settings.statistic),
        ));
    }
    Ok(Metering {
        statistic_interval: bootstrap_interval(settings.statistic, &values),
        diffusors,
        missed,
        excluded,
        dark,
        median_irradiance: median,
        statistic: settings.statistic,
        statistic_irradiance: value,
        scale: PI / value,
        exposure_bias: settings.exposure_bias,
        clip: settings.clip,
        warnings,
    })
}

/// The mean gather over a free diffusor's normals (one for a flat diffusor),
/// with the standard error of that mean (the normals' gathers are independent).
fn orientation_mean(gather: &FinalGather, d: &Placement) -> Gathered {
    let k = d.normals.len() as f32;
    let mut mean = Gathered::default();
    let mut variance = Vec3::ZERO;
    for (i, &n) in d.normals.iter().enumerate() {
        let key = random::hash(d.key, &[i as u64]);
        let g = gather.gather(d.point, n, u32::MAX, key);
        mean.irradiance += g.irradiance / k;
        mean.direct += g.direct / k;
        mean.indirect += g.indirect / k;
        variance += g.standard_error * g.standard_error / (k * k);
    }
    mean.standard_error = variance.powf(0.5);
    mean
}

fn statistic_name(s: MeterStatistic) -> String {
    match s {
        MeterStatistic::Median => "median".to_owned(),
        MeterStatistic::TrimmedMean(f) => format!("{} % trimmed mean", 100.0 * f),
        MeterStatistic::Percentile(p) => format!("{p}th percentile"),
    }
}

/// Where a diffusor sits, before it measures anything.
struct Placement {
    /// The piece it lies on; `None` in free space.
    piece: Option<u32>,
    /// Metres.
    point: Vec3,
    /// Unit normals whose irradiance it averages: one for a flat diffusor,
    /// [`ORIENTATIONS`] for a dome or a sphere.
    normals: Vec<Vec3>,
    /// Random-number key of its gathers.
    key: u64,
}

/// Hand-placed diffusors: on a surface, each located on the surface under it
/// (within [`DIFFUSOR_REACH`] of the scene's diagonal, facing its normal); in
/// free space, oriented as asked.
fn placed_diffusors(
    list: &[PlacedDiffusor],
    camera: &Camera,
    mesh: &Mesh,
) -> Result<Vec<Placement>> {
    let reach = DIFFUSOR_REACH * mesh.scene_diagonal;
    list.iter()
        .enumerate()
        .map(|(i, d)| {
            let p = Vec3::from(d.position);
            // Keys of their own: the grid's run from 0 up.
            let key = random::hash(0x706c_6163_6564, &[i as u64]);
            let to_eye = || {
                let v = camera.eye - p;
                if v.length_squared() > 0.0 {
                    Ok(v.normalize())
                } else {
                    Err(Error::Metering(format!(
                        "metering.diffusors[{i}] at {p} faces the camera but sits at its eye"
                    )))
                }
            };
            let (piece, point, normals) = match d.mount {
                DiffusorMount::Surface(n) => {
                    let n = Vec3::from(n).normalize();
                    let on = mesh.locate(p, n, reach).map_err(|why| {
                        let detail = match why {
                            OffSurface::TooFar { nearest } => {
                                format!("the nearest surface is {nearest:.3} m away")
                            }
                            OffSurface::FacingAway { .. } => {
                                "the surfaces within it face elsewhere".to_owned()
                            }
                        };
                        Error::Metering(format!(
                            "metering.diffusors[{i}] at {p} (normal {n}) is not on a surface facing its normal within {reach:.3} m: {detail} (a diffusor in free space takes facing instead of normal)"
                        ))
                    })?;
                    (Some(on.piece), on.point, vec![n])
                }
                DiffusorMount::Free(facing) => {
                    let normals = match facing {
                        Facing::Camera => vec![to_eye()?],
                        Facing::Direction(v) => vec![Vec3::from(v).normalize()],
                        Facing::DomeToCamera => orientations(Some(to_eye()?)),
                        Facing::Dome(v) => orientations(Some(Vec3::from(v).normalize())),
                        Facing::Sphere => orientations(None),
                    };
                    (None, p, normals)
                }
            };
            Ok(Placement {
                piece,
                point,
                normals,
                key,
            })
        })
        .collect()
}

/// [`ORIENTATIONS`] unit normals spread evenly (equal areas, Fibonacci spiral)
/// over the hemisphere about `axis`, or over the whole sphere for `None`.
pub fn orientations(axis: Option<Vec3>) -> Vec<Vec3> {
    let frame = crate::sampling::Frame::any_about(axis.unwrap_or(Vec3::Z));
    let golden = PI * (3.0 - 5f32.sqrt());
    let k = ORIENTATIONS as f32;
    (0..ORIENTATIONS)
        .map(|i| {
            let t = (i as f32 + 0.5) / k;
            let z = if axis.is_some() {
                1.0 - t
            } else {
                1.0 - 2.0 * t
            };
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f32;
            frame.to_world(Vec3::new(r * phi.cos(), r * phi.sin(), z))
        })
        .collect()
}

/// The indices of the objects `names` lists (`None` for all objects); an error
/// naming a name that matches no object.
fn wanted_objects(names: Option<&[String]>, object_names: &[&str]) -> Result<Option<Vec<u32>>> {
    let Some(names) = names else {
        return Ok(None);
    };
    names
        .iter()
        .map(|name| {
            object_names
                .iter()
                .position(|o| o == name)
                .map(|i| i as u32)
                .ok_or_else(|| {
                    Error::Metering(format!(
                        "metering.objects names '{name}', but no object is called that (the objects are: {})",
                        object_names.join(", ")
                    ))
                })
        })
        .collect::<Result<Vec<_>>>()
        .map(Some)
}

/// Diffusors where a `cols × rows` grid of camera rays through the centres of
/// the cells of the image (or of `settings.region`), or with
/// `settings.jitter` through the point `random::unit_pair(seed, &[col, row])`
/// of each cell, first meets the front of a
/// surface, with its normal; how many rays missed; and how many were left out
/// for landing on objects not in `wanted`.
fn grid_diffusors(
    settings: &MeteringSettings,
    camera: &Camera,
    mesh: &Mesh,
    caster: &RayCaster,
    wanted: Option<&[u32]>,
) -> Result<(Vec<Placement>, usize, usize)> {
    let [cols, rows] = settings.grid;
    let mut placed = Vec::new();
    let (mut missed, mut excluded) = (0, 0);
    for j in 0..rows {
        for i in 0..cols {
            let [fx, fy] = grid_point(settings, i, j);
            let dir = camera.ray_direction(fx * camera.width as f32, fy * camera.height as f32);
            match caster.closest_hit(camera.eye, dir, 0.0, f32::INFINITY) {
                Some(h) if h.front => {
                    let object = mesh.patches[h.patch as usize].object;
                    if wanted.is_some_and(|w| !w.contains(&object)) {
                        excluded += 1;
                        continue;
                    }
                    placed.push(Placement {
                        piece: Some(h.piece),
                        point: h.point,
                        normals: vec![mesh.pieces[h.piece as usize].normal],
                        key: (j * cols + i) as u64,
                    })
                }
                _ => missed += 1,
            }
        }
    }
    if placed.is_empty() {
        let why = if excluded > 0 {
            format!(
                "{excluded} met only objects that metering.objects does not name, {missed} met no surface's front"
            )
        } else {
            "is the camera outside the scene or inside a wall? or the model wound the wrong way: flip its faces, or set `two_sided: true` on its material".to_owned()
        };
        return Err(Error::Metering(format!(
            "none of the {} grid rays from the camera at {} meets the front of a metered surface ({why})",
            cols * rows,
            camera.eye
        )));
    }
    Ok((placed, missed, excluded))
}

/// Where the ray of grid cell (`col`, `row`) crosses the image, as fractions
/// of its width and height: the cell's centre, or with `settings.jitter` the
/// point `random::unit_pair(seed, &[col, row])` of the cell (the same in every
/// run and for every thread count).
pub fn grid_point(settings: &MeteringSettings, col: u32, row: u32) -> [f32; 2] {
    let [cols, rows] = settings.grid;
    let [left, top, right, bottom] = settings.region.unwrap_or([0.0, 0.0, 1.0, 1.0]);
    let (u, v) = settings.jitter.map_or((0.5, 0.5), |seed| {
        random::unit_pair(seed, &[col as u64, row as u64])
    });
    [
        left + (col as f32 + u) / cols as f32 * (right - left),
        top + (row as f32 + v) / rows as f32 * (bottom - top),
    ]
}

/// The statistic of a non-empty list (which it sorts), W·m⁻².
pub fn statistic(kind: MeterStatistic, values: &mut [f32]) -> f32 {
    match kind {
        MeterStatistic::Median => median(values),
        MeterStatistic::TrimmedMean(fraction) => trimmed_mean(values, fraction),
        MeterStatistic::Percentile(p) => percentile(values, p),
    }
}

/// Median of a non-empty list (mean of the two middle values for even counts).
pub fn median(values: &mut [f32]) -> f32 {
    values.sort_by(f32::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// Mean of a non-empty list after dropping ⌊fraction·n⌋ values at each end
/// (fraction in [0, 0.5)); in f64, so long lists do not lose precision.
pub fn trimmed_mean(values: &mut [f32], fraction: f32) -> f32 {
    values.sort_by(f32::total_cmp);
    let n = values.len();
    let drop = ((fraction as f64 * n as f64).floor() as usize).min((n - 1) / 2);
    let kept = &values[drop..n - drop];
    (kept.iter().map(|&v| v as f64).sum::<f64>() / kept.len() as f64) as f32
}

/// The p-th percentile (p in [0, 100]) of a non-empty list, linear between the
/// ranks: rank p/100·(n − 1), so 50 is the median for odd and even counts.
pub fn percentile(values: &mut [f32], p: f32) -> f32 {
    values.sort_by(f32::total_cmp);
    let rank = (p / 100.0).clamp(0.0, 1.0) * (values.len() - 1) as f32;
    let below = rank.floor() as usize;
    let above = (below + 1).min(values.len() - 1);
    let t = rank - below as f32;
    values[below] + t * (values[above] - values[below])
}

/// The 95 % bootstrap interval of the statistic: the 2.5th and 97.5th
/// percentiles of the statistic over [`BOOTSTRAP_RESAMPLES`] resamples (with
/// replacement, drawn by hash, so deterministic) of the diffusors' values.
pub fn bootstrap_interval(kind: MeterStatistic, values: &[f32]) -> [f32; 2] {
    let n = values.len();
    let mut sample = vec![0.0f32; n];
    let mut stats: Vec<f32> = (0..BOOTSTRAP_RESAMPLES)
        .map(|b| {
            for (k, s) in sample.iter_mut().enumerate() {
                let h = random::hash(DIFFUSOR_SEED, &[b as u64, k as u64]);
                *s = values[(h % n as u64) as usize];
            }
            statistic(kind, &mut sample)
        })
        .collect();
    [percentile(&mut stats, 2.5), percentile(&mut stats, 97.5)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jittered_grid_rays_stay_in_their_cells_and_no_jitter_keeps_the_centres() {
        let mut settings = MeteringSettings {
            grid: [7, 5],
            region: Some([0.2, 0.1, 0.9, 0.6]),
            ..MeteringSettings::default()
        };
        let cell = |i: u32, j: u32| {
            let (w, h) = (0.7 / 7.0, 0.5 / 5.0);
            [0.2 + i as f32 * w, 0.1 + j as f32 * h, w, h]
        };
        for j in 0..5 {
            for i in 0..7 {
                // Without jitter: today's rays, through the centres.
                let [x0, y0, w, h] = cell(i, j);
                let [fx, fy] = grid_point(&settings, i, j);
                assert!((fx - (x0 + 0.5 * w)).abs() < 1e-6 && (fy - (y0 + 0.5 * h)).abs() < 1e-6);
            }
        }
        let mut moved = 0;
        for seed in 0..20 {
            settings.jitter = Some(seed);
            for j in 0..5 {
                for i in 0..7 {
                    let [x0, y0, w, h] = cell(i, j);
                    let [fx, fy] = grid_point(&settings, i, j);
                    assert!(
                        (x0..=x0 + w).contains(&fx) && (y0..=y0 + h).contains(&fy),
                        "seed {seed}, cell ({i}, {j}): ({fx}, {fy}) outside its cell"
                    );
                    assert_eq!(grid_point(&settings, i, j), [fx, fy], "deterministic");
                    moved += usize::from((fx - (x0 + 0.5 * w)).abs() > 1e-3 * w);
                }
            }
        }
        assert!(
            moved > 600,
            "the jitter moves the rays ({moved} of 700 moved)"
        );
    }

    #[test]
    fn median_of_odd_and_even_lists() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        // A few extreme diffusors do not move it.
        assert_eq!(median(&mut [1.0, 1.0, 1.0, 1e9, 0.0]), 1.0);
    }

    #[test]
    fn scalars_agree_for_grey_light() {
        let e = Vec3::splat(5.0);
        for k in [MeterScalar::Luminance, MeterScalar::Mean, MeterScalar::Max] {
            assert!((scalar(k, e) - 5.0).abs() < 1e-5);
        }
    }

    #[test]
    fn percentile_fifty_is_the_median_for_odd_and_even_counts() {
        for list in [vec![3.0f32, 1.0, 2.0], vec![4.0, 1.0, 3.0, 2.0], vec![7.0]] {
            assert_eq!(
                percentile(&mut list.clone(), 50.0),
                median(&mut list.clone())
            );
        }
        let mut v = [0.0f32, 10.0, 20.0, 30.0, 40.0];
        assert_eq!(percentile(&mut v, 0.0), 0.0);
        assert_eq!(percentile(&mut v, 100.0), 40.0);
        // Rank 0.9·4 = 3.6: 60 % of the way from 30 to 40.
        assert!((percentile(&mut v, 90.0) - 36.0).abs() < 1e-5);
    }

    #[test]
    fn trimmed_mean_drops_the_ends() {
        let mut v = [1e9f32, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 0.0];
        // 10 values, 10 % each end: drops 0 and 1e9, mean of 1 … 8.
        assert!((trimmed_mean(&mut v, 0.1) - 4.5).abs() < 1e-6);
        // Fraction 0 is the plain mean.
        let mut w = [1.0f32, 2.0, 6.0];
        assert!((trimmed_mean(&mut w, 0.0) - 3.0).abs() < 1e-6);
        // Never drops everything: a fraction just under ½ keeps the middle.
        let mut x = [1.0f32, 2.0, 3.0, 4.0];
        assert!((trimmed_mean(&mut x, 0.49) - 2.5).abs() < 1e-6);
        // ⌊0.4 × 5⌋ = 2 values at each end of an odd list: the median alone.
        let mut y = [100.0f32, 1.0, 4.0, 3.0, 2.0];
        assert_eq!(trimmed_mean(&mut y, 0.4), 3.0);
    }

    #[test]
    fn bootstrap_interval_brackets_the_median_and_narrows_with_more_diffusors() {
        let values = |n: u64| -> Vec<f32> {
            (0..n)
                .map(|i| 1.0 + random::unit_f32(random::hash(5, &[i])))
                .collect()
        };
        let few = values(25);
        let many = values(2500);
        let [lo, hi] = bootstrap_interval(MeterStatistic::Median, &few);
        let m = median(&mut few.clone());
        assert!(lo <= m && m <= hi, "{lo} {m} {hi}");
        let [lo2, hi2] = bootstrap_interval(MeterStatistic::Median, &many);
        // The width shrinks like 1/√n: 100× the diffusors, about a tenth of
        // the width; a third is a loose bound for one random draw.
        assert!(hi2 - lo2 < (hi - lo) / 3.0, "{} vs {}", hi2 - lo2, hi - lo);
        // Deterministic.
        assert_eq!(bootstrap_interval(MeterStatistic::Median, &few), [lo, hi]);
        // One diffusor: no spread at all.
        assert_eq!(
            bootstrap_interval(MeterStatistic::Median, &[2.0]),
            [2.0, 2.0]
        );
    }

    /// The orientation set's response (1/K)Σ max(0, n_k·ω) against the exact
    /// kernels, ¼ for the sphere and (1 + ω·d)/4 for the dome about d, over
    /// 4096 directions ω spread over the sphere.
    #[test]
    fn orientation_sets_reproduce_the_dome_and_sphere_kernels() {
        let d = Vec3::new(0.3, -0.5, 0.8).normalize();
        let sphere = orientations(None);
        let dome = orientations(Some(d));
        assert_eq!(sphere.len(), ORIENTATIONS);
        assert!(
            dome.iter()
                .all(|n| n.dot(d) > 0.0 && (n.length() - 1.0).abs() < 1e-5)
        );
        let response = |set: &[Vec3], w: Vec3| {
            set.iter().map(|n| n.dot(w).max(0.0)).sum::<f32>() / set.len() as f32
        };
        let (mut worst_sphere, mut worst_dome) = (0.0f32, 0.0f32);
        for i in 0..4096u64 {
            let (a, b) = random::unit_pair(9, &[i]);
            let z = 1.0 - 2.0 * a;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let w = Vec3::new(r * (2.0 * PI * b).cos(), r * (2.0 * PI * b).sin(), z);
            worst_sphere = worst_sphere.max((response(&sphere, w) - 0.25).abs() / 0.25);
            worst_dome = worst_dome.max((response(&dome, w) - (1.0 + w.dot(d)) / 4.0).abs() / 0.5);
        }
        println!("kernel error: sphere {worst_sphere:.4}, dome {worst_dome:.4} of the peak");
        assert!(worst_sphere < ORIENTATION_KERNEL_ERROR, "{worst_sphere}");
        assert!(worst_dome < ORIENTATION_KERNEL_ERROR, "{worst_dome}");
    }

    /// The default scalar is luminance with the Rec. 709 weights, so coloured
    /// light meters by its luminance, not by its channel sum or its largest
    /// channel; each kind is checked on a light where all three differ.
    #[test]
    fn scalars_of_coloured_light() {
        let e = Vec3::new(4.0, 2.0, 1.0);
        let y = 0.2126 * 4.0 + 0.7152 * 2.0 + 0.0722;
        assert!((scalar(MeterScalar::Luminance, e) - y).abs() < 1e-5);
        assert!((scalar(MeterScalar::Mean, e) - 7.0 / 3.0).abs() < 1e-5);
        assert_eq!(scalar(MeterScalar::Max, e), 4.0);
        // Red and blue swapped give a different luminance (1.0276 vs 2.3428).
        let swapped = Vec3::new(1.0, 2.0, 4.0);
        let y_swapped = 0.2126 + 0.7152 * 2.0 + 0.0722 * 4.0;
        assert!((scalar(MeterScalar::Luminance, swapped) - y_swapped).abs() < 1e-5);
    }

    /// The median, not the mean nor an off-by-one element: for an even count
    /// the mean of the two middle values, whatever the input order.
    #[test]
    fn median_is_order_free_and_takes_the_middle_pair() {
        assert_eq!(median(&mut [10.0, 0.0, 1.0, 2.0, 3.0, 100.0]), 2.5);
        assert_eq!(median(&mut [5.0]), 5.0);
        assert_eq!(median(&mut [2.0, 1.0]), 1.5);
    }

    mod drivers {
        //! The drivers (`meter`, the placements, `orientation_mean`) on a
        //! unit floor (ρ = 0.5, 0.25 m elements) and, where said, a wall and a
        //! point light, with hand-made solutions whose values are known.
        use super::super::*;
        use crate::mesh::tests_support::scene;
        use crate::solve::{SolveStats, StopReason};

        struct Room {
            mesh: Mesh,
            caster: RayCaster,
            names: Vec<String>,
        }

        fn room(extra_objects: &str, lights: &str) -> Room {
            let s = scene(&format!(
                r#"(
                materials: {{ "m": (reflectance: (0.5, 0.5, 0.5)) }},
                objects: [
                    (name: "floor", shape: Quad([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]), material: "m"),
                    {extra_objects}
                ],
                lights: [ {lights} ],
            )"#
            ));
            let mesh = Mesh::build(&s, 0.25).unwrap();
            let caster = RayCaster::new(&mesh);
            let names = s.objects.iter().map(|o| o.name.clone()).collect();
            Room {
                mesh,
                caster,
                names,
            }
        }

        /// A solution showing E(p) = (1 + x, 1 + x, 1 + x) at every vertex
        /// (linear, so any interpolation reads it exactly), plus `ambient`.
        fn linear_solution(mesh: &Mesh, ambient: f32) -> Solution {
            let n = mesh.vertices.len();
            Solution {
                irradiance: mesh
                    .vertices
                    .iter()
                    .map(|v| Vec3::splat(1.0 + v.position.x))
                    .collect(),
                unshot: vec![Vec3::ZERO; n],
                emission_pending: vec![false; mesh.patches.len()],
                ambient: Vec3::splat(ambient),
                stats: SolveStats {
                    shots: 0,
                    rays: 0,
                    unshot_fraction: 0.0,
                    stop_reason: StopReason::Converged,
                    emitted_power: [0.0; 3],
                    absorbed_power: [0.0; 3],
                    unshot_power: [0.0; 3],
                    lost_power: [0.0; 3],
                    sky_power: [0.0; 3],
                    seconds: 0.0,
                },
            }
        }

        fn looking_down(eye: Vec3, w: u32, h: u32) -> Camera {
            Camera::look_at(eye, eye - Vec3::Z, Vec3::Y, 60.0, w, h).unwrap()
        }

        fn run(
            r: &Room,
            settings: &MeteringSettings,
            camera: &Camera,
            solution: &Solution,
        ) -> Result<Metering> {
            let names: Vec<&str> = r.names.iter().map(String::as_str).collect();
            meter(settings, camera, &r.mesh, &r.caster, solution, &names)
        }

        /// Where the ray of grid cell (i, j) meets the plane z = 0, if within
        /// the floor: found by intersecting the documented ray, not by the
        /// ray caster.
        fn floor_hit(settings: &MeteringSettings, camera: &Camera, i: u32, j: u32) -> Option<Vec3> {
            let [fx, fy] = grid_point(settings, i, j);
            let d = camera.ray_direction(fx * camera.width as f32, fy * camera.height as f32);
            let p = camera.eye + d * (-camera.eye.z / d.z);
            // No test ray may graze the floor's edge.
            assert!(
                (p.x.abs().min((p.x - 1.0).abs())) > 1e-3
                    && (p.y.abs().min((p.y - 1.0).abs())) > 1e-3
            );
            ((0.0..=1.0).contains(&p.x) && (0.0..=1.0).contains(&p.y)).then_some(p)
        }

        /// Grid diffusors stand where the camera's grid rays meet the
        /// floor's front, read the interpolated solution plus the ambient
        /// (1 + x + A, f32 rounding: 1e-5), and the rays that miss are
        /// counted; m = π / median. From below, every ray meets the floor's
        /// back: an error that says so.
        #[test]
        fn grid_diffusors_read_the_solution_where_the_grid_rays_meet_the_floor() {
            let r = room("", "");
            let solution = linear_solution(&r.mesh, 0.25);
            let settings = MeteringSettings {
                grid: [6, 5],
                ..MeteringSettings::default()
            };
            let camera = looking_down(Vec3::new(0.45, 0.55, 0.8), 64, 48);
            let m = run(&r, &settings, &camera, &solution).unwrap();
            let mut expected = Vec::new();
            for j in 0..5 {
                for i in 0..6 {
                    expected.extend(floor_hit(&settings, &camera, i, j));
                }
            }
            assert!(
                expected.len() > 5 && expected.len() < 30,
                "{} hits",
                expected.len()
            );
            assert_eq!(m.diffusors.len(), expected.len());
            assert_eq!(m.missed, 30 - expected.len());
            assert_eq!(m.excluded, 0);
            for (d, p) in m.diffusors.iter().zip(&expected) {
                assert!(
                    Vec3::from(d.position).distance(*p) < 1e-5,
                    "{:?} against {p}",
                    d.position
                );
                assert_eq!(d.normal, [0.0, 0.0, 1.0]);
                assert!(!d.gathered);
                let e = 1.0 + p.x + 0.25;
                assert!(
                    (d.irradiance[0] - e).abs() < 1e-5 * e,
                    "{:?} against {e}",
                    d.irradiance
                );
                assert!((d.scalar - e).abs() < 1e-5 * e);
            }
            let mut values: Vec<f32> = m.diffusors.iter().map(|d| d.scalar).collect();
            let med = median(&mut values);
            assert_eq!((m.median_irradiance, m.statistic_irradiance), (med, med));
            assert_eq!(m.scale, PI / med);
            assert_eq!(m.dark, 0);
            assert_eq!(
                m.warnings.len(),
                usize::from(2 * m.missed > 30),
                "{:?}",
                m.warnings
            );
            let below = Camera::look_at(
                Vec3::new(0.5, 0.5, -1.0),
                Vec3::new(0.5, 0.5, 0.0),
                Vec3::Y,
                30.0,
                8,
                8,
            )
            .unwrap();
            let error = run(&r, &settings, &below, &solution)
                .unwrap_err()
                .to_string();
            assert!(error.contains("none of the 30 grid rays"), "{error}");
            assert!(error.contains("two_sided"), "{error}");
        }

        /// Half the grid rays missing is not "most": the warning comes only
        /// when dark and missed diffusors are more than half of them. A
        /// camera over the floor's edge x = 1 with a 4 × 1 grid: two rays
        /// meet the floor, two miss; moved right, three miss; with an 8 × 1
        /// grid over x = 1.1, three meet it and five miss (so that 2·5 > 8
        /// tells the rule from 2 + 5 > 8, and from a total of 3·5).
        #[test]
        fn the_warning_comes_when_most_diffusors_miss_or_read_dark() {
            let r = room("", "");
            let solution = linear_solution(&r.mesh, 0.0);
            let mut checked = 0;
            for (cols, x, hits) in [(4, 1.0, 2), (4, 1.3, 1), (8, 1.1, 3)] {
                let settings = MeteringSettings {
                    grid: [cols, 1],
                    ..MeteringSettings::default()
                };
                let camera = looking_down(Vec3::new(x, 0.5, 1.0), 10, 10);
                let expected = (0..cols)
                    .filter_map(|i| floor_hit(&settings, &camera, i, 0))
                    .count();
                assert_eq!(expected, hits);
                let m = run(&r, &settings, &camera, &solution).unwrap();
                let n = cols as usize;
                assert_eq!((m.diffusors.len(), m.missed), (hits, n - hits));
                assert_eq!(
                    m.warnings.len(),
                    usize::from(2 * (n - hits) > n),
                    "x = {x}: {:?}",
                    m.warnings
                );
                checked += 1;
            }
            assert_eq!(checked, 3);
        }

        /// A diffusor reads dark under 1 % of the brightest: with the
        /// vertices at x ≤ 0.5 showing 1/300 of the others', the diffusors
        /// there are dark; counted exactly.
        #[test]
        fn diffusors_under_one_percent_of_the_brightest_are_dark() {
            let r = room("", "");
            let mut solution = linear_solution(&r.mesh, 0.0);
            // The brightest at 3, not 1, which would hide 1 % read as 1/100.
            for (e, v) in solution.irradiance.iter_mut().zip(&r.mesh.vertices) {
                *e = Vec3::splat(if v.position.x > 0.6 { 3.0 } else { 1e-2 });
            }
            let settings = MeteringSettings {
                grid: [8, 2],
                ..MeteringSettings::default()
            };
            let camera = looking_down(Vec3::new(0.5, 0.5, 0.4), 32, 16);
            let m = run(&r, &settings, &camera, &solution).unwrap();
            let brightest = m.diffusors.iter().map(|d| d.scalar).fold(0.0, f32::max);
            let dark = m
                .diffusors
                .iter()
                .filter(|d| d.scalar < 0.01 * brightest)
                .count();
            assert!(dark > 0 && dark < m.diffusors.len(), "{dark} dark");
            assert_eq!(m.dark, dark);
            assert_eq!(m.diffusors.len(), 16);
        }

        /// `metering.objects` keeps the diffusors on the named objects and
        /// counts the rest as excluded; a name that matches nothing is an
        /// error naming it and the objects there are; a grid that meets
        /// only excluded objects says so.
        #[test]
        fn named_objects_keep_their_diffusors_and_exclude_the_rest() {
            let r = room(
                r#"(name: "shelf", shape: Quad([(0, 0, 0.2), (0.5, 0, 0.2), (0.5, 1, 0.2), (0, 1, 0.2)]), material: "m"),"#,
                "",
            );
            let solution = linear_solution(&r.mesh, 0.0);
            let camera = looking_down(Vec3::new(0.5, 0.5, 1.5), 32, 32);
            let mut settings = MeteringSettings {
                grid: [4, 4],
                objects: Some(vec!["shelf".to_owned()]),
                ..MeteringSettings::default()
            };
            let m = run(&r, &settings, &camera, &solution).unwrap();
            assert_eq!(m.diffusors.len() + m.excluded + m.missed, 16);
            assert!(m.excluded > 0 && !m.diffusors.is_empty());
            assert!(
                m.diffusors
                    .iter()
                    .all(|d| (d.position[2] - 0.2).abs() < 1e-5 && d.position[0] < 0.5)
            );
            assert_eq!(
                wanted_objects(
                    Some(&["shelf".to_owned(), "floor".to_owned()]),
                    &["floor", "shelf"]
                )
                .unwrap(),
                Some(vec![1, 0])
            );
            assert_eq!(wanted_objects(None, &["floor"]).unwrap(), None);
            settings.objects = Some(vec!["lamp".to_owned()]);
            let error = run(&r, &settings, &camera, &solution)
                .unwrap_err()
                .to_string();
            assert!(
                error.contains("'lamp'") && error.contains("floor, shelf"),
                "{error}"
            );
            // Over the floor's far half only the floor is met.
            settings.objects = Some(vec!["shelf".to_owned()]);
            let right = looking_down(Vec3::new(0.8, 0.5, 0.3), 8, 8);
            let error = run(&r, &settings, &right, &solution)
                .unwrap_err()
                .to_string();
            assert!(
                error.contains("met only objects that metering.objects does not name"),
                "{error}"
            );
        }

        /// Hand-placed diffusors: on the floor (normal +z) one reads the
        /// solution there; one with `metering.gather` is gathered (a point
        /// light over the floor, nothing else: E = I·cosθ/r² at the gather's
        /// point); one 0.1 m off the floor is refused with its index and the
        /// distance; one facing the camera from its eye is refused.
        /// Tolerance: f32 rounding, 1e-5.
        #[test]
        fn placed_diffusors_on_a_surface_and_their_errors() {
            let r = room("", "Point(position: (0.5, 0.5, 1.0), intensity: (2, 2, 2))");
            let solution = linear_solution(&r.mesh, 0.5);
            let camera = looking_down(Vec3::new(0.5, 0.5, 2.0), 16, 16);
            let at = |p: [f32; 3], mount| PlacedDiffusor { position: p, mount };
            let mut settings = MeteringSettings {
                diffusors: Some(vec![at(
                    [0.3, 0.6, 0.0],
                    DiffusorMount::Surface([0.0, 0.0, 2.0]),
                )]),
                ..MeteringSettings::default()
            };
            let m = run(&r, &settings, &camera, &solution).unwrap();
            assert_eq!((m.diffusors.len(), m.missed, m.excluded), (1, 0, 0));
            let d = m.diffusors[0];
            assert!(
                !d.gathered && (d.irradiance[0] - (1.3 + 0.5)).abs() < 1e-5,
                "{d:?}"
            );
            assert_eq!(d.normal, [0.0, 0.0, 1.0]);
            settings.gather = Some(GatherSettings::default());
            let d = run(&r, &settings, &camera, &solution).unwrap().diffusors[0];
            let p = Vec3::new(0.3, 0.6, 0.0);
            let x = r.mesh.evaluation_point(r.mesh.piece_of_patch_near(0, p), p);
            let l = Vec3::new(0.5, 0.5, 1.0) - x;
            let e = 2.0 * (l.z / l.length()) / l.length_squared();
            assert!(
                d.gathered && (d.irradiance[0] - e).abs() < 1e-5 * e,
                "{d:?} against {e}"
            );
            settings.diffusors = Some(vec![
                at([0.3, 0.6, 0.0], DiffusorMount::Surface([0.0, 0.0, 1.0])),
                at([0.3, 0.6, 0.1], DiffusorMount::Surface([0.0, 0.0, 1.0])),
            ]);
            let error = run(&r, &settings, &camera, &solution)
                .unwrap_err()
                .to_string();
            assert!(
                error.contains("metering.diffusors[1]")
                    && error.contains("the nearest surface is 0.100 m away"),
                "{error}"
            );
            // The reach is DIFFUSOR_REACH of the scene's diagonal, the unit
            // floor's √2 m: 0.0141 m, and the error says so.
            assert!(error.contains("within 0.014 m"), "{error}");
            settings.diffusors = Some(vec![at(
                [0.5, 0.5, 2.0],
                DiffusorMount::Free(Facing::Camera),
            )]);
            let error = run(&r, &settings, &camera, &solution)
                .unwrap_err()
                .to_string();
            assert!(
                error.contains("metering.diffusors[0]") && error.contains("sits at its eye"),
                "{error}"
            );
        }

        /// Free diffusors under a point light of intensity I at distance r
        /// (the floor shows no light, so nothing reflects towards them): a flat one
        /// facing the light reads I/r²; one facing the camera reads
        /// I·cos(angle to the eye)/r²; a dome or sphere reads the mean over
        /// its normals of I·max(0, n·ω)/r², within ORIENTATION_KERNEL_ERROR
        /// of the exact kernels, I·(1 + ω·d)/4r² and I/4r². No spread: the
        /// light is exact.
        #[test]
        fn free_diffusors_under_a_point_light_read_their_kernels() {
            let light = Vec3::new(0.5, 0.5, 1.0);
            let r = room("", "Point(position: (0.5, 0.5, 1.0), intensity: (2, 2, 2))");
            // The floor shows nothing, so reflects nothing.
            let mut solution = linear_solution(&r.mesh, 0.0);
            solution.irradiance.fill(Vec3::ZERO);
            let camera = looking_down(Vec3::new(1.5, 0.5, 1.5), 16, 16);
            let p = Vec3::new(0.5, 0.5, 0.5);
            let e0 = 2.0 / 0.25;
            let to_eye = (camera.eye - p).normalize();
            let axis = Vec3::new(1.0, 0.0, 1.0).normalize();
            let cases = [
                (Facing::Direction([0.0, 0.0, 3.0]), e0, 1e-5),
                (Facing::Camera, e0 * to_eye.z, 1e-5),
                (
                    Facing::Dome([1.0, 0.0, 1.0]),
                    e0 * (1.0 + axis.z) / 4.0,
                    ORIENTATION_KERNEL_ERROR * 0.5 / ((1.0 + axis.z) / 4.0),
                ),
                (
                    Facing::DomeToCamera,
                    e0 * (1.0 + to_eye.z) / 4.0,
                    ORIENTATION_KERNEL_ERROR * 0.5 / ((1.0 + to_eye.z) / 4.0),
                ),
                (Facing::Sphere, e0 / 4.0, ORIENTATION_KERNEL_ERROR),
            ];
            let mut checked = 0;
            for (facing, expected, tolerance) in cases {
                let settings = MeteringSettings {
                    diffusors: Some(vec![PlacedDiffusor {
                        position: p.to_array(),
                        mount: DiffusorMount::Free(facing),
                    }]),
                    ..MeteringSettings::default()
                };
                let d = run(&r, &settings, &camera, &solution).unwrap().diffusors[0];
                assert!(d.gathered, "{facing:?}");
                assert!(
                    (d.irradiance[0] - expected).abs() <= tolerance * expected,
                    "{facing:?}: {:?} against {expected}",
                    d.irradiance
                );
                assert_eq!(
                    (d.standard_error, d.indirect),
                    ([0.0; 3], [0.0; 3]),
                    "{facing:?}"
                );
                // The set's own mean, exactly: (1/K) Σ E(n_k).
                let normals = match facing {
                    Facing::Dome(v) => orientations(Some(Vec3::from(v).normalize())),
                    Facing::DomeToCamera => orientations(Some(to_eye)),
                    Facing::Sphere => orientations(None),
                    _ => vec![Vec3::from(d.normal)],
                };
                let w = (light - p).normalize();
                let mean = normals.iter().map(|n| e0 * n.dot(w).max(0.0)).sum::<f32>()
                    / normals.len() as f32;
                assert!(
                    (d.irradiance[0] - mean).abs() < 1e-5 * e0,
                    "{facing:?}: {:?} against the set's {mean}",
                    d.irradiance
                );
                checked += 1;
            }
            assert_eq!(checked, 5);
        }

        /// A sphere diffusor between the floor (showing 1 + x) and open
        /// space: its standard error is that of a mean of independent
        /// gathers, √(Σ σ_k²)/K, and its parts add up.
        #[test]
        fn a_sphere_diffusors_error_is_that_of_a_mean_of_independent_gathers() {
            let r = room("", "");
            let solution = linear_solution(&r.mesh, 0.0);
            let camera = looking_down(Vec3::new(0.5, 0.5, 2.0), 16, 16);
            let settings = MeteringSettings {
                diffusors: Some(vec![PlacedDiffusor {
                    position: [0.5, 0.5, 0.3],
                    mount: DiffusorMount::Free(Facing::Sphere),
                }]),
                ..MeteringSettings::default()
            };
            let d = run(&r, &settings, &camera, &solution).unwrap().diffusors[0];
            let gather = FinalGather::new(
                &r.mesh,
                &r.caster,
                &solution,
                GatherSettings::default(),
                DIFFUSOR_SEED,
            );
            let key = random::hash(0x706c_6163_6564, &[0]);
            let p = Vec3::new(0.5, 0.5, 0.3);
            let normals = orientations(None);
            let k = normals.len() as f32;
            let (mut mean, mut var) = (Vec3::ZERO, Vec3::ZERO);
            for (i, &n) in normals.iter().enumerate() {
                let g = gather.gather(p, n, u32::MAX, random::hash(key, &[i as u64]));
                mean += g.irradiance;
                var += g.standard_error * g.standard_error;
            }
            let (mean, se) = (mean / k, var.powf(0.5) / k);
            assert!(se.x > 0.0);
            assert!(
                (d.irradiance[0] - mean.x).abs() < 1e-5 * mean.x,
                "{:?} against {mean}",
                d.irradiance
            );
            assert!(
                (d.standard_error[0] - se.x).abs() < 1e-5 * se.x,
                "{:?} against {se}",
                d.standard_error
            );
            assert!(
                (d.indirect[0] - d.irradiance[0]).abs() < 1e-5 * mean.x,
                "no direct light here"
            );
        }

        /// With nothing lit the statistic is 0 and m undefined: an error
        /// that names the statistic in words.
        #[test]
        fn an_unlit_scene_is_an_error_naming_the_statistic() {
            let r = room("", "");
            let mut solution = linear_solution(&r.mesh, 0.0);
            solution.irradiance.fill(Vec3::ZERO);
            let camera = looking_down(Vec3::new(0.5, 0.5, 0.6), 16, 16);
            let mut checked = 0;
            for (statistic, name) in [
                (
                    MeterStatistic::Median,
                    "the median diffusor irradiance is 0",
                ),
                (
                    MeterStatistic::TrimmedMean(0.1),
                    "the 10 % trimmed mean diffusor",
                ),
                (
                    MeterStatistic::Percentile(90.0),
                    "the 90th percentile diffusor",
                ),
            ] {
                let settings = MeteringSettings {
                    grid: [3, 3],
                    statistic,
                    ..MeteringSettings::default()
                };
                let error = run(&r, &settings, &camera, &solution)
                    .unwrap_err()
                    .to_string();
                assert!(
                    error.contains(name) && error.contains("9 of 9 diffusors receive no light"),
                    "{error}"
                );
                checked += 1;
            }
            assert_eq!(checked, 3);
        }
    }
}
