//! Contact between SH particles: two spheres against the analytic laws and the lens volume,
//! momentum conservation, detection against brute force and against dense sampling, overlap
//! volume against quasi-Monte-Carlo, degenerate poses. Real particles are read from
//! ../shared/data/sh/nist (relative to the repository root).

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use shtool::dem::query::{DetectOptions, contact_pair_with};
use shtool::dem::reference::{
    dense_surface, qmc_overlap_volume, random_rotation, random_touching, random_unit,
    touching_distance,
};
use shtool::dem::{
    BodyState, ContactModel, ContactScratch, NormalLaw, PairCache, PairResult, Pose, RigidShape,
    RigidShapeOptions,
};
use shtool::math::ShCoeffs;
use shtool::shape::Particle;
use std::path::PathBuf;
use std::sync::Arc;

mod common;
use common::dem::nist;

/// Touching distance along `e` with both bodies at the identity rotation (dense surfaces of
/// `res` rings, bisection to `tol`).
fn touching_at_identity(
    a: &RigidShape,
    b: &RigidShape,
    e: Vector3<f64>,
    res: usize,
    tol: f64,
) -> f64 {
    let (da, db) = (dense_surface(a, res), dense_surface(b, res));
    let id = Pose::identity();
    touching_distance(a, &da, &id, b, &db, id.rotation, e, tol).expect("the bodies touch along e")
}

fn sphere(r: f64, density: usize) -> Arc<RigidShape> {
    let p = Particle::new(ShCoeffs::sphere(r, 0), [0.3, -0.2, 0.1]).unwrap();
    RigidShape::plan(
        &p,
        &RigidShapeOptions {
            density,
            ..Default::default()
        },
    )
    .unwrap()
}

fn state(pose: Pose) -> BodyState {
    BodyState {
        pose,
        ..Default::default()
    }
}

#[test]
fn two_spheres_match_hooke_hertz_and_the_lens_at_every_density() {
    let (r1, r2) = (1.0, 0.7);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let mut worst = [0.0f64; 5];
    for density in [6, 10, 16, 24, 48, 96] {
        let a = sphere(r1, density);
        let b = sphere(r2, density);
        for _ in 0..8 {
            let delta = 0.005 + 0.2 * rng.random::<f64>();
            let e = random_unit(&mut rng);
            let pa = Pose::new(Vector3::new(0.1, 0.2, -0.3), random_rotation(&mut rng));
            let pb = Pose::new(
                pa.position + e * (r1 + r2 - delta),
                random_rotation(&mut rng),
            );
            let lens = std::f64::consts::PI
                * delta
                * delta
                * ((r1 + r2 - delta).powi(2) + 2.0 * (r1 + r2 - delta) * (r1 + r2)
                    - 3.0 * (r1 - r2) * (r1 - r2))
                / (12.0 * (r1 + r2 - delta));
            for law in [
                NormalLaw::Hooke { stiffness: 1e5 },
                NormalLaw::Hertz {
                    youngs: 1e7,
                    poisson: 0.3,
                },
                // the paper's Lennard-Jones interaction: for two spheres, the LJ force of the
                // separation s = 2^{1/6}σ − δ (touching at the potential's minimum)
                NormalLaw::LennardJones {
                    epsilon: 1e-2,
                    sigma: 1.0,
                },
            ] {
                let model = ContactModel {
                    normal: law,
                    compute_volume: true,
                    ..Default::default()
                };
                let want = match law {
                    NormalLaw::Hooke { stiffness } => stiffness * delta,
                    NormalLaw::Hertz { youngs, poisson } => {
                        let es = youngs / (2.0 * (1.0 - poisson * poisson));
                        4.0 / 3.0 * es * (r1 * r2 / (r1 + r2)).sqrt() * delta.powf(1.5)
                    }
                    NormalLaw::LennardJones { epsilon, sigma } => {
                        let s = 2f64.powf(1.0 / 6.0) * sigma - delta;
                        assert!(s >= 0.8 * sigma, "outside the LJ branch");
                        24.0 * epsilon / s * (2.0 * (sigma / s).powi(12) - (sigma / s).powi(6))
                    }
                    _ => unreachable!(),
                };
                let res = cold_contact(&a, pa, &b, pb, &model, 1e-6);
                assert!(res.in_contact, "density {density}, delta {delta}");
                assert_eq!(res.patches.len(), 1, "density {density}");
                let f = res.force_on_b;
                let rel = (f.norm() - want).abs() / want;
                let dir = (f.normalize() - e).norm();
                let vrel = (res.patches[0].overlap_volume - lens).abs() / lens;
                let k = match law {
                    NormalLaw::Hooke { .. } => 0,
                    NormalLaw::Hertz { .. } => 1,
                    _ => 4,
                };
                worst[k] = worst[k].max(rel);
                worst[2] = worst[2].max(dir);
                worst[3] = worst[3].max(vrel);
            }
        }
    }
    eprintln!(
        "two spheres: worst relative Hooke {:e}, Hertz {:e}, Lennard-Jones {:e}, direction {:e}, \
         lens volume {:e}",
        worst[0], worst[1], worst[4], worst[2], worst[3]
    );
    assert!(
        worst[0] <= 1e-9 && worst[1] <= 1e-9 && worst[4] <= 1e-9,
        "{worst:?}"
    );
    // the direction comes from the deepest points found by finite-difference Newton steps
    assert!(worst[2] <= 1e-8, "{worst:?}");
    assert!(worst[3] <= 1e-9, "{worst:?}");
}

