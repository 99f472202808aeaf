//! Line numbers for OBJ and MTL problems, and the text tobj is given.
//!
//! tobj says *what* went wrong ("face parse error") but not *where*. Rather than
//! re-implement its parser, these light scans look at the text again after a
//! failure and name the first line that shows the reported problem. They also
//! prepare the text tobj sees, forgiving what other importers forgive: bytes
//! that are not UTF-8 read as Latin-1, numbers as C's `strtod` reads them,
//! comments after numbers, tabs after keywords, `mtllib` after the `usemtl`
//! that needs it; texture coordinates and normals blanked out (a diffuse
//! solver needs neither, and tobj's index arithmetic on them can overflow);
//! and MTL statements with missing numbers refused before tobj's MTL parser,
//! which panics on them.

use super::import_warnings::{ImportWarning, WarningKind};
use crate::error::{Error, Result};
use std::borrow::Cow;
use std::path::Path;

/// 1-based line of byte offset `at` in `bytes`.
fn line_of(bytes: &[u8], at: usize) -> usize {
    1 + bytes[..at].iter().filter(|&&b| b == b'\n').count()
}

/// The file as text: UTF-8 where it is, every other byte read as Latin-1 (a
/// warning per line that has one: exporters write Latin-1 comments and
/// names), a UTF-8 byte-order mark (Windows editors write one) dropped, so
/// the first line's keyword is read. A NUL byte, which no text has, refuses
/// the file as binary.
pub(super) fn decode(
    path: &Path,
    bytes: &[u8],
    warnings: &mut Vec<ImportWarning>,
) -> Result<String> {
    let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    if let Some(at) = bytes.iter().position(|&b| b == 0) {
        return Err(Error::ObjLine {
            path: path.to_owned(),
            line: line_of(bytes, at),
            message: "a NUL byte: this is a binary file, not OBJ or MTL text".into(),
        });
    }
    if let Ok(text) = std::str::from_utf8(bytes) {
        return Ok(text.to_owned());
    }
    let mut out = String::with_capacity(bytes.len() + bytes.len() / 8);
    for (i, line) in bytes.split_inclusive(|&b| b == b'\n').enumerate() {
        let mut latin1 = false;
        for chunk in line.utf8_chunks() {
            out.push_str(chunk.valid());
            latin1 |= !chunk.invalid().is_empty();
            out.extend(chunk.invalid().iter().map(|&b| char::from(b)));
        }
        if latin1 {
            warnings.push(ImportWarning {
                kind: WarningKind::NotUtf8,
                file: path.to_owned(),
                line: Some(i + 1),
                detail: "bytes that are not UTF-8".into(),
            });
        }
    }
    Ok(out)
}

/// A number as C's `strtod` reads it, when it reads the whole word: all Rust
/// reads (`2.e+1`, `.5`, `inf`), plus hexadecimal floats (`0x1.8p1`) and
/// `nan(…)`.
pub(super) fn strtod(word: &str) -> Option<f64> {
    if let Ok(x) = word.parse::<f64>() {
        return Some(x);
    }
    let (negative, rest) = match word.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, word.strip_prefix('+').unwrap_or(word)),
    };
    let lower = rest.to_ascii_lowercase();
    let nan_payload = lower.strip_prefix("nan(").and_then(|r| r.strip_suffix(')'));
    let magnitude = match nan_payload {
        Some(inner) => inner
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_')
            .then_some(f64::NAN)?,
        None => hex_float(lower.strip_prefix("0x")?)?,
    };
    Some(if negative { -magnitude } else { magnitude })
}

