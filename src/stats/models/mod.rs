//! Statistical models of a population of normalised coefficient vectors, one file per model.
//!
//! A particle of degree N is the vector x ∈ ℝ^{(N+1)²}: for each n, a_n^0 then (a_n^m, b_n^m) for
//! m = 1…n ([`to_vec`]). Models:
//!
//! * [`independent`] — every coefficient on its own (the paper's reading, Sec. 2).
//! * [`pca`] — a Gaussian in the principal-component basis (Zhou & Wang 2015).
//! * [`copula`] — the default: a Gaussian copula with empirical marginals over the form
//!   coefficients, the log power per degree and the size, with roughness modulated by the form.

pub mod copula;
pub mod independent;
pub mod pca;

pub use copula::{CopulaModel, CopulaOptions, EnvelopePlan};
pub use independent::IndependentModel;
pub use pca::{PcaBasis, PcaModel};

use super::StatsError;
use super::rng::Stream;
use crate::math::ShCoeffs;
use crate::math::coeffs::tri_index;
use serde::{Deserialize, Serialize};

/// Flatten: for each n, a_n^0, then a_n^m, b_n^m for m = 1…n.
pub fn to_vec(c: &ShCoeffs) -> Vec<f64> {
    let mut v = Vec::with_capacity((c.degree() + 1).pow(2));
    for n in 0..=c.degree() {
        v.push(c.a(n, 0));
        for m in 1..=n {
            v.push(c.a(n, m));
            v.push(c.b(n, m));
        }
    }
    v
}

/// Inverse of [`to_vec`].
pub fn from_vec(degree: usize, v: &[f64]) -> Result<ShCoeffs, StatsError> {
    if v.len() != (degree + 1).pow(2) {
        return Err(StatsError::Invalid(format!(
            "coefficient vector of length {} for degree {degree} (want {})",
            v.len(),
            (degree + 1).pow(2)
        )));
    }
    let mut c = ShCoeffs::zeros(degree);
    let (a, b) = c.slices_mut();
    let mut k = 0;
    for n in 0..=degree {
        a[tri_index(n, 0)] = v[k];
        k += 1;
        for m in 1..=n {
            a[tri_index(n, m)] = v[k];
            b[tri_index(n, m)] = v[k + 1];
            k += 2;
        }
    }
    Ok(c)
}

/// Which marginal the independent model uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum MarginalKind {
    /// Normal with the sample mean and sd.
    Normal,
    /// Uniform over the observed range.
    Uniform,
    /// The empirical distribution (sorted sample).
    Empirical,
}

/// One univariate distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "dist", rename_all = "kebab-case")]
pub enum Marginal {
    /// Normal distribution.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sd: f64,
    },
    /// Uniform distribution on [lo, hi].
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// Sorted sample; quantile function by linear interpolation between the plotting positions
    /// (i + ½)/n, constant beyond the extremes.
    Empirical {
        /// The sorted values.
        sorted: Vec<f64>,
    },
}

impl Marginal {
    /// Fit a marginal of `kind` to the values `x`.
    pub fn fit(kind: MarginalKind, x: &[f64]) -> Self {
        let n = x.len() as f64;
        match kind {
            MarginalKind::Normal => {
                let mean = x.iter().sum::<f64>() / n;
                let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
                Marginal::Normal {
                    mean,
                    sd: var.sqrt(),
                }
            }
            MarginalKind::Uniform => Marginal::Uniform {
                lo: x.iter().copied().fold(f64::INFINITY, f64::min),
                hi: x.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            },
            MarginalKind::Empirical => {
                let mut s = x.to_vec();
                s.sort_by(f64::total_cmp);
                Marginal::Empirical { sorted: s }
            }
        }
    }

    /// Inverse CDF at u ∈ (0, 1).
    pub fn quantile(&self, u: f64) -> f64 {
        match self {
            Marginal::Normal { mean, sd } => mean + sd * norm_inv(u),
            Marginal::Uniform { lo, hi } => lo + (hi - lo) * u,
            Marginal::Empirical { sorted } => empirical_quantile(sorted, u),
        }
    }

    /// One draw from `s`.
    pub fn draw(&self, s: &mut Stream) -> f64 {
        match self {
            Marginal::Normal { mean, sd } => mean + sd * s.normal(),
            _ => self.quantile(s.uniform()),
        }
    }

    pub(crate) fn check(&self) -> Result<(), String> {
        let ok = match self {
            Marginal::Normal { mean, sd } => mean.is_finite() && sd.is_finite() && *sd >= 0.0,
            Marginal::Uniform { lo, hi } => lo.is_finite() && hi.is_finite() && lo <= hi,
            Marginal::Empirical { sorted } => {
                !sorted.is_empty()
                    && sorted.iter().all(|v| v.is_finite())
                    && sorted.windows(2).all(|w| w[0] <= w[1])
            }
        };
        if ok {
            Ok(())
        } else {
            Err(format!("bad marginal {self:?}"))
        }
    }
}

