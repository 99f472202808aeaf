//! IES LM-63 (1986, 1991, 1995, 2002, 2019) photometric files, type C only.
//!
//! Layout: an optional version line, keyword lines (`[TEST]`, `[MANUFAC]`,
//! …, free text in 1986 files) up to `TILT=NONE | INCLUDE | <file>`; with
//! INCLUDE the tilt data follows (lamp-to-luminaire geometry, the number of
//! angles, the angles, the factors), a tilt file beside the .ies holds the
//! same block. Then numbers separated by blanks, commas or line ends, wrapped
//! anywhere: lamps, lumens per lamp (−1: absolute photometry), candela
//! multiplier, vertical and horizontal angle counts, photometric type
//! (1 = C; 2 = B and 3 = A are refused), units (1 feet, 2 metres), width,
//! length, height of the opening (negative: round, LM-63-2002), ballast
//! factor, ballast-lamp (1995) or future-use factor, input watts, the
//! vertical angles, the horizontal angles and the candela values, one block
//! of vertical-count values per horizontal angle.
//!
//! Hand-written rather than a crate: the format is small, the errors must
//! name the file and line, and no crate with an MIT/Apache-compatible licence
//! checks what this checks.

use super::{Format, Opening, Photometry, Symmetry, Tilt, Tokens, Web, increasing};
use crate::error::{Error, Result};
use std::path::Path;

const KNOWN_VERSIONS: [&str; 4] = [
    "IESNA:LM-63-1995",
    "IESNA:LM-63-2002",
    "IESNA91",
    "IES:LM-63-2019",
];

