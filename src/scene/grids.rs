//! Calculation grids as the scene file names them (`grids`), checked: where
//! each grid lies and how its points are spaced. The points themselves, the
//! EN 12464-1 spacing and the statistics are [`crate::grid`]'s.
//!
//! Coordinates: metres, y up; a workplane's outline is a polygon in the x–z
//! plane (its points as `(x, z)`).

use super::SceneObject;
use crate::error::{Error, Result};
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// How far apart a grid's points are.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
pub enum GridSpacing {
    /// EN 12464-1: p = 0.2 × 5^log10(d) m, d the longer side of the area, at
    /// most 10 m.
    #[default]
    Auto,
    /// This spacing, metres (> 0).
    Fixed(f32),
}

/// Which side of its base line a vertical grid faces, seen walking from
/// `from` to `to` upright (y up).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
pub enum Side {
    /// The normal is y × (to − from).
    Left,
    /// The normal is (to − from) × y.
    Right,
}

/// A grid's plane and extent, checked.
#[derive(Clone, Debug, PartialEq)]
pub enum GridSurface {
    /// A horizontal plane at y = `height`, measuring on an upward normal.
    Workplane {
        /// Height of the plane, metres.
        height: f32,
        /// The area's outline in (x, z), at least 3 points, non-zero area.
        outline: Vec<Vec2>,
        /// Where the outline came from, for the output ("polygon", or
        /// "object 'floor' (bounding box in x–z)").
        source: String,
    },
    /// A vertical rectangle above a base line, measuring on its horizontal
    /// normal.
    Vertical {
        /// Start of the base line, (x, z) metres.
        from: Vec2,
        /// End of the base line, (x, z) metres; ≠ `from`.
        to: Vec2,
        /// Bottom edge height y, metres.
        bottom: f32,
        /// Top edge height y, metres; > `bottom`.
        top: f32,
        /// Unit horizontal normal of the measuring side.
        normal: Vec3,
    },
}

/// A checked calculation grid.
#[derive(Clone, Debug, PartialEq)]
pub struct CalculationGrid {
    /// Name from the scene file (unique).
    pub name: String,
    /// Where it lies.
    pub surface: GridSurface,
    /// How its points are spaced.
    pub spacing: GridSpacing,
    /// Width of the band along the area's edges left without points, metres
    /// (≥ 0).
    pub border: f32,
}

/// The description of one grid in the scene file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridDesc {
    /// Name used in the output and in messages.
    pub name: String,
    /// A workplane or a vertical plane.
    pub kind: GridKindDesc,
    /// A workplane's area: an object's footprint or a polygon (not for a
    /// vertical grid, whose kind gives its extent).
    #[serde(default)]
    pub over: Option<GridAreaDesc>,
    /// `Auto` (EN 12464-1) or `Fixed(metres)`.
    #[serde(default)]
    pub spacing: GridSpacing,
    /// Band along the edges without points, metres.
    #[serde(default)]
    pub border: f32,
}

/// A grid's kind as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum GridKindDesc {
    /// A horizontal plane at y = `height` metres, normal up.
    Workplane {
        /// Metres.
        height: f32,
    },
    /// A vertical plane above the base line (x, z) `from`–`to`, from y =
    /// `bottom` to y = `top`, facing the given side.
    Vertical {
        /// (x, z), metres.
        from: [f32; 2],
        /// (x, z), metres.
        to: [f32; 2],
        /// Metres.
        bottom: f32,
        /// Metres.
        top: f32,
        /// Seen walking from `from` to `to`.
        facing: Side,
    },
}

/// A workplane's area as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum GridAreaDesc {
    /// The bounding box in x–z of the named object's faces (an OBJ's groups,
    /// `name/group`, count as the object).
    Object(String),
    /// A polygon of (x, z) points, in either order.
    Polygon(Vec<[f32; 2]>),
}

/// Checks the scene file's `grids` against the scene's objects.
pub fn checked(descs: &[GridDesc], objects: &[SceneObject]) -> Result<Vec<CalculationGrid>> {
    let mut grids: Vec<CalculationGrid> = Vec::with_capacity(descs.len());
    for (i, d) in descs.iter().enumerate() {
        let who = format!("grids[{i}] '{}'", d.name);
        if d.name.trim().is_empty() {
            return Err(Error::invalid(format!("grids[{i}]"), "name is empty"));
        }
        if grids.iter().any(|g| g.name == d.name) {
            return Err(Error::invalid(&who, "another grid has this name"));
        }
        grids.push(grid(d, objects).map_err(|m| Error::invalid(&who, m))?);
    }
    Ok(grids)
}

