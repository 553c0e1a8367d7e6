//! A tabulated evaluator: r on a regular (θ, φ) grid with exact r, ∂r/∂θ, ∂r/∂φ, ∂²r/∂θ∂φ at
//! the nodes, and bicubic Hermite interpolation between them. Trades memory and a stated,
//! certified error for speed.
//!
//! Error bound. For the tensor-product cubic Hermite interpolant p of f on cells hθ × hφ,
//! |f − p| ≤ [hθ⁴ ‖∂θ⁴f‖ + hφ⁴ ‖∂φ⁴f‖ + (hθ/4) hφ⁴ ‖∂θ∂φ⁴f‖] / 384
//! (one-dimensional Hermite remainder h⁴/384·‖f⁗‖, applied in θ and then in φ; the Hermite
//! operator in θ has norm ≤ 1 on values and ≤ h/4 on derivatives). Bernstein's inequality
//! bounds the derivatives of the degree-n part r_n along great circles (θ) and parallels (φ)
//! by nᵏ‖r_n‖∞, and ‖r_n‖∞ ≤ sqrt(S_n (2n + 1)/(4π)) (addition theorem), S_n the power of
//! degree n. So with B_k = Σ_n nᵏ sqrt(S_n (2n + 1)/(4π)):
//! |r − p| ≤ [(hθ⁴ + hφ⁴) B_4 + (hθ/4) hφ⁴ B_5] / 384 — see [`TabulatedEvaluator::error_bound`].

use super::coeffs::ShCoeffs;
use super::eval::{PointEvaluator, RGrad};
use std::f64::consts::PI;

/// Bicubic Hermite table of one expansion.
#[derive(Debug, Clone)]
pub struct TabulatedEvaluator {
    ntheta: usize,
    nphi: usize,
    h_theta: f64,
    h_phi: f64,
    inv_ht: f64,
    inv_hp: f64,
    /// Node (i, j) at `4 * (i * (nphi + 1) + j)`: r, hθ·r_θ, hφ·r_φ, hθ·hφ·r_θφ (pre-scaled).
    table: Vec<f64>,
    bound: f64,
}

/// B_k = Σ_n n^k sqrt(S_n (2n+1)/(4π)).
fn bernstein_sum(c: &ShCoeffs, k: i32) -> f64 {
    c.power_per_degree()
        .iter()
        .enumerate()
        .map(|(n, &s)| (n as f64).powi(k) * (s * (2.0 * n as f64 + 1.0) / (4.0 * PI)).sqrt())
        .sum()
}

impl TabulatedEvaluator {
    /// Table whose certified maximum error is ≤ `tolerance` (absolute, in the units of r).
    pub fn with_tolerance(c: &ShCoeffs, tolerance: f64) -> Result<Self, super::MathError> {
        if !(tolerance > 0.0 && tolerance.is_finite()) {
            return Err(super::MathError::Invalid(format!(
                "tolerance must be positive and finite, got {tolerance}"
            )));
        }
        let b4 = bernstein_sum(c, 4);
        let b5 = bernstein_sum(c, 5);
        // Equal spacing h: [2 h⁴ B4 + h⁵ B5 / 4] / 384 ≤ tol; solve by bisection.
        let f = |h: f64| (2.0 * h.powi(4) * b4 + h.powi(5) * b5 / 4.0) / 384.0;
        let (mut lo, mut hi) = (1e-6f64, 0.5f64);
        if f(hi) <= tolerance {
            lo = hi;
        } else {
            for _ in 0..100 {
                let mid = (lo * hi).sqrt();
                if f(mid) <= tolerance {
                    lo = mid
                } else {
                    hi = mid
                }
            }
        }
        let nt = (PI / lo).ceil() as usize;
        let np = (2.0 * PI / lo).ceil() as usize;
        if nt.saturating_mul(np) > 200_000_000 {
            return Err(super::MathError::Invalid(format!(
                "a table for tolerance {tolerance:e} would need {nt}×{np} nodes; ask for a larger tolerance"
            )));
        }
        Ok(Self::with_nodes(c, nt, np))
    }

    /// Table with `ntheta` × `nphi` cells.
    pub fn with_nodes(c: &ShCoeffs, ntheta: usize, nphi: usize) -> Self {
        let ntheta = ntheta.max(2);
        let nphi = nphi.max(4);
        let h_theta = PI / ntheta as f64;
        let h_phi = 2.0 * PI / nphi as f64;
        let ev = PointEvaluator::new(c);
        let mut table = vec![0.0; 4 * (ntheta + 1) * (nphi + 1)];
        // ∂²r/∂θ∂φ = ∂θ of the φ-derivative expansion (a', b') = (m b, −m a).
        let mut cphi = ShCoeffs::zeros(c.degree());
        for n in 0..=c.degree() {
            for m in 1..=n {
                cphi.set(n, m as i64, m as f64 * c.b(n, m))
                    .expect("in range");
                cphi.set(n, -(m as i64), -(m as f64) * c.a(n, m))
                    .expect("in range");
            }
        }
        let evp = PointEvaluator::new(&cphi);
        let mut dirs = vec![(0.0, 0.0); nphi + 1];
        let mut g = vec![RGrad::default(); nphi + 1];
        let mut gp = vec![RGrad::default(); nphi + 1];
        for i in 0..=ntheta {
            let t = (i as f64 * h_theta).min(PI);
            for (j, d) in dirs.iter_mut().enumerate() {
                *d = (t, j as f64 * h_phi);
            }
            ev.eval_grad_batch(&dirs, &mut g);
            evp.eval_grad_batch(&dirs, &mut gp);
            for j in 0..=nphi {
                let jj = if j == nphi { 0 } else { j };
                let o = 4 * (i * (nphi + 1) + j);
                table[o] = g[jj].r;
                table[o + 1] = h_theta * g[jj].dr_dtheta;
                table[o + 2] = h_phi * g[jj].dr_dphi;
                table[o + 3] = h_theta * h_phi * gp[jj].dr_dtheta;
            }
        }
        let b4 = bernstein_sum(c, 4);
        let b5 = bernstein_sum(c, 5);
        let bound =
            ((h_theta.powi(4) + h_phi.powi(4)) * b4 + h_theta / 4.0 * h_phi.powi(4) * b5) / 384.0;
        TabulatedEvaluator {
            ntheta,
            nphi,
            h_theta,
            h_phi,
            inv_ht: 1.0 / h_theta,
            inv_hp: 1.0 / h_phi,
            table,
            bound,
        }
    }

