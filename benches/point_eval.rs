//! Batched point evaluation, single-threaded: `PointEvaluator::eval_dirs` and `eval_grad_dirs`
//! on batches of 8 direction vectors (the contact pipeline's call) at degree 4, 10 and 20, on
//! every kernel path this CPU has (`SHTOOL_SIMD` paths, forced per thread by
//! `simd::with_isa`), and `dem::nodes::surface_batch` (r, point, normal, |∇r|) on the same
//! batches. Coefficients decay like n⁻² (a grain's spectrum); 64 batches of random
//! directions per iteration (plus two near-pole lanes), so the time per batch is the figure /64.
//!
//! `cargo bench --bench point_eval`

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use shtool::dem::nodes::surface_batch;
use shtool::math::eval::RGrad;
use shtool::math::simd::{supported_isas, with_isa};
use shtool::math::{PointEvaluator, ShCoeffs};
use std::hint::black_box;

const BATCHES: usize = 64;

fn coeffs(l: usize, rng: &mut Xoshiro256PlusPlus) -> ShCoeffs {
    let mut c = ShCoeffs::zeros(l);
    c.set(0, 0, 3.5).unwrap();
    for n in 1..=l {
        for m in -(n as i64)..=n as i64 {
            let v: f64 = rng.random_range(-1.0..1.0);
            c.set(n, m, 0.3 * v / (n * n) as f64).unwrap();
        }
    }
    c
}

fn dirs(rng: &mut Xoshiro256PlusPlus) -> Vec<[f64; 3]> {
    let mut d: Vec<[f64; 3]> = (0..BATCHES * 8)
        .map(|_| {
            let v: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-3);
            v.map(|x| 1.7 * x / n)
        })
        .collect();
    d[5] = [1e-13, -1e-13, 1.0];
    d[77] = [0.3, 0.2, -1e-14];
    d
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("point_eval");
    g.sample_size(40);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(13);
    for degree in [4, 10, 20] {
        let ev = PointEvaluator::new(&coeffs(degree, &mut rng));
        let ds = dirs(&mut rng);
        let mut r = vec![0.0; ds.len()];
        let mut gr = vec![RGrad::default(); ds.len()];
        for isa in supported_isas() {
            let name = isa.name();
            g.bench_function(format!("eval_dirs/{name}/d{degree}/64x8"), |b| {
                b.iter(|| {
                    with_isa(isa, || {
                        for (d, o) in ds.chunks(8).zip(r.chunks_mut(8)) {
                            ev.eval_dirs(black_box(d), o);
                        }
                    })
                })
            });
            g.bench_function(format!("eval_grad_dirs/{name}/d{degree}/64x8"), |b| {
                b.iter(|| {
                    with_isa(isa, || {
                        for (d, o) in ds.chunks(8).zip(gr.chunks_mut(8)) {
                            ev.eval_grad_dirs(black_box(d), o);
                        }
                    })
                })
            });
            // the contact pipeline's call: r, point, normal and |∇r| (dem::nodes::surface_batch)
            g.bench_function(format!("surface_batch/{name}/d{degree}/64x8"), |b| {
                b.iter(|| {
                    with_isa(isa, || {
                        for (d, o) in ds.chunks(8).zip(r.chunks_mut(8)) {
                            surface_batch(
                                &ev,
                                d.len(),
                                |i| black_box(d[i]),
                                |i, _, _, n, gn| o[i] = n[0] + gn,
                            );
                        }
                    })
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
