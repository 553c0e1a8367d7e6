//! Reading a population of coefficient files (shared by `fingerprint` and `compare-populations`).

use super::exit::{BadInput, CheckFailed};
use crate::io::{CoeffFile, FormatError, ReadOptions};
use crate::math::ShCoeffs;
use crate::stats::StatsError;
use anyhow::{Context, Result, bail};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

const EXTS: [&str; 6] = ["json", "anm", "dat", "sh", "shtools", "shc"];

/// Files named on the command line; a folder stands for its coefficient files (sorted by name;
/// `summary.json`, written by `shtool sample`, is skipped).
pub fn expand_paths(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("cannot list {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    f.is_file()
                        && f.file_name().and_then(|n| n.to_str()) != Some("summary.json")
                        && f.extension()
                            .and_then(|e| e.to_str())
                            .is_some_and(|e| EXTS.contains(&e.to_ascii_lowercase().as_str()))
                })
                .collect();
            v.sort();
            if v.is_empty() {
                bail!(BadInput(format!(
                    "empty population: folder {} holds no coefficient files (.json, .anm, .dat, .sh)",
                    p.display()
                )));
            }
            out.extend(v);
        } else {
            out.push(p.clone());
        }
    }
    if out.is_empty() {
        bail!(BadInput(
            "empty population: no coefficient files given".into()
        ));
    }
    Ok(out)
}

/// A population read from files.
pub struct Population {
    pub coeffs: Vec<ShCoeffs>,
    pub names: Vec<String>,
    pub units: Option<String>,
    pub label: String,
}

pub fn read_population(paths: &[PathBuf], max_degree: Option<usize>) -> Result<Population> {
    let files = expand_paths(paths)?;
    let opts = ReadOptions {
        max_degree,
        format: None,
    };
    let read: Vec<Result<CoeffFile>> = files
        .par_iter()
        .map(|f| CoeffFile::read(f, opts).map_err(anyhow::Error::from))
        .collect();
    let mut coeffs = Vec::with_capacity(files.len());
    let mut units = None;
    for (i, r) in read.into_iter().enumerate() {
        let cf = r?;
        if i == 0 {
            units = cf.meta.units.clone();
        }
        coeffs.push(cf.coeffs);
    }
    let names = files.iter().map(|f| f.display().to_string()).collect();
    Ok(Population {
        coeffs,
        names,
        units,
        label: label_of(paths),
    })
}

fn label_of(paths: &[PathBuf]) -> String {
    if paths.len() == 1 {
        return paths[0].display().to_string();
    }
    let parents: Vec<&Path> = paths.iter().filter_map(|p| p.parent()).collect();
    match parents.first() {
        Some(p) if parents.iter().all(|q| q == p) => {
            format!("{} files in {}", paths.len(), p.display())
        }
        _ => format!("{} files", paths.len()),
    }
}

/// A statistics error with the CLI's exit-code marker: bad input (3) or failed check (4).
pub fn stats_error(e: StatsError) -> anyhow::Error {
    match e {
        StatsError::TooManyInvalid { .. } => CheckFailed(e.to_string()).into(),
        StatsError::Math(m) => m.into(),
        other => BadInput(other.to_string()).into(),
    }
}

/// Refuse to replace `path` unless `force` (exit code 5).
pub fn refuse_overwrite(path: &Path, force: bool) -> Result<()> {
    if !force && path.exists() {
        return Err(FormatError::WouldOverwrite { path: path.into() }.into());
    }
    Ok(())
}
