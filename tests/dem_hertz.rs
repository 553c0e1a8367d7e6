//! The pair laws of the penetration δ (Hooke, Hertz) as potentials: the force and torque that
//! `contact_pair` applies are minus the gradient of the elastic energy U(δ(pose)) it reports
//! (central differences over the pose of B on real MA165 pairs, R* frozen by the pair cache),
//! and an elastic Hertz collision of two real degree-20 grains keeps its ledger. Real particles
//! are read from ../shared/data/sh/nist (relative to the repository root).

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use shtool::dem::query::DetectOptions;
use shtool::dem::reference::{dense_surface, random_touching};
use shtool::dem::{ContactModel, NormalLaw, PairCache, PairResult, Pose, RigidShape};
use std::path::Path;

mod common;
use common::dem::{minus_gradient, nist, pair_at, plan};
use common::sim::{Table, collision_scene, run_scene_ok};

/// One evaluation at rest (no damping, no friction) with a copy of `cache`: its patches carry
/// Hertz's R*, frozen, so that U is one function of the pose. No coherence: every call is a
/// full detection.
fn eval(
    a: &RigidShape,
    pa: &Pose,
    b: &RigidShape,
    pb: &Pose,
    model: &ContactModel,
    cache: &PairCache,
) -> PairResult {
    pair_at(
        a,
        pa,
        b,
        pb,
        model,
        &mut cache.clone(),
        &DetectOptions {
            coherence: false,
            ..Default::default()
        },
    )
}

fn energy(r: &PairResult) -> f64 {
    r.patches.iter().map(|p| p.elastic_energy).sum()
}

/// Force and torque on B against −∂U/∂x_B and −∂U/∂θ_B (B turned about its centroid) by
/// central differences, over real pairs at degrees 10 and 20 and several overlaps. Also the
/// force the law applied before session 10 (F(δ) along the patch normal) against the same
/// differences, printed: its error is what made Hertz pairs gain energy.
#[test]
fn pair_force_and_torque_are_the_gradient_of_the_energy_of_delta() {
    let hooke = ContactModel {
        normal: NormalLaw::Hooke { stiffness: 1.0 },
        ..Default::default()
    };
    let hertz = ContactModel {
        normal: NormalLaw::Hertz {
            youngs: 1.0e8,
            poisson: 0.25,
        },
        ..Default::default()
    };
    let (mut worst_f, mut worst_t, mut worst_old, mut worst_mom) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut poses = 0;
    for (ia, ib, degree, seed) in [(1, 2, 10, 3u64), (3, 4, 20, 5)] {
        let a = plan(&nist("ma165", ia, degree));
        let b = plan(&nist("ma165", ib, degree));
        let (da, db) = (dense_surface(&a, 40), dense_surface(&b, 40));
        let scale = a.mean_radius().max(b.mean_radius());
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut found = 0;
        let mut tries = 0;
        while found < 3 {
            tries += 1;
            assert!(tries < 100, "too few overlapping poses found");
            let Some((pa, rb, e, s)) = random_touching(&a, &da, &b, &db, &mut rng, 1e-7) else {
                continue;
            };
            let shrink = [0.995, 0.985, 0.97][found];
            let pb = Pose::new(e * (shrink * s), rb);
            for (name, model) in [("hooke", &hooke), ("hertz", &hertz)] {
                let mut cache = PairCache::default();
                let r = eval_into(&a, &pa, &b, &pb, model, &mut cache);
                if !r.in_contact || energy(&r) <= 0.0 {
                    continue;
                }
                let h = 1e-6 * scale;
                let ha = 1e-6;
                let (fd_f, fd_t) =
                    minus_gradient(&pb, h, ha, |p| energy(&eval(&a, &pa, &b, p, model, &cache)));
                let ef = (r.force_on_b - fd_f).norm() / fd_f.norm();
                let et = (r.torque_on_b - fd_t).norm() / (fd_f.norm() * scale);
                let old: Vector3<f64> = r.patches.iter().map(|p| p.normal * p.normal_force).sum();
                let eo = (old - fd_f).norm() / fd_f.norm();
                let mom = (r.torque_on_a
                    + r.torque_on_b
                    + pa.position.cross(&r.force_on_a)
                    + pb.position.cross(&r.force_on_b))
                .norm()
                    / (r.force_on_b.norm() * scale);
                let delta = r
                    .patches
                    .iter()
                    .map(|p| p.max_penetration)
                    .fold(0.0, f64::max);
                eprintln!(
                    "degree {degree} {name}: δ/R = {:.2e}, patches {}: force rel {ef:.2e}, \
                     torque rel {et:.2e}, F(δ) n rel {eo:.2e}, momentum {mom:.1e}",
                    delta / scale,
                    r.patches.len()
                );
                assert_eq!(r.force_on_a, -r.force_on_b);
                worst_f = worst_f.max(ef);
                worst_t = worst_t.max(et);
                worst_old = worst_old.max(eo);
                worst_mom = worst_mom.max(mom);
                poses += 1;
            }
            found += 1;
        }
    }
    eprintln!(
        "{poses} evaluations, worst: force {worst_f:.2e}, torque {worst_t:.2e} (F(δ) along n: \
         {worst_old:.2e}), momentum {worst_mom:.1e}"
    );
    assert!(poses >= 10, "only {poses} evaluations in contact");
    assert!(worst_f <= 1e-7, "force against −∂U/∂x_B: {worst_f:e}");
    assert!(worst_t <= 1e-7, "torque against −∂U/∂θ_B: {worst_t:e}");
    assert!(
        worst_mom <= 1e-12,
        "angular momentum residual {worst_mom:e}"
    );
}

