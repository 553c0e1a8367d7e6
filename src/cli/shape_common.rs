//! Helpers shared by `measure`, `hierarchy` and `abrade-curve`: reading many coefficient files
//! and running them in parallel (rayon) with a progress bar when stderr is a terminal.

use super::exit::{Failures, code_for, message};
use crate::io::{CoeffFile, ReadOptions};
use crate::shape::Particle;
use anyhow::Context as _;
use rayon::prelude::*;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};

/// Read one coefficient file as a particle (`max_degree`: read only degrees ≤ K, for files
/// whose top terms are NaN).
pub fn load_particle(path: &Path, max_degree: Option<usize>) -> anyhow::Result<Particle> {
    let f = CoeffFile::read(
        path,
        ReadOptions {
            max_degree,
            ..Default::default()
        },
    )?;
    Particle::from_file(&f).with_context(|| format!("{}", path.display()))
}

/// `f` over every file in parallel, results in input order. A progress bar is drawn on a
/// terminal only.
pub fn par_files<T: Send>(
    files: &[PathBuf],
    what: &str,
    f: impl Fn(&Path) -> anyhow::Result<T> + Sync + Send,
) -> Vec<anyhow::Result<T>> {
    let bar = if std::io::stderr().is_terminal() && files.len() > 1 {
        let b = indicatif::ProgressBar::new(files.len() as u64);
        if let Ok(st) =
            indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({eta})")
        {
            b.set_style(st.progress_chars("=> "));
        }
        b.set_message(what.to_string());
        Some(b)
    } else {
        None
    };
    let out: Vec<anyhow::Result<T>> = files
        .par_iter()
        .map(|p| {
            let r = f(p).with_context(|| format!("{}", p.display()));
            if let Some(b) = &bar {
                b.inc(1);
            }
            r
        })
        .collect();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    out
}

/// Print the error of each failed file (each fact once); Err([`Failures`]) with the failed
/// files' common exit code if any failed.
pub fn report_failures<T>(results: &[anyhow::Result<T>], files: &[PathBuf]) -> anyhow::Result<()> {
    let mut codes = Vec::new();
    for r in results {
        if let Err(e) = r {
            codes.push(code_for(e));
            eprintln!("error: {}", message(e));
        }
    }
    if !codes.is_empty() {
        return Err(Failures::new(&codes, files.len()).into());
    }
    Ok(())
}

/// Write `text` to `path`, refusing to overwrite unless `force`.
pub fn write_output(path: &Path, text: &str, force: bool) -> anyhow::Result<()> {
    crate::io::write_new(path, text.as_bytes(), force)?;
    Ok(())
}

/// Writes a plot as SVG or PNG, by the extension of `path`.
pub fn write_plot(path: &Path, svg: &str, force: bool) -> anyhow::Result<()> {
    let bytes = crate::plot::PlotFormat::from_path(path)?.encode(svg)?;
    crate::io::write_new(path, &bytes, force)?;
    Ok(())
}

/// Print to stdout or write to `-o`.
pub fn emit(out: Option<&Path>, text: &str, force: bool) -> anyhow::Result<()> {
    match out {
        Some(p) => write_output(p, text, force),
        None => {
            print!("{text}");
            Ok(())
        }
    }
}

/// File name without directories, for tables.
pub fn short_name(p: &Path) -> String {
    p.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

/// One object for one file, an array for several.
pub fn json_one_or_many(mut items: Vec<serde_json::Value>) -> String {
    let v = if items.len() == 1 {
        items.remove(0)
    } else {
        serde_json::Value::Array(items)
    };
    let mut s = serde_json::to_string_pretty(&v).unwrap_or_default();
    s.push('\n');
    s
}
