//! Fitting benchmarks: read + prepare + quadrature fit of an 80 000-face scan at N = 20
//! (single-threaded), BVH build, and the least-squares normal equations.
//!
//! `cargo bench --bench fit` (needs ../shared/data/scans).

use criterion::{Criterion, criterion_group, criterion_main};
use shtool::fit::{lsq, prepare, quadrature};
use shtool::io::mesh::{self, Loaded};
use std::hint::black_box;
use std::path::PathBuf;

fn scan(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/scans")
        .join(rel);
    p.exists().then_some(p)
}

fn bench(c: &mut Criterion) {
    let Some(p) = scan("stones-eesd/stone_9.stl") else {
        eprintln!("../shared/data/scans not found: nothing to bench");
        return;
    };
    let mut g = c.benchmark_group("fit");
    g.sample_size(20);
    g.bench_function("read+prepare+fit stone_9 (82k faces) N=20", |b| {
        b.iter(|| {
            let Loaded::Mesh(m) = mesh::read(&p).unwrap() else {
                unreachable!()
            };
            let prep = prepare::prepare(m, false).unwrap();
            black_box(quadrature::fit(&prep.bvh, 20, 2.0).expect("rays hit"))
        })
    });
    let Loaded::Mesh(m) = mesh::read(&p).unwrap() else {
        unreachable!()
    };
    let prep = prepare::prepare(m, false).unwrap();
    g.bench_function("bvh build 82k faces", |b| {
        b.iter(|| black_box(shtool::mesh::Bvh::build(&prep.mesh)))
    });
    for n in [10usize, 20, 40] {
        g.bench_function(format!("quadrature fit N={n} (grid 2N)"), |b| {
            b.iter(|| black_box(quadrature::fit(&prep.bvh, n, 2.0).expect("rays hit")))
        });
    }
    let pts = &prep.mesh.vertices[..20_000.min(prep.mesh.vertices.len())];
    let w = vec![1.0; pts.len()];
    g.bench_function("lsq normal equations N=20, 20k points, 1 thread", |b| {
        b.iter(|| {
            let mut ne = lsq::Normal::new(20);
            ne.add(pts, &w);
            black_box(ne.solve(20, 1e-9).unwrap())
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
