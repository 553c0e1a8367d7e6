//! Bad input to the CLI: a clear message on stderr, a meaningful non-zero exit code, no panic.

mod common;

use common::shtool;
use std::path::PathBuf;

fn tmp(name: &str, content: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shtool-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, content).unwrap();
    p
}

const GOOD_ANM: &str = "   0   0       24.2591358906        0.0000000000
   1   1        0.6076262967        0.8854632597
   1   0       -0.7014807389        0.0000000000
   1  -1       -0.6076262967        0.8854632597
";

fn expect_error(args: &[&str], code: i32, needles: &[&str]) {
    let (c, _, err) = shtool(args);
    assert_eq!(c, code, "exit code for {args:?}; stderr: {err}");
    assert!(!err.contains("panicked"), "panic for {args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr for {args:?} lacks {n:?}: {err}");
    }
}

#[test]
fn good_file_reads() {
    let p = tmp("good.anm", GOOD_ANM);
    let (c, out, err) = shtool(&["info", p.to_str().unwrap(), "--json"]);
    assert_eq!(c, 0, "{err}");
    assert!(out.contains("\"degree\": 1"));
}

#[test]
fn malformed_coefficient_files() {
    let cases: &[(&str, &str, &[&str])] = &[
        ("empty.anm", "", &["empty"]),
        (
            "trunc.anm",
            "   0   0       24.2591358906        0.0000000000\n   1   1        0.60762",
            &["line 2", "truncated"],
        ),
        (
            "mrange.anm",
            "   0   0 1.0 0.0\n   1   2 0.5 0.0\n",
            &["line 2", "outside"],
        ),
        (
            "dup.anm",
            "   0   0 1.0 0.0\n   0   0 1.0 0.0\n",
            &["line 2", "duplicate"],
        ),
        (
            "missing.anm",
            "   0   0 1.0 0.0\n   1   1 0.5 0.0\n   1  -1 0.5 0.0\n",
            &["missing", "n=1, m=0"],
        ),
        (
            "text.anm",
            "   0   0 abc 0.0\n",
            &["line 1", "not a number"],
        ),
        (
            "nan.anm",
            "   0   0 1.0 0.0\n   1   1 NaN 0.0\n   1   0 0.1 0.0\n   1  -1 0.0 0.0\n",
            &["line 2", "--max-degree 0"],
        ),
        ("inf.anm", "   0   0 inf 0.0\n", &["line 1"]),
        (
            "fields.anm",
            "   0   0 1.0\n   1   0 1.0 0.0\n",
            &["line 1", "4 fields"],
        ),
        (
            "huge.anm",
            "   0   0 1.0 0.0\n 10001   0 1.0 0.0\n",
            &["line 2", "10000"],
        ),
        ("negn.anm", "  -1   0 1.0 0.0\n", &["line 1", "degree"]),
        (
            "bad.json",
            "{\"format\": \"shtool-coefficients\", \"version\": 99, \"degree\": 0, \"normalization\": \"orthonormal\", \"cs_phase\": \"excluded\", \"coefficients\": [[0,0,1,0]]}",
            &["version 99"],
        ),
        ("notjson.json", "{ this is not json", &["not a valid"]),
        ("binary.anm", "\u{0}\u{1}\u{2}garbage", &["line 1"]),
    ];
    for (name, content, needles) in cases {
        let p = tmp(name, content);
        expect_error(&["info", p.to_str().unwrap()], 3, needles);
    }
}

#[test]
fn nan_file_is_usable_below_the_bad_degree() {
    let p = tmp(
        "nan2.anm",
        "   0   0 1.0 0.0\n   1   1 NaN 0.0\n   1   0 0.1 0.0\n   1  -1 0.0 0.0\n",
    );
    let (c, out, err) = shtool(&["info", p.to_str().unwrap(), "--max-degree", "0", "--json"]);
    assert_eq!(c, 0, "{err}");
    assert!(out.contains("\"degree\": 0"));
}

#[test]
fn real_nist_file_with_max_degree() {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/sh/nist/ma165/ma165-anm-00001.dat");
    assert!(p.exists(), "missing test data: {} not found", p.display());
    let (c, out, err) = shtool(&["info", p.to_str().unwrap(), "--max-degree", "28", "--json"]);
    assert_eq!(c, 0, "{err}");
    assert!(out.contains("\"degree\": 28"));
}

#[test]
fn directions_and_degrees() {
    let coeffs = tmp("ok.anm", GOOD_ANM);
    let dirs = tmp("dirs.csv", "theta,psi\n0.1,0.2\n");
    expect_error(
        &[
            "eval",
            coeffs.to_str().unwrap(),
            "--directions",
            dirs.to_str().unwrap(),
        ],
        3,
        &["theta", "phi"],
    );
    let dirs2 = tmp("dirs2.csv", "theta,phi\n0.1,0.2\n0.3\n");
    expect_error(
        &[
            "eval",
            coeffs.to_str().unwrap(),
            "--directions",
            dirs2.to_str().unwrap(),
        ],
        3,
        &["line 3"],
    );
    let dirs3 = tmp("dirs3.csv", "theta,phi\n4.0,0.2\n");
    expect_error(
        &[
            "eval",
            coeffs.to_str().unwrap(),
            "--directions",
            dirs3.to_str().unwrap(),
        ],
        3,
        &["outside"],
    );
    expect_error(
        &["bench", "sht", "--degrees", "20000"],
        3,
        &["above the supported maximum"],
    );
    expect_error(
        &[
            "eval",
            coeffs.to_str().unwrap(),
            "--directions",
            dirs.to_str().unwrap(),
            "--degree",
            "5",
        ],
        3,
        &["degree 5"],
    );
    expect_error(
        &["info", "/nonexistent/file.anm"],
        1,
        &["/nonexistent/file.anm"],
    );
}

#[test]
fn eval_output_matches_directions_in_order_and_no_overwrite() {
    let coeffs = tmp("ok2.anm", GOOD_ANM);
    let dirs = tmp("dirs4.csv", "phi,theta\n0.5,0.1\n1.0,2.0\n");
    let out = std::env::temp_dir().join(format!("shtool-bad-{}/out.csv", std::process::id()));
    std::fs::remove_file(&out).ok();
    let (c, _, err) = shtool(&[
        "eval",
        coeffs.to_str().unwrap(),
        "--directions",
        dirs.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(c, 0, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "theta,phi,r,dr_dtheta,dr_dphi");
    assert!(
        lines[1].starts_with("0.1,0.5,") && lines[2].starts_with("2.0,1.0,"),
        "{text}"
    );
    expect_error(
        &[
            "eval",
            coeffs.to_str().unwrap(),
            "--directions",
            dirs.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
        5,
        &["overwrite"],
    );
}
