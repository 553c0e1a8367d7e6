//! Rotation to the principal axes of inertia, so that populations can be compared
//! independent of pose.
//!
//! Convention (recorded in every output as [`CONVENTION`]):
//! * inertia tensor of the solid (watertight meshes) or of the surface (open meshes, point
//!   clouds, unit areal density / unit point mass), about the fit centre;
//! * new x = axis of the **smallest** principal moment (the long axis), new z = axis of the
//!   **largest** moment (the short axis), y in between;
//! * signs: x and y point towards the positive third moment of the surface along them
//!   (Σ area·(c·e)³ > 0, the "heavier tail"); z = x × y (right-handed, det = +1);
//! * `rotation` has the new axes as rows: p_aligned = R (p − centre).

use crate::mesh::{TriMesh, V3, props};
use nalgebra::{Matrix3, SymmetricEigen};
use serde::Serialize;

pub const CONVENTION: &str = "rows of `rotation` are the principal axes in input coordinates; p_aligned = rotation · (p − centre); x: smallest principal moment (long axis), z: largest (short axis); x, y signed so that the surface's third moment along them is positive; z = x × y";

/// A principal-axis frame.
#[derive(Debug, Clone, Serialize)]
pub struct Alignment {
    pub rotation: [[f64; 3]; 3],
    /// Principal moments in the new x, y, z order (ascending).
    pub moments: [f64; 3],
    pub source: &'static str,
    pub convention: &'static str,
}

impl Alignment {
    pub fn matrix(&self) -> Matrix3<f64> {
        let r = &self.rotation;
        Matrix3::new(
            r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
        )
    }
}

fn frame(inertia: Matrix3<f64>, samples: &[(V3, f64)], source: &'static str) -> Alignment {
    let eig = SymmetricEigen::new(inertia);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let mut axes: Vec<V3> = idx
        .iter()
        .map(|&i| eig.eigenvectors.column(i).into())
        .collect();
    for e in axes.iter_mut().take(2) {
        let skew: f64 = samples.iter().map(|(p, w)| w * p.dot(e).powi(3)).sum();
        let flip = if skew.abs()
            > 1e-12
                * samples
                    .iter()
                    .map(|(p, w)| w * p.norm().powi(3))
                    .sum::<f64>()
        {
            skew < 0.0
        } else {
            // symmetric along e: make the largest component positive
            let k = e.iamax();
            e[k] < 0.0
        };
        if flip {
            *e = -*e;
        }
    }
    axes[2] = axes[0].cross(&axes[1]);
    Alignment {
        rotation: [
            [axes[0].x, axes[0].y, axes[0].z],
            [axes[1].x, axes[1].y, axes[1].z],
            [axes[2].x, axes[2].y, axes[2].z],
        ],
        moments: [
            eig.eigenvalues[idx[0]],
            eig.eigenvalues[idx[1]],
            eig.eigenvalues[idx[2]],
        ],
        source,
        convention: CONVENTION,
    }
}

fn inertia_from_cov(cov: Matrix3<f64>) -> Matrix3<f64> {
    Matrix3::identity() * cov.trace() - cov
}

/// Principal axes of a mesh centred at the origin.
pub fn mesh_axes(m: &TriMesh, watertight: bool) -> Alignment {
    let samples: Vec<(V3, f64)> = (0..m.faces.len())
        .map(|f| {
            let [a, b, c] = m.tri(f);
            ((a + b + c) / 3.0, 0.5 * (b - a).cross(&(c - a)).norm())
        })
        .collect();
    if watertight {
        frame(props::inertia_tensor(m, V3::zeros()), &samples, "solid")
    } else {
        let mut cov = Matrix3::zeros();
        for (p, w) in &samples {
            cov += p * p.transpose() * *w;
        }
        frame(inertia_from_cov(cov), &samples, "surface")
    }
}

/// Principal axes of points centred at the origin.
pub fn point_axes(p: &[V3]) -> Alignment {
    let samples: Vec<(V3, f64)> = p.iter().map(|q| (*q, 1.0)).collect();
    let mut cov = Matrix3::zeros();
    for q in p {
        cov += q * q.transpose();
    }
    frame(inertia_from_cov(cov), &samples, "points")
}

/// Rotate points in place: p ← R p.
pub fn rotate(points: &mut [V3], a: &Alignment) {
    let r = a.matrix();
    for p in points {
        *p = r * *p;
    }
}
