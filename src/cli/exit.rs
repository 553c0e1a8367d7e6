//! Exit codes of the `shtool` binary.
//!
//! | code | meaning |
//! |---|---|
//! | 0 | success |
//! | 1 | failure not covered below (I/O, internal) |
//! | 2 | usage error (bad flags or arguments; printed by clap) |
//! | 3 | invalid input data (malformed, truncated or non-finite files, unusable meshes) |
//! | 4 | a check failed (non-star-shaped with --strict, a bound that cannot be certified) |
//! | 5 | would overwrite an existing file (use --force) |

use crate::io::FormatError;

pub const FAILURE: i32 = 1;
pub const USAGE: i32 = 2;
pub const BAD_INPUT: i32 = 3;
pub const CHECK_FAILED: i32 = 4;
pub const WOULD_OVERWRITE: i32 = 5;

/// Marks an error as a failed check (exit code 4).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct CheckFailed(pub String);

/// Marks an error as bad input data (exit code 3).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// The exit code for an error chain.
pub fn code_for(err: &anyhow::Error) -> i32 {
    for cause in err.chain() {
        if let Some(f) = cause.downcast_ref::<FormatError>() {
            return match f {
                FormatError::WouldOverwrite { .. } => WOULD_OVERWRITE,
                FormatError::Io { .. } => FAILURE,
                _ => BAD_INPUT,
            };
        }
        if cause.downcast_ref::<CheckFailed>().is_some() {
            return CHECK_FAILED;
        }
        if cause.downcast_ref::<BadInput>().is_some()
            || cause.downcast_ref::<crate::math::MathError>().is_some()
        {
            return BAD_INPUT;
        }
    }
    FAILURE
}
