//! Mass properties and surface integrals of a particle at any degree K, by Gauss–Legendre
//! quadrature on the sphere, and [`measure`], which gathers them with the dimensions of
//! [`dimensions`](mod@super::dimensions).
//!
//! * Exact (band-limited integrands): volume V = ⅓∫r³ dΩ (Eq. 14, degree 3K), centroid
//!   c = (1/V)∫¼r⁴ û dΩ (4K + 1) and inertia about O, J = ∫⅕r⁵(I − ûûᵀ) dΩ (5K + 2), on one
//!   grid exact for degree 5K + 2; the inertia tensor about the centroid (unit density) is
//!   J − V(|c|²I − ccᵀ).
//! * Converged (not band-limited): area A = ∫ r (r² + r_θ² + (r_φ/sin θ)²)^{1/2} dΩ (Eq. 15,
//!   written with the correct surface element |X_θ × X_φ|) and ∫H dA, on grids refined by ×1.5
//!   until two successive areas agree to `MeasureOptions::area_rel_tol` and two ∫H dA to
//!   `mean_curvature_rel_tol`; with `curvature_abs_tol`, ∫K dA by adaptive quadrature to that
//!   accuracy ([`super::curvature`]), else it is left out.

use super::ShapeError;
use super::certify::{CertifyOptions, RatioPair, certify_positive, certify_ratios_and_positivity};
use super::curvature::gauss_curvature_integral;
use super::dimensions::dimensions;
use super::particle::Particle;
use super::surface_grid::{
    SurfaceQuadrature, SurfaceSums, Wanted, by_degree_volume_area, surface_sums, volume_on,
};
use super::truncations::degree_sup_bounds;
use crate::math::ByDegreeEvaluator;
use crate::math::ShCoeffs;
use crate::math::grid::good_fft_size;
use serde::Serialize;
use std::f64::consts::PI;

/// Tolerances and switches of [`measure`].
#[derive(Debug, Clone, Copy)]
pub struct MeasureOptions {
    /// Relative change of the area between the last two grids at which it counts as converged.
    pub area_rel_tol: f64,
    /// Relative change of ∫H dA between the last two grids at which it counts as converged
    /// (refinement goes on until both tolerances are met).
    pub mean_curvature_rel_tol: f64,
    /// Absolute accuracy (estimated) of ∫K dA by adaptive quadrature (about 1 s for a rough
    /// degree-30 particle at 1e-6); `None`: ∫K dA is not computed.
    pub curvature_abs_tol: Option<f64>,
    /// Largest number of rings tried.
    pub max_nlat: usize,
    /// Compute length, width, thickness (the costliest part after the area).
    pub dimensions: bool,
    /// Certify r_min and r_max (branch and bound) instead of taking them on the grid.
    pub certify_radii: bool,
}

impl Default for MeasureOptions {
    fn default() -> Self {
        MeasureOptions {
            area_rel_tol: 1e-7,
            mean_curvature_rel_tol: 1e-5,
            curvature_abs_tol: None,
            max_nlat: 2048,
            dimensions: true,
            certify_radii: true,
        }
    }
}

