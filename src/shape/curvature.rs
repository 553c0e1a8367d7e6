//! ∫K dA of a star-shaped expansion by adaptive quadrature — the Gauss–Bonnet check
//! (4π for every closed star-shaped surface).
//!
//! The integrand K |X_θ × X_φ| is smooth but, on thin or rough particles, concentrated in
//! narrow bands (the rim of a flat ellipsoid) or spots; uniform Gauss–Legendre grids then need
//! thousands of rings. Here θ ∈ [0, π] is integrated by adaptive Gauss–Kronrod (7/15 points,
//! bisecting the interval of largest error estimate), and each ring
//! F(θ) = ∫₀^{2π} K |X_θ × X_φ| dφ by the trapezoid rule (spectrally accurate for periodic
//! integrands), doubling the number of longitudes until two estimates agree. Gauss–Kronrod
//! nodes and weights are the standard ones (Piessens et al., QUADPACK, 1983).

use super::surface_grid::{RingFourier, Tables, ring_sums};
use crate::math::ShCoeffs;
use crate::math::grid::good_fft_size;
use std::collections::HashMap;
use std::f64::consts::PI;

/// Kronrod abscissae on [−1, 1] (non-negative half, descending; the last is 0).
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
/// Kronrod weights for `XGK`.
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_18,
    0.140_653_259_715_525_92,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_83,
];
/// Gauss weights for the odd-indexed `XGK` (1, 3, 5, 7).
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// Result of [`gauss_curvature_integral`].
#[derive(Debug, Clone, Copy)]
pub struct CurvatureIntegral {
    /// ∫K dA.
    pub value: f64,
    /// Sum of the interval error estimates (see `gk15`) plus the ring (φ) estimates.
    pub error_estimate: f64,
    /// Rings evaluated.
    pub rings: usize,
    /// Largest number of longitudes any ring needed.
    pub max_nlon: usize,
}

struct RingIntegrator<'a> {
    c: &'a ShCoeffs,
    rf: RingFourier,
    tables: HashMap<usize, Tables>,
    nlon0: usize,
    max_nlon: usize,
    used_nlon: usize,
    rings: usize,
    /// |F(2n) − F(n)| of the last ring.
    last_phi_error: f64,
}

impl RingIntegrator<'_> {
    /// F(θ) and whether its φ-integral converged to `tol` within `max_nlon` longitudes.
    fn ring(&mut self, theta: f64, tol: f64) -> (f64, bool) {
        let (st, ct) = theta.sin_cos();
        self.rf.compute(self.c, ct, st, true);
        self.rings += 1;
        let l = self.c.degree();
        let mut n = self.nlon0;
        let mut prev: Option<f64> = None;
        loop {
            let tabs = self.tables.entry(n).or_insert_with(|| Tables::new(n, l));
            let s = ring_sums(&self.rf.fm, tabs, ct, st, None);
            // sums[11] = Σ_j K |X_θ × X_φ| over the ring's nodes
            let f = s.sums[11] * 2.0 * PI / n as f64;
            if let Some(p) = prev {
                let d = (f - p).abs();
                if d <= tol || 2 * n > self.max_nlon {
                    self.used_nlon = self.used_nlon.max(n);
                    self.last_phi_error = d;
                    return (f, d <= tol);
                }
            }
            prev = Some(f);
            n *= 2;
        }
    }

    /// Gauss–Kronrod 7/15 on [a, b]: (K15, error estimate, error of the φ-integrals weighted
    /// as in the rule, φ converged everywhere). The
    /// estimate is QUADPACK's: with E = |K15 − G7| and R = ∫|f − K15/(b − a)| (by K15),
    /// R·min(1, (200 E/R)^{3/2}) — |K15 − G7| alone measures G7's error, far above K15's.
    fn gk15(&mut self, a: f64, b: f64, ring_tol: f64) -> (f64, f64, f64, bool) {
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        let (mut k, mut g) = (0.0, 0.0);
        let mut ok = true;
        let mut vals = [(0.0, 0.0); 15];
        let mut nv = 0;
        let mut phi_err = 0.0;
        for (i, (&x, &w)) in XGK.iter().zip(&WGK).enumerate() {
            let pts: &[f64] = if x == 0.0 { &[0.0] } else { &[-x, x] };
            for &t in pts {
                let (f, conv) = self.ring(mid + half * t, ring_tol);
                ok &= conv;
                k += w * f;
                phi_err += w * half * self.last_phi_error;
                if i % 2 == 1 {
                    g += WG[i / 2] * f;
                }
                vals[nv] = (w, f);
                nv += 1;
            }
        }
        let mean = 0.5 * k;
        let resasc: f64 = vals[..nv]
            .iter()
            .map(|(w, f)| w * (f - mean).abs())
            .sum::<f64>()
            * half;
        let mut err = ((k - g) * half).abs();
        if resasc > 0.0 && err > 0.0 {
            err = resasc * (200.0 * err / resasc).powf(1.5).min(1.0);
        }
        (k * half, err, phi_err, ok)
    }
}

