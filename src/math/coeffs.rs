//! Real spherical-harmonic coefficients in shtool's internal convention: real orthonormal
//! (∫ Ȳ² dΩ = 1), no Condon–Shortley phase (see [`super`] and `docs/conventions.md`):
//!
//! r(θ, φ) = Σ_{n=0}^{N} Σ_{m=0}^{n} P̄_n^m(cos θ) (a_n^m cos mφ + b_n^m sin mφ)   (paper Eq. 4,
//! with the normalisation folded into P̄). b_n^0 is always 0.

use super::MathError;
use serde::{Deserialize, Serialize};

/// Index of (n, m), 0 ≤ m ≤ n, in the triangular layout. Truncation to degree K keeps a prefix.
#[inline(always)]
pub const fn tri_index(n: usize, m: usize) -> usize {
    n * (n + 1) / 2 + m
}

/// Number of (n, m ≥ 0) pairs up to degree `l`.
#[inline(always)]
pub const fn tri_len(l: usize) -> usize {
    (l + 1) * (l + 2) / 2
}

/// Real SH coefficients of degree ≤ N in the internal convention (orthonormal, no Condon–Shortley phase; docs/conventions.md): r = Σ P̄_n^m(cos θ)(a_n^m cos mφ + b_n^m sin mφ).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShCoeffs {
    degree: usize,
    /// cos coefficients a_n^m at `tri_index(n, m)`.
    a: Vec<f64>,
    /// sin coefficients b_n^m at `tri_index(n, m)` (b_n^0 = 0).
    b: Vec<f64>,
}

impl ShCoeffs {
    /// All zero, degree `degree`.
    pub fn zeros(degree: usize) -> Self {
        let n = tri_len(degree);
        ShCoeffs {
            degree,
            a: vec![0.0; n],
            b: vec![0.0; n],
        }
    }

    /// From cos and sin arrays in the triangular layout. Fails on wrong lengths, non-finite
    /// values or non-zero b_n^0.
    pub fn from_arrays(degree: usize, a: Vec<f64>, b: Vec<f64>) -> Result<Self, MathError> {
        super::check_degree(degree)?;
        let n = tri_len(degree);
        for (what, v) in [("cos coefficients", &a), ("sin coefficients", &b)] {
            if v.len() != n {
                return Err(MathError::LengthMismatch {
                    what: what.into(),
                    expected: n,
                    got: v.len(),
                });
            }
        }
        let c = ShCoeffs { degree, a, b };
        c.check_finite()?;
        for l in 0..=degree {
            if c.b[tri_index(l, 0)] != 0.0 {
                return Err(MathError::Invalid(format!(
                    "sin coefficient b_{l}^0 must be 0"
                )));
            }
        }
        Ok(c)
    }

    /// The sphere of radius `radius` (a_0^0 = radius·sqrt(4π)).
    pub fn sphere(radius: f64, degree: usize) -> Self {
        let mut c = Self::zeros(degree);
        c.a[0] = radius / super::legendre::P00;
        c
    }

    /// Degree N (highest n).
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// a_n^m (cos part). Panics if n > degree or m > n: use [`Self::get`] for checked access.
    #[inline]
    pub fn a(&self, n: usize, m: usize) -> f64 {
        debug_assert!(m <= n && n <= self.degree);
        self.a[tri_index(n, m)]
    }

    /// b_n^m (sin part).
    #[inline]
    pub fn b(&self, n: usize, m: usize) -> f64 {
        debug_assert!(m <= n && n <= self.degree);
        self.b[tri_index(n, m)]
    }

    /// Checked access with the signed-order convention of real harmonics: m ≥ 0 → a_n^m,
    /// m < 0 → b_n^{|m|}.
    pub fn get(&self, n: usize, m: i64) -> Result<f64, MathError> {
        if n > self.degree {
            return Err(MathError::DegreeNotAvailable {
                requested: n,
                available: self.degree,
            });
        }
        if m.unsigned_abs() as usize > n {
            return Err(MathError::OrderOutOfRange { n, m });
        }
        let k = tri_index(n, m.unsigned_abs() as usize);
        Ok(if m >= 0 { self.a[k] } else { self.b[k] })
    }

    /// Set a coefficient (signed-order convention as in [`Self::get`]).
    pub fn set(&mut self, n: usize, m: i64, value: f64) -> Result<(), MathError> {
        if n > self.degree {
            return Err(MathError::DegreeNotAvailable {
                requested: n,
                available: self.degree,
            });
        }
        if m.unsigned_abs() as usize > n || (m == 0 && value.is_nan()) {
            return Err(MathError::OrderOutOfRange { n, m });
        }
        let k = tri_index(n, m.unsigned_abs() as usize);
        if m >= 0 {
            self.a[k] = value;
        } else {
            self.b[k] = value;
        }
        Ok(())
    }