/// Quasi-Monte-Carlo overlap volume of A and B (400 000 points) in the box of the points of
/// both dense surfaces (`fa`, `fb`, spacing π/80 of the larger radius) inside the other,
/// padded by two sampling spacings: (volume, points inside).
fn qmc_of_pair(
    a: &RigidShape,
    fa: &[Vector3<f64>],
    pa: &Pose,
    b: &RigidShape,
    fb: &[Vector3<f64>],
    pb: &Pose,
) -> (f64, u64) {
    let (mut lo, mut hi) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for (sh, pts, p, other, po) in [(a, fa, pa, b, pb), (b, fb, pb, a, pa)] {
        let (o, m) = sh.sh_frame(p);
        for x in pts.iter().map(|x| o + m * x) {
            if other.contains_body(&po.inverse_transform_point(&x)) {
                lo = lo.inf(&x);
                hi = hi.sup(&x);
            }
        }
    }
    let spacing =
        std::f64::consts::PI / 80.0 * a.max_radius_about_origin().max(b.max_radius_about_origin());
    let pad = Vector3::repeat(2.0 * spacing);
    qmc_overlap_volume(a, pa, b, pb, lo - pad, hi + pad, 400_000)
}

/// One contact evaluation of A and B at rest at `pa`, `pb` from a fresh cache (no history),
/// the default detection options.
fn cold_contact(
    a: &RigidShape,
    pa: Pose,
    b: &RigidShape,
    pb: Pose,
    model: &ContactModel,
    dt: f64,
) -> PairResult {
    contact_pair_with(
        a,
        &state(pa),
        b,
        &state(pb),
        model,
        dt,
        &mut PairCache::default(),
        &mut ContactScratch::default(),
        &DetectOptions::default(),
    )
    .unwrap()
}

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

/// Random close pose of B (file poses are not needed: body poses directly).
fn close_pose(
    a: &RigidShape,
    b: &RigidShape,
    rng: &mut Xoshiro256PlusPlus,
    shrink: f64,
) -> (Pose, Pose) {
    let pa = Pose::new(Vector3::zeros(), random_rotation(rng));
    let e = random_unit(rng);
    let d = shrink * (a.outer_radius() + b.outer_radius());
    (pa, Pose::new(e * d, random_rotation(rng)))
}

/// Hertz (E = 1e6) with friction μ = 0.5 and damping from the restitution coefficient.
fn hertz_with_friction(poisson: f64, restitution: f64) -> ContactModel {
    ContactModel {
        normal: NormalLaw::Hertz {
            youngs: 1e6,
            poisson,
        },
        friction: 0.5,
        restitution,
        ..Default::default()
    }
}

