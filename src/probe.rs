//! Irradiance at given points (`diffusor probe`), like RADIANCE's `rtrace -I`.
//!
//! Input: a CSV of points `x,y,z,nx,ny,nz` (metres; the normal need not be unit
//! length). Each point is matched to the nearest surface (piece) within a
//! distance tolerance ([`DEFAULT_TOLERANCE`] of the scene's diagonal unless
//! given) whose unit normal agrees with the point's (cosine ≥
//! [`crate::mesh::NORMAL_AGREEMENT`]): [`Mesh::locate`], the rule hand-placed
//! metering diffusors follow too. The point is projected onto it and the
//! irradiance read from the solution there, interpolated on the element's
//! triangles exactly as the view and the meter do ([`Mesh::value_at`] through
//! [`crate::meter::irradiance_at`], ambient included).
//! A point that matches no surface gets an explicit status, never a silent zero:
//!
//! | status | meaning |
//! |---|---|
//! | `ok` | on a surface facing the given normal; value from the solution (or the reference) |
//! | `off-surface` | no surface within the tolerance; no value from a solution |
//! | `normal-mismatch` | a surface is within the tolerance but faces elsewhere (e.g. its back) |
//! | `free-space` | reference mode only: no surface there, so the gather was done in free space |
//!
//! With a [`Reference`] instead of a solution the value is the Monte Carlo gather
//! at the same projected point and surface normal, with its standard error.

use crate::csv_columns;
use crate::error::{Error, Result};
use crate::final_gather::FinalGather;
use crate::mesh::{Mesh, OffSurface};
use crate::meter::irradiance_at;
use crate::reference::Reference;
use crate::solve::Solution;
use crate::units::Units;
use glam::Vec3;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// Default distance tolerance as a fraction of the scene's diagonal.
pub const DEFAULT_TOLERANCE: f32 = 1e-3;

/// One input point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbePoint {
    /// 1-based line in its file.
    pub line: usize,
    /// Position, metres.
    pub position: Vec3,
    /// Unit normal.
    pub normal: Vec3,
}

/// How a point relates to the surfaces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// On a surface facing the normal.
    Ok,
    /// No surface within the tolerance.
    OffSurface,
    /// A surface within the tolerance faces elsewhere.
    NormalMismatch,
    /// Reference mode, no surface: gathered in free space.
    FreeSpace,
}

impl Status {
    /// The word written to the CSV.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::OffSurface => "off-surface",
            Status::NormalMismatch => "normal-mismatch",
            Status::FreeSpace => "free-space",
        }
    }
}

/// The surface found for a point.
#[derive(Clone, Copy, Debug)]
pub struct Located {
    /// Ok, off-surface or normal-mismatch.
    pub status: Status,
    /// The matched piece (for `Ok`).
    pub piece: Option<u32>,
    /// The point projected onto it (the input point otherwise).
    pub surface_point: Vec3,
    /// Distance from the input point to the nearest surface considered, metres
    /// (infinite when none is near).
    pub distance: f32,
}

/// One output row.
#[derive(Clone, Copy, Debug)]
pub struct ProbeResult {
    /// The input point.
    pub point: ProbePoint,
    /// Where it landed.
    pub located: Located,
    /// Irradiance, W·m⁻² per channel (None when there is no value).
    pub irradiance: Option<Vec3>,
    /// Standard error, W·m⁻² (reference mode only).
    pub std_error: Option<Vec3>,
}

/// Reads a points CSV (see [`parse_points`]).
pub fn read_points(path: &Path) -> Result<Vec<ProbePoint>> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_points(&text, path)
}

/// Parses points: comma-separated, one per line; blank lines and lines starting
/// with `#` are skipped. An optional header names the columns (any order, extra
/// columns ignored; `x,y,z,nx,ny,nz` required); without one the first six
/// columns are x, y, z, nx, ny, nz. Errors name `file:line`.
pub fn parse_points(text: &str, path: &Path) -> Result<Vec<ProbePoint>> {
    const NAMES: [&str; 6] = ["x", "y", "z", "nx", "ny", "nz"];
    let at = |line: usize| format!("{}:{line}", path.display());
    let mut columns: Option<[usize; 6]> = None;
    let mut width = 6;
    let mut points = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let trimmed = raw.trim().trim_start_matches('\u{feff}');
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = trimmed.split(',').map(str::trim).collect();
        if columns.is_none() {
            let numeric = fields.iter().all(|f| f.parse::<f64>().is_ok());
            if !numeric {
                let idx = csv_columns::header_indices(&fields, NAMES).map_err(|name| {
                    Error::invalid(
                        at(line),
                        format!("header '{trimmed}' lacks column '{name}' (need x,y,z,nx,ny,nz)"),
                    )
                })?;
                columns = Some(idx);
                width = fields.len();
                continue;
            }
            columns = Some([0, 1, 2, 3, 4, 5]);
            width = fields.len().max(6);
        }
        let idx = columns.unwrap();
        if fields.len() < 6 || fields.len() != width {
            return Err(Error::invalid(
                at(line),
                format!("{} fields, expected {width}", fields.len()),
            ));
        }
        let mut v = [0f32; 6];
        for (k, &c) in idx.iter().enumerate() {
            let f = fields[c];
            v[k] = csv_columns::finite(f).ok_or_else(|| {
                Error::invalid(
                    at(line),
                    format!("column '{}': '{f}' is not a finite number", NAMES[k]),
                )
            })?;
        }
        let n = Vec3::new(v[3], v[4], v[5]);
        if !(n.length_squared() > 0.0 && n.length_squared().is_finite()) {
            return Err(Error::invalid(at(line), "the normal (nx,ny,nz) is zero"));
        }
        points.push(ProbePoint {
            line,
            position: Vec3::new(v[0], v[1], v[2]),
            normal: n.normalize(),
        });
    }
    if points.is_empty() {
        return Err(Error::invalid(
            path.display().to_string(),
            "no points (expected lines x,y,z,nx,ny,nz)",
        ));
    }
    Ok(points)
}

