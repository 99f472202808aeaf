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
use crate::scene::{MeterScalar, MeteringSettings};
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
    let mut diffusors = Vec::new();
    let mut missed = 0;
    let gather = settings
        .gather
        .map(|g| FinalGather::new(mesh, caster, solution, g, DIFFUSOR_SEED));
    // A diffusor reads the solution where it sits, or gathers there.
    let measure = |piece: u32, p: Vec3, n: Vec3, key: u64| match &gather {
        Some(g) => {
            g.gather(p, n, mesh.pieces[piece as usize].patch, key)
                .irradiance
        }
        None => irradiance_at(mesh, solution, piece, p),
    };
    let mut add = |position: Vec3, normal: Vec3, e: Vec3| {
        diffusors.push(Diffusor {
            position: position.to_array(),
            normal: normal.to_array(),
            irradiance: e.to_array(),
            scalar: scalar(settings.scalar, e),
        })
    };
    match &settings.diffusors {
        Some(list) => {
            let reach = DIFFUSOR_REACH * mesh.scene_diagonal;
            for (i, d) in list.iter().enumerate() {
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
                add(
                    on.point,
                    n,
                    irradiance_at(mesh, solution, on.piece, on.point),
                );
            }
        }
        None => {
            let [cols, rows] = settings.grid;
            for j in 0..rows {
                for i in 0..cols {
                    let sx = (i as f32 + 0.5) / cols as f32 * camera.width as f32;
                    let sy = (j as f32 + 0.5) / rows as f32 * camera.height as f32;
                    let dir = camera.ray_direction(sx, sy);
                    match caster.closest_hit(camera.eye, dir, 0.0, f32::INFINITY) {
                        Some(h) if h.front => {
                            let n = mesh.pieces[h.piece as usize].normal;
                            let key = (j * cols + i) as u64;
                            add(h.point, n, measure(h.piece, h.point, n, key));
                        }
                        _ => missed += 1,
                    }
                }
            }
            if diffusors.is_empty() {
                return Err(Error::Metering(format!(
                    "none of the {} grid rays from the camera at {} meets the front of a surface (is the camera outside the scene or inside a wall?)",
                    cols * rows,
                    camera.eye
                )));
            }
        }
    }
    let mut values: Vec<f32> = diffusors.iter().map(|d| d.scalar).collect();
    let median = median(&mut values);
    if !(median.is_finite() && median > 0.0) {
        let dark = diffusors.iter().filter(|d| d.scalar <= 0.0).count();
        return Err(Error::Metering(format!(
            "the median diffusor irradiance is {median} W/m² ({dark} of {} diffusors receive no light): m = π/median is undefined",
            diffusors.len()
        )));
    }
    Ok(Metering {
        diffusors,
        missed,
        median_irradiance: median,
        scale: PI / median,
        exposure_bias: settings.exposure_bias,
    })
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
}
