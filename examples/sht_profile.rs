//! Repeated synthesis or analysis at one degree, for profilers (`perf record`).
//! `cargo run --release --example sht_profile -- synthesis|analysis 1000 [calls]`
use shtool::math::sht::ShtPlan;
use shtool::math::{GlGrid, ShCoeffs};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let op = args.get(1).map(String::as_str).unwrap_or("synthesis");
    let l: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let calls: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(20);
    let plan = ShtPlan::new(l).unwrap();
    let mut c = ShCoeffs::zeros(l);
    for n in 0..=l {
        for m in 0..=n {
            c.set(n, m as i64, 1.0 / (1.0 + n as f64)).unwrap();
        }
    }
    let mut g = GlGrid::zeros(plan.geometry().clone());
    let mut ws = plan.workspace();
    plan.synthesis_into(&c, &mut g, &mut ws).unwrap();
    let t0 = Instant::now();
    for _ in 0..calls {
        match op {
            "analysis" => plan.analysis_into(&g, &mut c, &mut ws).unwrap(),
            _ => plan.synthesis_into(&c, &mut g, &mut ws).unwrap(),
        }
    }
    let dt = t0.elapsed().as_secs_f64() / calls as f64;
    println!("{op} N={l}: {:.3} ms per call", dt * 1e3);
}
