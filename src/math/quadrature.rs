//! Gauss–Legendre quadrature on [−1, 1], computed in the polar angle θ so that sin θ keeps full
//! relative accuracy near the poles.
//!
//! Nodes: Newton iteration on P_n(cos θ) in the variable θ, started from Tricomi's asymptotic
//! guess θ_k ≈ π(4k − 1)/(4n + 2) (Tricomi 1950; Abramowitz & Stegun 22.16.6); weights
//! w_k = 2 sin²θ_k / (n P_{n−1}(cos θ_k))². O(n²) work, done once by a planner.

// Recurrence and node loops index several arrays by the same counter.
#![allow(clippy::needless_range_loop)]

use super::double_double::Dd;
use std::f64::consts::PI;

/// Nodes per group of the double-double recurrences.
const DD_GROUP: usize = 4;

/// P_n(x_g) and P_{n−1}(x_g) in double-double for a group of nodes x_g; `inv[k]` = 1/(k + 1)
/// in double-double (k < n).
#[inline(always)]
fn legendre_pairs_dd(n: usize, x: &[Dd; DD_GROUP], inv: &[Dd]) -> ([Dd; DD_GROUP], [Dd; DD_GROUP]) {
    let mut p0 = [Dd(1.0, 0.0); DD_GROUP];
    let mut p1 = *x;
    for k in 1..n {
        let kf = k as f64;
        for g in 0..DD_GROUP {
            let t = x[g]
                .mul(p1[g])
                .mul_f(2.0 * kf + 1.0)
                .add(p0[g].mul_f(kf).neg());
            p0[g] = p1[g];
            p1[g] = t.mul(inv[k]);
        }
    }
    (p1, p0)
}

/// Nodes ordered from the north pole (θ small, x = cos θ near +1) to the south pole.
#[derive(Debug, Clone)]
pub struct GaussLegendre {
    /// θ_k in (0, π), increasing.
    pub theta: Vec<f64>,
    /// cos θ_k, decreasing.
    pub cos_theta: Vec<f64>,
    /// sin θ_k, accurate to full relative precision.
    pub sin_theta: Vec<f64>,
    /// Weights, Σ w = 2.
    pub weights: Vec<f64>,
}

/// P_n(x) and P_{n−1}(x) by the three-term recurrence; `inv[k]` = 1/(k + 1).
#[inline(always)]
fn legendre_pair(n: usize, x: f64, inv: &[Dd]) -> (f64, f64) {
    let mut p0 = 1.0;
    let mut p1 = x;
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 1..n {
        let kf = k as f64;
        let p2 = ((2.0 * kf + 1.0) * x * p1 - kf * p0) * inv[k].0;
        p0 = p1;
        p1 = p2;
    }
    (p1, p0)
}

