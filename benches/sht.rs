//! Criterion benchmarks of the math core: synthesis, analysis, pointwise and tabulated
//! evaluation. `cargo bench --bench sht`. For a quick look on any machine use
//! `shtool bench sht` instead (same kernels, JSON output).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use shtool::cli::bench::random_coeffs;
use shtool::math::sht::ShtPlan;
use shtool::math::{GlGrid, PointEvaluator, ShCoeffs, TabulatedEvaluator};
use std::hint::black_box;

fn transforms(c: &mut Criterion) {
    let mut g = c.benchmark_group("sht");
    for &l in &[20usize, 50, 100, 200] {
        let coeffs = random_coeffs(l, 1);
        let plan = ShtPlan::new(l).unwrap();
        let mut ws = plan.workspace();
        let mut grid = GlGrid::zeros(plan.geometry().clone());
        let mut back = ShCoeffs::zeros(l);
        g.bench_with_input(BenchmarkId::new("synthesis", l), &l, |b, _| {
            b.iter(|| {
                plan.synthesis_into(black_box(&coeffs), &mut grid, &mut ws)
                    .unwrap()
            })
        });
        plan.synthesis_into(&coeffs, &mut grid, &mut ws).unwrap();
        g.bench_with_input(BenchmarkId::new("analysis", l), &l, |b, _| {
            b.iter(|| {
                plan.analysis_into(black_box(&grid), &mut back, &mut ws)
                    .unwrap()
            })
        });
    }
    g.finish();
}

fn points(c: &mut Criterion) {
    let mut g = c.benchmark_group("points");
    let n = 10_000;
    let dirs: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            (
                (1.0 - 2.0 * (i as f64 + 0.5) / n as f64).acos(),
                i as f64 * 2.399963229728653,
            )
        })
        .collect();
    g.throughput(Throughput::Elements(n as u64));
    for &l in &[20usize, 30] {
        let coeffs = random_coeffs(l, 2);
        let ev = PointEvaluator::new(&coeffs);
        let mut out = vec![0.0; n];
        g.bench_with_input(BenchmarkId::new("exact", l), &l, |b, _| {
            b.iter(|| ev.eval_batch(black_box(&dirs), &mut out))
        });
        let vecs: Vec<[f64; 3]> = dirs
            .iter()
            .map(|&(t, p)| [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()])
            .collect();
        let mut gout = vec![shtool::math::eval::RGrad::default(); n];
        g.bench_with_input(BenchmarkId::new("exact-vectors", l), &l, |b, _| {
            b.iter(|| ev.eval_dirs(black_box(&vecs), &mut out))
        });
        g.bench_with_input(BenchmarkId::new("exact-gradient-vectors", l), &l, |b, _| {
            b.iter(|| ev.eval_grad_dirs(black_box(&vecs), &mut gout))
        });
        let legendre = ev.clone().legendre_only();
        g.bench_with_input(BenchmarkId::new("exact-legendre-kernels", l), &l, |b, _| {
            b.iter(|| legendre.eval_batch(black_box(&dirs), &mut out))
        });
        let tab = TabulatedEvaluator::with_tolerance(&coeffs, 1e-4 * coeffs.mean()).unwrap();
        g.bench_with_input(BenchmarkId::new("tabulated-1e-4", l), &l, |b, _| {
            b.iter(|| tab.eval_batch(black_box(&dirs), &mut out))
        });
    }
    g.finish();
}

criterion_group!(benches, transforms, points);
criterion_main!(benches);