/// The digits of a hexadecimal float after `0x`: `h[.h][p[±]d]`, lower case.
fn hex_float(s: &str) -> Option<f64> {
    let (mantissa, exponent) = match s.split_once('p') {
        Some((m, e)) => {
            let digits = e.strip_prefix(['+', '-']).unwrap_or(e);
            if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
                return None;
            }
            // Beyond ±4000 every f64 mantissa over- or underflows anyway.
            let exponent = match e.parse::<i64>() {
                Ok(x) => x.clamp(-4000, 4000),
                Err(_) if e.starts_with('-') => -4000,
                Err(_) => 4000,
            };
            (m, exponent as i32)
        }
        None => (s, 0),
    };
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    if int.is_empty() && frac.is_empty() {
        return None;
    }
    let mut value = 0f64;
    let mut scale = exponent;
    for c in int.chars() {
        value = 16.0 * value + f64::from(c.to_digit(16)?);
    }
    for c in frac.chars() {
        value = 16.0 * value + f64::from(c.to_digit(16)?);
        scale = scale.saturating_sub(4);
    }
    // In two steps, so a long mantissa with a small exponent does not meet 0 · ∞.
    let half = scale / 2;
    let x = value * 2f64.powi(half) * 2f64.powi(scale - half);
    (!x.is_nan()).then_some(x)
}

/// `word` as a number Rust reads, when only `strtod` reads it as it is.
fn rust_number(word: &str) -> Option<String> {
    if word.parse::<f32>().is_ok() {
        return None;
    }
    strtod(word).map(|x| format!("{:?}", x as f32))
}

/// A statement without a trailing `# comment` (a `#` that starts a word).
fn without_comment(line: &str) -> &str {
    match line.find(" #").or_else(|| line.find("\t#")) {
        Some(at) => &line[..at],
        None => line,
    }
}

/// One OBJ line as tobj is to read it (one line still: see [`normalised`]).
fn normalise_obj_line(line: &str) -> Cow<'_, str> {
    let body = line.trim_end_matches(['\n', '\r']);
    let newline = &line[body.len()..];
    let trimmed = body.trim_start();
    let Some(kw) = trimmed.split_whitespace().next() else {
        return Cow::Borrowed(line);
    };
    let rest = &trimmed[kw.len()..];
    match kw {
        "vt" | "vn" | "vp" => Cow::Owned(newline.to_owned()),
        "v" | "f" | "l" | "p" => {
            let words: Vec<String> = without_comment(rest)
                .split_whitespace()
                .map(|w| match kw {
                    "v" => rust_number(w).unwrap_or_else(|| w.to_owned()),
                    _ => w.to_owned(),
                })
                .collect();
            let statement = format!("{kw} {}", words.join(" "));
            if statement == body {
                Cow::Borrowed(line)
            } else {
                Cow::Owned(statement + newline)
            }
        }
        // tobj takes a name as what follows the first space: a tab or a leading
        // space would put the keyword into it, or leave it empty.
        "usemtl" | "mtllib" | "o" | "g" => Cow::Owned(format!("{kw} {}{newline}", rest.trim())),
        _ => Cow::Borrowed(line),
    }
}

/// The OBJ text forgiven, line for line (so the scans' line numbers are the
/// file's): `vt`, `vn` and `vp` emptied (texture and normal indices are then
/// ignored), numbers only `strtod` reads rewritten, comments after numbers
/// dropped, names after one space. A statement continued over lines ending
/// in `\` (the OBJ specification's continuation) is joined onto its first
/// line, and the lines it took stay as empty lines.
pub(super) fn normalised(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut pending = String::new();
    let mut continued = 0;
    for line in text.split_inclusive('\n') {
        let body = line.trim_end_matches(['\n', '\r']);
        // A backslash ending a comment (a Windows path, say) continues
        // nothing: only a statement's own words are continued.
        let words = match body.trim_start().starts_with('#') {
            true => "",
            false => without_comment(body),
        };
        if let Some(head) = words.trim_end().strip_suffix('\\') {
            pending.push_str(head);
            pending.push(' ');
            continued += 1;
            continue;
        }
        if continued == 0 {
            out.push_str(&normalise_obj_line(line));
        } else {
            pending.push_str(line);
            out.push_str(&normalise_obj_line(&pending));
            out.extend(std::iter::repeat_n('\n', continued));
            pending.clear();
            continued = 0;
        }
    }
    if continued > 0 {
        // A continuation on the file's last line continues nothing.
        pending.push('\n');
        out.push_str(&normalise_obj_line(&pending));
        out.extend(std::iter::repeat_n('\n', continued - 1));
    }
    out
}

