//! Statistical models of a population of normalised coefficient vectors.
//!
//! A particle of degree N is the vector x ∈ ℝ^{(N+1)²}: for each n, a_n^0 then (a_n^m, b_n^m) for
//! m = 1…n ([`to_vec`]). Models:
//!
//! * [`Model::Independent`] — every coefficient drawn on its own, from a normal, a uniform (over
//!   the observed range) or the empirical distribution: the paper's reading of "the statistics
//!   of coefficients" (Sec. 2; Fig. 1 uses uniform). Correlations between coefficients are lost.
//! * [`Model::Pca`] — a multivariate Gaussian in the principal-component basis of the
//!   coefficients, keeping the leading components that explain a chosen fraction of the variance
//!   (Zhou & Wang 2015, *Granular Matter* 17:769); the discarded variance is put back as
//!   independent Gaussian noise per coefficient (diagonal residual) so that the roughness spectrum
//!   is not cut off.
//! * [`Model::Copula`] — a non-Gaussian model that keeps the marginals of the real population:
//!   a Gaussian copula with empirical marginals (a translation model in the sense of Grigoriu,
//!   Garboczi & Kafali 2006, *Powder Technology* 166:123: x = F⁻¹(Φ(G)), G Gaussian). Its
//!   variables are the low-degree coefficients (n < `phase_degree`, default 9: the form of the
//!   pose-aligned particle, including the even-degree terms that make a flat grain flat) **and
//!   the log power ln S_n of every degree n ≥ `split_degree`** (default 5: the roughness spectrum
//!   of that particle), all coupled by the correlation of their normal scores. A draw takes the
//!   coefficients of n < `split_degree` as drawn; for `split_degree` ≤ n < `phase_degree` it keeps
//!   the drawn direction of the degree block and rescales it to the drawn √S_n; above, the phases
//!   are isotropic (each degree block a uniform direction in ℝ^{2n+1}, scaled to √S_n). Why: real grains differ in *how rough* they are (the per-particle
//!   spectrum varies), a scale mixture no Gaussian over coefficients reproduces — with hundreds of
//!   independent-ish high-degree coefficients, the power per degree of a Gaussian draw
//!   concentrates at its mean.
//!
//! Principal components come from the n × n Gram matrix of the centred data (n particles ≪
//! (N+1)² coefficients), eigen-decomposed with nalgebra.

use super::StatsError;
use super::rng::Stream;
use crate::math::ShCoeffs;
use crate::math::coeffs::tri_index;
use nalgebra::{DMatrix, SymmetricEigen};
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
    Normal,
    Uniform,
    Empirical,
}

/// One univariate distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "dist", rename_all = "kebab-case")]
pub enum Marginal {
    Normal {
        mean: f64,
        sd: f64,
    },
    Uniform {
        lo: f64,
        hi: f64,
    },
    /// Sorted sample; quantile function by linear interpolation between the plotting positions
    /// (i + ½)/n, constant beyond the extremes.
    Empirical {
        sorted: Vec<f64>,
    },
}

impl Marginal {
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

    pub fn draw(&self, s: &mut Stream) -> f64 {
        match self {
            Marginal::Normal { mean, sd } => mean + sd * s.normal(),
            _ => self.quantile(s.uniform()),
        }
    }

    fn check(&self) -> Result<(), String> {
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

/// The principal-component basis shared by [`Model::Pca`] and [`Model::Copula`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PcaBasis {
    pub mean: Vec<f64>,
    /// Unit component vectors (k × p), decreasing variance.
    pub components: Vec<Vec<f64>>,
    /// Variance of each component's score.
    pub variances: Vec<f64>,
    /// The fraction of the total variance requested and the fraction the k components explain.
    pub variance_fraction: f64,
    pub explained_fraction: f64,
    /// Per-coefficient standard deviation of the discarded part (diagonal residual), or empty.
    pub residual_sd: Vec<f64>,
}

/// A statistical model of normalised coefficient vectors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Model {
    Independent {
        marginal: MarginalKind,
        coefficients: Vec<Marginal>,
    },
    Pca {
        basis: PcaBasis,
    },
    Copula {
        degree: usize,
        /// Degrees from this one on have their power set by the modelled ln S_n.
        split_degree: usize,
        /// Degrees below this are modelled coefficient by coefficient (their phases are kept);
        /// from it on, phases are isotropic.
        phase_degree: usize,
        /// Empirical marginal (sorted values) of every copula variable: the (phase_degree)²
        /// low-degree coefficients in vector layout, then ln S_n for n = split_degree…degree.
        marginals: Vec<Vec<f64>>,
        /// Lower Cholesky factor (row k has k + 1 entries) of the normal-score correlation.
        copula_cholesky: Vec<Vec<f64>>,
    },
}

