//! Least-squares fit of r(θ, φ) to scattered surface points (point clouds, partial scans).
//!
//! Solved by normal equations that we accumulate ourselves (symmetric upper triangle, blocks of
//! 8 points so that each row of the Gram matrix stays in L1 while it is updated) and a
//! nalgebra Cholesky factorisation. Unknowns are ordered by degree, index n² + n + m with
//! m < 0 standing for the sin coefficient b_n^|m|, so the leading (K+1)² block of the Gram
//! matrix is the Gram matrix of the degree-K fit: one pass over the points serves every
//! candidate degree of the held-out selection.
//!
//! Objective: Σ w_k (r_k − r_SH(θ_k, φ_k))² / Σ w_k + λ Σ_nm (n(n+1))² c_nm², i.e. Tikhonov
//! regularisation by the squared surface Laplacian (it damps rough, high-degree terms where
//! the points leave gaps).

use super::FitError;
use super::sh::{ShCoeffs, tri_index, tri_len};
use crate::math::LegendreTable;
use crate::mesh::V3;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Number of unknowns at degree `n`.
pub const fn n_unknowns(n: usize) -> usize {
    (n + 1) * (n + 1)
}

/// Basis values at one direction in the degree-ordered layout (`table` of degree n, `p` its
/// scratch of [`tri_len`]`(n)` values).
pub fn basis_row(table: &LegendreTable, d: &V3, p: &mut [f64], out: &mut [f64]) {
    crate::math::eval::basis_values(table, [d.x, d.y, d.z], p, out);
}

/// Accumulated normal equations.
#[derive(Debug, Clone)]
pub struct Normal {
    /// Degree of the fit.
    pub n: usize,
    /// Upper triangle, row-major M×M.
    pub g: Vec<f64>,
    /// Right-hand side Aᵀ W r, one entry per unknown.
    pub h: Vec<f64>,
    /// Sum of the point weights.
    pub wsum: f64,
    /// Number of points accumulated.
    pub count: usize,
}

impl Normal {
    /// Empty normal equations for degree `n`.
    pub fn new(n: usize) -> Normal {
        let m = n_unknowns(n);
        Normal {
            n,
            g: vec![0.0; m * m],
            h: vec![0.0; m],
            wsum: 0.0,
            count: 0,
        }
    }

    /// Add points `p` (relative to the centre) with weights.
    pub fn add(&mut self, pts: &[V3], w: &[f64]) {
        const B: usize = 8;
        let m = n_unknowns(self.n);
        let mut rows = vec![0.0; B * m];
        let mut ws = [0.0; B];
        let mut rs = [0.0; B];
        let table = LegendreTable::new(self.n);
        let mut p = vec![0.0; tri_len(self.n)];
        for (chunk, wc) in pts.chunks(B).zip(w.chunks(B)) {
            let k = chunk.len();
            for (t, (q, wq)) in chunk.iter().zip(wc).enumerate() {
                basis_row(&table, q, &mut p, &mut rows[t * m..(t + 1) * m]);
                ws[t] = *wq;
                rs[t] = q.norm();
                self.wsum += wq;
                self.count += 1;
            }
            for i in 0..m {
                let grow = &mut self.g[i * m + i..(i + 1) * m];
                for t in 0..k {
                    let y = &rows[t * m..(t + 1) * m];
                    let a = ws[t] * y[i];
                    if a == 0.0 {
                        continue;
                    }
                    self.h[i] += a * rs[t];
                    for (gj, yj) in grow.iter_mut().zip(&y[i..]) {
                        *gj += a * yj;
                    }
                }
            }
        }
    }

    /// As [`Self::add`], split over the rayon pool (one Gram matrix per task, summed).
    pub fn add_par(&mut self, pts: &[V3], w: &[f64]) {
        use rayon::prelude::*;
        let tasks = rayon::current_num_threads().max(1);
        if tasks == 1 || pts.len() < 4096 {
            return self.add(pts, w);
        }
        let chunk = pts.len().div_ceil(tasks);
        let n = self.n;
        let parts: Vec<Normal> = pts
            .par_chunks(chunk)
            .zip(w.par_chunks(chunk))
            .map(|(p, w)| {
                let mut ne = Normal::new(n);
                ne.add(p, w);
                ne
            })
            .collect();
        for p in &parts {
            *self = self.merged(p);
        }
    }

