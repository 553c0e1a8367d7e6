use super::*;
use crate::math::legendre::pbar;

fn random_coeffs(l: usize, seed: u64) -> ShCoeffs {
    let mut c = ShCoeffs::zeros(l);
    let mut s = seed;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    for n in 0..=l {
        for m in 0..=n {
            c.set(n, m as i64, rnd()).unwrap();
            if m > 0 {
                c.set(n, -(m as i64), rnd()).unwrap();
            }
        }
    }
    c
}

#[test]
fn synthesis_matches_direct_sum() {
    let l = 13;
    let c = random_coeffs(l, 3);
    let plan = ShtPlan::new(l).unwrap();
    let g = plan.synthesis(&c).unwrap();
    let geom = plan.geometry();
    for &(i, j) in &[(0usize, 0usize), (3, 5), (7, 11), (13, 26)] {
        let (t, p) = (geom.gl.theta[i], geom.phi[j]);
        let mut r = 0.0;
        for n in 0..=l {
            for m in 0..=n {
                r += pbar(n, m, t)
                    * (c.a(n, m) * (m as f64 * p).cos() + c.b(n, m) * (m as f64 * p).sin());
            }
        }
        let got = g.values[i * geom.nlon + j];
        assert!((got - r).abs() < 1e-12, "({i},{j}) got {got} want {r}");
    }
}

#[test]
fn round_trip_exact() {
    for &l in &[0usize, 1, 2, 7, 16, 33, 64] {
        let c = random_coeffs(l, l as u64 + 1);
        for threads in [1, 2] {
            let plan = ShtPlan::with_options(
                l,
                ShtOptions {
                    grid_band_limit: None,
                    threads,
                },
            )
            .unwrap();
            let back = plan.analysis(&plan.synthesis(&c).unwrap()).unwrap();
            let err = back.max_abs_diff(&c);
            assert!(err < 1e-13, "l={l} threads={threads} err={err}");
        }
    }
}

/// High enough that polar skipping and the seed alignment are active (the lanes nearest the
/// poles start late or not at all for m near the degree).
#[test]
fn round_trip_with_polar_skipping() {
    let l = 400;
    let c = random_coeffs(l, 5);
    let plan = ShtPlan::new(l).unwrap();
    let skipped = (0..=l)
        .flat_map(|m| (0..plan.npairs).map(move |j| m * plan.npad + j))
        .filter(|&i| plan.seeds.n0[i] == NEVER)
        .count();
    assert!(skipped > plan.npairs, "skipping inactive: {skipped}");
    let back = plan.analysis(&plan.synthesis(&c).unwrap()).unwrap();
    let err = back.max_abs_diff(&c);
    // rounding of ~400-term sums of values up to ~20 (|c| ≤ 1): ~2e-13
    assert!(err < 1e-12, "err={err}");
}

/// Ring-pair counts whose last block is partly padding (51, 101 pairs: the AVX-512 kernel then
/// runs 3 and 1 vectors of lanes), with two threads too.
#[test]
fn round_trip_partial_blocks() {
    for &l in &[100usize, 201] {
        let c = random_coeffs(l, l as u64 + 7);
        for threads in [1, 2] {
            let opts = ShtOptions {
                grid_band_limit: None,
                threads,
            };
            let plan = ShtPlan::with_options(l, opts).unwrap();
            let back = plan.analysis(&plan.synthesis(&c).unwrap()).unwrap();
            let err = back.max_abs_diff(&c);
            assert!(err < 1e-12, "l={l} threads={threads} err={err}");
        }
    }
}

/// Coefficients of a lower degree than the plan's are zero-padded.
#[test]
fn synthesis_of_lower_degree() {
    let (l, deg) = (40, 23);
    let c = random_coeffs(deg, 11);
    let mut padded = ShCoeffs::zeros(l);
    for n in 0..=deg {
        for m in -(n as i64)..=n as i64 {
            padded.set(n, m, c.get(n, m).unwrap()).unwrap();
        }
    }
    let plan = ShtPlan::new(l).unwrap();
    let (g, h) = (
        plan.synthesis(&c).unwrap(),
        plan.synthesis(&padded).unwrap(),
    );
    assert_eq!(g.values, h.values);
}

#[test]
fn oversampled_grid_analysis() {
    let c = random_coeffs(10, 9);
    let plan = ShtPlan::with_options(
        10,
        ShtOptions {
            grid_band_limit: Some(25),
            threads: 1,
        },
    )
    .unwrap();
    let back = plan.analysis(&plan.synthesis(&c).unwrap()).unwrap();
    let err = back
        .a_slice()
        .iter()
        .zip(c.a_slice())
        .map(|(u, v)| (u - v).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-13);
}
