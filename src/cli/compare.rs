//! `shtool compare-populations A… --against B… [--json] [--plot compare.svg|png] [--permutations P]`

use super::population::{read_population, refuse_overwrite, stats_error};
use crate::plot::hist::{HistPanel, histograms_svg};
use crate::stats::compare::{compare, describe_population};
use crate::stats::validate::validate;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

/// Compare the descriptor distributions of two populations (two-sample Kolmogorov–Smirnov).
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// First population: coefficient files or folders.
    #[arg(required = true, num_args = 1..)]
    pub a: Vec<PathBuf>,
    /// Second population: coefficient files or folders.
    #[arg(long, required = true, num_args = 1..)]
    pub against: Vec<PathBuf>,
    /// Truncate both populations to this degree first (e.g. the degree of a fingerprint, to
    /// compare its samples with the source at the same resolution).
    #[arg(long)]
    pub degree: Option<usize>,
    /// Print the table as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write side-by-side histograms to this file (.svg or .png by the name).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Significance level of the pass/fail column.
    #[arg(long, default_value_t = 0.01)]
    pub alpha: f64,
    /// Permutations of the energy test and of the perfect-model reference.
    #[arg(long, default_value_t = 500)]
    pub permutations: usize,
    /// Seed of the permutations.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Replace an existing plot file.
    #[arg(long)]
    pub force: bool,
}

/// Run `shtool compare-populations`.
pub fn run(args: CompareArgs) -> Result<()> {
    if let Some(p) = &args.plot {
        crate::plot::PlotFormat::from_path(p)?;
        refuse_overwrite(p, args.force)?;
    }
    let mut pa = read_population(&args.a, args.degree).context("population A")?;
    let mut pb = read_population(&args.against, args.degree).context("population B (--against)")?;
    if let Some(d) = args.degree {
        for (p, which) in [(&mut pa, "A"), (&mut pb, "B (--against)")] {
            for (c, name) in p.coeffs.iter_mut().zip(&p.names) {
                *c = c.truncated(d.min(c.degree())).with_context(|| {
                    format!("population {which}: truncating {name} to degree {d}")
                })?;
            }
        }
    }
    let da = describe_population(&pa.coeffs, &pa.names)
        .map_err(stats_error)
        .context("population A")?;
    let db = describe_population(&pb.coeffs, &pb.names)
        .map_err(stats_error)
        .context("population B (--against)")?;
    let rows = compare(&da, &db).map_err(stats_error)?;
    let val = validate(&da, &db, args.permutations, args.seed).map_err(stats_error)?;
    let check = |name: &str| val.descriptors.iter().find(|c| c.descriptor == name);
    if args.json {
        let doc = serde_json::json!({
            "a": {"label": pa.label, "count": pa.coeffs.len()},
            "b": {"label": pb.label, "count": pb.coeffs.len()},
            "test": "two-sample Kolmogorov-Smirnov, two-sided (statrs)",
            "alpha": args.alpha,
            "rows": rows,
            "calibrated": val,
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!(
            "A: {} ({} particles)   B: {} ({} particles)",
            pa.label,
            pa.coeffs.len(),
            pb.label,
            pb.coeffs.len()
        );
        println!(
            "{:<20} {:>12} {:>12} {:>10} {:>10} {:>8} {:>8} {:>8} {:>10}  at α={}",
            "descriptor",
            "mean A",
            "mean B",
            "sd A",
            "sd B",
            "Δmean/se",
            "KS D",
            "D ideal",
            "p",
            args.alpha
        );
        for r in &rows {
            let c = check(&r.descriptor);
            println!(
                "{:<20} {:>12.5} {:>12.5} {:>10.5} {:>10.5} {:>8} {:>8.4} {:>8} {:>10.3e}  {}",
                r.descriptor,
                r.mean_a,
                r.mean_b,
                r.sd_a,
                r.sd_b,
                c.map(|c| format!("{:+.2}", c.mean_offset_se))
                    .unwrap_or_else(|| "-".into()),
                r.ks_statistic,
                c.map(|c| format!("{:.4}", c.perfect_model_d))
                    .unwrap_or_else(|| "-".into()),
                r.p_value,
                if r.p_value >= args.alpha {
                    "same"
                } else {
                    "DIFFERENT"
                }
            );
        }
        let e = &val.energy;
        println!(
            "energy test on {} descriptors (standardised): E = {:.4}, perfect model ≈ {:.4}, permutation p = {:.3} ({} permutations)  {}",
            e.descriptors.len(),
            e.statistic,
            e.perfect_model_statistic,
            e.p_value,
            e.permutations,
            if e.p_value >= args.alpha {
                "same"
            } else {
                "DIFFERENT"
            }
        );
        println!(
            "Δmean/se: (mean A − mean B) in standard errors of B's mean; D ideal: median KS D of random splits of A ∪ B into the same sizes (what a perfect model shows)"
        );
    }
    if let Some(p) = &args.plot {
        let panels: Vec<HistPanel> = rows
            .iter()
            .map(|r| HistPanel {
                title: if r.descriptor.starts_with("power_n") {
                    format!("{} (log10 of S/S0)", r.descriptor)
                } else {
                    r.descriptor.clone()
                },
                note: format!("KS D = {:.3}, p = {:.2e}", r.ks_statistic, r.p_value),
                a: da.get(&r.descriptor).unwrap_or(&[]).to_vec(),
                b: db.get(&r.descriptor).unwrap_or(&[]).to_vec(),
            })
            .collect();
        let svg = histograms_svg(
            "Descriptor distributions (density)",
            &format!("A: {} (n = {})", pa.label, pa.coeffs.len()),
            &format!("B: {} (n = {})", pb.label, pb.coeffs.len()),
            &panels,
            3,
        );
        super::shape_common::write_plot(p, &svg, args.force)?;
        eprintln!("plot written to {}", p.display());
    }
    Ok(())
}
