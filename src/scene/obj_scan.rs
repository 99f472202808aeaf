//! Line numbers for OBJ and MTL problems, and the text tobj is given.
//!
//! tobj says *what* went wrong ("face parse error") but not *where*. Rather than
//! re-implement its parser, these light scans look at the text again after a
//! failure and name the first line that shows the reported problem. They also
//! prepare the text tobj sees: a check that it is UTF-8 (naming the first bad
//! line), texture coordinates and normals blanked out (a diffuse solver needs
//! neither, and tobj's index arithmetic on them can overflow), and MTL statements
//! with missing numbers refused before tobj's MTL parser, which panics on them.

use crate::error::{Error, Result};
use std::path::Path;

/// 1-based line of byte offset `at` in `bytes`.
fn line_of(bytes: &[u8], at: usize) -> usize {
    1 + bytes[..at].iter().filter(|&&b| b == b'\n').count()
}

/// The file as UTF-8 text, or an error naming the first line that is not.
pub(super) fn utf8<'a>(path: &Path, bytes: &'a [u8]) -> Result<&'a str> {
    std::str::from_utf8(bytes).map_err(|e| Error::ObjLine {
        path: path.to_owned(),
        line: line_of(bytes, e.valid_up_to()),
        message: "not UTF-8 text (is this a binary file?)".into(),
    })
}

/// The OBJ text as tobj is to read it: `vt` and `vn` lines emptied, so line
/// numbers stay the same and texture and normal indices are ignored.
pub(super) fn without_texcoords_and_normals(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.split_inclusive('\n') {
        match line.split_whitespace().next() {
            Some("vt" | "vn" | "vp") => {
                if line.ends_with('\n') {
                    out.push('\n');
                }
            }
            _ => out.push_str(line),
        }
    }
    out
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

/// `usemtl` statements: line and material name.
pub(super) fn usemtl_names(text: &str) -> Vec<(usize, String)> {
    text.lines()
        .enumerate()
        .filter_map(|(i, line)| {
            let line = line.trim();
            let rest = line.strip_prefix("usemtl")?;
            (rest.is_empty() || rest.starts_with(char::is_whitespace))
                .then(|| (i + 1, rest.trim().to_owned()))
        })
        .collect()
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
    fn names_non_finite_vertices_and_non_utf8_lines() {
        assert_eq!(
            first_nonfinite_vertex("v 0 0 0\nv 1e39 0 0\n").map(|(l, _)| l),
            Some(2)
        );
        assert_eq!(first_nonfinite_vertex("v 0 0 0\n"), None);
        let err = utf8(Path::new("a.obj"), b"v 0 0 0\nv \xff 0 0\n").unwrap_err();
        assert!(err.to_string().starts_with("a.obj:2:"), "{err}");
    }

    #[test]
    fn blanks_texcoords_and_normals_keeping_lines() {
        let out = without_texcoords_and_normals("v 0 0 0\nvt 0 0\nvn 0 0 1\nf 1/1/1\n");
        assert_eq!(out, "v 0 0 0\n\n\nf 1/1/1\n");
    }

    #[test]
    fn refuses_short_colours_before_tobj_sees_them() {
        let err = check_mtl(Path::new("m.mtl"), "newmtl a\nKd 0.5 0.5\n").unwrap_err();
        assert!(err.to_string().starts_with("m.mtl:2:"), "{err}");
        assert!(check_mtl(Path::new("m.mtl"), "newmtl a\nKd 0.5 0.5 0.5\nNs 10\n").is_ok());
        assert_eq!(newmtl_line("# x\nnewmtl a\nnewmtl b\n", "b"), Some(3));
    }
}
