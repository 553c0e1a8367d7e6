//! Planned `f64` tables of the fully normalised associated Legendre functions P̄_n^m(cos θ)
//! (real orthonormal harmonics, ∫Y² dΩ = 1, no Condon–Shortley phase; docs/conventions.md) and
//! their θ-derivatives at one colatitude, for all n ≤ lmax at once: the recurrence coefficients
//! (Holmes & Featherstone 2002) are computed once per degree, each call runs the three-term
//! recurrence. m ≥ 1 runs on Q̄ = P̄ / sin θ, so dP̄/dθ is finite at the poles.
//!
//! Plain `f64`: sectoral seeds underflow below ~1e-308, which only matters far above the degrees
//! shapes and fits use (a few hundred); [`super::sht`] and [`super::legendre`] carry the
//! extended-range versions for high degrees.

use super::coeffs::{tri_index, tri_len};
use super::legendre::{P00, alpha, beta, deriv_e, sectoral_factor};

/// Recurrence coefficients up to degree `lmax`, planned once: P̄_n^m, dP̄_n^m/dθ and
/// Q̄_n^m = P̄_n^m / sin θ at any colatitude, triangular layout [`tri_index`]`(n, m)`.
#[derive(Debug, Clone)]
pub struct LegendreTable {
    lmax: usize,
    alpha: Vec<f64>,
    beta: Vec<f64>,
    e: Vec<f64>,
    /// P00 · Π_{k ≤ m} sectoral_factor(k).
    sect: Vec<f64>,
    /// sqrt(n(n + 1)/2).
    d0: Vec<f64>,
}

impl LegendreTable {
    /// Plans the recurrence coefficients up to degree `lmax`.
    pub fn new(lmax: usize) -> Self {
        let n = tri_len(lmax);
        let mut a = vec![0.0; n];
        let mut b = vec![0.0; n];
        let mut e = vec![0.0; n];
        for l in 0..=lmax {
            for m in 0..=l {
                let k = tri_index(l, m);
                if l > m {
                    a[k] = alpha(l, m);
                    b[k] = beta(l, m);
                }
                e[k] = deriv_e(l, m);
            }
        }
        let mut sect = vec![P00; lmax + 1];
        for m in 1..=lmax {
            sect[m] = sect[m - 1] * sectoral_factor(m);
        }
        let d0 = (0..=lmax)
            .map(|l| ((l * (l + 1)) as f64 / 2.0).sqrt())
            .collect();
        LegendreTable {
            lmax,
            alpha: a,
            beta: b,
            e,
            sect,
            d0,
        }
    }

    /// Highest degree of the table.
    pub fn lmax(&self) -> usize {
        self.lmax
    }

    /// P̄_n^m(cos θ) → `p`, dP̄/dθ → `dp`, P̄/sin θ (m ≥ 1; 0 for m = 0) → `q`, all for n ≤ lmax.
    /// `c`, `s` = cos θ, sin θ (s ≥ 0).
    pub fn compute(&self, c: f64, s: f64, p: &mut [f64], dp: &mut [f64], q: &mut [f64]) {
        let lmax = self.lmax;
        // m = 0
        p[0] = P00;
        q[0] = 0.0;
        if lmax >= 1 {
            let k = tri_index(1, 0);
            p[k] = self.alpha[k] * c * P00;
            q[k] = 0.0;
        }
        for l in 2..=lmax {
            let k = tri_index(l, 0);
            p[k] =
                self.alpha[k] * c * p[tri_index(l - 1, 0)] - self.beta[k] * p[tri_index(l - 2, 0)];
            q[k] = 0.0;
        }
        // m ≥ 1: Q recurrence, P = s Q.
        let mut spow = 1.0; // s^{m-1}
        for m in 1..=lmax {
            let seed = self.sect[m] * spow;
            spow *= s;
            self.column(m, seed, c, q);
            for l in m..=lmax {
                let k = tri_index(l, m);
                p[k] = s * q[k];
                let prev = if l > m { q[tri_index(l - 1, m)] } else { 0.0 };
                dp[k] = l as f64 * c * q[k] - self.e[k] * prev;
            }
        }
        dp[0] = 0.0;
        for l in 1..=lmax {
            dp[tri_index(l, 0)] = -self.d0[l] * p[tri_index(l, 1)];
        }
    }

    /// Values only (cheaper): P̄_n^m(cos θ) → `p`.
    pub fn compute_values(&self, c: f64, s: f64, p: &mut [f64]) {
        let mut sect = 1.0; // s^m
        for m in 0..=self.lmax {
            let seed = self.sect[m] * sect;
            sect *= s;
            self.column(m, seed, c, p);
        }
    }

    /// One column m of the three-term recurrence in n from `seed` (its value at n = m), with
    /// `c` = cos θ: `out[tri_index(n, m)]` for n = m..=lmax. Serves P̄ (m = 0, and every m in
    /// [`Self::compute_values`]) and Q̄ = P̄ / sin θ (m ≥ 1 in [`Self::compute`]): both obey it.
    #[inline(always)]
    fn column(&self, m: usize, seed: f64, c: f64, out: &mut [f64]) {
        out[tri_index(m, m)] = seed;
        let (mut v2, mut v1) = (0.0, seed);
        for l in m + 1..=self.lmax {
            let k = tri_index(l, m);
            let v = self.alpha[k] * c * v1 - self.beta[k] * v2;
            out[k] = v;
            v2 = v1;
            v1 = v;
        }
    }

    /// d²P̄/dθ² from the Legendre equation (s > 0 required): P'' = −cot θ P' − (n(n+1) − m²/s²) P.
    pub fn second_derivative(&self, c: f64, s: f64, p: &[f64], dp: &[f64], d2p: &mut [f64]) {
        let cot = c / s;
        let is2 = 1.0 / (s * s);
        for l in 0..=self.lmax {
            for m in 0..=l {
                let k = tri_index(l, m);
                d2p[k] = -cot * dp[k] - ((l * (l + 1)) as f64 - (m * m) as f64 * is2) * p[k];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_match_the_extended_range_reference() {
        let mut q = Vec::new();
        let t = LegendreTable::new(30);
        let n = tri_len(30);
        let (mut p, mut p2, mut dp, mut qq) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for &th in &[1e-3f64, 0.1, 1.0, 2.5, 3.1] {
            let (c, s) = (th.cos(), th.sin());
            t.compute_values(c, s, &mut p);
            t.compute(c, s, &mut p2, &mut dp, &mut qq);
            super::super::legendre::pbar_triangle(30, th, &mut q);
            for ((x, x2), y) in p.iter().zip(&p2).zip(&q) {
                assert!((x - y).abs() < 1e-12 * (1.0 + y.abs()), "{x} {y}");
                assert!((x2 - y).abs() < 1e-12 * (1.0 + y.abs()), "{x2} {y}");
            }
            for (nn, m) in [(5usize, 0usize), (7, 3), (30, 30), (20, 1)] {
                let d = super::super::legendre::dpbar_dtheta(nn, m, th);
                let k = tri_index(nn, m);
                assert!(
                    (dp[k] - d).abs() < 1e-10 * (1.0 + d.abs()),
                    "n {nn} m {m}: {} {d}",
                    dp[k]
                );
            }
        }
    }
}
