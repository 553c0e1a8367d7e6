//! Shape measures and descriptors for the statistics, exact by quadrature on Gauss–Legendre grids.
//!
//! For r(θ, φ) of band limit N (origin O, unit density):
//! * V = ∫ r³/3 dΩ, first moment ∫ r⁴/4 u dΩ, second moment ∫ r⁵/5 u uᵀ dΩ and third moments
//!   along an axis are integrals of spherical polynomials of degree ≤ 6N + 3, computed exactly on a
//!   grid of 3N + 3 rings × ≥ 6N + 6 longitudes;
//! * A = ∫ r √(r² + |∇_S r|²) dΩ, with |∇_S r|² = ½ Δ_S(r²) − r Δ_S r (Δ_S Ȳ_n = −n(n+1) Ȳ_n),
//!   computed with one analysis of r² and two syntheses, so no θ-derivatives are needed. The
//!   integrand is not a polynomial; on this grid the quadrature error is far below the
//!   population spread (checked against a sphere and an ellipsoid in the tests).
//! * principal axes: eigenvectors of the second moment about the centroid in the convention of
//!   [`crate::math::principal_axes`] (decreasing spread, e₁ the long axis; the third moment of
//!   volume along e₁ and e₂ positive; e₃ = e₁ × e₂, a proper rotation, never a mirror image);
//! * L ≥ W ≥ T: extents of the surface along e₁, e₂, e₃ (surface points of the same grid);
//!   elongation W/L, flatness T/W, sphericity ψ = π^{1/3}(6V)^{2/3}/A, equivalent radius
//!   R_eq = (3V/4π)^{1/3}, area-to-volume ratio normalised by size (A/V)·R_eq/3 (= 1 for a
//!   sphere; note it equals 1/ψ, so its KS statistic is the same as sphericity's);
//! * power per degree S_n (rotation invariant), summarised in octave bands as log10(Σ S_n / S_0).
//!
//! One planned grid serves a whole population (the statistics measure hundreds to thousands of
//! particles of one degree). The volume alone is [`crate::shape::volume`], the crate's one volume
//! function; [`GridMeasurer::measure`] takes V as the zeroth moment of the same quadrature that
//! gives the centroid and second moment. Behind [`ShapeMeasurer`] so that another measurer (for
//! example the converged [`crate::shape::measure`]) can be used instead.

use super::StatsError;
use crate::math::principal_axes::{TensorKind, ThirdMoment, principal_frame};
use crate::math::{GlGeometry, GlGrid, ShCoeffs, ShtPlan};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::sync::Arc;

/// Geometric measures of one particle.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Measures {
    /// V (length³).
    pub volume: f64,
    /// Surface area A (length²).
    pub area: f64,
    /// Volume centroid relative to the SH origin.
    pub centroid: [f64; 3],
    /// Second moment ∫ (x − c)(x − c)ᵀ dV.
    pub second_moment: [[f64; 3]; 3],
    /// Principal axes as rows e₁, e₂, e₃ (e₁ the longest), a proper rotation.
    pub axes: [[f64; 3]; 3],
    /// Eigenvalues of the second moment along e₁, e₂, e₃ (decreasing).
    pub spreads: [f64; 3],
    /// Extents of the surface along e₁, e₂, e₃: L, W, T.
    pub extents: [f64; 3],
}

impl Measures {
    /// R_eq = (3V/4π)^{1/3}.
    pub fn equivalent_radius(&self) -> f64 {
        (3.0 * self.volume / (4.0 * PI)).cbrt()
    }
}

/// What the statistics need from a shape library.
pub trait ShapeMeasurer: Sync {
    /// Volume, area, moments, principal axes and extents of `c`.
    fn measure(&self, c: &ShCoeffs) -> Result<Measures, StatsError>;
    /// Volume alone (cheap).
    fn volume(&self, c: &ShCoeffs) -> Result<f64, StatsError>;
}

