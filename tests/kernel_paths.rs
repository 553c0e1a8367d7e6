//! Every kernel path this CPU can run (AVX-512, AVX2+FMA, portable) on the same inputs: the
//! pointwise evaluator (values and gradients, angles and vectors, with and without flushed
//! orders), the per-degree evaluator at every derivative level, and the transforms. The paths
//! differ only by rounding (FMA contraction, lane width), so each is compared with the
//! portable one to 1e-13 relative to the largest magnitude of the quantity compared, and the
//! test also requires that the paths really differ somewhere (proof that another kernel ran).

use shtool::math::sht::ShtOptions;
use shtool::math::simd::{self, Isa};
use shtool::math::{
    ByDegreeEvaluator, DegreeLanes, Derivatives, PointEvaluator, ShCoeffs, ShtPlan,
};

/// Deterministic pseudo-random numbers in [−1, 1) (splitmix64).
struct Mix(u64);
impl Mix {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn coeffs(l: usize, seed: u64) -> ShCoeffs {
    let mut g = Mix(seed);
    let mut c = ShCoeffs::zeros(l);
    for n in 0..=l {
        for m in -(n as i64)..=n as i64 {
            c.set(n, m, g.next() / (1.0 + n as f64)).unwrap();
        }
    }
    c.set(0, 0, 5.0).unwrap();
    c
}

fn directions(count: usize, seed: u64) -> Vec<(f64, f64)> {
    let mut g = Mix(seed);
    let pi = std::f64::consts::PI;
    let mut d: Vec<(f64, f64)> = (0..count)
        .map(|_| {
            (
                (0.5 * (g.next() + 1.0) * 2.0 - 1.0).acos(),
                pi * (g.next() + 1.0),
            )
        })
        .collect();
    // next to both poles (sin^60 θ flushed to zero), on them, and angles out of [0, π]
    d.extend([
        (1e-9, 0.3),
        (1e-20, 2.0),
        (pi - 1e-12, 4.0),
        (0.0, 0.0),
        (pi, 1.0),
        (-0.4, 7.5),
        (4.0, -1.0),
    ]);
    d
}

/// Largest |difference| over the largest |value| of the reference.
fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b
        .iter()
        .fold(0.0f64, |s, v| s.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale
}

/// Every output of every kernel family on one path, named.
fn run_all(isa: Isa) -> Vec<(String, Vec<f64>)> {
    simd::with_isa(isa, || {
        let mut out = Vec::new();
        for l in [20usize, 60] {
            let c = coeffs(l, 11 + l as u64);
            let ev = PointEvaluator::new(&c);
            let dirs = directions(203, 5);
            let mut v = vec![0.0; dirs.len()];
            ev.eval_batch(&dirs, &mut v);
            out.push((format!("PointEvaluator::eval_batch l={l}"), v));
            let mut g = vec![Default::default(); dirs.len()];
            ev.eval_grad_batch(&dirs, &mut g);
            out.push((
                format!("PointEvaluator::eval_grad_batch r l={l}"),
                g.iter().map(|x: &shtool::math::eval::RGrad| x.r).collect(),
            ));
            out.push((
                format!("PointEvaluator::eval_grad_batch dr/dθ l={l}"),
                g.iter().map(|x| x.dr_dtheta).collect(),
            ));
            out.push((
                format!("PointEvaluator::eval_grad_batch dr/dφ l={l}"),
                g.iter().map(|x| x.dr_dphi).collect(),
            ));
            let vecs: Vec<[f64; 3]> = dirs
                .iter()
                .map(|&(t, p)| [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()])
                .collect();
            let mut v = vec![0.0; vecs.len()];
            ev.eval_dirs(&vecs, &mut v);
            out.push((format!("PointEvaluator::eval_dirs l={l}"), v));

            let bd = ByDegreeEvaluator::new(&c);
            for what in [
                Derivatives::ValueOnly,
                Derivatives::Gradient,
                Derivatives::Hessian,
            ] {
                let mut lanes = vec![DegreeLanes::default(); l + 1];
                let mut fields: [Vec<f64>; 6] = Default::default();
                for chunk in vecs.chunks(8) {
                    bd.eval(chunk, l, what, 1e-3, &mut lanes);
                    for o in &lanes {
                        for k in 0..chunk.len() {
                            for (f, x) in fields
                                .iter_mut()
                                .zip([o.v, o.gt, o.gp, o.htt, o.htp, o.hpp])
                            {
                                f.push(x[k]);
                            }
                        }
                    }
                }
                for (name, f) in ["v", "gt", "gp", "htt", "htp", "hpp"].iter().zip(fields) {
                    out.push((format!("ByDegreeEvaluator {what:?} {name} l={l}"), f));
                }
            }
        }
        for l in [30usize, 150] {
            let c = coeffs(l, 3 + l as u64);
            let plan = ShtPlan::with_options(
                l,
                ShtOptions {
                    grid_band_limit: None,
                    threads: 1,
                },
            )
            .unwrap();
            let g = plan.synthesis(&c).unwrap();
            out.push((format!("ShtPlan::synthesis l={l}"), g.values.clone()));
            let back = plan.analysis(&g).unwrap();
            let mut flat = Vec::new();
            for n in 0..=l {
                for m in -(n as i64)..=n as i64 {
                    flat.push(back.get(n, m).unwrap());
                }
            }
            out.push((format!("ShtPlan::analysis l={l}"), flat));
        }
        out
    })
    .expect("only paths this CPU supports are run")
}

#[test]
fn every_kernel_path_agrees_with_the_portable_one() {
    let paths = simd::supported_isas();
    eprintln!(
        "kernel paths on this CPU: {:?}",
        paths.iter().map(|i| i.name()).collect::<Vec<_>>()
    );
    assert_eq!(paths.last(), Some(&Isa::Portable));
    let reference = run_all(Isa::Portable);
    for &isa in &paths[..paths.len() - 1] {
        let got = run_all(isa);
        let mut any_difference = false;
        for ((name, a), (_, b)) in got.iter().zip(&reference) {
            let d = rel_diff(a, b);
            eprintln!("{:>8} vs portable: {name}: {d:.1e}", isa.name());
            assert!(
                d <= 1e-13,
                "{name}: {} differs from portable by {d:e} (relative)",
                isa.name()
            );
            any_difference |= a.iter().zip(b).any(|(x, y)| x.to_bits() != y.to_bits());
        }
        assert!(
            any_difference,
            "{} gave bit-identical results to portable everywhere: the override did not switch kernels",
            isa.name()
        );
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        assert!(
            paths.contains(&Isa::Avx2Fma),
            "AVX2+FMA CPU without the AVX2 path"
        );
    }
}
