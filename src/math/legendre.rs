//! Fully normalised associated Legendre functions P̄_n^m(cos θ), without the Condon–Shortley phase:
//!
//! P̄_n^m = sqrt((2 − δ_m0)(2n + 1)/(4π) · (n − m)!/(n + m)!) · P_n^m, so that
//! ∫∫ (P̄_n^m(cos θ) cos mφ)² sin θ dθ dφ = 1 and P̄_0^0 = 1/sqrt(4π).
//!
//! Recurrences (Holmes & Featherstone 2002, J. Geodesy 76:279–299, with the extended-range
//! seeds of Fukushima 2012 so that nothing underflows up to degree 10 000):
//! * sectoral: P̄_1^1 = sqrt(3) sin θ P̄_0^0, P̄_m^m = sqrt((2m + 1)/(2m)) sin θ P̄_{m−1}^{m−1};
//! * along n:  P̄_n^m = α_nm cos θ P̄_{n−1}^m − β_nm P̄_{n−2}^m, with
//!   α_nm = sqrt((4n² − 1)/(n² − m²)), β_nm = sqrt((2n + 1)((n − 1)² − m²)/((2n − 3)(n² − m²)));
//! * θ-derivative: dP̄_n^m/dθ = (n cos θ P̄_n^m − e_nm P̄_{n−1}^m)/sin θ with
//!   e_nm = sqrt((2n + 1)(n² − m²)/(2n − 1)).

use super::extended_range::XNum;
use std::f64::consts::PI;

/// sqrt(1/(4π)) = P̄_0^0.
pub const P00: f64 = 0.282_094_791_773_878_14;

/// α_nm (n ≥ m + 1; for n = m + 1 it is sqrt(2m + 3)).
#[inline]
pub fn alpha(n: usize, m: usize) -> f64 {
    let (nf, mf) = (n as f64, m as f64);
    if n == m + 1 {
        (2.0 * mf + 3.0).sqrt()
    } else {
        ((4.0 * nf * nf - 1.0) / ((nf - mf) * (nf + mf))).sqrt()
    }
}

/// β_nm (n ≥ m + 2; zero for n = m + 1).
#[inline]
pub fn beta(n: usize, m: usize) -> f64 {
    if n <= m + 1 {
        return 0.0;
    }
    let (nf, mf) = (n as f64, m as f64);
    ((2.0 * nf + 1.0) * (nf - 1.0 - mf) * (nf - 1.0 + mf)
        / ((2.0 * nf - 3.0) * (nf - mf) * (nf + mf)))
        .sqrt()
}

/// e_nm of the derivative relation.
#[inline]
pub fn deriv_e(n: usize, m: usize) -> f64 {
    let (nf, mf) = (n as f64, m as f64);
    if n == 0 {
        0.0
    } else {
        ((2.0 * nf + 1.0) * (nf - mf) * (nf + mf) / (2.0 * nf - 1.0)).sqrt()
    }
}

/// Values of P̄ below this are flushed to zero by the lane evaluators; harmless up to degree
/// `eval::FAST_PATH_MAX_DEGREE` (see `math::eval`).
pub(crate) const FLUSH_BELOW: f64 = 1e-290;

/// One sectoral step in every lane: Q_m^m = f · sin θ · Q_{m−1}^{m−1} with f =
/// `sectoral_factor(m)`, values below [`FLUSH_BELOW`] set to zero. Returns false when every lane
/// is zero (so are all higher orders: the caller stops).
#[inline(always)]
pub(crate) fn sectoral_step_lanes<const W: usize>(
    seed: &mut [f64; W],
    f: f64,
    s: &[f64; W],
) -> bool {
    let mut any = false;
    for k in 0..W {
        seed[k] *= f * s[k];
        if seed[k].abs() < FLUSH_BELOW {
            seed[k] = 0.0;
        } else {
            any = true;
        }
    }
    any
}

/// Factor from P̄_{m−1}^{m−1} to P̄_m^m, divided by sin θ.
#[inline]
pub fn sectoral_factor(m: usize) -> f64 {
    if m == 1 {
        3f64.sqrt()
    } else {
        ((2.0 * m as f64 + 1.0) / (2.0 * m as f64)).sqrt()
    }
}

/// P̄_m^m(θ) in extended range, given sin θ.
pub fn sectoral_x(m: usize, sin_theta: f64) -> XNum {
    let mut v = XNum::new(P00);
    for k in 1..=m {
        v = v.mul_f64(sectoral_factor(k) * sin_theta);
    }
    v
}

