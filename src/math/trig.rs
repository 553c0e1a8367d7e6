//! Sine and cosine of a lane array of angles, written so that the vectoriser keeps every lane in
//! one register (no table, no branch per lane).
//!
//! Reduction: q = nearest integer to x·2/π, r = x − q·π/2 with π/2 split into three parts of
//! 33 significant bits (Cody & Waite), so each product q·part is exact for |q| < 2^20; r keeps
//! its relative accuracy next to every multiple of π/2 (θ close to π gives sin θ to full
//! relative accuracy, as the recurrences near the south pole need). Polynomials: the minimax
//! approximations of fdlibm's `__kernel_sin` and `__kernel_cos` on [−π/4, π/4] (Sun
//! Microsystems, 1993; error below one ulp). Angles with |x| ≥ `REDUCE_LIMIT`, infinities and
//! NaN are left to the caller (`in_range` tells).

/// Largest |angle| the three-part reduction handles exactly (2^19 · π/2).
pub(crate) const REDUCE_LIMIT: f64 = 823_549.664_582_431_7;

const PIO2_1: f64 = 1.570_796_326_734_125_6; // first 33 bits of π/2
const PIO2_2: f64 = 6.077_100_506_303_966e-11; // next 33 bits
const PIO2_3: f64 = 2.022_266_248_711_166_5e-21; // next 33 bits
const PIO2_3T: f64 = 8.478_427_660_368_9e-32; // π/2 − (PIO2_1 + PIO2_2 + PIO2_3)
/// 1.5 · 2^52: adding it rounds to the nearest integer (|v| < 2^51) and leaves that integer in
/// the low mantissa bits.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

const S1: f64 = -0.16666666666666632;
const S2: f64 = 0.00833333333332249;
const S3: f64 = -0.0001984126982985795;
const S4: f64 = 2.7557313707070068e-06;
const S5: f64 = -2.5050760253406863e-08;
const S6: f64 = 1.58969099521155e-10;
const C1: f64 = 0.0416666666666666;
const C2: f64 = -0.001388888888887411;
const C3: f64 = 2.480158728947673e-05;
const C4: f64 = -2.7557314351390663e-07;
const C5: f64 = 2.087572321298175e-09;
const C6: f64 = -1.1359647557788195e-11;

/// True when every lane can go through [`sin_cos_lanes`].
#[inline(always)]
pub(crate) fn in_range<const N: usize>(x: &[f64; N]) -> bool {
    let mut ok = true;
    for v in x {
        ok &= v.abs() < REDUCE_LIMIT;
    }
    ok
}

/// (sin x, cos x) in every lane; |x| < [`REDUCE_LIMIT`] (see [`in_range`]).
#[inline(always)]
pub(crate) fn sin_cos_lanes<const N: usize>(x: &[f64; N], sin: &mut [f64; N], cos: &mut [f64; N]) {
    for k in 0..N {
        let v = x[k];
        let shifted = v * std::f64::consts::FRAC_2_PI + ROUND_MAGIC;
        let quadrant = shifted.to_bits() & 3;
        let q = shifted - ROUND_MAGIC;
        let r = ((v - q * PIO2_1) - q * PIO2_2) - q * PIO2_3;
        let r = r - q * PIO2_3T;
        let z = r * r;
        let ps = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
        let sr = r + z * r * (S1 + z * ps);
        let pc = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
        let hz = 0.5 * z;
        let w = 1.0 - hz;
        let cr = w + (((1.0 - w) - hz) + z * pc);
        let swap = quadrant & 1 != 0;
        let (s0, c0) = if swap { (cr, sr) } else { (sr, cr) };
        // quadrant 2, 3 negate the sine; 1, 2 the cosine
        let sneg = (quadrant & 2) << 62;
        let cneg = ((quadrant + 1) & 2) << 62;
        sin[k] = f64::from_bits(s0.to_bits() ^ sneg);
        cos[k] = f64::from_bits(c0.to_bits() ^ cneg);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_libm_to_an_ulp_and_keeps_relative_accuracy_near_multiples_of_half_pi() {
        let mut xs: Vec<f64> = (0..4000).map(|i| -20.0 + i as f64 * 0.01037).collect();
        let pi = std::f64::consts::PI;
        xs.extend([
            0.0,
            1e-300,
            1e-9,
            pi,
            pi - 1e-12,
            0.5 * pi,
            2.0 * pi,
            -pi,
            1e5 + 0.3,
        ]);
        for chunk in xs.chunks(4) {
            let mut a = [0.0; 4];
            a[..chunk.len()].copy_from_slice(chunk);
            let (mut s, mut c) = ([0.0; 4], [0.0; 4]);
            sin_cos_lanes(&a, &mut s, &mut c);
            for k in 0..chunk.len() {
                let (ws, wc) = a[k].sin_cos();
                let ulp = |w: f64| (w.abs() * f64::EPSILON).max(f64::MIN_POSITIVE);
                assert!(
                    (s[k] - ws).abs() <= 2.0 * ulp(ws),
                    "sin {}: {} vs {ws}",
                    a[k],
                    s[k]
                );
                assert!(
                    (c[k] - wc).abs() <= 2.0 * ulp(wc),
                    "cos {}: {} vs {wc}",
                    a[k],
                    c[k]
                );
            }
        }
        // sin(π − δ) for the double nearest π: the reduction recovers π − f64(π) = 1.2246e-16
        let (mut s, mut c) = ([0.0; 1], [0.0; 1]);
        sin_cos_lanes(&[pi], &mut s, &mut c);
        assert!((s[0] - 1.224_646_799_147_353_2e-16).abs() < 1e-31 && c[0] == -1.0);
        assert!(!in_range(&[f64::NAN]) && !in_range(&[1e6]) && in_range(&[-8e5]));
    }
}
