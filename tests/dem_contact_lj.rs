//! The paper's pairwise Lennard-Jones asperity interaction (`dem::law::lj_pair`,
//! `dem::query::asperity_pairs`): hierarchical pair search against every pair of asperities,
//! force and torque against finite differences of the energy, momentum, two spheres against
//! the closed-form surface double integral. Real particles from ../shared/data/sh/nist.

use nalgebra::{UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use shtool::dem::law::lj_pair::LjPair;
use shtool::dem::query::asperity_pairs::{AsperityScratch, LjPairResult, lj_pair_forces};
use shtool::dem::reference::{dense_surface, random_rotation, random_unit, touching_distance};
use shtool::dem::{Pose, RigidShape, RigidShapeOptions};
use shtool::math::ShCoeffs;
use shtool::shape::Particle;
use std::path::PathBuf;
use std::sync::Arc;

mod common;
use common::dem::nist;

fn plan(p: &Particle, density: usize) -> Arc<RigidShape> {
    RigidShape::plan(
        p,
        &RigidShapeOptions {
            density,
            ..Default::default()
        },
    )
    .unwrap()
}

fn eval(
    a: &RigidShape,
    pa: &Pose,
    b: &RigidShape,
    pb: &Pose,
    law: &LjPair,
    brute: bool,
) -> LjPairResult {
    lj_pair_forces(a, pa, b, pb, law, brute, &mut AsperityScratch::default()).unwrap()
}

fn rel(x: &Vector3<f64>, y: &Vector3<f64>, scale: f64) -> f64 {
    (x - y).norm() / scale
}

fn momentum_residual(r: &LjPairResult, pa: &Pose, pb: &Pose) -> f64 {
    let ta = pa.position.cross(&r.force_on_a);
    let tb = pb.position.cross(&r.force_on_b);
    let s = r.torque_on_a.norm() + r.torque_on_b.norm() + ta.norm() + tb.norm();
    (r.torque_on_a + r.torque_on_b + ta + tb).norm() / s.max(1e-300)
}

/// Real pairs at gaps from overlap to beyond the cut-off: the hierarchical selection keeps
/// every interacting asperity (same pairs, energy, force and torque as the all-pairs sum),
/// action = −reaction exactly, angular momentum to round-off, and the force and torque are
/// −∇U by central differences of the energy (translations and rotations of B).
#[test]
fn real_pairs_hierarchy_matches_all_pairs_and_forces_are_energy_gradients() {
    let shapes = [
        plan(&nist("ma165", 3, 10), 32),
        plan(&nist("cement141", 2, 10), 32),
    ];
    let dense: Vec<_> = shapes.iter().map(|s| dense_surface(s, 60)).collect();
    let rbar = shapes[0].mean_radius();
    let law = LjPair::new(1.0, 0.05 * rbar, None).unwrap();
    let rc = law.cutoff();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let (mut worst_h, mut worst_m, mut worst_fd, mut worst_tfd) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut n_pairs, mut n_attr, mut n_far) = (0, 0, 0);
    let mut tried = 0;
    while tried < 8 {
        let (i, j) = (tried % 2, (tried / 2) % 2);
        let pa = Pose::new(Vector3::zeros(), random_rotation(&mut rng));
        let rb = random_rotation(&mut rng);
        let e = random_unit(&mut rng);
        let Some(s) = touching_distance(
            &shapes[i], &dense[i], &pa, &shapes[j], &dense[j], rb, e, 1e-6,
        ) else {
            continue;
        };
        tried += 1;
        for gap in [-0.005 * s, 0.0, 0.3 * rc, 0.6 * rc, 1.5 * rc] {
            let pb = Pose::new(e * (s + gap), rb);
            let h = eval(&shapes[i], &pa, &shapes[j], &pb, &law, false);
            let b = eval(&shapes[i], &pa, &shapes[j], &pb, &law, true);
            assert_eq!(h.pairs, b.pairs, "gap {gap}");
            if b.pairs == 0 {
                n_far += 1;
                assert_eq!(h.force_on_b, Vector3::zeros());
                continue;
            }
            n_pairs += 1;
            assert!(h.sites[0] <= b.sites[0] && h.sites[1] <= b.sites[1]);
            let fs = b.force_on_b.norm();
            let ts = b.torque_on_b.norm().max(b.torque_on_a.norm());
            worst_h = worst_h
                .max((h.energy - b.energy).abs() / b.energy.abs())
                .max(rel(&h.force_on_b, &b.force_on_b, fs))
                .max(rel(&h.torque_on_a, &b.torque_on_a, ts))
                .max(rel(&h.torque_on_b, &b.torque_on_b, ts));
            assert_eq!(h.force_on_a, -h.force_on_b);
            worst_m = worst_m.max(momentum_residual(&h, &pa, &pb));
            if h.force_on_b.dot(&e) < 0.0 {
                n_attr += 1;
            }
            // F_B = −∂U/∂x_B, τ_B = −∂U/∂θ_B (rotations about B's centroid)
            let step = 1e-6 * rbar;
            let mut fd = Vector3::zeros();
            let mut tfd = Vector3::zeros();
            for k in 0..3 {
                let dx = Vector3::ith(k, step);
                let u = |p: Pose| eval(&shapes[i], &pa, &shapes[j], &p, &law, false).energy;
                fd[k] = -(u(Pose::new(pb.position + dx, rb)) - u(Pose::new(pb.position - dx, rb)))
                    / (2.0 * step);
                let ang = 1e-6;
                let rot = |t: f64| {
                    Pose::new(
                        pb.position,
                        UnitQuaternion::from_scaled_axis(Vector3::ith(k, t)) * rb,
                    )
                };
                tfd[k] = -(u(rot(ang)) - u(rot(-ang))) / (2.0 * ang);
            }
            worst_fd = worst_fd.max(rel(&fd, &h.force_on_b, fs));
            worst_tfd = worst_tfd.max(rel(&tfd, &h.torque_on_b, ts));
        }
    }
    eprintln!(
        "{n_pairs} interacting poses ({n_attr} attractive), {n_far} beyond the cut-off: hierarchy vs all pairs {worst_h:.2e}, momentum {worst_m:.2e}, force vs -dU/dx {worst_fd:.2e}, torque vs -dU/dθ {worst_tfd:.2e}"
    );
    assert!(n_pairs >= 20 && n_attr >= 8 && n_far >= 4);
    assert!(worst_h <= 1e-12, "hierarchy vs all pairs {worst_h:e}");
    assert!(worst_m <= 1e-12, "angular momentum {worst_m:e}");
    assert!(worst_fd <= 1e-6, "force vs finite differences {worst_fd:e}");
    assert!(
        worst_tfd <= 1e-6,
        "torque vs finite differences {worst_tfd:e}"
    );
}

