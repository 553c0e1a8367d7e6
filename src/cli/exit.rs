//! Exit codes of the `shtool` binary and the one mapping from the library's typed errors to them.
//!
//! | code | meaning |
//! |---|---|
//! | 0 | success |
//! | 1 | failure not covered below (I/O, internal) |
//! | 2 | usage error (bad flags, arguments or option values) |
//! | 3 | invalid input data (malformed, truncated or non-finite files, unusable meshes) |
//! | 4 | a check failed (non-star-shaped with --strict, a bound that cannot be certified) |
//! | 5 | would overwrite an existing file (use --force) |

use crate::fit::FitError;
use crate::io::FormatError;
use crate::io::mesh::{MeshReadError, ReadErrorKind};
use crate::shape::{InvalidOption, ShapeError};

/// Failure not covered by the other codes.
pub const FAILURE: i32 = 1;
/// Bad flags, arguments or option values.
pub const USAGE: i32 = 2;
/// Invalid input data.
pub const BAD_INPUT: i32 = 3;
/// A check failed.
pub const CHECK_FAILED: i32 = 4;
/// An output file exists and `--force` was not given.
pub const WOULD_OVERWRITE: i32 = 5;

/// Marks an error as a failed check (exit code 4).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct CheckFailed(pub String);

/// Marks an error as bad input data (exit code 3).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// Marks an error as a usage error (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Usage(pub String);

/// Some of several input files failed; `code` is their common exit code (1 when they differ).
#[derive(Debug, thiserror::Error)]
#[error("{failed} of {total} input files failed")]
pub struct Failures {
    /// Number of failed files.
    pub failed: usize,
    /// Number of input files.
    pub total: usize,
    /// Exit code for the whole run.
    pub code: i32,
}

impl Failures {
    /// The failures among `codes` (one exit code per failed file) out of `total` files.
    pub fn new(codes: &[i32], total: usize) -> Self {
        let code = match codes.first() {
            Some(&c) if codes.iter().all(|&d| d == c) => c,
            _ => FAILURE,
        };
        Failures {
            failed: codes.len(),
            total,
            code,
        }
    }
}

/// An [`InvalidOption`] of a library options struct, reported under the command-line flag that
/// set it: `flags` maps field paths to flags; other fields `a_b` are shown as `--a-b`.
pub fn option_error(e: InvalidOption, flags: &[(&str, &str)]) -> anyhow::Error {
    let flag = flags
        .iter()
        .find(|(f, _)| *f == e.field)
        .map(|(_, fl)| fl.to_string())
        .unwrap_or_else(|| {
            let last = e.field.rsplit('.').next().unwrap_or(&e.field);
            format!("--{}", last.replace('_', "-"))
        });
    Usage(format!("{flag} must be {}, got {}", e.expected, e.value)).into()
}

fn mesh_read_code(e: &MeshReadError) -> i32 {
    match e.kind {
        ReadErrorKind::Io(_) => FAILURE,
        _ => BAD_INPUT,
    }
}

fn shape_code(e: &ShapeError) -> i32 {
    match e {
        ShapeError::NotCertified(_) => CHECK_FAILED,
        ShapeError::InvalidOption(_) | ShapeError::BadLevels(_) => USAGE,
        ShapeError::NotPositive { .. } | ShapeError::Invalid(_) | ShapeError::Math(_) => BAD_INPUT,
    }
}

/// The exit code of one error (not of its causes), if its type has one.
pub fn code_of(e: &(dyn std::error::Error + 'static)) -> Option<i32> {
    if let Some(f) = e.downcast_ref::<Failures>() {
        return Some(f.code);
    }
    if let Some(f) = e.downcast_ref::<FormatError>() {
        return Some(match f {
            FormatError::WouldOverwrite { .. } => WOULD_OVERWRITE,
            FormatError::Io { .. } => FAILURE,
            _ => BAD_INPUT,
        });
    }
    if let Some(m) = e.downcast_ref::<MeshReadError>() {
        return Some(mesh_read_code(m));
    }
    if let Some(f) = e.downcast_ref::<FitError>() {
        return Some(match f {
            FitError::NotStarShaped { .. }
            | FitError::PartialScan { .. }
            | FitError::NotConverged(_) => CHECK_FAILED,
            FitError::InvalidOption(_) => USAGE,
            FitError::Read(r) => mesh_read_code(r),
            FitError::LeastSquares(_) => FAILURE,
            FitError::Mesh(_) | FitError::PointCloud(_) | FitError::NoHits(_) => BAD_INPUT,
        });
    }
    if let Some(s) = e.downcast_ref::<ShapeError>() {
        return Some(shape_code(s));
    }
    if let Some(s) = e.downcast_ref::<crate::stats::StatsError>() {
        return Some(match s {
            crate::stats::StatsError::TooManyInvalid { .. } => CHECK_FAILED,
            crate::stats::StatsError::Invalid(_) => USAGE,
            _ => BAD_INPUT,
        });
    }
    if let Some(p) = e.downcast_ref::<crate::plot::PlotError>() {
        return Some(match p {
            crate::plot::PlotError::UnknownFormat { .. } => USAGE,
            _ => FAILURE,
        });
    }
    if e.downcast_ref::<InvalidOption>().is_some() || e.downcast_ref::<Usage>().is_some() {
        return Some(USAGE);
    }
    if e.downcast_ref::<CheckFailed>().is_some() {
        return Some(CHECK_FAILED);
    }
    if e.downcast_ref::<BadInput>().is_some()
        || e.downcast_ref::<crate::math::MathError>().is_some()
    {
        return Some(BAD_INPUT);
    }
    None
}

/// The exit code for an error chain: that of the outermost error whose type has one.
pub fn code_for(err: &anyhow::Error) -> i32 {
    err.chain().find_map(code_of).unwrap_or(FAILURE)
}

/// The error chain as one line, each fact once: a message already contained in an outer one
/// (a source its parent prints) or in an inner one (a context naming the path the inner error
/// names too) is left out.
pub fn message(err: &anyhow::Error) -> String {
    let msgs: Vec<String> = err.chain().map(|c| c.to_string()).collect();
    let mut out: Vec<&str> = Vec::new();
    for (i, m) in msgs.iter().enumerate() {
        let m = m.trim();
        if m.is_empty() {
            continue;
        }
        let in_outer = msgs[..i].iter().any(|o| o.contains(m));
        let in_inner = msgs[i + 1..].iter().any(|o| o.trim() != m && o.contains(m));
        if !in_outer && !in_inner {
            out.push(m);
        }
    }
    out.join(": ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_says_each_thing_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file");
        let e = anyhow::Error::from(FormatError::Io {
            path: "/x.anm".into(),
            source: io,
        })
        .context("/x.anm");
        assert_eq!(message(&e), "/x.anm: No such file");
        assert_eq!(code_for(&e), FAILURE);
        let e = anyhow::Error::from(Failures::new(&[3, 3], 4));
        assert_eq!(code_for(&e), BAD_INPUT);
        assert_eq!(Failures::new(&[3, 4], 4).code, FAILURE);
        let e = option_error(
            InvalidOption::new("certify.rel_tol", f64::NAN, "in [1e-12, 1e-4]"),
            &[("certify.rel_tol", "--tol")],
        );
        assert_eq!(code_for(&e), USAGE);
        assert_eq!(e.to_string(), "--tol must be in [1e-12, 1e-4], got NaN");
    }
}
