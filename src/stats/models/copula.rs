//! Gaussian copula with empirical marginals: the translation model x = F⁻¹(Φ(G)), G Gaussian, of
//! Grigoriu, Garboczi & Kafali (2006, *Powder Technology* 166:123).
//!
//! Variables (all coupled by the correlation of their normal scores):
//! * the coefficients of degree n < `phase_degree` (the form of the pose-aligned particle);
//! * ln S_n for every degree n ≥ `split_degree` (that particle's roughness spectrum);
//! * optionally ln R_eq (the size), so that size and shape are drawn jointly.
//!
//! A draw keeps the coefficients of n < `split_degree`; for `split_degree` ≤ n < `phase_degree`
//! it keeps the direction of each degree block and rescales it to the drawn √S_n. From
//! `phase_degree` on the phases are not modelled one by one: the roughness is an isotropic
//! Gaussian field η (each degree block a uniform direction in ℝ^{2n+1}) **modulated by a random
//! envelope**, h(u) = η(u) · exp(β z(u)), z an isotropic Gaussian field of degrees 1…4
//! standardised over the sphere (area weights), and each degree block of h is rescaled to the
//! drawn √S_n, so the spectrum is exactly the drawn one. Why: for the same power, roughness
//! spread evenly over the sphere has more area than real roughness, which is patchy (the area
//! integrand √(r² + |∇r|²) is concave in |∇r|²); with isotropic phases the samples are less
//! spherical than their source. β is fitted so that real particles whose roughness is replaced
//! this way keep their mean sphericity. β = 0 gives isotropic phases.

use super::{empirical_quantile, norm_cdf, norm_inv};
use crate::math::{GlGeometry, ShtPlan};
use crate::stats::StatsError;
use crate::stats::descriptors::{GridMeasurer, describe, quad_weights};
use crate::stats::rng::Stream;
use nalgebra::DMatrix;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CopulaModel {
    pub degree: usize,
    /// Degrees from this one on have their power set by the modelled ln S_n.
    pub split_degree: usize,
    /// Degrees below this are modelled coefficient by coefficient (their phases are kept);
    /// from it on, the roughness is an isotropic field modulated by a random envelope.
    pub phase_degree: usize,
    /// Empirical marginal (sorted values) of every copula variable: the (phase_degree)²
    /// low-degree coefficients in vector layout, then ln S_n for n = split_degree…degree, then
    /// (if `size_variable`) ln R_eq.
    pub marginals: Vec<Vec<f64>>,
    /// Lower Cholesky factor (row k has k + 1 entries) of the normal-score correlation.
    pub copula_cholesky: Vec<Vec<f64>>,
    /// β of the roughness envelope exp(β z) (0: isotropic phases).
    #[serde(default)]
    pub envelope: f64,
    /// The last copula variable is ln R_eq (size drawn jointly with the shape).
    #[serde(default)]
    pub size_variable: bool,
}

/// Grid work of the roughness envelope, planned once per sampling run.
pub struct EnvelopePlan {
    plan: ShtPlan,
    weights: Vec<f64>,
}

impl EnvelopePlan {
    pub fn new(degree: usize) -> Result<Self, StatsError> {
        // Twice the band limit: h = η·exp(βz) is not band-limited; its projection onto degree N
        // is taken on a grid that resolves the product's leading terms.
        let geom = Arc::new(GlGeometry::for_band_limit(2 * degree.max(1)));
        let weights = quad_weights(&geom);
        Ok(EnvelopePlan {
            plan: ShtPlan::with_geometry(degree, geom, 1)?,
            weights,
        })
    }
}

/// Degree of the random envelope field.
pub const ENVELOPE_DEGREE: usize = 4;