/// Quantile function of the empirical distribution `sorted` at u: linear interpolation between the plotting positions (i + ½)/n, constant beyond the extremes.
pub fn empirical_quantile(sorted: &[f64], u: f64) -> f64 {
    let n = sorted.len();
    if n == 1 {
        return sorted[0];
    }
    let t = u * n as f64 - 0.5;
    if t <= 0.0 {
        return sorted[0];
    }
    let i = t.floor() as usize;
    if i >= n - 1 {
        return sorted[n - 1];
    }
    let f = t - i as f64;
    sorted[i] + f * (sorted[i + 1] - sorted[i])
}

/// Standard normal CDF.
pub fn norm_cdf(z: f64) -> f64 {
    0.5 * statrs::function::erf::erfc(-z / std::f64::consts::SQRT_2)
}

/// Standard normal quantile.
pub fn norm_inv(p: f64) -> f64 {
    -std::f64::consts::SQRT_2 * statrs::function::erf::erfc_inv(2.0 * p)
}

/// A statistical model of normalised coefficient vectors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Model {
    /// Every coefficient on its own.
    Independent(IndependentModel),
    /// Gaussian in the principal-component basis.
    Pca(PcaModel),
    /// Gaussian copula with empirical marginals (the default).
    Copula(CopulaModel),
}

/// Which model to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// [`IndependentModel`].
    Independent,
    /// [`PcaModel`].
    Pca,
    /// [`CopulaModel`].
    Copula,
}

/// Options of [`fit`].
#[derive(Debug, Clone, Copy)]
pub struct ModelOptions {
    /// Which model.
    pub kind: ModelKind,
    /// Independent model: kind of marginal.
    pub marginal: MarginalKind,
    /// PCA: fraction of the variance the kept components explain.
    pub variance_fraction: f64,
    /// PCA: add the discarded variance back as independent noise per coefficient.
    pub residual: bool,
    /// Copula: first degree whose power is modelled by ln S_n.
    pub split_degree: usize,
    /// Copula: first degree whose phases come from the form-modulated roughness field
    /// (≥ split_degree).
    pub phase_degree: usize,
    /// Copula: (β_random, β_long, β_short) of the roughness envelope; `None`: calibrated on the
    /// population.
    pub envelope: Option<[f64; 3]>,
    /// Copula: draw the size jointly with the shape (ln R_eq a copula variable).
    pub joint_size: bool,
    /// Copula: draw elongation and flatness jointly with the rest (copula variables) and
    /// stretch each draw along its principal axes to them.
    pub axis_ratios: bool,
    /// Copula: shrinkage λ of the normal-score correlation towards the identity (0: none;
    /// `None`: the Schäfer–Strimmer estimate).
    pub shrinkage: Option<f64>,
    /// Copula: make the roughness bands ln(Σ_band S_n / S_0) copula variables.
    pub band_variables: bool,
    /// Copula: after calibrating the envelope, check it on the model's own certified draws and
    /// correct β_random once so that their mean sphericity is the source's (off by default:
    /// docs/fingerprints.md §6.5).
    pub draw_check: bool,
}

impl Default for ModelOptions {
    fn default() -> Self {
        ModelOptions {
            kind: ModelKind::Copula,
            marginal: MarginalKind::Empirical,
            variance_fraction: 0.99,
            residual: true,
            split_degree: 5,
            phase_degree: 9,
            envelope: None,
            joint_size: true,
            axis_ratios: true,
            shrinkage: Some(0.0),
            band_variables: true,
            draw_check: false,
        }
    }
}

/// Fit a model to the rows of `x` (normalised coefficient vectors of equal length);
/// `log_radius[i]` is ln R_eq of particle i (used by the copula with `joint_size`).
pub fn fit(x: &[Vec<f64>], log_radius: &[f64], opts: ModelOptions) -> Result<Model, StatsError> {
    if x.is_empty() {
        return Err(StatsError::EmptyPopulation("no particles to fit".into()));
    }
    let need = match opts.kind {
        ModelKind::Independent => 2,
        _ => 3,
    };
    if x.len() < need {
        return Err(StatsError::TooFew {
            got: x.len(),
            need,
            what: format!("a {:?} model", opts.kind).to_lowercase(),
        });
    }
    if !(opts.variance_fraction > 0.0 && opts.variance_fraction <= 1.0) {
        return Err(StatsError::Invalid(format!(
            "variance fraction {} is not in (0, 1]",
            opts.variance_fraction
        )));
    }
    Ok(match opts.kind {
        ModelKind::Independent => Model::Independent(IndependentModel::fit(x, opts.marginal)),
        ModelKind::Pca => Model::Pca(PcaModel::fit(x, opts.variance_fraction, opts.residual)?),
        ModelKind::Copula => Model::Copula(CopulaModel::fit(
            x,
            (opts.joint_size && log_radius.len() == x.len()).then_some(log_radius),
            CopulaOptions {
                split_degree: opts.split_degree,
                phase_degree: opts.phase_degree,
                envelope: opts.envelope,
                axis_ratios: opts.axis_ratios,
                shrinkage: opts.shrinkage,
                band_variables: opts.band_variables,
                draw_check: opts.draw_check,
            },
        )?),
    })
}