#[test]
fn momentum_is_conserved_on_real_pairs() {
    let a = plan(&nist("ma165", 1, 10), 32);
    let b = plan(&nist("ma165", 2, 10), 32);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let model = hertz_with_friction(0.25, 0.7);
    let (mut worst_f, mut worst_t, mut contacts) = (0.0f64, 0.0f64, 0);
    for _ in 0..40 {
        let shrink = 0.55 + 0.2 * rng.random::<f64>();
        let (pa, pb) = close_pose(&a, &b, &mut rng, shrink);
        let sa = BodyState {
            pose: pa,
            velocity: Vector3::new(0.1, -0.2, 0.3),
            angular_velocity: Vector3::new(0.5, 0.1, -0.2),
            mass: 1.0,
        };
        let sb = BodyState {
            pose: pb,
            velocity: Vector3::new(-0.1, 0.0, 0.2),
            angular_velocity: Vector3::new(-0.3, 0.4, 0.1),
            mass: 1.0,
        };
        let r = shtool::dem::contact_pair(
            &a,
            &sa,
            &b,
            &sb,
            &model,
            1e-3,
            &mut PairCache::default(),
            &mut ContactScratch::default(),
        )
        .unwrap();
        if !r.in_contact {
            continue;
        }
        contacts += 1;
        let fs = r.force_on_a + r.force_on_b;
        assert_eq!(
            fs,
            Vector3::zeros(),
            "force_on_a + force_on_b must be exactly 0"
        );
        let ta = pa.position.cross(&r.force_on_a);
        let tb = pb.position.cross(&r.force_on_b);
        let total = r.torque_on_a + r.torque_on_b + ta + tb;
        let scale = r.torque_on_a.norm() + r.torque_on_b.norm() + ta.norm() + tb.norm();
        worst_t = worst_t.max(total.norm() / scale);
        worst_f = worst_f.max(fs.norm());
        assert!(r.force_on_a.iter().all(|v| v.is_finite()));
    }
    eprintln!("momentum: {contacts} contacts, worst angular {worst_t:e}");
    assert!(contacts >= 10, "only {contacts} contacts");
    assert!(worst_t <= 1e-12, "angular momentum {worst_t:e}");
}

#[test]
fn detection_agrees_with_brute_force_and_dense_sampling() {
    // 150 random directions and orientations (300 poses) on two real pairs at degree 10; the full 10⁴
    // poses run in examples/contact_detection.rs (docs/contact.md)
    let pairs = [
        (("ma165", 3), ("ma165", 4)),
        (("cement141", 2), ("cement141", 3)),
    ];
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let model = ContactModel::default();
    let mut cache = PairCache::default();
    let mut scratch = ContactScratch::default();
    let (mut checked, mut bad) = (0, Vec::new());
    let (mut proven, mut certified_runs) = (0, 0);
    for ((fa, ia), (fb, ib)) in pairs {
        let a = plan(&nist(fa, ia, 10), 32);
        let b = plan(&nist(fb, ib, 10), 32);
        let da = dense_surface(&a, 60);
        let db = dense_surface(&b, 60);
        for _ in 0..75 {
            let Some((pa, rb, e, s)) = random_touching(&a, &da, &b, &db, &mut rng, 1e-5) else {
                continue;
            };
            for (f, want) in [(0.998, true), (1.002, false)] {
                let pb = Pose::new(e * (s * f), rb);
                let mut res = [false; 3];
                // default, brute force, and (every third pose) the certified top-level test
                let modes: &[(bool, bool)] = if checked % 3 == 0 {
                    &[(false, false), (true, false), (false, true)]
                } else {
                    &[(false, false), (true, false)]
                };
                for (k, &(brute, certified)) in modes.iter().enumerate() {
                    let o = DetectOptions {
                        brute_force: brute,
                        certified_top: certified,
                        ..Default::default()
                    };
                    let r = contact_pair_with(
                        &a,
                        &state(pa),
                        &b,
                        &state(pb),
                        &model,
                        0.0,
                        &mut cache,
                        &mut scratch,
                        &o,
                    )
                    .unwrap();
                    res[k] = r.in_contact;
                    if certified {
                        certified_runs += 1;
                        // a complete proof: nothing deeper than the gap tolerance hides
                        if r.unresolved_cells == 0 {
                            proven += 1;
                            let tol = o.gap_tolerance * a.outer_radius().max(b.outer_radius());
                            assert!(
                                r.hidden_penetration <= tol * (1.0 + 1e-9),
                                "hidden {} > {tol}",
                                r.hidden_penetration
                            );
                        }
                    } else {
                        assert!(r.hidden_penetration >= 0.0);
                    }
                }
                if modes.len() == 2 {
                    res[2] = res[0];
                }
                checked += 1;
                if res[0] != want || res[1] != res[0] || res[2] != res[0] {
                    bad.push((s, f, res));
                }
            }
        }
    }
    eprintln!(
        "detection: {checked} poses, {} disagreements {:?}; certified top-level test on {certified_runs}, complete proof on {proven}",
        bad.len(),
        &bad[..bad.len().min(5)]
    );
    assert!(checked >= 250, "{checked}");
    assert!(bad.is_empty(), "{} of {checked} poses disagree", bad.len());
}

