//! Run time against error: force, torque and overlap volume against node density on real
//! particles (ma165, degree 10, 20, 30), against a converged density, with the time per
//! evaluation. Usage: `cargo run --release --example contact_convergence -- [POSES]`.

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use shtool::dem::query::{DetectOptions, contact_pair_with};
use shtool::dem::reference::random_rotation;
use shtool::dem::{
    BodyState, ContactModel, ContactScratch, NormalLaw, PairCache, Pose, RigidShape,
    RigidShapeOptions,
};
use shtool::shape::Particle;
use std::path::PathBuf;

fn nist(i: usize, degree: usize) -> Particle {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist");
    shtool::dem::reference::nist_particle(&root, "ma165", i, degree)
        .unwrap_or_else(|e| panic!("{e}"))
}

/// CPU time of the calling thread (the machine is shared; wall time is meaningless).
fn cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid pointer to a timespec; CLOCK_THREAD_CPUTIME_ID is supported on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn q(v: &mut [f64], x: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * x).round() as usize]
}

fn main() {
    let poses: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(30);
    let densities = [12usize, 16, 24, 32, 48, 64, 96];
    let reference = 256;
    println!(
        "| degree | density N_p | nodes | force err median | p90 | torque err median | p90 | volume err (asperity sum) median | volume err (quadrature) median | time median (µs) | p10–p90 (µs) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for degree in [10usize, 20, 30] {
        let parts: Vec<_> = (20..24).map(|i| nist(i, degree)).collect();
        let plan = |p: &Particle, d: usize| {
            RigidShape::plan(
                p,
                &RigidShapeOptions {
                    density: d,
                    ..Default::default()
                },
            )
            .unwrap()
        };
        let refs: Vec<_> = parts.iter().map(|p| plan(p, reference)).collect();
        let model = ContactModel {
            normal: NormalLaw::Hertz {
                youngs: 1e6,
                poisson: 0.3,
            },
            ..Default::default()
        };
        let vmodel = ContactModel {
            compute_volume: true,
            ..model
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(degree as u64);
        let mut scratch = ContactScratch::default();
        // poses: overlap ≈ 0.5–2 % of the centre distance, from the reference's touching distance
        let mut cases = Vec::new();
        while cases.len() < poses {
            let i = rng.random_range(0..4);
            let j = (i + 1 + rng.random_range(0..3)) % 4;
            let pa = Pose::new(Vector3::zeros(), random_rotation(&mut rng));
            let rb = random_rotation(&mut rng);
            let e = Vector3::new(
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
            )
            .normalize();
            let (mut lo, mut hi) = (0.0, refs[i].outer_radius() + refs[j].outer_radius());
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                let r = contact_pair_with(
                    &refs[i],
                    &BodyState {
                        pose: pa,
                        ..Default::default()
                    },
                    &refs[j],
                    &BodyState {
                        pose: Pose::new(e * mid, rb),
                        ..Default::default()
                    },
                    &model,
                    0.0,
                    &mut PairCache::default(),
                    &mut scratch,
                    &DetectOptions::default(),
                )
                .unwrap();
                if r.in_contact { lo = mid } else { hi = mid }
            }
            let f = 1.0 - 0.005 - 0.015 * rng.random::<f64>();
            let sa = BodyState {
                pose: pa,
                ..Default::default()
            };
            let sb = BodyState {
                pose: Pose::new(e * (lo * f), rb),
                ..Default::default()
            };
            let rr = contact_pair_with(
                &refs[i],
                &sa,
                &refs[j],
                &sb,
                &vmodel,
                0.0,
                &mut PairCache::default(),
                &mut scratch,
                &DetectOptions::default(),
            )
            .unwrap();
            if rr.in_contact {
                cases.push((i, j, sa, sb, rr));
            }
        }
        for &d in &densities {
            let shapes: Vec<_> = parts.iter().map(|p| plan(p, d)).collect();
            let (mut fe, mut te, mut ve, mut vq, mut tm) = (vec![], vec![], vec![], vec![], vec![]);
            for (i, j, sa, sb, rr) in &cases {
                let run = |m: &ContactModel, scratch: &mut ContactScratch| {
                    contact_pair_with(
                        &shapes[*i],
                        sa,
                        &shapes[*j],
                        sb,
                        m,
                        0.0,
                        &mut PairCache::default(),
                        scratch,
                        &DetectOptions::default(),
                    )
                    .unwrap()
                };
                let reps = 10;
                let t0 = cpu_seconds();
                let mut r = run(&model, &mut scratch);
                for _ in 1..reps {
                    r = run(&model, &mut scratch);
                }
                tm.push((cpu_seconds() - t0) / reps as f64 * 1e6);
                let rv = run(&vmodel, &mut scratch);
                fe.push((r.force_on_a - rr.force_on_a).norm() / rr.force_on_a.norm());
                te.push(
                    (r.torque_on_a - rr.torque_on_a).norm() / rr.torque_on_a.norm().max(1e-300),
                );
                let v_ref: f64 = rr.patches.iter().map(|p| p.overlap_volume).sum();
                let v_asp: f64 = r.patches.iter().map(|p| p.overlap_volume).sum();
                let v_q: f64 = rv.patches.iter().map(|p| p.overlap_volume).sum();
                ve.push((v_asp - v_ref).abs() / v_ref);
                vq.push((v_q - v_ref).abs() / v_ref);
            }
            println!(
                "| {degree} | {d} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.0} | {:.0}–{:.0} |",
                shapes[0].top().nodes.len(),
                q(&mut fe, 0.5),
                q(&mut fe, 0.9),
                q(&mut te, 0.5),
                q(&mut te, 0.9),
                q(&mut ve, 0.5),
                q(&mut vq, 0.5),
                q(&mut tm, 0.5),
                q(&mut tm, 0.1),
                q(&mut tm, 0.9)
            );
        }
    }
}
