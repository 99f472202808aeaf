//! EULUMDAT (`.ldt`) photometric files.
//!
//! A fixed line layout, one field per line: 1 company, 2 type indicator
//! Ityp, 3 symmetry indicator Isym (0 none, 1 about the vertical axis, 2
//! about C0–C180, 3 about C90–C270, 4 about both), 4 number of C planes Mc,
//! 5 their spacing Dc, 6 number of γ angles per plane Ng, 7 their spacing Dg,
//! 8–12 report number, luminaire name and number, file name, date/user,
//! 13–15 luminaire length (or diameter), width (0: round) and height, 16–17
//! luminous area length (or diameter) and width (0: round), 18–21 luminous
//! area heights at C0, C90, C180, C270 (all mm), 22 downward flux fraction,
//! 23 light output ratio (%), 24 conversion factor for the intensities, 25
//! tilt during measurement, 26 number of lamp sets n, then per set
//! (n lines each): number of lamps, lamp type, total lamp flux (lm), colour
//! temperature, colour rendering, wattage; then the ten direct ratios, the
//! Mc C angles, the Ng γ angles and the intensities (cd per 1000 lm) of the
//! planes Isym requires, Ng per plane. Lines may end in CRLF and numbers may
//! use a decimal comma. The part from the direct ratios on is read as a
//! stream of numbers, so values that share a line are accepted.
//!
//! The planes stored (1-based indices into the C angles, as the format
//! describes): Isym 0 all Mc; 1 the first; 2 planes 1…Mc/2 + 1 (C0–C180);
//! 3 planes 3Mc/4 + 1 … 3Mc/4 + 1 + Mc/2, wrapping past Mc (C270 through
//! C0 to C90); 4 planes 1…Mc/4 + 1 (C0–C90).
//!
//! Hand-written, as the IES parser (and the `eulumdat` crate is AGPL).

use super::{Format, Opening, Photometry, Symmetry, Tokens, Web, increasing};
use crate::error::{Error, Result};
use std::path::Path;

/// Lines 1–26 and the lamp sets: the fields read one per line.
const HEADER_LINES: usize = 26;

