//! Calculation grids (`diffusor grid`): the points of each grid of the scene
//! file, their illuminance, and the figures a lighting designer reads off
//! them: Ē, E_min, E_max, the uniformity U0 = E_min/Ē and E_min/E_max.
//!
//! **Spacing.** EN 12464-1 (2011 Annex / 2021 §5.2): the largest spacing is
//! p = 0.2 × 5^log10(d) m, d the longer side of the calculation area in
//! metres (p ≤ 10 m); along each side of length s there are n = ⌈s/p⌉ points,
//! at the centres of n equal cells, so that no point lies on the edge and the
//! spacing used, s/n, is at most p. `Fixed(p)` uses the same rule with the
//! given p. A `border` (e.g. 0.5 m, the band along the walls the standard
//! usually leaves out of the task area) is taken off every side first: d and
//! the cells are those of the area inside the band.
//!
//! **Areas.** A workplane's area is its outline's bounding box inside the
//! band; cells whose centre lies outside the outline, or nearer than `border`
//! to one of its edges, have no point (a rectangle keeps all of them). A
//! vertical grid is the rectangle above its base line, the band taken off
//! its ends, its bottom and its top.
//!
//! **Reading a point.** A grid point is a flat diffusor in free space: it is
//! measured by [`FinalGather::gather`] with no own patch, the machinery that
//! measures metering's free-space diffusors ([`crate::meter`]): the direct
//! light exact (point lights one shadow ray each, area emitters Lambert's
//! factor × a sampled visible fraction), the indirect light cosine rays
//! reading the solution. A point inside or behind geometry reads what reaches
//! its normal there (under a desk: the shadow; inside a closed desk: nothing
//! but what the desk's back faces let through, which is nothing);
//! [`GridReading::inside`] marks a point whose rays along its normal and
//! against it both leave through a surface's back, i.e. a point inside a
//! closed object, and the command warns about them.
//!
//! Units: positions in metres; irradiance internally W·m⁻² per channel,
//! reported in the scene's [`Units`] (W·m⁻² or lux).

use crate::error::{Error, Result};
use crate::final_gather::FinalGather;
use crate::mesh::RECEIVER_LIFT;
use crate::random;
use crate::ray_caster::RayCaster;
use crate::scene::{CalculationGrid, GridSpacing, GridSurface};
use crate::units::Units;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;

/// The largest spacing EN 12464-1's formula gives, metres.
pub const MAX_AUTO_SPACING: f32 = 10.0;

/// A grid may have at most this many points (a `Fixed` spacing of a
/// millimetre over a hall would otherwise ask for billions).
pub const MAX_POINTS: usize = 1_000_000;

/// EN 12464-1's largest grid spacing for an area whose longer side is `d`
/// metres: p = 0.2 × 5^log10(d), at most [`MAX_AUTO_SPACING`].
pub fn auto_spacing(d: f32) -> f32 {
    (0.2 * 5f64.powf((d as f64).log10())).min(MAX_AUTO_SPACING as f64) as f32
}

/// Points along a side of `length` metres at spacing at most `spacing`:
/// n = ⌈length/spacing⌉, at least 1. A quotient within 1e-6 (relative) above
/// an integer is that integer: 1 m / 0.2 m is 5 in exact arithmetic and must
/// not become 6 by the rounding of 0.2.
pub fn points_along(length: f32, spacing: f32) -> u32 {
    let q = length as f64 / spacing as f64;
    ((q * (1.0 - 1e-6)).ceil().max(1.0)) as u32
}

/// One point of a grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridPoint {
    /// Position, metres.
    pub position: Vec3,
    /// Unit normal the irradiance is measured on.
    pub normal: Vec3,
}

