//! Evaluation helpers of the shape layer: normalised Legendre functions with their θ-derivatives
//! at one colatitude (recurrence tables planned once per degree), and a point evaluator that
//! returns the contribution of **each degree separately** with its surface gradient, so that
//! prefix sums over n give r_K and ∇r_K for every truncation K at once.
//!
//! Plain `f64` recurrences (Holmes & Featherstone 2002). Values that underflow are the ones that
//! are below 1e-300 anyway for the degrees shapes use (up to a few hundred); the gradient uses
//! Q̄_n^m = P̄_n^m / sin θ (m ≥ 1), finite at the poles.

use crate::math::ShCoeffs;
use crate::math::coeffs::{tri_index, tri_len};
use crate::math::legendre::{P00, alpha, beta, deriv_e, sectoral_factor};

/// Recurrence coefficients up to degree `lmax`, triangular layout.
#[derive(Debug, Clone)]
pub struct LegendreRec {
    lmax: usize,
    alpha: Vec<f64>,
    beta: Vec<f64>,
    e: Vec<f64>,
    /// P00 · Π_{k ≤ m} sectoral_factor(k).
    sect: Vec<f64>,
    /// sqrt(n(n + 1)/2).
    d0: Vec<f64>,
}

impl LegendreRec {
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
        LegendreRec {
            lmax,
            alpha: a,
            beta: b,
            e,
            sect,
            d0,
        }
    }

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

/// cos θ, sin θ, φ of a (not necessarily unit) direction, accurate near the poles.
#[inline]
pub fn angles_of(d: [f64; 3]) -> (f64, f64, f64) {
    let rho = d[0].hypot(d[1]);
    let len = rho.hypot(d[2]);
    let c = d[2] / len;
    let s = rho / len;
    let phi = if rho > 0.0 { d[1].atan2(d[0]) } else { 0.0 };
    (c, s, phi)
}

/// Unit vector of (θ, φ).
#[inline]
pub fn direction(theta: f64, phi: f64) -> [f64; 3] {
    let (s, c) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    [s * cp, s * sp, c]
}

/// Evaluator of r_n (each degree separately) and its surface gradient at arbitrary directions.
/// Reuse one per thread: calls do not allocate.
#[derive(Debug, Clone)]
pub struct DegreeEvaluator {
    rec: LegendreRec,
    a: Vec<f64>,
    b: Vec<f64>,
    p: Vec<f64>,
    #[allow(dead_code)]
    dp: Vec<f64>,
    #[allow(dead_code)]
    q: Vec<f64>,
    cosm: Vec<f64>,
    sinm: Vec<f64>,
}

/// Per-degree output of [`DegreeEvaluator::eval_grad_by_degree`].
#[derive(Debug, Clone, Copy, Default)]
pub struct DegreeGrad {
    /// r_n at the point.
    pub v: f64,
    /// ∂r_n/∂θ.
    pub gt: f64,
    /// (1/sin θ) ∂r_n/∂φ.
    pub gp: f64,
}

impl DegreeEvaluator {
    pub fn new(c: &ShCoeffs) -> Self {
        let l = c.degree();
        let n = tri_len(l);
        DegreeEvaluator {
            rec: LegendreRec::new(l),
            a: c.a_slice().to_vec(),
            b: c.b_slice().to_vec(),
            p: vec![0.0; n],
            dp: vec![0.0; n],
            q: vec![0.0; n],
            cosm: vec![0.0; l + 1],
            sinm: vec![0.0; l + 1],
        }
    }

    pub fn degree(&self) -> usize {
        self.rec.lmax
    }

    fn trig(&mut self, phi: f64) {
        let (s1, c1) = phi.sin_cos();
        let (mut c, mut s) = (1.0, 0.0);
        for m in 0..=self.rec.lmax {
            self.cosm[m] = c;
            self.sinm[m] = s;
            // exact-enough rotation; re-seed every 16 steps to bound drift
            let nc = c * c1 - s * s1;
            let ns = s * c1 + c * s1;
            if (m + 1) % 16 == 0 {
                let (ss, cc) = (((m + 1) as f64) * phi).sin_cos();
                c = cc;
                s = ss;
            } else {
                c = nc;
                s = ns;
            }
        }
    }

    /// r_n(d) for n = 0..=degree into `out` (length ≥ degree + 1).
    pub fn eval_by_degree(&mut self, d: [f64; 3], out: &mut [f64]) {
        let (c, s, phi) = angles_of(d);
        self.rec.compute_values(c, s, &mut self.p);
        self.trig(phi);
        let l = self.rec.lmax;
        for (n, o) in out.iter_mut().enumerate().take(l + 1) {
            let base = tri_index(n, 0);
            let mut acc = 0.0;
            for m in 0..=n {
                let k = base + m;
                acc += self.p[k] * (self.a[k] * self.cosm[m] + self.b[k] * self.sinm[m]);
            }
            *o = acc;
        }
    }

