//! Populations → fingerprints → samples (paper Sec. 2: "the statistics of coefficients
//! represent the fingerprint of that particular sample").
//!
//! * [`descriptors`]: the shape measures the statistics need (volume, area, inertia and principal
//!   axes, L/W/T, sphericity, power per degree), computed exactly by quadrature on Gauss–Legendre
//!   grids. Kept behind [`descriptors::ShapeMeasurer`] so that it can later be pointed at
//!   `src/shape/`.
//! * [`normalise`]: size (equivalent radius, modelled as its own distribution) and pose
//!   (principal-axis alignment, by re-expanding the rotated function).
//! * [`models`]: independent per-coefficient, PCA Gaussian, Gaussian copula (one file each).
//! * [`fingerprint`]: the self-describing JSON file.
//! * [`sample`]: reproducible sampling with certified positivity.
//! * [`compare`]: descriptor distributions and two-sample Kolmogorov–Smirnov tests.
//! * [`validate`]: calibrated validation (KS with a perfect-model reference, energy test).
//! * [`report`]: model selection for a population.
//! * [`rng`]: the version-stable random streams (one per sample index).

pub mod compare;
pub mod descriptors;
pub mod fingerprint;
pub mod models;
pub mod normalise;
pub mod report;
pub mod rng;
pub mod sample;
pub mod validate;

use crate::math::MathError;

/// Errors of the statistics layer.
#[derive(Debug, thiserror::Error)]
pub enum StatsError {
    /// No particles were given.
    #[error("empty population: {0}")]
    EmptyPopulation(String),
    /// Fewer particles than a step needs.
    #[error("population too small: {got} particles, at least {need} are needed for {what}")]
    TooFew {
        /// Particles given.
        got: usize,
        /// Particles needed.
        need: usize,
        /// The step.
        what: String,
    },
    /// The particles do not share one degree.
    #[error("mixed degrees in the population: {0}")]
    MixedDegrees(String),
    /// A particle cannot be used (not star-shaped, non-finite, …).
    #[error("invalid particle {what}: {msg}")]
    InvalidParticle {
        /// Which particle (file name or index).
        what: String,
        /// What is wrong with it.
        msg: String,
    },
    /// The fingerprint file is malformed or inconsistent.
    #[error("fingerprint: {0}")]
    Fingerprint(String),
    #[error(
        "too many invalid draws: {invalid} of {attempts} attempts failed for sample {index} ({reason}); the model produces non-physical shapes — try another model, a smaller variance fraction or, in uniform mode, a larger --decay"
    )]
    /// A sample needed more draws than allowed.
    TooManyInvalid {
        /// 1-based index of the sample.
        index: usize,
        /// Draws allowed.
        attempts: usize,
        /// Draws rejected.
        invalid: usize,
        /// The most frequent reason.
        reason: String,
    },
    /// A bad argument or option.
    #[error("invalid argument: {0}")]
    Invalid(String),
    /// Error of the math core.
    #[error(transparent)]
    Math(#[from] MathError),
}
