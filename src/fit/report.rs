//! Fit reports: for each degree, radial residuals at the input vertices, the symmetric surface
//! distance between the SH surface and the input mesh, volumes, star-shapedness and time.

use super::sh::{self, ShCoeffs};
use crate::mesh::{Bvh, StarReport, TriMesh, V3, shsurface::radial_mesh};
use serde::Serialize;

/// One row of the "run time against error" table.
#[derive(Debug, Clone, Serialize)]
pub struct DegreeRow {
    pub degree: usize,
    pub grid_band_limit: usize,
    /// Time of the fit itself (ray casting + analysis, or least squares), seconds.
    pub fit_seconds: f64,
    /// RMS of r_SH − |v| over the input vertices (input units).
    pub rms_radial: f64,
    pub max_radial: f64,
    /// Mean distance from SH-surface sample points to the input mesh.
    pub mean_sh_to_mesh: Option<f64>,
    /// Mean distance from input vertices to the SH surface.
    pub mean_mesh_to_sh: Option<f64>,
    /// (mean_sh_to_mesh + mean_mesh_to_sh) / 2.
    pub symmetric_mean_distance: Option<f64>,
    /// Largest of the two one-sided maximum distances (Hausdorff distance).
    pub hausdorff: Option<f64>,
    pub volume_sh: f64,
    pub volume_mesh: Option<f64>,
    /// (V_SH − V_mesh)/V_mesh.
    pub volume_rel_error: Option<f64>,
    pub star: Option<StarReport>,
}

/// Rings of the SH mesh used to measure surface distances at degree `k`.
pub fn distance_rings(k: usize) -> usize {
    (3 * k + 2).max(48)
}

/// Mesh of the SH surface (closed, outward, with normals).
pub fn sh_mesh(c: &ShCoeffs, rings: usize) -> TriMesh {
    let mut sc = sh::Scratch::default();
    let cell = std::cell::RefCell::new(&mut sc);
    radial_mesh(rings, |t, p| {
        let mut s = cell.borrow_mut();
        if t <= 0.0 || t >= std::f64::consts::PI {
            let ct = t.cos();
            (sh::eval_cs(c, ct, 0.0, 0.0, &mut s), 0.0, 0.0)
        } else {
            sh::eval_grad(c, t, p, &mut s)
        }
    })
}

fn one_sided(from: &[V3], to: &Bvh) -> (f64, f64) {
    let (mut s, mut mx) = (0.0, 0.0f64);
    for p in from {
        if let Some((d2, _, _)) = to.closest(*p) {
            let d = d2.sqrt();
            s += d;
            mx = mx.max(d);
        }
    }
    (s / from.len().max(1) as f64, mx)
}

/// Metrics of coefficients `c` against the input (`mesh` centred at the origin, or `points`).
pub fn measure(
    c: &ShCoeffs,
    points: &[V3],
    mesh: Option<(&TriMesh, &Bvh, Option<f64>)>,
) -> (f64, f64, Option<(f64, f64, f64)>, f64) {
    let res = super::lsq::residuals(c, points);
    let vol = sh::volume(c);
    let dist = mesh.map(|(_, bvh, _)| {
        let shm = sh_mesh(c, distance_rings(c.degree()));
        let shb = Bvh::build(&shm);
        let (a, amax) = one_sided(&shm.vertices, bvh);
        let (b, bmax) = one_sided(points, &shb);
        (a, b, amax.max(bmax))
    });
    (res.rms, res.max, dist, vol)
}

/// A full report.
#[derive(Debug, Clone, Serialize)]
pub struct FitReport {
    pub source: String,
    pub method: String,
    pub units: Option<String>,
    /// Radius of the sphere of equal volume (or of the SH volume for point clouds).
    pub equivalent_radius: f64,
    pub rows: Vec<DegreeRow>,
    pub warnings: Vec<String>,
    pub mesh: Option<super::prepare::MeshFacts>,
    /// (degree, held-out RMS) of the least-squares degree selection.
    pub heldout: Vec<(usize, f64)>,
    pub total_seconds: f64,
}
