//! The whole fit of a mesh or point cloud already read: prepare → (align) → fit → report.
//! Reading the file is `shtool::api::fit_file` (or `io::mesh::read` then [`fit_loaded`]).

use super::FitError;
use super::align::{self, Alignment};
use super::lsq::{self, LsqOptions, Residuals};
use super::prepare::{self, CentreKind, MeshFacts, Prepared};
use super::quadrature::{self, grid_band_limit};
use super::report::{self, DegreeRow, FitReport};
use super::sh::ShCoeffs;
use crate::mesh::{Bvh, Loaded, StarReport, V3};
use crate::shape::InvalidOption;
use crate::shape::options::{check_f64, check_usize};
use serde::Serialize;
use std::time::Instant;

/// Share of unseen directions above which a point cloud is called a partial scan.
pub const PARTIAL_THRESHOLD: f64 = 0.1;

/// Fit method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FitMethod {
    /// Ray casting to a Gauss–Legendre grid, then quadrature (meshes only).
    Quadrature,
    /// Least squares on the vertices or points.
    Lsq,
}

/// Options of a fit.
#[derive(Debug, Clone)]
pub struct FitOptions {
    /// Degree N of the fitted expansion.
    pub degree: usize,
    /// `None`: quadrature for meshes, least squares for point clouds.
    pub method: Option<FitMethod>,
    /// Rotate the scan to its principal axes before fitting ([`super::align`]).
    pub align: bool,
    /// Keep only the largest connected body of a mesh.
    pub largest_component: bool,
    /// Fail (instead of warning) when the scan is not star-shaped from its centre or is partial.
    pub strict: bool,
    /// Multiply input coordinates by this.
    pub scale: f64,
    /// Name of the length unit of the output (after scaling); recorded only.
    pub units: Option<String>,
    /// Grid band limit / degree for the quadrature fit.
    pub oversampling: f64,
    /// Share of ray directions crossing more than once (or missing) above which the input is
    /// called not star-shaped.
    pub star_threshold: f64,
    /// Degrees for the report table (empty: no report).
    pub report_degrees: Vec<usize>,
    /// Least squares: Tikhonov weight on the surface roughness ([`super::lsq::LsqOptions::tikhonov`]).
    pub tikhonov: f64,
    /// Least squares: choose the degree ≤ `degree` by held-out error among these.
    pub select_degrees: Option<Vec<usize>>,
    /// Fit about this point (input coordinates after scaling) instead of the centroid.
    pub centre: Option<[f64; 3]>,
    /// Least squares: Huber-weighted re-fits against outlying points (0: plain least squares).
    pub robust_iters: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            degree: 20,
            method: None,
            align: false,
            largest_component: false,
            strict: false,
            scale: 1.0,
            units: None,
            oversampling: 2.0,
            star_threshold: 0.01,
            report_degrees: Vec::new(),
            tikhonov: 1e-9,
            select_degrees: None,
            centre: None,
            robust_iters: 0,
        }
    }
}

/// Highest degree of a fit (quadrature grids of band limit ≤ 16 × 200).
pub const MAX_FIT_DEGREE: usize = 200;

/// Highest degree of a least-squares fit: its normal matrix has (N + 1)⁴ entries (0.83 GB at
/// N = 100) and its Cholesky factorisation (N + 1)⁶/3 flops.
pub const MAX_LSQ_DEGREE: usize = 100;

impl FitOptions {
    /// Every numeric option in range: `degree` ≤ [`MAX_FIT_DEGREE`] (≤ [`MAX_LSQ_DEGREE`] for
    /// least squares), `scale` finite and positive, `oversampling` in [1, 16], `star_threshold`
    /// in [0, 1], `report_degrees` and `select_degrees` within the same limits (selected ≤
    /// `degree`), `tikhonov` finite and ≥ 0, `centre` finite, `robust_iters` ≤ 100.
    pub fn validate(&self) -> Result<(), InvalidOption> {
        let lsq = self.method == Some(FitMethod::Lsq);
        let dmax = if lsq { MAX_LSQ_DEGREE } else { MAX_FIT_DEGREE };
        check_usize("degree", self.degree, 0, dmax)?;
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err(InvalidOption::new(
                "scale",
                self.scale,
                "a finite positive number",
            ));
        }
        check_f64("oversampling", self.oversampling, 1.0, 16.0)?;
        check_f64("star_threshold", self.star_threshold, 0.0, 1.0)?;
        for &k in &self.report_degrees {
            check_usize("report_degrees", k, 0, dmax)?;
        }
        if let Some(sel) = &self.select_degrees {
            if sel.is_empty() {
                return Err(InvalidOption::new(
                    "select_degrees",
                    "[]",
                    "at least one degree",
                ));
            }
            for &k in sel {
                check_usize("select_degrees", k, 0, self.degree.min(MAX_LSQ_DEGREE))?;
            }
        }
        if !(self.tikhonov.is_finite() && self.tikhonov >= 0.0) {
            return Err(InvalidOption::new(
                "tikhonov",
                self.tikhonov,
                "a finite number ≥ 0",
            ));
        }
        if let Some(c) = self.centre
            && c.iter().any(|x| !x.is_finite())
        {
            return Err(InvalidOption::new(
                "centre",
                format!("{c:?}"),
                "three finite numbers",
            ));
        }
        check_usize("robust_iters", self.robust_iters, 0, 100)?;
        Ok(())
    }
}

