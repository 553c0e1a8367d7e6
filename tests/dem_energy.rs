//! The volume law as a potential: the force and torque that `contact_pair` applies are minus
//! the gradient of the overlap volume it reports (finite differences of V(pose) on real
//! degree-20 pairs), two spheres against the lens (force W'(V)·πa² along the line of centres,
//! no torque about the centres). Real particles are read from ../shared/data/sh/nist
//! (relative to the repository root).

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use shtool::dem::query::DetectOptions;
use shtool::dem::reference::{dense_surface, random_rotation, random_touching, random_unit};
use shtool::dem::{ContactModel, NormalLaw, PairCache, PairResult, Pose, RigidShape};
use shtool::math::ShCoeffs;
use shtool::shape::Particle;
use std::path::PathBuf;
use std::sync::Arc;

mod common;
use common::dem::{minus_gradient, nist, pair_at, plan};
use common::sim::{Table, assert_ok, collision_scene, run_scene_ok};

/// W = V (k = 1, m = 1): the force on B is −∂V/∂x_B, the torque −∂V/∂θ_B.
fn unit_volume_law() -> ContactModel {
    ContactModel {
        normal: NormalLaw::Volume {
            stiffness: 1.0,
            exponent: 1.0,
        },
        ..Default::default()
    }
}

/// One evaluation with the pair cache `cache` (its quadrature axes, once set, stay fixed: V is
/// then one function of the pose).
fn eval(
    a: &RigidShape,
    pa: &Pose,
    b: &RigidShape,
    pb: &Pose,
    model: &ContactModel,
    cache: &mut PairCache,
) -> PairResult {
    pair_at(a, pa, b, pb, model, cache, &DetectOptions::default())
}

fn volume(r: &PairResult) -> f64 {
    r.patches.iter().map(|p| p.overlap_volume).sum()
}

#[test]
fn volume_law_force_and_torque_are_the_gradient_of_the_overlap_volume() {
    let a = plan(&nist("ma165", 1, 20));
    let b = plan(&nist("ma165", 2, 20));
    let model = unit_volume_law();
    let (da, db) = (dense_surface(&a, 40), dense_surface(&b, 40));
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let scale = a.mean_radius().max(b.mean_radius());
    let (mut worst_f, mut worst_t, mut worst_mom) = (0.0f64, 0.0f64, 0.0f64);
    let mut poses = 0;
    let mut tries = 0;
    while poses < 4 {
        tries += 1;
        assert!(tries < 100, "too few overlapping poses found");
        let Some((pa, rb, e, s)) = random_touching(&a, &da, &b, &db, &mut rng, 1e-7) else {
            continue;
        };
        let pb = Pose::new(e * (0.985 * s), rb);
        let mut cache = PairCache::default();
        let r = eval(&a, &pa, &b, &pb, &model, &mut cache);
        if !r.in_contact || volume(&r) <= 0.0 {
            continue;
        }
        poses += 1;
        let v0 = volume(&r);
        let h = 1e-6 * scale;
        let ha = 1e-6;
        let (fd_f, fd_t) = minus_gradient(&pb, h, ha, |p| {
            volume(&eval(&a, &pa, &b, p, &model, &mut cache.clone()))
        });
        let ef = (r.force_on_b - fd_f).norm() / fd_f.norm();
        let et = (r.torque_on_b - fd_t).norm() / (fd_f.norm() * scale);
        let mom = (r.torque_on_a
            + r.torque_on_b
            + pa.position.cross(&r.force_on_a)
            + pb.position.cross(&r.force_on_b))
        .norm()
            / (r.force_on_b.norm() * scale);
        eprintln!(
            "V = {v0:.6e}, patches {}: force {:?} vs FD {:?} (rel {ef:.2e}); torque rel {et:.2e} \
             (|τ_B| = {:.3e}, FD {:.3e}); momentum {mom:.1e}",
            r.patches.len(),
            r.force_on_b.as_slice(),
            fd_f.as_slice(),
            r.torque_on_b.norm(),
            fd_t.norm()
        );
        assert_eq!(r.force_on_a, -r.force_on_b);
        worst_f = worst_f.max(ef);
        worst_t = worst_t.max(et);
        worst_mom = worst_mom.max(mom);
    }
    eprintln!("worst: force {worst_f:.2e}, torque {worst_t:.2e}, momentum {worst_mom:.1e}");
    assert!(worst_f <= 1e-6, "force against −∂V/∂x_B: {worst_f:e}");
    assert!(worst_t <= 1e-6, "torque against −∂V/∂θ_B: {worst_t:e}");
    assert!(
        worst_mom <= 1e-12,
        "angular momentum residual {worst_mom:e}"
    );
}

