//! `shtool sample --fingerprint FP.json -n COUNT --seed S -o DIR [--format json|anm|ply|stl]
//! [--random-orientation]` and the paper's Fig. 1 mode `shtool sample --uniform LO,HI --degree N
//! [--decay P] …`.

use super::population::{refuse_overwrite, stats_error};
use crate::io::{CoeffFile, CoeffFormat};
use crate::stats::fingerprint::Fingerprint;
use crate::stats::sample::{SampleOptions, Source, sample};
use anyhow::{Context, Result, bail};
use clap::Args;
use rayon::prelude::*;
use std::path::PathBuf;

/// `--format`: what each sampled particle is written as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SampleFormat {
    /// shtool JSON coefficient file.
    Json,
    /// NIST-style .anm coefficient table.
    Anm,
    /// PLY triangle mesh of the surface.
    Ply,
    /// STL triangle mesh of the surface.
    Stl,
}

/// Draw new particles from a fingerprint (or from uniform coefficients, paper Fig. 1).
#[derive(Debug, Args)]
pub struct SampleArgs {
    /// Fingerprint file written by `shtool fingerprint`.
    #[arg(long, conflicts_with = "uniform", required_unless_present = "uniform")]
    pub fingerprint: Option<PathBuf>,
    /// Paper Fig. 1 mode: every coefficient a_n^m, b_n^m uniform in [LO, HI] (real orthonormal
    /// basis, no Condon–Shortley phase, b_n^0 = 0), times (n+1)^(−decay). Example: -0.2,0.8
    #[arg(
        long,
        value_name = "LO,HI",
        allow_hyphen_values = true,
        requires = "degree"
    )]
    pub uniform: Option<String>,
    /// Degree of the uniform mode (a fingerprint fixes its own degree).
    #[arg(long, conflicts_with = "fingerprint")]
    pub degree: Option<usize>,
    /// Uniform mode: the range of degree n is scaled by (n+1)^(−P) so that shapes stay physical
    /// (P = 0 is the paper's literal recipe; most such draws have r < 0 somewhere).
    #[arg(long, default_value_t = 0.0, value_name = "P")]
    pub decay: f64,
    /// Number of particles.
    #[arg(short = 'n', long = "count")]
    pub count: usize,
    /// Random seed (same seed → byte-identical files, whatever the thread count).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output folder (created if missing).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Output format: coefficient files (json, anm) or closed triangle meshes of the surfaces
    /// (ply, stl; the coefficients are then not written).
    #[arg(long, value_enum, default_value_t = SampleFormat::Json)]
    pub format: SampleFormat,
    /// Mesh formats: latitude rings of each mesh (2R longitudes each); default max(4N, 64).
    #[arg(long, value_name = "R")]
    pub mesh_resolution: Option<usize>,
    /// Turn every particle by a uniformly random rotation (otherwise principal axes on x, y, z).
    #[arg(long)]
    pub random_orientation: bool,
    /// Draws allowed per particle before giving up with an error.
    #[arg(long, default_value_t = 1000)]
    pub max_attempts: usize,
    /// Worker threads (0: all cores). The output does not depend on it.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Replace existing files in the output folder.
    #[arg(long)]
    pub force: bool,
}

fn parse_range(s: &str) -> Result<(f64, f64)> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 2 {
        bail!(super::exit::Usage(format!(
            "--uniform wants LO,HI (for example -0.2,0.8), got {s:?}"
        )));
    }
    let lo: f64 = parts[0]
        .parse()
        .map_err(|_| super::exit::Usage(format!("--uniform: bad number {:?}", parts[0])))?;
    let hi: f64 = parts[1]
        .parse()
        .map_err(|_| super::exit::Usage(format!("--uniform: bad number {:?}", parts[1])))?;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        bail!(super::exit::Usage(format!(
            "--uniform {s}: need finite LO < HI"
        )));
    }
    Ok((lo, hi))
}