    /// Sum of two accumulations of the same degree.
    pub fn merged(&self, o: &Normal) -> Normal {
        let mut r = self.clone();
        r.g.iter_mut().zip(&o.g).for_each(|(a, b)| *a += b);
        r.h.iter_mut().zip(&o.h).for_each(|(a, b)| *a += b);
        r.wsum += o.wsum;
        r.count += o.count;
        r
    }

    /// Solve at degree `k ≤ n` with Tikhonov weight `lambda`.
    pub fn solve(&self, k: usize, lambda: f64) -> Result<ShCoeffs, FitError> {
        let mk = n_unknowns(k);
        let m = n_unknowns(self.n);
        if self.count < mk {
            return Err(FitError::LeastSquares(format!(
                "{} points cannot determine the {mk} coefficients of degree {k}; lower --degree",
                self.count
            )));
        }
        let inv = 1.0 / self.wsum;
        let mut a = DMatrix::<f64>::zeros(mk, mk);
        for i in 0..mk {
            for j in i..mk {
                let v = self.g[i * m + j] * inv;
                a[(i, j)] = v;
                a[(j, i)] = v;
            }
            let l = (i as f64).sqrt().floor();
            a[(i, i)] += lambda * (l * (l + 1.0)).powi(2);
        }
        let b = DVector::from_iterator(mk, self.h[..mk].iter().map(|x| x * inv));
        let trace = (0..mk).map(|i| a[(i, i)]).sum::<f64>() / mk as f64;
        let mut ridge = 0.0;
        let x = loop {
            let mut aa = a.clone();
            for i in 0..mk {
                aa[(i, i)] += ridge;
            }
            if let Some(ch) = aa.cholesky() {
                break ch.solve(&b);
            }
            ridge = if ridge == 0.0 {
                1e-12 * trace
            } else {
                ridge * 100.0
            };
            if ridge > 1e-2 * trace {
                return Err(FitError::LeastSquares(format!(
                    "the normal equations of degree {k} are singular (the points do not cover the sphere); add --tikhonov or lower --degree"
                )));
            }
        };
        let mut c = ShCoeffs::zeros(k);
        {
            let (ca, cb) = c.slices_mut();
            for l in 0..=k {
                for mm in 0..=l {
                    ca[tri_index(l, mm)] = x[l * l + l + mm];
                    if mm > 0 {
                        cb[tri_index(l, mm)] = x[l * l + l - mm];
                    }
                }
            }
        }
        debug_assert_eq!(tri_len(k), c.a_slice().len());
        Ok(c)
    }
}

/// Residual statistics of a fit at a set of points.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Residuals {
    /// Root mean square of r_SH − |p| (input units).
    pub rms: f64,
    /// Largest |r_SH − |p||.
    pub max: f64,
    /// Median of |r_SH − |p||: the typical error, insensitive to outliers.
    pub median_abs: f64,
    /// Number of points.
    pub count: usize,
}

/// Radial residuals r_SH − |p| at points `p` (relative to the centre), evaluated with the math
/// core's batched [`crate::math::PointEvaluator`].
pub fn residuals(c: &ShCoeffs, pts: &[V3]) -> Residuals {
    let ev = crate::math::PointEvaluator::new(c);
    let dirs: Vec<[f64; 3]> = pts.iter().map(|p| [p.x, p.y, p.z]).collect();
    let mut r = vec![0.0; pts.len()];
    ev.eval_dirs(&dirs, &mut r);
    let e: Vec<f64> = pts.iter().zip(&r).map(|(p, rs)| rs - p.norm()).collect();
    let s2: f64 = e.iter().map(|x| x * x).sum();
    let mx = e.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    Residuals {
        rms: (s2 / pts.len().max(1) as f64).sqrt(),
        max: mx,
        median_abs: median_abs(&e),
        count: pts.len(),
    }
}

fn median_abs(e: &[f64]) -> f64 {
    if e.is_empty() {
        return 0.0;
    }
    let mut a: Vec<f64> = e.iter().map(|x| x.abs()).collect();
    let k = a.len() / 2;
    *a.select_nth_unstable_by(k, f64::total_cmp).1
}

/// Signed radial residuals at points.
fn signed_residuals(c: &ShCoeffs, pts: &[V3]) -> Vec<f64> {
    let ev = crate::math::PointEvaluator::new(c);
    let dirs: Vec<[f64; 3]> = pts.iter().map(|p| [p.x, p.y, p.z]).collect();
    let mut r = vec![0.0; pts.len()];
    ev.eval_dirs(&dirs, &mut r);
    pts.iter().zip(&r).map(|(p, rs)| rs - p.norm()).collect()
}