#[test]
fn overlap_volume_matches_quasi_monte_carlo_on_real_pairs() {
    let a = plan(
        &nist("ma165", 5, 20),
        shtool::dem::rigid_shape::DEFAULT_DENSITY,
    );
    let b = plan(
        &nist("cement141", 3, 20),
        shtool::dem::rigid_shape::DEFAULT_DENSITY,
    );
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let model = ContactModel {
        compute_volume: true,
        ..Default::default()
    };
    let mut worst = 0.0f64;
    let mut n = 0;
    let da = dense_surface(&a, 40);
    let db = dense_surface(&b, 40);
    let fa = dense_surface(&a, 80);
    let fb = dense_surface(&b, 80);
    while n < 4 {
        let Some((pa, rb, e, s)) = random_touching(&a, &da, &b, &db, &mut rng, 1e-6) else {
            continue;
        };
        let pb = Pose::new(e * (0.98 * s), rb);
        let r = cold_contact(&a, pa, &b, pb, &model, 0.0);
        if r.patches.len() != 1 {
            continue;
        }
        let (vq, inside) = qmc_of_pair(&a, &fa, &pa, &b, &fb, &pb);
        let v = r.patches[0].overlap_volume;
        let rel = (v - vq).abs() / vq;
        eprintln!("volume: quadrature {v:.6e}, QMC {vq:.6e} ({inside} points), relative {rel:.2e}");
        worst = worst.max(rel);
        n += 1;
    }
    assert!(worst <= 0.01, "worst relative volume difference {worst:e}");
}

/// The overlap volume at the contact degree of the fidelity rules (degree 4, the default
/// quadrature of that degree: 32 azimuths, 16 points per interval) against quasi-Monte-Carlo
/// on real pairs (ma165 1 and 2) at 0.98 and 0.96 of the touching distance.
#[test]
fn overlap_volume_at_degree_4_matches_quasi_monte_carlo() {
    let density = shtool::dem::rigid_shape::DEFAULT_DENSITY;
    let a = plan(&nist("ma165", 1, 4), density);
    let b = plan(&nist("ma165", 2, 4), density);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let model = ContactModel {
        compute_volume: true,
        ..Default::default()
    };
    let (da, db) = (dense_surface(&a, 40), dense_surface(&b, 40));
    let (fa, fb) = (dense_surface(&a, 80), dense_surface(&b, 80));
    let mut worst = 0.0f64;
    for frac in [0.98, 0.96] {
        let mut n = 0;
        while n < 3 {
            let Some((pa, rb, e, s)) = random_touching(&a, &da, &b, &db, &mut rng, 1e-6) else {
                continue;
            };
            let pb = Pose::new(e * (frac * s), rb);
            let r = cold_contact(&a, pa, &b, pb, &model, 0.0);
            if !r.in_contact {
                continue;
            }
            let (vq, inside) = qmc_of_pair(&a, &fa, &pa, &b, &fb, &pb);
            let v: f64 = r.patches.iter().map(|p| p.overlap_volume).sum();
            let rel = (v - vq).abs() / vq;
            eprintln!(
                "degree 4, {frac} of touching: quadrature {v:.6e}, QMC {vq:.6e} ({inside} points), relative {rel:.2e}"
            );
            worst = worst.max(rel);
            n += 1;
        }
    }
    eprintln!("degree 4: worst relative volume difference {worst:.2e}");
    assert!(worst <= 0.01, "worst relative volume difference {worst:e}");
}