/// What tobj reads: the [`normalised`] text without points and lines, and with its `mtllib` statements
/// moved to the top, each file on its own line as `files` resolves it (a
/// missing file dropped), so a `usemtl` before its `mtllib` still finds its
/// material. tobj's line numbers are never shown (the scans find the line), so
/// moving lines is safe.
pub(super) fn for_tobj(normalised: &str, files: impl Fn(usize, &str) -> Vec<String>) -> String {
    let mut head = String::new();
    let mut body = String::with_capacity(normalised.len() + 1);
    for (i, line) in normalised.split_inclusive('\n').enumerate() {
        match line.strip_prefix("mtllib ") {
            Some(names) => {
                for file in files(i + 1, names.trim()) {
                    head.push_str(&format!("mtllib {file}\n"));
                }
                body.push('\n');
            }
            // tobj reads `l 1 2 3` as a triangle; points and lines are
            // skipped (with a warning, from the normalised text).
            None if line.starts_with("l ") || line.starts_with("p ") => body.push('\n'),
            None => body.push_str(line),
        }
    }
    head + &body
}

/// The MTL text forgiven: numbers only `strtod` reads rewritten, and a colour
/// of one number `Kd r` read as `r r r` (the MTL specification: g and b
/// default to r).
pub(super) fn normalised_mtl(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.split_inclusive('\n') {
        let body = line.trim_end_matches(['\n', '\r']);
        let newline = &line[body.len()..];
        let mut words = body.split_whitespace();
        let kw = words.next().unwrap_or("");
        if !["Ka", "Kd", "Ks", "Ke", "Tf", "Ns", "Ni", "d", "Tr"].contains(&kw) {
            out.push_str(line);
            continue;
        }
        let mut numbers: Vec<String> = words
            .take_while(|w| !w.starts_with('#'))
            .map(|w| rust_number(w).unwrap_or_else(|| w.to_owned()))
            .collect();
        if kw.starts_with('K') && numbers.len() == 1 && numbers[0].parse::<f32>().is_ok() {
            numbers = vec![numbers[0].clone(); 3];
        }
        out.push_str(&format!("{kw} {}{newline}", numbers.join(" ")));
    }
    out
}

/// Where the default material stands in for a missing one: faces before any
/// `usemtl` (one warning, at the first such face, with their count) and each
/// `usemtl` of a name not in `defined` (one warning each, with its faces).
/// `text` is the [`normalised`] OBJ text.
pub(super) fn default_material_uses(
    path: &Path,
    text: &str,
    defined: &[&str],
    warnings: &mut Vec<ImportWarning>,
) {
    let mut unassigned: Option<(usize, usize)> = None;
    let mut unknown: Vec<(usize, String, usize)> = Vec::new();
    // None before the first usemtl; then whether it names an unknown material.
    let mut current: Option<bool> = None;
    for (i, line) in text.lines().enumerate() {
        if let Some(name) = line.strip_prefix("usemtl ") {
            let name = name.trim();
            let is_unknown = !defined.contains(&name);
            if is_unknown {
                unknown.push((i + 1, name.to_owned(), 0));
            }
            current = Some(is_unknown);
        } else if line.starts_with("f ") {
            match (current, unknown.last_mut()) {
                (None, _) => unassigned.get_or_insert((i + 1, 0)).1 += 1,
                (Some(true), Some(u)) => u.2 += 1,
                _ => {}
            }
        }
    }
    if let Some((line, faces)) = unassigned {
        warnings.push(ImportWarning {
            kind: WarningKind::NoMaterial,
            file: path.to_owned(),
            line: Some(line),
            detail: format!("{faces} faces before any `usemtl`"),
        });
    }
    for (line, name, faces) in unknown {
        let defined = if defined.is_empty() {
            "no material is defined".to_owned()
        } else {
            format!("defined: {}", defined.join(", "))
        };
        warnings.push(ImportWarning {
            kind: WarningKind::UnknownMaterial,
            file: path.to_owned(),
            line: Some(line),
            detail: format!("`usemtl {name}` ({faces} faces): no MTL file defines it ({defined})"),
        });
    }
}