fn grid(d: &GridDesc, objects: &[SceneObject]) -> std::result::Result<CalculationGrid, String> {
    match d.spacing {
        GridSpacing::Fixed(p) if !(p.is_finite() && p > 0.0) => {
            return Err(format!("spacing Fixed({p}) must be a length > 0 metres"));
        }
        _ => {}
    }
    if !(d.border.is_finite() && d.border >= 0.0) {
        return Err(format!("border {} must be a length ≥ 0 metres", d.border));
    }
    let surface = match (&d.kind, &d.over) {
        (GridKindDesc::Workplane { height }, Some(over)) => {
            if !height.is_finite() {
                return Err(format!("height {height} must be finite"));
            }
            let (outline, source) = match over {
                GridAreaDesc::Polygon(points) => (polygon(points)?, "polygon".to_string()),
                GridAreaDesc::Object(name) => (
                    footprint(name, objects)?,
                    format!("object '{name}' (bounding box in x–z)"),
                ),
            };
            GridSurface::Workplane {
                height: *height,
                outline,
                source,
            }
        }
        (GridKindDesc::Workplane { .. }, None) => {
            return Err(
                "a Workplane needs `over: Object(\"name\")` or `over: Polygon([(x, z), ...])`"
                    .into(),
            );
        }
        (GridKindDesc::Vertical { .. }, Some(_)) => {
            return Err(
                "a Vertical grid takes its extent from from/to/bottom/top, not `over`".into(),
            );
        }
        (
            GridKindDesc::Vertical {
                from,
                to,
                bottom,
                top,
                facing,
            },
            None,
        ) => {
            let (a, b) = (Vec2::from(*from), Vec2::from(*to));
            if !(a.is_finite() && b.is_finite() && bottom.is_finite() && top.is_finite()) {
                return Err("from, to, bottom and top must be finite".into());
            }
            if (b - a).length() <= 0.0 {
                return Err(format!("from {from:?} and to {to:?} are the same point"));
            }
            if top <= bottom {
                return Err(format!("top {top} must be above bottom {bottom}"));
            }
            let along = Vec3::new(b.x - a.x, 0.0, b.y - a.y).normalize();
            let normal = match facing {
                Side::Left => Vec3::Y.cross(along),
                Side::Right => along.cross(Vec3::Y),
            };
            GridSurface::Vertical {
                from: a,
                to: b,
                bottom: *bottom,
                top: *top,
                normal,
            }
        }
    };
    Ok(CalculationGrid {
        name: d.name.clone(),
        surface,
        spacing: d.spacing,
        border: d.border,
    })
}

