//! `measure`, `hierarchy`, `abrade-curve`, `eval --curvature` and `fit --plot` on real files and
//! on bad input: clear errors,
//! non-zero exit, no panic, no silent overwrite.

use shtool::io::CoeffFile;
use shtool::math::ShCoeffs;
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shtool"))
}

fn real(name: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/sh/nist/ma165")
        .join(name);
    assert!(
        p.exists(),
        "missing test data: {} not found (the tests read the real data from ../shared/data beside the repository)",
        p.display()
    );
    p
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shtool-shape-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(cmd: &mut Command) -> (i32, String, String) {
    let o = cmd.output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// r_2 = 1 − 1.5 P₂(cos θ) is negative at the poles; r_4 = r_2 + P₄(cos θ) is positive.
fn bad_low_level_file(dir: &Path) -> PathBuf {
    let mut c = ShCoeffs::zeros(4);
    let norm = |n: usize| ((2 * n + 1) as f64 / (4.0 * std::f64::consts::PI)).sqrt();
    c.set(0, 0, 1.0 / norm(0)).unwrap();
    c.set(2, 0, -1.5 / norm(2)).unwrap();
    c.set(4, 0, 1.0 / norm(4)).unwrap();
    let p = dir.join("bad-low.json");
    CoeffFile::new(c).write(&p, None, true).unwrap();
    p
}

#[test]
fn measure_json_has_the_keys() {
    let (code, out, err) = run(bin()
        .args(["measure", "--json", "--degree", "18"])
        .arg(real("ma165-anm-00001.dat")));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in [
        "degree",
        "volume",
        "area",
        "centroid",
        "inertia",
        "principal_moments",
        "principal_axes",
        "r_min",
        "r_max",
        "equivalent_diameter",
        "length",
        "width",
        "thickness",
        "sphericity",
        "mean_curvature_integral",
        "mean_curvature_convergence",
    ] {
        assert!(v.get(k).is_some(), "missing key {k}");
    }
    // ∫K dA is not converged on the area's grid: left out unless --gauss-bonnet
    assert!(v.get("gauss_curvature_integral").is_none(), "{out}");
    assert!(v["mean_curvature_convergence"].as_f64().unwrap() <= 1e-5);
    let vol = v["volume"].as_f64().unwrap();
    assert!((vol - 1881.7341).abs() < 1e-3, "{vol}");
    // several files → an array
    let (code, out, _) = run(bin()
        .args(["measure", "--json", "--no-dimensions"])
        .arg(real("ma165-anm-00001.dat"))
        .arg(real("ma165-anm-00002.dat")));
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 2);
}

#[test]
fn hierarchy_and_abrade_json_shapes() {
    let (code, out, err) = run(bin()
        .args(["hierarchy", "--levels", "0,8,20", "--json"])
        .arg(real("ma165-anm-00002.dat")));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let lv = v["levels"].as_array().unwrap();
    assert_eq!(lv.len(), 4); // N = 30 appended
    assert_eq!(lv[3]["degree"], 30);
    assert_eq!(lv[3]["scale"], 1.0);
    let s: Vec<f64> = lv.iter().map(|l| l["scale"].as_f64().unwrap()).collect();
    assert!(s[0] >= s[1] && s[1] >= s[2] && s[2] >= 1.0);

    let d = tmpdir("abr");
    let svg = d.join("curve.svg");
    let (code, out, err) = run(bin()
        .args(["abrade-curve", "--json", "--k", "0.01", "--plot"])
        .arg(&svg)
        .arg(real("ma165-anm-00002.dat")));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 31);
    for k in [
        "degree",
        "scale",
        "volume",
        "area",
        "rel_volume_change",
        "rel_area_change",
        "mass_fraction",
        "volume_lost",
        "distance",
    ] {
        assert!(rows[1].get(k).is_some(), "missing {k}");
    }
    assert_eq!(rows[0]["degree"], 30);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg") && text.contains("volume V_K"));
    // never overwrite silently
    let (code, _, err) = run(bin()
        .args(["abrade-curve", "--plot"])
        .arg(&svg)
        .arg(real("ma165-anm-00002.dat")));
    assert_eq!(code, 5, "{err}");
    assert!(err.contains("overwrite"), "{err}");
    let csv = d.join("c.csv");
    let (code, _, _) = run(bin()
        .args(["abrade-curve", "-o"])
        .arg(&csv)
        .arg(real("ma165-anm-00002.dat")));
    assert_eq!(code, 0);
    let (code, _, err) = run(bin()
        .args(["abrade-curve", "-o"])
        .arg(&csv)
        .arg(real("ma165-anm-00002.dat")));
    assert_eq!(code, 5, "{err}");
    assert!(err.contains("overwrite"), "{err}");
    // png: the same picture, rendered at twice the SVG's size
    let png = d.join("c.png");
    let (code, _, err) = run(bin()
        .args(["abrade-curve", "--plot"])
        .arg(&png)
        .arg(real("ma165-anm-00002.dat")));
    assert_eq!(code, 0, "{err}");
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    assert!(
        text.contains(&format!("width=\"{}\"", w / 2)),
        "PNG width {w}"
    );
    // another extension: clear error before any work
    let (code, _, err) = run(bin()
        .args(["abrade-curve", "--plot"])
        .arg(d.join("c.gif"))
        .arg(real("ma165-anm-00002.dat")));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(".svg or .png"), "{err}");
}

