//! Abrasion in a small rotating drum: six real MA165 grains (../shared/data, degree 6) thrown
//! against a turning cylinder with a large Archard coefficient. The particles' volume falls
//! monotonically, degrees drop, and the volume the particles lost equals the fines tallied,
//! to 1e-9 relative; a degree switch puts no jump into the ledger `total − wall_work`.

mod common;

use common::sim::{Table, run_scene_ok};
use std::path::{Path, PathBuf};

fn grain(i: usize) -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../shared/data/sh/nist/ma165/ma165-anm-{i:05}.dat"));
    assert!(
        p.exists(),
        "missing test data {} (the shared data folder beside the repository)",
        p.display()
    );
    p
}

fn drum_scene() -> String {
    let mut s = String::from(
        r#"[simulation]
dt = "auto"
steps = 600
output_every = 1
frame_every = 0
seed = 1
threads = 2
gravity = [0.0, 0.0, -9.81]
safety = 0.25

[contact]
law = "hertz"
levels = [0, 3, 6]

[[material]]
name = "sand"
density = 2650.0
youngs_modulus = 1.0e5
poisson = 0.25
restitution = 0.5
friction = 0.5
wear_coefficient = 0.05

[[walls]]
cylinder = { point = [0.0, 0.0, 0.0], axis = [0.0, 1.0, 0.0], radius = 0.004, angular_velocity = 20.0 }
material = "sand"
[[walls]]
plane = { point = [0.0, 0.0, 0.0], normal = [0.0, 1.0, 0.0] }
material = "sand"
[[walls]]
plane = { point = [0.0, 0.003, 0.0], normal = [0.0, -1.0, 0.0] }
material = "sand"

[domain]
box = [[-0.004, 0.0, -0.004], [0.004, 0.003, 0.004]]

[abrasion]
lowest = 2
"#,
    );
    for k in 0..6 {
        let a = k as f64 * std::f64::consts::PI / 3.0;
        let (c, sn) = (a.cos(), a.sin());
        s.push_str(&format!(
            r#"
[[particles]]
shape = "{}"
degree = 6
size_scale = 0.5e-4
material = "sand"
position = [{:.6e}, 0.0015, {:.6e}]
velocity = [{:.6e}, 0.0, {:.6e}]
"#,
            grain(k + 1).display(),
            0.0022 * c,
            0.0022 * sn,
            0.3 * c,
            0.3 * sn
        ));
    }
    s
}

#[test]
fn drum_abrasion_conserves_volume() {
    let d = common::tmpdir("dem-drum");
    let out_dir = run_scene_ok(&d, &drum_scene(), &[]);
    let series = Table::series(&out_dir);
    let col = |name: &str| series.col(name);
    let (pv, fv) = (col("particle_volume"), col("fines_volume"));
    let rows = &series.rows;
    let v0 = rows[0][pv];
    assert_eq!(rows[0][fv], 0.0);
    let mut worst = 0.0f64;
    for w in rows.windows(2) {
        assert!(
            w[1][pv] <= w[0][pv],
            "particle volume grew at step {}",
            w[1][0]
        );
    }
    for r in rows {
        let lost = v0 - r[pv];
        worst = worst.max((lost - r[fv]).abs() / v0);
    }
    // The ledger across degree switches: on the step of a switch (the particle volume drops)
    // and the step after it, total − wall_work changes by no more than on other contact steps.
    // Before the contacts were evaluated again right after a switch, the smaller shapes' first
    // forces released elastic energy that was not booked: 4.4e-8 J on one step, −1.2e-7 J in
    // all, against a drum work of 3.2e-8 J.
    let (ct, cw) = (col("total"), col("wall_work"));
    let led = |r: &Vec<f64>| r[ct] - r[cw];
    let (mut switch_max, mut after_sum, mut switches) = (0.0f64, 0.0f64, 0);
    for k in 1..rows.len() {
        let d = led(&rows[k]) - led(&rows[k - 1]);
        if rows[k][pv] != rows[k - 1][pv] {
            switches += 1;
            switch_max = switch_max.max(d.abs());
        } else if k >= 2 && rows[k - 1][pv] != rows[k - 2][pv] {
            switch_max = switch_max.max(d.abs());
            after_sum += d;
        }
    }
    let wall_work = rows.last().unwrap()[cw];
    eprintln!(
        "drum ledger: {switches} switch steps, max |Δ(total − wall_work)| on them and the steps after {switch_max:.2e} J, Σ over the steps after {after_sum:.2e} J, wall_work {wall_work:.3e} J"
    );
    assert!(switches >= 1);
    assert!(wall_work > 0.0);
    assert!(switch_max <= 0.05 * wall_work, "{switch_max:e}");
    assert!(after_sum.abs() <= 0.01 * wall_work, "{after_sum:e}");
    let last = rows.last().unwrap();
    eprintln!(
        "drum: volume {v0:.6e} -> {:.6e}, fines {:.6e}, worst |lost - fines| / V0 = {worst:.2e}",
        last[pv], last[fv]
    );
    assert!(last[fv] > 0.0, "no abrasion happened");
    assert!(worst <= 1e-9, "lost volume and fines differ by {worst:e}");
    let dropped = Table::final_state(&out_dir)
        .column("degree")
        .iter()
        .filter(|&&g| g < 6.0)
        .count();
    assert!(dropped >= 1, "no particle dropped a degree");
}