/// Everything `shtool measure` reports.
#[derive(Debug, Clone, Serialize)]
pub struct Measures {
    /// Degree N of the expansion measured.
    pub degree: usize,
    /// Volume (Eq. 14), exact up to rounding (length unit³).
    pub volume: f64,
    /// Surface area, converged to [`MeasureOptions::area_rel_tol`] (length unit²).
    pub area: f64,
    /// Relative difference of the area between the last two grids.
    pub area_convergence: f64,
    /// Centroid in the input frame (origin O + offset).
    pub centroid: [f64; 3],
    /// Inertia tensor about the centroid, unit density.
    pub inertia: [[f64; 3]; 3],
    /// Ascending.
    pub principal_moments: [f64; 3],
    /// Unit axes as rows, one per principal moment: e₁ the long axis, e₃ = e₁ × e₂
    /// ([`crate::math::principal_axes`]; e₁, e₂ with their largest component positive).
    pub principal_axes: [[f64; 3]; 3],
    /// Smallest radius r(θ, φ) about the SH origin (certified lower bound with
    /// [`MeasureOptions::certify_radii`], else the grid minimum).
    pub r_min: f64,
    /// Largest radius about the SH origin (certified upper bound or grid maximum, as `r_min`).
    pub r_max: f64,
    /// Diameter of the sphere of equal volume, (6V/π)^{1/3}.
    pub equivalent_diameter: f64,
    /// Length L: largest caliper (Feret) extent (0 without dimensions).
    pub length: f64,
    /// Width W: largest extent normal to the length direction (0 without dimensions).
    pub width: f64,
    /// Thickness T: extent normal to length and width (0 without dimensions).
    pub thickness: f64,
    /// Largest relative change of L, W, T between the two point grids: their error estimate,
    /// not driven to a tolerance (`None` without dimensions).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dimensions_convergence: Option<f64>,
    /// Wadell: π^{1/3}(6V)^{2/3}/A.
    pub sphericity: f64,
    /// A / (π d_eq²) (geom.csv column 10).
    pub normalized_area: f64,
    /// ∫K dA (4π for every closed star-shaped surface), by adaptive quadrature to
    /// [`MeasureOptions::curvature_abs_tol`]; `None` (left out) when that is `None`: on the
    /// area's grid ∫K dA converges far more slowly than the area.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gauss_curvature_integral: Option<f64>,
    /// Estimated absolute error of `gauss_curvature_integral`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gauss_curvature_convergence: Option<f64>,
    /// |∫K dA − 4π| / 4π: the Gauss–Bonnet check (with `gauss_curvature_integral`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gauss_bonnet_error: Option<f64>,
    /// ∫H dA (H = mean curvature, positive on a sphere), converged with the area.
    pub mean_curvature_integral: f64,
    /// Relative change of ∫H dA between the last two grids (≤ `mean_curvature_rel_tol`).
    pub mean_curvature_convergence: f64,
    /// Trace of the inertia tensor over that of the equivalent sphere (geom.csv Itrace).
    pub normalized_inertia_trace: f64,
    /// Rings × longitudes of the finest grid.
    pub grid: [usize; 2],
}

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Volume (Eq. 14) of the expansion `c`, exact (grid for degree 3K).
pub fn volume(c: &ShCoeffs) -> f64 {
    volume_on(c, &SurfaceQuadrature::for_band(3 * c.degree(), c.degree()))
}

/// `NotPositive` at the smallest r on the grid of `sums` unless that r is positive.
fn positive_on_grid(degree: usize, sums: &SurfaceSums) -> Result<(), ShapeError> {
    if sums.rmin <= 0.0 {
        return Err(ShapeError::NotPositive {
            degree,
            theta: sums.argmin.0,
            phi: sums.argmin.1,
            value: sums.rmin,
        });
    }
    Ok(())
}

/// Volume, centroid and inertia of an expansion (unit density), what a rigid body needs.
#[derive(Debug, Clone, Copy)]
pub struct MassMoments {
    /// Volume (Eq. 14).
    pub volume: f64,
    /// Centroid minus the SH origin.
    pub centroid_offset: [f64; 3],
    /// Inertia tensor about the centroid, unit density.
    pub inertia: [[f64; 3]; 3],
    /// Ascending ([`crate::math::principal_axes`], as [`Measures::principal_moments`]).
    pub principal_moments: [f64; 3],
    /// Unit axes as rows, one per principal moment (as [`Measures::principal_axes`]).
    pub principal_axes: [[f64; 3]; 3],
}

