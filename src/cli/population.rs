//! Reading a population of coefficient files (shared by `fingerprint` and `compare-populations`).

use super::exit::{BadInput, CheckFailed};
use crate::io::{CoeffFile, FormatError, ReadOptions};
use crate::math::ShCoeffs;
use crate::stats::StatsError;
use anyhow::{Context, Result, bail};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Files named on the command line; a folder stands for its coefficient files (sorted by name;
/// `summary.json`, written by `shtool sample`, is skipped).
pub fn expand_paths(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    super::common::expand_inputs(paths).context("empty population")
}

/// A population read from files.
pub struct Population {
    /// The particles, in file order.
    pub coeffs: Vec<ShCoeffs>,
    /// File names, for messages.
    pub names: Vec<String>,
    /// The one length unit the files name, if any.
    pub units: Option<String>,
    /// Label of the population (from the paths given).
    pub label: String,
}

/// Read every coefficient file of `paths` (folders expanded), truncated to `max_degree`; files naming different length units are refused.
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
    let mut units: Vec<(Option<String>, &PathBuf)> = Vec::with_capacity(files.len());
    for (r, f) in read.into_iter().zip(&files) {
        let cf = r?;
        units.push((cf.meta.units.clone(), f));
        coeffs.push(cf.coeffs);
    }
    let units = population_units(&units)?;
    let names = files.iter().map(|f| f.display().to_string()).collect();
    Ok(Population {
        coeffs,
        names,
        units,
        label: label_of(paths),
    })
}

/// The one length unit of a population. Files that name different units are refused (their
/// sizes cannot be compared); files that name none next to files that do get a warning.
fn population_units(units: &[(Option<String>, &PathBuf)]) -> Result<Option<String>> {
    let named: Vec<(&String, &PathBuf)> = units
        .iter()
        .filter_map(|(u, f)| u.as_ref().map(|u| (u, *f)))
        .collect();
    let Some(&(first, first_file)) = named.first() else {
        return Ok(None);
    };
    if let Some((other, f)) = named.iter().find(|(u, _)| *u != first) {
        bail!(BadInput(format!(
            "the population mixes length units: {} is in {first}, {} in {other}; convert the files to one unit first",
            first_file.display(),
            f.display()
        )));
    }
    let unnamed = units.len() - named.len();
    if unnamed > 0 {
        eprintln!(
            "warning: {unnamed} of {} files name no length unit; taking {first} from the others (e.g. {})",
            units.len(),
            first_file.display()
        );
    }
    Ok(Some(first.clone()))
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
        StatsError::Invalid(_) => super::exit::Usage(e.to_string()).into(),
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
