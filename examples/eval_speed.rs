use shtool::math::{PointEvaluator, ShCoeffs};
use std::time::Instant;
fn main() {
    let l: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let mut c = ShCoeffs::zeros(l);
    for n in 0..=l {
        for m in 0..=n {
            c.set(n, m as i64, 1.0 / (1.0 + n as f64)).unwrap();
        }
    }
    let ev = PointEvaluator::new(&c);
    let npts = 200_000;
    let dirs: Vec<(f64, f64)> = (0..npts)
        .map(|i| {
            let u = (i as f64 + 0.5) / npts as f64;
            ((1.0 - 2.0 * u).acos(), i as f64 * 2.399963)
        })
        .collect();
    let vecs: Vec<[f64; 3]> = dirs
        .iter()
        .map(|&(t, p)| [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()])
        .collect();
    let mut out = vec![0.0; npts];
    let mut outg = vec![shtool::math::eval::RGrad::default(); npts];
    for (name, f) in [("value(theta,phi)", 0), ("value(vector)", 1), ("grad", 2)] {
        let mut ts = vec![];
        for _ in 0..7 {
            let t = Instant::now();
            match f {
                0 => ev.eval_batch(&dirs, &mut out),
                1 => ev.eval_dirs(&vecs, &mut out),
                _ => ev.eval_grad_batch(&dirs, &mut outg),
            }
            ts.push(t.elapsed().as_secs_f64());
        }
        ts.sort_by(f64::total_cmp);
        println!(
            "L={l} {name}: {:.2} M points/s (median of 7)",
            npts as f64 / ts[3] / 1e6
        );
    }
}
