//! Global Bernstein sums against sampled derivatives of real particles (ma165): how far the
//! certified global bounds of |∇r| and of the second derivative along great circles are above
//! the true values. Usage: `cargo run --release --example contact_derivatives`.

use shtool::math::PointEvaluator;
use shtool::shape::truncations::degree_sup_bounds;
use std::path::PathBuf;

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist");
    for deg in [10usize, 20, 30] {
        for i in 1..=3 {
            let p = shtool::dem::reference::nist_particle(&root, "ma165", i, deg)
                .unwrap_or_else(|e| panic!("{e}"));
            let c = p.coeffs();
            let rbar = c.mean();
            let sup = degree_sup_bounds(c);
            let s = |k: i32| -> f64 {
                sup.iter()
                    .enumerate()
                    .map(|(n, v)| (n as f64).powi(k) * v)
                    .sum::<f64>()
                    / rbar
            };
            let ev = PointEvaluator::new(c);
            let (nt, np) = (400, 800);
            let (mut gmax, mut hmax) = (0.0f64, 0.0f64);
            let mut hs = Vec::new();
            for it in 0..nt {
                let t = (it as f64 + 0.5) * std::f64::consts::PI / nt as f64;
                let (st, ct) = t.sin_cos();
                for ip in 0..np {
                    let ph = ip as f64 * std::f64::consts::TAU / np as f64;
                    let d = ev.eval_d2(t, ph);
                    let g = d.r_t.hypot(d.r_p / st);
                    let cot = ct / st;
                    let h11 = d.r_tt;
                    let h12 = (d.r_tp - cot * d.r_p) / st;
                    let h22 = d.r_pp / (st * st) + cot * d.r_t;
                    let h =
                        0.5 * (h11 + h22).abs() + (0.25 * (h11 - h22).powi(2) + h12 * h12).sqrt();
                    gmax = gmax.max(g);
                    hmax = hmax.max(h);
                    hs.push(h);
                }
            }
            hs.sort_by(f64::total_cmp);
            println!(
                "deg {deg} ma165-{i}: L {:.2} S2 {:.1} S3 {:.0} (r̄) | sampled max|∇r| {:.3} max‖H‖ {:.2} median ‖H‖ {:.2} p99 {:.2}",
                s(1),
                s(2),
                s(3),
                gmax / rbar,
                hmax / rbar,
                hs[hs.len() / 2] / rbar,
                hs[hs.len() * 99 / 100] / rbar
            );
        }
    }
}