/// Parses the text of the IES file at `path` (named in errors; a tilt file is read beside it).
pub fn parse(text: &str, path: &Path) -> Result<Photometry> {
    let fail = |line: usize, message: String| Error::Photometry {
        path: path.to_owned(),
        line,
        message,
    };
    let lines: Vec<(usize, &str)> = text.lines().enumerate().map(|(i, l)| (i + 1, l)).collect();
    let first = lines.first().map_or("", |(_, l)| l.trim());
    let version = if first.starts_with("IESNA") || first.starts_with("IES:") {
        if !KNOWN_VERSIONS.contains(&first) {
            return Err(fail(
                1,
                format!(
                    "unknown version line `{first}`: expected one of {}",
                    KNOWN_VERSIONS.join(", ")
                ),
            ));
        }
        first.to_owned()
    } else {
        "LM-63-1986".to_owned()
    };
    let Some(&(tilt_line, tilt_text)) = lines
        .iter()
        .find(|(_, l)| l.trim_start().to_ascii_uppercase().starts_with("TILT"))
    else {
        return Err(fail(
            lines.len().max(1),
            "no `TILT=` line: the header must end with TILT=NONE, TILT=INCLUDE or TILT=<file>"
                .into(),
        ));
    };
    let tilt_value = tilt_text
        .trim()
        .split_once('=')
        .map(|(_, v)| v.trim())
        .ok_or_else(|| {
            fail(
                tilt_line,
                format!("`{}` is not TILT=<value>", tilt_text.trim()),
            )
        })?;
    let mut tokens = Tokens::new(path, lines[tilt_line..].iter().copied());
    let tilt = match tilt_value.to_ascii_uppercase().as_str() {
        "NONE" => None,
        "INCLUDE" => Some(tilt_block(
            &mut tokens,
            format!("{}:{tilt_line}", path.display()),
        )?),
        "" => {
            return Err(fail(
                tilt_line,
                "TILT= names nothing: expected NONE, INCLUDE or a file".into(),
            ));
        }
        _ => {
            let file = path.parent().unwrap_or(Path::new(".")).join(tilt_value);
            let text = std::fs::read(&file).map_err(|source| Error::Io {
                path: file.clone(),
                source,
            })?;
            let text = String::from_utf8_lossy(&text);
            let mut t = Tokens::new(&file, text.lines().enumerate().map(|(i, l)| (i + 1, l)));
            let tilt = tilt_block(&mut t, format!("{}:1", file.display()))?;
            if let Some((extra, line)) = t.leftover() {
                return Err(t.error(line, format!("`{extra}` after the tilt data's factors")));
            }
            Some(tilt)
        }
    };

    let (lamps, _) = tokens.count("the number of lamps", 1..=1_000_000)?;
    let (lumens_per_lamp, lumens_line) = tokens.number("the lumens per lamp")?;
    if !(lumens_per_lamp == -1.0 || lumens_per_lamp > 0.0) {
        return Err(fail(
            lumens_line,
            format!(
                "lumens per lamp is {lumens_per_lamp}: expected > 0, or −1 for absolute photometry"
            ),
        ));
    }
    let (multiplier, line) = tokens.number("the candela multiplier")?;
    if multiplier <= 0.0 {
        return Err(fail(
            line,
            format!("the candela multiplier is {multiplier}: expected > 0"),
        ));
    }
    let (nv, _) = tokens.count("the number of vertical angles", 2..=100_000)?;
    let (nh, _) = tokens.count("the number of horizontal angles", 1..=100_000)?;
    let (kind, line) = tokens.count("the photometric type", 1..=3)?;
    match kind {
        1 => {}
        2 => {
            return Err(fail(
                line,
                "photometric type 2 (type B) is not supported: only type C (1)".into(),
            ));
        }
        _ => {
            return Err(fail(
                line,
                "photometric type 3 (type A) is not supported: only type C (1)".into(),
            ));
        }
    }
    let (units, _) = tokens.count("the units type (1 feet, 2 metres)", 1..=2)?;
    let metres = if units == 1 { 0.3048 } else { 1.0 };
    let (width, _) = tokens.number("the opening's width")?;
    let (length, _) = tokens.number("the opening's length")?;
    let (height, _) = tokens.number("the opening's height")?;
    let (ballast, line) = tokens.number("the ballast factor")?;
    if ballast <= 0.0 {
        return Err(fail(
            line,
            format!("the ballast factor is {ballast}: expected > 0"),
        ));
    }
    let (ballast_lamp, line) = tokens.number("the ballast-lamp (future use) factor")?;
    if ballast_lamp <= 0.0 {
        return Err(fail(
            line,
            format!(
                "the ballast-lamp factor is {ballast_lamp}: expected > 0 (1 in LM-63-2002 and later)"
            ),
        ));
    }
    tokens.number("the input watts")?;

    let vertical = tokens.list(nv as usize, "a vertical angle")?;
    increasing(&tokens, &vertical, "the vertical angles")?;
    let (g0, g0_line) = vertical[0];
    let (g1, g1_line) = vertical[vertical.len() - 1];
    if !(g0 == 0.0 || g0 == 90.0) {
        return Err(fail(
            g0_line,
            format!("the vertical angles start at {g0}: type C starts at 0 or 90"),
        ));
    }
    if !(g1 == 90.0 || g1 == 180.0) {
        return Err(fail(
            g1_line,
            format!("the vertical angles end at {g1}: type C ends at 90 or 180"),
        ));
    }
    let horizontal = tokens.list(nh as usize, "a horizontal angle")?;
    increasing(&tokens, &horizontal, "the horizontal angles")?;
    let (h0, h0_line) = horizontal[0];
    let (h1, h1_line) = horizontal[horizontal.len() - 1];
    let symmetry = match (h0, h1) {
        (0.0, 0.0) => Symmetry::Rotational,
        (0.0, 90.0) => Symmetry::Quadrant,
        (0.0, 180.0) => Symmetry::AboutC0C180,
        (90.0, 270.0) => Symmetry::AboutC90C270,
        (0.0, h) if h > 180.0 && h <= 360.0 => Symmetry::None,
        (0.0, h) => {
            return Err(fail(
                h1_line,
                format!(
                    "the horizontal angles end at {h}: expected 0 (rotational symmetry), 90 (quadrants), 180 (bilateral) or 360 (none)"
                ),
            ));
        }
        (h, _) => {
            return Err(fail(
                h0_line,
                format!("the horizontal angles start at {h}: expected 0 (or 90 for a 90–270 set)"),
            ));
        }
    };
    let factor = multiplier * ballast * ballast_lamp;
    let mut planes = Vec::with_capacity(nh as usize);
    for &(c, _) in &horizontal {
        let values = tokens.list(nv as usize, &format!("a candela value (C = {c})"))?;
        if let Some((v, line)) = values.iter().find(|(v, _)| *v < 0.0) {
            return Err(fail(
                *line,
                format!("the candela value {v} (C = {c}) is negative"),
            ));
        }
        planes.push((c, values.into_iter().map(|(v, _)| v * factor).collect()));
    }
    if let Some((extra, line)) = tokens.leftover() {
        return Err(fail(
            line,
            format!(
                "`{extra}` after the last candela value: the counts ({nv} vertical × {nh} horizontal angles) do not match the values"
            ),
        ));
    }
    let gamma = vertical.iter().map(|(g, _)| *g).collect();
    let web = Web::expanded(gamma, planes, symmetry);
    if web.peak() <= 0.0 {
        return Err(fail(
            tilt_line + 1,
            "every candela value is 0: the luminaire emits nothing".into(),
        ));
    }
    let round = width < 0.0 || length < 0.0;
    Ok(Photometry {
        format: Format::Ies(version),
        web,
        stated_lumens: (lumens_per_lamp > 0.0).then_some(lamps as f64 * lumens_per_lamp),
        opening: Opening {
            length: length.abs().max(if round { width.abs() } else { 0.0 }) * metres,
            width: if round { 0.0 } else { width.abs() * metres },
            height: height.abs() * metres,
            round,
        },
        tilt,
    })
}

