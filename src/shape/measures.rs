//! Measures of a particle at any degree K, by Gauss–Legendre quadrature on the sphere.
//!
//! * Exact (band-limited integrands): volume V = ⅓∫r³ dΩ (Eq. 14, degree 3K), centroid
//!   c = (1/V)∫¼r⁴ û dΩ (4K + 1) and inertia about O, J = ∫⅕r⁵(I − ûûᵀ) dΩ (5K + 2), on one
//!   grid exact for degree 5K + 2; the inertia tensor about the centroid (unit density) is
//!   J − V(|c|²I − ccᵀ).
//! * Converged (not band-limited): area A = ∫ r (r² + r_θ² + (r_φ/sin θ)²)^{1/2} dΩ (Eq. 15,
//!   written with the correct surface element |X_θ × X_φ|) and the integrals of Gaussian and
//!   mean curvature, on grids refined by ×1.5 until two successive areas agree to
//!   `MeasureOptions::area_rel_tol` and two ∫H dA to `mean_curvature_rel_tol`; with `curvature_abs_tol`, ∫K dA by adaptive quadrature
//!   to that accuracy ([`super::curvature`]), else it is left out.
//! * Dimensions (Bullard & Garboczi 2013, after ASTM D 4791): length L = longest segment between
//!   two surface points (the largest caliper width); width W = largest caliper width
//!   perpendicular to L; thickness T = caliper width perpendicular to both L and W. Computed
//!   from the surface points of the finest grid (caliper accuracy ~ (grid spacing)²).

use super::ShapeError;
use super::certify::{CertifyOptions, RatioPair, certify_positive, certify_ratios_and_positivity};
use super::curvature::gauss_curvature_integral;
use super::particle::Particle;
use super::sheval::degree_sup_bounds;
use super::surface_grid::{Grid, SurfaceSums, by_degree_volume_area, surface_sums, volume_on};
use crate::math::ByDegreeEvaluator;
use crate::math::ShCoeffs;
use crate::math::grid::good_fft_size;
use serde::Serialize;
use std::f64::consts::PI;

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
    pub degree: usize,
    pub volume: f64,
    pub area: f64,
    /// Relative difference of the area between the last two grids.
    pub area_convergence: f64,
    /// Centroid in the input frame (origin O + offset).
    pub centroid: [f64; 3],
    /// Inertia tensor about the centroid, unit density.
    pub inertia: [[f64; 3]; 3],
    /// Ascending.
    pub principal_moments: [f64; 3],
    /// Unit axes, one per principal moment.
    pub principal_axes: [[f64; 3]; 3],
    pub r_min: f64,
    pub r_max: f64,
    pub equivalent_diameter: f64,
    pub length: f64,
    pub width: f64,
    pub thickness: f64,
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
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn fib_dirs(n: usize) -> Vec<[f64; 3]> {
    let ga = PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let t = ga * i as f64;
            [r * t.cos(), r * t.sin(), z]
        })
        .collect()
}

/// A point set in structure-of-arrays layout, for fast extents along directions.
struct PointsSoa {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

impl PointsSoa {
    fn new(points: &[[f64; 3]]) -> Self {
        PointsSoa {
            x: points.iter().map(|p| p[0]).collect(),
            y: points.iter().map(|p| p[1]).collect(),
            z: points.iter().map(|p| p[2]).collect(),
        }
    }

