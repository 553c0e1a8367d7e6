//! Gauss–Legendre grids: `nlat` rings at the Gauss–Legendre θ nodes (north to south) and `nlon`
//! equally spaced longitudes φ_j = 2πj/nlon, j = 0…nlon−1 (φ = 0 on +x).

use super::quadrature::GaussLegendre;
use std::f64::consts::PI;
use std::sync::Arc;

/// The geometry of a Gauss–Legendre grid. Exact (for analysis) up to degree `band_limit`.
#[derive(Debug, Clone)]
pub struct GlGeometry {
    /// Band limit the grid is exact for (analysis).
    pub band_limit: usize,
    /// Longitudes per ring.
    pub nlon: usize,
    /// Gauss–Legendre nodes and weights in cos θ (rings from the north pole).
    pub gl: GaussLegendre,
    /// Longitudes φ_j = 2πj/nlon (radians).
    pub phi: Vec<f64>,
}

/// Smallest 5-smooth integer ≥ n (fast FFT sizes).
pub fn good_fft_size(n: usize) -> usize {
    let mut k = n.max(1);
    loop {
        let mut r = k;
        for p in [2, 3, 5] {
            while r.is_multiple_of(p) {
                r /= p;
            }
        }
        if r == 1 {
            return k;
        }
        k += 1;
    }
}

impl GlGeometry {
    /// Grid exact for band limit `l`: `l + 1` rings and a 5-smooth `nlon ≥ 2l + 2`.
    pub fn for_band_limit(l: usize) -> Self {
        Self::with_shape(l, l + 1, good_fft_size(2 * l + 2))
    }

    /// Explicit shape; `nlat ≥ l + 1` and `nlon ≥ 2l + 1` are required for exactness.
    pub fn with_shape(band_limit: usize, nlat: usize, nlon: usize) -> Self {
        let gl = GaussLegendre::new(nlat);
        let phi = (0..nlon)
            .map(|j| 2.0 * PI * j as f64 / nlon as f64)
            .collect();
        GlGeometry {
            band_limit,
            nlon,
            gl,
            phi,
        }
    }

    /// Number of rings.
    pub fn nlat(&self) -> usize {
        self.gl.len()
    }

    /// Unit vector of grid point (i, j).
    pub fn direction(&self, i: usize, j: usize) -> [f64; 3] {
        let (s, c) = (self.gl.sin_theta[i], self.gl.cos_theta[i]);
        let (sp, cp) = self.phi[j].sin_cos();
        [s * cp, s * sp, c]
    }
}

/// Real values on a Gauss–Legendre grid, row-major: `values[i * nlon + j]` at (θ_i, φ_j).
#[derive(Debug, Clone)]
pub struct GlGrid {
    /// The grid's geometry (shared).
    pub geometry: Arc<GlGeometry>,
    /// Values, row-major: `values[i * nlon + j]` at (θ_i, φ_j).
    pub values: Vec<f64>,
}

impl GlGrid {
    /// All zeros on `geometry`.
    pub fn zeros(geometry: Arc<GlGeometry>) -> Self {
        let n = geometry.nlat() * geometry.nlon;
        GlGrid {
            geometry,
            values: vec![0.0; n],
        }
    }

    /// Fill from a function of (θ, φ).
    pub fn from_fn(geometry: Arc<GlGeometry>, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut g = Self::zeros(geometry);
        let nlon = g.geometry.nlon;
        for i in 0..g.geometry.nlat() {
            let t = g.geometry.gl.theta[i];
            for j in 0..nlon {
                g.values[i * nlon + j] = f(t, g.geometry.phi[j]);
            }
        }
        g
    }

    /// Number of rings.
    pub fn nlat(&self) -> usize {
        self.geometry.nlat()
    }

    /// Longitudes per ring.
    pub fn nlon(&self) -> usize {
        self.geometry.nlon
    }

    /// Values of ring i (θ_i), nlon of them.
    pub fn row(&self, i: usize) -> &[f64] {
        let n = self.geometry.nlon;
        &self.values[i * n..(i + 1) * n]
    }

    /// ∫ f dΩ by the grid's quadrature (exact for band limit ≤ 2·band_limit + 1 in θ).
    pub fn integrate(&self) -> f64 {
        let nlon = self.nlon();
        let dphi = 2.0 * PI / nlon as f64;
        (0..self.nlat())
            .map(|i| self.geometry.gl.weights[i] * self.row(i).iter().sum::<f64>() * dphi)
            .sum()
    }

    /// Largest value.
    pub fn max(&self) -> f64 {
        self.values
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Smallest value.
    pub fn min(&self) -> f64 {
        self.values.iter().copied().fold(f64::INFINITY, f64::min)
    }
}