/// Centroid, inertia about it and principal frame from the sums of one grid.
fn moments_of(cur: &SurfaceSums) -> MassMoments {
    let v = cur.volume;
    let cen = [cur.m1[0] / v, cur.m1[1] / v, cur.m1[2] / v];
    let c2 = dot(cen, cen);
    let mut inertia = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            let d = if a == b { 1.0 } else { 0.0 };
            inertia[a][b] = cur.j[a][b] - v * (c2 * d - cen[a] * cen[b]);
        }
    }
    // the principal-axis convention of math::principal_axes; no third moment is computed here,
    // so e₁ and e₂ have their largest component positive
    let frame = crate::math::principal_axes::principal_frame(
        inertia,
        crate::math::principal_axes::TensorKind::Inertia,
        None,
    );
    MassMoments {
        volume: v,
        centroid_offset: cen,
        inertia,
        principal_moments: frame.values,
        principal_axes: frame.axes,
    }
}

/// [`MassMoments`] of `c` on the one grid exact for r⁵ (degree 5K + 2, as in [`measure`]), with
/// no refinement (the area and ∫H dA are not needed) and no certification: r > 0 is checked
/// on the grid only, the caller certifies it. `NotPositive` if r ≤ 0 at a node.
pub fn mass_moments(c: &ShCoeffs) -> Result<MassMoments, ShapeError> {
    let k = c.degree();
    let sums = surface_sums(c, &SurfaceQuadrature::for_band(5 * k + 2, k), false);
    positive_on_grid(k, &sums)?;
    Ok(moments_of(&sums))
}

