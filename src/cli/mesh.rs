//! `shtool mesh COEFFS -o out.ply|stl|obj`: a closed, outward-oriented triangle mesh of the SH
//! surface, with vertex normals from the analytic gradient.

use crate::cli::exit::BadInput;
use crate::fit::report::sh_mesh;
use crate::io::mesh::{MeshWriteError, write_mesh};
use crate::io::{CoeffFile, FormatError, ReadOptions};
use anyhow::{Context, Result, bail};
use std::path::PathBuf;

/// Write a triangle mesh of an SH surface (for ParaView, MeshLab, Blender).
#[derive(Debug, clap::Args)]
pub struct MeshArgs {
    /// Coefficient file (.json from `shtool fit`, NIST .anm/.dat, SHTOOLS .sh). The mesh is in
    /// the particle's own frame (centred at the origin, rotated if the fit was aligned).
    pub coeffs: PathBuf,
    /// Truncate to degree K (default: all).
    #[arg(long, short = 'K')]
    pub degree: Option<usize>,
    /// Number of latitude rings (2R longitudes each); default max(4K, 64).
    #[arg(long, short = 'R')]
    pub resolution: Option<usize>,
    /// Output mesh (.ply, .stl or .obj).
    #[arg(short = 'o', long, required = true)]
    pub output: PathBuf,
    /// Replace an existing output file.
    #[arg(long)]
    pub force: bool,
}

pub fn run(a: MeshArgs) -> Result<()> {
    let f = CoeffFile::read(
        &a.coeffs,
        ReadOptions {
            max_degree: a.degree,
            format: None,
        },
    )?;
    let mut c = f.coeffs;
    if let Some(k) = a.degree
        && k < c.degree()
    {
        c = c
            .truncated(k)
            .with_context(|| format!("truncating {} to degree {k}", a.coeffs.display()))?;
    }
    let k = c.degree();
    let rings = a.resolution.unwrap_or((4 * k).max(64));
    if !(2..=20_000).contains(&rings) {
        bail!("--resolution must be in 2..=20000, got {rings}");
    }
    let g = crate::fit::sh::Grid::for_band_limit(rings.max(2 * k));
    let rmin = crate::fit::sh::synthesis(&c, &g)
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    if rmin.is_nan() || rmin <= 0.0 {
        return Err(BadInput(format!(
            "{}: r(θ, φ) reaches {rmin:.3e} ≤ 0: these coefficients do not describe a star-shaped particle about the origin",
            a.coeffs.display()
        ))
        .into());
    }
    let m = sh_mesh(&c, rings);
    write_mesh(&a.output, &m, a.force).map_err(|e| match e {
        MeshWriteError::Exists(_) => anyhow::Error::from(FormatError::WouldOverwrite {
            path: a.output.clone(),
        }),
        e => e.into(),
    })?;
    eprintln!(
        "{}: degree {k}, {rings} rings, {} vertices, {} faces",
        a.output.display(),
        m.vertices.len(),
        m.faces.len()
    );
    Ok(())
}
