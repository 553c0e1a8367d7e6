//! Truncations r_K of a shape at single directions: direction ↔ angle helpers, every degree's
//! contribution r_n with its surface gradient (through the math core's per-degree kernel), and
//! the per-degree sup bounds that bound the tail of a truncation.

use crate::math::{ByDegreeEvaluator, DegreeLanes, Derivatives, ShCoeffs};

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

/// Every degree's contribution r_n (and its surface gradient) at one direction at a time: a
/// single-direction view of [`crate::math::ByDegreeEvaluator`], the math core's per-degree
/// kernel (prefix sums over n give r_K and ∇r_K for every truncation K). Reuse one per
/// thread: calls do not allocate.
#[derive(Debug, Clone)]
pub struct DegreeEvaluator {
    ev: ByDegreeEvaluator,
    lanes: Vec<DegreeLanes>,
}

/// r_n and its gradient in the orthonormal frame (θ̂, φ̂): `gt` = ∂r_n/∂θ, `gp` =
/// (1/sin θ) ∂r_n/∂φ.
#[derive(Debug, Clone, Copy, Default)]
pub struct DegreeGrad {
    /// r_n (length unit).
    pub v: f64,
    /// ∂r_n/∂θ.
    pub gt: f64,
    /// (1/sin θ) ∂r_n/∂φ.
    pub gp: f64,
}

impl DegreeEvaluator {
    /// Plans the evaluator of every degree of `c` (one direction per call).
    pub fn new(c: &ShCoeffs) -> Self {
        DegreeEvaluator {
            ev: ByDegreeEvaluator::new(c),
            lanes: vec![DegreeLanes::default(); c.degree() + 1],
        }
    }

    /// Degree N of the expansion.
    pub fn degree(&self) -> usize {
        self.ev.degree()
    }

    fn run(&mut self, d: [f64; 3], what: Derivatives) {
        let l = self.ev.degree();
        self.ev.eval(&[d], l, what, 0.0, &mut self.lanes);
    }

    /// r_n along `d` (any length) for n = 0..=degree into `out[n]`.
    pub fn eval_by_degree(&mut self, d: [f64; 3], out: &mut [f64]) {
        self.run(d, Derivatives::ValueOnly);
        for (o, l) in out.iter_mut().zip(&self.lanes) {
            *o = l.v[0];
        }
    }

    /// r_n and its gradient along `d` for n = 0..=degree into `out[n]`.
    pub fn eval_grad_by_degree(&mut self, d: [f64; 3], out: &mut [DegreeGrad]) {
        self.run(d, Derivatives::Gradient);
        for (o, l) in out.iter_mut().zip(&self.lanes) {
            *o = DegreeGrad {
                v: l.v[0],
                gt: l.gt[0],
                gp: l.gp[0],
            };
        }
    }

    /// r along `d` (any length).
    pub fn eval(&mut self, d: [f64; 3]) -> f64 {
        self.run(d, Derivatives::ValueOnly);
        self.lanes.iter().map(|l| l.v[0]).sum()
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
    fn per_degree_values_and_gradients_match_direct_sums() {
        let l = 12;
        let mut c = ShCoeffs::zeros(l);
        for n in 0..=l {
            for m in -(n as i64)..=n as i64 {
                c.set(
                    n,
                    m,
                    ((n * 7 + (m + 20) as usize * 3) % 11) as f64 / 11.0 - 0.4,
                )
                .unwrap();
            }
        }
        let mut ev = DegreeEvaluator::new(&c);
        let mut out = vec![DegreeGrad::default(); l + 1];
        for &(t, p) in &[(1e-3f64, 0.2f64), (0.4, 1.0), (1.3, 4.0), (2.8, 5.9)] {
            let d = direction(t, p);
            ev.eval_grad_by_degree(d, &mut out);
            let mut total = 0.0;
            for (n, o) in out.iter().enumerate() {
                let (mut v, mut gt, mut gp) = (0.0, 0.0, 0.0);
                for m in 0..=n {
                    let (cm, sm) = ((m as f64 * p).cos(), (m as f64 * p).sin());
                    let (a, b) = (c.a(n, m), c.b(n, m));
                    v += pbar(n, m, t) * (a * cm + b * sm);
                    gt += dpbar_dtheta(n, m, t) * (a * cm + b * sm);
                    gp += pbar(n, m, t) * m as f64 * (b * cm - a * sm) / t.sin();
                }
                assert!((o.v - v).abs() < 1e-12, "v n={n} θ={t}");
                assert!((o.gt - gt).abs() < 1e-10, "gt n={n} θ={t}");
                assert!((o.gp - gp).abs() < 1e-10, "gp n={n} θ={t}");
                total += v;
            }
            assert!((ev.eval(d) - total).abs() < 1e-12);
        }
    }
}