/// A grid's points and how they were chosen.
#[derive(Clone, Debug, Serialize)]
pub struct GridLayout {
    /// The grid's name.
    pub name: String,
    /// "workplane at y = 0.8 m over polygon", "vertical …".
    pub description: String,
    /// `auto` (EN 12464-1) or `fixed`.
    pub spacing_rule: &'static str,
    /// The largest spacing allowed, metres (EN 12464-1's p, or the fixed one).
    pub max_spacing_m: f32,
    /// The spacing used along each side, metres (≤ `max_spacing_m`).
    pub cell_m: [f32; 2],
    /// The area's longer side inside the border, metres (EN 12464-1's d).
    pub longer_side_m: f32,
    /// The border band left out, metres.
    pub border_m: f32,
    /// Cells along each side (columns × rows).
    pub cells: [u32; 2],
    /// The points (one per cell whose centre is in the area), row by row.
    #[serde(skip)]
    pub points: Vec<GridPoint>,
}

/// Lays out a grid's points (module docs). Errors name the grid.
pub fn layout(grid: &CalculationGrid) -> Result<GridLayout> {
    let who = format!("grid '{}'", grid.name);
    let b = grid.border;
    // The area as an origin, two unit directions and their lengths.
    let (origin, u_dir, v_dir, lengths, normal, description) = match &grid.surface {
        GridSurface::Workplane {
            height,
            outline,
            source,
        } => {
            let (lo, hi) = bounds(outline);
            (
                Vec3::new(lo.x, *height, lo.y),
                Vec3::X,
                Vec3::Z,
                hi - lo,
                Vec3::Y,
                format!("workplane at y = {height} m over {source}"),
            )
        }
        GridSurface::Vertical {
            from,
            to,
            bottom,
            top,
            normal,
        } => {
            let along = *to - *from;
            (
                Vec3::new(from.x, *bottom, from.y),
                Vec3::new(along.x, 0.0, along.y).normalize(),
                Vec3::Y,
                Vec2::new(along.length(), top - bottom),
                *normal,
                format!(
                    "vertical from ({}, {}) to ({}, {}), y = {bottom} … {top} m, facing ({:.3}, {:.3}, {:.3})",
                    from.x, from.y, to.x, to.y, normal.x, normal.y, normal.z
                ),
            )
        }
    };
    let inner = lengths - Vec2::splat(2.0 * b);
    if !(inner.x > 0.0 && inner.y > 0.0) {
        return Err(Error::invalid(
            &who,
            format!(
                "border {b} m leaves no area inside a {} × {} m area",
                lengths.x, lengths.y
            ),
        ));
    }
    let d = inner.x.max(inner.y);
    let (rule, p) = match grid.spacing {
        GridSpacing::Auto => ("auto", auto_spacing(d)),
        GridSpacing::Fixed(p) => ("fixed", p),
    };
    let cells = [points_along(inner.x, p), points_along(inner.y, p)];
    let count = cells[0] as u64 * cells[1] as u64;
    if count > MAX_POINTS as u64 {
        return Err(Error::invalid(
            &who,
            format!(
                "spacing {p} m over {} × {} m makes {} × {} = {count} points, more than {MAX_POINTS}",
                inner.x, inner.y, cells[0], cells[1]
            ),
        ));
    }
    let cell = Vec2::new(inner.x / cells[0] as f32, inner.y / cells[1] as f32);
    let keep = |q: Vec3| -> bool {
        match &grid.surface {
            GridSurface::Workplane { outline, .. } => {
                let q = Vec2::new(q.x, q.z);
                contains(outline, q) && (b == 0.0 || distance_to_edges(outline, q) >= b)
            }
            GridSurface::Vertical { .. } => true,
        }
    };
    let mut points = Vec::with_capacity(count as usize);
    for j in 0..cells[1] {
        for i in 0..cells[0] {
            let (s, t) = (b + (i as f32 + 0.5) * cell.x, b + (j as f32 + 0.5) * cell.y);
            let q = origin + u_dir * s + v_dir * t;
            if keep(q) {
                points.push(GridPoint {
                    position: q,
                    normal,
                });
            }
        }
    }
    if points.is_empty() {
        return Err(Error::invalid(
            &who,
            format!("no cell centre lies inside the area at least {b} m from its edges"),
        ));
    }
    Ok(GridLayout {
        name: grid.name.clone(),
        description,
        spacing_rule: rule,
        max_spacing_m: p,
        cell_m: cell.to_array(),
        longer_side_m: d,
        border_m: b,
        cells,
        points,
    })
}

