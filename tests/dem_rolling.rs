//! Rolling resistance (the EPSD rolling spring of `rolling_friction`, docs/contact.md): a
//! degree-0 sphere (MA165 no. 1 from ../shared/data at degree 0) rolling on a plane decelerates
//! at the analytic rate of a constant couple μ_r R F_n, a = μ_r g / (1 + I/(m R²)), and stops;
//! without it, it keeps rolling; the ledger closes on the run; on a pair the rolling couples are
//! equal and opposite (angular momentum identity) and the slider caps them at μ_r R* F_n.

use nalgebra::{UnitQuaternion, Vector3};
use shtool::dem::query::{DetectOptions, contact_pair_with};
use shtool::dem::{
    BodyState, ContactModel, ContactScratch, NormalLaw, PairCache, Pose, RigidShape,
    RigidShapeOptions,
};
use shtool::math::ShCoeffs;
use shtool::shape::Particle;
use std::path::{Path, PathBuf};

mod common;
use common::sim::{Table, run_scene};

fn data_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist")
}

fn grain() -> PathBuf {
    let p = data_root().join("ma165/ma165-anm-00001.dat");
    assert!(p.exists(), "missing test data {}", p.display());
    p
}

const SCALE: f64 = 1.0e-4;
const E: f64 = 1.0e7;
const NU: f64 = 0.25;
const RHO: f64 = 2650.0;
const G: f64 = 9.81;
const V0: f64 = 0.05;

/// The grain at degree 0 (a sphere) as the scene builds it: (mean radius, mass).
fn sphere_props() -> (f64, f64) {
    let p = shtool::dem::reference::nist_particle(&data_root(), "ma165", 1, 0)
        .unwrap_or_else(|e| panic!("{e}"));
    let s = RigidShape::plan(&p.scaled(SCALE), &RigidShapeOptions::default()).unwrap();
    (s.mean_radius(), s.mass(RHO))
}

/// The series columns these tests read.
struct Row {
    time: f64,
    kt: f64,
    kr: f64,
    dissipated: f64,
    total: f64,
}

/// Runs the rolling sphere with `rolling_friction = mu_r`; series rows.
fn roll(name: &str, mu_r: f64, steps: u64) -> Vec<Row> {
    roll_damped(name, mu_r, 0.0, steps)
}

/// [`roll`] with the rolling dashpot's damping ratio `eta`.
fn roll_damped(name: &str, mu_r: f64, eta: f64, steps: u64) -> Vec<Row> {
    let out = run_roll(name, mu_r, eta, steps);
    common::sim::assert_ok(&out.0);
    let t = Table::series(&out.1.join("out"));
    let c = |n: &str| t.col(n);
    let (ti, kt, kr, di, to) = (
        c("time"),
        c("kinetic_translational"),
        c("kinetic_rotational"),
        c("dissipated"),
        c("total"),
    );
    t.rows
        .iter()
        .map(|r| Row {
            time: r[ti],
            kt: r[kt],
            kr: r[kr],
            dissipated: r[di],
            total: r[to],
        })
        .collect()
}

/// `shtool simulate` on the rolling-sphere scene: its output and folder.
fn run_roll(name: &str, mu_r: f64, eta: f64, steps: u64) -> (std::process::Output, PathBuf) {
    let (r, m) = sphere_props();
    // Hertz equilibrium overlap under the weight, m g = 4/3 E* √R δ^{3/2}: the sphere starts
    // just above the plane (no start in overlap) and settles onto it within a few bounces
    let es = E / (2.0 * (1.0 - NU * NU));
    let delta = (3.0 * m * G / (4.0 * es * r.sqrt())).powf(2.0 / 3.0);
    let text = format!(
        r#"[simulation]
dt = "auto"
safety = 0.1
steps = {steps}
output_every = 50
seed = 1
threads = 1
gravity = [0.0, 0.0, -{G}]

[contact]
law = "hertz"

[[material]]
name = "sand"
density = {RHO}
youngs_modulus = {E}
poisson = {NU}
restitution = 0.5
friction = 0.5
rolling_friction = {mu_r}
{}

[[particles]]
shape = "{}"
degree = 0
size_scale = {SCALE}
material = "sand"
position = [0.0, 0.0, {}]
velocity = [{V0}, 0.0, 0.0]
angular_velocity = [0.0, {}, 0.0]

[[walls]]
plane = {{ point = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0] }}
material = "sand"
"#,
        if eta > 0.0 {
            format!("rolling_damping = {eta}")
        } else {
            String::new()
        },
        grain().display(),
        r + 1e-3 * delta,
        V0 / r
    );
    let d = common::tmpdir(&format!("rolling-{name}"));
    (run_scene(&d, &text, &[]), d)
}

