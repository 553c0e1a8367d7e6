//! A multivariate Gaussian in the principal-component basis of the coefficients, keeping the
//! leading components that explain a chosen fraction of the variance (Zhou & Wang 2015,
//! *Granular Matter* 17:769); the discarded variance is put back as independent Gaussian noise per
//! coefficient (diagonal residual) so that the roughness spectrum is not cut off.
//!
//! Components come from the n × n Gram matrix of the centred data (n particles ≪ (N+1)²
//! coefficients), eigen-decomposed with nalgebra.

use crate::stats::StatsError;
use crate::stats::rng::Stream;
use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};

/// The principal-component basis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PcaBasis {
    /// Mean coefficient vector.
    pub mean: Vec<f64>,
    /// Unit component vectors (k × p), decreasing variance.
    pub components: Vec<Vec<f64>>,
    /// Variance of each component's score.
    pub variances: Vec<f64>,
    /// The fraction of the total variance requested and the fraction the k components explain.
    pub variance_fraction: f64,
    /// Fraction of the variance the kept components explain.
    pub explained_fraction: f64,
    /// Per-coefficient standard deviation of the discarded part (diagonal residual), or empty.
    pub residual_sd: Vec<f64>,
}

/// Multivariate Gaussian in the principal-component basis (Zhou & Wang 2015).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PcaModel {
    /// Its components, variances and residual.
    pub basis: PcaBasis,
}

impl PcaModel {
    /// Fit to the rows of `x`, keeping components up to the variance `fraction`.
    pub fn fit(x: &[Vec<f64>], fraction: f64, residual: bool) -> Result<Self, StatsError> {
        Ok(PcaModel {
            basis: PcaBasis::fit(x, fraction, residual)?,
        })
    }

    /// Consistency of a model read from a file.
    pub fn validate(&self) -> Result<(), String> {
        let b = &self.basis;
        let p = b.mean.len();
        let k = b.components.len();
        if b.variances.len() != k
            || b.components.iter().any(|c| c.len() != p)
            || !(b.residual_sd.is_empty() || b.residual_sd.len() == p)
        {
            return Err("principal-component arrays have inconsistent lengths".into());
        }
        let finite = b
            .mean
            .iter()
            .chain(b.components.iter().flatten())
            .chain(&b.variances)
            .chain(&b.residual_sd)
            .all(|v| v.is_finite());
        if !finite || b.variances.iter().any(|v| *v < 0.0) {
            return Err("non-finite or negative values in the principal-component basis".into());
        }
        Ok(())
    }

    /// One draw: a coefficient vector.
    pub fn draw(&self, s: &mut Stream) -> Vec<f64> {
        let b = &self.basis;
        let mut x = b.mean.clone();
        for (u, l) in b.components.iter().zip(&b.variances) {
            let sc = l.sqrt() * s.normal();
            for (xj, uj) in x.iter_mut().zip(u) {
                *xj += sc * uj;
            }
        }
        for (xj, sd) in x.iter_mut().zip(&b.residual_sd) {
            *xj += sd * s.normal();
        }
        x
    }
}

impl PcaBasis {
    /// Principal components of the rows of `x` from the n × n Gram matrix, up to the variance `fraction`; with `residual`, the discarded variance per coefficient.
    pub fn fit(x: &[Vec<f64>], fraction: f64, residual: bool) -> Result<Self, StatsError> {
        let n = x.len();
        let p = x[0].len();
        let mut mean = vec![0.0; p];
        for row in x {
            for (m, v) in mean.iter_mut().zip(row) {
                *m += v / n as f64;
            }
        }
        let xc = DMatrix::from_fn(n, p, |i, j| x[i][j] - mean[j]);
        let gram = (&xc * xc.transpose()) / (n as f64 - 1.0);
        let eig = SymmetricEigen::new(gram);
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let total: f64 = eig.eigenvalues.iter().map(|v| v.max(0.0)).sum();
        if total <= 0.0 {
            return Err(StatsError::Invalid(
                "the population has no variance (all particles identical after normalisation)"
                    .into(),
            ));
        }
        let lmax = eig.eigenvalues[order[0]];
        let mut k = 0;
        let mut cum = 0.0;
        for &i in &order {
            let l = eig.eigenvalues[i];
            if l <= 1e-13 * lmax || cum >= fraction * total {
                break;
            }
            cum += l;
            k += 1;
        }
        let mut components = Vec::with_capacity(k);
        let mut variances = Vec::with_capacity(k);
        for &i in &order[..k] {
            let l = eig.eigenvalues[i];
            let v = eig.eigenvectors.column(i);
            let u = xc.transpose() * v / ((n as f64 - 1.0) * l).sqrt();
            components.push(u.iter().copied().collect::<Vec<f64>>());
            variances.push(l);
        }
        let residual_sd = if residual {
            (0..p)
                .map(|j| {
                    let tot = xc.column(j).iter().map(|v| v * v).sum::<f64>() / (n as f64 - 1.0);
                    let kept: f64 = components
                        .iter()
                        .zip(&variances)
                        .map(|(u, l)| l * u[j] * u[j])
                        .sum();
                    (tot - kept).max(0.0).sqrt()
                })
                .collect()
        } else {
            Vec::new()
        };
        Ok(PcaBasis {
            mean,
            components,
            variances,
            variance_fraction: fraction,
            explained_fraction: cum / total,
            residual_sd,
        })
    }
}