/// Finds the surface of point `p` with unit normal `n` by [`Mesh::locate`]
/// (the nearest piece within `tolerance` metres whose normal agrees), as a
/// [`Located`] with its CSV status.
pub fn locate(mesh: &Mesh, p: Vec3, n: Vec3, tolerance: f32) -> Located {
    match mesh.locate(p, n, tolerance) {
        Ok(on) => Located {
            status: Status::Ok,
            piece: Some(on.piece),
            surface_point: on.point,
            distance: on.distance,
        },
        Err(why) => Located {
            status: match why {
                OffSurface::TooFar { .. } => Status::OffSurface,
                OffSurface::FacingAway { .. } => Status::NormalMismatch,
            },
            piece: None,
            surface_point: p,
            distance: why.nearest(),
        },
    }
}

/// Reads the solution at each point.
pub fn probe_solution(
    mesh: &Mesh,
    solution: &Solution,
    points: &[ProbePoint],
    tolerance: f32,
) -> Vec<ProbeResult> {
    points
        .par_iter()
        .map(|pt| {
            let located = locate(mesh, pt.position, pt.normal, tolerance);
            let irradiance = located
                .piece
                .map(|piece| irradiance_at(mesh, solution, piece, located.surface_point));
            ProbeResult {
                point: *pt,
                located,
                irradiance,
                std_error: None,
            }
        })
        .collect()
}

/// A final gather from the solution at each point on a surface (two-pass
/// radiosity: exact direct light, indirect light read from the solution).
pub fn probe_gather(
    gather: &FinalGather,
    mesh: &Mesh,
    points: &[ProbePoint],
    tolerance: f32,
) -> Vec<ProbeResult> {
    points
        .par_iter()
        .enumerate()
        .map(|(i, pt)| {
            let located = locate(mesh, pt.position, pt.normal, tolerance);
            let est = located.piece.map(|piece| {
                let pc = &mesh.pieces[piece as usize];
                gather.gather(located.surface_point, pc.normal, pc.patch, i as u64)
            });
            ProbeResult {
                point: *pt,
                located,
                irradiance: est.map(|g| g.irradiance),
                std_error: est.map(|g| g.standard_error),
            }
        })
        .collect()
}

/// Gathers the reference at each point with `samples` paths. Points on a
/// surface are gathered at their projection with the surface's normal; points
/// near no surface in free space with their own normal (`free-space`).
pub fn probe_reference(
    reference: &Reference,
    points: &[ProbePoint],
    tolerance: f32,
    samples: u32,
) -> Vec<ProbeResult> {
    let mesh = reference.mesh();
    points
        .iter()
        .enumerate()
        .map(|(i, pt)| {
            let mut located = locate(mesh, pt.position, pt.normal, tolerance);
            let gather = match (located.status, located.piece) {
                (Status::Ok, Some(piece)) => {
                    let pc = &mesh.pieces[piece as usize];
                    Some((located.surface_point, pc.normal, Some(pc.patch)))
                }
                (Status::OffSurface, _) => {
                    located.status = Status::FreeSpace;
                    Some((pt.position, pt.normal, None))
                }
                _ => None,
            };
            let est =
                gather.map(|(x, n, patch)| reference.irradiance(x, n, patch, samples, i as u64));
            ProbeResult {
                point: *pt,
                located,
                irradiance: est.map(|e| e.value()),
                std_error: est.map(|e| e.error()),
            }
        })
        .collect()
}

/// The output CSV of a radiometric scene: the input columns, `E_r,E_g,E_b`
/// (W·m⁻²), the standard errors `se_r,se_g,se_b` when given, `status` and
/// `distance_m` (to the matched or nearest surface). Rows without a value
/// have empty E fields.
pub fn to_csv(results: &[ProbeResult]) -> String {
    to_csv_in(results, Units::Radiometric)
}

