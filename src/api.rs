//! The short way in: reading particles, scans and fingerprints from files, and the one error
//! type that covers every layer. This module sits at the edge with [`crate::io`]: it reads files
//! and hands plain values to the layers below, which never read files themselves.
//!
//! `use shtool::api::*;` brings in the types the examples on the crate's front page use.

pub use crate::fit::{FitMethod, FitOptions, FitOutput};
pub use crate::io::{CoeffFile, CoeffFormat, FormatError, ReadOptions};
pub use crate::math::ShCoeffs;
pub use crate::mesh::Loaded;
pub use crate::shape::abrasion::AbrasionOptions;
pub use crate::shape::certify::CertifyOptions;
pub use crate::shape::{MeasureOptions, Particle};
pub use crate::stats::fingerprint::{BuildOptions, Fingerprint};

use crate::fit::FitError;
use crate::io::mesh::MeshReadError;
use crate::math::MathError;
use crate::shape::ShapeError;
use crate::stats::StatsError;
use crate::stats::sample::{SampleOptions, Source};
use std::path::Path;

/// Any error of the library, by the layer it comes from.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A coefficient, fingerprint or table file could not be read or written.
    #[error(transparent)]
    Format(#[from] FormatError),
    /// A mesh or point-cloud file could not be read.
    #[error(transparent)]
    MeshRead(#[from] MeshReadError),
    /// The SH engine refused its input.
    #[error(transparent)]
    Math(#[from] MathError),
    /// A shape measure or certificate failed.
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// Fitting a scan failed.
    #[error(transparent)]
    Fit(#[from] FitError),
    /// Building or sampling a fingerprint failed.
    #[error(transparent)]
    Stats(#[from] StatsError),
}

impl Particle {
    /// Read a particle from a coefficient file (shtool JSON, NIST/VCCTL `anm`, SHTOOLS text;
    /// the format from the extension, else from the content).
    pub fn read(path: impl AsRef<Path>) -> Result<Self, Error> {
        let f = CoeffFile::read(path.as_ref(), ReadOptions::default())?;
        Ok(Particle::from_file(&f)?)
    }
}

/// Read a mesh or point cloud (PLY, STL, OBJ, XYZ) and fit it ([`crate::fit::fit_loaded`]).
/// `meta.seconds` of the result includes the reading.
pub fn fit_file(path: impl AsRef<Path>, opts: &FitOptions) -> Result<FitOutput, FitError> {
    let path = path.as_ref();
    let t0 = std::time::Instant::now();
    let loaded = crate::io::mesh::read(path)?;
    let mut out = crate::fit::fit_loaded(loaded, &path.display().to_string(), opts)?;
    out.meta.seconds = t0.elapsed().as_secs_f64();
    Ok(out)
}

impl FitOutput {
    /// The fitted particle: the coefficients about the fit centre (input coordinates after
    /// scaling).
    pub fn particle(&self) -> Result<Particle, ShapeError> {
        Particle::new(self.coeffs.clone(), self.meta.centre)
    }
}

impl Fingerprint {
    /// Build a fingerprint of a population ([`crate::stats::fingerprint::build`]); every
    /// particle is taken about its own origin.
    pub fn build(particles: &[Particle], opts: &BuildOptions) -> Result<Self, StatsError> {
        let coeffs: Vec<ShCoeffs> = particles.iter().map(|p| p.coeffs().clone()).collect();
        let names: Vec<String> = (1..=particles.len())
            .map(|i| format!("particle {i}"))
            .collect();
        crate::stats::fingerprint::build(&coeffs, &names, opts)
    }

    /// Read a fingerprint file written by `shtool fingerprint` or [`Fingerprint::to_json`].
    pub fn read(path: impl AsRef<Path>) -> Result<Self, Error> {
        let path = path.as_ref();
        let text = crate::io::read_text(path)?;
        Fingerprint::from_json(&text).map_err(|e| {
            Error::Format(FormatError::File {
                path: path.into(),
                msg: e.to_string(),
            })
        })
    }

    /// Draw `count` particles, reproducibly for a given `seed`: each one certified positive,
    /// its size drawn from the fingerprint's size distribution, in the pose of the model
    /// (no random orientation), about the origin; at most 1000 draws per particle.
    pub fn sample(&self, count: usize, seed: u64) -> Result<Vec<Particle>, StatsError> {
        let opts = SampleOptions {
            count,
            seed,
            random_orientation: false,
            max_attempts: 1000,
            threads: 0,
        };
        let (drawn, _) = crate::stats::sample::sample(&Source::Fingerprint(self), &opts)?;
        drawn
            .into_iter()
            .map(|d| {
                Particle::new(d.coeffs, [0.0; 3]).map_err(|e| StatsError::InvalidParticle {
                    what: format!("sample {}", d.index + 1),
                    msg: e.to_string(),
                })
            })
            .collect()
    }
}