/// All measures of `particle` truncated at `degree` (None: its full degree).
pub fn measure(
    particle: &Particle,
    degree: Option<usize>,
    opts: &MeasureOptions,
) -> Result<Measures, ShapeError> {
    opts.validate()?;
    let k = degree.unwrap_or(particle.degree());
    let c = particle.coeffs().truncated(k)?;
    let band = 5 * k + 2;
    let mut grid = SurfaceQuadrature::for_band(band, k);
    let mut cur = surface_sums(&c, &grid, false);
    positive_on_grid(k, &cur)?;
    // star-shapedness precondition, certified (refuses expansions that touch or cross zero),
    // with the certified radii in the same branch and bound when they are asked for
    let certified_radii = {
        let ev = ByDegreeEvaluator::new(&c);
        let sup = degree_sup_bounds(&c);
        if opts.certify_radii && k > 0 {
            let r0 = c.mean();
            let (res, _) = certify_ratios_and_positivity(
                &ev,
                &sup,
                &[RatioPair { num: k, den: 0 }, RatioPair { num: 0, den: k }],
                &[k],
                &CertifyOptions {
                    rel_tol: 1e-7,
                    ..Default::default()
                },
            )?;
            // r_max ≤ r0·upper; r_min ≥ r0/upper — report the attained values (within 1e-7)
            Some((r0 / res[1].lower, r0 * res[0].lower))
        } else {
            certify_positive(&ev, &sup, &[k], &CertifyOptions::default())?;
            None
        }
    };
    let mut conv_a = f64::NAN;
    let mut conv_h = f64::NAN;
    loop {
        let nlat = (grid.nlat() * 3).div_ceil(2);
        if nlat > opts.max_nlat {
            return Err(ShapeError::NotCertified(format!(
                "area (last change {conv_a:e}, tolerance {:e}) and ∫H dA (last change {conv_h:e}, tolerance {:e}) did not both converge within {} rings",
                opts.area_rel_tol, opts.mean_curvature_rel_tol, opts.max_nlat
            )));
        }
        let next_grid = SurfaceQuadrature::with_shape(nlat, good_fft_size(2 * nlat), k);
        let next = surface_sums(&c, &next_grid, false);
        conv_a = ((next.area - cur.area) / next.area).abs();
        conv_h = ((next.mean - cur.mean) / next.mean).abs();
        grid = next_grid;
        cur = next;
        if conv_a <= opts.area_rel_tol && conv_h <= opts.mean_curvature_rel_tol {
            break;
        }
    }
    positive_on_grid(k, &cur)?;
    // ∫K dA by adaptive quadrature to the requested accuracy, or left out
    let gauss = match opts.curvature_abs_tol {
        None => None,
        Some(t) => {
            let (ci, ok) = gauss_curvature_integral(&c, t, 20_000, 1 << 16);
            if !ok {
                return Err(ShapeError::NotCertified(format!(
                    "∫K dA did not converge to {t:e} (estimate {:e} after {} rings, up to {} longitudes)",
                    ci.error_estimate, ci.rings, ci.max_nlon
                )));
            }
            Some((ci.value, ci.error_estimate))
        }
    };
    let MassMoments {
        volume: v,
        centroid_offset: cen,
        inertia,
        principal_moments,
        principal_axes,
    } = moments_of(&cur);
    let deq = (6.0 * v / PI).cbrt();
    let area = cur.area;
    // L, W, T from the surface points of a grid of ~2K rings and of one 1.5× finer (reported);
    // their difference is the reported error estimate (caliper error ~ (point spacing)², not
    // driven to a tolerance)
    let (mut dims, mut dims_conv) = ((f64::NAN, f64::NAN, f64::NAN), None);
    if opts.dimensions {
        let at = |nlat: usize| {
            let pg = SurfaceQuadrature::with_shape(nlat, good_fft_size((2 * nlat).max(96)), k);
            dimensions(&surface_sums(&c, &pg, true).points)
        };
        let nlat = (2 * k + 8).max(48);
        let coarse = at(nlat);
        let fine = at((nlat * 3).div_ceil(2));
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        dims_conv = Some(
            rel(coarse.0, fine.0)
                .max(rel(coarse.1, fine.1))
                .max(rel(coarse.2, fine.2)),
        );
        dims = fine;
    }
    let (length, width, thickness) = dims;
    let (r_min, r_max) = certified_radii.unwrap_or((cur.rmin, cur.rmax));
    let itrace = inertia[0][0] + inertia[1][1] + inertia[2][2];
    let rs = deq / 2.0;
    let sphere_trace = 3.0 * 0.4 * v * rs * rs;
    let o = particle.centre();
    Ok(Measures {
        degree: k,
        volume: v,
        area,
        area_convergence: conv_a,
        centroid: [o[0] + cen[0], o[1] + cen[1], o[2] + cen[2]],
        inertia,
        principal_moments,
        principal_axes,
        r_min,
        r_max,
        equivalent_diameter: deq,
        length,
        width,
        thickness,
        dimensions_convergence: dims_conv,
        sphericity: PI.cbrt() * (6.0 * v).powf(2.0 / 3.0) / area,
        normalized_area: area / (PI * deq * deq),
        gauss_curvature_integral: gauss.map(|g| g.0),
        gauss_curvature_convergence: gauss.map(|g| g.1),
        gauss_bonnet_error: gauss.map(|g| ((g.0 - 4.0 * PI) / (4.0 * PI)).abs()),
        mean_curvature_integral: cur.mean,
        mean_curvature_convergence: conv_h,
        normalized_inertia_trace: itrace / sphere_trace,
        grid: [grid.nlat(), grid.nlon],
    })
}

