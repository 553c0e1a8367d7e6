//! Scan → coefficients: preparation, quadrature (paper Eq. 3) and least-squares fits,
//! principal-axis alignment, fit reports.

pub mod align;
pub mod lsq;
pub mod pipeline;
pub mod prepare;
pub mod quadrature;
pub mod report;
pub mod sh;

pub use pipeline::{FitMethod, FitOptions, FitOutput, fit_loaded};

use crate::mesh::MeshError;
use crate::mesh::scan::MeshReadError;

/// Errors of fitting.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The scan could not be read.
    #[error(transparent)]
    Read(#[from] MeshReadError),
    /// The mesh is unusable (empty, degenerate).
    #[error("{0}")]
    Mesh(#[from] MeshError),
    #[error(
        "not star-shaped from the centre: {what}. A radial function r(θ, φ) cannot represent this surface; {advice}"
    )]
    /// Too many ray directions cross the surface more than once or not at all (with `strict`).
    NotStarShaped {
        /// What the rays found.
        what: String,
        /// What to do about it.
        advice: String,
    },
    /// The scan covers only part of the directions from its centre (with `strict`).
    #[error("{what}; {advice}")]
    PartialScan {
        /// Which directions are missing.
        what: String,
        /// What to do about it.
        advice: String,
    },
    /// The least-squares system could not be solved.
    #[error("least squares: {0}")]
    LeastSquares(String),
    /// An option is out of its range.
    #[error("invalid option: {0}")]
    InvalidOption(#[from] crate::shape::InvalidOption),
    /// A degree selection or refinement did not converge.
    #[error("not converged: {0}")]
    NotConverged(String),
    /// No ray from the centre hits the surface.
    #[error("no ray from the centre hits the surface: {0}")]
    NoHits(String),
    /// The point cloud is unusable (too few points, no spread).
    #[error("point cloud: {0}")]
    PointCloud(String),
}
