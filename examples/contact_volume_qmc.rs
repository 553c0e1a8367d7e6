//! Overlap volume of the quadrature (`compute_volume`) against quasi-Monte-Carlo on real pairs
//! (ma165-5 against cement141-3, degree 20, default density) at several fractions of the
//! touching distance. Usage: `cargo run --release --example contact_volume_qmc -- [POSES]`.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use shtool::dem::query::{DetectOptions, contact_pair_with};
use shtool::dem::reference::{dense_surface, qmc_overlap_volume, random_touching};
use shtool::dem::{BodyState, ContactModel, ContactScratch, PairCache, Pose, RigidShape};
use std::path::PathBuf;

fn main() {
    let poses: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(8);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist");
    let plan = |fam: &str, i: usize| {
        let p = shtool::dem::reference::nist_particle(&root, fam, i, 20)
            .unwrap_or_else(|e| panic!("{e}"));
        RigidShape::plan(&p, &Default::default()).unwrap_or_else(|e| panic!("{e}"))
    };
    let (a, b) = (plan("ma165", 5), plan("cement141", 3));
    let model = ContactModel {
        compute_volume: true,
        ..Default::default()
    };
    let (da, db) = (dense_surface(&a, 40), dense_surface(&b, 40));
    let (fa, fb) = (dense_surface(&a, 80), dense_surface(&b, 80));
    for frac in [0.98, 0.97, 0.95] {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let (mut n, mut errs) = (0, Vec::new());
        while n < poses {
            let Some((pa, rb, e, s)) = random_touching(&a, &da, &b, &db, &mut rng, 1e-6) else {
                continue;
            };
            let pb = Pose::new(e * (frac * s), rb);
            let st = |pose| BodyState {
                pose,
                ..Default::default()
            };
            let r = contact_pair_with(
                &a,
                &st(pa),
                &b,
                &st(pb),
                &model,
                0.0,
                &mut PairCache::default(),
                &mut ContactScratch::default(),
                &DetectOptions::default(),
            )
            .unwrap_or_else(|e| panic!("{e}"));
            if r.patches.len() != 1 {
                continue;
            }
            let (mut lo, mut hi) = (
                Vector3::repeat(f64::INFINITY),
                Vector3::repeat(f64::NEG_INFINITY),
            );
            for (sh, pts, p, other, po) in [(&a, &fa, &pa, &b, &pb), (&b, &fb, &pb, &a, &pa)] {
                let (o, m) = sh.sh_frame(p);
                for x in pts.iter().map(|x| o + m * x) {
                    if other.contains_body(&po.inverse_transform_point(&x)) {
                        lo = lo.inf(&x);
                        hi = hi.sup(&x);
                    }
                }
            }
            let spacing = std::f64::consts::PI / 80.0
                * a.max_radius_about_origin().max(b.max_radius_about_origin());
            let pad = Vector3::repeat(2.0 * spacing);
            let (vq, _) = qmc_overlap_volume(&a, &pa, &b, &pb, lo - pad, hi + pad, 400_000);
            let v = r.patches[0].overlap_volume;
            errs.push((v - vq) / vq);
            n += 1;
        }
        let s: Vec<String> = errs.iter().map(|e| format!("{e:+.2e}")).collect();
        println!("{frac} of touching: relative volume − QMC: {}", s.join(" "));
    }
}