/// A warning for each `p` and `l` statement: a diffuse solver lights faces only.
pub(super) fn points_and_lines(path: &Path, text: &str, warnings: &mut Vec<ImportWarning>) {
    for (line, kw, _) in statements(text, &["p", "l"]) {
        warnings.push(ImportWarning {
            kind: WarningKind::NotSurfaces,
            file: path.to_owned(),
            line: Some(line),
            detail: format!("`{kw}`: a {}", if kw == "p" { "point" } else { "line" }),
        });
    }
}

/// Numbered lines whose first word is `keyword`, with the rest of their words.
fn statements<'a>(
    text: &'a str,
    keywords: &'a [&'a str],
) -> impl Iterator<Item = (usize, &'a str, Vec<&'a str>)> + 'a {
    text.lines().enumerate().filter_map(move |(i, line)| {
        let mut words = line.split_whitespace();
        let first = words.next()?;
        keywords
            .contains(&first)
            .then(|| (i + 1, first, words.collect()))
    })
}

/// Whether a `v` statement's numbers are what tobj accepts: x y z, optionally
/// a non-zero w, or r g b.
fn vertex_is_well_formed(words: &[&str]) -> bool {
    let numbers: Option<Vec<f32>> = words.iter().map(|w| w.parse().ok()).collect();
    match numbers.as_deref() {
        Some([_, _, _] | [_, _, _, _, _, _]) => true,
        Some([_, _, _, w]) => *w != 0.0,
        _ => false,
    }
}

/// For a tobj error on the OBJ text, the first line showing it and what is wrong.
pub(super) fn locate_obj_error(text: &str, error: &tobj::LoadError) -> Option<(usize, String)> {
    use tobj::LoadError as E;
    match error {
        E::PositionParseError | E::ScalingByZeroError | E::ColorParseError => statements(
            text,
            &["v"],
        )
        .find(|(_, _, w)| !vertex_is_well_formed(w))
        .map(|(line, _, w)| {
            (
                line,
                format!(
                    "`v {}`: a vertex is 3 numbers x y z (optionally a non-zero w, or r g b)",
                    w.join(" ")
                ),
            )
        }),
        E::FaceParseError => statements(text, &["f", "l"])
            .find(|(_, _, words)| {
                words.iter().any(|w| {
                    let parts: Vec<&str> = w.split('/').collect();
                    parts.len() > 3
                        || parts
                            .iter()
                            .any(|p| !p.is_empty() && p.parse::<isize>().is_err())
                })
            })
            .map(|(line, kw, w)| {
                (
                    line,
                    format!(
                        "`{kw} {}`: each corner is a vertex index, optionally /texture/normal",
                        w.join(" ")
                    ),
                )
            }),
        E::FaceVertexOutOfBounds => {
            let total = statements(text, &["v"]).count() as i64;
            let mut seen = 0i64;
            for (i, line) in text.lines().enumerate() {
                let mut words = line.split_whitespace();
                match words.next() {
                    Some("v") => seen += 1,
                    Some(kw @ ("f" | "l")) => {
                        for w in words {
                            let Some(Ok(x)) = w.split('/').next().map(str::parse::<i64>) else {
                                continue;
                            };
                            // Positive indices count from the file's first vertex,
                            // negative ones back from the last vertex read so far.
                            let bad = x == 0 || x > total || (x < 0 && seen + x < 0);
                            if bad {
                                return Some((
                                    i + 1,
                                    format!(
                                        "`{kw}` corner {w}: vertex index out of range (the file has {total} vertices; indices start at 1)"
                                    ),
                                ));
                            }
                        }
                    }
                    _ => {}
                }
            }
            None
        }
        E::MaterialParseError | E::InvalidObjectName => statements(text, &["usemtl", "o", "g"])
            .find(|(_, kw, w)| *kw == "usemtl" && w.is_empty())
            .map(|(line, _, _)| (line, "`usemtl` without a material name".into())),
        _ => None,
    }
}

