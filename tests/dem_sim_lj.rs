//! The paper's two-particle Lennard-Jones demonstration (Sec. 4) through `shtool simulate`:
//! examples/dem/two-particles-lj.toml (two MA165 grains from ../shared/data at degree 20, the
//! pairwise asperity law, no damping, friction or gravity) at dt and dt/2. The law is
//! conservative and velocity Verlet is second order, so the largest deviation of the ledger's
//! `total` over the interaction must fall by ≈ 4 when dt halves (asserted 3–5.5), and be small
//! against the initial kinetic energy K0; F_A = −F_B exactly, so linear and angular momentum
//! stay at round-off. The approach must be one where attraction matters (U reaches below −K0).
//! Bad lj-pair scenes give clear errors and a non-zero exit.

mod common;

use common::sim::{Table, run_scene, simulate_ok};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    common::tmpdir(&format!("lj-{name}"))
}

/// The example scene with absolute data paths.
fn example() -> String {
    let data = root().join("../shared/data");
    assert!(
        data.join("sh/nist/ma165/ma165-anm-00001.dat").exists(),
        "missing test data under {}",
        data.display()
    );
    std::fs::read_to_string(root().join("examples/dem/two-particles-lj.toml"))
        .unwrap()
        .replace("../../../shared/data", data.to_str().unwrap())
}

fn simulate(dir: &Path, text: &str) -> std::process::Output {
    run_scene(dir, text, &[])
}

struct Row {
    kin: f64,
    elastic: f64,
    total: f64,
    p: [f64; 3],
    l: [f64; 3],
    contacts: u64,
}

fn series(dir: &Path) -> Vec<Row> {
    let t = Table::series(&dir.join("out"));
    let c = |n: &str| t.col(n);
    let (kt, kr, el, to) = (
        c("kinetic_translational"),
        c("kinetic_rotational"),
        c("elastic"),
        c("total"),
    );
    let (px, lx, co) = (c("px"), c("lx"), c("contacts"));
    t.rows
        .iter()
        .map(|f| Row {
            kin: f[kt] + f[kr],
            elastic: f[el],
            total: f[to],
            p: [f[px], f[px + 1], f[px + 2]],
            l: [f[lx], f[lx + 1], f[lx + 2]],
            contacts: f[co] as u64,
        })
        .collect()
}

/// (largest |total − total₀| / K0, |Δp| / P, |ΔL| / |L₀|, min U / K0, rows with contacts, last row's contacts).
fn run(name: &str, dt: &str, output_every: &str) -> (f64, f64, f64, f64, usize, u64) {
    let d = tmp(name);
    let text = example()
        .replace("dt = 3.0e-5", &format!("dt = {dt}"))
        .replace(
            "output_every = 10",
            &format!("output_every = {output_every}"),
        );
    let out = simulate(&d, &text);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = series(&d);
    let (t0, k0) = (r[0].total, r[0].kin);
    // both grains start at 0.005 m/s: Σ m|v| = 2 K0 / v
    let pscale = 2.0 * k0 / 0.005;
    let l0n = r[0].l.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut e = (0.0f64, 0.0f64, 0.0f64, f64::INFINITY);
    for x in &r {
        e.0 = e.0.max((x.total - t0).abs() / k0);
        for k in 0..3 {
            e.1 = e.1.max((x.p[k] - r[0].p[k]).abs() / pscale);
            e.2 = e.2.max((x.l[k] - r[0].l[k]).abs() / l0n);
        }
        e.3 = e.3.min(x.elastic / k0);
    }
    let touching = r.iter().filter(|x| x.contacts > 0).count();
    let _ = std::fs::remove_dir_all(&d);
    (e.0, e.1, e.2, e.3, touching, r.last().unwrap().contacts)
}

#[test]
fn two_grains_conserve_energy_at_second_order_and_momentum_exactly() {
    let a = run("dt", "3.0e-5", "10");
    let b = run("dt2", "1.5e-5", "20");
    eprintln!("dt: {a:?}\ndt/2: {b:?}, ratio {}", a.0 / b.0);
    for (e, _, _, umin, touching, last) in [a, b] {
        // attraction matters: the well is deeper than the approach's kinetic energy
        assert!(umin < -1.0, "min U/K0 = {umin}");
        // the grains interact over many rows and have separated at the end
        assert!(touching > 100 && last == 0, "{touching} {last}");
        assert!(e < 5e-3, "energy deviation {e}");
    }
    let ratio = a.0 / b.0;
    assert!((3.0..5.5).contains(&ratio), "ratio {ratio}");
    assert!(a.1 < 1e-12 && b.1 < 1e-12, "momentum {} {}", a.1, b.1);
    assert!(
        a.2 < 1e-12 && b.2 < 1e-12,
        "angular momentum {} {}",
        a.2,
        b.2
    );
}