#[test]
fn negative_rolling_friction_is_an_error_naming_the_key() {
    let (out, _) = run_roll("bad", -0.1, 0.0, 10);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("rolling_friction") && err.contains(">= 0"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    for (mu_r, eta, needle) in [
        (0.1, 1.5, "must be in [0, 1]"),
        (0.0, 0.3, "needs rolling_friction > 0"),
    ] {
        let (out, _) = run_roll("bad-eta", mu_r, eta, 10);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "η_r = {eta}, μ_r = {mu_r}");
        assert!(
            err.contains("rolling_damping") && err.contains(needle),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// Speed of the centre from the translational kinetic energy of a row.
fn speed(r: &Row, ke0: f64) -> f64 {
    V0 * (r.kt / ke0).max(0.0).sqrt()
}

/// Least-squares slope of (t, v).
fn slope(pts: &[(f64, f64)]) -> f64 {
    let n = pts.len() as f64;
    let (mt, mv) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), &(t, v)| (a + t / n, b + v / n));
    let (num, den) = pts.iter().fold((0.0, 0.0), |(a, b), &(t, v)| {
        (a + (t - mt) * (v - mv), b + (t - mt) * (t - mt))
    });
    num / den
}

#[test]
fn a_rolling_sphere_decelerates_at_the_analytic_rate_and_stops() {
    let mu_r = 0.1;
    // I = 2/5 m R² for a sphere: a = μ_r g / 1.4, stop after V0 / a ≈ 71 ms
    let a_exact = mu_r * G / 1.4;
    let t_stop = V0 / a_exact;
    // steps for 1.5 t_stop at the auto step (read back from the series)
    let probe = roll("probe", mu_r, 100);
    let dt = probe[1].time / 50.0;
    let steps = (1.5 * t_stop / dt) as u64;
    let rows = roll("rr", mu_r, steps);
    let ke0 = rows[0].kt;
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.time, speed(r, ke0)))
        .filter(|&(_, v)| v < 0.8 * V0 && v > 0.2 * V0)
        .collect();
    assert!(pts.len() > 20, "{} points in the slider window", pts.len());
    let a = -slope(&pts);
    let last = rows.last().unwrap();
    let v_end = speed(last, ke0);
    // the ledger: total against the initial kinetic energy, which all goes into `dissipated`
    let ke_total0 = rows[0].kt + rows[0].kr;
    let total0 = rows[0].total;
    let worst = rows
        .iter()
        .map(|r| (r.total - total0).abs())
        .fold(0.0, f64::max)
        / ke_total0;
    let dissipated = last.dissipated - rows[0].dissipated;
    eprintln!(
        "rolling μ_r = {mu_r}: a = {a:.5} m/s² vs μ_r g/1.4 = {a_exact:.5} ({:+.2} %), v_end/v0 = {:.1e} \
         at {:.3} s (t_stop {t_stop:.3} s, dt {dt:.2e}, {steps} steps); ledger {worst:.1e} of KE0, \
         dissipated/KE0 = {:.5}",
        100.0 * (a / a_exact - 1.0),
        v_end / V0,
        last.time,
        dissipated / ke_total0
    );
    assert!(
        (a / a_exact - 1.0).abs() < 0.03,
        "deceleration {a} vs {a_exact}"
    );
    // at rest the loaded rolling spring (no dashpot) rocks the sphere about the contact point
    // with ξ_r = μ_r m g / k_t at ω = sqrt(k_t / (1.4 m)) (k_t = 2/7 · 2 E* √(R δ)): its
    // speed bounds what is left once the slider has let go
    let (r, m) = sphere_props();
    let es = E / (2.0 * (1.0 - NU * NU));
    let delta = (3.0 * m * G / (4.0 * es * r.sqrt())).powf(2.0 / 3.0);
    let kt = 2.0 / 7.0 * 2.0 * es * (r * delta).sqrt();
    let v_rock = mu_r * m * G / kt * (kt / (1.4 * m)).sqrt();
    let v_after = rows
        .iter()
        .filter(|r| r.time > 1.2 * t_stop)
        .map(|r| speed(r, ke0))
        .fold(0.0, f64::max);
    eprintln!(
        "after 1.2 t_stop: max speed {:.1e} v0, rocking bound {:.1e} v0",
        v_after / V0,
        v_rock / V0
    );
    assert!(
        v_end <= v_after && v_after < v_rock,
        "still rolling at {v_after} m/s"
    );
    assert!(worst < 1e-3, "ledger does not close: {worst:e} of KE0");
    assert!(
        (dissipated / ke_total0 - 1.0).abs() < 0.01,
        "dissipated {dissipated} vs KE0 {ke_total0}"
    );
    // the dashpot (η_r = 0.5): the same deceleration while the slider acts, then the rocking
    // on the loaded spring dies out; its work is in `dissipated`, the ledger closes as tightly
    let eta = 0.5;
    let damped = roll_damped("damped", mu_r, eta, steps);
    let ke0d = damped[0].kt;
    let ptsd: Vec<(f64, f64)> = damped
        .iter()
        .map(|r| (r.time, speed(r, ke0d)))
        .filter(|&(_, v)| v < 0.8 * V0 && v > 0.2 * V0)
        .collect();
    let ad = -slope(&ptsd);
    let vd_after = damped
        .iter()
        .filter(|r| r.time > 1.2 * t_stop)
        .map(|r| speed(r, ke0d))
        .fold(0.0, f64::max);
    let total0d = damped[0].total;
    let ke_total0d = damped[0].kt + damped[0].kr;
    let worstd = damped
        .iter()
        .map(|r| (r.total - total0d).abs())
        .fold(0.0, f64::max)
        / ke_total0d;
    let dissd = damped.last().unwrap().dissipated - damped[0].dissipated;
    eprintln!(
        "η_r = {eta}: a = {ad:.5} m/s² ({:+.2} %), max speed after 1.2 t_stop {:.1e} v0 (no dashpot \
         {:.1e} v0); ledger {worstd:.1e} of KE0, dissipated/KE0 = {:.5}",
        100.0 * (ad / a_exact - 1.0),
        vd_after / V0,
        v_after / V0,
        dissd / ke_total0d
    );
    assert!((ad / a_exact - 1.0).abs() < 0.03, "deceleration {ad}");
    assert!(
        vd_after < 0.1 * v_after,
        "the dashpot left {vd_after} m/s against {v_after}"
    );
    assert!(worstd < 1e-3, "ledger with the dashpot: {worstd:e} of KE0");
    assert!(
        (dissd / ke_total0d - 1.0).abs() < 0.01,
        "dissipated {dissd}"
    );
    // without rolling friction it keeps rolling over the same time
    let free = roll("free", 0.0, steps);
    let v_free = speed(free.last().unwrap(), free[0].kt);
    eprintln!("μ_r = 0: v_end/v0 = {:.5}", v_free / V0);
    assert!(v_free > 0.99 * V0, "μ_r = 0 slowed to {v_free}");
}