/// The example collision (two MA165 grains at degree 20, no damping, friction or gravity) with
/// Hertz pairs, 900 steps through the contact, rows every step: |Δtotal|/total₀ ≤ 1e-4 (the
/// law of session 9, F(δ) along the normal: 1.6e-1 on the same steps).
#[test]
fn elastic_hertz_collision_conserves_the_ledger() {
    let text = collision_scene(900)
        .replace("law = \"volume\"", "law = \"hertz\"")
        .replace("stiffness = 2.2833215734e9\n", "")
        .replace("exponent = 1.25\n", "");
    assert!(text.contains("law = \"hertz\"") && !text.contains("exponent"));
    let dir = common::tmpdir("dem-hertz");
    let series = Table::series(&run_scene_ok(&dir, &text, &[]));
    let _ = std::fs::remove_dir_all(&dir);
    let in_contact = series
        .column("contacts")
        .iter()
        .filter(|&&c| c > 0.0)
        .count();
    let worst = series.ledger_drift();
    let worst_p = series.drift("px", 0, series.at(0, "px").abs());
    let worst_l = series.drift("lz", 0, series.at(0, "lz").abs());
    eprintln!(
        "hertz collision: {in_contact} rows in contact, worst |Δtotal|/total {worst:.2e}, \
         px {worst_p:.1e}, lz {worst_l:.1e}"
    );
    assert!(
        in_contact >= 400,
        "the grains should be in contact ({in_contact} rows)"
    );
    assert!(worst <= 1e-4, "energy drift {worst:e}");
    assert!(worst_p <= 1e-12, "momentum drift {worst_p:e}");
    assert!(worst_l <= 1e-12, "angular momentum drift {worst_l:e}");
}

/// A patch that loses its cache match (its contact point moved beyond the match reach, as when
/// a deeper maximum is found at the other end of a deep overlap) keeps the R* of the cached
/// patch it continues: at the same pose its energy equals that of the matched patch. Before
/// (96636ac) it froze R* again from the curvatures at the new deepest points, a jump of U at
/// fixed δ by √(R*_new/R*_old) (the class-(b) events of docs/contact.md).
#[test]
fn a_patch_that_loses_its_match_keeps_its_frozen_radius() {
    let hertz = ContactModel {
        normal: NormalLaw::Hertz {
            youngs: 1.0e8,
            poisson: 0.25,
        },
        ..Default::default()
    };
    let a = plan(&nist("ma165", 1, 10));
    let b = plan(&nist("ma165", 2, 10));
    let (da, db) = (dense_surface(&a, 40), dense_surface(&b, 40));
    let scale = a.mean_radius().max(b.mean_radius());
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let mut checked = 0;
    let mut worst = 0.0f64;
    let mut largest_refreeze = 0.0f64;
    for _ in 0..60 {
        if checked == 3 {
            break;
        }
        let Some((pa, rb, e, s)) = random_touching(&a, &da, &b, &db, &mut rng, 1e-7) else {
            continue;
        };
        let p1 = Pose::new(e * (0.985 * s), rb);
        let mut first = PairCache::default();
        let r1 = eval_into(&a, &pa, &b, &p1, &hertz, &mut first);
        if r1.patches.len() != 1 {
            continue;
        }
        // the second pose: B turned by 0.1 rad about an axis ⟂ e through its centre, moved in
        let axis = e.cross(&Vector3::new(0.3, -0.5, 0.8)).normalize();
        let turn = nalgebra::UnitQuaternion::from_scaled_axis(axis * 0.1);
        let p2 = Pose::new(e * (0.98 * s), turn * rb);
        let mut fresh = PairCache::default();
        let r2 = eval_into(&a, &pa, &b, &p2, &hertz, &mut fresh);
        if r2.patches.len() != 1 {
            continue;
        }
        let (r_old, r_new) = (first.patches[0].radius, fresh.patches[0].radius);
        if (r_new / r_old - 1.0).abs() < 0.01 {
            continue;
        }
        // matched: the cached patch at the new contact point; lost: the same patch 2 mean
        // radii away (beyond any match reach)
        let mut matched = first.clone();
        matched.patches[0].point_in_a = fresh.patches[0].point_in_a;
        let mut lost = first.clone();
        lost.patches[0].point_in_a += Vector3::new(2.0 * scale, 0.0, 0.0);
        let um = energy(&eval_into(&a, &pa, &b, &p2, &hertz, &mut matched));
        let ul = energy(&eval_into(&a, &pa, &b, &p2, &hertz, &mut lost));
        let uf = energy(&r2);
        let rel = (ul - um).abs() / um;
        eprintln!(
            "R* {r_old:.4e} frozen, {r_new:.4e} re-frozen: U matched {um:.6e}, lost {ul:.6e} \
             (rel {rel:.1e}, lost id new: {}), re-frozen {uf:.6e} ({:+.2e})",
            lost.patches[0].id != first.patches[0].id,
            uf / um - 1.0
        );
        assert_eq!(matched.patches[0].radius, r_old);
        assert_eq!(lost.patches[0].radius, r_old, "the lost patch re-froze R*");
        worst = worst.max(rel);
        largest_refreeze = largest_refreeze.max((uf / um - 1.0).abs());
        checked += 1;
    }
    assert_eq!(
        checked, 3,
        "too few poses with one patch and a different R*"
    );
    assert!(
        worst <= 1e-12,
        "U of the lost patch against the matched: {worst:e}"
    );
    assert!(
        largest_refreeze >= 5e-3,
        "re-freezing would not have changed U"
    );
}

