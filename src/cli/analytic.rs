//! `shtool analytic`: expand an analytic star-shaped surface (sphere, ellipsoid, superellipsoid)
//! by quadrature of Eq. 3 on an oversampled Gauss–Legendre grid.

use crate::io::CoeffFile;
use crate::math::GlGrid;
use crate::math::sht::{ShtOptions, ShtPlan};
use crate::shape::analytic::ellipsoid_radius;
use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

/// The analytic shapes `shtool analytic` expands.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Analytic {
    /// A sphere of radius a.
    Sphere,
    /// (x/a)² + (y/b)² + (z/c)² = 1.
    Ellipsoid,
    /// |x/a|^p + |y/b|^p + |z/c|^p = 1 (p = 2: ellipsoid; large p: rounded box).
    Superellipsoid,
}

/// Arguments of `shtool analytic`.
#[derive(Debug, Args)]
pub struct AnalyticArgs {
    /// Shape.
    #[arg(value_enum)]
    pub shape: Analytic,
    /// Semi-axes a,b,c along x,y,z (one value for a sphere).
    #[arg(long, value_delimiter = ',', default_value = "1,2,5")]
    pub axes: Vec<f64>,
    /// Superellipsoid exponent p.
    #[arg(long, default_value_t = 4.0)]
    pub exponent: f64,
    /// Degree of the expansion.
    #[arg(long, default_value_t = 20)]
    pub degree: usize,
    /// Band limit of the quadrature grid (≥ degree; default 4 × degree).
    #[arg(long)]
    pub grid_degree: Option<usize>,
    /// Units written into the file.
    #[arg(long)]
    pub units: Option<String>,
    /// Output coefficient file (.json, .anm, .sh).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Replace an existing output file.
    #[arg(long)]
    pub force: bool,
}

/// r(θ, φ) of the analytic shape.
pub fn radius(shape: Analytic, axes: [f64; 3], p: f64, theta: f64, phi: f64) -> f64 {
    match shape {
        Analytic::Sphere => axes[0],
        Analytic::Ellipsoid => ellipsoid_radius(axes[0], axes[1], axes[2], theta, phi),
        Analytic::Superellipsoid => {
            let (st, ct) = theta.sin_cos();
            let (sp, cp) = phi.sin_cos();
            let u = [st * cp, st * sp, ct];
            1.0 / ((u[0] / axes[0]).abs().powf(p)
                + (u[1] / axes[1]).abs().powf(p)
                + (u[2] / axes[2]).abs().powf(p))
            .powf(1.0 / p)
        }
    }
}

/// Runs `shtool analytic`.
pub fn run(a: AnalyticArgs) -> Result<()> {
    let axes = match (a.shape, a.axes.as_slice()) {
        (Analytic::Sphere, [r, ..]) => [*r; 3],
        (_, [x, y, z]) => [*x, *y, *z],
        _ => bail!(super::exit::Usage("--axes needs three values a,b,c".into())),
    };
    if axes.iter().any(|v| !(v.is_finite() && *v > 0.0))
        || !(a.exponent.is_finite() && a.exponent >= 1.0)
    {
        bail!(super::exit::Usage(
            "axes must be positive and finite, the exponent ≥ 1".into()
        ));
    }
    crate::math::check_degree(a.degree)?;
    let gl = a.grid_degree.unwrap_or(4 * a.degree.max(2));
    let plan = ShtPlan::with_options(
        a.degree,
        ShtOptions {
            grid_band_limit: Some(gl),
            threads: 1,
        },
    )?;
    let grid = GlGrid::from_fn(plan.geometry().clone(), |t, p| {
        radius(a.shape, axes, a.exponent, t, p)
    });
    let coeffs = plan.analysis(&grid)?;
    let mut f = CoeffFile::new(coeffs);
    f.meta.units = a.units.clone();
    f.meta.provenance.push(format!(
        "shtool {} analytic {:?} axes {:?}{} degree {} by Gauss-Legendre quadrature on a grid for band limit {gl}",
        env!("CARGO_PKG_VERSION"),
        a.shape,
        axes,
        if matches!(a.shape, Analytic::Superellipsoid) { format!(" exponent {}", a.exponent) } else { String::new() },
        a.degree
    ));
    f.write(&a.output, None, a.force)?;
    Ok(())
}
