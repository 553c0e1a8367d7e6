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