/// The step is fixed for the whole run, and abrasion lowers a particle's mass down its
/// ladder: the critical step is that of the lightest representation any particle can reach.
/// One MA165 grain (degree 8, ladder to 2): the auto step against the same scene without
/// wear scales as Hertz's 2 √(m/k) with k ∝ m^{1/5} R^{2/5} at a fixed impact speed, i.e. as
/// m^{2/5} R^{−1/5} of the lightest ladder shape (planned here from its certified s_K, Eq. 12);
/// a step in seconds between the two critical steps is refused, naming `simulation.dt` and
/// the ladder. Before, the start's shapes alone set it: a degree-2 grain of the 0.25 s drum
/// (mass 1.5e-9 kg) went unstable at its first wall impact (docs/simulation.md).
#[test]
fn critical_step_covers_the_abrasion_ladder() {
    use shtool::dem::RigidShape;
    use shtool::dem::pipeline::scene::Scene;
    use shtool::dem::pipeline::setup::{Loaded, build};
    use shtool::shape::Particle;
    use shtool::shape::abrasion::abrasion_scales;
    use shtool::shape::certify::CertifyOptions;
    let load = || -> Particle {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist");
        assert!(grain(4).exists());
        shtool::dem::reference::nist_particle(&root, "ma165", 4, 8).unwrap()
    };
    let scene = |dt: &str, wear: f64, ladder: &str| {
        format!(
            r#"[simulation]
dt = {dt}
steps = 1
output_every = 1
gravity = [0.0, 0.0, -9.81]
safety = 0.25

[contact]
law = "hertz"
levels = [0, 4, 8]

[[material]]
name = "sand"
density = 2650.0
youngs_modulus = 1.0e5
poisson = 0.25
restitution = 0.5
friction = 0.5
wear_coefficient = {wear:e}

[[particles]]
shape = "grain.anm"
degree = 8
size_scale = 0.5e-4
material = "sand"
position = [0.0, 0.0, 0.0]
velocity = [0.0, 0.0, -0.3]

[[walls]]
plane = {{ point = [0.0, 0.0, -0.01], normal = [0.0, 0.0, 1.0] }}
material = "sand"
{ladder}"#
        )
    };
    let setup = |text: &str| {
        let s = Scene::from_toml(text, "ladder.toml").unwrap();
        build(&s, vec![Loaded::One(load())]).map(|(_, r)| r)
    };
    let start = setup(&scene("\"auto\"", 0.0, "")).unwrap();
    let worn = setup(&scene("\"auto\"", 2e-3, "[abrasion]\nlowest = 2\n")).unwrap();
    // the ladder's shapes, planned independently of the set-up
    let p = load().scaled(0.5e-4);
    let s = abrasion_scales(&p, &CertifyOptions::default()).unwrap().s;
    let (mut m, mut r) = (f64::INFINITY, f64::INFINITY);
    let mut mass_n = 0.0;
    let mut radius_n = 0.0;
    for k in (2..=8).rev() {
        let q = p.scaled_truncation(k, s[k]).unwrap();
        let sh = RigidShape::plan(&q, &Default::default()).unwrap();
        if k == 8 {
            mass_n = sh.mass(2650.0);
            radius_n = sh.mean_radius();
        }
        m = m.min(sh.mass(2650.0));
        r = r.min(sh.mean_radius());
    }
    let want = (m / mass_n).powf(0.4) * (r / radius_n).powf(-0.2);
    let got = worn.critical_dt / start.critical_dt;
    eprintln!(
        "critical step {:.4e} s at the start's shapes, {:.4e} s over the ladder: ratio {got:.5} (m^(2/5) R^(-1/5) of the lightest: {want:.5}; mass {:.3e} -> {m:.3e} kg)",
        start.critical_dt, worn.critical_dt, mass_n
    );
    assert!(
        got < 0.9,
        "the ladder did not lower the critical step: {got}"
    );
    assert!((got / want - 1.0).abs() < 1e-6, "{got} vs {want}");
    assert!((worn.dt - 0.25 * worn.critical_dt).abs() <= 1e-15 * worn.dt);
    // a step in seconds that the start's shapes allow but the ladder's do not
    let dt = 0.5 * (start.critical_dt + worn.critical_dt);
    let err = setup(&scene(&format!("{dt:e}"), 2e-3, "[abrasion]\nlowest = 2\n"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("simulation.dt") && err.contains("abrasion ladder"),
        "{err}"
    );
    assert!(setup(&scene(&format!("{dt:e}"), 0.0, "")).is_ok());
    // a restart file written with another step (the old set-up's) is refused
    let s = Scene::from_toml(
        &scene("\"auto\"", 2e-3, "[abrasion]\nlowest = 2\n"),
        "l.toml",
    )
    .unwrap();
    let (mut sim, _) = build(&s, vec![Loaded::One(load())]).unwrap();
    let mut snap = sim.snapshot();
    assert_eq!(snap.dt, Some(worn.dt));
    sim.restore(&snap).unwrap();
    snap.dt = Some(start.dt);
    let err = sim.restore(&snap).unwrap_err().to_string();
    assert!(err.contains("written with dt"), "{err}");
}
