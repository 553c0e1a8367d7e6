//! Evaluation helpers of the shape layer: normalised Legendre functions with their θ-derivatives
//! at one colatitude (recurrence tables planned once per degree), and a point evaluator that
//! returns the contribution of **each degree separately** with its surface gradient, so that
//! prefix sums over n give r_K and ∇r_K for every truncation K at once.
//!
//! Plain `f64` recurrences (Holmes & Featherstone 2002). Values that underflow are the ones that
//! are below 1e-300 anyway for the degrees shapes use (up to a few hundred); the gradient uses
//! Q̄_n^m = P̄_n^m / sin θ (m ≥ 1), finite at the poles.

use crate::math::LegendreTable;
use crate::math::ShCoeffs;
use crate::math::coeffs::{tri_index, tri_len};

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
    rec: LegendreTable,
    a: Vec<f64>,
    b: Vec<f64>,
    p: Vec<f64>,
    dp: Vec<f64>,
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
            rec: LegendreTable::new(l),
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
        self.rec.lmax()
    }

    fn trig(&mut self, phi: f64) {
        let (s1, c1) = phi.sin_cos();
        let (mut c, mut s) = (1.0, 0.0);
        for m in 0..=self.rec.lmax() {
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
        let l = self.rec.lmax();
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
    /// [`crate::math::ByDegreeEvaluator`]). The φ term uses Q̄ = P̄ / sin θ: finite at the poles.
    pub fn eval_grad_by_degree(&mut self, d: [f64; 3], out: &mut [DegreeGrad]) {
        let kmax = self.rec.lmax();
        let (c, s, phi) = angles_of(d);
        self.trig(phi);
        self.rec
            .compute(c, s, &mut self.p, &mut self.dp, &mut self.q);
        for (n, o) in out[..=kmax].iter_mut().enumerate() {
            let base = tri_index(n, 0);
            let mut g = DegreeGrad::default();
            for m in 0..=n {
                let k = base + m;
                let (cm, sm) = (self.cosm[m], self.sinm[m]);
                let f = self.a[k] * cm + self.b[k] * sm;
                g.v += self.p[k] * f;
                g.gt += self.dp[k] * f;
                g.gp += m as f64 * self.q[k] * (self.b[k] * cm - self.a[k] * sm);
            }
            *o = g;
        }
    }

    /// r(d) of the full expansion.
    pub fn eval(&mut self, d: [f64; 3]) -> f64 {
        let (c, s, phi) = angles_of(d);
        self.rec.compute_values(c, s, &mut self.p);
        self.trig(phi);
        let l = self.rec.lmax();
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
        let rec = LegendreTable::new(20);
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
