//! `shtool simulate` end to end on a real grain (MA165 no. 1 from ../shared/data, degree 12)
//! dropped on a plane: bad scenes give clear errors and non-zero exits; the same scene gives
//! byte-identical output twice; a run stopped at its midpoint and continued from its restart
//! file gives byte-identical output to the uninterrupted run; the energy ledger closes.

mod common;

use common::sim::{Table, assert_ok, rows_from, run_scene_with, simulate as simulate_args};
use std::path::{Path, PathBuf};

fn grain() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/sh/nist/ma165/ma165-anm-00001.dat");
    assert!(
        p.exists(),
        "missing test data {} (the shared data folder beside the repository)",
        p.display()
    );
    p
}

fn tmp(name: &str) -> PathBuf {
    common::tmpdir(&format!("dem-{name}"))
}

fn scene(extra_sim: &str, contact: &str, z: f64, more: &str) -> String {
    format!(
        r#"[simulation]
dt = "auto"
steps = 3000
output_every = 250
frame_every = 1500
display_rings = 6
seed = 1
threads = 2
gravity = [0.0, 0.0, -9.81]
{extra_sim}

[contact]
{contact}

[[material]]
name = "sand"
density = 2650.0
youngs_modulus = 1.0e7
poisson = 0.25
restitution = 0.5
friction = 0.5

[[particles]]
shape = "{}"
degree = 12
size_scale = 1.0e-4
material = "sand"
position = [0.0, 0.0, {z}]
orientation = [0.9238795325112867, 0.3826834323650898, 0.0, 0.0]
velocity = [0.0, 0.0, -0.3]
angular_velocity = [0.0, 30.0, 0.0]

[[walls]]
plane = {{ point = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0] }}
material = "sand"
{more}
"#,
        grain().display()
    )
}

fn simulate(dir: &Path, text: &str, args: &[&str]) -> std::process::Output {
    run_scene_with(dir, text, args)
}

