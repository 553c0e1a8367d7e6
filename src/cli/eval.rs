//! `shtool eval`: r and its gradient at given directions.

use super::common::ReadArgs;
use crate::io::directions::read_directions_csv;
use crate::math::PointEvaluator;
use crate::math::eval::RGrad;
use anyhow::{Context, Result};
use clap::Args;
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Coefficient file.
    pub input: PathBuf,
    /// CSV with a header naming `theta` and `phi` (radians; θ from +z, φ from +x).
    #[arg(long, value_name = "DIRS.csv")]
    pub directions: PathBuf,
    /// Truncate the expansion at degree K first.
    #[arg(long, value_name = "K")]
    pub degree: Option<usize>,
    /// Output CSV (`theta,phi,r,dr_dtheta,dr_dphi`); stdout if omitted.
    #[arg(short, long, value_name = "OUT.csv")]
    pub output: Option<PathBuf>,
    /// Replace an existing output file.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub read: ReadArgs,
}

pub fn run(args: EvalArgs) -> Result<()> {
    let f = args.read.read(&args.input)?;
    let c = match args.degree {
        Some(k) => f.coeffs.truncated(k)?,
        None => f.coeffs,
    };
    let dirs =
        read_directions_csv(&args.directions).with_context(|| "cannot read the directions")?;
    let ev = PointEvaluator::new(&c);
    let mut out = vec![RGrad::default(); dirs.len()];
    ev.eval_grad_batch(&dirs, &mut out);
    let mut s = String::with_capacity(dirs.len() * 80 + 40);
    s.push_str("theta,phi,r,dr_dtheta,dr_dphi\n");
    for (d, g) in dirs.iter().zip(&out) {
        let _ = writeln!(
            s,
            "{:?},{:?},{:?},{:?},{:?}",
            d.0, d.1, g.r, g.dr_dtheta, g.dr_dphi
        );
    }
    match &args.output {
        Some(p) => crate::io::write_new(p, s.as_bytes(), args.force)?,
        None => print!("{s}"),
    }
    Ok(())
}