/// P̄_n^m(cos θ) for n = m..=lmax in extended range (`out[n − m]`). Exact to a few ulp per
/// degree; finite for any degree up to [`super::MAX_DEGREE`] and beyond.
pub fn column_x(m: usize, lmax: usize, cos_theta: f64, sin_theta: f64, out: &mut Vec<XNum>) {
    out.clear();
    if m > lmax {
        return;
    }
    let seed = sectoral_x(m, sin_theta);
    out.push(seed);
    let mut prev = XNum::ZERO;
    let mut cur = seed;
    for n in m + 1..=lmax {
        let next = XNum::lin2(alpha(n, m) * cos_theta, cur, -beta(n, m), prev);
        out.push(next);
        prev = cur;
        cur = next;
    }
}

/// P̄_n^m(cos θ) for n = m..=lmax at an angle, in extended range. Near the poles the rounding
/// of cos θ to a double would shift every term coherently (relative error ~n²ε/θ at degree n), so
/// the recurrence is written with u = 1 − cos θ = 2 sin²(θ/2), computed from θ:
/// α x P = α (P − u P); the southern hemisphere uses P̄_n^m(−x) = (−1)^{n+m} P̄_n^m(x).
pub fn column_x_theta(m: usize, lmax: usize, theta: f64, out: &mut Vec<XNum>) {
    out.clear();
    if m > lmax {
        return;
    }
    let south = theta > PI / 2.0;
    let t = if south { (PI - theta) + PI_LO } else { theta };
    let (c, s) = (t.cos(), t.sin());
    let half = (0.5 * t).sin();
    let u = 2.0 * half * half;
    let seed = sectoral_x(m, s);
    if m <= DD_MAX_ORDER && seed.e == 0 && seed.f.abs() > 1e-280 {
        column_dd(m, lmax, c, u, s, out);
    } else {
        column_scaled(m, lmax, c, u, seed, out);
    }
    if south {
        for (k, v) in out.iter_mut().enumerate() {
            if k % 2 == 1 {
                v.f = -v.f;
            }
        }
    }
}

/// Orders up to this use double-double columns in [`column_x_theta`]: near the poles the
/// forward recurrence of low orders accumulates rounding coherently (error ~n²ε/6 at x ≈ ±1).
const DD_MAX_ORDER: usize = 16;

fn column_dd(m: usize, lmax: usize, c: f64, u: f64, s: f64, out: &mut Vec<XNum>) {
    use super::double_double::Dd;
    let one = Dd(1.0, 0.0);
    let x = if c > 0.5 {
        one.add(Dd(-u, 0.0))
    } else {
        Dd(c, 0.0)
    };
    let four_pi = Dd(4.0 * PI, 4.0 * PI_LO);
    let mut seed = one.div(four_pi.sqrt());
    for k in 1..=m {
        let kf = k as f64;
        let f = if k == 1 {
            Dd(3.0, 0.0).sqrt()
        } else {
            Dd(2.0 * kf + 1.0, 0.0).div_f(2.0 * kf).sqrt()
        };
        seed = seed.mul(f).mul_f(s);
    }
    out.push(XNum::new(seed.0));
    let mf = m as f64;
    let mut prev = Dd(0.0, 0.0);
    let mut cur = seed;
    for n in m + 1..=lmax {
        let nf = n as f64;
        let den = (nf - mf) * (nf + mf);
        let a = Dd(4.0 * nf * nf - 1.0, 0.0).div_f(den).sqrt();
        let mut next = a.mul(x.mul(cur));
        if n >= m + 2 {
            let b = Dd((2.0 * nf + 1.0) * (nf - 1.0 - mf) * (nf - 1.0 + mf), 0.0)
                .div_f((2.0 * nf - 3.0) * den)
                .sqrt();
            next = next.add(b.mul(prev).neg());
        }
        out.push(XNum::new(next.0));
        prev = cur;
        cur = next;
    }
}

fn column_scaled(m: usize, lmax: usize, c: f64, u: f64, seed: XNum, out: &mut Vec<XNum>) {
    out.push(seed);
    let mut prev = XNum::ZERO;
    let mut cur = seed;
    for n in m + 1..=lmax {
        let xc = if c > 0.5 {
            XNum {
                f: cur.f - u * cur.f,
                e: cur.e,
            }
        } else {
            XNum {
                f: c * cur.f,
                e: cur.e,
            }
        };
        let next = XNum::lin2(alpha(n, m), xc, -beta(n, m), prev);
        out.push(next);
        prev = cur;
        cur = next;
    }
}

/// P̄_n^m(cos θ) as an [`XNum`] (exact extended range). θ in [0, π].
pub fn pbar_x(n: usize, m: usize, theta: f64) -> XNum {
    let mut col = Vec::with_capacity(n + 1 - m.min(n));
    column_x_theta(m, n, theta, &mut col);
    col.last().copied().unwrap_or(XNum::ZERO)
}

/// P̄_n^m(cos θ) as an `f64` (0 where it underflows).
pub fn pbar(n: usize, m: usize, theta: f64) -> f64 {
    if m > n {
        return 0.0;
    }
    pbar_x(n, m, theta).to_f64()
}