/// ∫K dA of `c` (which must be positive everywhere: certify first) to absolute accuracy
/// `abs_tol` (estimated), with at most `max_intervals` θ-intervals and `max_nlon` longitudes
/// per ring. Returns the estimate and whether the tolerance was reached.
pub fn gauss_curvature_integral(
    c: &ShCoeffs,
    abs_tol: f64,
    max_intervals: usize,
    max_nlon: usize,
) -> (CurvatureIntegral, bool) {
    let l = c.degree();
    let nlon0 = good_fft_size((4 * l + 8).max(32));
    let mut ri = RingIntegrator {
        c,
        rf: RingFourier::new(l),
        tables: HashMap::new(),
        nlon0,
        max_nlon: max_nlon.max(2 * nlon0),
        used_nlon: 0,
        rings: 0,
        last_phi_error: 0.0,
    };
    // rings are integrated to a small share of the budget (per unit θ-length)
    let ring_tol = 0.01 * abs_tol / PI;
    let n0 = (l / 2).clamp(4, 64);
    // (a, b, value, error estimate, weighted φ error)
    let mut intervals: Vec<(f64, f64, f64, f64, f64)> = Vec::new();
    let mut phi_ok = true;
    for i in 0..n0 {
        let (a, b) = (PI * i as f64 / n0 as f64, PI * (i + 1) as f64 / n0 as f64);
        let (v, e, pe, ok) = ri.gk15(a, b, ring_tol);
        phi_ok &= ok;
        intervals.push((a, b, v, e, pe));
    }
    loop {
        let err: f64 = intervals.iter().map(|x| x.3 + x.4).sum();
        if err <= abs_tol || intervals.len() >= max_intervals || !phi_ok {
            if std::env::var("SHAPE_DEBUG").is_ok() {
                let e: f64 = intervals.iter().map(|x| x.3).sum();
                let pe: f64 = intervals.iter().map(|x| x.4).sum();
                eprintln!(
                    "curvature: {} intervals, {} rings, nlon ≤ {}, err {e:e} + φ {pe:e}",
                    intervals.len(),
                    ri.rings,
                    ri.used_nlon
                );
            }
            let value = intervals.iter().map(|x| x.2).sum();
            return (
                CurvatureIntegral {
                    value,
                    error_estimate: err,
                    rings: ri.rings,
                    max_nlon: ri.used_nlon,
                },
                err <= abs_tol && phi_ok,
            );
        }
        // bisect the interval with the largest error
        let (iw, _) = intervals
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.3.total_cmp(&y.1.3))
            .expect("at least one interval");
        let (a, b, _, _, _) = intervals.swap_remove(iw);
        let m = 0.5 * (a + b);
        for (lo, hi) in [(a, m), (m, b)] {
            let (v, e, pe, ok) = ri.gk15(lo, hi, ring_tol);
            phi_ok &= ok;
            intervals.push((lo, hi, v, e, pe));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::analytic::ellipsoid_coeffs;

    /// Sphere: ∫K dA = 4π exactly; an ellipsoid expansion likewise (any closed star-shaped
    /// surface), here a thin one whose curvature sits in a narrow rim band.
    #[test]
    fn gauss_bonnet_on_sphere_and_flat_ellipsoid() {
        let mut s = ShCoeffs::zeros(4);
        s.set(0, 0, 2.0 * (std::f64::consts::PI).sqrt() * 3.0)
            .unwrap();
        let (ci, ok) = gauss_curvature_integral(&s, 1e-10, 400, 1 << 14);
        assert!(ok);
        assert!((ci.value / (4.0 * PI) - 1.0).abs() < 1e-12, "{}", ci.value);
        let e = ellipsoid_coeffs(16, 10.0, 10.0, 2.0).unwrap();
        let (ci, ok) = gauss_curvature_integral(&e, 1e-9, 4000, 1 << 14);
        assert!(ok, "{ci:?}");
        assert!((ci.value / (4.0 * PI) - 1.0).abs() < 1e-8, "{ci:?}");
    }
}
