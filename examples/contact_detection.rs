//! No missed contacts, at scale: random close poses of real pairs (ma165 and cement141 at
//! degree 10), the touching distance along the line of centres by dense sampling of both
//! surfaces (`dem::reference`), then poses 0.2 % closer (must be in contact) and 0.2 % farther
//! (must not), hierarchical detection against `brute_force`, and the momentum balance at every
//! pose. Usage: `cargo run --release --example contact_detection -- [POSES] [DEGREE]`.

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use shtool::dem::query::{DetectOptions, contact_pair_with};
use shtool::dem::reference::{dense_surface, random_rotation, random_unit, touching_distance};
use shtool::dem::{
    BodyState, ContactModel, ContactScratch, NormalLaw, PairCache, Pose, RigidShape,
    RigidShapeOptions,
};
use shtool::shape::Particle;
use std::path::PathBuf;

fn nist(family: &str, i: usize, degree: usize) -> Particle {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist");
    shtool::dem::reference::nist_particle(&root, family, i, degree)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn thread_cpu() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid pointer to a timespec; CLOCK_THREAD_CPUTIME_ID is supported on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let poses: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let degree: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    let density = shtool::dem::rigid_shape::DEFAULT_DENSITY;
    let names = [
        ("ma165", 10),
        ("ma165", 11),
        ("ma165", 12),
        ("cement141", 14),
        ("cement141", 11),
        ("cement141", 12),
    ];
    let shapes: Vec<_> = names
        .iter()
        .map(|&(f, i)| {
            RigidShape::plan(
                &nist(f, i, degree),
                &RigidShapeOptions {
                    density,
                    ..Default::default()
                },
            )
            .unwrap()
        })
        .collect();
    let dense: Vec<_> = shapes.iter().map(|s| dense_surface(s, 80)).collect();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(99);
    let model = ContactModel {
        normal: NormalLaw::Hertz {
            youngs: 1e6,
            poisson: 0.3,
        },
        friction: 0.5,
        ..Default::default()
    };
    let mut scratch = ContactScratch::default();
    let (mut n, mut missed, mut false_pos, mut disagree, mut unresolved) =
        (0usize, 0usize, 0usize, 0usize, 0u64);
    let (mut worst_f, mut worst_t) = (0.0f64, 0.0f64);
    // hierarchical against brute force: worst relative difference of force_on_b and of the
    // penetration over the poses in contact both ways
    let (mut worst_bf, mut worst_bd) = (0.0f64, 0.0f64);
    let (mut cpu_hier, mut cpu_brute) = (0.0f64, 0.0f64);
    let t0 = std::time::Instant::now();
    let c0 = thread_cpu();
    while n < poses {
        let i = rng.random_range(0..shapes.len());
        let j = rng.random_range(0..shapes.len());
        let pa = Pose::new(Vector3::zeros(), random_rotation(&mut rng));
        let rb = random_rotation(&mut rng);
        let e = random_unit(&mut rng);
        let Some(s) = touching_distance(
            &shapes[i], &dense[i], &pa, &shapes[j], &dense[j], rb, e, 1e-6,
        ) else {
            continue;
        };
        for (f, want) in [(0.998, true), (1.002, false)] {
            let sa = BodyState {
                pose: pa,
                velocity: Vector3::new(0.1, 0.0, 0.0),
                angular_velocity: Vector3::new(0.0, 0.2, 0.1),
                mass: 1.0,
            };
            let sb = BodyState {
                pose: Pose::new(e * (s * f), rb),
                velocity: Vector3::zeros(),
                angular_velocity: Vector3::new(0.3, 0.0, 0.0),
                mass: 1.0,
            };
            let mut got = [false; 2];
            let mut res = Vec::with_capacity(2);
            for (k, brute) in [false, true].into_iter().enumerate() {
                let c = thread_cpu();
                let r = contact_pair_with(
                    &shapes[i],
                    &sa,
                    &shapes[j],
                    &sb,
                    &model,
                    1e-4,
                    &mut PairCache::default(),
                    &mut scratch,
                    &DetectOptions {
                        brute_force: brute,
                        ..Default::default()
                    },
                )
                .unwrap();
                if brute {
                    cpu_brute += thread_cpu() - c;
                } else {
                    cpu_hier += thread_cpu() - c;
                }
                got[k] = r.in_contact;
                if !brute {
                    unresolved += r.unresolved_cells;
                    worst_f = worst_f.max((r.force_on_a + r.force_on_b).norm());
                    let ta = sa.pose.position.cross(&r.force_on_a);
                    let tb = sb.pose.position.cross(&r.force_on_b);
                    let tot = r.torque_on_a + r.torque_on_b + ta + tb;
                    let sc = r.torque_on_a.norm() + r.torque_on_b.norm() + ta.norm() + tb.norm();
                    if sc > 0.0 {
                        worst_t = worst_t.max(tot.norm() / sc);
                    }
                }
                res.push(r);
            }
            if res[0].in_contact && res[1].in_contact {
                let (h, b) = (&res[0], &res[1]);
                let fs = b.force_on_b.norm().max(1e-300);
                worst_bf = worst_bf.max((h.force_on_b - b.force_on_b).norm() / fs);
                let pen = |r: &shtool::dem::PairResult| {
                    r.patches
                        .iter()
                        .map(|p| p.max_penetration)
                        .fold(0.0, f64::max)
                };
                let ds = pen(b).max(1e-300);
                worst_bd = worst_bd.max((pen(h) - pen(b)).abs() / ds);
            }
            if want && !got[0] {
                missed += 1;
            }
            if !want && got[0] {
                false_pos += 1;
            }
            if got[0] != got[1] {
                disagree += 1;
            }
        }
        n += 1;
        if n % 1000 == 0 {
            eprintln!(
                "{n} poses, {:.0} s: missed {missed}, false {false_pos}, disagree {disagree}",
                t0.elapsed().as_secs_f64()
            );
        }
    }
    println!(
        "degree {degree}, density {density}: {n} poses ({} evaluations each way): missed contacts at 0.998 s: {missed}; contacts at 1.002 s: {false_pos}; hierarchical vs brute force disagreements: {disagree}; worst relative force difference hierarchical vs brute force {worst_bf:e}, penetration {worst_bd:e}; unresolved cells: {unresolved}; max |F_a + F_b| = {worst_f:e}; max relative angular-momentum residual = {worst_t:e}; {:.0} s wall, {:.1} s thread CPU ({:.1} s hierarchical, {:.1} s brute force, the rest the dense reference)",
        2 * n,
        t0.elapsed().as_secs_f64(),
        thread_cpu() - c0,
        cpu_hier,
        cpu_brute
    );
}