/// [`eval`] that keeps the cache it advances.
fn eval_into(
    a: &RigidShape,
    pa: &Pose,
    b: &RigidShape,
    pb: &Pose,
    model: &ContactModel,
    cache: &mut PairCache,
) -> PairResult {
    pair_at(
        a,
        pa,
        b,
        pb,
        model,
        cache,
        &DetectOptions {
            coherence: false,
            ..Default::default()
        },
    )
}

/// The elastic 60-grain bed (examples/dem/settle-60.toml with restitution 1 and friction 0:
/// no damping, no friction; 1000 steps at safety 0.25, rows every step), soft grains whose
/// overlaps are deep: 96636ac gained +1.98e-2 of total₀ at worst, with one-row spikes of
/// ±2.2e-2 where `regroup` split one overlap into two single-role contacts for a step
/// (docs/simulation.md, "The ledger on 60 grains"). One chaotic trajectory: a bound on it,
/// not a rate. The same events on another trajectory (session 12's wall grid, which moves
/// the grains' wall landings) gave +4.61e-3 worst (rows 2.02e-3) against −3.75e-3 (1.27e-3)
/// before it: the worst bound leaves room for that spread (still 3.3× below the bug's), the
/// row bound catches the split spikes.
#[test]
fn elastic_settle_60_has_no_split_spikes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("examples/dem/settle-60.toml")).unwrap();
    let fp = root.join("data/ma165-fingerprint.json");
    let text = text
        .replace("output_every = 5", "output_every = 1")
        .replace("duration = 0.15", "steps = 1000")
        .replace("restitution = 0.5", "restitution = 1.0")
        .replace("friction = 0.5", "friction = 0.0")
        .replace("../../data/ma165-fingerprint.json", fp.to_str().unwrap());
    assert!(text.contains("steps = 1000") && text.contains("friction = 0.0"));
    let dir = common::tmpdir("dem-hertz-elastic60");
    let series = Table::series(&run_scene_ok(&dir, &text, &[]));
    let _ = std::fs::remove_dir_all(&dir);
    let total = series.column("total");
    let t0 = total[0].abs();
    let worst = series.ledger_drift();
    let jump = total
        .windows(2)
        .map(|w| (w[1] - w[0]).abs() / t0)
        .fold(0.0, f64::max);
    eprintln!(
        "elastic settle-60: {} rows, worst |Δtotal|/total₀ {worst:.3e}, largest row {jump:.3e}",
        total.len()
    );
    assert_eq!(total.len(), 1001);
    assert!(
        worst <= 6e-3,
        "worst ledger error {worst:e} (96636ac: 1.98e-2)"
    );
    assert!(
        jump <= 2.5e-3,
        "largest one-row change {jump:e} (96636ac: 2.18e-2)"
    );
}
