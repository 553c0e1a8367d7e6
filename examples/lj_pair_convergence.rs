//! The paper's pairwise Lennard-Jones asperity interaction on two spheres (R = 1 and 0.7,
//! ε = 1, σ = 0.1, r_c = 2.5σ) against the closed-form surface double integral
//! (`LjPair::sphere_sphere`), against the node density N_p; with the thread CPU time per
//! evaluation (hierarchical pair search + sum), median of `REPS` calls.
//! Usage: `cargo run --release --example lj_pair_convergence -- [MAX_NP] [REPS]`.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use shtool::dem::law::lj_pair::LjPair;
use shtool::dem::query::asperity_pairs::{AsperityScratch, lj_pair_forces};
use shtool::dem::reference::{random_rotation, random_unit};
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
}