#[test]
fn bad_lj_pair_scenes_are_clear_errors() {
    let base = example().replace("duration = 0.062", "steps = 2");
    let cases: [(&str, String, &[&str]); 6] = [
        (
            "sigma",
            base.replace("sigma = 6.0e-5", "sigma = -6.0e-5"),
            &["contact.sigma", "positive"],
        ),
        (
            "cutoff",
            base.replace("cutoff = 1.5e-4", "cutoff = 1.0e-5"),
            &["contact.cutoff", "0.8 sigma"],
        ),
        (
            "spacing",
            base.replace("node_density = 128", "node_density = 48"),
            &["contact.node_density", "exceeds sigma"],
        ),
        (
            "walls",
            format!(
                "{base}\n[[walls]]\nplane = {{ point = [0.0, 0.0, -0.01], normal = [0.0, 0.0, 1.0] }}\nmaterial = \"sand\"\n"
            ),
            &["walls", "lj-pair"],
        ),
        (
            "damping",
            base.replace("damping = false", "damping = true"),
            &["contact.damping", "conservative"],
        ),
        (
            "unknown",
            base.replace("cutoff = 1.5e-4", "cut_off = 1.5e-4"),
            &["unknown field", "cut_off"],
        ),
    ];
    for (name, text, needles) in cases {
        let d = tmp(name);
        let out = simulate(&d, &text);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name}: accepted");
        assert!(!err.contains("panicked"), "{name}: {err}");
        for n in needles {
            assert!(err.contains(n), "{name}: `{n}` not in {err}");
        }
        let _ = std::fs::remove_dir_all(&d);
    }
    // cutoff belongs to lj-pair
    let d = tmp("hertz");
    let out = simulate(
        &d,
        &base
            .replace("law = \"lj-pair\"", "law = \"hertz\"")
            .replace("damping = false", "damping = true"),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("contact.cutoff"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// A periodic domain: the pair straddles the box's face x = 0.01, so B is wrapped in at the start
/// to the far side and meets A only through its minimum image; the run matches the one without
/// periodic axes (B outside the box, no wrap) to round-off, and a restart continues it bit for bit.
#[test]
fn periodic_image_gives_the_same_interaction() {
    let at = |periodic: bool| {
        example()
            .replace("duration = 0.062", "steps = 200")
            .replace(
                "position = [0.0, 0.0, 0.0]",
                "position = [0.0099, 0.0, 0.0]",
            )
            .replace(
                "position = [0.0021, 0.0, 0.0001]",
                "position = [0.01185, 0.0, 0.0001]",
            )
            + &format!(
                "\n[domain]\nbox = [[-0.01, -0.01, -0.01], [0.01, 0.01, 0.01]]\nperiodic = [{periodic}, false, false]\n"
            )
    };
    let mut rows = vec![];
    let mut last_x = vec![];
    let mut finals = vec![];
    for (name, periodic) in [("plain", false), ("image", true)] {
        let d = tmp(name);
        let out = simulate(&d, &at(periodic));
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        rows.push(series(&d));
        // x of B's SH origin at the end (final.csv row 2)
        last_x.push(Table::final_state(&d.join("out")).at(1, "x"));
        finals.push(std::fs::read_to_string(d.join("out/final.csv")).unwrap());
        let _ = std::fs::remove_dir_all(&d);
    }
    // the periodic run stopped at step 100 and continued from its restart file: same bytes
    let d = tmp("restart");
    std::fs::write(d.join("scene.toml"), at(true)).unwrap();
    let (sc, out) = (d.join("scene.toml"), d.join("out"));
    let (sc, out) = (sc.to_str().unwrap(), out.to_str().unwrap());
    simulate_ok(&[
        sc,
        "--out",
        out,
        "--stop-at",
        "100",
        "--restart-every",
        "100",
    ]);
    let rf = d.join("out/restart-000000100.json");
    simulate_ok(&["--restart", rf.to_str().unwrap(), "--out", out, "--force"]);
    assert_eq!(
        std::fs::read_to_string(d.join("out/final.csv")).unwrap(),
        finals[1]
    );
    let _ = std::fs::remove_dir_all(&d);
    // B is on the far side in the periodic run
    assert!(last_x[0] > 0.01 && last_x[1] < 0.0, "{last_x:?}");
    let (a, b) = (&rows[0], &rows[1]);
    assert_eq!(a.len(), b.len());
    let scale = a.iter().map(|r| r.elastic.abs()).fold(0.0, f64::max);
    assert!(scale > 0.0 && a.iter().all(|r| r.contacts == 1));
    for (x, y) in a.iter().zip(b.iter()) {
        assert!(
            (x.elastic - y.elastic).abs() <= 1e-9 * scale,
            "{} {}",
            x.elastic,
            y.elastic
        );
        assert!((x.kin - y.kin).abs() <= 1e-9 * scale, "{} {}", x.kin, y.kin);
    }
}
