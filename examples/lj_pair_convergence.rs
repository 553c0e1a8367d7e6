//! The paper's pairwise Lennard-Jones asperity interaction on two spheres (R = 1 and 0.7,
//! ε = 1, σ = 0.1, r_c = 2.5σ) against the closed-form surface double integral
//! (`LjPair::sphere_sphere`), against the node density N_p; with the thread CPU time per
//! evaluation (hierarchical pair search + sum), median of `REPS` calls. Then real particles
//! (ma165-3 against cement141-2, degree 10, σ = 0.05 r̄): force and torque against the sum
//! at N_p = 2·MAX_NP, 4 random directions × 4 gaps.
//! Usage: `cargo run --release --example lj_pair_convergence -- [MAX_NP] [REPS]`.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use shtool::dem::law::lj_pair::LjPair;
use shtool::dem::query::asperity_pairs::{AsperityScratch, lj_pair_forces};
use shtool::dem::reference::{dense_surface, random_rotation, random_unit, touching_distance};
use shtool::dem::{Pose, RigidShape, RigidShapeOptions};
use shtool::math::ShCoeffs;
use shtool::shape::Particle;

fn cpu() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid pointer to a timespec; CLOCK_THREAD_CPUTIME_ID is supported on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
}

fn sphere(r: f64, np: usize) -> std::sync::Arc<RigidShape> {
    let p = Particle::new(ShCoeffs::sphere(r, 0), [0.3, -0.2, 0.1]).unwrap();
    RigidShape::plan(
        &p,
        &RigidShapeOptions {
            density: np,
            ..Default::default()
        },
    )
    .unwrap()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let max_np: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(768);
    let reps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let law = LjPair::new(1.0, 0.1, None).unwrap();
    let gaps = [0.09, 0.112, 0.15, 0.2];
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let (ra, rb) = (random_rotation(&mut rng), random_rotation(&mut rng));
    let e = random_unit(&mut rng);
    println!(
        "| N_p | nodes A + B | asperities kept A + B | pairs | force err g=0.09 | g=0.112 | g=0.15 | g=0.2 | energy err (worst) | transverse (worst) | CPU µs per evaluation, median (min–max) | all-pairs µs |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut np = 24;
    while np <= max_np {
        let (a, b) = (sphere(1.0, np), sphere(0.7, np));
        let mut sc = AsperityScratch::default();
        let mut errs = Vec::new();
        let (mut eu, mut et) = (0.0f64, 0.0f64);
        let (mut kept, mut pairs) = ([0usize; 2], 0u64);
        let mut times = Vec::new();
        let mut brute_t = f64::NAN;
        for (k, &g) in gaps.iter().enumerate() {
            let d = 1.7 + g;
            let (u, f) = law.sphere_sphere(1.0, 0.7, d).unwrap();
            let pa = Pose::new(Vector3::zeros(), ra);
            let pb = Pose::new(e * d, rb);
            let r = lj_pair_forces(&a, &pa, &b, &pb, &law, false, &mut sc).unwrap();
            let fe = r.force_on_b.dot(&e);
            errs.push((fe - f) / f.abs());
            eu = eu.max((r.energy - u).abs() / u.abs());
            et = et.max((r.force_on_b - e * fe).norm() / f.abs());
            if k == 1 {
                kept = r.sites;
                pairs = r.pairs;
                for _ in 0..reps {
                    let t = cpu();
                    let _ = lj_pair_forces(&a, &pa, &b, &pb, &law, false, &mut sc).unwrap();
                    times.push(cpu() - t);
                }
                if a.top().nodes.len() * b.top().nodes.len() <= 50_000_000 {
                    let t = cpu();
                    let rr = lj_pair_forces(&a, &pa, &b, &pb, &law, true, &mut sc).unwrap();
                    brute_t = cpu() - t;
                    assert_eq!(rr.pairs, r.pairs);
                }
            }
        }
        times.sort_by(f64::total_cmp);
        println!(
            "| {np} | {} + {} | {} + {} | {pairs} | {:+.2e} | {:+.2e} | {:+.2e} | {:+.2e} | {eu:.2e} | {et:.2e} | {:.0} ({:.0}–{:.0}) | {:.0} |",
            a.top().nodes.len(),
            b.top().nodes.len(),
            kept[0],
            kept[1],
            errs[0],
            errs[1],
            errs[2],
            errs[3],
            1e6 * times[times.len() / 2],
            1e6 * times[0],
            1e6 * times[times.len() - 1],
            1e6 * brute_t
        );
        np *= 2;
    }
    real(max_np, reps);
}

fn real(max_np: usize, reps: usize) {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist");
    let pa_ = shtool::dem::reference::nist_particle(&root, "ma165", 3, 10).unwrap();
    let pb_ = shtool::dem::reference::nist_particle(&root, "cement141", 2, 10).unwrap();
    let plan = |p: &Particle, np: usize| {
        RigidShape::plan(
            p,
            &RigidShapeOptions {
                density: np,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let (ra0, rb0) = (plan(&pa_, 48), plan(&pb_, 48));
    let (da, db) = (dense_surface(&ra0, 80), dense_surface(&rb0, 80));
    let rbar = ra0.mean_radius();
    let law = LjPair::new(1.0, 0.05 * rbar, None).unwrap();
    let sigma = law.sigma();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let mut poses = Vec::new();
    while poses.len() < 16 {
        let pa = Pose::new(Vector3::zeros(), random_rotation(&mut rng));
        let rb = random_rotation(&mut rng);
        let e = random_unit(&mut rng);
        if let Some(s) = touching_distance(&ra0, &da, &pa, &rb0, &db, rb, e, 1e-9) {
            for k in [0.5, 1.0, 1.5, 2.0] {
                poses.push((pa, Pose::new(e * (s + k * sigma), rb)));
            }
        }
    }
    let reference = |np: usize| {
        let (a, b) = (plan(&pa_, np), plan(&pb_, np));
        let mut sc = AsperityScratch::default();
        poses
            .iter()
            .map(|(pa, pb)| lj_pair_forces(&a, pa, &b, pb, &law, false, &mut sc).unwrap())
            .collect::<Vec<_>>()
    };
    let refs = reference(2 * max_np);
    println!(
        "\nma165-3 / cement141-2, degree 10, sigma = 0.05 mean radius = {sigma:.4}, cut-off 2.5 sigma; {} poses (B at 0.5, 1, 1.5, 2 sigma beyond touching along 4 random lines); errors against N_p = {}",
        poses.len(),
        2 * max_np
    );
    println!(
        "| N_p | nodes A + B | pairs (median) | force err median | max | torque err median | max | CPU µs per evaluation, median over poses |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let q = |v: &mut Vec<f64>, x: f64| {
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * x).round() as usize]
    };
    let mut np = 24;
    while np <= max_np {
        let (a, b) = (plan(&pa_, np), plan(&pb_, np));
        let mut sc = AsperityScratch::default();
        let (mut fe, mut te, mut ts, mut pairs) = (vec![], vec![], vec![], vec![]);
        for ((pa, pb), r0) in poses.iter().zip(&refs) {
            let r = lj_pair_forces(&a, pa, &b, pb, &law, false, &mut sc).unwrap();
            let fs = r0.force_on_b.norm();
            fe.push((r.force_on_b - r0.force_on_b).norm() / fs);
            let tsc = r0.torque_on_a.norm().max(r0.torque_on_b.norm());
            te.push(
                ((r.torque_on_a - r0.torque_on_a).norm())
                    .max((r.torque_on_b - r0.torque_on_b).norm())
                    / tsc,
            );
            pairs.push(r.pairs as f64);
            let mut t = Vec::new();
            for _ in 0..reps {
                let c = cpu();
                let _ = lj_pair_forces(&a, pa, &b, pb, &law, false, &mut sc).unwrap();
                t.push(cpu() - c);
            }
            ts.push(q(&mut t, 0.5));
        }
        println!(
            "| {np} | {} + {} | {:.0} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.0} |",
            a.top().nodes.len(),
            b.top().nodes.len(),
            q(&mut pairs, 0.5),
            q(&mut fe, 0.5),
            q(&mut fe, 1.0),
            q(&mut te, 0.5),
            q(&mut te, 1.0),
            1e6 * q(&mut ts, 0.5)
        );
        np *= 2;
    }
}