/// Unscaled volume and area of every truncation r_SH(k), k = 0..=N, from one pass over each
/// grid (per-degree contributions, prefix sums). The volumes come from the first grid (exact
/// for r³ of degree 3N); the grid is then refined by 1.5 in each direction, and each degree's
/// area is final once it changes by at most `area_rel_tol` (relative) between two successive
/// grids: later grids compute only the areas still moving (and no degree above the highest of
/// them). Returns (volumes, areas, the largest of those final relative changes).
pub fn volume_area_by_degree(
    c: &ShCoeffs,
    area_rel_tol: f64,
    max_nlat: usize,
) -> Result<(Vec<f64>, Vec<f64>, f64), ShapeError> {
    super::options::check_f64(
        "area_rel_tol",
        area_rel_tol,
        super::options::MIN_REL_TOL,
        1e-2,
    )?;
    super::options::check_usize("max_nlat", max_nlat, 8, super::options::MAX_NLAT)?;
    let n = c.degree();
    // start: exact for r³ of degree 3N, then ×1.5 until the areas of all degrees settle
    let mut nlat = (3 * n + 2).div_ceil(2).max(8);
    let mut volumes: Option<Vec<f64>> = None;
    let mut areas = vec![0.0; n + 1];
    let mut want = Wanted {
        volume: true,
        area: vec![true; n + 1],
    };
    let mut computed_once = vec![false; n + 1];
    let mut conv = 0.0f64;
    loop {
        let grid = SurfaceQuadrature::with_shape(nlat, good_fft_size((2 * nlat).max(3 * n + 1)), n);
        let (vol, area) = by_degree_volume_area(c, &grid, &want);
        if volumes.is_none() {
            volumes = Some(vol);
            want.volume = false;
        }
        let mut worst = 0.0f64;
        for k in 0..=n {
            if !want.area[k] {
                continue;
            }
            if computed_once[k] {
                let change = ((area[k] - areas[k]) / area[k]).abs();
                worst = worst.max(change);
                if change <= area_rel_tol {
                    want.area[k] = false;
                    conv = conv.max(change);
                }
            }
            computed_once[k] = true;
            areas[k] = area[k];
        }
        if std::env::var("SHAPE_DEBUG").is_ok() {
            let open = want.area.iter().filter(|&&w| w).count();
            eprintln!("by-degree nlat {nlat} worst change {worst:e}, {open} degrees still open");
        }
        if want.area.iter().all(|&w| !w) {
            return Ok((volumes.unwrap_or_default(), areas, conv));
        }
        nlat = (nlat * 3).div_ceil(2);
        if nlat > max_nlat {
            return Err(ShapeError::NotCertified(format!(
                "areas did not converge to {area_rel_tol:e} within {max_nlat} rings"
            )));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_grid_moments_match_the_refined_measure_on_real_shapes() {
        // drawn shapes (data/samples) of degree 30 truncated to 10, 20, 30: the one exact grid
        // of mass_moments against measure's last refined grid (the options RigidShape used);
        // both are exact quadratures, so they differ by round-off only
        let opts = MeasureOptions {
            dimensions: false,
            certify_radii: false,
            area_rel_tol: 1e-6,
            ..Default::default()
        };
        for f in [
            "sample-00001.json",
            "sample-00002.json",
            "sample-00003.json",
        ] {
            let p = Particle::read(format!("data/samples/{f}")).unwrap();
            for k in [10usize, 20, 30] {
                let c = p.coeffs().truncated(k).unwrap();
                let m = measure(&p, Some(k), &opts).unwrap();
                let e = mass_moments(&c).unwrap();
                assert!(m.grid[0] > SurfaceQuadrature::for_band(5 * k + 2, k).nlat());
                let o = p.centre();
                let rv = ((e.volume - m.volume) / m.volume).abs();
                let rc = (0..3)
                    .map(|a| (e.centroid_offset[a] + o[a] - m.centroid[a]).abs())
                    .fold(0.0, f64::max)
                    / c.mean();
                let imax = m.principal_moments[2];
                let ri = (0..9)
                    .map(|q| (e.inertia[q / 3][q % 3] - m.inertia[q / 3][q % 3]).abs())
                    .fold(0.0, f64::max)
                    / imax;
                let rp = (0..3)
                    .map(|a| (e.principal_moments[a] - m.principal_moments[a]).abs())
                    .fold(0.0, f64::max)
                    / imax;
                eprintln!(
                    "{f} degree {k} grid {:?}: volume {rv:.1e}, centroid {rc:.1e} (of r̄), inertia {ri:.1e}, moments {rp:.1e} (of the largest)",
                    m.grid
                );
                assert!(rv.max(rc).max(ri).max(rp) <= 1e-12, "{f} degree {k}");
            }
        }
    }
}