fn bounds(outline: &[Vec2]) -> (Vec2, Vec2) {
    outline.iter().fold(
        (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    )
}

/// Whether `q` is inside the polygon (even–odd rule, so either winding).
fn contains(outline: &[Vec2], q: Vec2) -> bool {
    let n = outline.len();
    let mut inside = false;
    for i in 0..n {
        let (a, c) = (outline[i], outline[(i + 1) % n]);
        if (a.y > q.y) != (c.y > q.y) && q.x < a.x + (q.y - a.y) / (c.y - a.y) * (c.x - a.x) {
            inside = !inside;
        }
    }
    inside
}

/// The distance from `q` to the nearest edge of the polygon, metres.
fn distance_to_edges(outline: &[Vec2], q: Vec2) -> f32 {
    let n = outline.len();
    (0..n)
        .map(|i| {
            let (a, c) = (outline[i], outline[(i + 1) % n]);
            let e = c - a;
            let t = ((q - a).dot(e) / e.length_squared().max(f32::MIN_POSITIVE)).clamp(0.0, 1.0);
            (q - (a + e * t)).length()
        })
        .fold(f32::INFINITY, f32::min)
}

/// What one grid point read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridReading {
    /// Irradiance on the point's normal, W·m⁻² per channel.
    pub irradiance: Vec3,
    /// The gather's standard error of it, W·m⁻² per channel.
    pub standard_error: Vec3,
    /// Inside a closed object: the rays along the normal and against it both
    /// leave through a surface's back.
    pub inside: bool,
}

/// Reads every point of `layout` by `gather`; `grid_index` keeps the grids'
/// samples independent. Deterministic for any thread count: each point's
/// samples are keyed by (grid, point).
pub fn evaluate(
    layout: &GridLayout,
    gather: &FinalGather,
    caster: &RayCaster,
    scene_diagonal: f32,
    grid_index: usize,
) -> Vec<GridReading> {
    let lift = RECEIVER_LIFT * scene_diagonal;
    layout
        .points
        .par_iter()
        .enumerate()
        .map(|(k, p)| {
            let key = random::hash(grid_index as u64, &[k as u64]);
            let g = gather.gather(p.position, p.normal, u32::MAX, key);
            let leaves_through_back = |dir: Vec3| {
                caster
                    .closest_hit(p.position + dir * lift, dir, 0.0, f32::INFINITY)
                    .is_some_and(|h| !h.front)
            };
            GridReading {
                irradiance: g.irradiance,
                standard_error: g.standard_error,
                inside: leaves_through_back(p.normal) && leaves_through_back(-p.normal),
            }
        })
        .collect()
}

/// A grid's summary over its points, in the reported unit of the
/// luminance-weighted irradiance ([`Units::illuminance`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GridStatistics {
    /// Points summarised.
    pub points: usize,
    /// Ē, the mean.
    pub mean: f32,
    /// E_min.
    pub min: f32,
    /// E_max.
    pub max: f32,
    /// U0 = E_min / Ē; `None` when Ē is 0.
    pub u0: Option<f32>,
    /// E_min / E_max; `None` when E_max is 0.
    pub min_over_max: Option<f32>,
}

/// Ē (summed in f64), E_min, E_max, U0 and E_min/E_max of `values`
/// (non-empty).
pub fn statistics(values: &[f32]) -> GridStatistics {
    let mean = (values.iter().map(|&v| v as f64).sum::<f64>() / values.len() as f64) as f32;
    let min = values.iter().copied().fold(f32::INFINITY, f32::min);
    let max = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    GridStatistics {
        points: values.len(),
        mean,
        min,
        max,
        u0: (mean > 0.0).then(|| min / mean),
        min_over_max: (max > 0.0).then(|| min / max),
    }
}

