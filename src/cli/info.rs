//! `shtool info`: what a coefficient file holds.

use super::common::ReadArgs;
use crate::math::sht::{ShtOptions, ShtPlan};
use anyhow::Result;
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `shtool info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// Coefficient files (.json, .anm/.dat, .sh) or folders of them.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Coefficient reading flags.
    #[command(flatten)]
    pub read: ReadArgs,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Info {
    file: String,
    degree: usize,
    normalization: &'static str,
    cs_phase: &'static str,
    centre: [f64; 3],
    units: Option<String>,
    mean_radius: f64,
    r_min: f64,
    r_max: f64,
    r_sampling: String,
    power_per_degree: Vec<f64>,
}

/// Runs `shtool info`.
pub fn run(args: InfoArgs) -> Result<()> {
    let files = super::common::expand_inputs(&args.inputs)?;
    let mut all = Vec::new();
    for path in &files {
        let f = args.read.read(path)?;
        let c = &f.coeffs;
        let l = c.degree();
        // r sampled on a grid 4× finer than the expansion's own (band limit 4N).
        let plan = ShtPlan::with_options(
            l,
            ShtOptions {
                grid_band_limit: Some((4 * l).max(8)),
                threads: 1,
            },
        )?;
        let g = plan.synthesis(c)?;
        let info = Info {
            file: path.display().to_string(),
            degree: l,
            normalization: "real orthonormal (internal)",
            cs_phase: "excluded",
            centre: f.meta.centre,
            units: f.meta.units.clone(),
            mean_radius: c.mean(),
            r_min: g.min(),
            r_max: g.max(),
            r_sampling: format!("Gauss-Legendre grid {}x{}", g.nlat(), g.nlon()),
            power_per_degree: c.power_per_degree(),
        };
        if !args.json {
            println!("{}", info.file);
            println!("  degree            {}", info.degree);
            println!(
                "  convention        {} , Condon-Shortley phase {}",
                info.normalization, info.cs_phase
            );
            println!(
                "  centre            {:?}{}",
                info.centre,
                info.units
                    .as_deref()
                    .map(|u| format!(" {u}"))
                    .unwrap_or_default()
            );
            println!("  mean radius       {:.6}", info.mean_radius);
            println!(
                "  r min / max       {:.6} / {:.6}  ({})",
                info.r_min, info.r_max, info.r_sampling
            );
            println!("  power per degree  n: S_n = sum_m (a^2 + b^2)");
            for (n, p) in info.power_per_degree.iter().enumerate() {
                println!("    {n:4}  {p:.6e}");
            }
        }
        all.push(info);
    }
    if args.json {
        if all.len() == 1 {
            super::common::print_json(&all[0])?
        } else {
            super::common::print_json(&all)?
        }
    }
    Ok(())
}
