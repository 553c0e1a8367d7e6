//! Conversions between shtool's internal convention (real orthonormal, no Condon–Shortley phase)
//! and the other common ones. All are exact up to rounding (a factor per (n, m)).
//!
//! Real conventions: r = Σ P_n^m-based basis × (C_n^m cos mφ + S_n^m sin mφ) with the basis
//! P_n^m scaled by k_nm:
//! * `Orthonormal`: k = sqrt((2 − δ_m0)(2n + 1)/(4π) · (n − m)!/(n + m)!) (internal; ∫Y² = 1),
//! * `FourPi` (SHTOOLS default, geodesy): k = sqrt((2 − δ_m0)(2n + 1)(n − m)!/(n + m)!) (∫Y² = 4π),
//! * `Schmidt` semi-normalised: k = sqrt((2 − δ_m0)(n − m)!/(n + m)!) (∫Y² = 4π/(2n + 1)),
//! * `Unnormalized`: k = 1.
//!
//! A convention that *includes* the Condon–Shortley phase multiplies the basis by (−1)^m.
//!
//! Complex orthonormal with Condon–Shortley phase (the NIST/VCCTL `anm` files):
//! r = Re Σ_{n} Σ_{m=−n}^{n} a_nm Y_nm, Y_nm = (−1)^m sqrt((2n+1)/(4π)(n−m)!/(n+m)!) P_n^m e^{imφ},
//! and for a real function a_{n,−m} = (−1)^m conj(a_nm). Then, with α = a_nm + (−1)^m conj(a_{n,−m}),
//! internal a_n^m = (−1)^m Re α / √2 and b_n^m = −(−1)^m Im α / √2 for m > 0, a_n^0 = Re a_n0.

use super::MathError;
use super::coeffs::{ShCoeffs, tri_index, tri_len};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, SQRT_2};

/// Normalisation of a real basis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Normalization {
    /// Orthonormal on the unit sphere (∫Y² dΩ = 1): the internal convention.
    Orthonormal,
    /// 4π-normalised (∫Y² dΩ = 4π).
    FourPi,
    /// Schmidt semi-normalised.
    Schmidt,
    /// Unnormalised associated Legendre functions.
    Unnormalized,
}

/// Whether the basis includes the Condon–Shortley phase (−1)^m.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CsPhase {
    /// Without (−1)^m.
    Excluded,
    /// With (−1)^m.
    Included,
}

/// A real coefficient convention.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RealConvention {
    /// Normalisation of the basis.
    pub normalization: Normalization,
    /// Condon–Shortley phase.
    pub cs_phase: CsPhase,
}

impl RealConvention {
    /// The convention shtool computes in: orthonormal, no Condon–Shortley phase.
    pub const INTERNAL: RealConvention = RealConvention {
        normalization: Normalization::Orthonormal,
        cs_phase: CsPhase::Excluded,
    };
    /// SHTOOLS' default (`normalization='4pi'`, `csphase=1`, i.e. phase excluded).
    pub const SHTOOLS_DEFAULT: RealConvention = RealConvention {
        normalization: Normalization::FourPi,
        cs_phase: CsPhase::Excluded,
    };
}

/// ln((n − m)!/(n + m)!) by summation (exact enough; n ≤ 10 000).
fn ln_factorial_ratio(n: usize, m: usize) -> f64 {
    ((n - m + 1)..=(n + m)).map(|k| -(k as f64).ln()).sum()
}

/// k_nm^conv / k_nm^internal, the factor with C^internal = C^conv · factor.
pub fn factor_to_internal(conv: RealConvention, n: usize, m: usize) -> f64 {
    let delta = if m == 0 { 1.0 } else { 2.0 };
    let nf = n as f64;
    let sign = if conv.cs_phase == CsPhase::Included && m % 2 == 1 {
        -1.0
    } else {
        1.0
    };
    let f = match conv.normalization {
        Normalization::Orthonormal => 1.0,
        Normalization::FourPi => (4.0 * PI).sqrt(),
        Normalization::Schmidt => (4.0 * PI / (2.0 * nf + 1.0)).sqrt(),
        Normalization::Unnormalized => {
            // 1 / k^internal = sqrt(4π (n+m)! / ((2−δ)(2n+1)(n−m)!))
            (0.5 * ((4.0 * PI / (delta * (2.0 * nf + 1.0))).ln() - ln_factorial_ratio(n, m))).exp()
        }
    };
    sign * f
}

impl ShCoeffs {
    /// From arrays (triangular layout `tri_index(n, m)`) in a given real convention.
    pub fn from_convention(
        degree: usize,
        conv: RealConvention,
        cos: &[f64],
        sin: &[f64],
    ) -> Result<Self, MathError> {
        let len = tri_len(degree);
        if cos.len() != len || sin.len() != len {
            return Err(MathError::LengthMismatch {
                what: "coefficient arrays".into(),
                expected: len,
                got: cos.len().min(sin.len()),
            });
        }
        let mut a = vec![0.0; len];
        let mut b = vec![0.0; len];
        for n in 0..=degree {
            for m in 0..=n {
                let k = tri_index(n, m);
                let f = factor_to_internal(conv, n, m);
                a[k] = cos[k] * f;
                b[k] = if m == 0 { 0.0 } else { sin[k] * f };
            }
        }
        ShCoeffs::from_arrays(degree, a, b)
    }

