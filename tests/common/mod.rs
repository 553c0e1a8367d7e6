#![allow(dead_code)]
use shtool::io::{CoeffFile, ReadOptions};
use shtool::math::ShCoeffs;
use std::path::{Path, PathBuf};

/// `../shared/data/scans` relative to the repository root.
pub fn scans() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/scans")
}

/// A scan file, or `None` (test skipped with a note) when the shared data is absent.
pub fn scan(rel: &str) -> Option<PathBuf> {
    let p = scans().join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipping: {} not found", p.display());
        None
    }
}

/// A fresh temporary directory for one test.
pub fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shtool-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `../shared/data/sh/nist/ma165`, or `None` (test skipped with a note) when the shared data is
/// absent.
pub fn ma165_dir() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist/ma165");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!("skipping: {} not found", d.display());
        None
    }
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
/// (`None`: their full degree); `None` (test skipped with a note) when the data is absent.
pub fn ma165(count: Option<usize>, max_degree: Option<usize>) -> Option<Vec<ShCoeffs>> {
    let files = ma165_files(&ma165_dir()?);
    let files = &files[..count.unwrap_or(files.len())];
    let opts = ReadOptions {
        max_degree,
        format: None,
    };
    Some(
        files
            .iter()
            .map(|p| CoeffFile::read(p, opts).unwrap().coeffs)
            .collect(),
    )
}
