//! What a forgiving import assumed: one [`ImportWarning`] per occurrence, shown
//! summarised by kind (one line per kind and file, with a count) or, with `-v`,
//! each on its own line; `--strict` makes the first one an error.
//!
//! Only third-party model files (OBJ/MTL, glTF) are read forgivingly; the RON
//! scene is the user's own file and stays strict.

use crate::error::Error;
use std::path::PathBuf;

/// The kinds of assumption, in the order summaries list them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum WarningKind {
    /// Bytes that are not UTF-8, read as Latin-1.
    NotUtf8,
    /// An `mtllib` whose file is missing: its materials are the default.
    MissingMtl,
    /// A `usemtl` name no MTL file defines: the default material.
    UnknownMaterial,
    /// Faces before any `usemtl` (or a glTF primitive without a material):
    /// the default material.
    NoMaterial,
    /// A reflectance of 1 or more, clamped to [`super::MAX_REFLECTANCE`].
    ReflectanceClamped,
    /// OBJ points and lines, glTF point and line primitives: not surfaces.
    NotSurfaces,
    /// A texture that is missing or cannot be decoded: the factor alone.
    TextureUnread,
    /// glTF directional lights (and unusable punctual ones), kept on the
    /// scene but not lit.
    PunctualLightsUnused,
    /// A glTF camera diffusor cannot use (orthographic): the framing camera.
    CameraUnused,
    /// A bare model in which nothing emits light: lit by the white sky.
    NoLight,
}

impl WarningKind {
    /// What the importer did, said once per summary line.
    pub fn assumption(self) -> &'static str {
        match self {
            WarningKind::NotUtf8 => "read the bytes that are not UTF-8 as Latin-1",
            WarningKind::MissingMtl => "its materials are the default grey",
            WarningKind::UnknownMaterial => "used the default grey",
            WarningKind::NoMaterial => "used the default grey",
            WarningKind::ReflectanceClamped => {
                "clamped to the largest reflectance allowed, 0.99999994 (a surface cannot reflect all light)"
            }
            WarningKind::NotSurfaces => "skipped: only faces take part in radiosity",
            WarningKind::TextureUnread => "used the factor alone",
            WarningKind::PunctualLightsUnused => {
                "not lit: directional lights are not supported (point and spot lights are)"
            }
            WarningKind::CameraUnused => "used the framing camera",
            WarningKind::NoLight => {
                "lit by a uniform white sky, `sky: Uniform((1, 1, 1))` from every direction (an ambient-occlusion-like bake; a scene file can set `sky`, `lights` or an `emission`)"
            }
        }
    }

    /// What the warnings of this kind are about, for the summary's count.
    fn counted(self) -> &'static str {
        match self {
            WarningKind::NotUtf8 => "lines not UTF-8",
            WarningKind::MissingMtl => "`mtllib` files missing",
            WarningKind::UnknownMaterial => "`usemtl` names no MTL defines",
            WarningKind::NoMaterial => "runs of faces without a material",
            WarningKind::ReflectanceClamped => "materials with a reflectance ≥ 1",
            WarningKind::NotSurfaces => "points or lines",
            WarningKind::TextureUnread => "textures not read",
            WarningKind::PunctualLightsUnused => "punctual lights not lit",
            WarningKind::CameraUnused => "cameras not used",
            WarningKind::NoLight => "models without light",
        }
    }
}

/// One assumption a forgiving import made.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportWarning {
    /// Which kind of assumption.
    pub kind: WarningKind,
    /// The model file (or MTL file) concerned.
    pub file: PathBuf,
    /// 1-based line, where the file has lines.
    pub line: Option<usize>,
    /// What was found, e.g. "`usemtl wood`" or "material 'm': red Kd 1".
    pub detail: String,
}

impl ImportWarning {
    /// `file[:line]: detail`: where and what, without the assumption.
    fn place(&self) -> String {
        match self.line {
            Some(line) => format!("{}:{line}: {}", self.file.display(), self.detail),
            None => format!("{}: {}", self.file.display(), self.detail),
        }
    }

    /// The warning on one line, with the assumption made.
    pub fn describe(&self) -> String {
        format!("{}: {}", self.place(), self.kind.assumption())
    }
}

/// One line per (kind, file), in the order kinds are listed, each with its
/// count and its first place: what the command line prints without `-v`.
pub fn summary(warnings: &[ImportWarning]) -> Vec<String> {
    let mut groups: Vec<(WarningKind, &PathBuf, Vec<&ImportWarning>)> = Vec::new();
    for w in warnings {
        match groups
            .iter_mut()
            .find(|(k, f, _)| *k == w.kind && *f == &w.file)
        {
            Some((_, _, list)) => list.push(w),
            None => groups.push((w.kind, &w.file, vec![w])),
        }
    }
    groups.sort_by_key(|(k, _, _)| *k);
    groups
        .into_iter()
        .map(|(kind, file, list)| {
            if let [one] = list.as_slice() {
                return one.describe();
            }
            let first = list[0];
            let at = match first.line {
                Some(line) => format!("first at line {line}: {}", first.detail),
                None => format!("first: {}", first.detail),
            };
            format!(
                "{}: {} {} ({at}): {}",
                file.display(),
                list.len(),
                kind.counted(),
                kind.assumption()
            )
        })
        .collect()
}

/// With `--strict`, the first warning as an error naming its file and line,
/// and how many more there were.
pub fn strict_error(warnings: &[ImportWarning]) -> Option<Error> {
    let first = warnings.first()?;
    let more = match warnings.len() - 1 {
        0 => String::new(),
        n => format!(" (and {n} more warnings)"),
    };
    let message = format!(
        "{} (--strict refuses what a forgiving import would assume: {}){more}",
        first.detail,
        first.kind.assumption()
    );
    Some(match first.line {
        Some(line) => Error::ObjLine {
            path: first.file.clone(),
            line,
            message,
        },
        None => Error::Obj {
            path: first.file.clone(),
            message,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn warning(kind: WarningKind, line: usize, detail: &str) -> ImportWarning {
        ImportWarning {
            kind,
            file: "m.obj".into(),
            line: Some(line),
            detail: detail.into(),
        }
    }

    #[test]
    fn summary_is_one_line_per_kind_with_the_count_and_first_place() {
        let mut list: Vec<ImportWarning> = (0..400)
            .map(|i| warning(WarningKind::UnknownMaterial, 10 + i, "`usemtl x`"))
            .collect();
        list.insert(5, warning(WarningKind::NotUtf8, 3, "line not UTF-8"));
        let lines = summary(&list);
        assert_eq!(
            lines,
            [
                "m.obj:3: line not UTF-8: read the bytes that are not UTF-8 as Latin-1",
                "m.obj: 400 `usemtl` names no MTL defines (first at line 10: `usemtl x`): used the default grey",
            ]
        );
    }

    #[test]
    fn strict_names_the_first_warning_and_counts_the_rest() {
        let list = [
            warning(WarningKind::NoMaterial, 7, "2 faces without `usemtl`"),
            warning(WarningKind::NotUtf8, 1, "x"),
        ];
        let e = strict_error(&list).unwrap().to_string();
        assert!(
            e.starts_with("m.obj:7: 2 faces without `usemtl` (--strict"),
            "{e}"
        );
        assert!(e.ends_with("(and 1 more warnings)"), "{e}");
        assert!(strict_error(&[]).is_none());
    }
}
