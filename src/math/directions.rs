//! Near-uniform directions on the unit sphere: the Fibonacci (golden-angle) spiral.
//!
//! Point i of n (i = 0…n−1) has z_i = 1 − (2i + 1)/n (equal-area bands, so neither pole is a
//! point) and azimuth φ_i = i·π(3 − √5) reduced to [0, 2π). θ is the polar angle from +z.

use std::f64::consts::PI;

/// The golden angle π(3 − √5) in radians.
pub const GOLDEN_ANGLE: f64 = PI * (3.0 - 2.236_067_977_499_79);

/// (θ, φ) of point `i` of an `n`-point spiral (radians, θ ∈ (0, π), φ ∈ [0, 2π)).
pub fn fibonacci_angles_at(i: usize, n: usize) -> (f64, f64) {
    let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
    (
        z.clamp(-1.0, 1.0).acos(),
        (GOLDEN_ANGLE * i as f64).rem_euclid(2.0 * PI),
    )
}

/// Unit vector of point `i` of an `n`-point spiral.
pub fn fibonacci_direction_at(i: usize, n: usize) -> [f64; 3] {
    let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (s, c) = (GOLDEN_ANGLE * i as f64).sin_cos();
    [r * c, r * s, z]
}

/// The `n` unit vectors of the spiral.
pub fn fibonacci_directions(n: usize) -> Vec<[f64; 3]> {
    (0..n).map(|i| fibonacci_direction_at(i, n)).collect()
}

/// The `n` (θ, φ) pairs of the spiral.
pub fn fibonacci_angles(n: usize) -> Vec<(f64, f64)> {
    (0..n).map(|i| fibonacci_angles_at(i, n)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_angle_and_agreement_of_both_forms() {
        assert!((GOLDEN_ANGLE - PI * (3.0 - 5f64.sqrt())).abs() < 1e-15);
        let n = 257;
        for (i, d) in fibonacci_directions(n).iter().enumerate() {
            let (t, p) = fibonacci_angles_at(i, n);
            let e = [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()];
            for k in 0..3 {
                assert!((d[k] - e[k]).abs() < 1e-12, "{i}: {d:?} {e:?}");
            }
            assert!((d[0] * d[0] + d[1] * d[1] + d[2] * d[2] - 1.0).abs() < 1e-14);
            assert!((0.0..2.0 * PI).contains(&p));
        }
    }

    #[test]
    fn near_uniform() {
        // the mean of the unit vectors vanishes and their second moment is 𝟙/3 to O(1/n)
        let n = 2000;
        let d = fibonacci_directions(n);
        for k in 0..3 {
            let m: f64 = d.iter().map(|v| v[k]).sum::<f64>() / n as f64;
            let m2: f64 = d.iter().map(|v| v[k] * v[k]).sum::<f64>() / n as f64;
            assert!(m.abs() < 2e-3, "mean {k}: {m}");
            assert!((m2 - 1.0 / 3.0).abs() < 2e-3, "second moment {k}: {m2}");
        }
    }
}
