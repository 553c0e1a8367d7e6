//! Quadrature fit (paper Eq. 3): cast a ray from the centre to every Gauss–Legendre grid
//! direction, take the outermost crossing as r(θ_i, φ_j), then analyse. The grid may have a
//! higher band limit than the fit (oversampling), which limits aliasing of surface texture
//! above the fitted degree into the kept coefficients.

use super::FitError;
use super::sh::{RayGrid, ShCoeffs, analysis};
use crate::mesh::{Bvh, RayHit, StarReport, star::merge_tol};

/// Radii on a grid and the crossing statistics of its rays (solid-angle weighted).
#[derive(Debug, Clone)]
pub struct RadialSamples {
    /// The ray grid.
    pub grid: RayGrid,
    /// Outermost crossing radius per grid point, ring-major.
    pub r: Vec<f64>,
    /// Crossing statistics of the rays.
    pub star: StarReport,
}

/// Cast the grid's rays from the origin; outermost crossing per ray. Rays that hit nothing
/// (holes) are filled from the nearest valid rays of the same ring (or the mean radius of all
/// hits); [`FitError::NoHits`] when no ray hits at all.
pub fn cast(bvh: &Bvh, grid: RayGrid) -> Result<RadialSamples, FitError> {
    let nlon = grid.nlon();
    let mut r = vec![f64::NAN; grid.len()];
    let mut hits: Vec<RayHit> = Vec::new();
    let tol = merge_tol(bvh);
    let (mut multi_w, mut none_w, mut maxc, mut total_w) = (0.0, 0.0, 0usize, 0.0);
    for i in 0..grid.nlat() {
        let w = grid.cell(i);
        for j in 0..nlon {
            bvh.ray_all(
                crate::mesh::V3::zeros(),
                grid.dir(i, j),
                0.0,
                tol,
                &mut hits,
            );
            total_w += w;
            maxc = maxc.max(hits.len());
            match hits.last() {
                None => none_w += w,
                Some(h) => {
                    r[i * nlon + j] = h.t;
                    if hits.len() > 1 {
                        multi_w += w;
                    }
                }
            }
        }
    }
    if r.iter().all(|x| x.is_nan()) {
        return Err(FitError::NoHits(format!(
            "all {} rays from the centre miss the mesh; the centre lies outside the surface or the mesh is degenerate (give a --centre inside the particle)",
            grid.len()
        )));
    }
    fill_holes(&mut r, nlon);
    Ok(RadialSamples {
        star: StarReport {
            rays: grid.len(),
            multi_crossing_fraction: multi_w / total_w,
            max_crossings: maxc,
            no_hit_fraction: none_w / total_w,
        },
        grid,
        r,
    })
}

fn fill_holes(r: &mut [f64], nlon: usize) {
    if !r.iter().any(|x| x.is_nan()) {
        return;
    }
    let valid: Vec<f64> = r.iter().copied().filter(|x| !x.is_nan()).collect();
    let mean = valid.iter().sum::<f64>() / valid.len() as f64;
    let src = r.to_vec();
    for (ring, out) in src.chunks(nlon).zip(r.chunks_mut(nlon)) {
        for j in 0..nlon {
            if !ring[j].is_nan() {
                continue;
            }
            let mut v = mean;
            for d in 1..nlon {
                let a = ring[(j + d) % nlon];
                let b = ring[(j + nlon - d % nlon) % nlon];
                match (a.is_nan(), b.is_nan()) {
                    (false, false) => {
                        v = 0.5 * (a + b);
                        break;
                    }
                    (false, true) => {
                        v = a;
                        break;
                    }
                    (true, false) => {
                        v = b;
                        break;
                    }
                    _ => {}
                }
            }
            out[j] = v;
        }
    }
}

/// Grid band limit for fit degree `n` and oversampling factor `os ≥ 1` (at least 8, so that even
/// low-degree fits sample the surface with a few hundred rays).
pub fn grid_band_limit(n: usize, os: f64) -> usize {
    ((n as f64 * os.max(1.0)).ceil() as usize).max(n).max(8)
}

/// Fit to degree `n` with a grid of band limit `grid_band_limit(n, os)`.
pub fn fit(bvh: &Bvh, n: usize, os: f64) -> Result<(ShCoeffs, RadialSamples), FitError> {
    let s = cast(bvh, RayGrid::for_band_limit(grid_band_limit(n, os)))?;
    let c = analysis(&s.grid, &s.r, n);
    Ok((c, s))
}