/// Everything recorded about a fit besides the coefficients.
#[derive(Debug, Clone, Serialize)]
pub struct FitMeta {
    /// The input, as given (a path or a name).
    pub source: String,
    /// The method used.
    pub method: FitMethod,
    /// Degree N of the coefficients.
    pub degree: usize,
    /// Band limit of the quadrature grid (quadrature fits only).
    pub grid_band_limit: Option<usize>,
    /// Length unit of the coordinates, as given by the user (recorded only).
    pub units: Option<String>,
    /// Factor the input coordinates were multiplied by.
    pub scale: f64,
    /// Centre in input coordinates (after scaling); the coefficients describe r about it.
    pub centre: [f64; 3],
    /// How the centre was chosen.
    pub centre_kind: CentreKind,
    /// The principal-axis rotation, when the fit was aligned.
    pub alignment: Option<Alignment>,
    /// Star-shapedness from the fit's grid rays (solid-angle weighted).
    pub star: Option<StarReport>,
    /// The same figures from 2000 near-uniform (Fibonacci) rays, plain counts — comparable to
    /// the table in the scans' README.
    pub star_uniform: Option<StarReport>,
    /// Point clouds: direction coverage and single-valuedness of the points.
    pub coverage: Option<crate::mesh::coverage::Coverage>,
    /// Radial residuals at the input vertices or points.
    pub residuals: Residuals,
    /// Volume of the fitted SH surface (Eq. 14).
    pub volume_sh: f64,
    /// Facts about the prepared mesh (meshes only).
    pub mesh: Option<MeshFacts>,
    /// Everything the fit noticed but did not refuse.
    pub warnings: Vec<String>,
    /// Wall-clock time of the fit, seconds.
    pub seconds: f64,
}

/// Result of a fit.
#[derive(Debug, Clone)]
pub struct FitOutput {
    /// Coefficients of r about `meta.centre`.
    pub coeffs: ShCoeffs,
    /// What is known about the fit.
    pub meta: FitMeta,
    /// The error table by degree, when `report_degrees` was given.
    pub report: Option<FitReport>,
}

fn star_problem(s: &StarReport, facts: &MeshFacts, o: &FitOptions) -> Option<(String, String)> {
    let multi = s.multi_crossing_fraction > o.star_threshold;
    let holes = s.no_hit_fraction > o.star_threshold;
    if !multi && !holes {
        return None;
    }
    let mut what = Vec::new();
    if multi {
        what.push(format!(
            "{:.1} % of the directions cross the surface more than once (up to {} times)",
            100.0 * s.multi_crossing_fraction,
            s.max_crossings
        ));
    }
    if holes {
        what.push(format!(
            "{:.1} % of the directions hit nothing",
            100.0 * s.no_hit_fraction
        ));
    }
    let mut advice = Vec::new();
    if facts.components_in > 1 && !facts.largest_component_only {
        advice.push(format!(
            "the scan has {} separate bodies: try --largest-component",
            facts.components_in
        ));
    }
    if facts.topology.holes > 0 {
        advice.push(format!(
            "the mesh has {} holes ({} boundary edges): close them in a mesh editor",
            facts.topology.holes, facts.topology.boundary_edges
        ));
    }
    if advice.is_empty() {
        advice.push(
            "the particle itself has overhangs seen from its centre; without --strict the fit uses the outermost crossing (a star-shaped hull of the particle)"
                .into(),
        );
    }
    Some((what.join("; "), advice.join("; ")))
}

