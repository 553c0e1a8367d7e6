//! The few spherical-harmonic operations fitting needs, in shtool's internal convention (real
//! orthonormal, no Condon–Shortley phase; see `math`):
//! r(θ, φ) = Σ_n Σ_{m≤n} P̄_n^m(cos θ) (a_n^m cos mφ + b_n^m sin mφ).
//!
//! Thin layer over the math core (grid, transform); the basis values at scattered points for the
//! rows of the least-squares matrix come from [`crate::math::LegendreTable`] (plain f64, accurate
//! at the moderate degrees fits use, N ≤ 200).

use crate::mesh::V3;
use std::f64::consts::PI;

pub use crate::math::coeffs::{tri_index, tri_len};
pub use crate::math::{GlGeometry, GlGrid, ShCoeffs, ShtPlan};
use std::sync::Arc;

/// Spherical angles (θ, φ) of a non-zero vector, φ in [0, 2π).
pub fn angles(d: &V3) -> (f64, f64) {
    let rho = (d.x * d.x + d.y * d.y).sqrt();
    let theta = rho.atan2(d.z);
    let mut phi = d.y.atan2(d.x);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    (theta, phi)
}

/// The math core's Gauss–Legendre grid for band limit `g` (`g + 1` rings, a 5-smooth number of
/// longitudes ≥ 2g + 2), with the direction helpers the ray caster needs.
#[derive(Debug, Clone)]
pub struct RayGrid {
    /// Ring nodes, weights and longitudes of the grid.
    pub geo: Arc<GlGeometry>,
}

impl RayGrid {
    /// The grid for band limit `g`.
    pub fn for_band_limit(g: usize) -> RayGrid {
        RayGrid {
            geo: Arc::new(GlGeometry::for_band_limit(g)),
        }
    }
    /// Number of rings (latitudes).
    pub fn nlat(&self) -> usize {
        self.geo.nlat()
    }
    /// Number of longitudes per ring.
    pub fn nlon(&self) -> usize {
        self.geo.nlon
    }
    /// Unit direction of grid point (ring `i`, longitude `j`).
    pub fn dir(&self, i: usize, j: usize) -> V3 {
        let [x, y, z] = self.geo.direction(i, j);
        V3::new(x, y, z)
    }
    /// Solid angle of a grid point in ring i.
    pub fn cell(&self, i: usize) -> f64 {
        self.geo.gl.weights[i] * 2.0 * PI / self.geo.nlon as f64
    }
    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.nlat() * self.nlon()
    }
    /// Whether the grid has no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Quadrature analysis (paper Eq. 3) of values `v[i * nlon + j]` on `grid` up to degree `lmax`
/// by the math core's transform ([`ShtPlan`]); exact for band-limited data when `lmax` ≤ the
/// grid's band limit, and an L2 projection of the sampled function otherwise.
pub fn analysis(grid: &RayGrid, v: &[f64], lmax: usize) -> ShCoeffs {
    let plan = ShtPlan::with_geometry(lmax, grid.geo.clone(), 1).expect("grid band limit ≥ degree");
    let g = GlGrid {
        geometry: grid.geo.clone(),
        values: v.to_vec(),
    };
    plan.analysis(&g)
        .expect("finite radii give finite coefficients")
}

/// r on `grid` by the math core's transform.
pub fn synthesis(c: &ShCoeffs, grid: &RayGrid) -> Vec<f64> {
    let plan =
        ShtPlan::with_geometry(c.degree(), grid.geo.clone(), 1).expect("grid band limit ≥ degree");
    plan.synthesis(c).expect("finite coefficients").values
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn analysis_synthesis_round_trip_and_volume() {
        let mut c = ShCoeffs::zeros(8);
        c.set(0, 0, 3.0).unwrap();
        c.set(2, 1, 0.1).unwrap();
        c.set(5, -3, -0.05).unwrap();
        c.set(8, 8, 0.02).unwrap();
        let g = RayGrid::for_band_limit(12);
        let v = synthesis(&c, &g);
        let d = analysis(&g, &v, 8);
        for (x, y) in d.a_slice().iter().zip(c.a_slice()) {
            assert!((x - y).abs() < 1e-13);
        }
        for (x, y) in d.b_slice().iter().zip(c.b_slice()) {
            assert!((x - y).abs() < 1e-13);
        }
        let s = ShCoeffs::sphere(2.0, 4);
        assert!((crate::shape::volume(&s) - 4.0 / 3.0 * PI * 8.0).abs() < 1e-12);
    }
}
