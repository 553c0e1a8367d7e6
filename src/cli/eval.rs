//! `shtool eval`: r and its gradient at given directions, for one file or many.

use super::common::{ReadArgs, expand_inputs, outputs_for};
use super::exit::{BadInput, Usage};
use crate::io::directions::read_directions_csv;
use crate::math::PointEvaluator;
use crate::math::eval::RGrad;
use crate::shape::SurfaceGeometry;
use anyhow::{Context, Result};
use clap::Args;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `shtool eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Coefficient files or folders (several need -o FOLDER).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// CSV with a header naming `theta` and `phi` (radians; θ from +z, φ from +x).
    #[arg(long, value_name = "DIRS.csv")]
    pub directions: PathBuf,
    /// Truncate the expansion at degree K first.
    #[arg(long, value_name = "K")]
    pub degree: Option<usize>,
    /// Also write the surface point x,y,z (in the file's frame: centre added), the outward
    /// normal nx,ny,nz, the mean and Gaussian curvatures and the principal curvatures k1 ≥ k2
    /// (positive where convex; Eq. 10 needs H and K).
    #[arg(long)]
    pub curvature: bool,
    /// Output CSV (`theta,phi,r,dr_dtheta,dr_dphi`, then the `--curvature` columns); stdout if
    /// omitted. With a folder or several inputs: a folder, holding `<input stem>.csv` each.
    #[arg(short, long, value_name = "OUT.csv")]
    pub output: Option<PathBuf>,
    /// Replace existing output files.
    #[arg(long)]
    pub force: bool,
    /// Coefficient reading flags.
    #[command(flatten)]
    pub read: ReadArgs,
}

/// Runs `shtool eval`.
pub fn run(args: EvalArgs) -> Result<()> {
    let files = expand_inputs(&args.inputs)?;
    let dirs =
        read_directions_csv(&args.directions).with_context(|| "cannot read the directions")?;
    let outs = match &args.output {
        Some(o) => Some(outputs_for(&args.inputs, &files, o, "csv", args.force)?),
        None if files.len() > 1 || args.inputs.iter().any(|p| p.is_dir()) => {
            return Err(Usage(format!(
                "{} input files: give -o FOLDER for their tables",
                files.len()
            ))
            .into());
        }
        None => None,
    };
    for (i, input) in files.iter().enumerate() {
        let s = table(&args, input, &dirs)?;
        match &outs {
            Some(o) => crate::io::write_new(&o[i], s.as_bytes(), args.force)?,
            None => print!("{s}"),
        }
    }
    Ok(())
}

/// The CSV table of one coefficient file at `dirs`.
fn table(args: &EvalArgs, input: &Path, dirs: &[(f64, f64)]) -> Result<String> {
    let f = args.read.read(input)?;
    let c = match args.degree {
        Some(k) => f.coeffs.truncated(k)?,
        None => f.coeffs,
    };
    let ev = PointEvaluator::new(&c);
    let mut out = vec![RGrad::default(); dirs.len()];
    ev.eval_grad_batch(dirs, &mut out);
    let geometry = if args.curvature {
        Some(SurfaceGeometry::new(&c)?)
    } else {
        None
    };
    let centre = f.meta.centre;
    let mut s = String::with_capacity(dirs.len() * 80 + 40);
    s.push_str("theta,phi,r,dr_dtheta,dr_dphi");
    if geometry.is_some() {
        s.push_str(",x,y,z,nx,ny,nz,mean_curvature,gauss_curvature,k1,k2");
    }
    s.push('\n');
    for (d, g) in dirs.iter().zip(&out) {
        let _ = write!(
            s,
            "{:?},{:?},{:?},{:?},{:?}",
            d.0, d.1, g.r, g.dr_dtheta, g.dr_dphi
        );
        if let Some(geo) = &geometry {
            let (st, ct) = d.0.sin_cos();
            let (sp, cp) = d.1.sin_cos();
            let p = geo
                .at([st * cp, st * sp, ct])
                .map_err(|e| BadInput(format!("{}: {e}", input.display())))?;
            let x = [0, 1, 2].map(|a| p.point[a] + centre[a]);
            let n = p.normal;
            let [k1, k2] = p.principal_curvatures;
            let _ = write!(
                s,
                ",{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
                x[0], x[1], x[2], n[0], n[1], n[2], p.mean_curvature, p.gauss_curvature, k1, k2
            );
        }
        s.push('\n');
    }
    Ok(s)
}