    /// Indices of the lowest and highest points along each direction.
    fn extreme_points(&self, dirs: &[[f64; 3]]) -> Vec<(usize, usize)> {
        let mut out = Vec::with_capacity(dirs.len());
        for chunk in dirs.chunks(8) {
            let mut d = [[0.0; 8]; 3];
            for (k, v) in chunk.iter().enumerate() {
                for a in 0..3 {
                    d[a][k] = v[a];
                }
            }
            let e = extents8(&self.x, &self.y, &self.z, &d);
            for (&lo, &hi) in e[2].iter().zip(&e[3]).take(chunk.len()) {
                out.push((lo as usize, hi as usize));
            }
        }
        out
    }
}

/// For 8 directions at once (lane k ↔ `d[k]`): min and max of p·d over the points and the
/// indices where they occur (first occurrence).
#[inline(always)]
fn extents8_impl<F: crate::math::simd::MulAdd>(
    x: &[f64],
    y: &[f64],
    z: &[f64],
    d: &[[f64; 8]; 3],
) -> [[f64; 8]; 4] {
    const L: usize = 8;
    let (mut lo, mut hi) = ([f64::INFINITY; L], [f64::NEG_INFINITY; L]);
    // indices carried as f64 (exact below 2^53) so the selects stay in one register type
    let (mut ilo, mut ihi) = ([0.0f64; L], [0.0f64; L]);
    for (i, ((&xi, &yi), &zi)) in x.iter().zip(y).zip(z).enumerate() {
        let fi = i as f64;
        for k in 0..L {
            let v = F::fma(d[0][k], xi, F::fma(d[1][k], yi, d[2][k] * zi));
            if v < lo[k] {
                lo[k] = v;
                ilo[k] = fi;
            }
            if v > hi[k] {
                hi[k] = v;
                ihi[k] = fi;
            }
        }
    }
    [lo, hi, ilo, ihi]
}

crate::dispatch_kernel!(fn extents8(x: &[f64], y: &[f64], z: &[f64], d: &[[f64; 8]; 3]) -> [[f64; 8]; 4] => extents8_impl);

/// Convex hull (counter-clockwise, Andrew's monotone chain) of 2-D points.
fn hull_2d(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let turn = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while h.len() >= start + 2 && turn(h[h.len() - 2], h[h.len() - 1], p) <= 0.0 {
                h.pop();
            }
            h.push(p);
        }
        h.pop();
    }
    h
}

/// Width of a 2-D point set along the unit direction (cos a, sin a).
fn width_2d(pts: &[[f64; 2]], a: f64) -> f64 {
    let (s, c) = a.sin_cos();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in pts {
        let v = c * p[0] + s * p[1];
        lo = lo.min(v);
        hi = hi.max(v);
    }
    hi - lo
}