/// Fit what a file held. `source` names it in messages.
pub fn fit_loaded(loaded: Loaded, source: &str, o: &FitOptions) -> Result<FitOutput, FitError> {
    let t0 = Instant::now();
    o.validate()?;
    match loaded {
        Loaded::Mesh(mut m) => {
            m.normals = None;
            if o.scale != 1.0 {
                m.scale(o.scale);
            }
            let mut prep = prepare::prepare_about(m, o.largest_component, o.centre.map(V3::from))?;
            let alignment = o.align.then(|| {
                let a = align::mesh_axes(&prep.mesh, prep.facts.topology.watertight);
                align::rotate(&mut prep.mesh.vertices, &a);
                prep.bvh = Bvh::build(&prep.mesh);
                a
            });
            fit_mesh(prep, alignment, source, o, t0)
        }
        Loaded::Points(pc) => {
            if o.method == Some(FitMethod::Quadrature) {
                return Err(FitError::Mesh(crate::mesh::MeshError::NoFaces));
            }
            let mut pts = pc.points;
            if o.scale != 1.0 {
                pts.iter_mut().for_each(|p| *p *= o.scale);
            }
            let c = o
                .centre
                .map(V3::from)
                .unwrap_or_else(|| pts.iter().sum::<V3>() / pts.len() as f64);
            pts.iter_mut().for_each(|p| *p -= c);
            let alignment = o.align.then(|| {
                let a = align::point_axes(&pts);
                align::rotate(&mut pts, &a);
                a
            });
            fit_points(pts, c, alignment, source, o, t0)
        }
    }
}

fn fit_mesh(
    prep: Prepared,
    alignment: Option<Alignment>,
    source: &str,
    o: &FitOptions,
    t0: Instant,
) -> Result<FitOutput, FitError> {
    let method = o.method.unwrap_or(FitMethod::Quadrature);
    let mut warnings = Vec::new();
    if !prep.facts.topology.watertight {
        warnings.push(format!(
            "the mesh is not watertight ({} boundary edges in {} holes, {} non-manifold edges): centre is the area-weighted surface centroid and the mesh volume is approximate",
            prep.facts.topology.boundary_edges,
            prep.facts.topology.holes,
            prep.facts.topology.non_manifold_edges
        ));
    }
    if prep.facts.components_in > 1 && !o.largest_component {
        warnings.push(format!(
            "the mesh has {} separate bodies; --largest-component keeps only the largest",
            prep.facts.components_in
        ));
    }
    // Star-shapedness from the grid rays of the requested fit (or a degree-20 grid for lsq).
    let (coeffs, star, grid) = match method {
        FitMethod::Quadrature => {
            let (c, s) = quadrature::fit(&prep.bvh, o.degree, o.oversampling)?;
            (c, s.star, Some(grid_band_limit(o.degree, o.oversampling)))
        }
        FitMethod::Lsq => {
            let s = quadrature::cast(&prep.bvh, super::sh::RayGrid::for_band_limit(40))?;
            let w = vertex_areas(&prep.mesh);
            let f = lsq::fit_points(&prep.mesh.vertices, Some(&w), &lsq_opts(o))?;
            (f.coeffs, s.star, None)
        }
    };
    if let Some((what, advice)) = star_problem(&star, &prep.facts, o) {
        if o.strict {
            return Err(FitError::NotStarShaped { what, advice });
        }
        warnings.push(format!("not star-shaped from the centre: {what}; {advice}"));
    } else if star.no_hit_fraction > 0.0 {
        warnings.push(format!(
            "{:.2} % of the ray directions hit nothing (holes); those radii were filled from neighbouring rays",
            100.0 * star.no_hit_fraction
        ));
    }
    let residuals = lsq::residuals(&coeffs, &prep.mesh.vertices);
    let volume_sh = crate::shape::volume(&coeffs);
    let seconds_fit = t0.elapsed().as_secs_f64();
    let mut meta = FitMeta {
        source: source.to_string(),
        method,
        degree: coeffs.degree(),
        grid_band_limit: grid,
        units: o.units.clone(),
        scale: o.scale,
        centre: prep.facts.centre,
        centre_kind: prep.facts.centre_kind,
        alignment,
        star: Some(star),
        star_uniform: Some(crate::mesh::star_report(&prep.bvh, V3::zeros(), 2000)),
        coverage: None,
        residuals,
        volume_sh,
        mesh: Some(prep.facts.clone()),
        warnings,
        seconds: seconds_fit,
    };
    let report = (!o.report_degrees.is_empty()).then(|| mesh_report(&prep, &meta, o));
    meta.seconds = t0.elapsed().as_secs_f64();
    Ok(FitOutput {
        coeffs,
        meta,
        report,
    })
}

