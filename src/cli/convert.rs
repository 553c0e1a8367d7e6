//! `shtool convert`: between coefficient formats.

use super::common::{ReadArgs, parse_format};
use crate::io::CoeffFormat;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// Input coefficient file.
    pub input: PathBuf,
    /// Output file; the format comes from its extension unless --to is given.
    pub output: PathBuf,
    /// Output format: json, anm or shtools.
    #[arg(long, value_parser = parse_format)]
    pub to: Option<CoeffFormat>,
    /// Digits after the decimal point in anm output.
    #[arg(long, default_value_t = 10)]
    pub decimals: usize,
    /// Truncate to degree K on output.
    #[arg(long, value_name = "K")]
    pub degree: Option<usize>,
    /// Replace an existing output file.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub read: ReadArgs,
}

pub fn run(args: ConvertArgs) -> Result<()> {
    let mut f = args.read.read(&args.input)?;
    if let Some(k) = args.degree {
        f.coeffs = f.coeffs.truncated(k)?;
        f.meta.provenance.push(format!("truncated to degree {k}"));
    }
    let fmt = args
        .to
        .or_else(|| CoeffFormat::from_path(&args.output))
        .ok_or_else(|| {
            super::exit::BadInput(format!(
                "cannot tell the output format of {}: use a .json, .anm or .sh extension, or --to",
                args.output.display()
            ))
        })?;
    let text = match fmt {
        CoeffFormat::Anm => f.to_anm(args.decimals),
        other => f.to_string(other)?,
    };
    crate::io::write_new(&args.output, text.as_bytes(), args.force)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    Ok(())
}
