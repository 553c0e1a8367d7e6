//! `shtool fit INPUT…`: fit SH coefficients to scans (meshes or point clouds).

use crate::api::fit_file;
use crate::cli::exit::{FAILURE, Failures, Usage, code_of, message, option_error};
use crate::fit::{FitError, FitMethod, FitOptions, FitOutput};
use crate::io::FormatError;
use crate::io::{CoeffFile, CoeffFormat, coeff_file::CoeffMeta};
use anyhow::{Context, Result};
use rayon::prelude::*;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// `--method` of `shtool fit`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum MethodArg {
    /// Ray casting to a Gauss–Legendre grid + quadrature (meshes).
    Quadrature,
    /// Least squares on vertices/points (point clouds, partial scans).
    Lsq,
}

/// Fit spherical-harmonic coefficients to meshes (PLY, STL, OBJ) or point clouds (PLY without
/// faces, XYZ, CSV).
#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Input files or directories (directories: every .ply/.stl/.obj/.xyz/.csv inside).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Degree N of the fit.
    #[arg(long, short = 'N', default_value_t = 20)]
    pub degree: usize,
    /// Fit method; default: quadrature for meshes, lsq for point clouds.
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// Rotate to the principal axes of inertia first (recorded in the output).
    #[arg(long)]
    pub align: bool,
    /// Keep only the largest connected component (drops stray fragments).
    #[arg(long)]
    pub largest_component: bool,
    /// Fail instead of warning when the input is not star-shaped from its centre.
    #[arg(long)]
    pub strict: bool,
    /// Multiply input coordinates by S (e.g. 0.001 for mm → m).
    #[arg(long, default_value_t = 1.0)]
    pub scale: f64,
    /// Length unit of the output (recorded only; lengths stay in the input's units × scale).
    #[arg(long)]
    pub units: Option<String>,
    /// Output file (.json, .anm or .sh) for a single input; default: JSON on stdout.
    #[arg(short = 'o', long, conflicts_with = "out_dir")]
    pub output: Option<PathBuf>,
    /// Output directory for many inputs: DIR/STEM.json.
    #[arg(long)]
    pub out_dir: Option<PathBuf>,
    /// Write the fit report (JSON) here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Plot the fit errors of the report against degree (.svg or .png by the name; one input).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Degrees of the report table.
    #[arg(long, value_delimiter = ',', default_value = "5,10,20,30,40")]
    pub report_degrees: Vec<usize>,
    /// Quadrature grid band limit as a multiple of the degree (anti-aliasing).
    #[arg(long, default_value_t = 2.0)]
    pub oversampling: f64,
    /// Share of ray directions with more than one crossing (or none) tolerated before warning.
    #[arg(long, default_value_t = 0.01)]
    pub star_threshold: f64,
    /// Least squares: Tikhonov weight λ on Σ (n(n+1))² c².
    #[arg(long, default_value_t = 1e-9)]
    pub tikhonov: f64,
    /// Least squares: down-weight outlying points (Huber IRLS, 5 re-fits).
    #[arg(long)]
    pub robust: bool,
    /// Least squares: choose the degree (≤ --degree, among the report degrees) by the error on
    /// held-out points.
    #[arg(long)]
    pub select_degree: bool,
    /// Fit about this point (X,Y,Z in input units × scale) instead of the volume centroid.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub centre: Option<Vec<f64>>,
    /// Replace existing output files.
    #[arg(long)]
    pub force: bool,
    /// Worker threads (default: all cores).
    #[arg(long, short = 'j')]
    pub jobs: Option<usize>,
}

const EXTS: &[&str] = &["ply", "stl", "obj", "xyz", "csv", "pts"];

fn expand(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let keep = |q: &Path| {
        q.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| EXTS.contains(&e.to_ascii_lowercase().as_str()))
    };
    super::common::expand_dirs(inputs, keep, &EXTS.join("/"))
}

fn write_new(path: &Path, text: &str, force: bool) -> Result<()> {
    Ok(crate::io::write_new(path, text.as_bytes(), force)?)
}

/// The coefficient file of a fit: the centre, units and principal-axis rotation go into the
/// metadata, the fit's facts into the provenance lines (details are in `--report`).
pub fn coeff_file(out: &FitOutput) -> CoeffFile {
    let m = &out.meta;
    let mut prov = vec![format!(
        "shtool fit {}: method {:?}, degree {}{}, centre {:?} ({:?}), scale {}",
        m.source,
        m.method,
        m.degree,
        m.grid_band_limit
            .map(|g| format!(", Gauss-Legendre grid band limit {g}"))
            .unwrap_or_default(),
        m.centre,
        m.centre_kind,
        m.scale
    )];
    prov.push(format!(
        "radial residual at input vertices: rms {:.6e}, max {:.6e} ({} points); SH volume {:.9e}",
        m.residuals.rms, m.residuals.max, m.residuals.count, m.volume_sh
    ));
    if let Some(st) = &m.star {
        prov.push(format!(
            "star-shapedness: {:.4} % of directions cross more than once (max {}), {:.4} % hit nothing ({} rays)",
            100.0 * st.multi_crossing_fraction,
            st.max_crossings,
            100.0 * st.no_hit_fraction,
            st.rays
        ));
    }
    if let Some(a) = &m.alignment {
        prov.push(format!(
            "aligned to principal axes ({} inertia, moments {:?}): {}",
            a.source, a.moments, a.convention
        ));
    }
    prov.extend(m.warnings.iter().map(|w| format!("warning: {w}")));
    CoeffFile {
        coeffs: out.coeffs.clone(),
        meta: CoeffMeta {
            centre: m.centre,
            units: m.units.clone(),
            provenance: prov,
            rotation: m.alignment.as_ref().map(|a| a.rotation),
        },
    }
}