fn lsq_opts(o: &FitOptions) -> LsqOptions {
    LsqOptions {
        degree: o.degree,
        tikhonov: o.tikhonov,
        select: o.select_degrees.clone(),
        robust_iters: o.robust_iters,
    }
}

/// A third of the area of the faces around each vertex.
pub fn vertex_areas(m: &crate::mesh::TriMesh) -> Vec<f64> {
    let mut w = vec![0.0; m.vertices.len()];
    for (fi, f) in m.faces.iter().enumerate() {
        let [a, b, c] = m.tri(fi);
        let ar = (b - a).cross(&(c - a)).norm() / 6.0;
        for &v in f {
            w[v as usize] += ar;
        }
    }
    w
}

fn mesh_report(prep: &Prepared, meta: &FitMeta, o: &FitOptions) -> FitReport {
    let t0 = Instant::now();
    let watertight = prep.facts.topology.watertight;
    let vmesh = watertight.then_some(prep.facts.volume);
    let mut rows = Vec::new();
    let mut warnings = meta.warnings.clone();
    let w = vertex_areas(&prep.mesh);
    // least squares: one accumulation at the largest degree serves every row (its time is
    // added to each row's fit_seconds)
    let kmax = o.report_degrees.iter().copied().max().unwrap_or(0);
    let mut shared: Option<(lsq::Normal, f64)> = None;
    for &k in &o.report_degrees {
        let tk = Instant::now();
        let (c, star, g) = match meta.method {
            FitMethod::Quadrature => {
                let (c, s) = match quadrature::fit(&prep.bvh, k, o.oversampling) {
                    Ok(x) => x,
                    Err(e) => {
                        warnings.push(format!("report degree {k} left out: {e}"));
                        continue;
                    }
                };
                (c, Some(s.star), grid_band_limit(k, o.oversampling))
            }
            FitMethod::Lsq => {
                let ne = shared.get_or_insert_with(|| {
                    let t = Instant::now();
                    let mut ne = lsq::Normal::new(kmax);
                    ne.add_par(&prep.mesh.vertices, &w);
                    (ne, t.elapsed().as_secs_f64())
                });
                match ne.0.solve(k, o.tikhonov) {
                    Ok(c) => (c, None, 0),
                    Err(e) => {
                        warnings.push(format!("report degree {k} left out: {e}"));
                        continue;
                    }
                }
            }
        };
        let secs = tk.elapsed().as_secs_f64() + shared.as_ref().map(|s| s.1).unwrap_or(0.0);
        let (rms, max, dist, vol) =
            report::measure(&c, &prep.mesh.vertices, Some((&prep.mesh, &prep.bvh)));
        if dist.is_none() {
            warnings.push(format!(
                "report degree {k}: a closest-point query failed; surface distances left out"
            ));
        }
        rows.push(DegreeRow {
            degree: k,
            grid_band_limit: g,
            fit_seconds: secs,
            rms_radial: rms,
            max_radial: max,
            mean_sh_to_mesh: dist.map(|d| d.0),
            mean_mesh_to_sh: dist.map(|d| d.1),
            symmetric_mean_distance: dist.map(|d| 0.5 * (d.0 + d.1)),
            hausdorff: dist.map(|d| d.2),
            volume_sh: vol,
            volume_mesh: vmesh,
            volume_rel_error: vmesh.map(|v| (vol - v) / v),
            star,
        });
    }
    let vol_eq = vmesh.unwrap_or(meta.volume_sh).abs();
    FitReport {
        source: meta.source.clone(),
        method: format!("{:?}", meta.method).to_lowercase(),
        units: o.units.clone(),
        equivalent_radius: (3.0 * vol_eq / (4.0 * std::f64::consts::PI)).cbrt(),
        rows,
        warnings,
        mesh: Some(prep.facts.clone()),
        heldout: Vec::new(),
        total_seconds: t0.elapsed().as_secs_f64(),
    }
}