/// The first `v` line with a coordinate that is NaN, infinite, or too large for
/// an f32 (which reads as infinite).
pub(super) fn first_nonfinite_vertex(text: &str) -> Option<(usize, String)> {
    statements(text, &["v"])
        .find(|(_, _, w)| {
            w.iter()
                .take(3)
                .any(|x| x.parse::<f32>().is_ok_and(|x| !x.is_finite()))
        })
        .map(|(line, _, w)| (line, format!("`v {}`", w.join(" "))))
}

/// Checks what tobj's MTL parser cannot survive or reports without a place:
/// colours that are not 3 numbers, scalars that are not a number, nameless
/// materials.
pub(super) fn check_mtl(path: &Path, text: &str) -> Result<()> {
    let bad = |line, message: String| {
        Err(Error::ObjLine {
            path: path.to_owned(),
            line,
            message,
        })
    };
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let Some(kw) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        let numbers = || rest.iter().map(|w| w.parse::<f32>()).collect::<Vec<_>>();
        match kw {
            "Ka" | "Kd" | "Ks" | "Ke" => {
                let n = numbers();
                if n.len() < 3 || n[..3].iter().any(|x| x.is_err()) {
                    return bad(
                        i + 1,
                        format!("`{kw} {}`: a colour is 3 numbers r g b", rest.join(" ")),
                    );
                }
            }
            "Ns" | "Ni" | "d" if numbers().first().is_none_or(|x| x.is_err()) => {
                return bad(i + 1, format!("`{kw}` needs a number"));
            }
            "illum" if rest.first().is_none_or(|w| w.parse::<u8>().is_err()) => {
                return bad(i + 1, "`illum` needs an integer".into());
            }
            "newmtl" if rest.is_empty() => {
                return bad(i + 1, "`newmtl` without a material name".into());
            }
            k if (k.starts_with("map_") || k == "bump") && rest.is_empty() => {
                return bad(i + 1, format!("`{kw}` without a file name"));
            }
            _ => {}
        }
    }
    Ok(())
}