    /// Certified bound on |r − r_table| over the whole sphere (absolute, units of r).
    pub fn error_bound(&self) -> f64 {
        self.bound
    }

    /// Cells in θ and φ.
    pub fn shape(&self) -> (usize, usize) {
        (self.ntheta, self.nphi)
    }

    /// Cell size (hθ, hφ) in radians.
    pub fn spacing(&self) -> (f64, f64) {
        (self.h_theta, self.h_phi)
    }

    /// Bytes of the table.
    pub fn memory_bytes(&self) -> usize {
        self.table.len() * 8
    }

    #[inline(always)]
    fn locate(&self, theta: f64, phi: f64) -> (usize, f64, f64) {
        let tt = (theta * self.inv_ht).clamp(0.0, self.ntheta as f64);
        let i = (tt as usize).min(self.ntheta - 1);
        let t = tt - i as f64;
        let mut pp = phi * self.inv_hp;
        if !(0.0..self.nphi as f64).contains(&pp) {
            pp = pp.rem_euclid(self.nphi as f64);
        }
        let j = (pp as usize).min(self.nphi - 1);
        let u = pp - j as f64;
        (4 * (i * (self.nphi + 1) + j), t, u)
    }

    /// Interpolated r(θ, φ); θ in [0, π], any φ.
    #[inline]
    pub fn eval(&self, theta: f64, phi: f64) -> f64 {
        let (o, t, u) = self.locate(theta, phi);
        let row = 4 * (self.nphi + 1);
        let tb = &self.table;
        let (t2, u2) = (t * t, u * u);
        let (t3, u3) = (t2 * t, u2 * u);
        let h = [
            2.0 * t3 - 3.0 * t2 + 1.0,
            -2.0 * t3 + 3.0 * t2,
            t3 - 2.0 * t2 + t,
            t3 - t2,
        ];
        let g = [
            2.0 * u3 - 3.0 * u2 + 1.0,
            -2.0 * u3 + 3.0 * u2,
            u3 - 2.0 * u2 + u,
            u3 - u2,
        ];
        let corner = |oo: usize, a: usize, b: usize| -> f64 {
            h[a] * (g[b] * tb[oo] + g[b + 2] * tb[oo + 2])
                + h[a + 2] * (g[b] * tb[oo + 1] + g[b + 2] * tb[oo + 3])
        };
        corner(o, 0, 0) + corner(o + 4, 0, 1) + corner(o + row, 1, 0) + corner(o + row + 4, 1, 1)
    }

    /// Many points.
    pub fn eval_batch(&self, dirs: &[(f64, f64)], out: &mut [f64]) {
        assert_eq!(dirs.len(), out.len(), "one output per direction");
        for (o, &(t, p)) in out.iter_mut().zip(dirs) {
            *o = self.eval(t, p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_within_bound() {
        let mut c = ShCoeffs::sphere(1.0, 12);
        for n in 1..=12 {
            for m in 0..=n {
                c.set(n, m as i64, 0.05 / (n * n) as f64 * ((n + m) % 3) as f64)
                    .unwrap();
                if m > 0 {
                    c.set(n, -(m as i64), -0.03 / (n * n) as f64).unwrap();
                }
            }
        }
        let tab = TabulatedEvaluator::with_tolerance(&c, 1e-6).unwrap();
        assert!(tab.error_bound() <= 1e-6);
        let ev = PointEvaluator::new(&c);
        let mut worst = 0.0f64;
        for k in 0..20000 {
            let u = (k as f64 + 0.5) / 20000.0;
            let (t, p) = ((1.0 - 2.0 * u).acos(), k as f64 * 2.399963229728653);
            worst = worst.max((tab.eval(t, p) - ev.eval(t, p)).abs());
        }
        assert!(
            worst <= tab.error_bound(),
            "worst {worst} > bound {}",
            tab.error_bound()
        );
        assert!(worst > 0.0);
        // periodic in φ and defined at the poles
        assert!((tab.eval(0.3, -0.1) - ev.eval(0.3, -0.1)).abs() <= tab.error_bound());
        assert!((tab.eval(PI, 0.0) - ev.eval(PI, 0.0)).abs() <= tab.error_bound());
    }
}