    /// r_n, ∂r_n/∂θ and (1/sin θ)∂r_n/∂φ for every degree n (scalar; batched code uses
    /// [`crate::math::ByDegreeEvaluator`]).
    pub fn eval_grad_by_degree(&mut self, d: [f64; 3], out: &mut [DegreeGrad]) {
        let kmax = self.rec.lmax;
        let (c, s, phi) = angles_of(d);
        self.trig(phi);
        for o in out[..=kmax].iter_mut() {
            *o = DegreeGrad::default();
        }
        let rec = &self.rec;
        let (a, b) = (&self.a, &self.b);
        // m = 1 column first: its P̄_n^1 give dP̄_n^0/dθ = −sqrt(n(n+1)/2) P̄_n^1.
        let p1 = &mut self.p;
        for m in (1..=kmax).rev() {
            let (cm, sm) = (self.cosm[m], self.sinm[m]);
            let mf = m as f64;
            let mut qm2 = 0.0;
            let mut qm1 = 0.0;
            let seed = rec.sect[m] * s.powi(m as i32 - 1);
            for n in m..=kmax {
                let k = tri_index(n, m);
                let q = if n == m {
                    seed
                } else {
                    rec.alpha[k] * c * qm1 - rec.beta[k] * qm2
                };
                let p = s * q;
                let dp = n as f64 * c * q - rec.e[k] * qm1;
                if m == 1 {
                    p1[n] = p;
                }
                let f = a[k] * cm + b[k] * sm;
                let g = b[k] * cm - a[k] * sm;
                let o = &mut out[n];
                o.v += p * f;
                o.gt += dp * f;
                o.gp += mf * q * g;
                qm2 = qm1;
                qm1 = q;
            }
        }
        // m = 0
        let (mut pm2, mut pm1) = (0.0, 0.0);
        for n in 0..=kmax {
            let k = tri_index(n, 0);
            let p = if n == 0 {
                P00
            } else {
                rec.alpha[k] * c * pm1 - rec.beta[k] * pm2
            };
            let dp = if n == 0 { 0.0 } else { -rec.d0[n] * p1[n] };
            out[n].v += p * a[k];
            out[n].gt += dp * a[k];
            pm2 = pm1;
            pm1 = p;
        }
    }

    /// r(d) of the full expansion.
    pub fn eval(&mut self, d: [f64; 3]) -> f64 {
        let (c, s, phi) = angles_of(d);
        self.rec.compute_values(c, s, &mut self.p);
        self.trig(phi);
        let l = self.rec.lmax;
        let mut acc = 0.0;
        for n in 0..=l {
            let base = tri_index(n, 0);
            for m in 0..=n {
                let k = base + m;
                acc += self.p[k] * (self.a[k] * self.cosm[m] + self.b[k] * self.sinm[m]);
            }
        }
        acc
    }
}

/// Upper bound of max |r_n| over the sphere for each degree n (addition theorem:
/// |Σ_m c_m Ȳ_n^m| ≤ ‖c‖₂ sqrt((2n + 1)/4π)).
pub fn degree_sup_bounds(c: &ShCoeffs) -> Vec<f64> {
    c.power_per_degree()
        .iter()
        .enumerate()
        .map(|(n, p)| (p * (2 * n + 1) as f64 / (4.0 * std::f64::consts::PI)).sqrt())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::legendre::{dpbar_dtheta, pbar};

    #[test]
    fn tables_match_reference() {
        let rec = LegendreRec::new(20);
        let n = tri_len(20);
        let (mut p, mut dp, mut q) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for &t in &[1e-3f64, 0.4, 1.3, 2.8] {
            rec.compute(t.cos(), t.sin(), &mut p, &mut dp, &mut q);
            let mut pv = vec![0.0; n];
            rec.compute_values(t.cos(), t.sin(), &mut pv);
            for l in 0..=20 {
                for m in 0..=l {
                    let k = tri_index(l, m);
                    assert!((p[k] - pbar(l, m, t)).abs() < 1e-12, "{l} {m} {t}");
                    assert!((pv[k] - pbar(l, m, t)).abs() < 1e-12, "{l} {m} {t}");
                    assert!((dp[k] - dpbar_dtheta(l, m, t)).abs() < 1e-10, "{l} {m} {t}");
                }
            }
        }
    }
}
