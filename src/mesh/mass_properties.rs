//! Mass properties of a triangle mesh: area, signed volume, area and volume centroids, inertia
//! tensor (unit density).

use super::{TriMesh, V3};

/// Total surface area.
pub fn area(mesh: &TriMesh) -> f64 {
    (0..mesh.faces.len())
        .map(|f| {
            let [a, b, c] = mesh.tri(f);
            0.5 * (b - a).cross(&(c - a)).norm()
        })
        .sum()
}

/// Signed enclosed volume (positive for outward-oriented closed meshes), by the divergence
/// theorem. Coordinates are taken relative to `origin` to limit cancellation.
pub fn signed_volume_about(mesh: &TriMesh, origin: V3) -> f64 {
    let mut v = 0.0;
    for f in 0..mesh.faces.len() {
        let [a, b, c] = mesh.tri(f);
        v += (a - origin).dot(&(b - origin).cross(&(c - origin)));
    }
    v / 6.0
}

/// Signed volume about the bounding-box centre.
pub fn signed_volume(mesh: &TriMesh) -> f64 {
    let (lo, hi) = mesh.bbox();
    signed_volume_about(mesh, 0.5 * (lo + hi))
}

/// Volume centroid of a closed mesh (sum of signed tetrahedra from the bbox centre).
/// `None` if the enclosed volume is (numerically) zero.
pub fn volume_centroid(mesh: &TriMesh) -> Option<V3> {
    let (lo, hi) = mesh.bbox();
    let o = 0.5 * (lo + hi);
    let mut vol = 0.0;
    let mut m = V3::zeros();
    for f in 0..mesh.faces.len() {
        let [a, b, c] = mesh.tri(f);
        let (a, b, c) = (a - o, b - o, c - o);
        let v = a.dot(&b.cross(&c)) / 6.0;
        vol += v;
        m += v * (a + b + c) / 4.0;
    }
    let scale = (hi - lo).norm().powi(3);
    if vol.abs() <= 1e-12 * scale || !vol.is_finite() {
        return None;
    }
    Some(o + m / vol)
}

/// Area-weighted centroid of the surface.
pub fn area_centroid(mesh: &TriMesh) -> V3 {
    let mut a_sum = 0.0;
    let mut m = V3::zeros();
    for f in 0..mesh.faces.len() {
        let [a, b, c] = mesh.tri(f);
        let ar = 0.5 * (b - a).cross(&(c - a)).norm();
        a_sum += ar;
        m += ar * (a + b + c) / 3.0;
    }
    if a_sum > 0.0 {
        m / a_sum
    } else {
        mesh.vertices.iter().sum::<V3>() / mesh.vertices.len().max(1) as f64
    }
}

/// Second moments of the solid about `c`: the inertia tensor of a unit-density solid bounded by
/// a closed mesh (signed tetrahedra with apex at `c`).
pub fn inertia_tensor(mesh: &TriMesh, c: V3) -> nalgebra::Matrix3<f64> {
    // Covariance integral C = ∫ x xᵀ dV; I = tr(C) 1 - C.
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for f in 0..mesh.faces.len() {
        let [a, b, d] = mesh.tri(f);
        let (a, b, d) = (a - c, b - c, d - c);
        let det = a.dot(&b.cross(&d));
        // ∫_tet x xᵀ = det/120 (Σ v vᵀ + (Σ v)(Σ v)ᵀ) for tet with apex at origin.
        let s = a + b + d;
        let m = a * a.transpose() + b * b.transpose() + d * d.transpose() + s * s.transpose();
        cov += m * (det / 120.0);
    }
    nalgebra::Matrix3::identity() * cov.trace() - cov
}
