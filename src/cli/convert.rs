//! `shtool convert`: between coefficient formats, one file or many.

use super::common::{ReadArgs, expand_inputs, outputs_for, parse_format, writes_folder};
use super::exit::{BadInput, Usage};
use crate::io::CoeffFormat;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `shtool convert`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// Input coefficient files or folders, then the output (as `cp` does) unless -o is given.
    /// With a folder or several inputs the output is a folder, and each file in it is named by
    /// its input (`stem.json`, `.anm` or `.sh`).
    #[arg(required = true, value_name = "PATH")]
    pub paths: Vec<PathBuf>,
    /// Output file, or folder for several inputs (instead of the last PATH).
    #[arg(short, long, value_name = "OUT")]
    pub output: Option<PathBuf>,
    /// Output format: json, anm or shtools (default: from the output file's extension; json
    /// for a folder).
    #[arg(long, value_parser = parse_format)]
    pub to: Option<CoeffFormat>,
    /// Digits after the decimal point in anm output.
    #[arg(long, default_value_t = 10)]
    pub decimals: usize,
    /// Truncate to degree K on output.
    #[arg(long, value_name = "K")]
    pub degree: Option<usize>,
    /// Replace existing output files.
    #[arg(long)]
    pub force: bool,
    /// Coefficient reading flags.
    #[command(flatten)]
    pub read: ReadArgs,
}

/// The file extension written for a format.
fn extension(fmt: CoeffFormat) -> &'static str {
    match fmt {
        CoeffFormat::Json => "json",
        CoeffFormat::Anm => "anm",
        CoeffFormat::Shtools => "sh",
    }
}

/// Runs `shtool convert`.
pub fn run(args: ConvertArgs) -> Result<()> {
    let (inputs, output) = match &args.output {
        Some(o) => (&args.paths[..], o.clone()),
        None if args.paths.len() >= 2 => {
            let (last, first) = args.paths.split_last().expect("two paths");
            (first, last.clone())
        }
        None => {
            return Err(Usage(
                "convert needs an output: `shtool convert IN OUT`, or `-o FOLDER` for several inputs"
                    .into(),
            )
            .into());
        }
    };
    let files = expand_inputs(inputs)?;
    let folder = writes_folder(inputs, &files, &output);
    let fmt = match args.to {
        Some(f) => f,
        None if folder => CoeffFormat::Json,
        None => CoeffFormat::from_path(&output).ok_or_else(|| {
            BadInput(format!(
                "cannot tell the output format of {}: use a .json, .anm or .sh extension, or --to",
                output.display()
            ))
        })?,
    };
    let outs = outputs_for(inputs, &files, &output, extension(fmt), args.force)?;
    for (input, out) in files.iter().zip(&outs) {
        let mut f = args.read.read(input)?;
        if let Some(k) = args.degree {
            f.coeffs = f
                .coeffs
                .truncated(k)
                .with_context(|| format!("truncating {}", input.display()))?;
            f.meta.provenance.push(format!("truncated to degree {k}"));
        }
        let text = match fmt {
            CoeffFormat::Anm => f.to_anm(args.decimals),
            other => f.to_string(other)?,
        };
        crate::io::write_new(out, text.as_bytes(), args.force)
            .with_context(|| format!("cannot write {}", out.display()))?;
    }
    if outs.len() > 1 {
        eprintln!("{} files written to {}", outs.len(), output.display());
    }
    Ok(())
}