/// Fill the degrees n ≥ `phase` of `x` (vector layout, degrees < `phase` already hold the form)
/// with roughness of block norms `amp[n − phase]`, modulated by exp(β z), z a random isotropic
/// field of degrees 1…[`ENVELOPE_DEGREE`] standardised over the sphere (see the module doc).
pub fn roughness(
    x: &mut [f64],
    degree: usize,
    phase: usize,
    amp: &[f64],
    beta: f64,
    plan: Option<&EnvelopePlan>,
    s: &mut Stream,
) -> Result<(), StatsError> {
    for (k, n) in (phase..=degree).enumerate() {
        let blk = &mut x[n * n..(n + 1) * (n + 1)];
        for v in blk.iter_mut() {
            *v = s.normal();
        }
        let norm = blk.iter().map(|d| d * d).sum::<f64>().sqrt().max(1e-300);
        for v in blk.iter_mut() {
            *v *= amp[k] / norm;
        }
    }
    let (Some(ep), true) = (plan, beta != 0.0 && phase <= degree) else {
        return Ok(());
    };
    let np = phase * phase;
    let mut env = vec![0.0; x.len()];
    for v in env[1..(ENVELOPE_DEGREE.min(degree) + 1).pow(2)].iter_mut() {
        *v = s.normal();
    }
    let mut eta = x.to_vec();
    eta[..np].iter_mut().for_each(|v| *v = 0.0);
    let z = ep.plan.synthesis(&super::from_vec(degree, &env)?)?;
    let mut h = ep.plan.synthesis(&super::from_vec(degree, &eta)?)?;
    let wsum: f64 = ep.weights.iter().sum();
    let mu = z
        .values
        .iter()
        .zip(&ep.weights)
        .map(|(r, w)| r * w)
        .sum::<f64>()
        / wsum;
    let sd = (z
        .values
        .iter()
        .zip(&ep.weights)
        .map(|(r, w)| (r - mu).powi(2) * w)
        .sum::<f64>()
        / wsum)
        .sqrt()
        .max(1e-12);
    for (hv, r) in h.values.iter_mut().zip(&z.values) {
        *hv *= (beta * (r - mu) / sd).exp();
    }
    let hc = super::to_vec(&ep.plan.analysis(&h)?);
    for (k, n) in (phase..=degree).enumerate() {
        let src = &hc[n * n..(n + 1) * (n + 1)];
        let norm = src.iter().map(|d| d * d).sum::<f64>().sqrt();
        if !(norm > 1e-300) {
            continue; // keep the isotropic block
        }
        for (d, v) in x[n * n..(n + 1) * (n + 1)].iter_mut().zip(src) {
            *d = v * amp[k] / norm;
        }
    }
    Ok(())
}

/// Block norms √S_n of `v` for n = from…degree.
fn block_norms(v: &[f64], from: usize, degree: usize) -> Vec<f64> {
    (from..=degree)
        .map(|n| {
            v[n * n..(n + 1) * (n + 1)]
                .iter()
                .map(|c| c * c)
                .sum::<f64>()
                .sqrt()
        })
        .collect()
}

/// Mean change of sphericity when the roughness (n ≥ `phase`) of the particles `x` is replaced
/// by [`roughness`] with the same spectrum and envelope β (common random numbers: stream i for
/// particle i). Particles that stop being star-shaped are left out.
fn sphericity_shift(
    x: &[Vec<f64>],
    psi: &[f64],
    degree: usize,
    phase: usize,
    beta: f64,
    measurer: &GridMeasurer,
    plan: &EnvelopePlan,
) -> f64 {
    let d: Vec<f64> = x
        .par_iter()
        .enumerate()
        .filter_map(|(i, v)| {
            let mut y = v.clone();
            let amp = block_norms(v, phase, degree);
            let mut s = Stream::new(0x5eed_e4e1, i as u64);
            roughness(&mut y, degree, phase, &amp, beta, Some(plan), &mut s).ok()?;
            let c = super::from_vec(degree, &y).ok()?;
            let p = describe(measurer, &c).ok()?.get("sphericity")?;
            Some(p - psi[i])
        })
        .collect();
    if d.is_empty() {
        f64::NAN
    } else {
        d.iter().sum::<f64>() / d.len() as f64
    }
}