/// Which model to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    Independent,
    Pca,
    Copula,
}

/// Options of [`fit`].
#[derive(Debug, Clone, Copy)]
pub struct FitOptions {
    pub kind: ModelKind,
    pub marginal: MarginalKind,
    pub variance_fraction: f64,
    pub residual: bool,
    /// Copula: first degree whose power is modelled by ln S_n.
    pub split_degree: usize,
    /// Copula: first degree with isotropic phases (≥ split_degree).
    pub phase_degree: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            kind: ModelKind::Copula,
            marginal: MarginalKind::Empirical,
            variance_fraction: 0.99,
            residual: true,
            split_degree: 5,
            phase_degree: 9,
        }
    }
}

fn pca_basis(
    x: &[Vec<f64>],
    fraction: f64,
    residual: bool,
) -> Result<(PcaBasis, DMatrix<f64>), StatsError> {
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
            "the population has no variance (all particles identical after normalisation)".into(),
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
    let mut scores = DMatrix::zeros(n, k);
    for (c, &i) in order[..k].iter().enumerate() {
        let l = eig.eigenvalues[i];
        let v = eig.eigenvectors.column(i);
        let u = xc.transpose() * v / ((n as f64 - 1.0) * l).sqrt();
        for r in 0..n {
            scores[(r, c)] = v[r] * ((n as f64 - 1.0) * l).sqrt();
        }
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
    Ok((
        PcaBasis {
            mean,
            components,
            variances,
            variance_fraction: fraction,
            explained_fraction: cum / total,
            residual_sd,
        },
        scores,
    ))
}

/// Fit a model to the rows of `x` (normalised coefficient vectors of equal length).
pub fn fit(x: &[Vec<f64>], opts: FitOptions) -> Result<Model, StatsError> {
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
    let p = x[0].len();
    match opts.kind {
        ModelKind::Independent => {
            let coefficients = (0..p)
                .map(|j| {
                    let col: Vec<f64> = x.iter().map(|r| r[j]).collect();
                    Marginal::fit(opts.marginal, &col)
                })
                .collect();
            Ok(Model::Independent {
                marginal: opts.marginal,
                coefficients,
            })
        }
        ModelKind::Pca => {
            let (basis, _) = pca_basis(x, opts.variance_fraction, opts.residual)?;
            Ok(Model::Pca { basis })
        }
        ModelKind::Copula => {
            let degree = ((p as f64).sqrt().round() as usize).saturating_sub(1);
            if opts.split_degree > opts.phase_degree {
                return Err(StatsError::Invalid(format!(
                    "split degree {} is above the phase degree {}",
                    opts.split_degree, opts.phase_degree
                )));
            }
            let split = opts.split_degree.min(degree + 1);
            let phase = opts.phase_degree.min(degree + 1);
            let vars: Vec<Vec<f64>> = x
                .iter()
                .map(|v| copula_variables(v, degree, split, phase))
                .collect();
            let q = vars[0].len();
            let n = vars.len();
            let mut marginals = Vec::with_capacity(q);
            let mut z = DMatrix::zeros(n, q);
            for c in 0..q {
                let col: Vec<f64> = vars.iter().map(|v| v[c]).collect();
                let mut idx: Vec<usize> = (0..n).collect();
                idx.sort_by(|&a, &b| col[a].total_cmp(&col[b]));
                for (rank, &i) in idx.iter().enumerate() {
                    z[(i, c)] = norm_inv((rank as f64 + 0.5) / n as f64);
                }
                let mut s = col;
                s.sort_by(f64::total_cmp);
                marginals.push(s);
            }
            let copula_cholesky = normal_score_cholesky(&z)?;
            Ok(Model::Copula {
                degree,
                split_degree: split,
                phase_degree: phase,
                marginals,
                copula_cholesky,
            })
        }
    }
}

/// Copula variables of one coefficient vector: low-degree coefficients, then ln S_n.
fn copula_variables(v: &[f64], degree: usize, split: usize, phase: usize) -> Vec<f64> {
    let mut out = v[..phase * phase].to_vec();
    for n in split..=degree {
        let s: f64 = v[n * n..(n + 1) * (n + 1)].iter().map(|c| c * c).sum();
        out.push(s.max(1e-300).ln());
    }
    out
}

/// Cholesky factor of the correlation of the columns of `z` (normal scores), jittered if needed.
fn normal_score_cholesky(z: &DMatrix<f64>) -> Result<Vec<Vec<f64>>, StatsError> {
    let k = z.ncols();
    let mut corr = DMatrix::identity(k, k);
    for a in 0..k {
        for b in 0..a {
            let (ca, cb) = (z.column(a), z.column(b));
            let den = ca.norm() * cb.norm();
            let r = if den > 0.0 { ca.dot(&cb) / den } else { 0.0 };
            corr[(a, b)] = r;
            corr[(b, a)] = r;
        }
    }
    let mut jitter = 0.0;
    let chol = loop {
        let mut m = corr.clone();
        for d in 0..k {
            m[(d, d)] += jitter;
        }
        if let Some(c) = m.cholesky() {
            let mut l = c.unpack();
            if jitter > 0.0 {
                // Renormalise rows so the diagonal of L Lᵀ stays 1.
                for r in 0..k {
                    let s = l.row(r).norm();
                    for q in 0..k {
                        l[(r, q)] /= s;
                    }
                }
            }
            break l;
        }
        jitter = if jitter == 0.0 { 1e-10 } else { jitter * 10.0 };
        if jitter > 1.0 {
            return Err(StatsError::Invalid(
                "copula correlation matrix is not positive definite".into(),
            ));
        }
    };
    Ok((0..k)
        .map(|r| (0..=r).map(|q| chol[(r, q)]).collect())
        .collect())
}

impl Model {
    pub fn dimension(&self) -> usize {
        match self {
            Model::Independent { coefficients, .. } => coefficients.len(),
            Model::Pca { basis } => basis.mean.len(),
            Model::Copula { degree, .. } => (degree + 1).pow(2),
        }
    }

    pub fn name(&self) -> String {
        match self {
            Model::Independent { marginal, .. } => {
                format!("independent-{}", format!("{marginal:?}").to_lowercase())
            }
            Model::Pca { .. } => "pca".into(),
            Model::Copula { .. } => "copula".into(),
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
            Model::Independent { coefficients, .. } => {
                for (j, m) in coefficients.iter().enumerate() {
                    m.check().map_err(|e| format!("coefficient {j}: {e}"))?;
                }
            }
            Model::Pca { basis } => {
                let k = basis.components.len();
                if basis.variances.len() != k
                    || basis.components.iter().any(|c| c.len() != p)
                    || !(basis.residual_sd.is_empty() || basis.residual_sd.len() == p)
                {
                    return Err("principal-component arrays have inconsistent lengths".into());
                }
                let finite = basis
                    .mean
                    .iter()
                    .chain(basis.components.iter().flatten())
                    .chain(&basis.variances)
                    .chain(&basis.residual_sd)
                    .all(|v| v.is_finite());
                if !finite || basis.variances.iter().any(|v| *v < 0.0) {
                    return Err(
                        "non-finite or negative values in the principal-component basis".into(),
                    );
                }
            }
            Model::Copula {
                degree,
                split_degree,
                phase_degree,
                marginals,
                copula_cholesky,
            } => {
                if split_degree > phase_degree || *phase_degree > degree + 1 {
                    return Err(format!(
                        "need split degree {split_degree} ≤ phase degree {phase_degree} ≤ degree {degree} + 1"
                    ));
                }
                let q = phase_degree * phase_degree + (degree + 1 - split_degree);
                if marginals.len() != q
                    || copula_cholesky.len() != q
                    || copula_cholesky
                        .iter()
                        .enumerate()
                        .any(|(r, row)| row.len() != r + 1)
                {
                    return Err(format!(
                        "copula arrays have inconsistent lengths (want {q} variables)"
                    ));
                }
                for (c, s) in marginals.iter().enumerate() {
                    Marginal::Empirical { sorted: s.clone() }
                        .check()
                        .map_err(|e| format!("copula marginal {c}: {e}"))?;
                }
                if copula_cholesky.iter().flatten().any(|v| !v.is_finite()) {
                    return Err("non-finite copula correlation".into());
                }
            }
        }
        Ok(())
    }

    /// One draw of a normalised coefficient vector.
    pub fn draw(&self, s: &mut Stream) -> Vec<f64> {
        match self {
            Model::Independent { coefficients, .. } => {
                coefficients.iter().map(|m| m.draw(s)).collect()
            }
            Model::Pca { basis } => {
                let scores: Vec<f64> = basis
                    .variances
                    .iter()
                    .map(|l| l.sqrt() * s.normal())
                    .collect();
                reconstruct(basis, &scores, s)
            }
            Model::Copula {
                degree,
                split_degree,
                phase_degree,
                marginals,
                copula_cholesky,
            } => {
                let q = marginals.len();
                let w: Vec<f64> = (0..q).map(|_| s.normal()).collect();
                let v: Vec<f64> = (0..q)
                    .map(|r| {
                        let z: f64 = copula_cholesky[r].iter().zip(&w).map(|(l, w)| l * w).sum();
                        empirical_quantile(&marginals[r], norm_cdf(z))
                    })
                    .collect();
                let np = phase_degree * phase_degree;
                let mut x = v[..split_degree * split_degree].to_vec();
                for (k, n) in (*split_degree..=*degree).enumerate() {
                    let amp = v[np + k].exp().sqrt();
                    let dir: Vec<f64> = if n < *phase_degree {
                        v[n * n..(n + 1) * (n + 1)].to_vec()
                    } else {
                        (0..2 * n + 1).map(|_| s.normal()).collect()
                    };
                    let norm = dir.iter().map(|d| d * d).sum::<f64>().sqrt().max(1e-300);
                    x.extend(dir.iter().map(|d| d * amp / norm));
                }
                x
            }
        }
    }
}

fn reconstruct(basis: &PcaBasis, scores: &[f64], s: &mut Stream) -> Vec<f64> {
    let mut x = basis.mean.clone();
    for (u, &sc) in basis.components.iter().zip(scores) {
        for (xj, uj) in x.iter_mut().zip(u) {
            *xj += sc * uj;
        }
    }
    for (xj, sd) in x.iter_mut().zip(&basis.residual_sd) {
        *xj += sd * s.normal();
    }
    x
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
            FitOptions {
                kind: ModelKind::Pca,
                variance_fraction: 0.999,
                ..Default::default()
            },
        )
        .unwrap();
        let Model::Pca { basis } = &m else { panic!() };
        assert_eq!(basis.components.len(), 2);
        m.validate().unwrap();
        let m = fit(&x, FitOptions::default()).unwrap();
        m.validate().unwrap();
        assert_eq!(m.draw(&mut Stream::new(1, 2)).len(), 4);
        let m = fit(
            &x,
            FitOptions {
                split_degree: 1,
                phase_degree: 1,
                ..Default::default()
            },
        )
        .unwrap();
        m.validate().unwrap();
        let v = m.draw(&mut Stream::new(1, 2));
        assert_eq!(v.len(), 4);
        let p1: f64 = v[1..].iter().map(|c| c * c).sum();
        assert!(p1 > 0.0);
    }
}
