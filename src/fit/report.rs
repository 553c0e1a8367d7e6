//! Fit reports: for each degree, radial residuals at the input vertices, the symmetric surface
//! distance between the SH surface and the input mesh, volumes, star-shapedness and time.

use super::FitError;
use super::sh::ShCoeffs;
use crate::mesh::{Bvh, StarReport, TriMesh, V3, shsurface::radial_mesh};
use crate::shape::InvalidOption;
use crate::shape::options::{check_f64, check_usize};
use serde::Serialize;

/// One row of the "run time against error" table.
#[derive(Debug, Clone, Serialize)]
pub struct DegreeRow {
    /// Degree K of this row.
    pub degree: usize,
    /// Band limit of the quadrature grid the row was fitted on.
    pub grid_band_limit: usize,
    /// Time of the fit itself (ray casting + analysis, or least squares), seconds.
    pub fit_seconds: f64,
    /// RMS of r_SH − |v| over the input vertices (input units).
    pub rms_radial: f64,
    /// Largest |r_SH − |v|| over the input vertices.
    pub max_radial: f64,
    /// Mean distance from SH-surface sample points to the input mesh.
    pub mean_sh_to_mesh: Option<f64>,
    /// Mean distance from input vertices to the SH surface.
    pub mean_mesh_to_sh: Option<f64>,
    /// (mean_sh_to_mesh + mean_mesh_to_sh) / 2.
    pub symmetric_mean_distance: Option<f64>,
    /// Largest of the two one-sided maximum distances (Hausdorff distance).
    pub hausdorff: Option<f64>,
    /// Volume of the SH surface at degree K (Eq. 14).
    pub volume_sh: f64,
    /// Enclosed volume of the input mesh (meshes only).
    pub volume_mesh: Option<f64>,
    /// (V_SH − V_mesh)/V_mesh.
    pub volume_rel_error: Option<f64>,
    /// Star-shapedness of this row's grid rays.
    pub star: Option<StarReport>,
}

/// Rings of the SH mesh used to measure surface distances at degree `k`.
pub fn distance_rings(k: usize) -> usize {
    (3 * k + 2).max(48)
}

/// Mesh of the SH surface (closed, outward, with normals from the analytic gradient of the
/// math core's [`crate::math::PointEvaluator`]).
pub fn sh_mesh(c: &ShCoeffs, rings: usize) -> TriMesh {
    let ev = crate::math::PointEvaluator::new(c);
    radial_mesh(rings, |t, p| {
        let g = ev.eval_grad(t, p);
        (g.r, g.dr_dtheta, g.dr_dphi)
    })
}

/// Options of [`sh_mesh_to_tolerance`].
#[derive(Debug, Clone, Copy)]
pub struct ShMeshOptions {
    /// Latitude rings (2R longitudes each); `None`: the fewest that meet `volume_rel_tol`.
    pub rings: Option<usize>,
    /// Largest accepted |V_mesh − V_SH| / V_SH when the rings are chosen.
    pub volume_rel_tol: f64,
}

impl Default for ShMeshOptions {
    fn default() -> Self {
        ShMeshOptions {
            rings: None,
            volume_rel_tol: 1e-4,
        }
    }
}

/// Most rings of an SH mesh (2 × 4096² vertices, about 0.8 GB with faces).
pub const MAX_MESH_RINGS: usize = 4096;

impl ShMeshOptions {
    /// `rings` in 2..=4096, `volume_rel_tol` in [1e-7, 0.1].
    pub fn validate(&self) -> Result<(), InvalidOption> {
        if let Some(r) = self.rings {
            check_usize("rings", r, 2, MAX_MESH_RINGS)?;
        }
        check_f64("volume_rel_tol", self.volume_rel_tol, 1e-7, 0.1)
    }
}

/// An SH mesh with the volume error it was accepted at.
#[derive(Debug, Clone)]
pub struct ShMesh {
    /// The closed, outward-oriented triangle mesh.
    pub mesh: TriMesh,
    /// Latitude rings used (2·rings longitudes each).
    pub rings: usize,
    /// Enclosed volume of the mesh.
    pub volume_mesh: f64,
    /// Exact volume of the expansion (Eq. 14).
    pub volume_sh: f64,
    /// |V_mesh − V_SH| / V_SH.
    pub volume_rel_error: f64,
}