/// Iteratively reweighted least squares with Huber weights (c = 1.345 σ, σ = 1.4826 × the median
/// absolute residual): points far from the surface (interior points, second layers, stray
/// samples) get weight c/|e| instead of 1. Starts from `c0`, `iters` re-fits.
pub fn huber_refit(
    pts: &[V3],
    w0: &[f64],
    c0: ShCoeffs,
    lambda: f64,
    iters: usize,
) -> Result<ShCoeffs, FitError> {
    let n = c0.degree();
    let mut c = c0;
    for _ in 0..iters {
        let e = signed_residuals(&c, pts);
        let sigma = 1.4826 * median_abs(&e);
        if sigma <= 0.0 {
            break;
        }
        let k = 1.345 * sigma;
        let w: Vec<f64> = e
            .iter()
            .zip(w0)
            .map(|(ei, wi)| {
                if ei.abs() <= k {
                    *wi
                } else {
                    wi * k / ei.abs()
                }
            })
            .collect();
        let mut ne = Normal::new(n);
        ne.add_par(pts, &w);
        c = ne.solve(n, lambda)?;
    }
    Ok(c)
}

/// Options of [`fit_points`].
#[derive(Debug, Clone)]
pub struct LsqOptions {
    /// Degree (or largest candidate degree when `select` is set).
    pub degree: usize,
    /// Tikhonov weight λ: λ Σ n²(n+1)² c² is added to the weighted mean squared residual (0: none).
    pub tikhonov: f64,
    /// Choose the degree among these by the RMS error on held-out points (every 5th point).
    pub select: Option<Vec<usize>>,
    /// Huber IRLS re-fits after the plain least-squares fit (0: none).
    pub robust_iters: usize,
}

/// Result of [`fit_points`].
#[derive(Debug, Clone)]
pub struct LsqFit {
    /// The fitted coefficients about the origin of the points.
    pub coeffs: ShCoeffs,
    /// Residuals at the fitted points (weighted points, all of them).
    pub residuals: Residuals,
    /// (degree, held-out RMS) for each candidate, when selecting.
    pub heldout: Vec<(usize, f64)>,
}

/// Fit points (relative to the centre) with optional weights.
pub fn fit_points(pts: &[V3], w: Option<&[f64]>, o: &LsqOptions) -> Result<LsqFit, FitError> {
    if pts.iter().any(|p| p.norm() == 0.0) {
        return Err(FitError::PointCloud(
            "a point coincides with the centre; its direction is undefined".into(),
        ));
    }
    let ones;
    let w = match w {
        Some(w) => w,
        None => {
            ones = vec![1.0; pts.len()];
            &ones
        }
    };
    let nmax = o
        .select
        .as_ref()
        .map(|s| s.iter().copied().max().unwrap_or(o.degree))
        .unwrap_or(o.degree);
    crate::shape::options::check_usize("degree", nmax, 0, super::pipeline::MAX_LSQ_DEGREE)?;
    let mut heldout = Vec::new();
    let degree = if let Some(cands) = &o.select {
        let (mut tr_p, mut tr_w, mut te_p) = (Vec::new(), Vec::new(), Vec::new());
        for (i, (p, wi)) in pts.iter().zip(w).enumerate() {
            if i % 5 == 4 {
                te_p.push(*p);
            } else {
                tr_p.push(*p);
                tr_w.push(*wi);
            }
        }
        let mut ne = Normal::new(nmax);
        ne.add_par(&tr_p, &tr_w);
        let mut best = (f64::INFINITY, o.degree);
        for &k in cands {
            if let Ok(c) = ne.solve(k, o.tikhonov) {
                let e = residuals(&c, &te_p).rms;
                heldout.push((k, e));
                if e < best.0 {
                    best = (e, k);
                }
            }
        }
        best.1
    } else {
        o.degree
    };
    let mut ne = Normal::new(degree);
    ne.add_par(pts, w);
    let mut coeffs = ne.solve(degree, o.tikhonov)?;
    if o.robust_iters > 0 {
        coeffs = huber_refit(pts, w, coeffs, o.tikhonov, o.robust_iters)?;
    }
    let residuals = residuals(&coeffs, pts);
    Ok(LsqFit {
        coeffs,
        residuals,
        heldout,
    })
}
