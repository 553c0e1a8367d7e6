//! `shtool fingerprint COEFFS… [--model independent|pca|copula] [--degree N] -o FP.json`

use super::population::{read_population, refuse_overwrite, stats_error};
use crate::stats::fingerprint::{BuildOptions, build};
use crate::stats::models::{MarginalKind, ModelKind, ModelOptions};
use crate::stats::normalise::PoseNormalisation;
use crate::stats::report::{SelectionReport, select_model};
use anyhow::{Context, Result};

use clap::Args;
use std::path::PathBuf;

/// `--pose`: how particles are turned before the statistics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PoseArg {
    /// Principal axes → x, y, z (long, intermediate, short), fixed signs.
    PrincipalAxes,
    /// Use the coefficients as given.
    None,
}

/// Build a statistical model ("fingerprint") of a particle population.
#[derive(Debug, Args)]
pub struct FingerprintArgs {
    /// Coefficient files (.json, .anm/.dat, .sh) or folders holding them.
    #[arg(required = true, num_args = 1..)]
    pub coeffs: Vec<PathBuf>,
    /// Statistical model of the normalised coefficients.
    #[arg(long, value_enum, default_value_t = ModelKind::Copula)]
    pub model: ModelKind,
    /// Marginal distribution of each coefficient for `--model independent`.
    #[arg(long, value_enum, default_value_t = MarginalKind::Empirical)]
    pub marginal: MarginalKind,
    /// Fraction of the variance kept by the principal components (pca, copula).
    #[arg(long, default_value_t = 0.99)]
    pub variance_fraction: f64,
    /// Copula: degrees from this one on get their power from the modelled ln S_n.
    #[arg(long, default_value_t = 5)]
    pub split_degree: usize,
    /// Copula: degrees below this are modelled coefficient by coefficient (phases kept); above,
    /// phases are isotropic.
    #[arg(long, default_value_t = 9)]
    pub phase_degree: usize,
    /// Copula: B_RANDOM,B_LONG,B_SHORT of the roughness envelope exp(β_r z_r + β_l u_x² + β_s u_z²)
    /// above --phase-degree (z_r a random degree-4 field; x, z the long and short axes; all
    /// standardised; 0,0,0: isotropic phases). Default: calibrated so that real particles with
    /// their roughness regenerated keep their mean sphericity, elongation and flatness.
    #[arg(
        long,
        allow_negative_numbers = true,
        value_delimiter = ',',
        num_args = 3
    )]
    pub envelope: Option<Vec<f64>>,
    /// Copula: draw the size independently of the shape (default: jointly, ln R_eq is a copula
    /// variable).
    #[arg(long)]
    pub independent_size: bool,
    /// Copula: do not model elongation and flatness as copula variables (default: they are,
    /// and each draw is stretched along its principal axes to the drawn ratios).
    #[arg(long)]
    pub no_axis_ratios: bool,
    /// Copula: do not model the roughness bands ln(Σ_band S_n / S_0) as copula variables
    /// (default: they are, and each draw's band is rescaled to the drawn total).
    #[arg(long)]
    pub no_band_variables: bool,
    /// Copula: check the calibrated envelope on 2000 certified draws of the model and correct
    /// β_random once so that their mean sphericity is the source's (off by default: it removes
    /// most of the remaining sphericity offset but raises the invalid-draw rate and the
    /// fingerprint's CPU time; docs/fingerprints.md §6.5).
    #[arg(long)]
    pub draw_check: bool,
    /// Drop the discarded variance instead of adding it back as diagonal noise (pca, copula).
    #[arg(long)]
    pub no_residual: bool,
    /// Truncate every particle to this degree (default: the smallest degree in the population;
    /// a population of mixed degrees is truncated to its common degree, with a note).
    #[arg(long)]
    pub degree: Option<usize>,
    /// Pose normalisation before the statistics.
    #[arg(long, value_enum, default_value_t = PoseArg::PrincipalAxes)]
    pub pose: PoseArg,
    /// Length unit of the coefficients, recorded with the size distribution (e.g. voxel, mm);
    /// default: the unit recorded in the first input file, if any.
    #[arg(long)]
    pub units: Option<String>,
    /// Also fit every model (independent, pca, copula), sample each and validate it against the
    /// population; print which fits best and where the others fail.
    #[arg(long)]
    pub report: bool,
    /// Samples per model for --report.
    #[arg(long, default_value_t = 500)]
    pub report_samples: usize,
    /// Seed of the --report samples.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the --report as JSON to this file.
    #[arg(long)]
    pub report_json: Option<PathBuf>,
    /// Output fingerprint (JSON).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Replace an existing output file.
    #[arg(long)]
    pub force: bool,
}

