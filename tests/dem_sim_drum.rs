//! Abrasion in a small rotating drum: six real MA165 grains (../shared/data, degree 6) thrown
//! against a turning cylinder with a large Archard coefficient. The particles' volume falls
//! monotonically, degrees drop, and the volume the particles lost equals the fines tallied,
//! to 1e-9 relative.

use std::path::{Path, PathBuf};
use std::process::Command;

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
output_every = 20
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
    let d = std::env::temp_dir().join(format!("shtool-dem-drum-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let sc = d.join("drum.toml");
    std::fs::write(&sc, drum_scene()).unwrap();
    let out_dir = d.join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_shtool"))
        .arg("simulate")
        .arg(&sc)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let series = std::fs::read_to_string(out_dir.join("series.csv")).unwrap();
    let mut lines = series.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (pv, fv) = (col("particle_volume"), col("fines_volume"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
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
    for r in &rows {
        let lost = v0 - r[pv];
        worst = worst.max((lost - r[fv]).abs() / v0);
    }
    let last = rows.last().unwrap();
    eprintln!(
        "drum: volume {v0:.6e} -> {:.6e}, fines {:.6e}, worst |lost - fines| / V0 = {worst:.2e}",
        last[pv], last[fv]
    );
    assert!(last[fv] > 0.0, "no abrasion happened");
    assert!(worst <= 1e-9, "lost volume and fines differ by {worst:e}");
    let fin = std::fs::read_to_string(out_dir.join("final.csv")).unwrap();
    let dropped = fin
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(14).unwrap().parse::<usize>().unwrap() < 6)
        .count();
    assert!(dropped >= 1, "no particle dropped a degree");
}
