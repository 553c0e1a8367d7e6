//! Shared CLI helpers: reading coefficient files with the usual flags, progress bars, JSON output.

use crate::io::{CoeffFile, CoeffFormat, ReadOptions};
use anyhow::{Context, Result};
use clap::Args;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// Flags for reading coefficient files.
#[derive(Debug, Clone, Args)]
pub struct ReadArgs {
    /// Read only degrees n ≤ K (skips top-degree terms, e.g. NaN ones, on purpose).
    #[arg(long, value_name = "K")]
    pub max_degree: Option<usize>,
    /// Input format when the extension does not say: json, anm or shtools.
    #[arg(long, value_name = "FORMAT", value_parser = parse_format)]
    pub format: Option<CoeffFormat>,
}

pub fn parse_format(s: &str) -> Result<CoeffFormat, String> {
    CoeffFormat::from_name(s)
        .ok_or_else(|| format!("unknown coefficient format {s:?}: use json, anm or shtools"))
}

impl ReadArgs {
    pub fn options(&self) -> ReadOptions {
        ReadOptions {
            max_degree: self.max_degree,
            format: self.format,
        }
    }

    pub fn read(&self, path: &Path) -> Result<CoeffFile> {
        CoeffFile::read(path, self.options())
            .with_context(|| format!("cannot read coefficients from {}", path.display()))
    }
}

/// Expand directories into the files they contain that `keep` accepts (sorted); files given by
/// name are kept as they are. `what` names the expected files in the error for a folder that
/// holds none (exit code 3).
pub fn expand_dirs(
    inputs: &[PathBuf],
    keep: impl Fn(&Path) -> bool,
    what: &str,
) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("cannot list {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|q| q.is_file() && keep(q))
                .collect();
            if v.is_empty() {
                anyhow::bail!(super::exit::BadInput(format!(
                    "folder {} holds no {what} files",
                    p.display()
                )));
            }
            v.sort();
            out.extend(v);
        } else {
            out.push(p.clone());
        }
    }
    if out.is_empty() {
        anyhow::bail!(super::exit::BadInput("no input files given".into()));
    }
    Ok(out)
}

/// Expand directories into the coefficient files they contain (sorted; `*-geom.csv` tables and
/// the `summary.json` written by `shtool sample` are skipped), keep files as given.
pub fn expand_inputs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    expand_dirs(
        inputs,
        |q| {
            CoeffFormat::from_path(q).is_some()
                && !q.to_string_lossy().ends_with("-geom.csv")
                && q.file_name().and_then(|n| n.to_str()) != Some("summary.json")
        },
        "coefficient (.json/.anm/.dat/.sh)",
    )
}

/// A progress bar on stderr when it is a terminal, hidden otherwise.
pub fn progress(len: usize, what: &str) -> indicatif::ProgressBar {
    if std::io::stderr().is_terminal() && len > 1 {
        let pb = indicatif::ProgressBar::new(len as u64);
        pb.set_style(
            indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({eta})")
                .expect("template")
                .progress_chars("=> "),
        );
        pb.set_message(what.to_string());
        pb
    } else {
        indicatif::ProgressBar::hidden()
    }
}

/// Print a serialisable value as pretty JSON on stdout.
pub fn print_json<T: serde::Serialize>(v: &T) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}