fn fails_with(name: &str, text: &str, needles: &[&str]) {
    let d = tmp(name);
    let out = simulate(&d, text, &["--out", d.join("out").to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{name}: should fail; stderr: {err}");
    assert!(!err.contains("panicked"), "{name}: panic: {err}");
    for n in needles {
        assert!(err.contains(n), "{name}: message lacks `{n}`: {err}");
    }
}

#[test]
fn bad_scenes_are_clear_errors() {
    let ok = scene("", "law = \"hertz\"", 0.002, "");
    fails_with(
        "unknown-key",
        &ok.replace("seed = 1", "seed = 1\ncolour = 3"),
        &["unknown field `colour`", "scene.toml"],
    );
    fails_with(
        "negative-stiffness",
        &scene("", "law = \"hooke\"\nstiffness = -5.0", 0.002, ""),
        &["contact.stiffness", "-5"],
    );
    fails_with(
        "absurd-sweep",
        &ok.replace(
            "seed = 1",
            "seed = 1\nwall_stiffness_directions = 1000000000",
        ),
        &["simulation.wall_stiffness_directions", "1000000000"],
    );
    fails_with(
        "negative-onset",
        &ok.replace("law = \"hertz\"", "law = \"hertz\"\nwall_onset = -0.5"),
        &["contact.wall_onset", "-0.5"],
    );
    fails_with(
        "dt-above-critical",
        &ok.replace("dt = \"auto\"", "dt = 0.01"),
        &["simulation.dt", "critical"],
    );
    fails_with(
        "wall-overlap",
        &scene("", "law = \"hertz\"", 0.0, ""),
        &["overlaps wall 0"],
    );
    let two = ok.clone()
        + &format!(
            "\n[[particles]]\nshape = \"{}\"\ndegree = 12\nsize_scale = 1.0e-4\nmaterial = \"sand\"\nposition = [0.0002, 0.0, 0.002]\n",
            grain().display()
        );
    fails_with("particle-overlap", &two, &["particles 0 and 1"]);
    fails_with(
        "missing-shape",
        &ok.replace(&grain().display().to_string(), "no/such/grain.anm"),
        &["particles[0].shape", "no/such/grain.anm"],
    );
    let d = tmp("fp");
    let fp = d.join("broken-fingerprint.json");
    std::fs::write(&fp, "{ not json").unwrap();
    let with_fp = format!(
        "{ok}\n[[particles]]\nfingerprint = \"{}\"\ncount = 3\nmaterial = \"sand\"\nregion = {{ box = [[0.0, 0.0, 0.01], [0.01, 0.01, 0.02]] }}\n",
        fp.display()
    );
    fails_with(
        "bad-fingerprint",
        &with_fp,
        &["particles[1].fingerprint", "broken-fingerprint.json"],
    );
}

#[test]
fn deterministic_restart_and_ledger() {
    // safety 0.05: the ledger's error is that of velocity Verlet, O(dt²) (docs/simulation.md)
    let text = scene(
        "safety = 0.05",
        "law = \"hertz\"\nlevels = [0, 6, 12]",
        0.0015,
        "",
    );
    let d = tmp("det");
    let run = |sub: &str, extra: &[&str]| {
        let o = d.join(sub);
        let mut args = vec!["--out", o.to_str().unwrap()];
        args.extend_from_slice(extra);
        let out = simulate(&d, &text, &args);
        assert!(
            out.status.success(),
            "{sub}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        o
    };
    let a = run("a", &[]);
    let b = run("b", &[]);
    let read = |p: &Path| std::fs::read(p).unwrap();
    assert_eq!(read(&a.join("final.csv")), read(&b.join("final.csv")));
    assert_eq!(read(&a.join("series.csv")), read(&b.join("series.csv")));
    // Stop at the midpoint, continue from the restart file.
    let h = run("half", &["--stop-at", "1500", "--restart-every", "1500"]);
    let rf = h.join("restart-000001500.json");
    assert!(rf.exists(), "no restart file in {}", h.display());
    let c = d.join("c");
    let cont_out = simulate_args(&[
        "--restart",
        rf.to_str().unwrap(),
        "--out",
        c.to_str().unwrap(),
    ]);
    assert_ok(&cont_out);
    let cont_err = String::from_utf8_lossy(&cont_out.stderr);
    assert!(
        !cont_err.contains("warning: restart file"),
        "a restart file of this build has caveats: {cont_err}"
    );
    assert_eq!(read(&a.join("final.csv")), read(&c.join("final.csv")));
    // A file as written before sessions 10 and 12 (no time step, no writer) continues, and
    // says what it cannot promise; a newer format version is refused without a panic.
    let mut old: serde_json::Value = serde_json::from_slice(&read(&rf)).unwrap();
    assert!(old["written_by"].is_string() && old["snapshot"]["dt"].is_number());
    old.as_object_mut().unwrap().remove("written_by");
    old["snapshot"].as_object_mut().unwrap().remove("dt");
    let old_rf = d.join("old-restart.json");
    std::fs::write(&old_rf, serde_json::to_string(&old).unwrap()).unwrap();
    let o = d.join("old");
    let out = simulate_args(&[
        "--restart",
        old_rf.to_str().unwrap(),
        "--out",
        o.to_str().unwrap(),
    ]);
    assert_ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("records no time step") && err.contains("does not say which shtool"),
        "no caveats for an old restart file: {err}"
    );
    assert_eq!(read(&a.join("final.csv")), read(&o.join("final.csv")));
    old["version"] = serde_json::json!(99);
    std::fs::write(&old_rf, serde_json::to_string(&old).unwrap()).unwrap();
    let out = simulate_args(&[
        "--restart",
        old_rf.to_str().unwrap(),
        "--out",
        d.join("new").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && err.contains("newer than this shtool reads")
            && !err.contains("panicked"),
        "a newer restart version is not refused clearly: {err}"
    );
    let full = String::from_utf8(read(&a.join("series.csv"))).unwrap();
    let cont = String::from_utf8(read(&c.join("series.csv"))).unwrap();
    let cl: Vec<&str> = cont.lines().skip(1).collect();
    assert_eq!(rows_from(&full, 1500), cl);
    // The grain hit the plane, and the ledger (kinetic + elastic + gravitational + work of
    // damping and friction) stays constant.
    let series = Table::series(&a);
    let total0 = series.at(0, "total");
    let worst = series.ledger_drift();
    let dissipated = series.at(series.rows.len() - 1, "dissipated");
    eprintln!("ledger: worst relative change of total {worst:.3e}, dissipated {dissipated:.3e}");
    assert!(
        dissipated > 0.05 * total0,
        "no impact: dissipated {dissipated}"
    );
    assert!(worst < 1e-3, "ledger does not close: {worst}");
    assert!(a.join("frames.pvd").exists() && a.join("frame-000001500.vtu").exists());
}
