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

/// Parses a coefficient format name for clap.
pub fn parse_format(s: &str) -> Result<CoeffFormat, String> {
    CoeffFormat::from_name(s)
        .ok_or_else(|| format!("unknown coefficient format {s:?}: use json, anm or shtools"))
}

impl ReadArgs {
    /// The library's reading options.
    pub fn options(&self) -> ReadOptions {
        ReadOptions {
            max_degree: self.max_degree,
            format: self.format,
        }
    }

    /// Reads one coefficient file with these flags.
    pub fn read(&self, path: &Path) -> Result<CoeffFile> {
        one_file(path)?;
        CoeffFile::read(path, self.options()).context("cannot read coefficients")
    }
}

/// Refuses a folder where one file is needed (exit code 2).
pub fn one_file(path: &Path) -> Result<()> {
    if path.is_dir() {
        anyhow::bail!(super::exit::Usage(format!(
            "{} is a folder, but one file is needed here",
            path.display()
        )));
    }
    Ok(())
}

/// Whether a command writing one output per input writes into a folder: when an input is a
/// folder, there are several input files, or `output` is an existing folder or ends in `/`.
pub fn writes_folder(inputs: &[PathBuf], files: &[PathBuf], output: &Path) -> bool {
    files.len() > 1
        || inputs.iter().any(|p| p.is_dir())
        || output.is_dir()
        || output
            .to_string_lossy()
            .ends_with(std::path::MAIN_SEPARATOR)
}

/// The output path of each input file, for a command that writes one output per input.
///
/// `output` is that file for a single input file; it is a folder (created when missing) when
/// an input is a folder, there are several input files, or `output` is an existing folder or
/// ends in `/` ([`writes_folder`]), and each output is then `output/<input stem>.<ext>`. Every output is checked before anything is
/// written: two inputs with the same stem, or an existing file where a folder is needed, are
/// usage errors (exit code 2); an existing output without `force` would be overwritten (exit
/// code 5).
pub fn outputs_for(
    inputs: &[PathBuf],
    files: &[PathBuf],
    output: &Path,
    ext: &str,
    force: bool,
) -> Result<Vec<PathBuf>> {
    let folder = writes_folder(inputs, files, output);
    let outs: Vec<PathBuf> = if folder {
        if output.exists() && !output.is_dir() {
            anyhow::bail!(super::exit::Usage(format!(
                "{} is a file, but {} outputs need a folder: give -o FOLDER",
                output.display(),
                files.len()
            )));
        }
        let mut seen = std::collections::HashMap::new();
        files
            .iter()
            .map(|f| {
                let stem = f.file_stem().unwrap_or(f.as_os_str());
                let out = output.join(stem).with_extension(ext);
                if let Some(prev) = seen.insert(out.clone(), f) {
                    anyhow::bail!(super::exit::Usage(format!(
                        "{} and {} would both be written to {}: rename one or convert them separately",
                        prev.display(),
                        f.display(),
                        out.display()
                    )));
                }
                Ok(out)
            })
            .collect::<Result<_>>()?
    } else {
        vec![output.to_path_buf()]
    };
    if !force && let Some(o) = outs.iter().find(|o| o.exists()) {
        return Err(crate::io::FormatError::WouldOverwrite { path: o.clone() }.into());
    }
    if folder {
        std::fs::create_dir_all(output)
            .with_context(|| format!("cannot create {}", output.display()))?;
    }
    Ok(outs)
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
