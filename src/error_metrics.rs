//! Error metrics against a reference: relative RMS of irradiance over points.
//!
//! It is the *normalised* RMS: ‖value − reference‖₂ / ‖reference‖₂ over the
//! set, i.e. √(Σ (v − r)² / Σ r²), the sum running over the three channels of
//! every point. Unlike the mean of per-point relative errors it stays finite
//! where the reference is zero (a shadowed point) and weighs each point by how
//! much light is there.
//!
//! References come from analytic values, the Monte Carlo gather, or a CSV file
//! with columns `x,y,z,…,E_r,E_g,E_b` (what `diffusor probe` writes).

use crate::csv_columns;
use crate::error::{Error, Result};
use glam::Vec3;
use std::path::Path;

/// √(Σ |v − r|² / Σ |r|²) over paired RGB values; `None` when the lengths
/// differ, the set is empty, or the reference is all zero.
pub fn relative_rms(values: &[Vec3], reference: &[Vec3]) -> Option<f64> {
    if values.len() != reference.len() || values.is_empty() {
        return None;
    }
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (v, r) in values.iter().zip(reference) {
        num += (*v - *r).as_dvec3().length_squared();
        den += r.as_dvec3().length_squared();
    }
    (den > 0.0).then(|| (num / den).sqrt())
}

/// A point of a reference CSV: position and irradiance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferencePoint {
    /// Position, metres.
    pub position: Vec3,
    /// Irradiance, W·m⁻² (None where the file's E fields are empty).
    pub irradiance: Option<Vec3>,
}

/// Reads a reference CSV with a header naming `x,y,z,E_r,E_g,E_b` (other
/// columns ignored). Errors name `file:line`.
pub fn read_reference_csv(path: &Path) -> Result<Vec<ReferencePoint>> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_reference_csv(&text, path)
}

/// Parses a reference CSV (see [`read_reference_csv`]).
pub fn parse_reference_csv(text: &str, path: &Path) -> Result<Vec<ReferencePoint>> {
    const NAMES: [&str; 6] = ["x", "y", "z", "E_r", "E_g", "E_b"];
    let at = |line: usize| format!("{}:{line}", path.display());
    let mut idx: Option<[usize; 6]> = None;
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let t = raw.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = t.split(',').map(str::trim).collect();
        let Some(cols) = idx else {
            let c = csv_columns::header_indices(&fields, NAMES).map_err(|name| {
                Error::invalid(at(line), format!("header lacks column '{name}'"))
            })?;
            idx = Some(c);
            continue;
        };
        let num = |k: usize| -> Result<Option<f32>> {
            let f = fields.get(cols[k]).copied().unwrap_or("");
            if f.is_empty() {
                return Ok(None);
            }
            csv_columns::finite(f).map(Some).ok_or_else(|| {
                Error::invalid(
                    at(line),
                    format!("column '{}': '{f}' is not a finite number", NAMES[k]),
                )
            })
        };
        let mut v = [None; 6];
        for (k, slot) in v.iter_mut().enumerate() {
            *slot = num(k)?;
        }
        let pos = match (v[0], v[1], v[2]) {
            (Some(x), Some(y), Some(z)) => Vec3::new(x, y, z),
            _ => return Err(Error::invalid(at(line), "x, y and z are required")),
        };
        let irradiance = match (v[3], v[4], v[5]) {
            (Some(r), Some(g), Some(b)) => Some(Vec3::new(r, g, b)),
            _ => None,
        };
        out.push(ReferencePoint {
            position: pos,
            irradiance,
        });
    }
    Ok(out)
}

/// Relative RMS of `values` (paired with `positions`) against a reference
/// CSV's points, matched row by row: the positions must agree within
/// `tolerance` metres. Rows where either side has no value are skipped; returns
/// the metric and the number of rows used.
pub fn relative_rms_against_csv(
    positions: &[Vec3],
    values: &[Option<Vec3>],
    reference: &[ReferencePoint],
    tolerance: f32,
) -> Result<(Option<f64>, usize)> {
    if positions.len() != reference.len() || values.len() != positions.len() {
        return Err(Error::invalid(
            "reference",
            format!(
                "{} reference points for {} points",
                reference.len(),
                positions.len()
            ),
        ));
    }
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for (i, ((p, v), r)) in positions.iter().zip(values).zip(reference).enumerate() {
        if p.distance(r.position) > tolerance {
            return Err(Error::invalid(
                "reference",
                format!(
                    "row {}: point {p} is not the reference's {}",
                    i + 1,
                    r.position
                ),
            ));
        }
        if let (Some(v), Some(e)) = (v, r.irradiance) {
            a.push(*v);
            b.push(e);
        }
    }
    Ok((relative_rms(&a, &b), a.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_rms_of_known_errors() {
        let r = vec![Vec3::splat(2.0), Vec3::splat(2.0)];
        assert_eq!(relative_rms(&r, &r), Some(0.0));
        // 10 % too high everywhere → 0.1.
        let v: Vec<Vec3> = r.iter().map(|x| *x * 1.1).collect();
        assert!((relative_rms(&v, &r).unwrap() - 0.1).abs() < 1e-6);
        assert_eq!(relative_rms(&v, &[Vec3::ZERO, Vec3::ZERO]), None);
        assert_eq!(relative_rms(&v[..1], &r), None);
    }

    #[test]
    fn reference_csv_round_trip_and_errors() {
        let text =
            "x,y,z,nx,ny,nz,E_r,E_g,E_b,status\n0,0,0,0,1,0,1,2,3,ok\n1,0,0,0,1,0,,,,off-surface\n";
        let pts = parse_reference_csv(text, Path::new("r.csv")).unwrap();
        assert_eq!(pts[0].irradiance, Some(Vec3::new(1.0, 2.0, 3.0)));
        assert_eq!(pts[1].irradiance, None);
        let (e, n) = relative_rms_against_csv(
            &[Vec3::ZERO, Vec3::X],
            &[Some(Vec3::new(1.0, 2.0, 3.0)), Some(Vec3::ONE)],
            &pts,
            1e-6,
        )
        .unwrap();
        assert_eq!((e, n), (Some(0.0), 1));
        let bad = parse_reference_csv("x,y,z,E_r,E_g,E_b\n0,0,0,1,x,3\n", Path::new("r.csv"));
        assert!(bad.unwrap_err().to_string().starts_with("r.csv:2"));
    }
}