/// The output CSV in `units`: radiometric as [`to_csv`]; photometric with
/// each channel ×683 and named so (`E_r_lx,E_g_lx,E_b_lx`, `se_r_lx,…`),
/// and the illuminance `E_lux` = 683·Y(E) after the channels
/// ([`crate::units`]).
pub fn to_csv_in(results: &[ProbeResult], units: Units) -> String {
    let with_errors = results.iter().any(|r| r.std_error.is_some());
    let photometric = units == Units::Photometric;
    let channels = |prefix: &str| {
        if photometric {
            format!("{prefix}_r_lx,{prefix}_g_lx,{prefix}_b_lx")
        } else {
            format!("{prefix}_r,{prefix}_g,{prefix}_b")
        }
    };
    let mut s = format!("x,y,z,nx,ny,nz,{}", channels("E"));
    if photometric {
        let _ = write!(s, ",{}", units.weighted_irradiance_column());
    }
    if with_errors {
        let _ = write!(s, ",{}", channels("se"));
    }
    s.push_str(",status,distance_m\n");
    let triple = |s: &mut String, v: Option<Vec3>| match v {
        Some(v) => {
            let v = units.irradiance_channels(v);
            let _ = write!(s, ",{},{},{}", v.x, v.y, v.z);
        }
        None => s.push_str(",,,"),
    };
    for r in results {
        let (p, n) = (r.point.position, r.point.normal);
        let _ = write!(s, "{},{},{},{},{},{}", p.x, p.y, p.z, n.x, n.y, n.z);
        triple(&mut s, r.irradiance);
        if photometric {
            match r.irradiance {
                Some(e) => {
                    let _ = write!(s, ",{}", units.illuminance(e));
                }
                None => s.push(','),
            }
        }
        if with_errors {
            triple(&mut s, r.std_error);
        }
        let d = r.located.distance;
        let _ = writeln!(
            s,
            ",{},{}",
            r.located.status.as_str(),
            if d.is_finite() {
                d.to_string()
            } else {
                String::new()
            }
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::two_quads;

    #[test]
    fn csv_with_header_comments_and_any_column_order() {
        let text =
            "# probe grid\nnz,x,y,z,nx,ny,label\n1,0.5,0.5,0,0,0,a\n\n2, 0.25,0.5,1e-4,0,0,b\n";
        let pts = parse_points(text, Path::new("p.csv")).unwrap();
        assert_eq!(pts.len(), 2);
        assert_eq!(pts[1].line, 5);
        assert_eq!(pts[1].position, Vec3::new(0.25, 0.5, 1e-4));
        assert_eq!(pts[1].normal, Vec3::Z);
    }

    #[test]
    fn bad_csv_names_file_and_line() {
        let cases = [
            ("0,0,0,0,0,1\n0,0,zero,0,0,1\n", "p.csv:2", "'zero'"),
            ("0,0,0,0,0,1\n0,0,0,0,0\n", "p.csv:2", "5 fields"),
            ("x,y,z,nx,ny\n", "p.csv:1", "'nz'"),
            ("\n\n0,0,0,0,0,0\n", "p.csv:3", "normal"),
            ("0,0,0,0,0,inf\n", "p.csv:1", "finite"),
        ];
        for (text, at, what) in cases {
            let e = parse_points(text, Path::new("p.csv"))
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(at) && e.contains(what), "{e}");
        }
        assert!(parse_points("# nothing\n", Path::new("p.csv")).is_err());
    }

    #[test]
    fn points_are_located_or_flagged() {
        let mesh = two_quads(); // floor z = 0 facing +z, ceiling z = 1 facing −z
        let tol = 1e-3;
        let on = locate(&mesh, Vec3::new(0.3, 0.6, 5e-4), Vec3::Z, tol);
        assert_eq!(on.status, Status::Ok);
        assert_eq!(on.piece, Some(0));
        assert!((on.surface_point - Vec3::new(0.3, 0.6, 0.0)).length() < 1e-6);
        // The ceiling seen with the floor's normal: its back.
        let back = locate(&mesh, Vec3::new(0.3, 0.6, 1.0), Vec3::Z, tol);
        assert_eq!(back.status, Status::NormalMismatch);
        let off = locate(&mesh, Vec3::new(0.3, 0.6, 0.5), Vec3::Z, tol);
        assert_eq!(off.status, Status::OffSurface);
        assert!((off.distance - 0.5).abs() < 1e-6);
        // Just outside the floor's edge, within the tolerance: still on it.
        let edge = locate(&mesh, Vec3::new(1.0005, 0.5, 0.0), Vec3::Z, tol);
        assert_eq!(edge.status, Status::Ok);
        assert!((edge.surface_point.x - 1.0).abs() < 1e-6);
    }
}
