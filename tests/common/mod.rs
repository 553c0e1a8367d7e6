#![allow(dead_code)]
use shtool::io::{CoeffFile, ReadOptions};
use shtool::math::ShCoeffs;
use std::path::{Path, PathBuf};

pub mod dem;
pub mod sim;

/// `../shared/data/scans` relative to the repository root.
pub fn scans() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/scans")
}

/// `path`, which must exist: the tests need the real data in ../shared/data and fail (never
/// skip) without it.
pub fn required(path: PathBuf) -> PathBuf {
    assert!(
        path.exists(),
        "missing test data: {} not found (the tests read the real data from ../shared/data beside the repository)",
        path.display()
    );
    path
}

/// A scan file under `../shared/data/scans`; panics naming the path when it is missing.
pub fn scan(rel: &str) -> PathBuf {
    required(scans().join(rel))
}

/// `shtool ARGS…` with the test build of the binary: (exit code, -1 for a signal; stdout;
/// stderr).
pub fn shtool(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_shtool"))
        .args(args)
        .output()
        .expect("run shtool");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A fresh temporary directory for one test.
pub fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shtool-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `../shared/data/sh/nist/<family>`; panics naming the path when it is missing.
pub fn nist_dir(family: &str) -> PathBuf {
    required(
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../shared/data/sh/nist")
            .join(family),
    )
}

/// `../shared/data/sh/nist/ma165`; panics naming the path when it is missing.
pub fn ma165_dir() -> PathBuf {
    nist_dir("ma165")
}

/// The particle files (`*-anm-*`) of a NIST folder, sorted by name.
pub fn ma165_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().contains("-anm-"))
        .collect();
    v.sort();
    v
}

/// The first `count` ma165 particles in name order (`None`: all), read up to `max_degree`
/// (`None`: their full degree); panics naming the path when the data is missing.
pub fn ma165(count: Option<usize>, max_degree: Option<usize>) -> Vec<ShCoeffs> {
    let files = ma165_files(&ma165_dir());
    let files = &files[..count.unwrap_or(files.len())];
    let opts = ReadOptions {
        max_degree,
        format: None,
    };
    assert!(!files.is_empty(), "no ma165 particle files found");
    files
        .iter()
        .map(|p| CoeffFile::read(p, opts).unwrap().coeffs)
        .collect()
}
