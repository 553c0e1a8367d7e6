//! Contact benchmarks, single-threaded, on two real NIST particles (ma165-anm-00001 and -00002,
//! read from ../shared beside the repo) at degree 10 and 20, default node density: one
//! overlapping pair (overlap ≈ 1 % of the centre distance) and one far pair (bounding spheres
//! apart). The spread over random poses is measured by `shtool bench contact` (docs/contact.md).
//!
//! `cargo bench --bench contact`

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{UnitQuaternion, Vector3};
use shtool::dem::{
    BodyState, ContactModel, ContactScratch, NormalLaw, PairCache, Pose, RigidShape,
    RigidShapeOptions, contact_pair,
};
use shtool::shape::Particle;
use std::hint::black_box;
use std::path::PathBuf;

fn particle(i: usize, degree: usize) -> Particle {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist");
    shtool::dem::reference::nist_particle(&root, "ma165", i, degree)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("contact");
    g.sample_size(30);
    let model = ContactModel {
        normal: NormalLaw::Hertz {
            youngs: 1e6,
            poisson: 0.3,
        },
        friction: 0.5,
        restitution: 0.8,
        ..Default::default()
    };
    for degree in [10, 20] {
        let a = RigidShape::plan(&particle(1, degree), &RigidShapeOptions::default()).unwrap();
        let b = RigidShape::plan(&particle(2, degree), &RigidShapeOptions::default()).unwrap();
        let sa = BodyState::default();
        let rot = UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1);
        let e = Vector3::new(0.6, -0.3, 0.74).normalize();
        let mut scratch = ContactScratch::default();
        // touching distance along e by bisection on the detection itself
        let (mut lo, mut hi) = (0.0, a.outer_radius() + b.outer_radius());
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            let sb = BodyState {
                pose: Pose::new(e * mid, rot),
                ..Default::default()
            };
            let r = contact_pair(
                &a,
                &sa,
                &b,
                &sb,
                &model,
                0.0,
                &mut PairCache::default(),
                &mut scratch,
            )
            .unwrap();
            if r.in_contact {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let near = BodyState {
            pose: Pose::new(e * (0.99 * lo), rot),
            ..Default::default()
        };
        let far = BodyState {
            pose: Pose::new(e * (2.5 * (a.outer_radius() + b.outer_radius())), rot),
            ..Default::default()
        };
        let mut cache = PairCache::default();
        g.bench_function(format!("overlapping pair, degree {degree}"), |bch| {
            bch.iter(|| {
                black_box(
                    contact_pair(&a, &sa, &b, &near, &model, 1e-5, &mut cache, &mut scratch)
                        .unwrap(),
                )
            })
        });
        g.bench_function(format!("far pair, degree {degree}"), |bch| {
            bch.iter(|| {
                black_box(
                    contact_pair(
                        &a,
                        &sa,
                        &b,
                        black_box(&far),
                        &model,
                        1e-5,
                        &mut cache,
                        &mut scratch,
                    )
                    .unwrap(),
                )
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