fn fit_points(
    pts: Vec<V3>,
    centre: V3,
    alignment: Option<Alignment>,
    source: &str,
    o: &FitOptions,
    t0: Instant,
) -> Result<FitOutput, FitError> {
    for &k in &o.report_degrees {
        check_usize("report_degrees", k, 0, MAX_LSQ_DEGREE)?;
    }
    let cov = crate::mesh::coverage::coverage(&pts);
    let mut warnings = vec![
        "point cloud: the centre is the mean of the points (not a volume centroid); crossings cannot be counted without faces, see `coverage`".to_string(),
    ];
    if cov.empty_fraction > PARTIAL_THRESHOLD {
        let what = format!(
            "the points cover only {:.0} % of the directions from their centre ({:.0} % of the sphere is unseen): a partial scan, not a closed particle",
            100.0 * (1.0 - cov.empty_fraction),
            100.0 * cov.empty_fraction
        );
        let advice =
            "the fit would extrapolate over the unseen part; scan the particle from all sides"
                .to_string();
        if o.strict {
            return Err(FitError::PartialScan { what, advice });
        }
        warnings.push(format!("{what}; {advice}"));
    }
    if cov.multi_valued_fraction > 0.1 {
        warnings.push(format!(
            "in {:.0} % of the direction bins the points' radii spread by more than 30 %: the cloud is not single-valued from its centre (overhangs, interior points or several layers); the fit is a mean surface (try --robust)",
            100.0 * cov.multi_valued_fraction
        ));
    }
    let f = lsq::fit_points(&pts, None, &lsq_opts(o))?;
    let volume_sh = crate::shape::volume(&f.coeffs);
    let mut meta = FitMeta {
        source: source.to_string(),
        method: FitMethod::Lsq,
        degree: f.coeffs.degree(),
        grid_band_limit: None,
        units: o.units.clone(),
        scale: o.scale,
        centre: [centre.x, centre.y, centre.z],
        centre_kind: if o.centre.is_some() {
            CentreKind::Given
        } else {
            CentreKind::PointMean
        },
        alignment,
        star: None,
        star_uniform: None,
        coverage: Some(cov),
        residuals: f.residuals,
        volume_sh,
        mesh: None,
        warnings,
        seconds: 0.0,
    };
    let report = (!o.report_degrees.is_empty()).then(|| {
        let tr = Instant::now();
        let mut rows = Vec::new();
        let mut warnings = meta.warnings.clone();
        let kmax = o.report_degrees.iter().copied().max().unwrap_or(0);
        let ta = Instant::now();
        let mut ne = lsq::Normal::new(kmax);
        ne.add_par(&pts, &vec![1.0; pts.len()]);
        let acc = ta.elapsed().as_secs_f64();
        for &k in &o.report_degrees {
            let tk = Instant::now();
            let c = match ne.solve(k, o.tikhonov) {
                Ok(c) => c,
                Err(e) => {
                    warnings.push(format!("report degree {k} left out: {e}"));
                    continue;
                }
            };
            let secs = tk.elapsed().as_secs_f64() + acc;
            let res = lsq::residuals(&c, &pts);
            // one-sided: points → SH surface
            let shm = report::sh_mesh(&c, report::distance_rings(k));
            let shb = Bvh::build(&shm);
            let (mut s, mut mx, mut failed) = (0.0, 0.0f64, 0usize);
            for p in &pts {
                match shb.closest(*p) {
                    Some(x) => {
                        let d = x.0.sqrt();
                        s += d;
                        mx = mx.max(d);
                    }
                    None => failed += 1,
                }
            }
            let dist_ok = failed == 0;
            if !dist_ok {
                warnings.push(format!(
                    "report degree {k}: {failed} closest-point queries failed; distances left out"
                ));
            }
            rows.push(DegreeRow {
                degree: k,
                grid_band_limit: 0,
                fit_seconds: secs,
                rms_radial: res.rms,
                max_radial: res.max,
                mean_sh_to_mesh: None,
                mean_mesh_to_sh: dist_ok.then(|| s / pts.len() as f64),
                symmetric_mean_distance: None,
                hausdorff: dist_ok.then_some(mx),
                volume_sh: crate::shape::volume(&c),
                volume_mesh: None,
                volume_rel_error: None,
                star: None,
            });
        }
        FitReport {
            source: source.to_string(),
            method: "lsq".into(),
            units: o.units.clone(),
            equivalent_radius: (3.0 * volume_sh.abs() / (4.0 * std::f64::consts::PI)).cbrt(),
            rows,
            warnings,
            mesh: None,
            heldout: f.heldout.clone(),
            total_seconds: tr.elapsed().as_secs_f64(),
        }
    });
    meta.seconds = t0.elapsed().as_secs_f64();
    Ok(FitOutput {
        coeffs: f.coeffs,
        meta,
        report,
    })
}