/// dP̄_n^m/dθ as an `f64`, finite at the poles (uses P̄/sin θ for m ≥ 1 and the m = 1 relation
/// dP̄_n^0/dθ = −sqrt(n(n + 1)/2) P̄_n^1 for m = 0).
pub fn dpbar_dtheta(n: usize, m: usize, theta: f64) -> f64 {
    if m > n {
        return 0.0;
    }
    if m == 0 {
        if n == 0 {
            return 0.0;
        }
        let nf = n as f64;
        return -(nf * (nf + 1.0) / 2.0).sqrt() * pbar(n, 1, theta);
    }
    let (c, s) = cos_sin_accurate(theta);
    // Q = P̄/sin θ, same recurrence in n, seed P̄_m^m / sin θ.
    let mut seed = XNum::new(P00);
    for k in 1..=m {
        let f = sectoral_factor(k) * if k == 1 { 1.0 } else { s };
        seed = seed.mul_f64(f);
    }
    let mut prev = XNum::ZERO;
    let mut cur = seed;
    for k in m + 1..=n {
        let next = XNum::lin2(alpha(k, m) * c, cur, -beta(k, m), prev);
        prev = cur;
        cur = next;
    }
    let nf = n as f64;
    XNum::lin2(nf * c, cur, -deriv_e(n, m), prev).to_f64()
}

/// π − f64(π).
const PI_LO: f64 = 1.224_646_799_147_353_2e-16;

/// cos θ and sin θ with full relative accuracy near both poles.
#[inline]
pub fn cos_sin_accurate(theta: f64) -> (f64, f64) {
    if theta <= PI / 2.0 {
        (theta.cos(), theta.sin())
    } else {
        // π − θ with the low part of π, so sin θ keeps its relative accuracy next to θ = π.
        let t = (PI - theta) + PI_LO;
        (-t.cos(), t.sin())
    }
}

/// All P̄_n^m for n ≤ lmax at one θ, in triangular layout `n(n+1)/2 + m`, as `f64`
/// (values below the `f64` range are 0). Used by reference evaluation and tests.
pub fn pbar_triangle(lmax: usize, theta: f64, out: &mut Vec<f64>) {
    let (c, s) = cos_sin_accurate(theta);
    out.clear();
    out.resize((lmax + 1) * (lmax + 2) / 2, 0.0);
    let mut col = Vec::with_capacity(lmax + 1);
    for m in 0..=lmax {
        column_x(m, lmax, c, s, &mut col);
        for (k, v) in col.iter().enumerate() {
            let n = m + k;
            out[n * (n + 1) / 2 + m] = v.to_f64();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed forms: P̄_1^0 = sqrt(3/4π) x, P̄_2^0 = sqrt(5/4π)(3x²−1)/2,
    /// P̄_2^1 = sqrt(2·5/4π/6)·3xs, P̄_2^2 = sqrt(2·5/4π/24)·3s².
    #[test]
    fn low_degree_closed_forms() {
        let t: f64 = 0.7;
        let (x, s) = (t.cos(), t.sin());
        let k = 1.0 / (4.0 * PI);
        let cases = [
            (0, 0, k.sqrt()),
            (1, 0, (3.0 * k).sqrt() * x),
            (1, 1, (2.0 * 3.0 * k / 2.0).sqrt() * s),
            (2, 0, (5.0 * k).sqrt() * 0.5 * (3.0 * x * x - 1.0)),
            (2, 1, (2.0 * 5.0 * k / 6.0).sqrt() * 3.0 * x * s),
            (2, 2, (2.0 * 5.0 * k / 24.0).sqrt() * 3.0 * s * s),
        ];
        for (n, m, v) in cases {
            let got = pbar(n, m, t);
            assert!((got - v).abs() < 1e-15, "n={n} m={m} got={got} want={v}");
        }
    }

    #[test]
    fn derivative_matches_finite_difference() {
        for &(n, m) in &[(1usize, 0usize), (5, 0), (5, 3), (20, 1), (20, 20), (40, 7)] {
            for &t in &[0.3f64, 1.2, 2.9] {
                let h = 1e-6;
                let fd = (pbar(n, m, t + h) - pbar(n, m, t - h)) / (2.0 * h);
                let d = dpbar_dtheta(n, m, t);
                assert!(
                    (fd - d).abs() < 1e-6 * (1.0 + d.abs()),
                    "n={n} m={m} t={t} fd={fd} d={d}"
                );
            }
        }
    }

    #[test]
    fn finite_to_degree_ten_thousand() {
        for &t in &[1e-6, 1e-3, 0.5, PI / 2.0, 3.0] {
            for &m in &[0usize, 1, 5000, 9999, 10000] {
                let v = pbar_x(10000, m, t);
                assert!(v.f.is_finite(), "t={t} m={m}");
            }
        }
    }
}