/// The line of `newmtl name` in MTL text.
pub(super) fn newmtl_line(text: &str, name: &str) -> Option<usize> {
    text.lines()
        .position(|l| {
            l.trim()
                .strip_prefix("newmtl")
                .is_some_and(|rest| rest.trim() == name)
        })
        .map(|i| i + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_line_of_each_kind_of_error() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 x 0\nf 1 2 3\nf 1 2 9\nf 1/a 2 3\nusemtl\n";
        let at = |e| locate_obj_error(text, &e).map(|(l, _)| l);
        assert_eq!(at(tobj::LoadError::PositionParseError), Some(3));
        assert_eq!(at(tobj::LoadError::FaceVertexOutOfBounds), Some(5));
        assert_eq!(at(tobj::LoadError::FaceParseError), Some(6));
        assert_eq!(at(tobj::LoadError::MaterialParseError), Some(7));
        assert_eq!(
            locate_obj_error(
                "v 0 0 0\nf -1 -2 1\n",
                &tobj::LoadError::FaceVertexOutOfBounds
            )
            .map(|(l, _)| l),
            Some(2)
        );
    }

    #[test]
    fn names_non_finite_vertices() {
        assert_eq!(
            first_nonfinite_vertex("v 0 0 0\nv 1e39 0 0\n").map(|(l, _)| l),
            Some(2)
        );
        assert_eq!(first_nonfinite_vertex("v 0 0 0\n"), None);
    }

    #[test]
    fn reads_latin1_bytes_with_a_warning_per_line_and_refuses_nul() {
        let mut warnings = Vec::new();
        let text = decode(
            Path::new("a.obj"),
            b"v 0 0 0\n# caf\xe9 cr\xe8me\ng \xc3\xa9t\xe9\n",
            &mut warnings,
        )
        .unwrap();
        // Valid UTF-8 (é as c3 a9) stays as it is beside a Latin-1 byte.
        assert_eq!(text, "v 0 0 0\n# café crème\ng été\n");
        let lines: Vec<_> = warnings.iter().map(|w| w.line).collect();
        assert_eq!(lines, [Some(2), Some(3)]);
        let err = decode(Path::new("a.obj"), b"v 0 0 0\nv \0 0 0\n", &mut warnings).unwrap_err();
        assert!(err.to_string().starts_with("a.obj:2: a NUL byte"), "{err}");
    }

    /// A UTF-8 byte-order mark is dropped (else the first line's keyword
    /// is `\u{feff}mtllib`), and a statement continued with `\` is joined
    /// onto its first line, the file's line count kept, so a later error
    /// still names its own line.
    #[test]
    fn drops_a_byte_order_mark_and_joins_continued_lines() {
        let mut warnings = Vec::new();
        let text = decode(
            Path::new("a.obj"),
            b"\xef\xbb\xbfmtllib a.mtl\n",
            &mut warnings,
        )
        .unwrap();
        assert_eq!(text, "mtllib a.mtl\n");
        assert!(warnings.is_empty());
        let obj = "v 0 0 0\n# in C:\\models\\\nf 1 2 \\\r\n  3 \\\n 4\nv 1 x 0\nf 5 6 \\\n";
        let out = normalised(obj);
        assert_eq!(
            out,
            "v 0 0 0\n# in C:\\models\\\nf 1 2 3 4\n\n\nv 1 x 0\nf 5 6\n"
        );
        assert_eq!(out.lines().count(), obj.lines().count());
        assert_eq!(out.lines().nth(5), Some("v 1 x 0"));
    }

    #[test]
    fn reads_every_number_strtod_reads_whole() {
        for (word, value) in [
            ("2.e+1", 20.0),
            (".5", 0.5),
            ("+2.", 2.0),
            ("1E-2", 0.01),
            ("0x1.8p1", 3.0),
            ("-0X10", -16.0),
            ("0x.8", 0.5),
            ("0x1p-1074", 5e-324),
        ] {
            assert_eq!(strtod(word), Some(value), "{word}");
        }
        assert!(strtod("nan(0x7f)").unwrap().is_nan());
        assert_eq!(strtod("-inf"), Some(f64::NEG_INFINITY));
        // What strtod stops inside of is not a number read whole.
        for word in ["1e", "0x", "0x1p", "1.5abc", "1,5", "0x1g", "nan(", "."] {
            assert_eq!(strtod(word), None, "{word}");
        }
    }

    #[test]
    fn normalises_lines_keeping_their_count() {
        let text = "v 0x1p1 0 0 # c\r\nvt 0 0\nvn 0 0 1\nusemtl\tmy mat \nf 1/1/1\n  g x";
        let out = normalised(text);
        assert_eq!(out, "v 2.0 0 0\r\n\n\nusemtl my mat\nf 1/1/1\ng x");
        assert_eq!(out.lines().count(), text.lines().count());
        let tobj = for_tobj(
            "g a\nusemtl m\nmtllib a.mtl b.mtl\nl 1 2 3\n",
            |line, names| {
                assert_eq!(line, 3);
                names.split(' ').map(str::to_owned).collect()
            },
        );
        assert_eq!(tobj, "mtllib a.mtl\nmtllib b.mtl\ng a\nusemtl m\n\n\n");
        assert_eq!(
            normalised_mtl("Kd 0.5\nKe 0x1p0 0 0 # lamp\nNs 10\n"),
            "Kd 0.5 0.5 0.5\nKe 1.0 0 0\nNs 10\n"
        );
    }

    #[test]
    fn refuses_short_colours_before_tobj_sees_them() {
        let err = check_mtl(Path::new("m.mtl"), "newmtl a\nKd 0.5 0.5\n").unwrap_err();
        assert!(err.to_string().starts_with("m.mtl:2:"), "{err}");
        assert!(check_mtl(Path::new("m.mtl"), "newmtl a\nKd 0.5 0.5 0.5\nNs 10\n").is_ok());
        assert_eq!(newmtl_line("# x\nnewmtl a\nnewmtl b\n", "b"), Some(3));
    }
}