#[test]
fn deep_grazing_and_coincident_poses_are_finite() {
    let a = plan(&nist("ma165", 6, 10), 24);
    let b = plan(&nist("ma165", 7, 10), 24);
    let model = ContactModel {
        normal: NormalLaw::Hertz {
            youngs: 1e6,
            poisson: 0.3,
        },
        friction: 0.3,
        compute_volume: true,
        ..Default::default()
    };
    let mut cases = vec![
        ("coincident", Pose::identity(), Pose::identity()),
        (
            "centre inside",
            Pose::identity(),
            Pose::new(
                Vector3::new(0.3 * a.inner_radius(), 0.0, 0.0),
                Pose::identity().rotation,
            ),
        ),
    ];
    // grazing: at the dense touching distance
    let e = Vector3::new(0.3, -0.5, 0.8).normalize();
    let s = touching_at_identity(&a, &b, e, 60, 1e-9);
    cases.push((
        "grazing",
        Pose::identity(),
        Pose::new(e * s, Pose::identity().rotation),
    ));
    // one almost inside the other: B shrunk inside A
    let small = RigidShape::plan(
        &nist("ma165", 7, 10),
        &RigidShapeOptions {
            size_scale: 0.3,
            density: 24,
            ..Default::default()
        },
    )
    .unwrap();
    for (what, pa, pb) in cases {
        let r = shtool::dem::contact_pair(
            &a,
            &state(pa),
            &b,
            &state(pb),
            &model,
            1e-4,
            &mut PairCache::default(),
            &mut ContactScratch::default(),
        )
        .unwrap();
        eprintln!(
            "{what}: in contact {}, |F| {:e}, warnings {:?}",
            r.in_contact,
            r.force_on_a.norm(),
            r.warnings
        );
        assert!(
            r.force_on_a
                .iter()
                .chain(r.torque_on_a.iter())
                .all(|v| v.is_finite()),
            "{what}"
        );
        for p in &r.patches {
            assert!(
                p.overlap_volume.is_finite() && p.max_penetration.is_finite(),
                "{what}"
            );
        }
        if what != "grazing" {
            assert!(r.in_contact, "{what}");
        }
    }
    let r = shtool::dem::contact_pair(
        &a,
        &state(Pose::identity()),
        &small,
        &state(Pose::identity()),
        &model,
        1e-4,
        &mut PairCache::default(),
        &mut ContactScratch::default(),
    )
    .unwrap();
    eprintln!(
        "nested: in contact {}, warnings {:?}",
        r.in_contact, r.warnings
    );
    assert!(r.in_contact && r.force_on_a.iter().all(|v| v.is_finite()));
}

#[test]
fn far_pairs_and_friction_history() {
    let a = plan(&nist("cement141", 4, 10), 24);
    let b = plan(&nist("cement141", 5, 10), 24);
    let far = Pose::new(
        Vector3::new(3.0 * (a.outer_radius() + b.outer_radius()), 0.0, 0.0),
        Pose::identity().rotation,
    );
    let mut cache = PairCache::default();
    let mut scratch = ContactScratch::default();
    let r = shtool::dem::contact_pair(
        &a,
        &state(Pose::identity()),
        &b,
        &state(far),
        &ContactModel::default(),
        1e-3,
        &mut cache,
        &mut scratch,
    )
    .unwrap();
    assert!(!r.in_contact && r.nodes_tested == 0);
    // sliding contact: the tangential force grows, then saturates at μ F_n
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let e = random_unit(&mut rng);
    let s = touching_at_identity(&a, &b, e, 40, 1e-7);
    let model = ContactModel {
        normal: NormalLaw::Hooke { stiffness: 1e3 },
        friction: 0.4,
        ..Default::default()
    };
    let t = e.cross(&Vector3::new(0.3, 0.1, 0.9)).normalize();
    let mut last = 0.0;
    let mut ids = Vec::new();
    for step in 0..40 {
        let sb = BodyState {
            pose: Pose::new(
                e * (0.99 * s) + t * (1e-4 * step as f64),
                Pose::identity().rotation,
            ),
            velocity: t * 0.1,
            angular_velocity: Vector3::zeros(),
            mass: 1.0,
        };
        let r = shtool::dem::contact_pair(
            &a,
            &state(Pose::identity()),
            &b,
            &sb,
            &model,
            1e-3,
            &mut cache,
            &mut scratch,
        )
        .unwrap();
        assert!(r.in_contact);
        let p = &r.patches[0];
        ids.push(p.id);
        let ft = p.tangential_force.norm();
        assert!(ft <= 0.4 * p.normal_force * (1.0 + 1e-12), "Coulomb limit");
        assert!(ft >= last * 0.5 || p.slip > 0.0);
        last = ft;
    }
    assert!(
        ids.windows(2).filter(|w| w[0] == w[1]).count() >= 30,
        "patch ids must persist: {ids:?}"
    );
    let json = serde_json::to_string(&cache).unwrap();
    let back: PairCache = serde_json::from_str(&json).unwrap();
    assert_eq!(back, cache);
}

