//! The one error type of the library.
//!
//! Every variant names *where* the problem is (a file, a line, an object, a face)
//! and *what* is wrong, so the command line can print one useful line.

use std::path::PathBuf;

/// Everything that can go wrong between a scene file and an image.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },

    /// The RON scene file is not valid RON or does not match the scene format.
    #[error("{path}:{line}:{column}: {message}")]
    SceneSyntax {
        /// The scene file.
        path: PathBuf,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// What the parser expected or found.
        message: String,
    },

    /// A model file (OBJ, MTL, glTF) could not be parsed or means nothing.
    #[error("{path}: {message}")]
    Obj {
        /// The OBJ (or MTL) file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },

    /// An OBJ or MTL file is wrong at a known line.
    #[error("{path}:{line}: {message}")]
    ObjLine {
        /// The OBJ (or MTL) file.
        path: PathBuf,
        /// 1-based line of the problem.
        line: usize,
        /// What is wrong.
        message: String,
    },

    /// A photometric file (IES LM-63, EULUMDAT) is wrong at a known line.
    #[error("{path}:{line}: {message}")]
    Photometry {
        /// The .ies, .ldt or tilt file.
        path: PathBuf,
        /// 1-based line of the problem.
        line: usize,
        /// What is wrong.
        message: String,
    },

    /// The scene parsed but is not physically or geometrically valid.
    #[error("{context}: {message}")]
    InvalidScene {
        /// Which file, object, material or setting.
        context: String,
        /// What is wrong with it.
        message: String,
    },

    /// Incident light metering could not produce a finite scale factor.
    #[error("metering: {0}")]
    Metering(String),

    /// A saved solution file is truncated, corrupted, foreign, of another version,
    /// or belongs to another mesh.
    #[error("{path}: {message}")]
    SolutionFile {
        /// The solution file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },

    /// An image or report could not be encoded.
    #[error("{path}: {message}")]
    Encode {
        /// The output file.
        path: PathBuf,
        /// The encoder's reason.
        message: String,
    },
}

impl Error {
    /// Builds an [`Error::InvalidScene`] from anything printable.
    pub fn invalid(context: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidScene {
            context: context.into(),
            message: message.into(),
        }
    }
}

impl Error {
    /// Names the scene file in an error that does not name a file yet, so every
    /// message says where the problem is: an [`Error::InvalidScene`] whose context
    /// is a setting, material or object gets `path: ` in front (a bare "scene"
    /// context becomes the path), and a metering error becomes an
    /// [`Error::InvalidScene`] in `path: metering`. Errors that already name a
    /// file (I/O, syntax, OBJ) are returned unchanged.
    pub fn in_file(self, path: &std::path::Path) -> Self {
        let file = path.display().to_string();
        match self {
            Error::InvalidScene { context, message } if !context.starts_with(&file) => {
                let context = if context == "scene" {
                    file
                } else {
                    format!("{file}: {context}")
                };
                Error::InvalidScene { context, message }
            }
            Error::Metering(message) => Error::InvalidScene {
                context: format!("{file}: metering"),
                message,
            },
            other => other,
        }
    }
}

/// Result with the library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn in_file_names_the_scene_once() {
        let p = Path::new("s.ron");
        let e = Error::invalid("material 'a'", "bad").in_file(p);
        assert_eq!(e.to_string(), "s.ron: material 'a': bad");
        assert_eq!(e.in_file(p).to_string(), "s.ron: material 'a': bad");
        let e = Error::invalid("scene", "nothing emits").in_file(p);
        assert_eq!(e.to_string(), "s.ron: nothing emits");
        let e = Error::Metering("dark".into()).in_file(p);
        assert_eq!(e.to_string(), "s.ron: metering: dark");
        let e = Error::Obj {
            path: "m.obj".into(),
            message: "x".into(),
        };
        assert_eq!(e.in_file(p).to_string(), "m.obj: x");
    }
}
