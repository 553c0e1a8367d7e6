//! The math core: spherical-harmonic basis, normalised associated Legendre functions,
//! Gauss–Legendre quadrature, transforms and evaluators. Nothing here knows about particles.
//!
//! Conventions (see `docs/conventions.md`): θ is the polar angle from +z in [0, π], φ the
//! azimuth from +x in [0, 2π). The internal basis is the real orthonormal one,
//! ∫ Y² dΩ = 1, **without** the Condon–Shortley phase:
//!
//! Ȳ_n^m(θ, φ) = P̄_n^m(cos θ) cos(mφ) (m ≥ 0) and P̄_n^m(cos θ) sin(mφ) (m > 0), with
//! P̄_n^m = sqrt((2 − δ_m0)(2n + 1)/(4π) · (n − m)!/(n + m)!) · P_n^m and
//! P_n^m(x) = (1 − x²)^{m/2} dᵐ/dxᵐ P_n(x).

pub mod by_degree;
pub mod coeffs;
pub mod directions;
pub mod double_double;
pub mod eval;
pub mod extended_range;
pub mod grid;
pub mod legendre;
pub mod legendre_table;
pub mod normalization;
pub mod principal_axes;
pub mod quadrature;
pub mod ring_eval;
pub mod sht;
pub mod simd;
pub mod tabulated;
pub mod trig;
mod vector;

pub use coeffs::ShCoeffs;

pub use by_degree::{ByDegreeEvaluator, DegreeLanes, Derivatives};
pub use eval::PointEvaluator;
pub use grid::{GlGeometry, GlGrid};
pub use legendre_table::LegendreTable;
pub use principal_axes::{PrincipalFrame, TensorKind, ThirdMoment, principal_frame};
pub use quadrature::GaussLegendre;
pub use sht::{ShtPlan, ShtWorkspace};
pub use tabulated::TabulatedEvaluator;

/// Largest degree any routine of shtool accepts. Legendre functions stay finite and accurate
/// up to here; transforms above a few thousand need a lot of memory (reported by the planner).
pub const MAX_DEGREE: usize = 10_000;

/// Errors of the math core.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum MathError {
    #[error("degree {0} is above the supported maximum {MAX_DEGREE}; choose a lower degree")]
    /// A degree above [`MAX_DEGREE`].
    DegreeTooHigh(usize),
    #[error("degree {requested} is above the degree {available} of these coefficients")]
    /// A degree above that of the coefficients at hand.
    DegreeNotAvailable {
        /// Degree asked for.
        requested: usize,
        /// Degree of the coefficients.
        available: usize,
    },
    #[error("order m = {m} is outside [-{n}, {n}] for degree n = {n}")]
    /// An order |m| > n.
    OrderOutOfRange {
        /// Degree.
        n: usize,
        /// Order (negative: sine coefficient).
        m: i64,
    },
    #[error(
        "grid for degree {grid} cannot represent degree {needed}: need at least {needed_lat} latitudes and {needed_lon} longitudes"
    )]
    /// A grid too coarse for the degree.
    GridTooSmall {
        /// Band limit of the grid.
        grid: usize,
        /// Degree asked for.
        needed: usize,
        /// Rings needed.
        needed_lat: usize,
        /// Longitudes needed.
        needed_lon: usize,
    },
    #[error("grid has shape {got_lat}×{got_lon} but the plan expects {want_lat}×{want_lon}")]
    /// A grid of another shape than the plan's.
    GridShapeMismatch {
        /// Rings given.
        got_lat: usize,
        /// Longitudes given.
        got_lon: usize,
        /// Rings of the plan.
        want_lat: usize,
        /// Longitudes of the plan.
        want_lon: usize,
    },
    #[error("non-finite value ({value}) in {what}")]
    /// A NaN or infinite input value.
    NonFinite {
        /// Which input.
        what: String,
        /// The value.
        value: f64,
    },
    #[error("length mismatch: {what}: expected {expected}, got {got}")]
    /// A buffer of the wrong length.
    LengthMismatch {
        /// Which buffer.
        what: String,
        /// Length needed.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// Any other invalid input (the message says what).
    #[error("{0}")]
    Invalid(String),
}

pub(crate) fn check_degree(degree: usize) -> Result<(), MathError> {
    if degree > MAX_DEGREE {
        Err(MathError::DegreeTooHigh(degree))
    } else {
        Ok(())
    }
}