/// Work planned once per sampling run (grids of the copula's roughness envelope).
pub struct Drawer {
    envelope: Option<EnvelopePlan>,
}

impl Model {
    /// Length (N + 1)² of the coefficient vectors.
    pub fn dimension(&self) -> usize {
        match self {
            Model::Independent(m) => m.coefficients.len(),
            Model::Pca(m) => m.basis.mean.len(),
            Model::Copula(m) => (m.degree + 1).pow(2),
        }
    }

    /// Name used in reports (`copula`, `pca`, `independent-empirical`, …).
    pub fn name(&self) -> String {
        match self {
            Model::Independent(m) => {
                format!("independent-{}", format!("{:?}", m.marginal).to_lowercase())
            }
            Model::Pca(_) => "pca".into(),
            Model::Copula(_) => "copula".into(),
        }
    }

    /// Consistency of a model read from a file.
    pub fn validate(&self) -> Result<(), String> {
        let p = self.dimension();
        let deg = (p as f64).sqrt().round() as usize;
        if deg * deg != p || p == 0 {
            return Err(format!(
                "coefficient vector length {p} is not a square (N+1)²"
            ));
        }
        match self {
            Model::Independent(m) => m.validate(),
            Model::Pca(m) => m.validate(),
            Model::Copula(m) => m.validate(),
        }
    }

    /// Plan what [`Model::draw`] needs, once per sampling run.
    pub fn drawer(&self) -> Result<Drawer, StatsError> {
        Ok(Drawer {
            envelope: match self {
                Model::Copula(m) if m.beta() != [0.0; 3] || m.axis_ratio_variables => {
                    Some(EnvelopePlan::new(m.degree)?)
                }
                _ => None,
            },
        })
    }

    /// One draw: a normalised coefficient vector and, if the model draws it jointly, ln R_eq.
    pub fn draw(&self, d: &Drawer, s: &mut Stream) -> Result<(Vec<f64>, Option<f64>), StatsError> {
        match self {
            Model::Independent(m) => Ok((m.draw(s), None)),
            Model::Pca(m) => Ok((m.draw(s), None)),
            Model::Copula(m) => {
                if (m.beta() != [0.0; 3] || m.axis_ratio_variables) && d.envelope.is_none() {
                    return Err(StatsError::Invalid(
                        "copula draw without its envelope plan (use Model::drawer)".into(),
                    ));
                }
                m.draw(d.envelope.as_ref(), s)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vec_roundtrip_and_quantiles() {
        let mut c = ShCoeffs::zeros(3);
        c.set(2, -1, 0.5).unwrap();
        c.set(3, 3, -0.25).unwrap();
        assert_eq!(from_vec(3, &to_vec(&c)).unwrap(), c);
        let s = [1.0, 2.0, 4.0];
        assert_eq!(empirical_quantile(&s, 0.01), 1.0);
        assert!((empirical_quantile(&s, 0.5) - 2.0).abs() < 1e-12);
        assert_eq!(empirical_quantile(&s, 0.999), 4.0);
        assert!((norm_cdf(norm_inv(0.3)) - 0.3).abs() < 1e-12);
    }

    #[test]
    fn pca_recovers_a_low_rank_population() {
        let mut st = Stream::new(3, 0);
        let x: Vec<Vec<f64>> = (0..50)
            .map(|_| {
                let (a, b) = (st.normal(), 0.1 * st.normal());
                vec![1.0 + a, a - b, b, 2.0 * a]
            })
            .collect();
        let m = fit(
            &x,
            &[],
            ModelOptions {
                kind: ModelKind::Pca,
                variance_fraction: 0.999,
                ..Default::default()
            },
        )
        .unwrap();
        let Model::Pca(pm) = &m else { panic!() };
        assert_eq!(pm.basis.components.len(), 2);
        m.validate().unwrap();
        // The rows are not shapes: no envelope calibration, no axis ratios (both measure them).
        let opts = ModelOptions {
            envelope: Some([0.0; 3]),
            axis_ratios: false,
            ..Default::default()
        };
        let m = fit(&x, &[], opts).unwrap();
        m.validate().unwrap();
        let d = m.drawer().unwrap();
        assert_eq!(m.draw(&d, &mut Stream::new(1, 2)).unwrap().0.len(), 4);
        let m = fit(
            &x,
            &[],
            ModelOptions {
                split_degree: 1,
                phase_degree: 1,
                ..opts
            },
        )
        .unwrap();
        m.validate().unwrap();
        let v = m.draw(&d, &mut Stream::new(1, 2)).unwrap().0;
        assert_eq!(v.len(), 4);
        let p1: f64 = v[1..].iter().map(|c| c * c).sum();
        assert!(p1 > 0.0);
    }
}