#[test]
fn pair_rolling_couples_are_equal_and_opposite_and_capped() {
    let sphere = |r: f64| {
        let p = Particle::new(ShCoeffs::sphere(r, 0), [0.0; 3]).unwrap();
        RigidShape::plan(&p, &RigidShapeOptions::default()).unwrap()
    };
    let (a, b) = (sphere(1.0), sphere(0.7));
    let mu_r = 0.2;
    let model = |mu_r: f64| ContactModel {
        normal: NormalLaw::Hooke { stiffness: 1e4 },
        restitution: 0.7,
        friction: 0.4,
        rolling_friction: mu_r,
        ..Default::default()
    };
    let e = Vector3::new(0.3, -0.5, 0.8).normalize();
    let pa = Pose::new(
        Vector3::new(0.1, 0.2, -0.3),
        UnitQuaternion::from_euler_angles(0.3, 0.1, -0.2),
    );
    let pb = Pose::new(
        pa.position + e * (1.7 - 0.02),
        UnitQuaternion::from_euler_angles(-0.4, 0.7, 0.2),
    );
    let sa = BodyState {
        pose: pa,
        velocity: Vector3::new(0.01, 0.0, 0.02),
        angular_velocity: Vector3::new(0.5, -1.0, 0.3),
        mass: 2.0,
    };
    let sb = BodyState {
        pose: pb,
        velocity: Vector3::new(-0.02, 0.01, 0.0),
        angular_velocity: Vector3::new(-0.7, 0.4, 1.1),
        mass: 0.7,
    };
    let (mut cache, mut cache0) = (PairCache::default(), PairCache::default());
    let mut worst = 0.0f64;
    let mut capped = 0.0f64;
    for step in 0..400 {
        let run = |m: &ContactModel, c: &mut PairCache| {
            contact_pair_with(
                &a,
                &sa,
                &b,
                &sb,
                m,
                1e-3,
                c,
                &mut ContactScratch::default(),
                &DetectOptions::default(),
            )
            .unwrap()
        };
        let r = run(&model(mu_r), &mut cache);
        let r0 = run(&model(0.0), &mut cache0);
        assert_eq!(r.patches.len(), 1);
        // angular momentum identity about the origin
        let l = r.torque_on_a
            + r.torque_on_b
            + pa.position.cross(&r.force_on_a)
            + pb.position.cross(&r.force_on_b);
        let scale = r.force_on_b.norm() * 1.7;
        worst = worst.max(l.norm() / scale);
        // the rolling part is a pure couple: forces unchanged, torques differ by ±M
        let m_b = r.torque_on_b - r0.torque_on_b;
        let m_a = r.torque_on_a - r0.torque_on_a;
        assert!((r.force_on_b - r0.force_on_b).norm() <= 1e-12 * scale);
        assert!((m_a + m_b).norm() <= 1e-12 * scale, "{m_a} {m_b}");
        let p = &r.patches[0];
        assert!((m_b - p.rolling_couple).norm() <= 1e-12 * scale);
        // opposes the relative rotation, and never exceeds μ_r R* F_n (R* = 0.7/1.7 here)
        let w_rel = sb.angular_velocity - sa.angular_velocity;
        assert!(m_b.dot(&w_rel) <= 0.0);
        let limit = mu_r * (0.7 / 1.7) * p.normal_force;
        assert!(m_b.norm() <= limit * (1.0 + 1e-12));
        assert!(m_b.dot(&p.normal).abs() <= 1e-12 * limit);
        if step == 399 {
            capped = m_b.norm() / limit;
        }
    }
    eprintln!("pair: angular momentum identity {worst:.1e}, |M|/(μ_r R* F_n) = {capped:.12}");
    assert!(worst <= 1e-12, "angular momentum identity {worst:e}");
    // constant relative spin loads the spring to the slider
    assert!((capped - 1.0).abs() < 1e-9, "{capped}");
}
