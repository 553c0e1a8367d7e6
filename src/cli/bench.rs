//! `shtool bench sht`: the speed of the engine on this machine (like `openssl speed`).

use crate::math::sht::{ShtOptions, ShtPlan};
use crate::math::{GlGrid, PointEvaluator, ShCoeffs, TabulatedEvaluator};
use anyhow::Result;
use clap::{Args, Subcommand};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::Serialize;
use std::time::Instant;

/// Options of `shtool bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// What to time.
    #[command(subcommand)]
    pub what: BenchWhat,
}

/// The benchmarks `shtool bench` runs.
#[derive(Debug, Subcommand)]
pub enum BenchWhat {
    /// Synthesis, analysis and pointwise evaluation on random coefficients.
    Sht(BenchShtArgs),
    /// Contact between real particles: time per overlapping and per far pair, force error.
    Contact(super::contact::BenchContactArgs),
}

/// Options of `shtool bench sht`.
#[derive(Debug, Args)]
pub struct BenchShtArgs {
    /// Degrees to time, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "20,50,100")]
    pub degrees: Vec<usize>,
    /// Threads for the transforms.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Repetitions per measurement (the median is reported).
    #[arg(long, default_value_t = 0, hide_default_value = true)]
    pub repeats: usize,
    /// Points for the pointwise evaluation.
    #[arg(long, default_value_t = 200_000)]
    pub points: usize,
    /// Also time the tabulated evaluator at this absolute tolerance (relative to the mean radius).
    #[arg(long)]
    pub tabulated_tolerance: Option<f64>,
    /// Print a JSON array of records.
    #[arg(long)]
    pub json: bool,
    /// Measure the calling thread's CPU time instead of wall-clock time (robust on a loaded
    /// machine; meaningful with --threads 1 only).
    #[arg(long)]
    pub cpu_time: bool,
}

#[derive(Serialize)]
struct Record {
    op: &'static str,
    degree: usize,
    threads: usize,
    seconds: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    seconds_min: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    seconds_max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    repeats: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    points_per_second: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    roundtrip_max_abs_error: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    error_bound: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max_abs_error: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    grid: Option<[usize; 2]>,
}

/// Random coefficients with a decaying spectrum: a_n^m, b_n^m ~ N(0, 1)/(n + 1), a_0^0 = 10.
pub fn random_coeffs(l: usize, seed: u64) -> ShCoeffs {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut c = ShCoeffs::zeros(l);
    for n in 0..=l {
        for m in 0..=n {
            let s = 1.0 / (n as f64 + 1.0);
            let z: f64 = rng.sample(rand_distr::StandardNormal);
            c.set(n, m as i64, z * s).expect("in range");
            if m > 0 {
                let z: f64 = rng.sample(rand_distr::StandardNormal);
                c.set(n, -(m as i64), z * s).expect("in range");
            }
        }
    }
    c.set(0, 0, 10.0).expect("in range");
    c
}

/// Points per second with a unit that keeps three significant digits.
fn rate(p: f64) -> String {
    if p >= 1e6 {
        format!("{:.3} M points/s", p / 1e6)
    } else if p >= 1e3 {
        format!("{:.3} k points/s", p / 1e3)
    } else {
        format!("{p:.3} points/s")
    }
}

fn stats(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[0], v[v.len() - 1])
}

/// CPU time of the calling thread, seconds.
pub fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid pointer to a timespec; CLOCK_THREAD_CPUTIME_ID is supported on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn time_repeated(repeats: usize, cpu: bool, mut f: impl FnMut()) -> (f64, f64, f64) {
    f(); // warm up
    stats(
        (0..repeats)
            .map(|_| {
                if cpu {
                    let t = thread_cpu_seconds();
                    f();
                    thread_cpu_seconds() - t
                } else {
                    let t = Instant::now();
                    f();
                    t.elapsed().as_secs_f64()
                }
            })
            .collect(),
    )
}