/// Quadrature on one Gauss–Legendre grid exact for degree 6N + 3 integrands, planned once for
/// particles of degree ≤ N.
pub struct GridMeasurer {
    degree: usize,
    plan: ShtPlan,
    plan2: ShtPlan,
    dirs: Vec<[f64; 3]>,
    weights: Vec<f64>,
}

pub(crate) fn quad_weights(g: &GlGeometry) -> Vec<f64> {
    let dphi = 2.0 * PI / g.nlon as f64;
    let mut w = Vec::with_capacity(g.nlat() * g.nlon);
    for i in 0..g.nlat() {
        for _ in 0..g.nlon {
            w.push(g.gl.weights[i] * dphi);
        }
    }
    w
}

impl GridMeasurer {
    /// Plan the grids for particles of degree ≤ `degree`.
    pub fn new(degree: usize) -> Result<Self, StatsError> {
        let geom = Arc::new(GlGeometry::for_band_limit(3 * degree + 2));
        let plan = ShtPlan::with_geometry(degree, geom.clone(), 1)?;
        let plan2 = ShtPlan::with_geometry(2 * degree, geom.clone(), 1)?;
        let mut dirs = Vec::with_capacity(geom.nlat() * geom.nlon);
        for i in 0..geom.nlat() {
            for j in 0..geom.nlon {
                dirs.push(geom.direction(i, j));
            }
        }
        Ok(GridMeasurer {
            degree,
            weights: quad_weights(&geom),
            plan,
            plan2,
            dirs,
        })
    }

    /// Largest degree this measurer takes.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// Principal axes (rows e₁, e₂, e₃, as in [`Measures::axes`]) and the extents L, W, T of the
    /// surface along them: [`ShapeMeasurer::measure`] without the area.
    pub fn axes_and_extents(&self, c: &ShCoeffs) -> Result<([[f64; 3]; 3], [f64; 3]), StatsError> {
        let s = self.solid(c)?;
        let row = |v: &Vector3<f64>| [v[0], v[1], v[2]];
        Ok((
            [row(&s.axes[0]), row(&s.axes[1]), row(&s.axes[2])],
            s.extents,
        ))
    }

    /// r on the grid, volume, moments, principal frame and extents.
    fn solid(&self, c: &ShCoeffs) -> Result<Solid, StatsError> {
        self.check(c)?;
        let r = self.plan.synthesis(c)?;
        if let Some(v) = r.values.iter().find(|v| !v.is_finite() || **v <= 0.0) {
            return Err(StatsError::InvalidParticle {
                what: "shape".into(),
                msg: format!(
                    "r = {v} at a grid point: not a star-shaped particle about its origin"
                ),
            });
        }
        let w = &self.weights;
        let (mut vol, mut m1, mut m2) = (0.0, Vector3::zeros(), Matrix3::zeros());
        for ((&rv, u), &wk) in r.values.iter().zip(&self.dirs).zip(w) {
            let u = Vector3::from(*u);
            let r3 = rv * rv * rv;
            vol += wk * r3 / 3.0;
            m1 += u * (wk * r3 * rv / 4.0);
            m2 += (u * u.transpose()) * (wk * r3 * rv * rv / 5.0);
        }
        let cen = m1 / vol;
        let s = m2 - (cen * cen.transpose()) * vol;
        let s = (s + s.transpose()) * 0.5;
        let third = |e: [f64; 3]| third_moment(&r.values, &self.dirs, w, &cen, &Vector3::from(e));
        let scale = third_moment_scale(&r.values, w, &cen);
        let frame = principal_frame(
            std::array::from_fn(|i| std::array::from_fn(|j| s[(i, j)])),
            TensorKind::SecondMoment,
            Some(&ThirdMoment {
                third: &third,
                scale,
            }),
        );
        let e: [Vector3<f64>; 3] = std::array::from_fn(|k| Vector3::from(frame.axes[k]));
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for (&rv, u) in r.values.iter().zip(&self.dirs) {
            let x = Vector3::from(*u) * rv - cen;
            for k in 0..3 {
                let p = x.dot(&e[k]);
                lo[k] = lo[k].min(p);
                hi[k] = hi[k].max(p);
            }
        }
        Ok(Solid {
            r,
            volume: vol,
            centroid: cen,
            second_moment: s,
            axes: e,
            spreads: frame.values,
            extents: [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]],
        })
    }

    fn check(&self, c: &ShCoeffs) -> Result<(), StatsError> {
        if c.degree() > self.degree {
            return Err(StatsError::Invalid(format!(
                "coefficients of degree {} given to a measurer of degree {}",
                c.degree(),
                self.degree
            )));
        }
        Ok(())
    }
}

