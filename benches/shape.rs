//! Shape-layer benchmarks, single-threaded, on a degree-30 particle that shtool sampled from the
//! ma165 fingerprint (data/samples/sample-00001.json) and, when ../shared is beside the repo,
//! on the real NIST particle ma165-anm-00002: `measure` (area converged to 1e-7, certified radii),
//! the hierarchy for levels 0, 8, 20, 30, the abrasion curve (s_K certified, V_K and A_K for
//! every K) and the local surface geometry (normal, H, K) at 1000 directions. The error side of
//! each is stated in docs/hierarchy-abrasion.md.
//!
//! `cargo bench --bench shape`

use criterion::{Criterion, criterion_group, criterion_main};
use shtool::io::{CoeffFile, ReadOptions};
use shtool::shape::abrasion::AbrasionOptions;
use shtool::shape::certify::CertifyOptions;
use shtool::shape::{
    MeasureOptions, Particle, SurfaceGeometry, abrasion_curve, hierarchy, measure,
};
use std::hint::black_box;
use std::path::PathBuf;

fn particle(rel: &str) -> Option<(String, Particle)> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel);
    if !p.exists() {
        return None;
    }
    let f = CoeffFile::read(&p, ReadOptions::default()).ok()?;
    let name = p.file_stem()?.to_string_lossy().into_owned();
    Some((name, Particle::from_file(&f).ok()?))
}

fn bench(c: &mut Criterion) {
    let inputs: Vec<(String, Particle)> = [
        "data/samples/sample-00001.json",
        "../shared/data/sh/nist/ma165/ma165-anm-00002.dat",
    ]
    .iter()
    .filter_map(|r| particle(r))
    .collect();
    let mut g = c.benchmark_group("shape");
    g.sample_size(20);
    for (name, p) in &inputs {
        let n = p.degree();
        g.bench_function(format!("measure {name} N={n}"), |b| {
            b.iter(|| black_box(measure(p, None, &MeasureOptions::default()).unwrap()))
        });
        let levels = [0, 8, 20, n];
        g.bench_function(format!("hierarchy 0,8,20,{n} {name}"), |b| {
            b.iter(|| black_box(hierarchy(p, &levels, &CertifyOptions::default()).unwrap()))
        });
        g.bench_function(format!("abrasion curve {name} N={n}"), |b| {
            b.iter(|| black_box(abrasion_curve(p, None, &AbrasionOptions::default()).unwrap()))
        });
        let geo = SurfaceGeometry::new(p.coeffs()).unwrap();
        let dirs: Vec<[f64; 3]> = (0..1000)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / 1000.0;
                let s = (1.0 - z * z).sqrt();
                let ph = 2.399963 * i as f64;
                [s * ph.cos(), s * ph.sin(), z]
            })
            .collect();
        g.bench_function(
            format!("surface geometry at 1000 directions {name} N={n}"),
            |b| {
                b.iter(|| {
                    let mut h = 0.0;
                    for &d in &dirs {
                        h += geo.at(d).unwrap().mean_curvature;
                    }
                    black_box(h)
                })
            },
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