/// Run `shtool sample`.
pub fn run(args: SampleArgs) -> Result<()> {
    if args.count == 0 {
        bail!(super::exit::Usage(
            "-n 0: nothing to sample; ask for at least one particle".into()
        ));
    }
    let (fmt, ext) = match args.format {
        SampleFormat::Json => (Some(CoeffFormat::Json), "json"),
        SampleFormat::Anm => (Some(CoeffFormat::Anm), "anm"),
        SampleFormat::Ply => (None, "ply"),
        SampleFormat::Stl => (None, "stl"),
    };
    if let Some(r) = args.mesh_resolution
        && !(2..=20_000).contains(&r)
    {
        bail!(super::exit::Usage(format!(
            "--mesh-resolution must be in 2..=20000, got {r}"
        )));
    }
    let fp;
    let (source, src_text) = if let Some(path) = &args.fingerprint {
        let text = crate::io::read_text(path)?;
        fp = Fingerprint::from_json(&text)
            .map_err(stats_error)
            .with_context(|| format!("{}", path.display()))?;
        (
            Source::Fingerprint(&fp),
            format!("fingerprint {}", path.display()),
        )
    } else {
        let (lo, hi) = parse_range(args.uniform.as_deref().unwrap_or(""))?;
        let degree = args
            .degree
            .ok_or_else(|| super::exit::Usage("--uniform needs --degree".into()))?;
        if !args.decay.is_finite() || args.decay < 0.0 {
            bail!(super::exit::Usage(format!(
                "--decay {} must be a finite number ≥ 0",
                args.decay
            )));
        }
        (
            Source::Uniform {
                lo,
                hi,
                degree,
                decay: args.decay,
            },
            format!("uniform [{lo}, {hi}], decay {}", args.decay),
        )
    };
    let width = args.count.to_string().len().max(5);
    let names: Vec<PathBuf> = (1..=args.count)
        .map(|i| args.output.join(format!("sample-{i:0width$}.{ext}")))
        .collect();
    let summary_path = args.output.join("summary.json");
    for p in names.iter().chain(std::iter::once(&summary_path)) {
        refuse_overwrite(p, args.force)?;
    }
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    let opts = SampleOptions {
        count: args.count,
        seed: args.seed,
        random_orientation: args.random_orientation,
        max_attempts: args.max_attempts,
        threads: args.threads,
    };
    let (drawn, summary) = sample(&source, &opts).map_err(stats_error)?;
    let units = match &source {
        Source::Fingerprint(f) => f.size.units.clone(),
        _ => None,
    };
    let write_all = || -> Result<()> {
        drawn
            .par_iter()
            .zip(&names)
            .try_for_each(|(d, path)| -> Result<()> {
                let Some(fmt) = fmt else {
                    let rings = args
                        .mesh_resolution
                        .unwrap_or((4 * d.coeffs.degree()).max(64));
                    let m = crate::fit::report::sh_mesh(&d.coeffs, rings);
                    return crate::io::mesh::write_mesh(path, &m, args.force).map_err(|e| match e {
                        crate::io::mesh::MeshWriteError::Exists(_) => {
                            anyhow::Error::from(crate::io::FormatError::WouldOverwrite {
                                path: path.clone(),
                            })
                        }
                        e => e.into(),
                    });
                };
                let mut cf = CoeffFile::new(d.coeffs.clone());
                cf.meta.units = units.clone();
                cf.meta.provenance.push(format!(
                    "sampled by shtool from {src_text}: seed {}, sample {} ({} draw(s)); r > 0 certified (min r >= {:.6e})",
                    args.seed,
                    d.index + 1,
                    d.attempts,
                    d.certified_min
                ));
                cf.meta.rotation = d.rotation;
                cf.write(path, Some(fmt), args.force)?;
                Ok(())
            })
    };
    if args.threads > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(args.threads)
            .build()?
            .install(write_all)?;
    } else {
        write_all()?;
    }
    let mut js = serde_json::to_string_pretty(&summary)?;
    js.push('\n');
    crate::io::write_new(&summary_path, js.as_bytes(), args.force)?;
    eprintln!(
        "{} particles written to {}; {} invalid draw(s) of {} ({:.2} %) redrawn; summary in {}",
        summary.produced,
        args.output.display(),
        summary.invalid_draws,
        summary.draws,
        100.0 * summary.invalid_rate,
        summary_path.display()
    );
    Ok(())
}