/// What [`GridMeasurer::solid`] computes on its grid.
struct Solid {
    r: GlGrid,
    volume: f64,
    centroid: Vector3<f64>,
    second_moment: Matrix3<f64>,
    axes: [Vector3<f64>; 3],
    spreads: [f64; 3],
    extents: [f64; 3],
}

fn laplacian(c: &ShCoeffs) -> ShCoeffs {
    let mut out = c.clone();
    let deg = c.degree();
    let (a, b) = out.slices_mut();
    for n in 0..=deg {
        let f = -((n * (n + 1)) as f64);
        for m in 0..=n {
            let k = crate::math::coeffs::tri_index(n, m);
            a[k] *= f;
            b[k] *= f;
        }
    }
    out
}

impl ShapeMeasurer for GridMeasurer {
    fn volume(&self, c: &ShCoeffs) -> Result<f64, StatsError> {
        self.check(c)?;
        Ok(crate::shape::volume(c))
    }

    fn measure(&self, c: &ShCoeffs) -> Result<Measures, StatsError> {
        let Solid {
            r,
            volume: vol,
            centroid: cen,
            second_moment: s,
            axes: e,
            spreads,
            extents,
        } = self.solid(c)?;
        let w = &self.weights;
        // Area: |∇r|² = ½Δ(r²) − rΔr.
        let mut r2 = r.clone();
        for v in &mut r2.values {
            *v *= *v;
        }
        let c2 = self.plan2.analysis(&r2)?;
        let half_lap_r2 = self.plan2.synthesis(&laplacian(&c2).scaled(0.5))?;
        let lap_r = self.plan.synthesis(&laplacian(&c.padded(self.degree)))?;
        let mut area = 0.0;
        for (k, (&rv, &wk)) in r.values.iter().zip(w).enumerate() {
            let g2 = (half_lap_r2.values[k] - rv * lap_r.values[k]).max(0.0);
            area += wk * rv * (rv * rv + g2).sqrt();
        }
        let row = |v: &Vector3<f64>| [v[0], v[1], v[2]];
        Ok(Measures {
            volume: vol,
            area,
            centroid: row(&cen),
            second_moment: [
                [s[(0, 0)], s[(0, 1)], s[(0, 2)]],
                [s[(1, 0)], s[(1, 1)], s[(1, 2)]],
                [s[(2, 0)], s[(2, 1)], s[(2, 2)]],
            ],
            axes: [row(&e[0]), row(&e[1]), row(&e[2])],
            spreads,
            extents,
        })
    }
}

/// ∫ ((x − c)·e)³ dV over the star-shaped solid, exact on the grid.
fn third_moment(
    r: &[f64],
    dirs: &[[f64; 3]],
    w: &[f64],
    c: &Vector3<f64>,
    e: &Vector3<f64>,
) -> f64 {
    let b = c.dot(e);
    let mut t = 0.0;
    for ((&rv, u), &wk) in r.iter().zip(dirs).zip(w) {
        let a = Vector3::from(*u).dot(e);
        let r3 = rv * rv * rv;
        t += wk
            * (r3 * r3 / 6.0 * a * a * a - 3.0 * r3 * rv * rv / 5.0 * a * a * b
                + 3.0 * r3 * rv / 4.0 * a * b * b
                - r3 / 3.0 * b * b * b);
    }
    t
}