/// Runs `shtool bench`: prints the timings as a table or JSON.
pub fn run(args: BenchArgs) -> Result<()> {
    let a = match args.what {
        BenchWhat::Sht(a) => a,
        BenchWhat::Contact(c) => return super::contact::bench(c),
    };
    let mut records = Vec::new();
    for &l in &a.degrees {
        crate::math::check_degree(l)?;
        let reps = if a.repeats > 0 {
            a.repeats
        } else {
            (2_000_000_000 / ((l + 1).pow(3) * 4)).clamp(3, 200)
        };
        let c = random_coeffs(l, 42 + l as u64);
        let plan = ShtPlan::with_options(
            l,
            ShtOptions {
                grid_band_limit: None,
                threads: a.threads,
            },
        )?;
        let mut ws = plan.workspace();
        let mut g = GlGrid::zeros(plan.geometry().clone());
        let mut back = ShCoeffs::zeros(l);
        let grid = [g.nlat(), g.nlon()];
        let (s_med, s_min, s_max) = time_repeated(reps, a.cpu_time, || {
            plan.synthesis_into(&c, &mut g, &mut ws)
                .expect("planned sizes")
        });
        let (a_med, a_min, a_max) = time_repeated(reps, a.cpu_time, || {
            plan.analysis_into(&g, &mut back, &mut ws)
                .expect("planned sizes")
        });
        let err = back.max_abs_diff(&c);
        let base = |op, seconds, smin, smax| Record {
            op,
            degree: l,
            threads: a.threads,
            seconds,
            seconds_min: Some(smin),
            seconds_max: Some(smax),
            repeats: Some(reps),
            points_per_second: None,
            roundtrip_max_abs_error: None,
            error_bound: None,
            max_abs_error: None,
            grid: Some(grid),
        };
        records.push(base("synthesis", s_med, s_min, s_max));
        let mut r = base("analysis", a_med, a_min, a_max);
        r.roundtrip_max_abs_error = Some(err);
        records.push(r);
        if l <= 1500 {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
            // keep the pointwise timing around a second even at high degree
            let npts = a
                .points
                .min((4e8 / ((l + 1) * (l + 1)) as f64) as usize)
                .max(1000);
            let dirs: Vec<(f64, f64)> = (0..npts)
                .map(|_| {
                    (
                        (1.0 - 2.0 * rng.random::<f64>()).acos(),
                        2.0 * std::f64::consts::PI * rng.random::<f64>(),
                    )
                })
                .collect();
            let mut out = vec![0.0; dirs.len()];
            let ev = PointEvaluator::new(&c);
            let prep = (npts as f64 * ((l + 1) * (l + 1)) as f64 / 2e9).max(1.0) as usize;
            let mut gout = vec![crate::math::eval::RGrad::default(); dirs.len()];
            let runs = 5usize.max(10 / prep);
            let timings = [
                (
                    "points",
                    time_repeated(runs, a.cpu_time, || ev.eval_batch(&dirs, &mut out)),
                ),
                (
                    "points_gradient",
                    time_repeated(runs, a.cpu_time, || ev.eval_grad_batch(&dirs, &mut gout)),
                ),
            ];
            for (op, (med, min, max)) in timings {
                let mut r = base(op, med, min, max);
                r.points_per_second = Some(npts as f64 / med);
                r.grid = None;
                records.push(r);
            }
            if let Some(tol) = a.tabulated_tolerance {
                let tab = TabulatedEvaluator::with_tolerance(&c, tol * c.mean())?;
                let mut out2 = vec![0.0; dirs.len()];
                let (t_med, t_min, t_max) =
                    time_repeated(11, a.cpu_time, || tab.eval_batch(&dirs, &mut out2));
                let worst = out
                    .iter()
                    .zip(&out2)
                    .map(|(u, v)| (u - v).abs())
                    .fold(0.0, f64::max);
                let mut r = base("tabulated_points", t_med, t_min, t_max);
                r.points_per_second = Some(npts as f64 / t_med);
                r.error_bound = Some(tab.error_bound());
                r.max_abs_error = Some(worst);
                r.grid = Some([tab.shape().0, tab.shape().1]);
                records.push(r);
            }
        }
        if !a.json {
            for r in records.iter().filter(|r| r.degree == l) {
                print!(
                    "{:>16} N={:<5} threads={} median {:.3e} s (min {:.3e}, max {:.3e})",
                    r.op,
                    r.degree,
                    r.threads,
                    r.seconds,
                    r.seconds_min.unwrap_or(0.0),
                    r.seconds_max.unwrap_or(0.0)
                );
                if let Some(p) = r.points_per_second {
                    print!("  {}", rate(p));
                }
                if let Some(e) = r.roundtrip_max_abs_error {
                    print!("  round-trip error {e:.2e}");
                }
                if let (Some(b), Some(e)) = (r.error_bound, r.max_abs_error) {
                    print!("  bound {b:.2e} measured {e:.2e}");
                }
                println!();
            }
        }
    }
    if !a.json {
        println!("kernels: {}", crate::math::simd::isa().name());
    }
    if a.json {
        super::common::print_json(&records)?;
    }
    Ok(())
}
