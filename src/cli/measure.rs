//! `shtool measure COEFFS… [--degree K] [--json]`: volume, area, centroid, inertia, principal
//! moments and axes, r min/max, equivalent diameter, length/width/thickness, sphericity and the
//! Gauss–Bonnet check of each particle, at degree K (default: the file's degree).

use super::common::expand_inputs;
use super::exit::option_error;
use super::shape_common::{
    emit, json_one_or_many, load_particle, par_files, report_failures, short_name,
};
use crate::shape::{MeasureOptions, measure};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `shtool measure`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Coefficient files (json, anm/dat, shtools) or folders of them.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Measure the expansion truncated at this degree (default: each file's degree).
    #[arg(long)]
    pub degree: Option<usize>,
    /// Read only degrees ≤ K (for files whose top terms are NaN).
    #[arg(long)]
    pub max_degree: Option<usize>,
    /// JSON output (one object for one file, an array for several).
    #[arg(long)]
    pub json: bool,
    /// Relative convergence of the area between successive quadrature grids.
    #[arg(long, default_value_t = 1e-7)]
    pub area_tol: f64,
    /// Also integrate ∫K dA by adaptive quadrature to 1e-6 (absolute, estimated) — the
    /// Gauss–Bonnet check; about 1 s for a rough degree-30 particle. Without it ∫K dA is left
    /// out (shown as "-").
    #[arg(long)]
    pub gauss_bonnet: bool,
    /// Skip length/width/thickness (faster).
    #[arg(long)]
    pub no_dimensions: bool,
    /// Relative convergence of ∫H dA between successive quadrature grids.
    #[arg(long, default_value_t = 1e-5)]
    pub mean_curvature_tol: f64,
    /// Write to this file instead of stdout.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Overwrite an existing output file.
    #[arg(long)]
    pub force: bool,
}

/// Runs `shtool measure`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let opts = MeasureOptions {
        area_rel_tol: args.area_tol,
        mean_curvature_rel_tol: args.mean_curvature_tol,
        curvature_abs_tol: args.gauss_bonnet.then_some(1e-6),
        dimensions: !args.no_dimensions,
        ..Default::default()
    };
    opts.validate().map_err(|e| {
        option_error(
            e,
            &[
                ("area_rel_tol", "--area-tol"),
                ("mean_curvature_rel_tol", "--mean-curvature-tol"),
            ],
        )
    })?;
    let files = expand_inputs(&args.files)?;
    let results = par_files(&files, "measure", |path| {
        let p = load_particle(path, args.max_degree)?;
        if let Some(k) = args.degree
            && k > p.degree()
        {
            anyhow::bail!(
                "--degree {k} is above the degree {} of the file",
                p.degree()
            );
        }
        Ok(measure(&p, args.degree, &opts)?)
    });
    let ok: Vec<(PathBuf, &crate::shape::Measures)> = files
        .iter()
        .zip(&results)
        .filter_map(|(f, r)| r.as_ref().ok().map(|m| (f.clone(), m)))
        .collect();
    let text = if args.json {
        let items = ok
            .iter()
            .map(|(f, m)| {
                let mut v = serde_json::to_value(m).unwrap_or_default();
                if let serde_json::Value::Object(o) = &mut v {
                    o.insert("file".into(), f.display().to_string().into());
                }
                v
            })
            .collect();
        json_one_or_many(items)
    } else {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<28} {:>4} {:>14} {:>14} {:>10} {:>10} {:>10} {:>10} {:>9} {:>8} {:>12}",
            "file",
            "K",
            "volume",
            "area",
            "d_eq",
            "length",
            "width",
            "thickness",
            "LWT err.",
            "spher.",
            "∫KdA/4π−1"
        );
        for (f, m) in &ok {
            let _ = writeln!(
                s,
                "{:<28} {:>4} {:>14.6} {:>14.6} {:>10.5} {:>10.5} {:>10.5} {:>10.5} {:>9} {:>8.5} {:>12}",
                short_name(f),
                m.degree,
                m.volume,
                m.area,
                m.equivalent_diameter,
                m.length,
                m.width,
                m.thickness,
                m.dimensions_convergence
                    .map(|d| format!("{d:.1e}"))
                    .unwrap_or_else(|| "-".into()),
                m.sphericity,
                m.gauss_curvature_integral
                    .map(|g| format!("{:.2e}", g / (4.0 * std::f64::consts::PI) - 1.0))
                    .unwrap_or_else(|| "-".into())
            );
        }
        s
    };
    if !ok.is_empty() {
        emit(args.output.as_deref(), &text, args.force)?;
    }
    report_failures(&results, &files)
}
