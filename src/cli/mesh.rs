//! `shtool mesh COEFFS -o out.ply|stl|obj`: a closed, outward-oriented triangle mesh of the SH
//! surface, with vertex normals from the analytic gradient.

use super::common::{expand_inputs, outputs_for};
use crate::cli::exit::{BadInput, option_error};
use crate::fit::report::{ShMeshOptions, sh_mesh_to_tolerance};
use crate::io::mesh::{MeshWriteError, write_mesh};
use crate::io::{CoeffFile, FormatError, ReadOptions};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Write a triangle mesh of an SH surface (for ParaView, MeshLab, Blender).
#[derive(Debug, clap::Args)]
pub struct MeshArgs {
    /// Coefficient files or folders (.json from `shtool fit`, NIST .anm/.dat, SHTOOLS .sh).
    /// Each mesh is in its particle's own frame (centred at the origin, rotated if the fit was
    /// aligned).
    #[arg(required = true)]
    pub coeffs: Vec<PathBuf>,
    /// Truncate to degree K (default: all).
    #[arg(long, short = 'K')]
    pub degree: Option<usize>,
    /// Number of latitude rings (2R longitudes each); default: the fewest (from max(4K, 64)
    /// up) that meet --tolerance.
    #[arg(long, short = 'R')]
    pub resolution: Option<usize>,
    /// Largest relative difference between the mesh's volume and the SH volume (Eq. 14) when
    /// the resolution is chosen.
    #[arg(long, default_value_t = 1e-4)]
    pub tolerance: f64,
    /// Output mesh (.ply, .stl or .obj); with a folder or several inputs, a folder holding
    /// `<input stem>.<--to>` each.
    #[arg(short = 'o', long, required = true)]
    pub output: PathBuf,
    /// Mesh format of the files written into a folder: ply, stl or obj.
    #[arg(long, default_value = "ply", value_parser = ["ply", "stl", "obj"])]
    pub to: String,
    /// Replace existing output files.
    #[arg(long)]
    pub force: bool,
}

/// Runs `shtool mesh`.
pub fn run(a: MeshArgs) -> Result<()> {
    let opts = ShMeshOptions {
        rings: a.resolution,
        volume_rel_tol: a.tolerance,
    };
    opts.validate().map_err(|e| {
        option_error(
            e,
            &[("rings", "--resolution"), ("volume_rel_tol", "--tolerance")],
        )
    })?;
    let files = expand_inputs(&a.coeffs)?;
    let outs = outputs_for(&a.coeffs, &files, &a.output, &a.to, a.force)?;
    for (input, out) in files.iter().zip(&outs) {
        one_mesh(&a, &opts, input, out)?;
    }
    Ok(())
}

/// Meshes one coefficient file into `out`.
fn one_mesh(a: &MeshArgs, opts: &ShMeshOptions, input: &Path, out: &Path) -> Result<()> {
    let f = CoeffFile::read(
        input,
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
            .with_context(|| format!("truncating {} to degree {k}", input.display()))?;
    }
    let k = c.degree();
    let g = crate::fit::sh::RayGrid::for_band_limit((2 * k).max(8));
    let rmin = crate::fit::sh::synthesis(&c, &g)
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    if rmin.is_nan() || rmin <= 0.0 {
        return Err(BadInput(format!(
            "{}: r(θ, φ) reaches {rmin:.3e} ≤ 0: these coefficients do not describe a star-shaped particle about the origin",
            input.display()
        ))
        .into());
    }
    let r = sh_mesh_to_tolerance(&c, opts)?;
    let m = &r.mesh;
    write_mesh(out, m, a.force).map_err(|e| match e {
        MeshWriteError::Exists(_) => anyhow::Error::from(FormatError::WouldOverwrite {
            path: out.to_path_buf(),
        }),
        e => e.into(),
    })?;
    eprintln!(
        "{}: degree {k}, {} rings, {} vertices, {} faces; mesh volume {:.9e} is {:.2e} off the SH volume {:.9e}{}",
        out.display(),
        r.rings,
        m.vertices.len(),
        m.faces.len(),
        r.volume_mesh,
        r.volume_rel_error,
        r.volume_sh,
        if a.resolution.is_some() {
            " (resolution given)".to_string()
        } else {
            format!(" (tolerance {:.1e})", a.tolerance)
        }
    );
    Ok(())
}
