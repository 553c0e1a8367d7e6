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
    #[error(transparent)]
    Read(#[from] MeshReadError),
    #[error("{0}")]
    Mesh(#[from] MeshError),
    #[error(
        "not star-shaped from the centre: {what}. A radial function r(θ, φ) cannot represent this surface; {advice}"
    )]
    NotStarShaped { what: String, advice: String },
    #[error("{what}; {advice}")]
    PartialScan { what: String, advice: String },
    #[error("least squares: {0}")]
    LeastSquares(String),
    #[error("invalid option: {0}")]
    InvalidOption(#[from] crate::shape::InvalidOption),
    #[error("not converged: {0}")]
    NotConverged(String),
    #[error("no ray from the centre hits the surface: {0}")]
    NoHits(String),
    #[error("point cloud: {0}")]
    PointCloud(String),
}