/// Parses the text of the EULUMDAT file at `path` (named in errors).
pub fn parse(text: &str, path: &Path) -> Result<Photometry> {
    let fail = |line: usize, message: String| Error::Photometry {
        path: path.to_owned(),
        line,
        message,
    };
    // Decimal commas become points; a comma never separates EULUMDAT fields.
    let lines: Vec<String> = text.lines().map(|l| l.trim().replace(',', ".")).collect();
    let field = |n: usize, what: &str| -> Result<&str> {
        lines.get(n - 1).map(String::as_str).ok_or_else(|| {
            fail(
                lines.len().max(1),
                format!(
                    "the file ends at line {}, before line {n} ({what})",
                    lines.len()
                ),
            )
        })
    };
    let number = |n: usize, what: &str| -> Result<f64> {
        let text = field(n, what)?;
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(fail(n, format!("`{text}` is not a number ({what})"))),
        }
    };
    let whole = |n: usize, what: &str, range: std::ops::RangeInclusive<i64>| -> Result<i64> {
        let v = number(n, what)?;
        if v.fract() != 0.0 || !range.contains(&(v as i64)) {
            return Err(fail(
                n,
                format!(
                    "{what} is {v}: expected a whole number from {} to {}",
                    range.start(),
                    range.end()
                ),
            ));
        }
        Ok(v as i64)
    };
    field(1, "the company")?;
    whole(2, "the type indicator Ityp", 0..=3)?;
    let isym = whole(3, "the symmetry indicator Isym", 0..=4)?;
    let mc = whole(4, "the number of C planes Mc", 1..=100_000)? as usize;
    number(5, "the distance between C planes Dc")?;
    let ng = whole(6, "the number of intensities per C plane Ng", 2..=100_000)? as usize;
    number(7, "the distance between γ angles Dg")?;
    let mm = |n: usize, what: &str| -> Result<f64> {
        let v = number(n, what)?;
        if v < 0.0 {
            return Err(fail(n, format!("{what} is {v} mm: expected ≥ 0")));
        }
        Ok(v * 1e-3)
    };
    let area_length = mm(16, "the luminous area's length or diameter")?;
    let area_width = mm(17, "the luminous area's width")?;
    let mut area_height: f64 = 0.0;
    for (n, plane) in [(18, "C0"), (19, "C90"), (20, "C180"), (21, "C270")] {
        area_height = area_height.max(mm(n, &format!("the luminous area's height at {plane}"))?);
    }
    let conversion = number(24, "the conversion factor for luminous intensities")?;
    if conversion <= 0.0 {
        return Err(fail(
            24,
            format!("the conversion factor is {conversion}: expected > 0"),
        ));
    }
    let sets = whole(26, "the number of lamp sets n", 1..=1000)? as usize;
    // Per set, six fields of n lines each: lamps, type, flux, colour temperature, CRI, watts.
    let flux_line = |set: usize| HEADER_LINES + 2 * sets + set + 1;
    let mut lamp_lumens = 0.0;
    for set in 0..sets {
        let v = number(
            flux_line(set),
            &format!("lamp set {}'s total luminous flux", set + 1),
        )?;
        if v <= 0.0 {
            return Err(fail(
                flux_line(set),
                format!("lamp set {}'s flux is {v} lm: expected > 0", set + 1),
            ));
        }
        lamp_lumens += v;
    }
    let stream_start = HEADER_LINES + 6 * sets + 1;
    if lines.len() < stream_start {
        return Err(fail(
            lines.len().max(1),
            format!(
                "the file ends at line {}, before the direct ratios (line {stream_start})",
                lines.len()
            ),
        ));
    }
    let mut tokens = Tokens::new(
        path,
        lines[stream_start - 1..]
            .iter()
            .enumerate()
            .map(|(i, l)| (stream_start + i, l.as_str())),
    );
    tokens.list(10, "a direct ratio")?;
    let c_angles = tokens.list(mc, "a C angle")?;
    increasing(&tokens, &c_angles, "the C angles")?;
    if let Some((c, line)) = c_angles.iter().find(|(c, _)| !(0.0..360.0).contains(c)) {
        return Err(fail(*line, format!("the C angle {c} is outside [0, 360)")));
    }
    let gamma = tokens.list(ng, "a γ angle")?;
    increasing(&tokens, &gamma, "the γ angles")?;
    if let Some((g, line)) = gamma.iter().find(|(g, _)| !(0.0..=180.0).contains(g)) {
        return Err(fail(*line, format!("the γ angle {g} is outside 0–180")));
    }
    // Which stored planes (0-based, into the C angles) and how they expand.
    let stored: Vec<usize> = match isym {
        0 => (0..mc).collect(),
        1 => vec![0],
        2 | 4 => {
            let quarter = if isym == 2 { 2 } else { 4 };
            if !mc.is_multiple_of(quarter) {
                return Err(fail(
                    4,
                    format!(
                        "Mc = {mc} C planes cannot be cut by Isym {isym}'s symmetry: expected a multiple of {quarter}"
                    ),
                ));
            }
            (0..=mc / quarter).collect()
        }
        _ => {
            if !mc.is_multiple_of(4) {
                return Err(fail(
                    4,
                    format!(
                        "Mc = {mc} C planes cannot be cut by Isym 3's symmetry: expected a multiple of 4"
                    ),
                ));
            }
            (0..=mc / 2).map(|k| (3 * mc / 4 + k) % mc).collect()
        }
    };
    let (symmetry, expected_span) = match isym {
        0 => (Symmetry::None, None),
        1 => (Symmetry::Rotational, Some((0.0, 0.0))),
        2 => (Symmetry::AboutC0C180, Some((0.0, 180.0))),
        3 => (Symmetry::AboutC90C270, Some((270.0, 90.0))),
        _ => (Symmetry::Quadrant, Some((0.0, 90.0))),
    };
    if let Some((from, to)) = expected_span {
        let (first, last) = (c_angles[stored[0]], c_angles[stored[stored.len() - 1]]);
        if first.0 != from || (isym != 1 && last.0 != to) {
            return Err(fail(
                first.1,
                format!(
                    "Isym {isym} stores the planes C{from}–C{to}, but the C angles there are {}–{}",
                    first.0, last.0
                ),
            ));
        }
    }
    let per_klm = lamp_lumens / 1000.0 * conversion;
    let mut planes = Vec::with_capacity(stored.len());
    for &ic in &stored {
        let c = c_angles[ic].0;
        let values = tokens.list(ng, &format!("an intensity (C = {c})"))?;
        if let Some((v, line)) = values.iter().find(|(v, _)| *v < 0.0) {
            return Err(fail(
                *line,
                format!("the intensity {v} cd/klm (C = {c}) is negative"),
            ));
        }
        planes.push((c, values.into_iter().map(|(v, _)| v * per_klm).collect()));
    }
    if let Some((extra, line)) = tokens.leftover() {
        return Err(fail(
            line,
            format!(
                "`{extra}` after the last intensity: Isym {isym} with Mc = {mc}, Ng = {ng} stores {} values",
                stored.len() * ng
            ),
        ));
    }
    let web = Web::expanded(gamma.iter().map(|(g, _)| *g).collect(), planes, symmetry);
    if web.peak() <= 0.0 {
        return Err(fail(
            stream_start,
            "every intensity is 0: the luminaire emits nothing".into(),
        ));
    }
    let round = area_width == 0.0;
    Ok(Photometry {
        format: Format::Eulumdat,
        web,
        stated_lumens: Some(lamp_lumens),
        opening: Opening {
            length: area_length,
            width: area_width,
            height: area_height,
            round: round && area_length > 0.0,
        },
        tilt: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An Isym 3 (about C90–C270) file of Mc = 4 planes stores C270, C0,
    /// C90, and C180 is C0 mirrored.
    #[test]
    fn isym_3_stores_c270_through_c0_to_c90() {
        let mut lines: Vec<String> = [
            "co", "3", "3", "4", "90", "2", "90", "r", "n", "1", "f", "d",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        lines.extend(
            [
                "100", "100", "10", "100", "100", "0", "0", "0", "0", "100", "80", "1", "0", "1",
            ]
            .map(String::from),
        );
        lines.extend(["1", "LED", "2000", "3000", "80", "20"].map(String::from));
        lines.extend(std::iter::repeat_n("0.5".to_string(), 10));
        lines.extend(["0", "90", "180", "270"].map(String::from));
        lines.extend(["0", "90"].map(String::from));
        // Planes C270, C0, C90: (γ 0, γ 90).
        lines.extend(["30", "3", "10", "1", "90", "9"].map(String::from));
        let p = parse(&lines.join("\r\n"), Path::new("t.ldt")).unwrap();
        // cd/klm × 2000 lm / 1000.
        assert!((p.web.candela(0.0, 270.0) - 60.0).abs() < 1e-9);
        assert!((p.web.candela(0.0, 0.0) - 20.0).abs() < 1e-9);
        assert!((p.web.candela(0.0, 180.0) - 20.0).abs() < 1e-9);
        assert!((p.web.candela(90.0, 90.0) - 18.0).abs() < 1e-9);
        assert_eq!(p.stated_lumens, Some(2000.0));
        assert!(p.opening.width > 0.0 && !p.opening.round);
    }
}