/// The grid CSV: one row per point, `grid,x_m,y_m,z_m,nx,ny,nz`, the
/// irradiance per channel and luminance-weighted in the scene's units
/// (`E_r_W_m2,E_g_W_m2,E_b_W_m2,E_W_m2,se_E_W_m2`, or
/// `E_r_lx,E_g_lx,E_b_lx,E_lux,se_E_lux`: each channel ×683, their Rec. 709
/// sum the illuminance), the last the luminance-weighted standard error
/// Y(se) (an upper bound: the channels' errors are correlated, at most fully).
pub fn to_csv(grids: &[(&GridLayout, &[GridReading])], units: Units) -> String {
    let sfx = units.irradiance_suffix();
    let weighted = units.weighted_irradiance_column();
    let mut s = format!(
        "grid,x_m,y_m,z_m,nx,ny,nz,E_r_{sfx},E_g_{sfx},E_b_{sfx},{weighted},se_{weighted}\n"
    );
    for (layout, readings) in grids {
        let name = csv_field(&layout.name);
        for (p, r) in layout.points.iter().zip(readings.iter()) {
            let (x, n) = (p.position, p.normal);
            let e = units.irradiance_channels(r.irradiance);
            let _ = writeln!(
                s,
                "{name},{},{},{},{},{},{},{},{},{},{},{}",
                x.x,
                x.y,
                x.z,
                n.x,
                n.y,
                n.z,
                e.x,
                e.y,
                e.z,
                units.illuminance(r.irradiance),
                units.illuminance(r.standard_error),
            );
        }
    }
    s
}

