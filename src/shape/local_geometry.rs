//! Local differential geometry of the surface X(u) = r(u)·u at any direction u: the surface
//! point, the outward unit normal, the mean and Gaussian curvatures and the principal
//! curvatures — what the curvature-driven erosion rate of Eq. 10 needs, and what contact
//! models need at a contact point.
//!
//! Conventions: X is relative to the particle's origin; curvatures are positive where the
//! surface is convex (a sphere of radius R has H = 1/R, K = 1/R²), the normal points outward.
//! With E, F, G and L, M, N the first and second fundamental forms of (θ, φ):
//! K = (LN − M²)/(EG − F²), H = −(EN − 2FM + GL) / (2(EG − F²)), k₁,₂ = H ± sqrt(H² − K).
//!
//! The (θ, φ) parametrisation is singular at the poles. [`SurfaceGeometry::new`] therefore also
//! keeps the expansion rotated by 90° about y (exact: Gauss–Legendre analysis of the rotated
//! band-limited function), whose poles lie on the original equator; each query uses the frame
//! in which sin θ ≥ 1/√2, so no formula is evaluated near its singularity.

use super::ShapeError;
use crate::math::eval::Derivs2;
use crate::math::{GlGrid, PointEvaluator, ShCoeffs, ShtPlan};

/// The surface at one direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    /// r(u).
    pub radius: f64,
    /// X = r(u)·u, relative to the particle's origin.
    pub point: [f64; 3],
    /// Outward unit normal.
    pub normal: [f64; 3],
    /// Mean curvature H = (k₁ + k₂)/2 (1/length).
    pub mean_curvature: f64,
    /// Gaussian curvature K = k₁ k₂ (1/length²).
    pub gauss_curvature: f64,
    /// Principal curvatures k₁ ≥ k₂.
    pub principal_curvatures: [f64; 2],
}

/// Planned evaluator of [`SurfacePoint`]s of one expansion (set-up O(N³) once; a query costs
/// one scalar second-derivative evaluation, O(N²)).
#[derive(Debug, Clone)]
pub struct SurfaceGeometry {
    direct: PointEvaluator,
    rotated: PointEvaluator,
}

/// M u = (u_z, u_y, −u_x): the rotation by 90° about y that carries the rotated copy's equator
/// onto the original poles.
fn rotate(u: [f64; 3]) -> [f64; 3] {
    [u[2], u[1], -u[0]]
}

/// Mᵀ d.
fn rotate_back(d: [f64; 3]) -> [f64; 3] {
    [-d[2], d[1], d[0]]
}

impl SurfaceGeometry {
    /// Plans the evaluators of `c` (the direct one and the one about the rotated poles).
    pub fn new(c: &ShCoeffs) -> Result<Self, ShapeError> {
        let n = c.degree();
        let direct = PointEvaluator::new(c);
        let rotated = if n == 0 {
            direct.clone()
        } else {
            let plan = ShtPlan::new(n)?;
            let g = GlGrid::from_fn(plan.geometry().clone(), |t, p| {
                let (s, ct) = t.sin_cos();
                let (sp, cp) = p.sin_cos();
                direct.eval_dir(rotate([s * cp, s * sp, ct]))
            });
            PointEvaluator::new(&plan.analysis(&g)?)
        };
        Ok(SurfaceGeometry { direct, rotated })
    }

    /// Degree N of the expansion.
    pub fn degree(&self) -> usize {
        self.direct.degree()
    }

    /// The surface at direction `d` (any non-zero finite vector). Where r(d) ≤ 0 the expansion
    /// describes no star-shaped surface: [`ShapeError::NotPositive`] names the direction.
    pub fn at(&self, d: [f64; 3]) -> Result<SurfacePoint, ShapeError> {
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if !(len.is_finite() && len > 0.0) {
            return Err(ShapeError::Invalid(format!(
                "direction {d:?} is zero or not finite"
            )));
        }
        let u = [d[0] / len, d[1] / len, d[2] / len];
        let s = if u[2].abs() <= u[0].abs() {
            local(&self.direct, u)
        } else {
            // in the rotated copy's frame u' = Mᵀu, r'(u') = r(M u') = r(u); map back by M
            let s = local(&self.rotated, rotate_back(u));
            SurfacePoint {
                point: rotate(s.point),
                normal: rotate(s.normal),
                ..s
            }
        };
        if s.radius.is_nan() || s.radius <= 0.0 {
            return Err(ShapeError::NotPositive {
                degree: self.degree(),
                theta: u[0].hypot(u[1]).atan2(u[2]),
                phi: u[1].atan2(u[0]),
                value: s.radius,
            });
        }
        Ok(s)
    }
}

