//! Files in and out: coefficient formats (shtool JSON, NIST/VCCTL `anm`, SHTOOLS text) and
//! small tables. Readers never panic on bad input: every failure is a [`FormatError`] naming the
//! file and, where there is one, the line. Meshes and point clouds: [`mesh`] (its own
//! `MeshReadError`).

pub mod coeff_file;
pub mod directions;
pub mod mesh;

pub use coeff_file::{CoeffFile, CoeffFormat, ReadOptions};

use std::path::PathBuf;

/// What went wrong reading or writing a file.
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// Reading or writing failed in the operating system.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A line of a text file is malformed.
    #[error("{path}: line {line}: {msg}")]
    Line {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        msg: String,
    },
    /// The file as a whole is malformed.
    #[error("{path}: {msg}")]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
    /// The output exists and overwriting was not asked for.
    #[error(
        "{path}: refusing to overwrite an existing file (use --force, or choose another output name)"
    )]
    WouldOverwrite {
        /// The output file.
        path: PathBuf,
    },
}

impl FormatError {
    /// A [`FormatError::File`].
    pub fn file(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        FormatError::File {
            path: path.into(),
            msg: msg.into(),
        }
    }
    /// A [`FormatError::Line`].
    pub fn line(path: impl Into<PathBuf>, line: usize, msg: impl Into<String>) -> Self {
        FormatError::Line {
            path: path.into(),
            line,
            msg: msg.into(),
        }
    }
}

/// Read a whole file as UTF-8 text with a path-bearing error.
pub fn read_text(path: &std::path::Path) -> Result<String, FormatError> {
    let bytes = std::fs::read(path).map_err(|source| FormatError::Io {
        path: path.into(),
        source,
    })?;
    text_of(&bytes, path).map(str::to_owned)
}

/// The bytes of file `path` as UTF-8 text, or an error saying where they are not.
pub fn text_of<'a>(bytes: &'a [u8], path: &std::path::Path) -> Result<&'a str, FormatError> {
    std::str::from_utf8(bytes).map_err(|e| {
        FormatError::file(
            path,
            format!(
                "not a text file (invalid UTF-8 at byte {})",
                e.valid_up_to()
            ),
        )
    })
}

/// Write bytes, refusing to replace an existing file unless `force`.
pub fn write_new(path: &std::path::Path, bytes: &[u8], force: bool) -> Result<(), FormatError> {
    if !force && path.exists() {
        return Err(FormatError::WouldOverwrite { path: path.into() });
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| FormatError::Io {
            path: dir.into(),
            source,
        })?;
    }
    std::fs::write(path, bytes).map_err(|source| FormatError::Io {
        path: path.into(),
        source,
    })
}