/// The coefficient format of an output file, by its extension (an unknown one is a usage error,
/// not silently JSON).
fn output_format(path: &Path) -> Result<CoeffFormat> {
    CoeffFormat::from_path(path).ok_or_else(|| {
        Usage(format!(
            "{}: unknown coefficient file extension; use .json, .anm (or .dat) or .sh",
            path.display()
        ))
        .into()
    })
}

fn encode(path: &Path, out: &FitOutput) -> Result<String> {
    let f = coeff_file(out);
    let fmt = output_format(path)?;
    Ok(f.to_string(fmt)?)
}

/// Human-readable summary on stderr.
fn summary(out: &FitOutput) -> String {
    use std::fmt::Write as _;
    let m = &out.meta;
    let mut s = format!(
        "{}: degree {} ({:?}), radial residual rms {:.4e}, median |e| {:.4e}, max {:.4e}, SH volume {:.6e}, {:.3} s\n",
        m.source,
        m.degree,
        m.method,
        m.residuals.rms,
        m.residuals.median_abs,
        m.residuals.max,
        m.volume_sh,
        m.seconds
    );
    if let Some(st) = &m.star {
        let _ = writeln!(
            s,
            "  star-shapedness: {:.2} % multi-crossing (max {}), {:.2} % no hit, {} rays",
            100.0 * st.multi_crossing_fraction,
            st.max_crossings,
            100.0 * st.no_hit_fraction,
            st.rays
        );
    }
    for w in &m.warnings {
        let _ = writeln!(s, "  warning: {w}");
    }
    if let Some(r) = &out.report {
        let _ = writeln!(
            s,
            "  {:>3} {:>9} {:>11} {:>11} {:>11} {:>11} {:>10}",
            "N", "fit s", "rms radial", "max radial", "sym. dist", "Hausdorff", "dV/V"
        );
        for row in &r.rows {
            let o = |x: Option<f64>| x.map(|v| format!("{v:.3e}")).unwrap_or_else(|| "-".into());
            let _ = writeln!(
                s,
                "  {:>3} {:>9.4} {:>11.3e} {:>11.3e} {:>11} {:>11} {:>10}",
                row.degree,
                row.fit_seconds,
                row.rms_radial,
                row.max_radial,
                o(row.symmetric_mean_distance),
                o(row.hausdorff),
                o(row.volume_rel_error)
            );
        }
    }
    s
}

