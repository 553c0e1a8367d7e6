//! Fingerprint files: a self-describing JSON statistical model of a particle population.
//!
//! ```text
//! { "format": "shtool-fingerprint", "version": 1, "degree": N, "count": n,
//!   "normalisation": {…what was done before the statistics…},
//!   "size": {…distribution of the equivalent radius…},
//!   "model": {"kind": "independent" | "pca" | "copula", …parameters…},
//!   "source": {…summary of the source population's descriptors…}, "notes": […] }
//! ```
//! Statistics only: no particle of the source population can be rebuilt from the file
//! (the independent and copula models keep sorted one-dimensional marginals, which do not say
//! which value belongs to which particle).

use super::StatsError;
use super::descriptors::{GridMeasurer, describe, descriptor_names};
use super::models::{Model, ModelOptions, empirical_quantile, fit, to_vec};
use super::normalise::{PoseNormalisation, Rotator, normalise};
use crate::math::ShCoeffs;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// `format` field of every fingerprint file.
pub const FORMAT_NAME: &str = "shtool-fingerprint";
/// `version` of the fingerprint files this shtool writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// What was done to each particle before the statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NormalisationRecord {
    /// Always "equivalent-radius": each particle divided by R_eq = (3V/4π)^{1/3}.
    pub size: String,
    /// Pose normalisation applied.
    pub pose: PoseNormalisation,
    /// Plain-text account of the normalisation.
    pub description: String,
    /// Coefficient convention of the model's vectors.
    pub convention: String,
    /// Layout of a coefficient vector.
    pub vector_layout: String,
}

/// Distribution of the equivalent radius (its marginal; a copula fingerprint with a size
/// variable draws R_eq jointly with the shape instead).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SizeModel {
    /// "empirical-log": quantile function of ln R_eq by linear interpolation of the sorted values.
    pub kind: String,
    /// Length unit of R_eq (that of the source coefficients), if known.
    pub units: Option<String>,
    /// ln R_eq of the source particles, sorted.
    pub sorted_log_radius: Vec<f64>,
}

impl SizeModel {
    /// R_eq at the quantile `u` ∈ (0, 1) (linear interpolation of the sorted ln R_eq).
    pub fn draw(&self, u: f64) -> f64 {
        empirical_quantile(&self.sorted_log_radius, u).exp()
    }
}

/// Summary of one descriptor over the source population.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DescriptorSummary {
    /// Descriptor name.
    pub name: String,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation.
    pub sd: f64,
    /// Smallest value.
    pub min: f64,
    /// 5 % quantile.
    pub q05: f64,
    /// 25 % quantile.
    pub q25: f64,
    /// Median.
    pub median: f64,
    /// 75 % quantile.
    pub q75: f64,
    /// 95 % quantile.
    pub q95: f64,
    /// Largest value.
    pub max: f64,
}

impl DescriptorSummary {
    /// Summary of the values `x` of descriptor `name`.
    pub fn of(name: &str, x: &[f64]) -> Self {
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
        let mut s = x.to_vec();
        s.sort_by(f64::total_cmp);
        let q = |p: f64| empirical_quantile(&s, p);
        DescriptorSummary {
            name: name.into(),
            mean,
            sd,
            min: s[0],
            q05: q(0.05),
            q25: q(0.25),
            median: q(0.5),
            q75: q(0.75),
            q95: q(0.95),
            max: s[s.len() - 1],
        }
    }
}

/// What the source population looked like: every descriptor summarised.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SourceSummary {
    /// Free text naming the population (e.g. the folder).
    pub label: String,
    /// Number of particles.
    pub count: usize,
    /// One summary per descriptor.
    pub descriptors: Vec<DescriptorSummary>,
}

/// A fingerprint: the statistical model of a population and how it was made (the JSON file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fingerprint {
    /// Always [`FORMAT_NAME`].
    pub format: String,
    /// File format version ([`FORMAT_VERSION`]).
    pub version: u32,
    /// Program and version that wrote the file.
    pub created_by: String,
    /// Degree N of the modelled (and sampled) particles.
    pub degree: usize,
    /// Number of source particles.
    pub count: usize,
    /// What was done to each particle before the statistics.
    pub normalisation: NormalisationRecord,
    /// Distribution of the equivalent radius.
    pub size: SizeModel,
    /// The statistical model of the normalised coefficient vectors.
    pub model: Model,
    /// Summary of the source population.
    pub source: SourceSummary,
    /// Remarks made while building (for example truncation of mixed degrees).
    #[serde(default)]
    pub notes: Vec<String>,
}

/// Options of [`build`].
#[derive(Debug, Clone)]
pub struct BuildOptions {
    /// Model and its options.
    pub fit: ModelOptions,
    /// Truncate every particle to this degree; `None`: the common (smallest) degree.
    pub degree: Option<usize>,
    /// Pose normalisation.
    pub pose: PoseNormalisation,
    /// Length unit of the source, recorded with the size.
    pub units: Option<String>,
    /// Label of the source population.
    pub label: String,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            fit: ModelOptions::default(),
            degree: None,
            pose: PoseNormalisation::PrincipalAxes,
            units: None,
            label: String::new(),
        }
    }
}

/// Layout of a coefficient vector, as written in the files.
pub const VECTOR_LAYOUT: &str =
    "for n = 0..N: a_n^0, then a_n^m, b_n^m for m = 1..n; length (N+1)^2";