/// Temporal coherence: along a trajectory through a contact, the calls that reuse the kept
/// cells give the contacts and forces of full detections (same friction history) to
/// round-off; with the tracking window (the default) the deepest points are followed by Newton
/// steps instead, and agree to the location precision of the deepest-point search (≤ 1e-6).
#[test]
fn warm_detection_matches_full_detection_along_a_trajectory() {
    let kept_only = DetectOptions {
        track_steps: 0,
        ..Default::default()
    };
    let fast = (1.003, 0.988, 60, 2e-4);
    warm_against_full(&kept_only, 1e-12, false, fast);
    warm_against_full(&DetectOptions::default(), 1e-6, true, fast);
    // a slow approach (the motion per call below the clearance): windows without patches
    // carry the pair up to the contact, which must start at the same call
    let slow = (1.006, 0.996, 120, 2e-5);
    let (clear, _, _) = warm_against_full(&DetectOptions::default(), 1e-6, true, slow);
    assert!(clear >= 20, "only {clear} calls out of contact in a window");
    // rolling in contact at a fixed distance (1e-3 rad per call): the motion passes the
    // detection cache's allowance inside windows with patches; no tracked call renews it (that
    // would skip the search for new maxima: docs/contact.md, rule (g)), the call runs a
    // detection on the renewed cache's kept nodes instead (rule (j)), whose contacts and
    // forces are those of the full detection (checked call by call in warm_against_full)
    let rolling = (0.995, 0.995, 60, 1e-3);
    let (_, renewed, detected) = warm_against_full(&DetectOptions::default(), 1e-6, true, rolling);
    assert_eq!(
        renewed, 0,
        "a window with patches renewed its detection cache"
    );
    assert!(
        detected >= 2,
        "only {detected} detections on a renewed cache in contact"
    );
    // rolling towards contact: the windows before it have no patches and renew the cache
    let near = (1.008, 0.997, 120, 1e-3);
    let (_, renewed, _) = warm_against_full(&DetectOptions::default(), 1e-6, true, near);
    assert!(
        renewed >= 2,
        "only {renewed} calls renewed the detection cache"
    );
}

/// Along two trajectories (scale of the touching distance from `f0` to `f1` in `n` calls, a
/// rotation of `rot` rad per call), `warm_opts` with a carried cache against full detections;
/// returns the calls out of contact made in a window without patches, the tracked calls
/// that renewed the detection cache and the detections in contact on a renewed cache (rule
/// (j)), whose patch depths must match the full detection's to `tol` relative.
fn warm_against_full(
    warm_opts: &DetectOptions,
    tol: f64,
    tracking: bool,
    (f0, f1, n, rot): (f64, f64, usize, f64),
) -> (usize, usize, usize) {
    let a = plan(&nist("ma165", 3, 10), 32);
    let b = plan(&nist("ma165", 4, 10), 32);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let model = hertz_with_friction(0.3, 0.8);
    let full = DetectOptions {
        coherence: false,
        ..Default::default()
    };
    let (mut steps, mut reused, mut tracked, mut worst) = (0, 0, 0, 0.0f64);
    // calls of a window without patches (no detection) before and after the contact
    let mut clear = 0;
    // tracked calls that renewed the detection cache (its pose moved without a detection)
    let mut renewed = 0;
    // detections in contact on a renewed cache, and their worst relative depth difference
    let (mut detected, mut worst_depth) = (0, 0.0f64);
    for _ in 0..2 {
        let e = random_unit(&mut rng);
        let s = touching_at_identity(&a, &b, e, 40, 1e-7);
        let axis = random_unit(&mut rng);
        let (mut cw, mut cc) = (PairCache::default(), PairCache::default());
        let mut scratch = ContactScratch::default();
        for k in 0..n {
            let f = f0 + (f1 - f0) * k as f64 / (n - 1) as f64;
            let sb = BodyState {
                pose: Pose::new(
                    e * (s * f),
                    nalgebra::UnitQuaternion::from_scaled_axis(axis * (rot * k as f64)),
                ),
                velocity: -e * 0.01,
                angular_velocity: axis * 0.2,
                mass: 1.0,
            };
            let sa = state(Pose::identity());
            let pose_before = cw.detection.as_ref().map(|d| d.rotation);
            let w = contact_pair_with(
                &a,
                &sa,
                &b,
                &sb,
                &model,
                1e-3,
                &mut cw,
                &mut scratch,
                warm_opts,
            )
            .unwrap();
            let pose_after = cw.detection.as_ref().map(|d| d.rotation);
            renewed += (w.tracked && pose_before.is_some() && pose_after != pose_before) as usize;
            let c = contact_pair_with(&a, &sa, &b, &sb, &model, 1e-3, &mut cc, &mut scratch, &full)
                .unwrap();
            assert_eq!(w.in_contact, c.in_contact, "step {k}");
            assert_eq!(w.patches.len(), c.patches.len(), "step {k}");
            clear += (w.tracked && !c.in_contact) as usize;
            if c.in_contact
                && !w.tracked
                && w.reused_detection
                && pose_before.is_some()
                && pose_after != pose_before
            {
                detected += 1;
                for (p, q) in w.patches.iter().zip(&c.patches) {
                    let d = (p.max_penetration - q.max_penetration).abs() / q.max_penetration;
                    worst_depth = worst_depth.max(d);
                }
            }
            if c.in_contact {
                steps += 1;
                reused += w.reused_detection as usize;
                tracked += w.tracked as usize;
                let scale = c.force_on_a.norm() + 1e-300;
                let tscale = c.torque_on_a.norm() + c.torque_on_b.norm() + 1e-300;
                worst = worst
                    .max((w.force_on_a - c.force_on_a).norm() / scale)
                    .max((w.torque_on_a - c.torque_on_a).norm() / tscale);
            }
        }
    }
    eprintln!(
        "coherence: {steps} contact steps, {reused} reused, {tracked} tracked, worst relative {worst:e}; {clear} calls out of contact in a window, {renewed} renewed the detection cache, {detected} detected on a renewed cache in contact (depths within {worst_depth:e})"
    );
    assert!(
        worst_depth <= tol,
        "a detection on a renewed cache differs in depth by {worst_depth:e}"
    );
    if !tracking {
        assert_eq!(renewed, 0);
    }
    assert!(steps >= 40, "only {steps} steps in contact");
    assert!(
        reused * 2 >= steps,
        "only {reused} of {steps} steps reused the kept cells"
    );
    if tracking {
        assert!(
            tracked * 5 >= steps,
            "only {tracked} of {steps} steps tracked"
        );
    } else {
        assert_eq!(tracked + clear, 0);
    }
    assert!(worst <= tol, "warm and full detection differ by {worst:e}");
    (clear, renewed, detected)
}