impl GaussLegendre {
    /// `n ≥ 1` points; exact for polynomials of degree ≤ 2n − 1. The double-double steps run
    /// on the hardware fused multiply-add where the CPU has one (the same correctly rounded
    /// operation as libm's `fma`, so the nodes do not depend on the CPU).
    pub fn new(n: usize) -> Self {
        assert!(n >= 1, "Gauss–Legendre needs at least one node");
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "fma")]
            fn with_fma(n: usize) -> GaussLegendre {
                GaussLegendre::build(n)
            }
            if std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU was checked for FMA at run time.
                return unsafe { with_fma(n) };
            }
        }
        Self::build(n)
    }

    #[inline(always)]
    fn build(n: usize) -> Self {
        let mut theta = vec![0.0; n];
        let mut weights = vec![0.0; n];
        let mut sin_theta = vec![0.0; n];
        let mut cos_theta = vec![0.0; n];
        let nf = n as f64;
        let half = n.div_ceil(2);
        let inv: Vec<Dd> = (0..n).map(|k| Dd(1.0, 0.0).div_f(k as f64 + 1.0)).collect();
        let mut t_node = vec![0.0; half];
        for k in 0..half {
            // k-th node from the north pole.
            let mut t = PI * (4.0 * (k as f64 + 1.0) - 1.0) / (4.0 * nf + 2.0);
            // Tricomi's second-order correction in x, carried to θ.
            let x0 = (1.0 - (nf - 1.0) / (8.0 * nf * nf * nf)) * t.cos();
            t = x0.clamp(-1.0, 1.0).acos();
            for it in 0..100 {
                let (x, s) = (t.cos(), t.sin());
                let (p, q) = legendre_pair(n, x, &inv);
                // d/dθ P_n(cos θ) = n (x P_n − P_{n−1}) / sin θ
                let dp = nf * (x * p - q) / s;
                let dt = p / dp;
                t -= dt;
                if dt.abs() <= 1e-15 * t && it > 0 {
                    break;
                }
            }
            t_node[k] = t;
        }
        // A final Newton step in x = cos θ in double-double, with 1 − x² formed as
        // (1 − x)(1 + x): node and weight then carry ~1e-16 relative error even next to the
        // poles, where P_{n−1}(x_k) is sensitive to the node (relative error ×n). One step
        // suffices: from the double-precision node (error ~1e-16) Newton's quadratic
        // convergence leaves ~1e-30, far below what the rounded node and weight can show.
        // Nodes run [`DD_GROUP`] at a time: their recurrences are independent chains that the
        // CPU overlaps (one alone is bound by the latency of the double-double steps).
        let one = Dd(1.0, 0.0);
        for k0 in (0..half).step_by(DD_GROUP) {
            let mut x = [Dd(0.0, 0.0); DD_GROUP];
            for (g, xg) in x.iter_mut().enumerate() {
                *xg = Dd(t_node[(k0 + g).min(half - 1)].cos(), 0.0);
            }
            let (p, q) = legendre_pairs_dd(n, &x, &inv);
            for g in 0..DD_GROUP {
                let xg = x[g];
                let omx2 = one.add(xg.neg()).mul(one.add(xg));
                // P'_n(x) = n (x P_n − P_{n−1}) / (x² − 1)
                let dp = nf * (xg.0 * p[g].0 - q[g].0) / (-omx2.0);
                x[g] = xg.add(Dd(-p[g].0 / dp, 0.0));
            }
            let (_, q) = legendre_pairs_dd(n, &x, &inv);
            for g in 0..DD_GROUP.min(half - k0) {
                let k = k0 + g;
                let omx = one.add(x[g].neg());
                let s2 = omx.mul(one.add(x[g])).0;
                let s = s2.sqrt();
                let c = x[g].0;
                let t = s.atan2(c);
                let w = 2.0 * s2 / (nf * nf * q[g].0 * q[g].0);
                theta[k] = t;
                weights[k] = w;
                theta[n - 1 - k] = PI - t;
                weights[n - 1 - k] = w;
                sin_theta[k] = s;
                sin_theta[n - 1 - k] = s;
                cos_theta[k] = c;
                cos_theta[n - 1 - k] = -c;
            }
        }
        if n % 2 == 1 {
            let k = n / 2;
            theta[k] = PI / 2.0;
            sin_theta[k] = 1.0;
            cos_theta[k] = 0.0;
        }
        GaussLegendre {
            theta,
            cos_theta,
            sin_theta,
            weights,
        }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.theta.len()
    }

    /// True for a rule with no nodes (never built by [`GaussLegendre::new`]).
    pub fn is_empty(&self) -> bool {
        self.theta.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_polynomials_exactly() {
        for n in [1usize, 2, 3, 10, 33, 200] {
            let gl = GaussLegendre::new(n);
            let sw: f64 = gl.weights.iter().sum();
            assert!((sw - 2.0).abs() < 1e-14, "n={n} sum w={sw}");
            for deg in 0..(2 * n).min(40) {
                let exact = if deg % 2 == 1 {
                    0.0
                } else {
                    2.0 / (deg as f64 + 1.0)
                };
                let q: f64 = gl
                    .cos_theta
                    .iter()
                    .zip(&gl.weights)
                    .map(|(x, w)| w * x.powi(deg as i32))
                    .sum();
                assert!(
                    (q - exact).abs() < 1e-13,
                    "n={n} deg={deg} q={q} exact={exact}"
                );
            }
        }
    }

    #[test]
    fn symmetric_and_pole_accurate() {
        let gl = GaussLegendre::new(2001);
        for k in 0..gl.len() {
            let j = gl.len() - 1 - k;
            assert_eq!(gl.weights[k], gl.weights[j]);
            assert_eq!(gl.sin_theta[k], gl.sin_theta[j]);
        }
        // sin θ near the pole equals θ to relative accuracy for tiny θ.
        let t = gl.theta[0];
        assert!(((gl.sin_theta[0] - t) / t - (-t * t / 6.0)).abs() < 1e-12);
        let sw: f64 = gl.weights.iter().sum();
        assert!((sw - 2.0).abs() < 1e-13);
    }
}