/// The tilt block: geometry, angle count, angles, factors.
fn tilt_block(tokens: &mut Tokens, source: String) -> Result<Tilt> {
    let (geometry, _) = tokens.count("the tilt data's lamp-to-luminaire geometry", 1..=3)?;
    let (n, _) = tokens.count("the tilt data's number of angles", 1..=10_000)?;
    let angles = tokens.list(n as usize, "a tilt angle")?;
    increasing(tokens, &angles, "the tilt angles")?;
    if let Some((a, line)) = angles.iter().find(|(a, _)| !(0.0..=180.0).contains(a)) {
        return Err(tokens.error(*line, format!("the tilt angle {a} is outside 0–180")));
    }
    let factors = tokens.list(n as usize, "a tilt multiplying factor")?;
    if let Some((f, line)) = factors.iter().find(|(f, _)| *f < 0.0) {
        return Err(tokens.error(*line, format!("the tilt factor {f} is negative")));
    }
    Ok(Tilt {
        geometry: geometry as u32,
        angles: angles.into_iter().map(|(a, _)| a).collect(),
        factors: factors.into_iter().map(|(f, _)| f).collect(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parsed(text: &str) -> Result<Photometry> {
        parse(text, Path::new("t.ies"))
    }

    #[test]
    fn a_1986_file_with_commas_and_wrapped_numbers_in_feet_parses() {
        // No version line, free text, commas as delimiters, a 90–270 set.
        let p = parsed(
            "some 1986 header text\nTILT=NONE\n2, 500, 2.0, 3, 3, 1,\n1, -2.0, -2.0, 1.0\n0.9 1 50\n0 45 90\n90 180\n270\n\
             10 20 30  40 50 60\n70 80 90\n",
        )
        .unwrap();
        assert_eq!(p.format, Format::Ies("LM-63-1986".into()));
        assert_eq!(p.stated_lumens, Some(1000.0));
        // Feet → metres; negative width and length: round.
        assert!(p.opening.round && (p.opening.length - 0.6096).abs() < 1e-12);
        assert!((p.opening.height - 0.3048).abs() < 1e-12);
        // Multiplier 2 × ballast 0.9 × ballast-lamp 1; about the C90–C270 plane:
        // C 0 is C 180 mirrored.
        assert!((p.web.candela(0.0, 180.0) - 40.0 * 1.8).abs() < 1e-9);
        assert!((p.web.candela(0.0, 0.0) - 40.0 * 1.8).abs() < 1e-9);
        assert!((p.web.candela(90.0, 90.0) - 30.0 * 1.8).abs() < 1e-9);
        assert!((p.web.candela(45.0, 300.0) - p.web.candela(45.0, 240.0)).abs() < 1e-9);
    }

    #[test]
    fn a_tilt_block_is_read_inline() {
        let p = parsed(
            "IESNA91\n[TEST] x\nTILT=INCLUDE\n1\n3\n0 45 90\n1 .8 .4\n1 -1 1 2 1 1 2 0 0 0 1 1 1\n0 90\n0\n5 5\n",
        )
        .unwrap();
        let tilt = p.tilt.unwrap();
        assert_eq!((tilt.geometry, tilt.angles.len()), (1, 3));
        assert_eq!(tilt.source, "t.ies:3");
        assert_eq!(p.stated_lumens, None);
        assert!((p.web.flux() - 2.0 * std::f64::consts::PI * 5.0).abs() < 1e-9);
    }

    #[test]
    fn odd_horizontal_sets_are_refused_with_their_line() {
        let e = parsed(
            "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 2 1 2 0 0 0 1 1 1\n0 90\n0\n120\n1 1 1 1\n",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("t.ies:6: the horizontal angles end at 120"),
            "{e}"
        );
    }
}