#[test]
fn cli_contact_rejects_bad_input_without_panicking() {
    let exe = env!("CARGO_BIN_EXE_shtool");
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let f = root.join("../shared/data/sh/nist/ma165/ma165-anm-00001.dat");
    let g = root.join("../shared/data/sh/nist/ma165/ma165-anm-00002.dat");
    assert!(
        f.exists() && g.exists(),
        "real data missing: {}",
        f.display()
    );
    let ok_a = "0,0,0,1,0,0,0";
    let ok_b = "40,0,0,1,0,0,0";
    let run = |extra: &[&str], pa: &str, pb: &str| {
        let out = std::process::Command::new(exe)
            .arg("contact")
            .arg(&f)
            .arg(&g)
            .arg("--pose-a")
            .arg(pa)
            .arg("--pose-b")
            .arg(pb)
            .args(["--max-degree", "8", "--density", "16"])
            .args(extra)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).to_string(),
            String::from_utf8_lossy(&out.stdout).to_string(),
        )
    };
    type Case<'a> = (&'a str, Vec<&'a str>, &'a str, &'a str, i32, &'a str);
    let cases: Vec<Case> = vec![
        ("6 numbers", vec![], "0,0,0,1,0,0", ok_b, 2, "7"),
        (
            "not a number",
            vec![],
            "0,0,x,1,0,0,0",
            ok_b,
            2,
            "not a number",
        ),
        (
            "zero quaternion",
            vec![],
            ok_a,
            "40,0,0,0,0,0,0",
            2,
            "quaternion",
        ),
        (
            "NaN quaternion",
            vec![],
            ok_a,
            "40,0,0,NaN,0,0,1",
            2,
            "finite",
        ),
        (
            "unknown law",
            vec!["--law", "spring"],
            ok_a,
            ok_b,
            2,
            "spring",
        ),
        (
            "negative stiffness",
            vec!["--stiffness", "-3"],
            ok_a,
            ok_b,
            2,
            "positive",
        ),
        (
            "negative density",
            vec!["--density", "-5"],
            ok_a,
            ok_b,
            2,
            "density",
        ),
        (
            "levels not ending at N",
            vec!["--levels", "0,4"],
            ok_a,
            ok_b,
            3,
            "must end at the degree",
        ),
    ];
    for (what, extra, pa, pb, code, msg) in cases {
        let (c, err, _) = run(&extra, pa, pb);
        assert_eq!(c, Some(code), "{what}: exit {c:?}, stderr {err}");
        assert!(
            err.contains(msg),
            "{what}: message should mention '{msg}': {err}"
        );
        assert!(!err.contains("panicked"), "{what}: {err}");
    }
    let (c, err, out) = run(&["--json"], ok_a, "30,0,0,1,0,0,0");
    assert_eq!(c, Some(0), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in [
        "in_contact",
        "overlap_volume",
        "max_penetration",
        "normal",
        "contact_point",
        "force_on_a",
        "force_on_b",
        "torque_on_a",
        "torque_on_b",
        "patches",
        "nodes_tested",
        "asperities_tested",
        "seconds",
    ] {
        assert!(v.get(k).is_some(), "JSON key {k} missing");
    }
}