/// Geometry from the (θ, φ) parametrisation of `ev` at unit `u` (sin θ ≥ 1/√2 by the caller).
pub(crate) fn local(ev: &PointEvaluator, u: [f64; 3]) -> SurfacePoint {
    let (st, ct, cp, sp) = polar_trig(u);
    from_derivs(u, ev.eval_d2(st.atan2(ct), sp.atan2(cp)))
}

/// sin θ, cos θ, cos φ, sin φ of unit `u` (φ = 0 on the axis).
fn polar_trig(u: [f64; 3]) -> (f64, f64, f64, f64) {
    let st = u[0].hypot(u[1]);
    let (cp, sp) = if st > 0.0 {
        (u[0] / st, u[1] / st)
    } else {
        (1.0, 0.0)
    };
    (st, u[2], cp, sp)
}

/// Geometry at unit `u` from r and its (θ, φ) derivatives there (sin θ > 0; well conditioned
/// for sin θ not small: [`local`] keeps sin θ ≥ 1/√2).
pub(crate) fn from_derivs(u: [f64; 3], d: Derivs2) -> SurfacePoint {
    let (st, ct, cp, sp) = polar_trig(u);
    let Derivs2 {
        r,
        r_t,
        r_p,
        r_tt,
        r_tp,
        r_pp,
    } = d;
    let ut = [ct * cp, ct * sp, -st];
    let up = [-st * sp, st * cp, 0.0];
    let utp = [-ct * sp, ct * cp, 0.0];
    let upp = [-st * cp, -st * sp, 0.0];
    let comb = |f: &dyn Fn(usize) -> f64| [f(0), f(1), f(2)];
    let xt = comb(&|a| r_t * u[a] + r * ut[a]);
    let xp = comb(&|a| r_p * u[a] + r * up[a]);
    let xtt = comb(&|a| r_tt * u[a] + 2.0 * r_t * ut[a] - r * u[a]);
    let xtp = comb(&|a| r_tp * u[a] + r_t * up[a] + r_p * ut[a] + r * utp[a]);
    let xpp = comb(&|a| r_pp * u[a] + 2.0 * r_p * up[a] + r * upp[a]);
    let nv = cross(xt, xp);
    let jac = dot(nv, nv).sqrt();
    let normal = [nv[0] / jac, nv[1] / jac, nv[2] / jac];
    let (e, f, g) = (dot(xt, xt), dot(xt, xp), dot(xp, xp));
    let (l, m, n) = (dot(xtt, normal), dot(xtp, normal), dot(xpp, normal));
    let det = e * g - f * f;
    let gauss = (l * n - m * m) / det;
    let mean = -(e * n - 2.0 * f * m + g * l) / (2.0 * det);
    let split = (mean * mean - gauss).max(0.0).sqrt();
    SurfacePoint {
        radius: r,
        point: [r * u[0], r * u[1], r * u[2]],
        normal,
        mean_curvature: mean,
        gauss_curvature: gauss,
        principal_curvatures: [mean + split, mean - split],
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Normal erosion rate of Eq. 10, ds/dt = v (1 + A H + B K), at a surface point: `v` the rate
/// on a flat face, `a` and `b` the effective radius and area of the impacting particles.
pub fn erosion_rate(v: f64, a: f64, b: f64, p: &SurfacePoint) -> f64 {
    v * (1.0 + a * p.mean_curvature + b * p.gauss_curvature)
}

#[cfg(test)]
mod tests {
    use super::super::analytic::{ellipsoid_coeffs, expand};
    use super::*;

    /// The sphere of radius `big_r` centred at `c` (|c| < R) seen from the origin: r(u) = u·c +
    /// sqrt(R² − |c|² + (u·c)²), whose coefficients fall like (|c|/R)^n — exact at degree 40
    /// for |c| = 0.3R — and whose curvatures are 1/R and 1/R² everywhere.
    fn offset_sphere(big_r: f64, c: [f64; 3], n: usize) -> ShCoeffs {
        expand(n, |t, p| {
            let u = [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()];
            let uc = dot(u, c);
            uc + (big_r * big_r - dot(c, c) + uc * uc).sqrt()
        })
        .unwrap()
    }

    #[test]
    fn offset_sphere_has_constant_curvature_everywhere_including_the_poles() {
        let (big_r, c) = (2.0, [0.35, -0.2, 0.3]);
        let geo = SurfaceGeometry::new(&offset_sphere(big_r, c, 48)).unwrap();
        let mut dirs = vec![
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [1.0, 0.0, 0.0],
            [1.0, 0.0, 1.0],
        ];
        for i in 0..500 {
            // a spiral from pole to pole, passing within 1e-9 rad of both
            let z = (1.0 - 2.0 * i as f64 / 499.0).clamp(-1.0, 1.0);
            let s = (1.0 - z * z).sqrt();
            let ph = 2.4 * i as f64;
            dirs.push([s * ph.cos(), s * ph.sin(), z]);
        }
        dirs.push([1e-9, 0.0, 1.0]);
        let (mut worst, mut worst_k12): (f64, f64) = (0.0, 0.0);
        for d in dirs {
            let p = geo.at(d).unwrap();
            // the point is on the sphere and the normal is radial from its centre
            let q = [p.point[0] - c[0], p.point[1] - c[1], p.point[2] - c[2]];
            let qn = dot(q, q).sqrt();
            assert!((qn - big_r).abs() < 1e-12, "{d:?}: |X − c| = {qn}");
            for (na, qa) in p.normal.iter().zip(q) {
                assert!((na - qa / qn).abs() < 1e-12, "{d:?}: normal {:?}", p.normal);
            }
            worst = worst
                .max((p.mean_curvature * big_r - 1.0).abs())
                .max((p.gauss_curvature * big_r * big_r - 1.0).abs());
            worst_k12 = worst_k12
                .max((p.principal_curvatures[0] * big_r - 1.0).abs())
                .max((p.principal_curvatures[1] * big_r - 1.0).abs());
        }
        eprintln!("offset sphere: worst H, K {worst:e}, k1, k2 {worst_k12:e}");
        // coefficient rounding (~1e-16 at every degree) enters the second derivatives ×n²:
        // 4e-11 when written, at the poles (rotated frame)
        assert!(worst < 3e-10, "worst relative error of H, K {worst:e}");
        // k₁ − k₂ = 2 sqrt(H² − K) keeps half the digits at umbilic points (all of a sphere's)
        assert!(
            worst_k12 < 1e-7,
            "worst relative error of k1, k2 {worst_k12:e}"
        );
    }

    #[test]
    fn ellipsoid_curvatures_match_the_closed_forms() {
        // x²/a² + y²/b² + z²/c² = 1: with h = sqrt(x²/a⁴ + y²/b⁴ + z²/c⁴),
        // K = 1 / (a²b²c² h⁴), H = (a² + b² + c² − |X|²) / (2 a²b²c² h³)
        let (a, b, c) = (1.0, 1.3, 1.6);
        let geo = SurfaceGeometry::new(&ellipsoid_coeffs(64, a, b, c).unwrap()).unwrap();
        let mut worst: f64 = 0.0;
        for i in 0..200 {
            let z = 1.0 - 2.0 * i as f64 / 199.0;
            let s = (1.0 - z * z).max(0.0).sqrt();
            let ph = 2.4 * i as f64 + 0.1;
            let p = geo.at([s * ph.cos(), s * ph.sin(), z]).unwrap();
            let x = p.point;
            let h =
                ((x[0] / (a * a)).powi(2) + (x[1] / (b * b)).powi(2) + (x[2] / (c * c)).powi(2))
                    .sqrt();
            let abc2 = (a * b * c).powi(2);
            let k = 1.0 / (abc2 * h.powi(4));
            let hm = (a * a + b * b + c * c - dot(x, x)) / (2.0 * abc2 * h.powi(3));
            worst = worst
                .max((p.gauss_curvature / k - 1.0).abs())
                .max((p.mean_curvature / hm - 1.0).abs());
        }
        eprintln!("ellipsoid: worst {worst:e}");
        // truncation of the expansion at N = 64 dominates (2e-11 when written)
        assert!(worst < 2e-10, "worst relative error {worst:e}");
    }

    #[test]
    fn erosion_rate_of_a_sphere() {
        let geo = SurfaceGeometry::new(&ShCoeffs::sphere(2.0, 4)).unwrap();
        let p = geo.at([0.3, 0.4, 0.5]).unwrap();
        let rate = erosion_rate(1.5, 0.2, 0.1, &p);
        assert!((rate - 1.5 * (1.0 + 0.2 / 2.0 + 0.1 / 4.0)).abs() < 1e-13);
        assert!((p.radius - 2.0).abs() < 1e-14);
        assert!((p.point[0] / p.radius - 0.3 / 0.5f64.sqrt()).abs() < 1e-14);
        assert!(geo.at([0.0; 3]).is_err() && geo.at([f64::NAN, 0.0, 1.0]).is_err());
        // r_1 = 1 − 2 cos θ is negative at the north pole
        let mut c = ShCoeffs::zeros(1);
        c.set(0, 0, (4.0 * std::f64::consts::PI).sqrt()).unwrap();
        c.set(1, 0, -2.0 * (4.0 * std::f64::consts::PI / 3.0).sqrt())
            .unwrap();
        let geo = SurfaceGeometry::new(&c).unwrap();
        assert!(matches!(
            geo.at([0.0, 0.0, 1.0]),
            Err(ShapeError::NotPositive { .. })
        ));
        assert!(geo.at([0.0, 0.0, -1.0]).is_ok());
    }
}
