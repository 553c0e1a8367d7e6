//! The pair laws of the penetration δ (Hooke, Hertz) as potentials: the force and torque that
//! `contact_pair` applies are minus the gradient of the elastic energy U(δ(pose)) it reports
//! (central differences over the pose of B on real MA165 pairs, R* frozen by the pair cache),
//! and an elastic Hertz collision of two real degree-20 grains keeps its ledger. Real particles
//! are read from ../shared/data/sh/nist (relative to the repository root).

use nalgebra::{UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use shtool::dem::query::{DetectOptions, contact_pair_with};
use shtool::dem::reference::{dense_surface, random_rotation, random_unit, touching_distance};
use shtool::dem::{
    BodyState, ContactModel, ContactScratch, NormalLaw, PairCache, PairResult, Pose, RigidShape,
    RigidShapeOptions,
};
use shtool::shape::Particle;
use std::path::PathBuf;
use std::sync::Arc;

fn nist(family: &str, i: usize, degree: usize) -> Particle {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist");
    shtool::dem::reference::nist_particle(&root, family, i, degree)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn plan(p: &Particle) -> Arc<RigidShape> {
    RigidShape::plan(p, &RigidShapeOptions::default()).unwrap()
}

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
    let st = |pose: &Pose| BodyState {
        pose: *pose,
        ..Default::default()
    };
    contact_pair_with(
        a,
        &st(pa),
        b,
        &st(pb),
        model,
        0.0,
        &mut cache.clone(),
        &mut ContactScratch::default(),
        &DetectOptions {
            coherence: false,
            ..Default::default()
        },
    )
    .unwrap()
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
            let pa = Pose::new(Vector3::zeros(), random_rotation(&mut rng));
            let rb = random_rotation(&mut rng);
            let e = random_unit(&mut rng);
            let Some(s) = touching_distance(&a, &da, &pa, &b, &db, rb, e, 1e-7) else {
                continue;
            };
            let shrink = [0.995, 0.985, 0.97][found];
            let pb = Pose::new(e * (shrink * s), rb);
            for (name, model) in [("hooke", &hooke), ("hertz", &hertz)] {
                let mut cache = PairCache::default();
                let r = contact_pair_with(
                    &a,
                    &BodyState {
                        pose: pa,
                        ..Default::default()
                    },
                    &b,
                    &BodyState {
                        pose: pb,
                        ..Default::default()
                    },
                    model,
                    0.0,
                    &mut cache,
                    &mut ContactScratch::default(),
                    &DetectOptions {
                        coherence: false,
                        ..Default::default()
                    },
                )
                .unwrap();
                if !r.in_contact || energy(&r) <= 0.0 {
                    continue;
                }
                let h = 1e-6 * scale;
                let ha = 1e-6;
                let mut fd_f = Vector3::zeros();
                let mut fd_t = Vector3::zeros();
                for k in 0..3 {
                    let mut ek = Vector3::zeros();
                    ek[k] = 1.0;
                    let shifted = |t: f64| Pose::new(pb.position + ek * t, pb.rotation);
                    let up = energy(&eval(&a, &pa, &b, &shifted(h), model, &cache));
                    let um = energy(&eval(&a, &pa, &b, &shifted(-h), model, &cache));
                    fd_f[k] = -(up - um) / (2.0 * h);
                    let turned =
                        |t: f64| Pose::new(pb.position, UnitQuaternion::new(ek * t) * pb.rotation);
                    let up = energy(&eval(&a, &pa, &b, &turned(ha), model, &cache));
                    let um = energy(&eval(&a, &pa, &b, &turned(-ha), model, &cache));
                    fd_t[k] = -(up - um) / (2.0 * ha);
                }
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
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let data = root.join("../shared/data/sh/nist/ma165");
    for i in [1, 2] {
        let f = data.join(format!("ma165-anm-{i:05}.dat"));
        assert!(f.exists(), "real data missing: {}", f.display());
    }
    let text = std::fs::read_to_string(root.join("examples/dem/collision.toml"))
        .expect("examples/dem/collision.toml")
        .replace(
            "../../../shared/data",
            &root.join("../shared/data").to_string_lossy(),
        )
        .replace("law = \"volume\"", "law = \"hertz\"")
        .replace("stiffness = 2.2833215734e9\n", "")
        .replace("exponent = 1.25\n", "")
        .replace("steps = 10000", "steps = 900")
        .replace("output_every = 5", "output_every = 1");
    assert!(text.contains("law = \"hertz\"") && !text.contains("exponent"));
    let dir = std::env::temp_dir().join(format!("shtool-dem-hertz-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("collision.toml");
    std::fs::write(&scene, text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_shtool"))
        .arg("simulate")
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let series = std::fs::read_to_string(dir.join("out/series.csv")).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let mut lines = series.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let (ct, cc, cp, cl) = (col("total"), col("contacts"), col("px"), col("lz"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let (t0, p0, l0) = (rows[0][ct], rows[0][cp], rows[0][cl]);
    let in_contact = rows.iter().filter(|r| r[cc] > 0.0).count();
    let worst = rows
        .iter()
        .map(|r| (r[ct] - t0).abs() / t0)
        .fold(0.0, f64::max);
    let worst_p = rows
        .iter()
        .map(|r| (r[cp] - p0).abs() / p0.abs())
        .fold(0.0, f64::max);
    let worst_l = rows
        .iter()
        .map(|r| (r[cl] - l0).abs() / l0.abs())
        .fold(0.0, f64::max);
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
