//! Round trip synthesis → analysis of random coefficients, with timings.
//! `cargo run --release --example sht_roundtrip -- 1000 [threads]`
use shtool::math::sht::{ShtOptions, ShtPlan};
use shtool::math::{GlGrid, ShCoeffs};
use std::time::Instant;

fn main() {
    let l: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let threads: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let t0 = Instant::now();
    let plan = ShtPlan::with_options(
        l,
        ShtOptions {
            grid_band_limit: None,
            threads,
        },
    )
    .unwrap();
    let tplan = t0.elapsed().as_secs_f64();
    let mut c = ShCoeffs::zeros(l);
    let mut s = 12345u64;
    for n in 0..=l {
        for m in 0..=n {
            for sign in [1i64, -1] {
                if m == 0 && sign < 0 {
                    continue;
                }
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let v = ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
                c.set(n, sign * m as i64, v).unwrap();
            }
        }
    }
    let mut ws = plan.workspace();
    let mut g = GlGrid::zeros(plan.geometry().clone());
    let mut back = ShCoeffs::zeros(l);
    let mut ts = vec![];
    let mut ta = vec![];
    for _ in 0..5 {
        let t = Instant::now();
        plan.synthesis_into(&c, &mut g, &mut ws).unwrap();
        ts.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        plan.analysis_into(&g, &mut back, &mut ws).unwrap();
        ta.push(t.elapsed().as_secs_f64());
    }
    ts.sort_by(f64::total_cmp);
    ta.sort_by(f64::total_cmp);
    let err = back.max_abs_diff(&c);
    println!(
        "L={l} threads={threads} plan={tplan:.3}s synthesis={:.4}s analysis={:.4}s max_err/max|c|={:.2e}",
        ts[2],
        ta[2],
        err / c.max_abs()
    );
}