    /// To arrays in a given real convention. Fails if a value overflows (unnormalised, high n).
    pub fn to_convention(&self, conv: RealConvention) -> Result<(Vec<f64>, Vec<f64>), MathError> {
        let l = self.degree();
        let mut cos = vec![0.0; tri_len(l)];
        let mut sin = vec![0.0; tri_len(l)];
        for n in 0..=l {
            for m in 0..=n {
                let k = tri_index(n, m);
                let f = factor_to_internal(conv, n, m);
                cos[k] = self.a(n, m) / f;
                sin[k] = self.b(n, m) / f;
                if !cos[k].is_finite() || !sin[k].is_finite() {
                    return Err(MathError::NonFinite {
                        what: format!("converted coefficient (n={n}, m={m}) in {conv:?}"),
                        value: cos[k],
                    });
                }
            }
        }
        Ok((cos, sin))
    }

    /// From complex orthonormal coefficients with Condon–Shortley phase (the `anm` convention).
    /// `get(n, m)` returns (Re, Im) of a_nm for −n ≤ m ≤ n. Uses r = Re Σ a_nm Y_nm, so files
    /// whose negative orders do not satisfy the reality condition are still read exactly as
    /// that sum defines them.
    pub fn from_complex_cs(
        degree: usize,
        get: impl Fn(usize, i64) -> (f64, f64),
    ) -> Result<Self, MathError> {
        let mut c = ShCoeffs::zeros(degree);
        {
            let (a, b) = c.slices_mut();
            for n in 0..=degree {
                a[tri_index(n, 0)] = get(n, 0).0;
                for m in 1..=n {
                    let (pr, pi) = get(n, m as i64);
                    let (nr, ni) = get(n, -(m as i64));
                    let sgn = if m % 2 == 1 { -1.0 } else { 1.0 };
                    // α = a_nm + (−1)^m conj(a_{n,−m})
                    let ar = pr + sgn * nr;
                    let ai = pi - sgn * ni;
                    a[tri_index(n, m)] = sgn * ar / SQRT_2;
                    b[tri_index(n, m)] = -sgn * ai / SQRT_2;
                }
            }
        }
        c.check_finite()?;
        Ok(c)
    }

    /// To complex orthonormal coefficients with Condon–Shortley phase: (Re, Im) of a_nm for
    /// m ≥ 0; a_{n,−m} = (−1)^m conj(a_nm).
    pub fn complex_cs(&self, n: usize, m: i64) -> (f64, f64) {
        let mu = m.unsigned_abs() as usize;
        if mu == 0 {
            return (self.a(n, 0), 0.0);
        }
        let (a, b) = (self.a(n, mu), self.b(n, mu));
        let sgn = if mu % 2 == 1 { -1.0 } else { 1.0 };
        if m > 0 {
            (sgn * a / SQRT_2, -sgn * b / SQRT_2)
        } else {
            (a / SQRT_2, b / SQRT_2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_round_trip() {
        let mut c = ShCoeffs::zeros(12);
        for n in 0..=12 {
            for m in 0..=n {
                c.set(n, m as i64, (n * 7 + m) as f64 * 0.01 - 0.3).unwrap();
                if m > 0 {
                    c.set(n, -(m as i64), 0.2 - (n + 3 * m) as f64 * 0.005)
                        .unwrap();
                }
            }
        }
        for norm in [
            Normalization::Orthonormal,
            Normalization::FourPi,
            Normalization::Schmidt,
            Normalization::Unnormalized,
        ] {
            for cs in [CsPhase::Excluded, CsPhase::Included] {
                let conv = RealConvention {
                    normalization: norm,
                    cs_phase: cs,
                };
                let (x, y) = c.to_convention(conv).unwrap();
                let back = ShCoeffs::from_convention(12, conv, &x, &y).unwrap();
                for (u, v) in back.a_slice().iter().zip(c.a_slice()) {
                    assert!((u - v).abs() <= 1e-13 * v.abs().max(1e-300), "{conv:?}");
                }
            }
        }
        let back = ShCoeffs::from_complex_cs(12, |n, m| c.complex_cs(n, m)).unwrap();
        for (u, v) in back
            .a_slice()
            .iter()
            .zip(c.a_slice())
            .chain(back.b_slice().iter().zip(c.b_slice()))
        {
            assert!((u - v).abs() <= 1e-15 * v.abs().max(1.0));
        }
    }

    #[test]
    fn four_pi_matches_known_factor() {
        // Y_1^0 in 4π normalisation is sqrt(3) cos θ; orthonormal is sqrt(3/(4π)) cos θ.
        let f = factor_to_internal(RealConvention::SHTOOLS_DEFAULT, 1, 0);
        assert!((f - (4.0 * PI).sqrt()).abs() < 1e-15);
        // Unnormalised P_1^1 = sin θ; orthonormal real P̄_1^1 = sqrt(3/(4π)) sin θ.
        let u = RealConvention {
            normalization: Normalization::Unnormalized,
            cs_phase: CsPhase::Excluded,
        };
        assert!((factor_to_internal(u, 1, 1) - (4.0 * PI / 3.0).sqrt()).abs() < 1e-14);
    }
}
