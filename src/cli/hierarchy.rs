//! `shtool hierarchy COEFFS… --levels 0,8,20 [--json] [--write-levels DIR]`: the bounding
//! scale factors S_K of Eq. 5–6 (certified). `scale` multiplies the expansion truncated at
//! `degree`. The file's degree N is appended to the levels when the list stops below it.

use super::common::expand_inputs;
use super::exit::option_error;
use super::shape_common::{
    emit, json_one_or_many, load_particle, par_files, report_failures, short_name,
};
use crate::io::{CoeffFile, CoeffFormat};
use crate::shape::certify::CertifyOptions;
use crate::shape::hierarchy;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `shtool hierarchy`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Coefficient files (json, anm/dat, shtools) or folders of them.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Increasing degrees q_1 < … < q_L ≤ N, comma separated.
    #[arg(long, value_delimiter = ',', required = true)]
    pub levels: Vec<usize>,
    /// Read only degrees ≤ K (for files whose top terms are NaN).
    #[arg(long)]
    pub max_degree: Option<usize>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write each scaled level S_K r_SH(K) as `<DIR>/<stem>-level-<K>.json`.
    #[arg(long)]
    pub write_levels: Option<PathBuf>,
    /// Relative tightness of each certified maximum (upper/attained − 1).
    #[arg(long, default_value_t = 2e-6)]
    pub tol: f64,
    /// Write the table (or JSON) to this file instead of stdout.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Replace an existing output file.
    #[arg(long)]
    pub force: bool,
}

/// Runs `shtool hierarchy`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let opts = CertifyOptions {
        rel_tol: args.tol,
        ..Default::default()
    };
    opts.validate()
        .map_err(|e| option_error(e, &[("rel_tol", "--tol")]))?;
    let files = expand_inputs(&args.files)?;
    let results = par_files(&files, "hierarchy", |path| {
        let p = load_particle(path, args.max_degree)?;
        let h = hierarchy(&p, &args.levels, &opts)?;
        if let Some(dir) = &args.write_levels {
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "particle".into());
            for (j, l) in h.levels.iter().enumerate() {
                let shape = h.level_shape(&p, j)?;
                let mut f = CoeffFile::new(shape.coeffs().clone());
                f.meta.centre = p.centre();
                f.meta.provenance.push(format!(
                    "hierarchy level {j}: S_K r_SH(K) with K = {}, S_K = {:.17e}, from {}",
                    l.degree,
                    l.scale,
                    path.display()
                ));
                f.write(
                    &dir.join(format!("{stem}-level-{}.json", l.degree)),
                    Some(CoeffFormat::Json),
                    args.force,
                )?;
            }
        }
        Ok(h)
    });
    let ok: Vec<_> = files
        .iter()
        .zip(&results)
        .filter_map(|(f, r)| r.as_ref().ok().map(|h| (f, h)))
        .collect();
    let text = if args.json {
        json_one_or_many(
            ok.iter()
                .map(|(f, h)| {
                    serde_json::json!({
                        "file": f.display().to_string(),
                        "levels": h.levels,
                    })
                })
                .collect(),
        )
    } else {
        let mut s = String::new();
        for (f, h) in &ok {
            let _ = writeln!(s, "{}", short_name(f));
            let _ = writeln!(
                s,
                "  {:>6} {:>22} {:>22} {:>22}",
                "degree", "scale S_K", "v (certified)", "v (attained)"
            );
            for l in &h.levels {
                let _ = writeln!(
                    s,
                    "  {:>6} {:>22.15} {:>22} {:>22}",
                    l.degree,
                    l.scale,
                    l.ratio_bound
                        .map(|v| format!("{v:.15}"))
                        .unwrap_or_else(|| "-".into()),
                    l.ratio_attained
                        .map(|v| format!("{v:.15}"))
                        .unwrap_or_else(|| "-".into())
                );
            }
        }
        s
    };
    if !ok.is_empty() {
        emit(args.output.as_deref(), &text, args.force)?;
    }
    report_failures(&results, &files)
}
