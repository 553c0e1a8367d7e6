//! Option validation, exact exit codes and one-time messages of the command line (0 ok,
//! 1 failure, 2 usage, 3 invalid input data, 4 failed check, 5 would overwrite); folders as
//! inputs; converged or left-out numbers; no hidden fallbacks. Each case checks the exact code
//! and a fragment of the message.

mod common;

use common::shtool;

use shtool::io::{CoeffFile, ReadOptions};
use shtool::math::ShCoeffs;
use shtool::shape::abrasion::{AbrasionOptions, abrasion_curve};
use shtool::shape::certify::CertifyOptions;
use shtool::shape::{MeasureOptions, Particle, ShapeError, hierarchy, measure};
use std::path::{Path, PathBuf};

/// Runs `args`, asserts the exact exit code, no panic and every fragment in stderr; returns
/// (stdout, stderr).
fn expect(args: &[&str], code: i32, fragments: &[&str]) -> (String, String) {
    let (c, out, err) = shtool(args);
    assert_eq!(c, code, "exit code of {args:?}; stderr: {err}");
    assert!(!err.contains("panicked"), "panic in {args:?}: {err}");
    for f in fragments {
        assert!(err.contains(f), "stderr of {args:?} lacks {f:?}: {err}");
    }
    (out, err)
}

fn repo(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(rel)
        .display()
        .to_string()
}

