#![allow(dead_code)]
use std::path::PathBuf;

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