/// The SH surface meshed finely enough that its volume is within `volume_rel_tol` of the
/// expansion's exact volume (the error falls as rings⁻²: the rings are raised by
/// √(error/tolerance) until it is met), or with exactly `rings` rings when given.
pub fn sh_mesh_to_tolerance(c: &ShCoeffs, o: &ShMeshOptions) -> Result<ShMesh, FitError> {
    o.validate()?;
    let volume_sh = crate::shape::volume(c);
    let mut rings = o.rings.unwrap_or((4 * c.degree()).max(64));
    loop {
        let mesh = sh_mesh(c, rings);
        let volume_mesh = crate::mesh::mass_properties::signed_volume(&mesh);
        let err = ((volume_mesh - volume_sh) / volume_sh).abs();
        if o.rings.is_some() || err <= o.volume_rel_tol {
            return Ok(ShMesh {
                mesh,
                rings,
                volume_mesh,
                volume_sh,
                volume_rel_error: err,
            });
        }
        if rings >= MAX_MESH_RINGS {
            return Err(FitError::NotConverged(format!(
                "the mesh volume is {err:.2e} off the SH volume at {rings} rings, above the tolerance {:.1e}; allow a larger --tolerance",
                o.volume_rel_tol
            )));
        }
        let grow = (1.1 * (err / o.volume_rel_tol).sqrt()).max(1.25);
        rings = ((rings as f64 * grow).ceil() as usize).min(MAX_MESH_RINGS);
    }
}

/// Area-weighted mean distance from the surface `from` to the surface in `to` (three-point
/// triangle rule: points at barycentric (2/3, 1/6, 1/6) and permutations, weight area/3 each),
/// and the maximum distance over those points and the vertices of `from`.
/// `None` if a closest-point query fails (an empty target), rather than counting it as 0.
fn one_sided(from: &TriMesh, to: &Bvh) -> Option<(f64, f64)> {
    let (mut s, mut ws, mut mx) = (0.0, 0.0, 0.0f64);
    let dist = |p: V3| to.closest(p).map(|x| x.0.sqrt());
    for f in 0..from.faces.len() {
        let [a, b, c] = from.tri(f);
        let w = (b - a).cross(&(c - a)).norm() / 6.0;
        for p in [
            a * (2.0 / 3.0) + (b + c) / 6.0,
            b * (2.0 / 3.0) + (a + c) / 6.0,
            c * (2.0 / 3.0) + (a + b) / 6.0,
        ] {
            let d = dist(p)?;
            s += w * d;
            ws += w;
            mx = mx.max(d);
        }
    }
    for v in &from.vertices {
        mx = mx.max(dist(*v)?);
    }
    Some((s / ws.max(f64::MIN_POSITIVE), mx))
}

/// Metrics of coefficients `c` against the input (`mesh` centred at the origin, or `points`):
/// (rms radial, max radial, (mean SH→mesh, mean mesh→SH, Hausdorff), SH volume). Surface
/// distances are area-weighted means over each surface (the SH surface is
/// meshed with [`distance_rings`] rings); `None` when a closest-point query failed.
pub fn measure(
    c: &ShCoeffs,
    points: &[V3],
    mesh: Option<(&TriMesh, &Bvh)>,
) -> (f64, f64, Option<(f64, f64, f64)>, f64) {
    let res = super::lsq::residuals(c, points);
    let vol = crate::shape::volume(c);
    let dist = mesh.and_then(|(m, bvh)| {
        let shm = sh_mesh(c, distance_rings(c.degree()));
        let shb = Bvh::build(&shm);
        let (a, amax) = one_sided(&shm, bvh)?;
        let (b, bmax) = one_sided(m, &shb)?;
        Some((a, b, amax.max(bmax)))
    });
    (res.rms, res.max, dist, vol)
}

/// A full report.
#[derive(Debug, Clone, Serialize)]
pub struct FitReport {
    /// The input, as given.
    pub source: String,
    /// The fit method's name.
    pub method: String,
    /// Length unit of the coordinates (recorded only).
    pub units: Option<String>,
    /// Radius of the sphere of equal volume (or of the SH volume for point clouds).
    pub equivalent_radius: f64,
    /// One row per requested degree.
    pub rows: Vec<DegreeRow>,
    /// Warnings of the fit.
    pub warnings: Vec<String>,
    /// Facts about the prepared mesh (meshes only).
    pub mesh: Option<super::prepare::MeshFacts>,
    /// (degree, held-out RMS) of the least-squares degree selection.
    pub heldout: Vec<(usize, f64)>,
    /// Wall-clock time of the fit and its report, seconds.
    pub total_seconds: f64,
}