fn sphere(r: f64, density: usize) -> Arc<RigidShape> {
    let p = Particle::new(ShCoeffs::sphere(r, 0), [0.3, -0.2, 0.1]).unwrap();
    plan(&p, density)
}

/// Two spheres (R = 1 and 0.7, σ = 0.1, r_c = 2.5σ): the pairwise sum converges to the
/// closed-form double integral of φ over the two surfaces as the node density grows, at
/// repulsive, near-minimum and attractive gaps.
#[test]
fn two_spheres_converge_to_the_surface_double_integral() {
    let law = LjPair::new(1.0, 0.1, None).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let rots: Vec<_> = (0..2).map(|_| random_rotation(&mut rng)).collect();
    let e = random_unit(&mut rng);
    let mut last = f64::INFINITY;
    // measured (examples/lj_pair_convergence): worst of axial and transverse error
    // 1.5e-1, 1.8e-2, 9.5e-4, 2.4e-4 at N_p = 48, 96, 192, 384
    for np in [48, 96, 192, 384] {
        let (a, b) = (sphere(1.0, np), sphere(0.7, np));
        let mut worst = 0.0f64;
        for g in [0.09, 0.112, 0.15] {
            let d = 1.7 + g;
            let (_, f) = law.sphere_sphere(1.0, 0.7, d).unwrap();
            let pa = Pose::new(Vector3::zeros(), rots[0]);
            let pb = Pose::new(e * d, rots[1]);
            let r = eval(&a, &pa, &b, &pb, &law, false);
            // axial error, and the transverse force (zero for spheres)
            worst = worst
                .max((r.force_on_b.dot(&e) - f).abs() / f.abs())
                .max(rel(&r.force_on_b, &(e * r.force_on_b.dot(&e)), f.abs()));
        }
        eprintln!("N_p = {np}: worst relative force error {worst:.2e}");
        assert!(
            worst < last,
            "no convergence at N_p = {np}: {worst:e} ≥ {last:e}"
        );
        last = worst;
    }
    assert!(last <= 5e-4, "N_p = 384: {last:e}");
}

/// Far apart: no pairs, zero force; bad parameters and non-finite poses are errors.
#[test]
fn far_pairs_and_bad_input() {
    let a = sphere(1.0, 16);
    let law = LjPair::new(1.0, 0.1, None).unwrap();
    let far = Pose::new(
        Vector3::new(2.0 + law.cutoff() + 1e-9, 0.0, 0.0),
        Default::default(),
    );
    let r = eval(&a, &Pose::identity(), &a, &far, &law, false);
    assert_eq!((r.pairs, r.energy), (0, 0.0));
    let bad = Pose::new(Vector3::new(f64::NAN, 0.0, 0.0), Default::default());
    assert!(
        lj_pair_forces(
            &a,
            &Pose::identity(),
            &a,
            &bad,
            &law,
            false,
            &mut AsperityScratch::default()
        )
        .is_err()
    );
    // coincident poses: finite result, a warning
    let r = eval(&a, &Pose::identity(), &a, &Pose::identity(), &law, false);
    assert!(r.force_on_b.iter().all(|v| v.is_finite()) && r.energy.is_finite());
    assert!(!r.warnings.is_empty());
}

/// `shtool contact --law lj-pair`: JSON with action = −reaction; a cut-off below 0.8σ or a
/// non-positive σ is a clear error and a non-zero exit.
#[test]
fn cli_lj_pair() {
    use std::process::Command;
    let f = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist/ma165");
    let (a, b) = (f.join("ma165-anm-00001.dat"), f.join("ma165-anm-00002.dat"));
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_shtool"))
            .arg("contact")
            .arg(&a)
            .arg(&b)
            .args(["--pose-a", "0,0,0,1,0,0,0", "--pose-b", "1,0,0,1,0,0,0"])
            .args(["--law", "lj-pair", "--density", "16"])
            .args(extra)
            .output()
            .unwrap()
    };
    let o = run(&["--sigma", "1", "--max-degree", "10", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["pairs"].as_u64().unwrap() > 0);
    for k in 0..3 {
        let (fa, fb) = (
            v["force_on_a"][k].as_f64().unwrap(),
            v["force_on_b"][k].as_f64().unwrap(),
        );
        assert_eq!(fa, -fb);
    }
    for bad in [
        &["--sigma", "0.05", "--cutoff", "0.03"][..],
        &["--sigma", "-1"][..],
        &["--sigma", "0.05", "--cutoff", "nan"][..],
    ] {
        let o = run(bad);
        assert!(!o.status.success(), "{bad:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            err.contains("sigma") || err.contains("cut-off") || err.contains("positive"),
            "{err}"
        );
    }
}
