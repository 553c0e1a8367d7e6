//! Planning of the recurrences: the rescaled three-term recurrence of each order and the
//! extended-range seed of every (order, ring pair), with the polar skipping of terms below
//! 2^-400.

use super::*;

/// Append the rescaled recurrence of order `m` to `a`, `s` (index k = n − m, k = 0..=lmax − m).
///
/// The normalised recurrence is P̄_n = α_n x P̄_{n−1} − β_n P̄_{n−2}. With P̄_n = s_n Q_n and
/// s_n = β_n s_{n−2} it becomes Q_n = a_n x Q_{n−1} − Q_{n−2}, a_n = α_n s_{n−1} / s_n, which
/// saves one multiply per lane and degree in the kernels; the coefficients are multiplied by s_n
/// once per call instead. s_m = s_{m+1} = 1 (β_{m+1} = 0: that step has no P̄_{m−1} term). Each
/// β_n ≈ 1 and s_n stays within [0.1, 1.2] up to degree 10 000 (a slowly varying product), so the
/// rescaling neither overflows nor costs accuracy: the rounding per step is that of a_n x, as
/// before that of α_n x and β_n P̄_{n−2}.
pub(super) fn rescaled_recurrence(m: usize, lmax: usize, a: &mut Vec<f64>, s: &mut Vec<f64>) {
    let k0 = s.len();
    for n in m..=lmax {
        let k = n - m;
        let sn = if k < 2 {
            1.0
        } else {
            beta(n, m) * s[k0 + k - 2]
        };
        s.push(sn);
        a.push(if k == 0 {
            0.0
        } else {
            alpha(n, m) * s[k0 + k - 1] / sn
        });
    }
}

/// Where each (m, ring pair) recurrence reaches 2^-480; extended-range seeds (Fukushima 2012).
/// Runs the rescaled recurrence (coefficients `al`, layout `rec_offset`) in X-number form, so
/// the seeds are Q = P̄ / s directly; the start is where |Q| (within a factor 10 of |P̄|) reaches
/// 2^-480.
pub(super) fn compute_seeds(
    lmax: usize,
    geom: &GlGeometry,
    npairs: usize,
    npad: usize,
    rec_offset: &[usize],
    al: &[f64],
) -> Seeds {
    let total = (lmax + 1) * npad;
    let mut n0 = vec![NEVER; total];
    let mut prev = vec![0.0; total];
    let mut cur = vec![0.0; total];
    for j in 0..npairs {
        let x = geom.gl.cos_theta[j];
        let s = geom.gl.sin_theta[j];
        let mut sect = XNum::new(P00);
        for m in 0..=lmax {
            if m > 0 {
                sect = sect.mul_f64(sectoral_factor(m) * s);
            }
            let idx = m * npad + j;
            if sect.f == 0.0 {
                break;
            }
            let off = rec_offset[m];
            let al = &al[off..off + lmax + 1 - m];
            // Q_m = P̄_m^m (s_m = 1)
            let first = if sect.e == 0 {
                Some((m, 0.0, sect.f))
            } else {
                first_representable(m, x, sect, al)
            };
            if let Some((n, p, c)) = first.and_then(|f| seed_degree(m, x, f, al)) {
                n0[idx] = n as u32;
                prev[idx] = p;
                cur[idx] = c;
            }
        }
    }
    Seeds { n0, prev, cur }
}

/// The first degree n at which the X-number recurrence of order m from the sectoral value
/// `sect` (exponent < 0) reaches |Q_n| ≥ 2^-480, with (n, Q_{n−1}, Q_n) as plain doubles.
pub(super) fn first_representable(
    m: usize,
    x: f64,
    sect: XNum,
    al: &[f64],
) -> Option<(usize, f64, f64)> {
    let (mut pv, mut cv, mut e) = (0.0f64, sect.f, sect.e);
    for (k, &a) in al.iter().enumerate().skip(1) {
        let nv = a * x * cv - pv;
        pv = cv;
        cv = nv;
        if cv.abs() >= SQRT_BIG {
            cv *= BIG_INV;
            pv *= BIG_INV;
            e += 1;
            if e == 0 {
                return Some((m + k, pv, cv));
            }
        }
    }
    None
}

/// Polar skipping: where the kernels start the recurrence of one (m, ring pair), given the first
/// representable degree `first` = (n, Q_{n−1}, Q_n). Every degree before the returned start has
/// |P̄_n^m| < SKIP_BELOW (|Q| < SKIP_BELOW / 2 and s_n ≤ 1.2, see [`rescaled_recurrence`]), so
/// the terms left out change each ring value by less than SKIP_BELOW · Σ|c| ≈ 4e-121 · Σ|c|,
/// far below the rounding of the sum (≥ 1e-16 · max|c|) for any degree this code accepts. Within
/// that freedom the start is moved to a multiple of SEED_ALIGN degrees where possible, so the
/// lanes of a block share few start degrees (each distinct one costs a break in the kernel's
/// plain loop). `None`: the lane stays below SKIP_BELOW up to `lmax` and is skipped entirely.
pub(super) fn seed_degree(
    m: usize,
    x: f64,
    first: (usize, f64, f64),
    al: &[f64],
) -> Option<(usize, f64, f64)> {
    let lmax = m + al.len() - 1;
    let below = SKIP_BELOW / 2.0;
    let mut start = first;
    let (mut n, mut p, mut c) = first;
    while c.abs() < below {
        // every degree ≤ n is below the threshold: the recurrence may start at n + 1
        if n == lmax {
            return None;
        }
        n += 1;
        let nv = al[n - m] * x * c - p;
        p = c;
        c = nv;
        if n % SEED_ALIGN == 0 {
            start = (n, p, c);
        }
    }
    Some(start)
}

/// The next seed degree after `n` in a block (NEVER if none).
#[inline(always)]
pub(super) fn next_after<const L: usize>(n0: &[u32; L], n: usize) -> usize {
    let mut best = NEVER as usize;
    for &v in n0 {
        let v = v as usize;
        if v > n && v < best {
            best = v;
        }
    }
    best
}