/// Runs `shtool fit`.
pub fn run(a: FitArgs) -> Result<()> {
    if let Some(c) = &a.centre
        && c.len() != 3
    {
        return Err(Usage(format!(
            "--centre takes three numbers X,Y,Z, got {}",
            c.len()
        ))
        .into());
    }
    if let Some(o) = &a.output {
        output_format(o)?;
    }
    let files = expand(&a.inputs)?;
    if files.len() > 1 && a.output.is_some() {
        return Err(Usage(format!(
            "-o takes one input; for {} inputs use --out-dir DIR",
            files.len()
        ))
        .into());
    }
    if let Some(d) = &a.out_dir {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    let opts = FitOptions {
        degree: a.degree,
        method: a.method.map(|m| match m {
            MethodArg::Quadrature => FitMethod::Quadrature,
            MethodArg::Lsq => FitMethod::Lsq,
        }),
        align: a.align,
        largest_component: a.largest_component,
        strict: a.strict,
        scale: a.scale,
        units: a.units.clone(),
        oversampling: a.oversampling,
        star_threshold: a.star_threshold,
        report_degrees: if a.report.is_some() || a.plot.is_some() {
            a.report_degrees.clone()
        } else {
            Vec::new()
        },
        tikhonov: a.tikhonov,
        centre: a.centre.as_ref().map(|c| [c[0], c[1], c[2]]),
        robust_iters: if a.robust { 5 } else { 0 },
        select_degrees: a.select_degree.then(|| {
            let mut v: Vec<usize> = a
                .report_degrees
                .iter()
                .copied()
                .filter(|&k| k <= a.degree)
                .collect();
            if !v.contains(&a.degree) {
                v.push(a.degree);
            }
            v
        }),
    };
    opts.validate().map_err(|e| {
        option_error(
            e,
            &[
                ("robust_iters", "--robust"),
                ("select_degrees", "--report-degrees"),
            ],
        )
    })?;
    // Refuse to start if an output exists (never overwrite silently).
    let out_path = |f: &Path| -> Option<PathBuf> {
        a.output.clone().or_else(|| {
            a.out_dir.as_ref().map(|d| {
                d.join(format!(
                    "{}.json",
                    f.file_stem().and_then(|s| s.to_str()).unwrap_or("fit")
                ))
            })
        })
    };
    let mut seen = std::collections::HashMap::new();
    for f in &files {
        if let Some(p) = out_path(f)
            && let Some(prev) = seen.insert(p.clone(), f.clone())
        {
            return Err(Usage(format!(
                "{} and {} would both be written to {}: fit them into different --out-dir directories",
                prev.display(),
                f.display(),
                p.display()
            ))
            .into());
        }
    }
    if !a.force {
        for f in &files {
            if let Some(p) = out_path(f)
                && p.exists()
            {
                return Err(FormatError::WouldOverwrite { path: p }.into());
            }
        }
        for r in a.report.iter().chain(&a.plot) {
            if r.exists() {
                return Err(FormatError::WouldOverwrite { path: r.clone() }.into());
            }
        }
    }
    if let Some(p) = &a.plot {
        crate::plot::PlotFormat::from_path(p)?;
        if files.len() != 1 {
            return Err(Usage(format!(
                "--plot takes exactly one input ({} given)",
                files.len()
            ))
            .into());
        }
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.jobs.unwrap_or(0))
        .build()?;
    let bar = (files.len() > 1 && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(files.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {elapsed} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let results: Vec<(PathBuf, Result<FitOutput, FitError>)> = pool.install(|| {
        files
            .par_iter()
            .map(|f| {
                let r = fit_file(f, &opts);
                if let Some(b) = &bar {
                    b.inc(1);
                }
                (f.clone(), r)
            })
            .collect()
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let mut classes = Vec::new();
    let mut reports = Vec::new();
    for (f, r) in results {
        match r {
            Ok(out) => {
                eprint!("{}", summary(&out));
                match out_path(&f) {
                    Some(p) => write_new(&p, &encode(&p, &out)?, a.force)?,
                    None => {
                        use std::io::Write as _;
                        let mut so = std::io::stdout().lock();
                        so.write_all(coeff_file(&out).to_json().as_bytes())
                            .and_then(|_| so.flush())
                            .context("writing the coefficients to stdout")?;
                    }
                }
                if let Some(r) = out.report {
                    reports.push(r);
                }
            }
            Err(e) => {
                classes.push(code_of(&e).unwrap_or(FAILURE));
                let e = anyhow::Error::from(e).context(f.display().to_string());
                eprintln!("error: {}", message(&e));
            }
        }
    }
    if let (Some(pp), [r]) = (&a.plot, reports.as_slice()) {
        super::shape_common::write_plot(pp, &fit_error_figure(r).to_svg(), a.force)?;
    }
    if let Some(rp) = &a.report {
        let text = if files.len() == 1 && reports.len() == 1 {
            serde_json::to_string_pretty(&reports[0])?
        } else {
            serde_json::to_string_pretty(&reports)?
        };
        write_new(rp, &text, a.force)?;
    }
    if !classes.is_empty() {
        return Err(Failures::new(&classes, files.len()).into());
    }
    Ok(())
}

/// The fit errors of a report against degree, on a log scale (log10 of the error, in the
/// particle's length unit).
fn fit_error_figure(r: &crate::fit::report::FitReport) -> crate::plot::Figure {
    use crate::plot::{Figure, Panel, Series};
    let unit = r.units.clone().unwrap_or_else(|| "length unit".into());
    let series =
        |label: &str, color: &str, get: &dyn Fn(&crate::fit::report::DegreeRow) -> Option<f64>| {
            let pts: Vec<(f64, f64)> = r
                .rows
                .iter()
                .filter_map(|row| {
                    get(row)
                        .filter(|v| *v > 0.0 && v.is_finite())
                        .map(|v| (row.degree as f64, v.log10()))
                })
                .collect();
            Series::new(label, pts, color)
        };
    let mut errors = vec![
        series("rms radial error", "#1f77b4", &|row| Some(row.rms_radial)),
        series("max radial error", "#d62728", &|row| Some(row.max_radial)),
        series("mean distance SH → mesh", "#2ca02c", &|row| {
            row.mean_sh_to_mesh
        }),
        series("Hausdorff distance", "#9467bd", &|row| row.hausdorff),
    ];
    errors.retain(|s| !s.points.is_empty());
    for s in errors.iter_mut().skip(1) {
        s.dashed = true;
    }
    Figure {
        title: format!(
            "Fit error against degree: {} ({})",
            super::shape_common::short_name(Path::new(&r.source)),
            r.method
        ),
        x_label: "degree N of the fit".into(),
        panels: vec![Panel {
            title: Some(format!(
                "errors in {unit} (equivalent-sphere radius {:.4})",
                r.equivalent_radius
            )),
            y_label: format!("log10 of the error ({unit})"),
            series: errors,
            ..Default::default()
        }],
        width: 900.0,
        panel_height: 360.0,
        x_reversed: false,
    }
}
