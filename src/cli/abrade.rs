//! `shtool abrade-curve COEFFS… [--k VALUE] [--json | -o curve.csv] [--plot curve.svg|png]`:
//! the abrasion sequence of Eq. 12 (certified nested scale factors s_K) and, for every degree K
//! from N down to 0, V_K, A_K, their relative changes (Sec. 5), mass fraction, volume lost and
//! (with the wear coefficient k of Eq. 13) the travel distance.

use super::common::expand_inputs;
use super::exit::{Usage, option_error};
use super::shape_common::{emit, json_one_or_many, par_files, report_failures, short_name};
use crate::io::{CoeffFile, ReadOptions};
use crate::plot::{Figure, Panel, Series};
use crate::shape::Particle;
use crate::shape::abrasion::{AbrasionCurve, AbrasionOptions, abrasion_curve};
use crate::shape::options::check_wear_coefficient;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Options of `shtool abrade-curve`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Coefficient files (json, anm/dat, shtools) or folders of them.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Wear coefficient k of M = M0 exp(−k x) (Eq. 13), in 1/(length unit of x): adds the
    /// travel distance x = −ln(M/M0)/k at which each degree is reached.
    #[arg(long)]
    pub k: Option<f64>,
    /// Read only degrees ≤ K (for files whose top terms are NaN).
    #[arg(long)]
    pub max_degree: Option<usize>,
    /// JSON output `{"rows": […]}` (an array of `{"file", "rows"}` for several files).
    #[arg(long, conflicts_with = "output")]
    pub json: bool,
    /// CSV output file (a `file` column is added for several inputs).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Plot V_K, A_K and their relative changes against K (.svg or .png by the name; one input
    /// file).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Relative convergence of every A_K between successive quadrature grids.
    #[arg(long, default_value_t = 1e-5)]
    pub area_tol: f64,
    /// Relative tightness of each certified u_i.
    #[arg(long, default_value_t = 2e-6)]
    pub tol: f64,
    /// Overwrite an existing output file.
    #[arg(long)]
    pub force: bool,
}

/// The curves as CSV; `many`: a `file` column (several input files).
fn csv_text(curves: &[(&PathBuf, &AbrasionCurve)], with_distance: bool, many: bool) -> String {
    let mut s = String::new();
    if many {
        s.push_str("file,");
    }
    s.push_str(
        "degree,scale,volume,area,rel_volume_change,rel_area_change,mass_fraction,volume_lost",
    );
    if with_distance {
        s.push_str(",distance");
    }
    s.push('\n');
    let opt = |v: Option<f64>| v.map(|x| format!("{x:.12e}")).unwrap_or_default();
    for (f, c) in curves {
        for r in &c.rows {
            if many {
                let _ = write!(s, "{},", short_name(f));
            }
            let _ = write!(
                s,
                "{},{:.17e},{:.12e},{:.12e},{},{},{:.12e},{:.12e}",
                r.degree,
                r.scale,
                r.volume,
                r.area,
                opt(r.rel_volume_change),
                opt(r.rel_area_change),
                r.mass_fraction,
                r.volume_lost
            );
            if with_distance {
                let _ = write!(s, ",{}", opt(r.distance));
            }
            s.push('\n');
        }
    }
    s
}