/// Run `shtool fingerprint`.
pub fn run(args: FingerprintArgs) -> Result<()> {
    if let Some(e) = &args.envelope
        && (e.len() != 3 || e.iter().any(|v| !v.is_finite()))
    {
        anyhow::bail!(super::exit::Usage(format!(
            "--envelope wants three finite numbers B_RANDOM,B_LONG,B_SHORT (for example 1,0,-0.2), got {e:?}"
        )));
    }
    refuse_overwrite(&args.output, args.force)?;
    if let Some(p) = &args.report_json {
        refuse_overwrite(p, args.force)?;
    }
    let pop = read_population(&args.coeffs, args.degree)?;
    let opts = BuildOptions {
        fit: ModelOptions {
            kind: args.model,
            marginal: args.marginal,
            variance_fraction: args.variance_fraction,
            residual: !args.no_residual,
            split_degree: args.split_degree,
            phase_degree: args.phase_degree,
            envelope: args.envelope.as_ref().map(|v| [v[0], v[1], v[2]]),
            joint_size: !args.independent_size,
            axis_ratios: !args.no_axis_ratios,
            band_variables: !args.no_band_variables,
            draw_check: args.draw_check,
            ..ModelOptions::default()
        },
        degree: args.degree,
        pose: match args.pose {
            PoseArg::PrincipalAxes => PoseNormalisation::PrincipalAxes,
            PoseArg::None => PoseNormalisation::None,
        },
        units: args.units.clone().or_else(|| pop.units.clone()),
        label: pop.label.clone(),
    };
    let fp = build(&pop.coeffs, &pop.names, &opts)
        .map_err(stats_error)
        .context("building the fingerprint")?;
    for n in &fp.notes {
        eprintln!("note: {n}");
    }
    crate::io::write_new(&args.output, fp.to_json().as_bytes(), args.force)?;
    let extra = match &fp.model {
        crate::stats::models::Model::Pca(m) => format!(
            ", {} components explaining {:.2} % of the variance",
            m.basis.components.len(),
            100.0 * m.basis.explained_fraction
        ),
        crate::stats::models::Model::Copula(m) => format!(
            ", {} variables: coefficients of degree < {}, ln S_n from degree {}{}{}{}; roughness envelope β_random = {:.3}, β_long = {:.3}, β_short = {:.3}{}{}",
            m.marginals.len(),
            m.phase_degree,
            m.split_degree,
            if m.axis_ratio_variables {
                ", ln elongation, ln flatness (each draw stretched to them)"
            } else {
                ""
            },
            if m.band_variables {
                let lows: Vec<usize> = m.bands().iter().map(|b| b.0).collect();
                let b: Vec<String> = crate::stats::descriptors::power_bands(m.degree)
                    .into_iter()
                    .filter(|b| lows.contains(&b.0))
                    .map(crate::stats::descriptors::band_name)
                    .collect();
                format!(", the bands {} (each drawn band rescaled to them)", b.join(", "))
            } else {
                String::new()
            },
            if m.size_variable { " and ln R_eq" } else { "" },
            m.envelope,
            m.envelope_axes[0],
            m.envelope_axes[1],
            m.calibration_shift
                .map(|s| format!(
                    " (regenerated particles: sphericity {:+.2} se, elongation {:+.2} se, flatness {:+.2} se)",
                    s[0], s[1], s[2]
                ))
                .unwrap_or_default(),
            m.draw_shift
                .map(|s| format!(
                    "; {} model draws: sphericity {:+.2} se with β_r as calibrated, {:+.2} se after the step on the draws",
                    crate::stats::models::copula::DRAW_CHECK,
                    s[0], s[1]
                ))
                .unwrap_or_default()
        ),
        _ => String::new(),
    };
    eprintln!(
        "fingerprint ({}{extra}) of {} particles of degree {} written to {}",
        fp.model.name(),
        fp.count,
        fp.degree,
        args.output.display()
    );
    if args.report {
        let rep = select_model(
            &pop.coeffs,
            &pop.names,
            &opts,
            args.report_samples,
            args.seed,
            0.01,
            200,
        )
        .map_err(stats_error)
        .context("model-selection report")?;
        print_report(&rep);
        if let Some(p) = &args.report_json {
            crate::io::write_new(
                p,
                serde_json::to_string_pretty(&rep)?.as_bytes(),
                args.force,
            )?;
        }
    }
    Ok(())
}

fn print_report(rep: &SelectionReport) {
    println!(
        "Model selection: {} particles of degree {}; each model fitted, sampled and compared with the population (KS per descriptor, energy test on all; α = {})",
        rep.population, rep.degree, rep.alpha
    );
    println!(
        "{:<24} {:>8} {:>10} {:>12} {:>10} {:>9}  verdict",
        "model", "samples", "invalid %", "worst KS p", "energy p", "failing"
    );
    for r in &rep.results {
        let worst = r
            .validation
            .descriptors
            .iter()
            .min_by(|a, b| a.p_value.total_cmp(&b.p_value));
        println!(
            "{:<24} {:>8} {:>10.2} {:>12} {:>10.3} {:>9}  {}",
            r.model,
            r.samples,
            100.0 * r.invalid_rate,
            worst
                .map(|w| format!("{:.1e} {}", w.p_value, short(&w.descriptor)))
                .unwrap_or_default(),
            r.validation.energy.p_value,
            r.failures.len(),
            r.verdict
        );
        for f in &r.failures {
            println!("    {f}");
        }
        if !r.reason.is_empty() {
            println!("    why: {}", r.reason);
        }
    }
    println!("best: {}; {}", rep.best, rep.advice);
}

fn short(d: &str) -> &str {
    match d {
        "equivalent_radius" => "size",
        "elongation" => "elong",
        "flatness" => "flat",
        "sphericity" => "sph",
        d => d.strip_prefix("power_").unwrap_or(d),
    }
}