    /// Cosine coefficients a_n^m in the triangular layout ([`tri_index`]).
    pub fn a_slice(&self) -> &[f64] {
        &self.a
    }

    /// Sine coefficients b_n^m in the triangular layout (b_n^0 = 0).
    pub fn b_slice(&self) -> &[f64] {
        &self.b
    }

    /// Mutable access to (a, b). Keep b_n^0 = 0.
    pub fn slices_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (&mut self.a, &mut self.b)
    }

    /// The expansion cut at degree `k` (paper's r_SH(K)). `k` above the degree is an error.
    pub fn truncated(&self, k: usize) -> Result<Self, MathError> {
        if k > self.degree {
            return Err(MathError::DegreeNotAvailable {
                requested: k,
                available: self.degree,
            });
        }
        let n = tri_len(k);
        Ok(ShCoeffs {
            degree: k,
            a: self.a[..n].to_vec(),
            b: self.b[..n].to_vec(),
        })
    }

    /// Zero-padded to a higher degree (the same function).
    pub fn padded(&self, k: usize) -> Self {
        let mut c = Self::zeros(k.max(self.degree));
        let n = tri_len(self.degree.min(k));
        c.a[..n].copy_from_slice(&self.a[..n]);
        c.b[..n].copy_from_slice(&self.b[..n]);
        c
    }

    /// Multiply the function by `s` (paper's S_K, s_K scalings).
    pub fn scaled(&self, s: f64) -> Self {
        ShCoeffs {
            degree: self.degree,
            a: self.a.iter().map(|v| v * s).collect(),
            b: self.b.iter().map(|v| v * s).collect(),
        }
    }

    /// Power per degree S_n = Σ_m (a_n^m² + b_n^m²) = (1/…) the mean-square of degree n over
    /// the sphere times 4π (orthonormal basis: ∫ r_n² dΩ = S_n).
    pub fn power_per_degree(&self) -> Vec<f64> {
        (0..=self.degree)
            .map(|n| {
                (0..=n)
                    .map(|m| self.a(n, m).powi(2) + self.b(n, m).powi(2))
                    .sum()
            })
            .collect()
    }

    /// Largest |coefficient|.
    pub fn max_abs(&self) -> f64 {
        self.a
            .iter()
            .chain(&self.b)
            .fold(0.0f64, |m, v| m.max(v.abs()))
    }

    /// Largest |difference| of any coefficient (degrees above the smaller expansion count as
    /// differences from zero).
    pub fn max_abs_diff(&self, other: &ShCoeffs) -> f64 {
        let (a, b) = if self.degree >= other.degree {
            (self, other)
        } else {
            (other, self)
        };
        let n = b.a.len();
        let common = a.a[..n]
            .iter()
            .zip(&b.a)
            .chain(a.b[..n].iter().zip(&b.b))
            .map(|(u, v)| (u - v).abs());
        let extra = a.a[n..].iter().chain(&a.b[n..]).map(|v| v.abs());
        common.chain(extra).fold(0.0, f64::max)
    }

    /// Mean value of r over the sphere, a_0^0 · P̄_0^0.
    pub fn mean(&self) -> f64 {
        self.a[0] * super::legendre::P00
    }

    /// Error naming the first non-finite coefficient.
    pub fn check_finite(&self) -> Result<(), MathError> {
        for n in 0..=self.degree {
            for m in 0..=n {
                for (v, sign) in [(self.a(n, m), 1i64), (self.b(n, m), -1)] {
                    if !v.is_finite() {
                        return Err(MathError::NonFinite {
                            what: format!("coefficient (n={n}, m={})", sign * m as i64),
                            value: v,
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// Σ over all coefficients of |a| + |b|: a crude bound on max |r| / (max P̄).
    pub fn l1_norm(&self) -> f64 {
        self.a.iter().chain(&self.b).map(|v| v.abs()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncation_is_a_prefix_and_power_adds_up() {
        let mut c = ShCoeffs::zeros(4);
        c.set(3, 2, 1.5).unwrap();
        c.set(3, -2, -2.0).unwrap();
        c.set(0, 0, 1.0).unwrap();
        assert_eq!(c.get(3, -2).unwrap(), -2.0);
        assert!(c.get(3, 4).is_err());
        assert!(c.get(5, 0).is_err());
        let t = c.truncated(2).unwrap();
        assert_eq!(t.degree(), 2);
        assert_eq!(t.get(0, 0).unwrap(), 1.0);
        assert!(c.truncated(5).is_err());
        let p = c.power_per_degree();
        assert_eq!(p[3], 1.5f64.powi(2) + 4.0);
        assert_eq!(c.padded(6).truncated(4).unwrap(), c);
    }
}
