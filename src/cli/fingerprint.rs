//! `shtool fingerprint COEFFS… [--model independent|pca|copula] [--degree N] -o FP.json`

use super::population::{read_population, refuse_overwrite, stats_error};
use crate::stats::fingerprint::{BuildOptions, build};
use crate::stats::models::{FitOptions, MarginalKind, ModelKind};
use crate::stats::normalise::PoseNormalisation;
use anyhow::{Context, Result};

use clap::Args;
use std::path::PathBuf;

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
    /// Output fingerprint (JSON).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Replace an existing output file.
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: FingerprintArgs) -> Result<()> {
    refuse_overwrite(&args.output, args.force)?;
    let pop = read_population(&args.coeffs, args.degree)?;
    let opts = BuildOptions {
        fit: FitOptions {
            kind: args.model,
            marginal: args.marginal,
            variance_fraction: args.variance_fraction,
            residual: !args.no_residual,
            split_degree: args.split_degree,
            phase_degree: args.phase_degree,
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
        crate::stats::models::Model::Pca { basis } => format!(
            ", {} components explaining {:.2} % of the variance",
            basis.components.len(),
            100.0 * basis.explained_fraction
        ),
        crate::stats::models::Model::Copula {
            split_degree,
            phase_degree,
            marginals,
            ..
        } => format!(
            ", {} variables: coefficients of degree < {phase_degree} and ln S_n from degree {split_degree}",
            marginals.len()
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
    Ok(())
}
