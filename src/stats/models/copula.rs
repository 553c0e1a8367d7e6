//! Gaussian copula with empirical marginals: the translation model x = F⁻¹(Φ(G)), G Gaussian, of
//! Grigoriu, Garboczi & Kafali (2006, *Powder Technology* 166:123).
//!
//! Variables (all coupled by the correlation of their normal scores):
//! * the coefficients of degree n < `phase_degree` (the form of the pose-aligned particle);
//! * ln S_n for every degree n ≥ `split_degree` (that particle's roughness spectrum);
//! * optionally ln(elongation), ln(flatness) (each draw is stretched to them);
//! * optionally the roughness bands ln(Σ_band S_n / S_0) (each drawn band of ln S_n is rescaled
//!   to its drawn total, so the band descriptors follow the source's marginals);
//! * optionally ln R_eq (the size), so that size and shape are drawn jointly.
//!
//! A draw keeps the coefficients of n < `split_degree`; for `split_degree` ≤ n < `phase_degree`
//! it keeps the direction of each degree block and rescales it to the drawn √S_n. From
//! `phase_degree` on the phases are not modelled one by one: the roughness is an isotropic
//! Gaussian field η (each degree block a uniform direction in ℝ^{2n+1}) **modulated by a random
//! envelope**, h(u) = η(u) · exp(β_r z_r(u) + β_l z_l(u) + β_s z_s(u)), z_r an isotropic Gaussian
//! field of degrees 1…4, z_l = u_x² and z_s = u_z² (x the long, z the short principal axis), all
//! standardised over the sphere (area weights); each degree block of h is rescaled to the drawn
//! √S_n, so the spectrum is exactly the drawn one. Why: for the same power, roughness spread evenly over the sphere has more area
//! than real roughness, which is patchy (the area integrand √(r² + |∇r|²) is concave in
//! |∇r|²), so with isotropic phases the samples are less spherical than their source; and where
//! the roughness sits relative to the principal axes moves the extents L, W, T. (β_r, β_l, β_s)
//! are fitted so that real particles whose roughness is replaced this way keep their mean
//! sphericity, elongation and flatness. β = 0 gives isotropic phases.

