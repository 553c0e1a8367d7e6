//! Rotation to the principal axes of inertia, so that populations can be compared
//! independent of pose.
//!
//! The axes follow [`crate::math::principal_axes`] (order, sign, handedness), applied to the
//! inertia tensor of the solid (watertight meshes) or of the surface (open meshes, point clouds,
//! unit areal density / unit point mass) about the fit centre, with the signs fixed by the third
//! moment of the surface (Σ area·(c·e)³ over face centroids c). Recorded in every output as
//! [`CONVENTION`]; `rotation` has the new axes as rows: p_aligned = R (p − centre).

use crate::math::principal_axes::{TensorKind, ThirdMoment, principal_frame};
use crate::mesh::{TriMesh, V3, mass_properties};
use nalgebra::Matrix3;
use serde::Serialize;

/// How [`Alignment::rotation`] is defined (recorded in every aligned fit's metadata).
pub const CONVENTION: &str = "rows of `rotation` are the principal axes in input coordinates; p_aligned = rotation · (p − centre); x: smallest principal moment (long axis), z: largest (short axis); x, y signed so that the surface's third moment along them is positive; z = x × y";

/// A principal-axis frame.
#[derive(Debug, Clone, Serialize)]
pub struct Alignment {
    /// Rows: the principal axes in input coordinates (x long, z short); p_aligned = rotation · (p − centre).
    pub rotation: [[f64; 3]; 3],
    /// Principal moments in the new x, y, z order (ascending).
    pub moments: [f64; 3],
    /// What the principal moments were taken from (the mesh's volume or the point cloud).
    pub source: &'static str,
    /// [`CONVENTION`], recorded with the rotation.
    pub convention: &'static str,
}

impl Alignment {
    /// `rotation` as a matrix.
    pub fn matrix(&self) -> Matrix3<f64> {
        let r = &self.rotation;
        Matrix3::new(
            r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
        )
    }
}

fn frame(inertia: Matrix3<f64>, samples: &[(V3, f64)], source: &'static str) -> Alignment {
    let third = |e: [f64; 3]| {
        let e = V3::from(e);
        samples
            .iter()
            .map(|(p, w)| w * p.dot(&e).powi(3))
            .sum::<f64>()
    };
    let scale = samples
        .iter()
        .map(|(p, w)| w * p.norm().powi(3))
        .sum::<f64>();
    let f = principal_frame(
        std::array::from_fn(|i| std::array::from_fn(|j| inertia[(i, j)])),
        TensorKind::Inertia,
        Some(&ThirdMoment {
            third: &third,
            scale,
        }),
    );
    Alignment {
        rotation: f.axes,
        moments: f.values,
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
        frame(
            mass_properties::inertia_tensor(m, V3::zeros()),
            &samples,
            "solid",
        )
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