/// Length, width, thickness of a point set (Bullard & Garboczi 2013 / ASTM D 4791).
pub fn dimensions(points: &[[f64; 3]]) -> (f64, f64, f64) {
    if points.len() < 2 {
        return (0.0, 0.0, 0.0);
    }
    let soa = PointsSoa::new(points);
    // candidates: extreme points over many directions, then the exact diameter among them
    let mut cand: Vec<usize> = Vec::new();
    for (a, b) in soa.extreme_points(&fib_dirs(300)) {
        cand.push(a);
        cand.push(b);
    }
    cand.sort_unstable();
    cand.dedup();
    let (mut best, mut pa, mut pb) = (0.0, 0, 0);
    for (x, &i) in cand.iter().enumerate() {
        for &k in &cand[x + 1..] {
            let d = [
                points[i][0] - points[k][0],
                points[i][1] - points[k][1],
                points[i][2] - points[k][2],
            ];
            let l2 = dot(d, d);
            if l2 > best {
                best = l2;
                pa = i;
                pb = k;
            }
        }
    }
    let length = best.sqrt();
    let lv = [
        (points[pa][0] - points[pb][0]) / length,
        (points[pa][1] - points[pb][1]) / length,
        (points[pa][2] - points[pb][2]) / length,
    ];
    // orthonormal frame ⊥ L
    let helper = if lv[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let mut e1 = cross(lv, helper);
    let n1 = dot(e1, e1).sqrt();
    e1 = [e1[0] / n1, e1[1] / n1, e1[2] / n1];
    let e2 = cross(lv, e1);
    // widths ⊥ L are those of the projection on the plane (e1, e2), attained at its hull
    let hull = hull_2d(points.iter().map(|p| [dot(*p, e1), dot(*p, e2)]).collect());
    let steps = 180;
    let mut bw = (0.0, 0.0);
    for k in 0..steps {
        let a = PI * k as f64 / steps as f64;
        let w = width_2d(&hull, a);
        if w > bw.0 {
            bw = (w, a);
        }
    }
    // golden-section refinement around the best angle
    let (mut lo, mut hi) = (bw.1 - PI / steps as f64, bw.1 + PI / steps as f64);
    let gr = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..30 {
        let a1 = hi - gr * (hi - lo);
        let a2 = lo + gr * (hi - lo);
        if width_2d(&hull, a1) > width_2d(&hull, a2) {
            hi = a2;
        } else {
            lo = a1;
        }
    }
    let am = 0.5 * (lo + hi);
    let wm = width_2d(&hull, am);
    let (width, aw) = if wm > bw.0 { (wm, am) } else { bw };
    let thick = width_2d(&hull, aw + 0.5 * PI);
    (length, width, thick)
}

fn sym_eigen(m: [[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let mat = nalgebra::Matrix3::from_fn(|i, j| m[i][j]);
    let eig = nalgebra::SymmetricEigen::new(mat);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let mut vals = [0.0; 3];
    let mut axes = [[0.0; 3]; 3];
    for (o, &i) in idx.iter().enumerate() {
        vals[o] = eig.eigenvalues[i];
        let col = eig.eigenvectors.column(i);
        // sign convention: largest component positive
        let mut v = [col[0], col[1], col[2]];
        let big = (0..3)
            .max_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs()))
            .unwrap_or(0);
        if v[big] < 0.0 {
            v = [-v[0], -v[1], -v[2]];
        }
        axes[o] = v;
    }
    (vals, axes)
}

/// Volume (Eq. 14) of the expansion `c`, exact (grid for degree 3K).
pub fn volume(c: &ShCoeffs) -> f64 {
    volume_on(c, &Grid::for_band(3 * c.degree(), c.degree()))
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
    let mut grid = Grid::for_band(band, k);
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
        let next_grid = Grid::with_shape(nlat, good_fft_size(2 * nlat), k);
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
    let (principal_moments, principal_axes) = sym_eigen(inertia);
    let deq = (6.0 * v / PI).cbrt();
    let area = cur.area;
    let (length, width, thickness) = if opts.dimensions {
        // surface points on a grid of ~2K+ rings: spacing small enough for 1e-4-level calipers
        let pg = Grid::with_shape((2 * k + 8).max(48), good_fft_size((4 * k + 16).max(96)), k);
        let pts = surface_sums(&c, &pg, true).points;
        dimensions(&pts)
    } else {
        (f64::NAN, f64::NAN, f64::NAN)
    };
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
/// grid (per-degree contributions, prefix sums). Returns (volumes, areas, area convergence).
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
    let mut prev: Option<Vec<f64>> = None;
    loop {
        let grid = Grid::with_shape(nlat, good_fft_size((2 * nlat).max(3 * n + 1)), n);
        let (vol, area) = by_degree_volume_area(c, &grid);
        if let Some(pa) = prev {
            let conv = area
                .iter()
                .zip(&pa)
                .map(|(a, b)| ((a - b) / a).abs())
                .fold(0.0, f64::max);
            if std::env::var("SHAPE_DEBUG").is_ok() {
                eprintln!("by-degree nlat {nlat} conv {conv:e}");
            }
            if conv <= area_rel_tol {
                return Ok((vol, area, conv));
            }
        }
        prev = Some(area);
        nlat = (nlat * 3).div_ceil(2);
        if nlat > max_nlat {
            return Err(ShapeError::NotCertified(format!(
                "areas did not converge to {area_rel_tol:e} within {max_nlat} rings"
            )));
        }
    }
}