/// A bound on |∫ ((x − c)·e)³ dV| for any unit e: ∫ (|x| + |c|)³ dV = ∫ ∫₀^r (ρ + |c|)³ ρ² dρ dΩ.
fn third_moment_scale(r: &[f64], w: &[f64], c: &Vector3<f64>) -> f64 {
    let b = c.norm();
    r.iter()
        .zip(w)
        .map(|(&rv, &wk)| {
            wk * (rv.powi(6) / 6.0
                + 3.0 * b * rv.powi(5) / 5.0
                + 3.0 * b * b * rv.powi(4) / 4.0
                + b.powi(3) * rv.powi(3) / 3.0)
        })
        .sum()
}

/// Octave bands of degrees for the roughness spectrum: \[2\], \[3, 4\], \[5, 8\], \[9, 16\], \[17, 32\], …
/// Each band is present if the degree reaches its lower end; its value sums up to
/// min(upper, degree).
pub fn power_bands(degree: usize) -> Vec<(usize, usize)> {
    let mut v = Vec::new();
    if degree >= 2 {
        v.push((2, 2));
    }
    let mut lo = 3;
    let mut hi = 4;
    while lo <= degree {
        v.push((lo, hi));
        lo = hi + 1;
        hi *= 2;
    }
    v
}

/// Descriptor name of a power band: `power_n2`, `power_n3-4`, …
pub fn band_name(b: (usize, usize)) -> String {
    if b.0 == b.1 {
        format!("power_n{}", b.0)
    } else {
        format!("power_n{}-{}", b.0, b.1)
    }
}

/// Names of the scalar descriptors for a given degree, in order.
pub fn descriptor_names(degree: usize) -> Vec<String> {
    let mut v: Vec<String> = [
        "equivalent_radius",
        "elongation",
        "flatness",
        "sphericity",
        "area_volume_ratio",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.extend(power_bands(degree).into_iter().map(band_name));
    v
}

/// The named descriptors of one particle.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Descriptors {
    /// Descriptor names, in order ([`descriptor_names`]).
    pub names: Vec<String>,
    /// Values, in the order of `names`.
    pub values: Vec<f64>,
    /// The measures they were computed from.
    pub measures: Measures,
}

impl Descriptors {
    /// Value of the descriptor `name`, if present.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.values[i])
    }
}

/// Descriptors of one particle.
pub fn describe(m: &dyn ShapeMeasurer, c: &ShCoeffs) -> Result<Descriptors, StatsError> {
    let ms = m.measure(c)?;
    let req = ms.equivalent_radius();
    let [l, w, t] = ms.extents;
    let psi = PI.cbrt() * (6.0 * ms.volume).powf(2.0 / 3.0) / ms.area;
    let mut values = vec![req, w / l, t / w, psi, ms.area / ms.volume * req / 3.0];
    let p = c.power_per_degree();
    for (lo, hi) in power_bands(c.degree()) {
        let s: f64 = p[lo..=hi.min(c.degree())].iter().sum();
        values.push((s / p[0]).log10());
    }
    Ok(Descriptors {
        names: descriptor_names(c.degree()),
        values,
        measures: ms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_measures() {
        let m = GridMeasurer::new(6).unwrap();
        let d = describe(&m, &ShCoeffs::sphere(2.0, 6)).unwrap();
        let v = 4.0 / 3.0 * PI * 8.0;
        assert!((d.measures.volume - v).abs() < 1e-12 * v);
        assert!((d.measures.area - 16.0 * PI).abs() < 1e-10);
        assert!((d.get("sphericity").unwrap() - 1.0).abs() < 1e-10);
        assert!((d.get("equivalent_radius").unwrap() - 2.0).abs() < 1e-12);
    }
}