fn ma165(name: &str) -> String {
    common::ma165_dir().join(name).display().to_string()
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// A folder with two small coefficient files (degree 10 ma165 particles) and a `summary.json`
/// that must be skipped.
fn two_particles(tag: &str) -> PathBuf {
    let d = common::tmpdir(tag);
    for name in ["ma165-anm-00001.dat", "ma165-anm-00002.dat"] {
        let f = CoeffFile::read(
            &common::ma165_dir().join(name),
            ReadOptions {
                max_degree: Some(10),
                format: None,
            },
        )
        .unwrap();
        f.write(&d.join(name.replace(".dat", ".json")), None, true)
            .unwrap();
    }
    std::fs::write(d.join("summary.json"), "{}").unwrap();
    d
}

#[test]
fn abrade_curve_refuses_nan_and_zero_tolerances() {
    let p = ma165("ma165-anm-00001.dat");
    for bad in ["NaN", "0", "-1e-6", "inf", "1e-13", "0.5"] {
        let (out, _) = expect(
            &["abrade-curve", &p, &format!("--tol={bad}"), "--json"],
            2,
            &["--tol must be a finite number in [1e-12, 1e-4], got"],
        );
        assert!(out.is_empty(), "{out}");
    }
    expect(
        &["abrade-curve", &p, "--area-tol", "NaN"],
        2,
        &["--area-tol must be"],
    );
    expect(&["abrade-curve", &p, "--k", "0"], 2, &["--k must be"]);
    expect(
        &["hierarchy", &p, "--levels", "0,8", "--tol", "NaN"],
        2,
        &["--tol must be"],
    );
    expect(
        &["measure", &p, "--area-tol", "0"],
        2,
        &["--area-tol must be"],
    );
    expect(
        &["measure", &p, "--mean-curvature-tol", "NaN"],
        2,
        &["--mean-curvature-tol must be"],
    );
}

#[test]
fn library_entry_points_validate_their_options() {
    let p = Particle::new(ShCoeffs::sphere(1.0, 4), [0.0; 3]).unwrap();
    let bad_certify = CertifyOptions {
        rel_tol: f64::NAN,
        ..Default::default()
    };
    match hierarchy(&p, &[0, 4], &bad_certify) {
        Err(ShapeError::InvalidOption(e)) => assert_eq!(e.field, "rel_tol"),
        other => panic!("{other:?}"),
    }
    let mut a = AbrasionOptions::default();
    a.certify.rel_tol = 0.0;
    match abrasion_curve(&p, None, &a) {
        Err(ShapeError::InvalidOption(e)) => assert_eq!(e.field, "certify.rel_tol"),
        other => panic!("{other:?}"),
    }
    match abrasion_curve(&p, Some(f64::NAN), &AbrasionOptions::default()) {
        Err(ShapeError::InvalidOption(e)) => assert_eq!(e.field, "k"),
        other => panic!("{other:?}"),
    }
    let m = MeasureOptions {
        area_rel_tol: f64::NAN,
        ..Default::default()
    };
    match measure(&p, None, &m) {
        Err(ShapeError::InvalidOption(e)) => assert_eq!(e.field, "area_rel_tol"),
        other => panic!("{other:?}"),
    }
    let f = shtool::fit::FitOptions {
        oversampling: f64::INFINITY,
        ..Default::default()
    };
    assert_eq!(f.validate().unwrap_err().field, "oversampling");
}

#[test]
fn fit_refuses_options_that_panicked_or_ran_away() {
    let g = repo("data/grain.stl");
    expect(
        &["fit", &g, "--oversampling", "inf"],
        2,
        &["--oversampling must be a finite number in [1, 16], got inf"],
    );
    expect(
        &["fit", &g, "--oversampling", "0.5"],
        2,
        &["--oversampling must be"],
    );
    expect(
        &[
            "fit",
            &g,
            "--report-degrees",
            "5,300",
            "--report",
            "/dev/null",
        ],
        2,
        &["--report-degrees must be in 0..=200, got 300"],
    );
    expect(
        &["fit", &g, "--method", "lsq", "--degree", "150"],
        2,
        &["--degree must be in 0..=100, got 150"],
    );
    expect(
        &["fit", &g, "--star-threshold", "NaN", "--strict"],
        2,
        &["--star-threshold must be a finite number in [0, 1], got NaN"],
    );
    expect(&["fit", &g, "--scale", "0"], 2, &["--scale must be"]);
    expect(&["fit", &g, "--tikhonov=-1"], 2, &["--tikhonov must be"]);
}

#[test]
fn ply_with_a_huge_element_count_is_bad_input() {
    let d = common::tmpdir("huge-ply");
    let p = d.join("huge.ply");
    std::fs::write(
        &p,
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 18446744073709551615\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    )
    .unwrap();
    expect(&["fit", &s(&p)], 3, &["huge.ply", "face"]);
}

#[test]
fn exit_codes_of_measure_hierarchy_and_abrade_curve() {
    let d = common::tmpdir("codes");
    let bad = d.join("bad.anm");
    std::fs::write(&bad, "   0   0 abc 0.0\n").unwrap();
    let good = ma165("ma165-anm-00001.dat");
    // invalid input data: 3, for each command, also next to a good file
    for cmd in [
        vec!["measure", "--no-dimensions"],
        vec!["hierarchy", "--levels", "0,8"],
        vec!["abrade-curve"],
    ] {
        let mut a = cmd.clone();
        a.push(bad.to_str().unwrap());
        expect(
            &a,
            3,
            &[
                "bad.anm: line 1",
                "not a number",
                "1 of 1 input files failed",
            ],
        );
        a.push(&good);
        let (out, _) = expect(&a, 3, &["1 of 2 input files failed"]);
        assert!(
            out.contains("ma165-anm-00001"),
            "good file's output missing: {out}"
        );
    }
    // a file that cannot be opened: 1, and the message says the path and the reason once
    let (_, err) = expect(
        &["measure", "/nonexistent.anm"],
        1,
        &["/nonexistent.anm: No such file or directory"],
    );
    assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
    assert_eq!(err.matches("/nonexistent.anm").count(), 1, "{err}");
    // usage: bad level lists are 2
    expect(
        &["hierarchy", &good, "--levels", "8,0"],
        2,
        &["strictly increasing"],
    );
    // would overwrite: 5
    let out = d.join("exists.csv");
    std::fs::write(&out, "x").unwrap();
    expect(
        &["abrade-curve", &good, "-o", &s(&out)],
        5,
        &["refusing to overwrite"],
    );
}

#[test]
fn every_command_that_takes_files_takes_folders() {
    let d = two_particles("folders");
    let dir = s(&d);
    let (c, out, err) = shtool(&["measure", &dir, "--no-dimensions", "--json"]);
    assert_eq!(c, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v.as_array().map(|a| a.len()), Some(2), "{out}");
    let (c, out, err) = shtool(&["hierarchy", &dir, "--levels", "0,5"]);
    assert_eq!(c, 0, "{err}");
    assert!(out.contains("ma165-anm-00001.json") && out.contains("ma165-anm-00002.json"));
    let (c, out, err) = shtool(&["abrade-curve", &dir, "--json"]);
    assert_eq!(c, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v.as_array().map(|a| a.len()), Some(2), "{out}");
    let (c, out, err) = shtool(&["info", &dir]);
    assert_eq!(c, 0, "{err}");
    assert!(out.contains("ma165-anm-00002.json"), "{out}");
    // one output per input under -o FOLDER, never overwriting
    let out = common::tmpdir("per-input-out");
    let names = ["ma165-anm-00001", "ma165-anm-00002"];
    let conv = out.join("converted");
    let (c, _, err) = shtool(&["convert", &dir, "-o", &s(&conv), "--to", "anm"]);
    assert_eq!(c, 0, "{err}");
    for n in names {
        let f = CoeffFile::read(&conv.join(format!("{n}.anm")), ReadOptions::default()).unwrap();
        let g = CoeffFile::read(&d.join(format!("{n}.json")), ReadOptions::default()).unwrap();
        assert_eq!(f.coeffs.degree(), 10);
        assert!((f.coeffs.a(0, 0) - g.coeffs.a(0, 0)).abs() < 1e-9 * g.coeffs.a(0, 0));
    }
    // `cp` form: the last path is the folder
    let conv2 = out.join("converted2");
    let one = s(&d.join("ma165-anm-00001.json"));
    let two = s(&d.join("ma165-anm-00002.json"));
    let (c, _, err) = shtool(&["convert", &one, &two, &s(&conv2)]);
    assert_eq!(c, 0, "{err}");
    assert!(conv2.join("ma165-anm-00002.json").is_file());
    // one file into a new folder named with a trailing separator
    let single = format!("{}{}", s(&out.join("single")), std::path::MAIN_SEPARATOR);
    let (c, _, err) = shtool(&["convert", &one, &single, "--to", "shtools"]);
    assert_eq!(c, 0, "{err}");
    assert!(out.join("single/ma165-anm-00001.sh").is_file());
    let before = std::fs::read(conv.join("ma165-anm-00001.anm")).unwrap();
    expect(
        &["convert", &dir, "-o", &s(&conv), "--to", "anm"],
        5,
        &["ma165-anm-00001.anm", "refusing to overwrite"],
    );
    assert_eq!(
        std::fs::read(conv.join("ma165-anm-00001.anm")).unwrap(),
        before
    );
    // several inputs into an existing file: usage
    std::fs::write(out.join("plain.json"), "{}").unwrap();
    expect(
        &["convert", &one, &two, &s(&out.join("plain.json"))],
        2,
        &["outputs need a folder"],
    );
    expect(&["convert", &one], 2, &["convert needs an output"]);
    let evals = out.join("evals");
    let dirs = repo("data/directions.csv");
    let rows = std::fs::read_to_string(&dirs).unwrap().lines().count();
    let (c, _, err) = shtool(&["eval", &dir, "--directions", &dirs, "-o", &s(&evals)]);
    assert_eq!(c, 0, "{err}");
    for n in names {
        let t = std::fs::read_to_string(evals.join(format!("{n}.csv"))).unwrap();
        assert_eq!(t.lines().count(), rows, "{n}");
        assert!(t.starts_with("theta,phi,r,"));
    }
    expect(
        &["eval", &dir, "--directions", &dirs, "-o", &s(&evals)],
        5,
        &["refusing to overwrite"],
    );
    expect(
        &["eval", &dir, "--directions", &dirs],
        2,
        &["give -o FOLDER"],
    );
    let meshes = out.join("meshes");
    let (c, _, err) = shtool(&["mesh", &dir, "-o", &s(&meshes), "--to", "stl"]);
    assert_eq!(c, 0, "{err}");
    for n in names {
        let m = shtool::io::mesh::read(&meshes.join(format!("{n}.stl"))).unwrap();
        assert!(matches!(m, shtool::mesh::Loaded::Mesh(ref t) if t.faces.len() > 1000));
    }
    expect(
        &["mesh", &dir, "-o", &s(&meshes), "--to", "stl"],
        5,
        &["refusing to overwrite"],
    );
    // a folder without coefficient files: invalid input data, naming the folder
    let empty = common::tmpdir("empty-folder");
    for cmd in ["measure", "abrade-curve", "info"] {
        expect(&[cmd, &s(&empty)], 3, &["holds no coefficient"]);
    }
    expect(
        &["hierarchy", &s(&empty), "--levels", "0,4"],
        3,
        &["holds no coefficient"],
    );
}

#[test]
fn measure_leaves_out_what_is_not_converged() {
    let p = repo("data/ellipsoid-1-2-5.json");
    let (c, out, err) = shtool(&["measure", &p, "--json", "--no-dimensions"]);
    assert_eq!(c, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v.get("gauss_curvature_integral").is_none(), "{out}");
    assert!(v["area_convergence"].as_f64().unwrap() <= 1e-7);
    assert!(v["mean_curvature_convergence"].as_f64().unwrap() <= 1e-5);
    let (c, out, err) = shtool(&["measure", &p, "--json", "--no-dimensions", "--gauss-bonnet"]);
    assert_eq!(c, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let k = v["gauss_curvature_integral"].as_f64().unwrap();
    // Gauss–Bonnet: 4π for every closed surface, to the requested 1e-6
    assert!((k - 4.0 * std::f64::consts::PI).abs() < 1e-6, "{k}");
}

#[test]
fn mesh_meets_its_volume_tolerance() {
    let d = common::tmpdir("mesh-tol");
    let src = repo("data/samples/sample-00001.json");
    let c = CoeffFile::read(Path::new(&src), ReadOptions::default())
        .unwrap()
        .coeffs;
    let v_sh = shtool::shape::volume(&c);
    for (tol, file) in [("1e-3", "a.ply"), ("1e-4", "b.ply")] {
        let out = d.join(file);
        let (_, err) = expect(
            &["mesh", &src, "--tolerance", tol, "-o", &s(&out)],
            0,
            &["off the SH volume", "tolerance"],
        );
        let shtool::io::mesh::Loaded::Mesh(m) = shtool::io::mesh::read(&out).unwrap() else {
            panic!("not a mesh");
        };
        let v = shtool::mesh::mass_properties::signed_volume(&m);
        let e = ((v - v_sh) / v_sh).abs();
        let t: f64 = tol.parse().unwrap();
        // the written mesh (f32 PLY coordinates) is within the tolerance, measured independently
        assert!(e <= t * 1.01, "{tol}: volume error {e:e}; {err}");
    }
    expect(
        &["mesh", &src, "--tolerance", "0", "-o", &s(&d.join("z.ply"))],
        2,
        &["--tolerance must be"],
    );
    expect(
        &[
            "mesh",
            &src,
            "--resolution",
            "1",
            "-o",
            &s(&d.join("z.ply")),
        ],
        2,
        &["--resolution must be in 2..=4096, got 1"],
    );
}

#[test]
fn hidden_fallbacks_are_errors_or_warnings() {
    let d = common::tmpdir("fallbacks");
    let g = repo("data/grain.stl");
    // an unknown -o extension: not silently JSON
    expect(
        &["fit", &g, "-o", &s(&d.join("out.xyz"))],
        2,
        &["unknown coefficient file extension"],
    );
    assert!(!d.join("out.xyz").exists());
    // every ray misses (centre far outside the mesh): an error, not r = 1
    expect(
        &[
            "fit",
            &g,
            "--centre",
            "1e6,1e6,1e6",
            "-o",
            &s(&d.join("far.json")),
        ],
        3,
        &["no ray from the centre hits the surface"],
    );
    // a population with two length units
    let mut a = CoeffFile::new(ShCoeffs::sphere(1.0, 4));
    a.meta.units = Some("mm".into());
    a.write(&d.join("pop/a.json"), None, true).unwrap();
    let mut b = CoeffFile::new(ShCoeffs::sphere(1.0, 4));
    b.meta.units = Some("m".into());
    b.write(&d.join("pop/b.json"), None, true).unwrap();
    expect(
        &[
            "fingerprint",
            &s(&d.join("pop")),
            "-o",
            &s(&d.join("fp.json")),
        ],
        3,
        &["mixes length units", "a.json is in mm", "b.json in m"],
    );
}

#[test]
fn a_failed_check_exits_4() {
    // an iPhone LiDAR scan with overhangs seen from its centre: a warning by default, a failed
    // check (exit 4, nothing written) under --strict
    let scan = s(&common::scan("device-compare/iphone_lidar.stl"));
    let d = common::tmpdir("check-failed");
    let strict = d.join("strict.json");
    let (_, err) = expect(
        &["fit", &scan, "--degree", "8", "--strict", "-o", &s(&strict)],
        4,
        &["of the directions cross the surface more than once"],
    );
    assert!(!strict.exists(), "{err}");
    let lenient = d.join("lenient.json");
    expect(
        &["fit", &scan, "--degree", "8", "-o", &s(&lenient)],
        0,
        &["not star-shaped from the centre"],
    );
    assert!(lenient.is_file());
}

/// A reader of stdout that goes away (`shtool info … | head`) ends the process by SIGPIPE, as
/// for C tools, not by a panic in `println!` (exit 101; the main job's `| head -6` hit it).
/// The pipe is closed before shtool writes, so the first write always meets a closed pipe.
#[cfg(unix)]
#[test]
fn closed_stdout_ends_by_sigpipe_not_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::{Command, Stdio};
    let f = repo("data/ellipsoid-1-2-5.json");
    let args: Vec<&str> = std::iter::once("info")
        .chain(std::iter::repeat_n(f.as_str(), 400))
        .collect();
    let mut child = Command::new(env!("CARGO_BIN_EXE_shtool"))
        .args(&args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run shtool");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait for shtool");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "panic on a closed stdout: {err}");
    assert_eq!(
        out.status.signal(),
        Some(13),
        "not ended by SIGPIPE: {:?}, stderr {err}",
        out.status
    );
}