/// β ∈ [0, 3] at which replacing the real roughness keeps the mean sphericity (bisection;
/// the shift grows with β on that interval for the populations measured).
fn calibrate_envelope(x: &[Vec<f64>], degree: usize, phase: usize) -> Result<f64, StatsError> {
    if phase > degree {
        return Ok(0.0);
    }
    let measurer = GridMeasurer::new(degree)?;
    let plan = EnvelopePlan::new(degree)?;
    let psi: Vec<f64> = x
        .par_iter()
        .map(|v| {
            let c = super::from_vec(degree, v)?;
            describe(&measurer, &c)?
                .get("sphericity")
                .ok_or_else(|| StatsError::Invalid("no sphericity".into()))
        })
        .collect::<Result<_, _>>()?;
    let f = |b: f64| sphericity_shift(x, &psi, degree, phase, b, &measurer, &plan);
    let (mut lo, mut hi) = (0.0, 3.0);
    if f(lo) >= 0.0 {
        return Ok(0.0);
    }
    if f(hi) <= 0.0 {
        return Ok(hi);
    }
    for _ in 0..9 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// Copula variables of one coefficient vector: low-degree coefficients, then ln S_n.
fn variables(v: &[f64], degree: usize, split: usize, phase: usize) -> Vec<f64> {
    let mut out = v[..phase * phase].to_vec();
    for n in split..=degree {
        let s: f64 = v[n * n..(n + 1) * (n + 1)].iter().map(|c| c * c).sum();
        out.push(s.max(1e-300).ln());
    }
    out
}

/// Options of [`CopulaModel::fit`].
#[derive(Debug, Clone, Copy)]
pub struct CopulaOptions {
    pub split_degree: usize,
    pub phase_degree: usize,
    /// β of the roughness envelope; `None`: calibrated on the population.
    pub envelope: Option<f64>,
}

impl CopulaModel {
    /// Fit to normalised coefficient vectors `x`; `log_radius` (one per particle) makes the size a
    /// copula variable.
    pub fn fit(
        x: &[Vec<f64>],
        log_radius: Option<&[f64]>,
        o: CopulaOptions,
    ) -> Result<Self, StatsError> {
        let p = x[0].len();
        let degree = ((p as f64).sqrt().round() as usize).saturating_sub(1);
        if o.split_degree > o.phase_degree {
            return Err(StatsError::Invalid(format!(
                "split degree {} is above the phase degree {}",
                o.split_degree, o.phase_degree
            )));
        }
        let split = o.split_degree.min(degree + 1);
        let phase = o.phase_degree.min(degree + 1);
        let mut vars: Vec<Vec<f64>> = x
            .iter()
            .map(|v| variables(v, degree, split, phase))
            .collect();
        if let Some(lr) = log_radius {
            if lr.len() != x.len() {
                return Err(StatsError::Invalid(format!(
                    "{} sizes for {} particles",
                    lr.len(),
                    x.len()
                )));
            }
            for (v, r) in vars.iter_mut().zip(lr) {
                v.push(*r);
            }
        }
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
        let envelope = match o.envelope {
            Some(b) if b.is_finite() => b,
            Some(b) => {
                return Err(StatsError::Invalid(format!(
                    "roughness envelope {b} is not finite"
                )));
            }
            None => calibrate_envelope(x, degree, phase)?,
        };
        Ok(CopulaModel {
            degree,
            split_degree: split,
            phase_degree: phase,
            marginals,
            copula_cholesky,
            envelope,
            size_variable: log_radius.is_some(),
        })
    }

    pub fn validate(&self) -> Result<(), String> {
        let (degree, split, phase) = (self.degree, self.split_degree, self.phase_degree);
        if split > phase || phase > degree + 1 {
            return Err(format!(
                "need split degree {split} ≤ phase degree {phase} ≤ degree {degree} + 1"
            ));
        }
        let q = phase * phase + (degree + 1 - split) + self.size_variable as usize;
        if self.marginals.len() != q
            || self.copula_cholesky.len() != q
            || self
                .copula_cholesky
                .iter()
                .enumerate()
                .any(|(r, row)| row.len() != r + 1)
        {
            return Err(format!(
                "copula arrays have inconsistent lengths (want {q} variables)"
            ));
        }
        for (c, s) in self.marginals.iter().enumerate() {
            super::Marginal::Empirical { sorted: s.clone() }
                .check()
                .map_err(|e| format!("copula marginal {c}: {e}"))?;
        }
        if self
            .copula_cholesky
            .iter()
            .flatten()
            .any(|v| !v.is_finite())
            || !self.envelope.is_finite()
        {
            return Err("non-finite copula correlation or envelope".into());
        }
        Ok(())
    }

    /// One draw: the normalised coefficient vector and, with `size_variable`, ln R_eq.
    pub fn draw(
        &self,
        plan: Option<&EnvelopePlan>,
        s: &mut Stream,
    ) -> Result<(Vec<f64>, Option<f64>), StatsError> {
        let q = self.marginals.len();
        let w: Vec<f64> = (0..q).map(|_| s.normal()).collect();
        let v: Vec<f64> = (0..q)
            .map(|r| {
                let z: f64 = self.copula_cholesky[r]
                    .iter()
                    .zip(&w)
                    .map(|(l, w)| l * w)
                    .sum();
                empirical_quantile(&self.marginals[r], norm_cdf(z))
            })
            .collect();
        let (degree, split, phase) = (self.degree, self.split_degree, self.phase_degree);
        let np = phase * phase;
        let mut x = vec![0.0; (degree + 1) * (degree + 1)];
        x[..np].copy_from_slice(&v[..np]);
        let amp: Vec<f64> = (split..=degree)
            .map(|n| v[np + n - split].exp().sqrt())
            .collect();
        for n in split..phase.min(degree + 1) {
            let blk = &mut x[n * n..(n + 1) * (n + 1)];
            let norm = blk.iter().map(|d| d * d).sum::<f64>().sqrt().max(1e-300);
            for d in blk.iter_mut() {
                *d *= amp[n - split] / norm;
            }
        }
        roughness(
            &mut x,
            degree,
            phase,
            &amp[phase - split..],
            self.envelope,
            plan,
            s,
        )?;
        let size = self.size_variable.then(|| v[q - 1]);
        Ok((x, size))
    }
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
