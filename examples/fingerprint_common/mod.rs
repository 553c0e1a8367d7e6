//! Reading the NIST populations and small statistics, shared by the `fingerprint_*` examples
//! (each uses a part of it).
#![allow(dead_code)]

use shtool::io::{CoeffFile, ReadOptions};
use shtool::math::ShCoeffs;
use shtool::stats::descriptors::GridMeasurer;
use shtool::stats::normalise::{PoseNormalisation, Rotator, normalise};
use std::path::{Path, PathBuf};

/// Folder of a NIST family (`ma165`, `cement141`) in ../shared/data.
pub fn family_dir(family: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../shared/data/sh/nist/{family}"))
}

/// The coefficient files (`*-anm-*`) of `dir` in name order, truncated to `degree` or, with
/// `None`, to the smallest degree among them. Panics naming the path when it is missing.
pub fn read_population(dir: &Path, degree: Option<usize>) -> Vec<ShCoeffs> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().contains("-anm-"))
        .collect();
    files.sort();
    let pop: Vec<ShCoeffs> = files
        .iter()
        .map(|p| {
            CoeffFile::read(
                p,
                ReadOptions {
                    max_degree: degree,
                    format: None,
                },
            )
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
            .coeffs
        })
        .collect();
    let deg = degree.unwrap_or_else(|| pop.iter().map(|c| c.degree()).min().unwrap_or(0));
    pop.iter()
        .map(|c| {
            c.truncated(deg)
                .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        })
        .collect()
}

/// Mean and sample standard deviation.
pub fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, v.sqrt())
}

/// Median (mean of the middle two for an even count).
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The particles normalised as the models see them (R_eq = 1, principal axes → x, y, z), so that
/// "form" means the same thing as in the model.
pub fn pose_normalised(pop: &[ShCoeffs], m: &GridMeasurer, rot: &Rotator) -> Vec<ShCoeffs> {
    pop.iter()
        .map(|c| {
            normalise(c, m, rot, PoseNormalisation::PrincipalAxes)
                .unwrap()
                .coeffs
        })
        .collect()
}
