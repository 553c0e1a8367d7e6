//! Closed forms used as references: the ellipsoid's area by Legendre's formula with
//! incomplete elliptic integrals (Carlson's symmetric forms R_F, R_D; Carlson 1995,
//! Numer. Algorithms 10:13–26); the ellipsoid's r(θ, φ) and its expansion.

use crate::math::sht::ShtOptions;
use crate::math::{GlGrid, MathError, ShCoeffs, ShtPlan};
use std::f64::consts::PI;

/// Carlson's R_F (Carlson 1995, duplication).
pub fn rf(mut x: f64, mut y: f64, mut z: f64) -> f64 {
    for _ in 0..200 {
        let l = (x * y).sqrt() + (y * z).sqrt() + (z * x).sqrt();
        x = 0.25 * (x + l);
        y = 0.25 * (y + l);
        z = 0.25 * (z + l);
        let m = (x + y + z) / 3.0;
        if (x - m).abs().max((y - m).abs()).max((z - m).abs()) < 1e-15 * m {
            break;
        }
    }
    let m = (x + y + z) / 3.0;
    let (dx, dy, dz) = (1.0 - x / m, 1.0 - y / m, 1.0 - z / m);
    let e2 = dx * dy - dz * dz;
    let e3 = dx * dy * dz;
    (1.0 - e2 / 10.0 + e3 / 14.0 + e2 * e2 / 24.0 - 3.0 * e2 * e3 / 44.0) / m.sqrt()
}

/// Carlson's R_D.
pub fn rd(mut x: f64, mut y: f64, mut z: f64) -> f64 {
    let mut sum = 0.0;
    let mut fac = 1.0;
    for _ in 0..200 {
        let l = (x * y).sqrt() + (y * z).sqrt() + (z * x).sqrt();
        sum += fac / (z.sqrt() * (z + l));
        fac *= 0.25;
        x = 0.25 * (x + l);
        y = 0.25 * (y + l);
        z = 0.25 * (z + l);
        let m = (x + y + 3.0 * z) / 5.0;
        if (x - m).abs().max((y - m).abs()).max((z - m).abs()) < 1e-15 * m {
            break;
        }
    }
    let m = (x + y + 3.0 * z) / 5.0;
    let (dx, dy, dz) = (1.0 - x / m, 1.0 - y / m, 1.0 - z / m);
    let ea = dx * dy;
    let eb = dz * dz;
    let ec = ea - eb;
    let ed = ea - 6.0 * eb;
    let ee = ed + ec + ec;
    3.0 * sum
        + fac
            * (1.0
                + ed * (-3.0 / 14.0 + 9.0 / 88.0 * ed - 4.5 / 26.0 * dz * ee)
                + dz * (ee / 6.0 + dz * (-9.0 / 22.0 * ec + dz * 3.0 / 26.0 * ea)))
            / (m * m.sqrt())
}

/// Area of the ellipsoid a ≥ b ≥ c (Legendre's formula with incomplete elliptic integrals).
pub fn ellipsoid_area(a: f64, b: f64, c: f64) -> f64 {
    let mut s = [a, b, c];
    s.sort_by(|x, y| y.total_cmp(x));
    let [a, b, c] = s;
    if (a - c).abs() <= 1e-15 * a {
        return 4.0 * PI * a * a;
    }
    let phi = (c / a).acos();
    let (s, co) = phi.sin_cos();
    let k2 = a * a * (b * b - c * c) / (b * b * (a * a - c * c));
    let y = 1.0 - k2 * s * s;
    let f = s * rf(co * co, y, 1.0);
    let e = f - k2 * s * s * s * rd(co * co, y, 1.0) / 3.0;
    2.0 * PI * c * c + 2.0 * PI * a * b / s * (e * s * s + f * co * co)
}

/// Volume of the ellipsoid with semi-axes a, b, c.
pub fn ellipsoid_volume(a: f64, b: f64, c: f64) -> f64 {
    4.0 / 3.0 * PI * a * b * c
}

/// r(θ, φ) of the ellipsoid with semi-axes `ax`, `ay`, `az` along x, y, z, centred on O.
pub fn ellipsoid_radius(ax: f64, ay: f64, az: f64, theta: f64, phi: f64) -> f64 {
    let (s, c) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    let (x, y, z) = (s * cp, s * sp, c);
    1.0 / ((x / ax).powi(2) + (y / ay).powi(2) + (z / az).powi(2)).sqrt()
}

/// r(θ, φ) expanded to degree `n` by Gauss–Legendre analysis on a grid oversampled to band
/// limit 3n + 8 (aliasing of a smooth, not band-limited r stays below its own truncation error),
/// single-threaded.
pub fn expand(n: usize, r: impl Fn(f64, f64) -> f64) -> Result<ShCoeffs, MathError> {
    let plan = ShtPlan::with_options(
        n,
        ShtOptions {
            grid_band_limit: Some(3 * n + 8),
            threads: 1,
        },
    )?;
    plan.analysis(&GlGrid::from_fn(plan.geometry().clone(), r))
}

/// The ellipsoid with semi-axes `ax`, `ay`, `az` along x, y, z expanded to degree `n`
/// ([`expand`] of its exact r(θ, φ), [`ellipsoid_radius`]).
pub fn ellipsoid_coeffs(n: usize, ax: f64, ay: f64, az: f64) -> Result<ShCoeffs, MathError> {
    expand(n, |t, p| ellipsoid_radius(ax, ay, az, t, p))
}