/// The abrasion plot (two panels, as the paper's Figs. 10–11).
pub fn abrasion_figure(name: &str, unit: &str, c: &AbrasionCurve) -> Figure {
    let v: Vec<(f64, f64)> = c.rows.iter().map(|r| (r.degree as f64, r.volume)).collect();
    let a: Vec<(f64, f64)> = c.rows.iter().map(|r| (r.degree as f64, r.area)).collect();
    let vr: Vec<(f64, f64)> = c
        .rows
        .iter()
        .filter_map(|r| r.rel_volume_change.map(|x| (r.degree as f64, 100.0 * x)))
        .collect();
    let ar: Vec<(f64, f64)> = c
        .rows
        .iter()
        .filter_map(|r| r.rel_area_change.map(|x| (r.degree as f64, 100.0 * x)))
        .collect();
    Figure {
        title: format!("Abrasion curve of {name} (nested r^s(K) = s_K r_SH(K), Eq. 12)"),
        x_label: "degree K of the abraded shape (abrasion proceeds from right to left)".into(),
        panels: vec![
            Panel {
                title: Some("Volume V_K and area A_K of the abraded shape".into()),
                y_label: format!("volume V_K ({unit}³)"),
                y2_label: Some(format!("area A_K ({unit}²)")),
                series: vec![
                    Series::new("V_K (left axis)", v, "#1f77b4"),
                    Series::new("A_K (right axis)", a, "#d62728")
                        .right()
                        .dashed(),
                ],
                zero_line: false,
                legend_left: true,
            },
            Panel {
                title: Some(
                    "Relative changes V_K^r = (V_K − V_{K−1})/V_ave, A_K^r likewise".into(),
                ),
                y_label: "relative change (%)".into(),
                y2_label: None,
                series: vec![
                    Series::new("V_K^r", vr, "#1f77b4"),
                    Series::new("A_K^r", ar, "#d62728").dashed(),
                ],
                zero_line: true,
                legend_left: false,
            },
        ],
        width: 900.0,
        panel_height: 300.0,
        x_reversed: false,
    }
}

/// Runs `shtool abrade-curve`: one curve per input file, printed or written.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut opts = AbrasionOptions {
        area_rel_tol: args.area_tol,
        ..Default::default()
    };
    opts.certify.rel_tol = args.tol;
    let flags = [
        ("certify.rel_tol", "--tol"),
        ("area_rel_tol", "--area-tol"),
        ("k", "--k"),
    ];
    opts.validate().map_err(|e| option_error(e, &flags))?;
    if let Some(k) = args.k {
        check_wear_coefficient(k).map_err(|e| option_error(e, &flags))?;
    }
    let files = expand_inputs(&args.files)?;
    if args.plot.is_some() && files.len() != 1 {
        return Err(Usage(format!(
            "--plot takes exactly one input file ({} given)",
            files.len()
        ))
        .into());
    }
    if let Some(p) = &args.plot {
        // check the format before the work
        crate::plot::PlotFormat::from_path(p)?;
        if !args.force && p.exists() {
            return Err(crate::io::FormatError::WouldOverwrite { path: p.clone() }.into());
        }
    }
    let results = par_files(&files, "abrade-curve", |path| {
        let f = CoeffFile::read(
            path,
            ReadOptions {
                max_degree: args.max_degree,
                ..Default::default()
            },
        )?;
        let p = Particle::from_file(&f)?;
        let unit = f.meta.units.clone().unwrap_or_else(|| "length unit".into());
        Ok((abrasion_curve(&p, args.k, &opts)?, unit))
    });
    let ok: Vec<(&PathBuf, &AbrasionCurve)> = files
        .iter()
        .zip(&results)
        .filter_map(|(f, r)| r.as_ref().ok().map(|(c, _)| (f, c)))
        .collect();
    if !ok.is_empty() {
        if args.json {
            let text = json_one_or_many(
                ok.iter()
                    .map(|(f, c)| {
                        let mut v = serde_json::to_value(c).unwrap_or_default();
                        if files.len() > 1
                            && let serde_json::Value::Object(o) = &mut v
                        {
                            o.insert("file".into(), f.display().to_string().into());
                        }
                        v
                    })
                    .collect(),
            );
            emit(None, &text, args.force)?;
        } else {
            emit(
                args.output.as_deref(),
                &csv_text(&ok, args.k.is_some(), files.len() > 1),
                args.force,
            )?;
        }
        if let (Some(plot), Some(Ok((c, unit)))) = (&args.plot, results.first()) {
            let fig = abrasion_figure(&short_name(&files[0]), unit, c);
            super::shape_common::write_plot(plot, &fig.to_svg(), args.force)?;
        }
    }
    report_failures(&results, &files)
}