/// Build a fingerprint from particles (`names` are used in error messages).
pub fn build(
    particles: &[ShCoeffs],
    names: &[String],
    opts: &BuildOptions,
) -> Result<Fingerprint, StatsError> {
    if particles.is_empty() {
        return Err(StatsError::EmptyPopulation(
            "no particles given: pass coefficient files or a folder holding them".into(),
        ));
    }
    let name = |i: usize| {
        names
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("particle {}", i + 1))
    };
    let dmin = particles.iter().map(|c| c.degree()).min().unwrap_or(0);
    let dmax = particles.iter().map(|c| c.degree()).max().unwrap_or(0);
    let mut notes = Vec::new();
    let degree = match opts.degree {
        Some(d) if d > dmin => {
            let i = particles.iter().position(|c| c.degree() < d).unwrap_or(0);
            return Err(StatsError::MixedDegrees(format!(
                "--degree {d} is above the degree {} of {}; choose --degree ≤ {dmin}",
                particles[i].degree(),
                name(i)
            )));
        }
        Some(d) => d,
        None => dmin,
    };
    if dmin != dmax {
        notes.push(format!(
            "population of mixed degrees ({dmin}..{dmax}): every particle truncated to degree {degree}"
        ));
    } else if degree < dmin {
        notes.push(format!(
            "particles of degree {dmin} truncated to degree {degree}"
        ));
    }
    let measurer = GridMeasurer::new(degree)?;
    let rotator = Rotator::new(degree)?;
    let per: Vec<Result<_, StatsError>> = particles
        .par_iter()
        .enumerate()
        .map(|(i, c)| {
            let c = c.truncated(degree)?;
            let wrap = |e: StatsError| StatsError::InvalidParticle {
                what: name(i),
                msg: e.to_string(),
            };
            let d = describe(&measurer, &c).map_err(wrap)?;
            let nz = normalise(&c, &measurer, &rotator, opts.pose).map_err(wrap)?;
            Ok((d.values, nz.equivalent_radius, to_vec(&nz.coeffs)))
        })
        .collect();
    let mut desc = Vec::new();
    let mut radii = Vec::new();
    let mut x = Vec::new();
    for r in per {
        let (d, req, v) = r?;
        desc.push(d);
        radii.push(req.ln());
        x.push(v);
    }
    let model = fit(&x, &radii, opts.fit)?;
    radii.sort_by(f64::total_cmp);
    let names_d = descriptor_names(degree);
    let descriptors = names_d
        .iter()
        .enumerate()
        .map(|(k, nm)| DescriptorSummary::of(nm, &desc.iter().map(|d| d[k]).collect::<Vec<_>>()))
        .collect();
    Ok(Fingerprint {
        format: FORMAT_NAME.into(),
        version: FORMAT_VERSION,
        created_by: format!("shtool {}", env!("CARGO_PKG_VERSION")),
        degree,
        count: particles.len(),
        normalisation: NormalisationRecord {
            size: "equivalent-radius".into(),
            pose: opts.pose,
            description: match opts.pose {
                PoseNormalisation::PrincipalAxes => "each particle divided by its equivalent radius R_eq = (3V/4pi)^(1/3), then rotated about its SH origin so that the principal axes of the second moment of volume about the centroid are x, y, z in order of decreasing spread, with the third moment of volume along x and y >= 0 and z = x cross y (proper rotation); rotation done exactly by re-expansion on a Gauss-Legendre grid; the origin is not moved".into(),
                PoseNormalisation::None => "each particle divided by its equivalent radius R_eq = (3V/4pi)^(1/3); pose not normalised".into(),
            },
            convention: "real orthonormal spherical harmonics without Condon-Shortley phase (shtool internal): r = sum_n sum_m Pbar_n^m(cos theta)(a cos m phi + b sin m phi)".into(),
            vector_layout: VECTOR_LAYOUT.into(),
        },
        size: SizeModel {
            kind: "empirical-log".into(),
            units: opts.units.clone(),
            sorted_log_radius: radii,
        },
        model,
        source: SourceSummary {
            label: opts.label.clone(),
            count: particles.len(),
            descriptors,
        },
        notes,
    })
}

impl Fingerprint {
    /// The file text (one line of JSON and a newline).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string(self).expect("serialisable");
        s.push('\n');
        s
    }

    /// Parse and check a fingerprint file's text.
    pub fn from_json(text: &str) -> Result<Self, StatsError> {
        let v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| StatsError::Fingerprint(format!("not valid JSON: {e}")))?;
        let format = v.get("format").and_then(|f| f.as_str()).unwrap_or("");
        if format != FORMAT_NAME {
            return Err(StatsError::Fingerprint(format!(
                "not a shtool fingerprint (\"format\" is {:?}, expected \"{FORMAT_NAME}\")",
                v.get("format")
                    .map(|f| f.to_string())
                    .unwrap_or_else(|| "missing".into())
            )));
        }
        let version = v.get("version").and_then(|f| f.as_u64());
        if version != Some(FORMAT_VERSION as u64) {
            return Err(StatsError::Fingerprint(format!(
                "fingerprint version {} is not supported: this shtool reads version {FORMAT_VERSION}; rebuild it with `shtool fingerprint`",
                v.get("version")
                    .map(|f| f.to_string())
                    .unwrap_or_else(|| "missing".into())
            )));
        }
        let fp: Fingerprint = serde_json::from_value(v)
            .map_err(|e| StatsError::Fingerprint(format!("malformed fingerprint: {e}")))?;
        if fp.model.dimension() != (fp.degree + 1).pow(2) {
            return Err(StatsError::Fingerprint(format!(
                "model has {} coefficients but degree {} needs {}",
                fp.model.dimension(),
                fp.degree,
                (fp.degree + 1).pow(2)
            )));
        }
        fp.model.validate().map_err(StatsError::Fingerprint)?;
        if fp.size.sorted_log_radius.is_empty()
            || fp.size.sorted_log_radius.iter().any(|v| !v.is_finite())
        {
            return Err(StatsError::Fingerprint(
                "size distribution is empty or not finite".into(),
            ));
        }
        Ok(fp)
    }
}