/// A written polygon, refused when it has fewer than 3 points, a point that
/// is not finite, or no area (all points on a line, to f32 rounding of its
/// extent: |area| ≤ 1e-6 × the bounding box's diagonal²).
fn polygon(points: &[[f32; 2]]) -> std::result::Result<Vec<Vec2>, String> {
    if points.len() < 3 {
        return Err(format!(
            "Polygon has {} points; a polygon needs at least 3",
            points.len()
        ));
    }
    let outline: Vec<Vec2> = points.iter().map(|&p| Vec2::from(p)).collect();
    if !outline.iter().all(|p| p.is_finite()) {
        return Err("Polygon points must be finite".into());
    }
    let area = signed_area(&outline).abs();
    let (lo, hi) = outline.iter().fold(
        (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    if area <= 1e-6 * (hi - lo).length_squared() || area == 0.0 {
        return Err(format!(
            "Polygon {points:?} is degenerate: it encloses no area (its points lie on a line)"
        ));
    }
    Ok(outline)
}

/// Shoelace area, positive when counter-clockwise in (x, z), m².
pub fn signed_area(outline: &[Vec2]) -> f32 {
    let n = outline.len();
    0.5 * (0..n)
        .map(|i| outline[i].perp_dot(outline[(i + 1) % n]))
        .sum::<f32>()
}

/// The bounding box in x–z of the faces of the objects called `name` (or
/// `name/…`, an OBJ's groups), as a rectangle.
fn footprint(name: &str, objects: &[SceneObject]) -> std::result::Result<Vec<Vec2>, String> {
    let prefix = format!("{name}/");
    let mut lo = Vec2::splat(f32::INFINITY);
    let mut hi = Vec2::splat(f32::NEG_INFINITY);
    let mut found = false;
    for o in objects
        .iter()
        .filter(|o| o.name == name || o.name.starts_with(&prefix))
    {
        found = true;
        for v in o.faces.iter().flat_map(|f| &f.vertices) {
            lo = lo.min(Vec2::new(v.x, v.z));
            hi = hi.max(Vec2::new(v.x, v.z));
        }
    }
    if !found {
        let names: Vec<&str> = objects.iter().map(|o| o.name.as_str()).collect();
        return Err(format!(
            "over: Object(\"{name}\"): no object has this name (objects: {})",
            names.join(", ")
        ));
    }
    if !(hi.x > lo.x && hi.y > lo.y) {
        return Err(format!(
            "over: Object(\"{name}\"): its footprint in x–z has no area (a vertical object?)"
        ));
    }
    Ok(vec![lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)])
}

#[cfg(test)]
mod tests {
    use super::super::{Scene, parse_ron};
    use super::*;
    use std::path::Path;

    fn grids(grids: &str) -> Result<Vec<CalculationGrid>> {
        let text = format!(
            r#"(
            materials: {{ "grey": (reflectance: (0.5, 0.5, 0.5)) }},
            objects: [
                (name: "floor", material: "grey", shape: Quad([(0, 0, 3), (2, 0, 3), (2, 0, 1), (0, 0, 1)])),
                (name: "wall", material: "grey", shape: Quad([(0, 0, 0), (2, 0, 0), (2, 1, 0), (0, 1, 0)])),
            ],
            grids: [{grids}],
        )"#
        );
        let desc = parse_ron(&text, Path::new("t.ron"))?;
        Scene::from_desc(desc, Path::new("t.ron"), Path::new(".")).map(|s| s.grids)
    }

    #[test]
    fn an_object_footprint_is_its_bounding_box_and_sides_face_as_documented() {
        let g = grids(
            r#"(name: "a", kind: Workplane(height: 0.8), over: Object("floor")),
               (name: "b", kind: Vertical(from: (0, 0), to: (2, 0), bottom: 0, top: 1, facing: Right)),
               (name: "c", kind: Vertical(from: (0, 0), to: (2, 0), bottom: 0, top: 1, facing: Left))"#,
        )
        .unwrap();
        match &g[0].surface {
            GridSurface::Workplane { outline, .. } => {
                assert_eq!(outline[0], Vec2::new(0.0, 1.0));
                assert_eq!(outline[2], Vec2::new(2.0, 3.0));
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(g[0].spacing, GridSpacing::Auto);
        // Walking along +x upright: the right hand points to +z.
        let normal = |g: &CalculationGrid| match g.surface {
            GridSurface::Vertical { normal, .. } => normal,
            _ => panic!(),
        };
        assert!((normal(&g[1]) - Vec3::Z).length() < 1e-7);
        assert!((normal(&g[2]) + Vec3::Z).length() < 1e-7);
    }

    #[test]
    fn bad_grids_are_refused_by_index_and_name() {
        let cases = [
            (
                r#"(name: "a", kind: Workplane(height: 0.8))"#,
                "needs `over",
            ),
            (
                r#"(name: "a", kind: Workplane(height: 0.8), over: Object("wall"))"#,
                "no area",
            ),
            (
                r#"(name: "a", kind: Workplane(height: 0.8), over: Polygon([(0, 0), (1, 0)]))"#,
                "at least 3",
            ),
            (
                r#"(name: "a", kind: Workplane(height: 0.8), over: Object("floor"), border: -1)"#,
                "border",
            ),
            (
                r#"(name: "a", kind: Vertical(from: (1, 1), to: (1, 1), bottom: 0, top: 1, facing: Left))"#,
                "same point",
            ),
            (
                r#"(name: "a", kind: Vertical(from: (0, 0), to: (1, 1), bottom: 1, top: 1, facing: Left))"#,
                "above",
            ),
            (
                r#"(name: "a", kind: Vertical(from: (0, 0), to: (1, 1), bottom: 0, top: 1, facing: Left), over: Object("floor"))"#,
                "not `over`",
            ),
            (
                r#"(name: "a", kind: Workplane(height: 0.8), over: Object("floor")), (name: "a", kind: Workplane(height: 1), over: Object("floor"))"#,
                "another grid",
            ),
        ];
        let mut checked = 0;
        for (text, what) in cases {
            let e = grids(text).unwrap_err().to_string();
            assert!(
                e.contains("'a'") && e.contains("grids[") && e.contains(what),
                "{text}: {e}"
            );
            checked += 1;
        }
        assert_eq!(checked, 8);
    }
}
