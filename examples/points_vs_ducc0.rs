//! Pointwise evaluation at degree N on the problem written by
//! `benches/python/ducc0_points.py --dump DIR` (the same coefficients and directions ducc0 is
//! timed on): thread CPU time of `PointEvaluator`'s batch calls on every kernel path this CPU
//! has, and the error against the script's 40-digit mpmath reference.
//!
//! ```sh
//! OMP_NUM_THREADS=1 python benches/python/ducc0_points.py --dump /tmp/prob --repeats 11
//! cargo run --release --example points_vs_ducc0 -- /tmp/prob 11
//! ```

use shtool::cli::bench::thread_cpu_seconds;
use shtool::math::eval::RGrad;
use shtool::math::simd::{supported_isas, with_isa};
use shtool::math::{PointEvaluator, ShCoeffs};

fn read_f64(path: &std::path::Path) -> Vec<f64> {
    let bytes = std::fs::read(path)
        .unwrap_or_else(|e| panic!("{}: {e} (run ducc0_points.py --dump first)", path.display()));
    bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

/// Median, min, max of `reps` timed calls (thread CPU time) after one warm-up call.
fn time(reps: usize, mut f: impl FnMut()) -> (f64, f64, f64) {
    f();
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let t0 = thread_cpu_seconds();
            f();
            thread_cpu_seconds() - t0
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[t.len() / 2], t[0], t[t.len() - 1])
}

fn main() {
    let mut args = std::env::args().skip(1);
    let dir = std::path::PathBuf::from(args.next().unwrap_or_else(|| "/tmp/prob".into()));
    let reps: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(11);
    let raw = read_f64(&dir.join("coeffs.f64"));
    let l = raw[0] as usize;
    let z = &raw[1..];
    let at = |n: usize, m: usize| {
        let i = 2 * (n * (n + 1) / 2 + m);
        (z[i], z[i + 1])
    };
    let c = ShCoeffs::from_complex_cs(l, |n, m| {
        let (re, im) = at(n, m.unsigned_abs() as usize);
        if m >= 0 {
            (re, im)
        } else if m % 2 == 0 {
            (re, -im)
        } else {
            (-re, im)
        }
    })
    .expect("finite coefficients");
    let pts = read_f64(&dir.join("points.f64"));
    let dirs: Vec<(f64, f64)> = pts.chunks_exact(2).map(|p| (p[0], p[1])).collect();
    let vecs: Vec<[f64; 3]> = dirs
        .iter()
        .map(|&(t, p)| [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()])
        .collect();
    let refs = read_f64(&dir.join("ref.f64"));
    let k = refs.len() / 3;
    let rmax = (0..k).map(|i| refs[3 * i].abs()).fold(0.0, f64::max);
    let ev_new = PointEvaluator::new(&c);
    let ev_old = ev_new.clone().legendre_only();
    let npts = dirs.len();
    println!("degree {l}, {npts} directions, reference at the first {k} (max |r| {rmax:.3})");
    for (isa, ev, form) in supported_isas()
        .into_iter()
        .flat_map(|i| [(i, &ev_new, "chebyshev"), (i, &ev_old, "legendre")])
    {
        with_isa(isa, || {
            let mut out = vec![0.0; npts];
            let mut g = vec![RGrad::default(); npts];
            let report = |name: &str, (med, lo, hi): (f64, f64, f64), err: f64, gerr: f64| {
                let rate = |t: f64| npts as f64 / t / 1e6;
                println!(
                    "{:9} {form:9} {name:19} {:6.2} M points/s (median of {reps}; {:.2}-{:.2})  \
                     max|r err| {err:.2e} (rel {:.2e})  max|grad err| {gerr:.2e}",
                    isa.name(),
                    rate(med),
                    rate(hi),
                    rate(lo),
                    err / rmax
                );
            };
            let r_err = |out: &[f64]| {
                (0..k)
                    .map(|i| (out[i] - refs[3 * i]).abs())
                    .fold(0.0, f64::max)
            };
            let g_err = |g: &[RGrad]| {
                (0..k)
                    .map(|i| {
                        (g[i].r - refs[3 * i]).abs().max(
                            (g[i].dr_dtheta - refs[3 * i + 1])
                                .abs()
                                .max((g[i].dr_dphi - refs[3 * i + 2]).abs()),
                        )
                    })
                    .fold(0.0, f64::max)
            };
            let t = time(reps, || ev.eval_batch(&dirs, &mut out));
            report("r (θ, φ)", t, r_err(&out), f64::NAN);
            let t = time(reps, || ev.eval_dirs(&vecs, &mut out));
            report("r (vectors)", t, r_err(&out), f64::NAN);
            let t = time(reps, || ev.eval_grad_batch(&dirs, &mut g));
            report("r + grad (θ, φ)", t, f64::NAN, g_err(&g));
            let t = time(reps, || ev.eval_grad_dirs(&vecs, &mut g));
            report("r + grad (vectors)", t, f64::NAN, g_err(&g));
        });
    }
}
