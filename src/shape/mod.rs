//! Shapes and measures: a particle is spherical-harmonic coefficients plus the origin they are
//! centred on. Its measures at any degree (volume, area, inertia, curvature), the bounding
//! hierarchy S_K of Eq. 5–6 and the abrasion sequence s_K of Eq. 12, with maxima over the whole
//! sphere certified by branch and bound (see [`certify`] and `docs/hierarchy-abrasion.md`).

pub mod abrasion;
pub mod analytic;
pub mod certify;
pub mod curvature;
pub mod dimensions;
pub mod hierarchy;
pub mod local_geometry;
pub mod mass_properties;
pub mod options;
pub mod particle;
mod surface_grid;
pub mod truncations;

pub use abrasion::{AbrasionCurve, AbrasionRow, abrasion_curve};
pub use dimensions::dimensions;
pub use hierarchy::{Hierarchy, HierarchyLevel, hierarchy};
pub use local_geometry::{SurfaceGeometry, SurfacePoint, erosion_rate};
pub use mass_properties::{MeasureOptions, Measures, measure, volume};
pub use options::InvalidOption;
pub use particle::Particle;

use crate::math::MathError;

/// Errors of the shape layer.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ShapeError {
    /// The expansion is zero or negative somewhere: not a star-shaped particle.
    #[error(
        "the expansion truncated at degree {degree} is not positive everywhere: r = {value:.6e} at theta = {theta:.6}, phi = {phi:.6} (radians); it cannot describe a star-shaped particle"
    )]
    NotPositive {
        /// Degree of the truncation.
        degree: usize,
        /// Polar angle where r ≤ 0, radians.
        theta: f64,
        /// Azimuth where r ≤ 0, radians.
        phi: f64,
        /// r there.
        value: f64,
    },
    /// Hierarchy levels not strictly increasing, or beyond the particle's degree.
    #[error("invalid level list: {0}")]
    BadLevels(String),
    /// A bound or integral did not converge within its budget (a failed check).
    #[error("cannot certify: {0}")]
    NotCertified(String),
    /// The input cannot be used (non-finite values, wrong sizes).
    #[error("{0}")]
    Invalid(String),
    /// An option value outside its valid range (see [`options`]).
    #[error("invalid option: {0}")]
    InvalidOption(#[from] InvalidOption),
    /// The SH engine refused the input.
    #[error(transparent)]
    Math(#[from] MathError),
}
