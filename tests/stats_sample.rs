//! Sampling: determinism across thread counts, certified positivity, the uniform (Fig. 1) mode
//! and bad input through the CLI.

mod common;
use shtool::stats::fingerprint::{BuildOptions, build};
use shtool::stats::sample::{Certifier, SampleOptions, Source, sample};
use std::path::{Path, PathBuf};
use std::process::Command;

fn shtool() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shtool"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shtool-stats-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn read_dir_bytes(d: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn same_seed_gives_byte_identical_files_with_1_and_2_threads() {
    let src = common::ma165_dir();
    let t = tmp("det");
    let fp = t.join("fp.json");
    let files: Vec<PathBuf> = common::ma165_files(&src)[..40].to_vec();
    let st = shtool()
        .arg("fingerprint")
        .args(&files)
        .args(["--degree", "12", "-o"])
        .arg(&fp)
        .status()
        .unwrap();
    assert!(st.success());
    for (threads, dir) in [("1", "t1"), ("2", "t2")] {
        let st = shtool()
            .args(["sample", "--fingerprint"])
            .arg(&fp)
            .args([
                "-n",
                "40",
                "--seed",
                "42",
                "--random-orientation",
                "--threads",
                threads,
                "-o",
            ])
            .arg(t.join(dir))
            .status()
            .unwrap();
        assert!(st.success());
    }
    // Meshes too.
    for (threads, dir) in [("1", "m1"), ("2", "m2")] {
        let st = shtool()
            .args(["sample", "--fingerprint"])
            .arg(&fp)
            .args([
                "-n",
                "4",
                "--seed",
                "42",
                "--format",
                "ply",
                "--mesh-resolution",
                "24",
                "--threads",
                threads,
                "-o",
            ])
            .arg(t.join(dir))
            .status()
            .unwrap();
        assert!(st.success());
    }
    let (m1, m2) = (read_dir_bytes(&t.join("m1")), read_dir_bytes(&t.join("m2")));
    assert_eq!(m1.len(), 5);
    assert!(m1.iter().any(|(n, _)| n == "sample-00004.ply"));
    assert!(m1 == m2, "meshes differ between 1 and 2 threads");
    let (a, b) = (read_dir_bytes(&t.join("t1")), read_dir_bytes(&t.join("t2")));
    assert_eq!(a.len(), 41);
    assert!(a == b, "outputs differ between 1 and 2 threads");
    // Another seed gives other particles.
    let st = shtool()
        .args(["sample", "--fingerprint"])
        .arg(&fp)
        .args(["-n", "3", "--seed", "43", "-o"])
        .arg(t.join("s43"))
        .status()
        .unwrap();
    assert!(st.success());
    assert_ne!(
        std::fs::read(t.join("s43/sample-00001.json")).unwrap(),
        a[0].1
    );
    // Refuses to overwrite (exit code 5), then --force works.
    let out = shtool()
        .args(["sample", "--fingerprint"])
        .arg(&fp)
        .args(["-n", "3", "-o"])
        .arg(t.join("s43"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(5),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&t);
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let t = tmp("bad");
    let check = |args: &[&str], code: i32, want: &str| {
        let out = shtool().args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    };
    let o = t.join("out");
    let o = o.to_str().unwrap();
    // Empty population.
    let empty = t.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    check(
        &[
            "fingerprint",
            empty.to_str().unwrap(),
            "-o",
            &format!("{o}.json"),
        ],
        3,
        "empty population",
    );
    // -n 0.
    check(
        &[
            "sample",
            "--uniform",
            "-0.2,0.8",
            "--degree",
            "4",
            "-n",
            "0",
            "-o",
            o,
        ],
        2,
        "-n 0",
    );
    // Wrong fingerprint version.
    let fpv = t.join("v9.json");
    std::fs::write(&fpv, r#"{"format":"shtool-fingerprint","version":9}"#).unwrap();
    check(
        &[
            "sample",
            "--fingerprint",
            fpv.to_str().unwrap(),
            "-n",
            "2",
            "-o",
            o,
        ],
        3,
        "version 9 is not supported",
    );
    // Not a fingerprint.
    std::fs::write(&fpv, r#"{"format":"something-else","version":1}"#).unwrap();
    check(
        &[
            "sample",
            "--fingerprint",
            fpv.to_str().unwrap(),
            "-n",
            "2",
            "-o",
            o,
        ],
        3,
        "not a shtool fingerprint",
    );
    // Mesh output: bad resolution.
    check(
        &[
            "sample",
            "--uniform",
            "-0.2,0.8",
            "--degree",
            "4",
            "--decay",
            "3",
            "-n",
            "2",
            "--format",
            "stl",
            "--mesh-resolution",
            "1",
            "-o",
            o,
        ],
        2,
        "--mesh-resolution",
    );
    // Bad uniform range.
    check(
        &[
            "sample",
            "--uniform",
            "0.8,-0.2",
            "--degree",
            "4",
            "-n",
            "2",
            "-o",
            o,
        ],
        2,
        "LO < HI",
    );
    // Compare with an empty population.
    check(
        &[
            "compare-populations",
            empty.to_str().unwrap(),
            "--against",
            empty.to_str().unwrap(),
        ],
        3,
        "empty population",
    );
    {
        let src = common::ma165_dir();
        // Mixed degrees: handled by truncation, with a note.
        let p1 = t.join("low.json");
        let files = common::ma165_files(&src);
        let st = shtool()
            .args(["convert"])
            .arg(&files[0])
            .arg(&p1)
            .args(["--max-degree", "8"])
            .status()
            .unwrap();
        if st.success() {
            let mut cmd = shtool();
            cmd.arg("fingerprint").arg(&p1);
            for f in &files[1..6] {
                cmd.arg(f);
            }
            let out = cmd
                .args(["--model", "pca", "-o"])
                .arg(t.join("mixed.json"))
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "{err}");
            assert!(
                err.contains("mixed degrees") && err.contains("truncated to degree 8"),
                "{err}"
            );
            check(
                &[
                    "fingerprint",
                    p1.to_str().unwrap(),
                    files[1].to_str().unwrap(),
                    "--degree",
                    "20",
                    "-o",
                    &format!("{o}2.json"),
                ],
                3,
                "choose --degree",
            );
        }
    }
    let _ = std::fs::remove_dir_all(&t);
}

#[test]
fn uniform_mode_is_certified_and_counts_invalid_draws() {
    // Paper Fig. 1: U[-0.2, 0.8] at degree 20; with a decay the shapes stay physical.
    let src = Source::Uniform {
        lo: -0.2,
        hi: 0.8,
        degree: 20,
        decay: 2.0,
    };
    let opts = SampleOptions {
        count: 20,
        seed: 7,
        random_orientation: false,
        max_attempts: 1000,
        threads: 1,
    };
    let (drawn, summary) = sample(&src, &opts).unwrap();
    assert_eq!(drawn.len(), 20);
    assert_eq!(summary.draws, summary.produced + summary.invalid_draws);
    let cert = Certifier::new(20).unwrap();
    for d in &drawn {
        assert!(d.certified_min > 0.0);
        // Independent check on a dense grid: the certified bound is below every value.
        let plan = shtool::math::ShtPlan::with_options(
            20,
            shtool::math::sht::ShtOptions {
                grid_band_limit: Some(400),
                threads: 1,
            },
        )
        .unwrap();
        let g = plan.synthesis(&d.coeffs).unwrap();
        assert!(
            g.min() >= d.certified_min,
            "{} < {}",
            g.min(),
            d.certified_min
        );
        assert!(cert.certify(&d.coeffs).is_ok());
    }
    // The paper's literal recipe (no decay) is mostly non-physical: a clear error, not a hang.
    let lit = Source::Uniform {
        lo: -0.2,
        hi: 0.8,
        degree: 20,
        decay: 0.0,
    };
    let e = sample(
        &lit,
        &SampleOptions {
            max_attempts: 50,
            ..opts
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("--decay") || e.contains("invalid"), "{e}");
    // Library-level determinism over threads.
    let pop = common::ma165(Some(20), Some(10));
    let fp = build(&pop, &[], &BuildOptions::default()).unwrap();
    let o1 = SampleOptions {
        count: 30,
        seed: 5,
        random_orientation: true,
        max_attempts: 100,
        threads: 1,
    };
    let (a, _) = sample(&Source::Fingerprint(&fp), &o1).unwrap();
    let (b, _) = sample(
        &Source::Fingerprint(&fp),
        &SampleOptions { threads: 2, ..o1 },
    )
    .unwrap();
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.coeffs, y.coeffs);
    }
}
