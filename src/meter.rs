//! Incident light metering (Matkovic 1997): white Lambertian diffusors, their
//! irradiance from the solution, and the scale factor m = π / median(E).
//!
//! A diffusor is a white (albedo 1), non-emitting metering surface: its radiance
//! is E/π, so the scale that shows it at display value 1 is m = π/E (eq. 7.7). A
//! Lambertian surface of albedo a under the same light then shows as exactly a.
//! With many diffusors the median of their scalar irradiance is used (eq. 7.8).
//! Diffusors only measure: nothing in the solution or the image changes.

use crate::camera::Camera;
use crate::color::luminance;
use crate::error::{Error, Result};
use crate::final_gather::FinalGather;
use crate::mesh::{Mesh, OffSurface};
use crate::ray_caster::RayCaster;
use crate::scene::{MeterScalar, MeteringSettings, PlacedDiffusor};
use crate::solve::Solution;
use glam::Vec3;
use serde::Serialize;
use std::f32::consts::PI;

/// Seed of the diffusors' gathers: metering is a measurement, fixed once.
const DIFFUSOR_SEED: u64 = 0x6d65_7465_7269_6e67;

/// A hand-placed diffusor must lie within this fraction of the scene's diagonal
/// of a surface facing its normal ([`Mesh::locate`], the rule the probes use):
/// looser than a probe's default, as positions typed into a scene file are.
pub const DIFFUSOR_REACH: f32 = 1e-2;

/// One metering diffusor.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Diffusor {
    /// Position on a surface, metres.
    pub position: [f32; 3],
    /// Unit normal of the diffusing surface.
    pub normal: [f32; 3],
    /// Irradiance it receives (with ambient when shown), W·m⁻² per channel.
    pub irradiance: [f32; 3],
    /// The scalar of that irradiance used for the median, W·m⁻².
    pub scalar: f32,
}

/// The result of metering.
#[derive(Clone, Debug, Serialize)]
pub struct Metering {
    /// The diffusors that found a surface.
    pub diffusors: Vec<Diffusor>,
    /// Automatic grid rays that hit nothing or a surface's back.
    pub missed: usize,
    /// Median scalar irradiance, W·m⁻².
    pub median_irradiance: f32,
    /// Scale factor m = π / median, sr·W⁻¹·m² (radiance → display value).
    pub scale: f32,
    /// Exposure bias c: incident metering displays clip(c·m·L)
    pub exposure_bias: f32,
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

/// Places the diffusors and computes m.
pub fn meter(
    settings: &MeteringSettings,
    camera: &Camera,
    mesh: &Mesh,
    caster: &RayCaster,
    solution: &Solution,
) -> Result<Metering> {
    let gather = settings
        .gather
        .map(|g| FinalGather::new(mesh, caster, solution, g, DIFFUSOR_SEED));
    let (placed, missed) = match &settings.diffusors {
        Some(list) => (placed_diffusors(list, mesh)?, 0),
        None => grid_diffusors(settings.grid, camera, mesh, caster)?,
    };
    let diffusors: Vec<Diffusor> = placed
        .iter()
        .map(|d| {
            // A diffusor reads the solution where it sits, or gathers there.
            // Hand-placed ones always read the solution: a known gap, left for
            // the issue that completes incident metering.
            let e = match (&gather, d.key) {
                (Some(g), Some(key)) => {
                    g.gather(d.point, d.normal, mesh.pieces[d.piece as usize].patch, key)
                        .irradiance
                }
                _ => irradiance_at(mesh, solution, d.piece, d.point),
            };
            Diffusor {
                position: d.point.to_array(),
                normal: d.normal.to_array(),
                irradiance: e.to_array(),
                scalar: scalar(settings.scalar, e),
            }
        })
        .collect();
    let median = median_scalar(&diffusors)?;
    Ok(Metering {
        diffusors,
        missed,
        median_irradiance: median,
        scale: PI / median,
        exposure_bias: settings.exposure_bias,
    })
}

/// Where a diffusor sits, before it measures anything.
struct Placement {
    piece: u32,
    /// On the surface, metres.
    point: Vec3,
    /// Unit normal of the diffusing surface.
    normal: Vec3,
    /// Random-number key of its gather; `None` for a hand-placed diffusor.
    key: Option<u64>,
}

/// Hand-placed diffusors, each located on the surface under it (within
/// [`DIFFUSOR_REACH`] of the scene's diagonal, facing its normal).
fn placed_diffusors(list: &[PlacedDiffusor], mesh: &Mesh) -> Result<Vec<Placement>> {
    let reach = DIFFUSOR_REACH * mesh.scene_diagonal;
    list.iter()
        .enumerate()
        .map(|(i, d)| {
            let n = Vec3::from(d.normal).normalize();
            let p = Vec3::from(d.position);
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
                    "metering.diffusors[{i}] at {p} (normal {n}) is not on a surface facing its normal within {reach:.3} m: {detail}"
                ))
            })?;
            Ok(Placement {
                piece: on.piece,
                point: on.point,
                normal: n,
                key: None,
            })
        })
        .collect()
}

/// Diffusors where a `cols × rows` grid of camera rays through the pixel
/// centres of the image's cells first meets the front of a surface, with its
/// normal; and how many rays missed.
fn grid_diffusors(
    [cols, rows]: [u32; 2],
    camera: &Camera,
    mesh: &Mesh,
    caster: &RayCaster,
) -> Result<(Vec<Placement>, usize)> {
    let mut placed = Vec::new();
    let mut missed = 0;
    for j in 0..rows {
        for i in 0..cols {
            let sx = (i as f32 + 0.5) / cols as f32 * camera.width as f32;
            let sy = (j as f32 + 0.5) / rows as f32 * camera.height as f32;
            let dir = camera.ray_direction(sx, sy);
            match caster.closest_hit(camera.eye, dir, 0.0, f32::INFINITY) {
                Some(h) if h.front => placed.push(Placement {
                    piece: h.piece,
                    point: h.point,
                    normal: mesh.pieces[h.piece as usize].normal,
                    key: Some((j * cols + i) as u64),
                }),
                _ => missed += 1,
            }
        }
    }
    if placed.is_empty() {
        return Err(Error::Metering(format!(
            "none of the {} grid rays from the camera at {} meets the front of a surface (is the camera outside the scene or inside a wall?)",
            cols * rows,
            camera.eye
        )));
    }
    Ok((placed, missed))
}

/// The median of the diffusors' scalars, W·m⁻²; an error when it is not a
/// positive number (m = π/median would be undefined).
fn median_scalar(diffusors: &[Diffusor]) -> Result<f32> {
    let mut values: Vec<f32> = diffusors.iter().map(|d| d.scalar).collect();
    let median = median(&mut values);
    if !(median.is_finite() && median > 0.0) {
        let dark = diffusors.iter().filter(|d| d.scalar <= 0.0).count();
        return Err(Error::Metering(format!(
            "the median diffusor irradiance is {median} W/m² ({dark} of {} diffusors receive no light): m = π/median is undefined",
            diffusors.len()
        )));
    }
    Ok(median)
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