/// Degree 30: the Hertz force is a function of the pose, not of the node density (the
/// deepest points are the global maxima of the depth over each contact, the contacts the
/// connected parts of the overlap): N_p = 48 and 96 agree to ≤ 1e-6 on random close poses.
#[test]
fn degree_30_force_does_not_depend_on_the_density() {
    let parts = [nist("ma165", 20, 30), nist("ma165", 21, 30)];
    let coarse: Vec<_> = parts.iter().map(|p| plan(p, 48)).collect();
    let fine: Vec<_> = parts.iter().map(|p| plan(p, 96)).collect();
    let model = ContactModel {
        normal: NormalLaw::Hertz {
            youngs: 1e6,
            poisson: 0.3,
        },
        ..Default::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(30);
    let mut scratch = ContactScratch::default();
    let call = |sh: &[Arc<RigidShape>], sa: &BodyState, sb: &BodyState, s: &mut ContactScratch| {
        contact_pair_with(
            &sh[0],
            sa,
            &sh[1],
            sb,
            &model,
            0.0,
            &mut PairCache::default(),
            s,
            &DetectOptions::default(),
        )
        .unwrap()
    };
    let mut tested = 0;
    let mut worst = 0.0f64;
    while tested < 4 {
        let sa = state(Pose::new(Vector3::zeros(), random_rotation(&mut rng)));
        let rb = random_rotation(&mut rng);
        let e = random_unit(&mut rng);
        let (mut lo, mut hi) = (0.0, fine[0].outer_radius() + fine[1].outer_radius());
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            let sb = state(Pose::new(e * mid, rb));
            if call(&fine, &sa, &sb, &mut scratch).in_contact {
                lo = mid
            } else {
                hi = mid
            }
        }
        let f = 1.0 - 0.005 - 0.015 * rng.random::<f64>();
        let sb = state(Pose::new(e * (lo * f), rb));
        let rf = call(&fine, &sa, &sb, &mut scratch);
        let rc = call(&coarse, &sa, &sb, &mut scratch);
        assert!(rf.in_contact && rc.in_contact);
        let fe = (rc.force_on_a - rf.force_on_a).norm() / rf.force_on_a.norm();
        let te = (rc.torque_on_a - rf.torque_on_a).norm() / rf.torque_on_a.norm().max(1e-300);
        eprintln!(
            "pose {tested}: {} / {} contacts, force {fe:.2e}, torque {te:.2e}",
            rc.patches.len(),
            rf.patches.len()
        );
        worst = worst.max(fe).max(te);
        tested += 1;
    }
    assert!(
        worst <= 1e-6,
        "degree-30 force depends on the density: {worst:e}"
    );
}

/// `plan_first_call` (what the simulator sets): a pair's first call plans its kept cells and
/// window, so the second call, at the same pose, is tracked and gives the first call's
/// force; without it (the default, for single calls) the second call is a detection.
#[test]
fn plan_first_call_makes_the_second_call_tracked() {
    let (a, b) = (sphere(1.0, 24), sphere(0.8, 24));
    let model = hertz_with_friction(0.25, 1.0);
    let (pa, pb) = (
        Pose::identity(),
        Pose::new(Vector3::new(1.79, 0.0, 0.0), Pose::identity().rotation),
    );
    let mut counts = vec![];
    for plan_first_call in [false, true] {
        let opts = DetectOptions {
            plan_first_call,
            ..Default::default()
        };
        let (mut cache, mut scratch) = (PairCache::default(), ContactScratch::default());
        let mut call = || {
            contact_pair_with(
                &a,
                &state(pa),
                &b,
                &state(pb),
                &model,
                0.0,
                &mut cache,
                &mut scratch,
                &opts,
            )
            .unwrap()
        };
        let (first, second) = (call(), call());
        assert!(first.in_contact && !first.tracked);
        let (f1, f2) = (
            first.patches[0].normal_force,
            second.patches[0].normal_force,
        );
        assert!((f1 - f2).abs() <= 1e-9 * f1.abs(), "{f1} against {f2}");
        counts.push(second.tracked);
    }
    assert_eq!(
        counts,
        [false, true],
        "second call tracked (default, plan_first_call)"
    );
}