#[test]
fn bad_input_gives_clear_errors() {
    let d = tmpdir("bad");
    let bad = bad_low_level_file(&d);
    let (code, _, err) = run(bin().args(["hierarchy", "--levels", "0,2,4"]).arg(&bad));
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("not positive") && err.contains("degree 2"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let (code, _, err) = run(bin().args(["abrade-curve"]).arg(&bad));
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("not positive"), "{err}");

    let f = real("ma165-anm-00001.dat");
    for (levels, want) in [
        ("0,20,8", "increasing"),
        ("0,8,31", "above the degree"),
        ("8,8", "increasing"),
    ] {
        let (code, _, err) = run(bin().args(["hierarchy", "--levels", levels]).arg(&f));
        assert_eq!(code, 2, "{levels}: {err}");
        assert!(err.contains(want), "{levels}: {err}");
        assert!(!err.contains("panicked"));
    }
    let (code, _, err) = run(bin().args(["hierarchy", "--levels", "0,x"]).arg(&f));
    assert_eq!(code, 2, "{err}");
    assert!(!err.contains("panicked"), "{err}");

    // NaN in a file: refused, with the line; readable below the bad terms with --max-degree
    let text = std::fs::read_to_string(&f).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let idx = lines
        .iter()
        .position(|l| l.split_whitespace().take(2).collect::<Vec<_>>() == ["30", "29"])
        .unwrap();
    lines[idx] = "  30  29                 NaN                 NaN".into();
    let nanf = d.join("nan-anm.dat");
    std::fs::write(&nanf, lines.join("\n") + "\n").unwrap();
    for cmd in [
        vec!["measure"],
        vec!["hierarchy", "--levels", "0,8"],
        vec!["abrade-curve"],
    ] {
        let (code, _, err) = run(bin().args(&cmd).arg(&nanf));
        assert_eq!(code, 3, "{cmd:?}: {err}");
        assert!(
            err.to_lowercase().contains("nan") && err.contains("line"),
            "{cmd:?}: {err}"
        );
        assert!(!err.contains("panicked"));
    }
    let (code, out, err) = run(bin()
        .args(["measure", "--max-degree", "28", "--json", "--no-dimensions"])
        .arg(&nanf));
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("\"degree\": 28"));
    // missing file
    let (code, _, err) = run(bin().args(["measure"]).arg(d.join("nope.dat")));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("nope.dat"), "{err}");
}

#[test]
fn eval_curvature_columns_on_a_sphere() {
    let dir = tmpdir("curv");
    let sphere = dir.join("sphere.json");
    CoeffFile::new(ShCoeffs::sphere(2.0, 6))
        .write(&sphere, None, true)
        .unwrap();
    let dirs = dir.join("dirs.csv");
    // includes both poles, where the (θ, φ) frame is singular
    std::fs::write(
        &dirs,
        "theta,phi\n0.0,0.0\n3.141592653589793,1.0\n1.0,2.0\n",
    )
    .unwrap();
    let (c, out, err) = run(bin().args([
        "eval",
        sphere.to_str().unwrap(),
        "--directions",
        dirs.to_str().unwrap(),
        "--curvature",
    ]));
    assert_eq!(c, 0, "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(
        lines[0],
        "theta,phi,r,dr_dtheta,dr_dphi,x,y,z,nx,ny,nz,mean_curvature,gauss_curvature,k1,k2"
    );
    assert_eq!(lines.len(), 4);
    for l in &lines[1..] {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        let (r, x, n) = (v[2], [v[5], v[6], v[7]], [v[8], v[9], v[10]]);
        assert!((r - 2.0).abs() < 1e-13, "{l}");
        for a in 0..3 {
            assert!((n[a] - x[a] / 2.0).abs() < 1e-12, "normal not radial: {l}");
        }
        assert!(
            (v[11] - 0.5).abs() < 1e-12 && (v[12] - 0.25).abs() < 1e-12,
            "{l}"
        );
        assert!(
            (v[13] - 0.5).abs() < 1e-6 && (v[14] - 0.5).abs() < 1e-6,
            "{l}"
        );
    }
    // r_2 of this file is negative at the poles: no surface there, a clear error (exit 3)
    let bad = bad_low_level_file(&dir);
    let (c, _, err) = run(bin().args([
        "eval",
        bad.to_str().unwrap(),
        "--degree",
        "2",
        "--directions",
        dirs.to_str().unwrap(),
        "--curvature",
    ]));
    assert_eq!(c, 3, "{err}");
    assert!(
        err.contains("not positive") && err.contains("theta"),
        "{err}"
    );
}

#[test]
fn fit_plot_of_the_error_against_degree() {
    let dir = tmpdir("fitplot");
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/grain.stl");
    let svg = dir.join("fit.svg");
    let (c, _, err) = run(bin()
        .arg("fit")
        .arg(&mesh)
        .args(["--degree", "10", "--report-degrees", "2,5,10", "-o"])
        .arg(dir.join("g.json"))
        .arg("--plot")
        .arg(&svg));
    assert_eq!(c, 0, "{err}");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("rms radial error") && text.contains("degree N of the fit"));
    // three degrees: three markers per series
    assert!(text.matches("<circle").count() >= 6, "{text}");
    // the plot is refused before any work when it exists or has an unknown extension
    let (c, _, err) = run(bin()
        .arg("fit")
        .arg(&mesh)
        .args(["--degree", "10", "--plot"])
        .arg(&svg));
    assert_eq!(c, 5, "{err}");
    let (c, _, err) = run(bin()
        .arg("fit")
        .arg(&mesh)
        .args(["--degree", "10", "--plot"])
        .arg(dir.join("fit.jpg")));
    assert_eq!(c, 2, "{err}");
    assert!(err.contains(".svg or .png"), "{err}");
}