/// A CSV field, quoted when it holds a comma, a quote or a line break.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// EN 12464-1's p = 0.2 × 5^log10(d) and n = ⌈d/p⌉, by hand:
    /// d = 1 m: 5^0 = 1, p = 0.2 m, n = 5;
    /// d = 5 m: 5^0.69897 = e^(0.69897 × 1.60944) = e^1.12495 = 3.0801,
    ///   p = 0.61602 m, 5/0.61602 = 8.117, n = 9;
    /// d = 10 m: 5^1 = 5, p = 1 m, n = 10;
    /// d = 20 m: 5^1.30103 = 5 × 5^0.30103 = 5 × 1.62334 = 8.1167,
    ///   p = 1.62334 m, 20/1.62334 = 12.32, n = 13.
    /// Tolerance 1e-4 relative: the hand values' five digits.
    #[test]
    fn en_12464_spacing_and_counts_by_hand() {
        let cases = [
            (1.0, 0.2, 5),
            (5.0, 0.61602, 9),
            (10.0, 1.0, 10),
            (20.0, 1.62334, 13),
        ];
        let mut checked = 0;
        for (d, p, n) in cases {
            let got = auto_spacing(d);
            assert!(((got - p) / p).abs() < 1e-4, "d = {d}: p = {got}, want {p}");
            assert_eq!(points_along(d, got), n, "d = {d}");
            checked += 1;
        }
        assert_eq!(checked, 4);
        // Capped at 10 m (d = 10^(log5(50)+1) ≈ 1.7 km would give 10 m).
        assert_eq!(auto_spacing(1e5), MAX_AUTO_SPACING);
        // An exact quotient is not a cell more.
        assert_eq!(points_along(3.0, 0.3), 10);
        assert_eq!(points_along(3.0001, 0.3), 11);
        assert_eq!(points_along(0.01, 0.3), 1);
    }

    fn workplane(outline: Vec<Vec2>, spacing: GridSpacing, border: f32) -> CalculationGrid {
        CalculationGrid {
            name: "desk".into(),
            surface: GridSurface::Workplane {
                height: 0.8,
                outline,
                source: "polygon".into(),
            },
            spacing,
            border,
        }
    }

    fn rect(w: f32, h: f32) -> Vec<Vec2> {
        vec![
            Vec2::ZERO,
            Vec2::new(w, 0.0),
            Vec2::new(w, h),
            Vec2::new(0.0, h),
        ]
    }

    /// A 5 m × 3 m room: d = 5, p = 0.61602, 9 × 5 (3/0.616 = 4.87) cells,
    /// every centre a half cell from the edges; with a 0.5 m border the area is
    /// 4 × 2: d = 4, p = 0.2 × 5^0.60206 = 0.52706, 8 × 4 cells of 0.5 m.
    #[test]
    fn points_sit_at_cell_centres_inside_the_border() {
        let g = layout(&workplane(rect(5.0, 3.0), GridSpacing::Auto, 0.0)).unwrap();
        assert_eq!(g.cells, [9, 5]);
        assert_eq!(g.points.len(), 45);
        let first = g.points[0].position;
        assert!(
            (first - Vec3::new(2.5 / 9.0, 0.8, 0.3)).length() < 1e-6,
            "{first}"
        );
        assert!(g.points.iter().all(|p| p.normal == Vec3::Y));
        let g = layout(&workplane(rect(5.0, 3.0), GridSpacing::Auto, 0.5)).unwrap();
        assert_eq!(g.cells, [8, 4]);
        assert_eq!(g.longer_side_m, 4.0);
        let lo = g
            .points
            .iter()
            .map(|p| p.position.x.min(p.position.z))
            .fold(9.0, f32::min);
        assert!((lo - 0.75).abs() < 1e-6, "{lo}"); // 0.5 + half of a 0.5 m cell
        // An L-shaped room loses the cells outside it: a 4 × 4 square less its
        // 2 × 2 corner, at 1 m: 16 − 4 = 12 points.
        let l = vec![
            Vec2::ZERO,
            Vec2::new(4.0, 0.0),
            Vec2::new(4.0, 2.0),
            Vec2::new(2.0, 2.0),
            Vec2::new(2.0, 4.0),
            Vec2::new(0.0, 4.0),
        ];
        let g = layout(&workplane(l, GridSpacing::Fixed(1.0), 0.0)).unwrap();
        assert_eq!((g.cells, g.points.len()), ([4, 4], 12));
    }

    #[test]
    fn impossible_layouts_are_refused_by_grid_name() {
        let e = layout(&workplane(rect(1.0, 1.0), GridSpacing::Auto, 0.5))
            .unwrap_err()
            .to_string();
        assert!(e.contains("grid 'desk'") && e.contains("border"), "{e}");
        let e = layout(&workplane(
            rect(100.0, 100.0),
            GridSpacing::Fixed(0.01),
            0.0,
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("grid 'desk'") && e.contains("points"), "{e}");
    }

    /// A vertical grid 2 m long, 1 m to 2 m high, facing left of +x (that is
    /// −z, since y × x = −z), at 0.5 m: 4 × 2 points on the plane z = 0.
    #[test]
    fn a_vertical_grid_stands_on_its_base_line() {
        let g = CalculationGrid {
            name: "wall".into(),
            surface: GridSurface::Vertical {
                from: Vec2::ZERO,
                to: Vec2::new(2.0, 0.0),
                bottom: 1.0,
                top: 2.0,
                normal: Vec3::NEG_Z,
            },
            spacing: GridSpacing::Fixed(0.5),
            border: 0.0,
        };
        let l = layout(&g).unwrap();
        assert_eq!((l.cells, l.points.len()), ([4, 2], 8));
        assert!(
            l.points
                .iter()
                .all(|p| p.position.z == 0.0 && p.normal == Vec3::NEG_Z)
        );
        assert_eq!(l.points[0].position, Vec3::new(0.25, 1.25, 0.0));
        assert_eq!(l.points[7].position, Vec3::new(1.75, 1.75, 0.0));
    }

    /// U0 and the ratios from the values by hand: mean of (1, 2, 3, 6) = 3.
    #[test]
    fn statistics_of_known_values() {
        let s = statistics(&[2.0, 6.0, 1.0, 3.0]);
        assert_eq!((s.points, s.mean, s.min, s.max), (4, 3.0, 1.0, 6.0));
        assert_eq!(s.u0, Some(1.0 / 3.0));
        assert_eq!(s.min_over_max, Some(1.0 / 6.0));
        let dark = statistics(&[0.0, 0.0]);
        assert_eq!((dark.u0, dark.min_over_max), (None, None));
    }
}