fn sphere(r: f64) -> Arc<RigidShape> {
    let p = Particle::new(ShCoeffs::sphere(r, 0), [0.3, -0.2, 0.1]).unwrap();
    plan(&p)
}

/// Two spheres: V is the lens volume, the force on B is W'(V)·πa² along the line of centres
/// (a the radius of the circle where the spheres cross), and the torques about the centres
/// vanish.
#[test]
fn volume_law_on_two_spheres_is_the_lens_force() {
    let (r1, r2) = (1.0, 0.7);
    let a = sphere(r1);
    let b = sphere(r2);
    let (k, m) = (3.0, 1.25);
    let model = ContactModel {
        normal: NormalLaw::Volume {
            stiffness: k,
            exponent: m,
        },
        ..Default::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let mut worst = [0.0f64; 3];
    for i in 0..8 {
        let delta = 0.01 + 0.025 * i as f64;
        let e = random_unit(&mut rng);
        let pa = Pose::new(Vector3::new(0.1, 0.2, -0.3), random_rotation(&mut rng));
        let d = r1 + r2 - delta;
        let pb = Pose::new(pa.position + e * d, random_rotation(&mut rng));
        let r = eval(&a, &pa, &b, &pb, &model, &mut PairCache::default());
        assert_eq!(r.patches.len(), 1);
        let lens = std::f64::consts::PI
            * delta
            * delta
            * (d * d + 2.0 * d * (r1 + r2) - 3.0 * (r1 - r2).powi(2))
            / (12.0 * d);
        // crossing circle: a² = r1² − x², x = (d² + r1² − r2²)/(2d)
        let x = (d * d + r1 * r1 - r2 * r2) / (2.0 * d);
        let area = std::f64::consts::PI * (r1 * r1 - x * x);
        let f = e * (k * m * lens.powf(m - 1.0) * area);
        let ev = (volume(&r) - lens).abs() / lens;
        let ef = (r.force_on_b - f).norm() / f.norm();
        let et = r.torque_on_a.norm().max(r.torque_on_b.norm()) / (f.norm() * r1);
        worst = [worst[0].max(ev), worst[1].max(ef), worst[2].max(et)];
    }
    eprintln!(
        "two spheres, volume law: lens volume {:.1e}, force {:.1e}, torque {:.1e}",
        worst[0], worst[1], worst[2]
    );
    assert!(worst[0] <= 1e-9, "lens volume {:e}", worst[0]);
    assert!(worst[1] <= 1e-9, "force W'(V)·πa² {:e}", worst[1]);
    assert!(worst[2] <= 1e-9, "torque about the centres {:e}", worst[2]);
}

/// The first contacts of `examples/dem/collision.toml` (two ma165 grains at degree 20, volume
/// law, elastic, safety 0.025, steps 0–900: the spinning first contact and the deep phase where
/// two overlap lobes form and merge, steps 580–800) through `shtool simulate`: `total` stays
/// within 1e-4 of its start (at safety 0.05 it reached 1.37e-4 in the merge) and the linear
/// momentum within 1e-12.
#[test]
fn elastic_volume_law_collision_conserves_the_ledger_through_one_contact() {
    let text = collision_scene(900);
    let dir = common::tmpdir("dem-energy");
    let series = Table::series(&run_scene_ok(&dir, &text, &[]));
    let in_contact = series
        .column("contacts")
        .iter()
        .filter(|&&c| c > 0.0)
        .count();
    let worst = series.ledger_drift();
    let worst_p = series.drift("px", 0, series.at(0, "px").abs());
    eprintln!(
        "collision: {in_contact} rows in contact, worst |Δtotal|/total {worst:.2e}, px {worst_p:.1e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        in_contact >= 400,
        "the grains should be in contact ({in_contact} rows)"
    );
    assert!(worst <= 1e-4, "energy drift {worst:e}");
    assert!(worst_p <= 1e-12, "momentum drift {worst_p:e}");
}

/// The volume law against a plane: W = k V^m of the overlap volume V_h of the particle with
/// the half-space behind the plane (`dem::query::wall`), close to the cap π δ² (R − δ/3) of a
/// sphere, and the force is −dW/dz (central differences of the reported energy in the
/// height). Before session 8 the wall passed no volume to the law and a particle fell through
/// the floor; in session 8 V was the lens π R* δ² of a per-maximum patch.
#[test]
fn volume_law_against_a_plane_is_a_potential() {
    use nalgebra::Matrix3;
    use shtool::dem::query::wall::{Wall, WallCache, WallQuadrature};
    let s = sphere(1.0);
    let nodes = WallQuadrature::of(&s);
    let wall = Wall::Plane {
        point: Vector3::zeros(),
        normal: Vector3::z(),
    };
    let model = ContactModel {
        normal: NormalLaw::Volume {
            stiffness: 3.0,
            exponent: 1.25,
        },
        ..Default::default()
    };
    let rot = Matrix3::identity();
    let at = |z: f64| {
        wall.contact(
            &s,
            &nodes,
            &Vector3::new(0.0, 0.0, z),
            &rot,
            &Vector3::zeros(),
            &Vector3::zeros(),
            1.0,
            &model,
            1e-3,
            &mut WallCache::default(),
        )
    };
    let mut worst = [0.0f64; 2];
    for delta in [0.03, 0.06, 0.1, 0.2] {
        let z = 1.0 - delta;
        let r = at(z);
        assert!(r.in_contact && r.patches == 1);
        let cap = std::f64::consts::PI * delta * delta * (1.0 - delta / 3.0);
        let w = 3.0 * cap.powf(1.25);
        worst[0] = worst[0].max((r.elastic_energy - w).abs() / w);
        let h = 1e-6 * delta;
        let fd = -(at(z + h).elastic_energy - at(z - h).elastic_energy) / (2.0 * h);
        worst[1] = worst[1].max((r.force - Vector3::z() * fd).norm() / fd.abs());
    }
    eprintln!(
        "volume law on a plane: W against the cap {:.1e}, force against −dW/dz {:.1e}",
        worst[0], worst[1]
    );
    assert!(worst[0] <= 5e-2, "W {:e}", worst[0]);
    assert!(worst[1] <= 1e-6, "force {:e}", worst[1]);
}

/// `examples/dem/collision.toml` at safety 0.0125 restarted at step 1385 (fixture: a restart
/// file of that run), the deep phase where an overlap lobe of B's view has a tangency end:
/// 45 steps at 192 and at 96 azimuths. The gradient of the quadrature sum must include the
/// motion of its nodes with the interval ends (before, Leibniz's rule stood in for it and
/// 192 azimuths lost 1.05e-5 of the energy per step here, 4.7e-4 over these steps).
#[test]
fn volume_law_collision_conserves_energy_at_192_azimuths() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let data = root.join("../shared/data");
    let shape = data.join("sh/nist/ma165/ma165-anm-00002.dat");
    assert!(
        shape.exists(),
        "real data missing: {} (../shared/data beside the repository)",
        shape.display()
    );
    let dir = common::tmpdir("dem-192");
    let text = std::fs::read_to_string(root.join("tests/fixtures/collision-restart-1385.json"))
        .unwrap()
        .replace("@DATA@", &data.to_string_lossy())
        .replace("@DIR@", &dir.to_string_lossy());
    let restart = dir.join("restart.json");
    std::fs::write(&restart, text).unwrap();
    for q in ["192,24", "96,24"] {
        let out_dir = dir.join(format!("out-{}", q.replace(',', "-")));
        let out = common::sim::command()
            .env("SHTOOL_VOLUME_QUADRATURE", q)
            .arg("--restart")
            .arg(&restart)
            .arg("--out")
            .arg(&out_dir)
            .arg("--stop-at")
            .arg("1430")
            .output()
            .unwrap();
        assert_ok(&out);
        let series = Table::series(&out_dir);
        assert!(series.rows.len() >= 40 && series.column("contacts").iter().all(|&c| c > 0.0));
        // the first row is the restart's (192 azimuths): V of the other rule differs from it
        let t0 = series.at(1, "total");
        let worst = series.drift("total", 1, t0);
        eprintln!("collision from step 1385, quadrature {q}: worst |Δtotal|/total {worst:.2e}");
        assert!(worst <= 2e-5, "quadrature {q}: energy drift {worst:e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
