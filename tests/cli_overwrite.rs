//! Nothing a user gave is overwritten silently: `shtool contact -o FILE` (also `--law lj-pair`)
//! and `shtool simulate --out DIR` refuse existing outputs with exit 5 and a message naming the
//! file and `--force`; with `--force` they write.

mod common;

use common::shtool;

use std::path::Path;

fn ma165(name: &str) -> String {
    common::ma165_dir().join(name).display().to_string()
}

fn refused(args: &[&str], file: &Path) {
    let (code, _, err) = shtool(args);
    assert_eq!(code, 5, "exit code for {args:?}; stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains(&file.display().to_string()) && err.contains("--force"),
        "the message must name {} and --force: {err}",
        file.display()
    );
}

#[test]
fn contact_output_is_not_overwritten_without_force() {
    let d = common::tmpdir("overwrite-contact");
    let (a, b) = (ma165("ma165-anm-00001.dat"), ma165("ma165-anm-00002.dat"));
    for law in ["hooke", "lj-pair"] {
        let out = d.join(format!("{law}.json"));
        std::fs::write(&out, "mine\n").unwrap();
        let mut args = vec![
            "contact",
            &a,
            &b,
            "--pose-a",
            "0,0,0,1,0,0,0",
            "--pose-b",
            "40,0,0,1,0,0,0",
            "--max-degree",
            "4",
            "--law",
            law,
            "-o",
            out.to_str().unwrap(),
        ];
        refused(&args, &out);
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "mine\n", "{law}");
        args.push("--force");
        let (code, _, err) = shtool(&args);
        assert_eq!(code, 0, "{law}: {err}");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        assert!(v.get("force_on_a").is_some(), "{law}: {v}");
    }
}

#[test]
fn simulate_refuses_a_folder_with_an_earlier_run() {
    let d = common::tmpdir("overwrite-simulate");
    let scene = d.join("scene.toml");
    std::fs::write(
        &scene,
        format!(
            r#"[simulation]
dt = "auto"
steps = 4
output_every = 2
frame_every = 2
display_rings = 4
seed = 1
threads = 1
gravity = [0.0, 0.0, -9.81]

[contact]
law = "hertz"

[[material]]
name = "sand"
density = 2650.0
youngs_modulus = 1.0e7
poisson = 0.25
restitution = 0.5
friction = 0.5

[[particles]]
shape = "{}"
degree = 4
size_scale = 1.0e-4
material = "sand"
position = [0.0, 0.0, 0.01]

[[walls]]
plane = {{ point = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0] }}
material = "sand"
"#,
            ma165("ma165-anm-00001.dat")
        ),
    )
    .unwrap();
    let sc = scene.to_str().unwrap();
    let out = d.join("out");
    let o = out.to_str().unwrap();
    // a folder holding only a restart file of some run: refused, the file kept
    std::fs::create_dir_all(&out).unwrap();
    let keep = out.join("restart-000000002.json");
    std::fs::write(&keep, "earlier").unwrap();
    refused(&["simulate", sc, "--out", o], &keep);
    assert_eq!(std::fs::read_to_string(&keep).unwrap(), "earlier");
    assert!(!out.join("series.csv").exists());
    // other files of the user do not count
    std::fs::remove_file(&keep).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let (code, _, err) = shtool(&["simulate", sc, "--out", o, "--restart-every", "2"]);
    assert_eq!(code, 0, "{err}");
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    for f in [
        "final.csv",
        "frames.pvd",
        "frame-000000002.vtu",
        "restart-000000004.json",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    // the same folder again: refused, nothing replaced
    std::fs::write(out.join("series.csv"), "earlier").unwrap();
    let (code, _, err) = shtool(&["simulate", sc, "--out", o]);
    assert_eq!(code, 5, "{err}");
    assert!(err.contains("--force") && err.contains(o), "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("series.csv")).unwrap(),
        "earlier"
    );
    // a restart into its own folder needs --force too
    let rf = out.join("restart-000000002.json");
    let r = rf.to_str().unwrap();
    let (code, _, err) = shtool(&["simulate", "--restart", r, "--out", o]);
    assert_eq!(code, 5, "{err}");
    // with --force: written again, the same rows as the first run
    let (code, _, err) = shtool(&["simulate", sc, "--out", o, "--force"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning: --force"), "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("series.csv")).unwrap(),
        series
    );
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
}