use super::{empirical_quantile, norm_cdf, norm_inv};
use crate::math::{GlGeometry, ShtPlan};
use crate::stats::StatsError;
use crate::stats::descriptors::{GridMeasurer, describe, quad_weights};
use crate::stats::rng::Stream;
use nalgebra::{DMatrix, Matrix3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The Gaussian-copula model (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CopulaModel {
    /// Degree N of the modelled particles.
    pub degree: usize,
    /// Degrees from this one on have their power set by the modelled ln S_n.
    pub split_degree: usize,
    /// Degrees below this are modelled coefficient by coefficient (their phases are kept);
    /// from it on, the roughness is an isotropic field modulated by a random envelope.
    pub phase_degree: usize,
    /// Empirical marginal (sorted values) of every copula variable: the (phase_degree)²
    /// low-degree coefficients in vector layout, then ln S_n for n = split_degree…degree, then
    /// (if `axis_ratio_variables`) ln(elongation), ln(flatness), then (if `size_variable`) ln R_eq.
    pub marginals: Vec<Vec<f64>>,
    /// Lower Cholesky factor (row k has k + 1 entries) of the normal-score correlation.
    pub copula_cholesky: Vec<Vec<f64>>,
    /// β_random of the roughness envelope (all β 0: isotropic phases).
    #[serde(default)]
    pub envelope: f64,
    /// β_long, β_short of the roughness envelope: weights of the standardised u_x² and u_z²
    /// (x the long, z the short principal axis).
    #[serde(default)]
    pub envelope_axes: [f64; 2],
    /// When β was calibrated: the mean sphericity, elongation and flatness shifts of the
    /// regenerated real particles that remained, in standard errors of the source means.
    #[serde(default)]
    pub calibration_shift: Option<[f64; 3]>,
    /// When β was calibrated: the mean sphericity offset of [`DRAW_CHECK`] certified draws of the
    /// model itself from the source mean, in standard errors of the source mean, with β_random as
    /// calibrated on the real forms and after the one correction step on the draws (the value
    /// kept is the smaller in magnitude; see [`CopulaModel::fit`]). Absent without the check.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub draw_shift: Option<[f64; 2]>,
    /// The last copula variable is ln R_eq (size drawn jointly with the shape).
    #[serde(default)]
    pub size_variable: bool,
    /// ln(elongation) and ln(flatness) of the particle are copula variables (after ln S_n,
    /// before ln R_eq): each draw is stretched along its own principal axes to the drawn ratios.
    #[serde(default)]
    pub axis_ratio_variables: bool,
    /// Shrinkage λ applied to the normal-score correlation, R' = (1 − λ) R + λ I.
    #[serde(default)]
    pub correlation_shrinkage: f64,
    /// The roughness bands ln(Σ_band S_n / S_0) of [`band_ranges`] are copula variables (after
    /// the axis ratios, before ln R_eq): the drawn ln S_n of each band are rescaled together to
    /// the drawn band total.
    #[serde(default)]
    pub band_variables: bool,
}

/// Octave bands of [`crate::stats::descriptors::power_bands`] that lie wholly in the modelled
/// spectrum (lower end ≥ `split`), cut at `degree`. (Rescaling the band of degrees 3–4 too, in
/// the form coefficients, reproduces that band but moves the samples' sphericity away from the
/// source's.)
pub fn band_ranges(degree: usize, split: usize) -> Vec<(usize, usize)> {
    crate::stats::descriptors::power_bands(degree)
        .into_iter()
        .filter(|b| b.0 >= split.max(KEEP_POWER_FROM))
        .map(|(lo, hi)| (lo, hi.min(degree)))
        .collect()
}

/// Grid work of a copula draw (roughness envelope, axis-ratio stretch), planned once per
/// sampling run.
pub struct EnvelopePlan {
    /// Degree N on a grid of band limit N + 2·[`ENVELOPE_DEGREE`].
    plan: ShtPlan,
    /// The random field's plan (degree [`ENVELOPE_DEGREE`]) on the same grid.
    plan_env: ShtPlan,
    weights: Vec<f64>,
    /// Degree N on the Gauss–Legendre grid of band limit N, for the axis-ratio stretch.
    stretch_plan: ShtPlan,
    /// Directions of the nodes of `stretch_plan`'s grid.
    stretch_dirs: Vec<[f64; 3]>,
    /// (u_x² − 1/3) and (u_z² − 1/3) at the grid nodes, standardised over the sphere.
    axes: [Vec<f64>; 2],
    /// Principal axes and extents of a draw, as the descriptors measure them.
    measurer: GridMeasurer,
}

impl EnvelopePlan {
    /// Plan the grids for draws of degree `degree`.
    pub fn new(degree: usize) -> Result<Self, StatsError> {
        // h = η·exp(βz) is not band-limited; its projection onto degree N is taken on a grid
        // 2·ENVELOPE_DEGREE above N, which resolves the product's leading terms.
        let geom = Arc::new(GlGeometry::for_band_limit(
            degree.max(1) + 2 * ENVELOPE_DEGREE,
        ));
        let weights = quad_weights(&geom);
        let mut ux = Vec::with_capacity(weights.len());
        let mut uz = Vec::with_capacity(weights.len());
        for i in 0..geom.nlat() {
            for j in 0..geom.nlon {
                let u = geom.direction(i, j);
                ux.push(u[0] * u[0]);
                uz.push(u[2] * u[2]);
            }
        }
        let sgeom = Arc::new(GlGeometry::for_band_limit(degree.max(1)));
        let mut stretch_dirs = Vec::with_capacity(sgeom.nlat() * sgeom.nlon);
        for i in 0..sgeom.nlat() {
            for j in 0..sgeom.nlon {
                stretch_dirs.push(sgeom.direction(i, j));
            }
        }
        let std = |v: Vec<f64>| {
            let (m, s) = weighted_mean_sd(&v, &weights);
            v.iter().map(|x| (x - m) / s).collect::<Vec<f64>>()
        };
        let axes = [std(ux), std(uz)];
        Ok(EnvelopePlan {
            plan_env: ShtPlan::with_geometry(ENVELOPE_DEGREE.min(degree), geom.clone(), 1)?,
            plan: ShtPlan::with_geometry(degree, geom, 1)?,
            weights,
            stretch_plan: ShtPlan::with_geometry(degree, sgeom, 1)?,
            stretch_dirs,
            axes,
            measurer: GridMeasurer::new(degree)?,
        })
    }
}

/// Passes of [`stretch_to_axis_ratios`] per draw. One pass leaves the ratios within ≈ 0.003 of
/// their targets for 10 % stretches (the projection onto degree N and the grid extents move
/// them a little), against a population sd ≈ 0.08; a second pass would halve the sampling
/// speed for no visible gain.
const STRETCH_PASSES: usize = 1;

/// First degree whose power the axis-ratio stretch leaves as drawn.
const KEEP_POWER_FROM: usize = 3;

/// Stretch the particle `x` (vector layout, degree `degree`) along its own principal axes
/// e₁, e₂, e₃ by (1, s₂, s₃) so that its elongation W/L and flatness T/W become `target`.
/// The stretched surface {S r(u) u} is star-shaped about the same origin, with
/// r'(u') = r(v/|v|)/|v|, v = S⁻¹u'; it is projected onto degree N on the Gauss–Legendre
/// grid of band limit N.
/// A draw that is not star-shaped on the measurer's grid is left as it is (the sampler
/// rejects it).
pub fn stretch_to_axis_ratios(
    x: &mut [f64],
    degree: usize,
    target: [f64; 2],
    ep: &EnvelopePlan,
) -> Result<(), StatsError> {
    let c = super::from_vec(degree, x)?;
    let Ok((e, [l, w, t])) = ep.measurer.axes_and_extents(&c) else {
        return Ok(());
    };
    let s2 = target[0] * l / w;
    let s3 = s2 * target[1] * w / t;
    if !(s2.is_finite() && s3.is_finite() && s2 > 0.0 && s3 > 0.0) {
        return Ok(());
    }
    let inv = [1.0, 1.0 / s2, 1.0 / s3];
    let mut scale = Vec::with_capacity(ep.stretch_dirs.len());
    let pulled: Vec<[f64; 3]> = ep
        .stretch_dirs
        .iter()
        .map(|u| {
            let mut v = [0.0; 3];
            for k in 0..3 {
                let p = inv[k] * (e[k][0] * u[0] + e[k][1] * u[1] + e[k][2] * u[2]);
                for (j, vj) in v.iter_mut().enumerate() {
                    *vj += p * e[k][j];
                }
            }
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            scale.push(1.0 / n);
            [v[0] / n, v[1] / n, v[2] / n]
        })
        .collect();
    let mut g = crate::math::GlGrid::zeros(ep.stretch_plan.geometry().clone());
    crate::math::eval::PointEvaluator::new(&c).eval_dirs(&pulled, &mut g.values);
    for (gv, sc) in g.values.iter_mut().zip(&scale) {
        *gv *= sc;
    }
    // The vector layout has no b_n^0, so the projection's b_n^0 (round-off) is dropped.
    x.copy_from_slice(&super::to_vec(&ep.stretch_plan.analysis(&g)?));
    Ok(())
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
    beta: [f64; 3],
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
    let (Some(ep), true) = (plan, beta != [0.0; 3] && phase <= degree) else {
        return Ok(());
    };
    let np = phase * phase;
    let ne = ENVELOPE_DEGREE.min(degree);
    let mut env = vec![0.0; (ne + 1) * (ne + 1)];
    for v in env[1..].iter_mut() {
        *v = s.normal();
    }
    let mut eta = x.to_vec();
    eta[..np].iter_mut().for_each(|v| *v = 0.0);
    let zr = ep.plan_env.synthesis(&super::from_vec(ne, &env)?)?;
    let mut h = ep.plan.synthesis(&super::from_vec(degree, &eta)?)?;
    let (mr, sr) = weighted_mean_sd(&zr.values, &ep.weights);
    for (k, hv) in h.values.iter_mut().enumerate() {
        let e =
            beta[0] * (zr.values[k] - mr) / sr + beta[1] * ep.axes[0][k] + beta[2] * ep.axes[1][k];
        *hv *= e.exp();
    }
    let hc = super::to_vec(&ep.plan.analysis(&h)?);
    for (k, n) in (phase..=degree).enumerate() {
        let src = &hc[n * n..(n + 1) * (n + 1)];
        let norm = src.iter().map(|d| d * d).sum::<f64>().sqrt();
        if norm.is_nan() || norm <= 1e-300 {
            continue; // keep the isotropic block
        }
        for (d, v) in x[n * n..(n + 1) * (n + 1)].iter_mut().zip(src) {
            *d = v * amp[k] / norm;
        }
    }
    Ok(())
}

/// Mean and standard deviation (floored at 1e-12) of grid values under quadrature weights.
fn weighted_mean_sd(v: &[f64], w: &[f64]) -> (f64, f64) {
    let ws: f64 = w.iter().sum();
    let mu = v.iter().zip(w).map(|(x, w)| x * w).sum::<f64>() / ws;
    let var = v
        .iter()
        .zip(w)
        .map(|(x, w)| (x - mu).powi(2) * w)
        .sum::<f64>()
        / ws;
    (mu, var.sqrt().max(1e-12))
}

/// Block norms √S_n of the coefficient vector `v` (vector layout) for n = from…degree.
pub fn block_norms(v: &[f64], from: usize, degree: usize) -> Vec<f64> {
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

/// Targets of the envelope calibration.
const TARGETS: [&str; 3] = ["sphericity", "elongation", "flatness"];

/// Mean change of [`TARGETS`] when the roughness (n ≥ `phase`) of the particles `x` is replaced
/// by [`roughness`] with the same spectrum and envelope β (common random numbers: stream i for
/// particle i). Particles that stop being star-shaped are left out.
fn shifts(
    x: &[Vec<f64>],
    real: &[[f64; 3]],
    degree: usize,
    phase: usize,
    beta: [f64; 3],
    measurer: &GridMeasurer,
    plan: &EnvelopePlan,
) -> [f64; 3] {
    let d: Vec<[f64; 3]> = x
        .par_iter()
        .enumerate()
        .filter_map(|(i, v)| {
            let mut y = v.clone();
            let amp = block_norms(v, phase, degree);
            let mut s = Stream::new(0x5eed_e4e1, i as u64);
            roughness(&mut y, degree, phase, &amp, beta, Some(plan), &mut s).ok()?;
            let c = super::from_vec(degree, &y).ok()?;
            let d = describe(measurer, &c).ok()?;
            let mut out = [0.0; 3];
            for (k, t) in TARGETS.iter().enumerate() {
                out[k] = d.get(t)? - real[i][k];
            }
            Some(out)
        })
        .collect();
    let n = d.len().max(1) as f64;
    let mut m = [0.0; 3];
    for (k, mk) in m.iter_mut().enumerate() {
        *mk = d.iter().map(|v| v[k]).sum::<f64>() / n;
    }
    m
}

/// The envelope (β_random, β_long, β_short) at which real particles whose roughness is replaced
/// keep their mean sphericity, elongation and flatness: a Newton step from a finite-difference
/// Jacobian, then Broyden updates, on shifts in standard errors of the source means; the best
/// point evaluated is kept. Returns β, the remaining shifts in standard errors and the last
/// Jacobian's ∂(sphericity shift)/∂β_random (standard errors per unit of β_random).
fn calibrate_envelope(
    x: &[Vec<f64>],
    real: &[[f64; 3]],
    degree: usize,
    phase: usize,
    measurer: &GridMeasurer,
) -> Result<([f64; 3], [f64; 3], f64), StatsError> {
    if phase > degree {
        return Ok(([0.0; 3], [0.0; 3], 0.0));
    }
    let plan = EnvelopePlan::new(degree)?;
    let n = real.len() as f64;
    let mut se = [0.0; 3];
    for (k, sk) in se.iter_mut().enumerate() {
        let m = real.iter().map(|r| r[k]).sum::<f64>() / n;
        let v = real.iter().map(|r| (r[k] - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        *sk = (v / n).sqrt().max(1e-12);
    }
    let g = |b: [f64; 3]| {
        let s = shifts(x, real, degree, phase, b, measurer, &plan);
        Vector3::new(s[0] / se[0], s[1] / se[1], s[2] / se[2])
    };
    let clamp = |b: Vector3<f64>| {
        [
            b[0].clamp(0.0, 3.0),
            b[1].clamp(-3.0, 3.0),
            b[2].clamp(-3.0, 3.0),
        ]
    };
    let mut b = Vector3::new(1.0, 0.0, 0.0);
    let mut gb = g([b[0], b[1], b[2]]);
    let mut best = ([b[0], b[1], b[2]], gb);
    let h = 0.3;
    let mut jac = Matrix3::zeros();
    for c in 0..3 {
        let mut bc = b;
        bc[c] += h;
        let gc = g([bc[0], bc[1], bc[2]]);
        jac.set_column(c, &((gc - gb) / h));
    }
    for _ in 0..5 {
        if gb.norm() < 0.2 {
            break;
        }
        let Some(inv) = jac.try_inverse() else { break };
        let nb = Vector3::from(clamp(b - inv * gb));
        let ng = g([nb[0], nb[1], nb[2]]);
        if ng.norm() < best.1.norm() {
            best = ([nb[0], nb[1], nb[2]], ng);
        }
        let db = nb - b;
        let dd = db.norm_squared();
        if dd > 1e-12 {
            jac += (ng - gb - jac * db) * db.transpose() / dd;
        }
        b = nb;
        gb = ng;
    }
    Ok((best.0, [best.1[0], best.1[1], best.1[2]], jac[(0, 0)]))
}

/// Certified draws of the model used to check the envelope calibration on the model's own
/// samples (common random numbers: stream i for draw i).
pub const DRAW_CHECK: usize = 2000;

/// Mean sphericity of [`DRAW_CHECK`] draws of `m` that pass the sampler's positivity
/// certificate (a rejected draw is redrawn from the same stream, up to 20 times, as the sampler
/// does), minus `target`, in units of `se`.
fn draw_shift(
    m: &CopulaModel,
    plan: &EnvelopePlan,
    measurer: &GridMeasurer,
    cert: &crate::stats::sample::Certifier,
    target: f64,
    se: f64,
) -> Result<f64, StatsError> {
    let psi: Vec<Option<f64>> = (0..DRAW_CHECK as u64)
        .into_par_iter()
        .map(|i| {
            let mut s = Stream::new(0xd2a3_c4ec, i);
            for _ in 0..20 {
                let (x, _) = m.draw(Some(plan), &mut s)?;
                let c = super::from_vec(m.degree, &x)?;
                if x.iter().all(|v| v.is_finite()) && cert.certify(&c).is_ok() {
                    return Ok(describe(measurer, &c)?.get("sphericity"));
                }
            }
            Ok(None)
        })
        .collect::<Result<_, StatsError>>()?;
    let ok: Vec<f64> = psi.into_iter().flatten().collect();
    if ok.is_empty() {
        return Err(StatsError::Invalid(
            "no certified draw in the envelope check".into(),
        ));
    }
    Ok((ok.iter().sum::<f64>() / ok.len() as f64 - target) / se)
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
    /// First degree whose power is a copula variable ln S_n.
    pub split_degree: usize,
    /// First degree whose phases come from the envelope-modulated roughness field.
    pub phase_degree: usize,
    /// (β_random, β_long, β_short) of the roughness envelope; `None`: calibrated on the
    /// population.
    pub envelope: Option<[f64; 3]>,
    /// Make ln(elongation) and ln(flatness) copula variables and stretch every draw to them.
    pub axis_ratios: bool,
    /// Shrinkage λ of the normal-score correlation towards the identity, R' = (1 − λ) R + λ I;
    /// `None`: the Schäfer–Strimmer estimate (2005, *Stat. Appl. Genet. Mol. Biol.* 4:32).
    pub shrinkage: Option<f64>,
    /// Make the roughness bands ln(Σ_band S_n / S_0) copula variables and rescale each drawn
    /// band to them.
    pub band_variables: bool,
    /// Check the calibrated envelope on [`DRAW_CHECK`] certified draws of the model and
    /// correct β_random once (see [`CopulaModel::fit`]).
    pub draw_check: bool,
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
        let measurer = GridMeasurer::new(degree)?;
        // Sphericity, elongation, flatness of every particle (for the envelope calibration and
        // the axis-ratio variables).
        let needs_real = o.axis_ratios || o.envelope.is_none();
        let real: Vec<[f64; 3]> = x
            .par_iter()
            .filter(|_| needs_real)
            .map(|v| {
                let d = describe(&measurer, &super::from_vec(degree, v)?)?;
                let mut out = [0.0; 3];
                for (k, t) in TARGETS.iter().enumerate() {
                    out[k] = d
                        .get(t)
                        .ok_or_else(|| StatsError::Invalid(format!("descriptor {t} missing")))?;
                }
                Ok(out)
            })
            .collect::<Result<_, StatsError>>()?;
        let mut vars: Vec<Vec<f64>> = x
            .iter()
            .map(|v| variables(v, degree, split, phase))
            .collect();
        if o.axis_ratios {
            for (v, r) in vars.iter_mut().zip(&real) {
                v.push(r[1].ln());
                v.push(r[2].ln());
            }
        }
        let bands = if o.band_variables {
            band_ranges(degree, split)
        } else {
            Vec::new()
        };
        for (v, xi) in vars.iter_mut().zip(x) {
            for &(lo, hi) in &bands {
                let s: f64 = xi[lo * lo..(hi + 1) * (hi + 1)].iter().map(|c| c * c).sum();
                v.push((s / (xi[0] * xi[0]).max(1e-300)).max(1e-300).ln());
            }
        }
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
        let lambda = o
            .shrinkage
            .unwrap_or_else(|| shrinkage_intensity(&z))
            .clamp(0.0, 1.0);
        let copula_cholesky = normal_score_cholesky(&z, lambda)?;
        let (envelope, calibration_shift) = match o.envelope {
            Some(b) if b.iter().all(|v| v.is_finite()) => (b, None),
            Some(b) => {
                return Err(StatsError::Invalid(format!(
                    "roughness envelope {b:?} is not finite"
                )));
            }
            None => {
                let (b, s, slope) = calibrate_envelope(x, &real, degree, phase, &measurer)?;
                (b, Some((s, slope)))
            }
        };
        let mut model = CopulaModel {
            degree,
            split_degree: split,
            phase_degree: phase,
            marginals,
            copula_cholesky,
            envelope: envelope[0],
            envelope_axes: [envelope[1], envelope[2]],
            calibration_shift: calibration_shift.map(|c| c.0),
            draw_shift: None,
            size_variable: log_radius.is_some(),
            axis_ratio_variables: o.axis_ratios,
            correlation_shrinkage: lambda,
            band_variables: o.band_variables,
        };
        // Optional (`draw_check`): the calibration above regenerates the roughness of the real
        // forms; the model's own draws (drawn forms and spectra, stretched to drawn axis
        // ratios) still come out less spherical than the source (−0.3 to −0.7 se). Check on
        // DRAW_CHECK certified draws and take one Newton step in β_random with the
        // calibration's slope; keep the better of the two.
        if let Some((_, slope)) = calibration_shift.filter(|_| o.draw_check && phase <= degree) {
            let n = real.len() as f64;
            let m = real.iter().map(|r| r[0]).sum::<f64>() / n;
            let v = real.iter().map(|r| (r[0] - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
            let se = (v / n).sqrt().max(1e-12);
            let plan = EnvelopePlan::new(degree)?;
            let cert = crate::stats::sample::Certifier::new(degree)?;
            let s0 = draw_shift(&model, &plan, &measurer, &cert, m, se)?;
            let b0 = model.envelope;
            let mut s1 = s0;
            if slope > 0.1 && s0.abs() > 0.2 {
                model.envelope = (b0 - s0 / slope).clamp(0.0, 3.0);
                s1 = draw_shift(&model, &plan, &measurer, &cert, m, se)?;
                if s1.abs() >= s0.abs() {
                    model.envelope = b0;
                }
            }
            model.draw_shift = Some([s0, s1]);
        }
        Ok(model)
    }

    /// Consistency of a model read from a file.
    pub fn validate(&self) -> Result<(), String> {
        let (degree, split, phase) = (self.degree, self.split_degree, self.phase_degree);
        if split > phase || phase > degree + 1 {
            return Err(format!(
                "need split degree {split} ≤ phase degree {phase} ≤ degree {degree} + 1"
            ));
        }
        let q = phase * phase
            + (degree + 1 - split)
            + 2 * self.axis_ratio_variables as usize
            + self.bands().len()
            + self.size_variable as usize;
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
            || self.envelope_axes.iter().any(|v| !v.is_finite())
        {
            return Err("non-finite copula correlation or envelope".into());
        }
        Ok(())
    }

    /// The bands that are copula variables (empty without `band_variables`).
    pub fn bands(&self) -> Vec<(usize, usize)> {
        if self.band_variables {
            band_ranges(self.degree, self.split_degree)
        } else {
            Vec::new()
        }
    }

    /// (β_random, β_long, β_short).
    pub fn beta(&self) -> [f64; 3] {
        [self.envelope, self.envelope_axes[0], self.envelope_axes[1]]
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
        let mut amp: Vec<f64> = (split..=degree)
            .map(|n| v[np + n - split].exp().sqrt())
            .collect();
        let kb = np + degree + 1 - split + 2 * self.axis_ratio_variables as usize;
        let s0 = (x[0] * x[0]).max(1e-300);
        for (j, (lo, hi)) in self.bands().into_iter().enumerate() {
            // The drawn √S_n of the band, scaled by one factor to the drawn band total.
            let band = &mut amp[lo - split..=hi - split];
            let have: f64 = band.iter().map(|a| a * a).sum();
            if have > 0.0 {
                let f = (v[kb + j].exp() * s0 / have).sqrt();
                band.iter_mut().for_each(|a| *a *= f);
            }
        }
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
            self.beta(),
            plan,
            s,
        )?;
        if self.axis_ratio_variables {
            let k = np + degree + 1 - split;
            let ep = plan.ok_or_else(|| {
                StatsError::Invalid("copula draw without its grid plan (use Model::drawer)".into())
            })?;
            // The stretch is meant to change the form (degrees ≤ 2 carry the axis ratios); the
            // power of every degree n ≥ 3 relative to S_0 is put back to the drawn one after
            // each pass.
            let keep = block_norms(&x, KEEP_POWER_FROM.min(degree + 1), degree);
            let a00 = x[0];
            for _ in 0..STRETCH_PASSES {
                stretch_to_axis_ratios(&mut x, degree, [v[k].exp(), v[k + 1].exp()], ep)?;
                let f = (x[0] / a00).abs();
                for (n, want) in (KEEP_POWER_FROM..=degree).zip(&keep) {
                    let blk = &mut x[n * n..(n + 1) * (n + 1)];
                    let norm = blk.iter().map(|d| d * d).sum::<f64>().sqrt();
                    if norm > 1e-300 {
                        blk.iter_mut().for_each(|d| *d *= f * want / norm);
                    }
                }
            }
        }
        let size = self.size_variable.then(|| v[q - 1]);
        Ok((x, size))
    }
}

/// Schäfer–Strimmer shrinkage intensity of a correlation matrix towards the identity:
/// λ = Σ_{a≠b} Var(r_ab) / Σ_{a≠b} r_ab², clamped to [0, 1], with the columns of `z`
/// standardised (normal scores: mean 0) and Var(r_ab) = n/(n − 1)³ Σ_k (w_kab − w̄_ab)²,
/// w_kab = z_ka z_kb.
pub fn shrinkage_intensity(z: &DMatrix<f64>) -> f64 {
    let (n, k) = (z.nrows(), z.ncols());
    if n < 3 || k < 2 {
        return 0.0;
    }
    let nf = n as f64;
    let sd: Vec<f64> = (0..k)
        .map(|c| (z.column(c).norm_squared() / (nf - 1.0)).sqrt().max(1e-300))
        .collect();
    let (mut num, mut den) = (0.0, 0.0);
    let mut w = vec![0.0; n];
    for a in 0..k {
        for b in 0..a {
            for (i, wi) in w.iter_mut().enumerate() {
                *wi = z[(i, a)] / sd[a] * z[(i, b)] / sd[b];
            }
            let m = w.iter().sum::<f64>() / nf;
            num += nf / (nf - 1.0).powi(3) * w.iter().map(|v| (v - m).powi(2)).sum::<f64>();
            let r = m * nf / (nf - 1.0);
            den += r * r;
        }
    }
    if den > 0.0 {
        (num / den).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// Cholesky factor of the correlation of the columns of `z` (normal scores), shrunk towards the
/// identity by `lambda` and jittered if still needed.
fn normal_score_cholesky(z: &DMatrix<f64>, lambda: f64) -> Result<Vec<Vec<f64>>, StatsError> {
    let k = z.ncols();
    let mut corr = DMatrix::identity(k, k);
    for a in 0..k {
        for b in 0..a {
            let (ca, cb) = (z.column(a), z.column(b));
            let den = ca.norm() * cb.norm();
            let r = if den > 0.0 { ca.dot(&cb) / den } else { 0.0 };
            corr[(a, b)] = (1.0 - lambda) * r;
            corr[(b, a)] = (1.0 - lambda) * r;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::ShCoeffs;

    #[test]
    fn stretched_sphere_is_the_ellipsoid() {
        let deg = 24;
        let ep = EnvelopePlan::new(deg).unwrap();
        let mut x = super::super::to_vec(&ShCoeffs::sphere(1.0, deg));
        stretch_to_axis_ratios(&mut x, deg, [0.8, 0.75], &ep).unwrap();
        let c = super::super::from_vec(deg, &x).unwrap();
        // Semi-axes 1, 0.8, 0.6: V = 4π/3 · 0.48 (independent of the grid code).
        let v = crate::shape::volume(&c);
        let want = 4.0 / 3.0 * std::f64::consts::PI * 0.8 * 0.6;
        assert!((v / want - 1.0).abs() < 1e-3, "volume {v} vs {want}");
        let d = describe(&ep.measurer, &c).unwrap();
        let (e, f) = (d.get("elongation").unwrap(), d.get("flatness").unwrap());
        assert!((e - 0.8).abs() < 3e-3, "elongation {e}");
        assert!((f - 0.75).abs() < 3e-3, "flatness {f}");
    }
}
