//! Normalisation before statistics, so that a model describes shape and not how big the grains
//! were or how they lay in the scanner.
//!
//! * **size**: each particle is divided by its equivalent radius R_eq = (3V/4π)^{1/3}; the R_eq
//!   values form their own distribution in the fingerprint (sampled independently of shape).
//! * **pose**: each particle is rotated about its SH origin so that its principal axes of the
//!   second moment of volume (about the centroid) become x, y, z in order of decreasing spread
//!   (x the long axis, z the short one); the signs make the third moment of volume along x and y
//!   non-negative and z = x × y, so the rotation is proper (no mirror images). The rotation is
//!   done exactly by re-expansion: r'(u) = r(Rᵀu) is evaluated at the nodes of a Gauss–Legendre
//!   grid of band limit N and analysed — exact because rotation preserves the band limit.
//!   The origin is not moved (moving it would break the band limit).

use super::StatsError;
use super::descriptors::ShapeMeasurer;
use crate::math::eval::PointEvaluator;
use crate::math::{GlGeometry, GlGrid, ShCoeffs, ShtPlan};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// What was done to each particle before the statistics (recorded in the fingerprint).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PoseNormalisation {
    /// Principal axes of the second moment of volume → x, y, z (decreasing spread), third moment
    /// along x and y ≥ 0, z = x × y.
    PrincipalAxes,
    /// Coefficients used as given.
    None,
}

/// r at a direction `u` (the math core's [`PointEvaluator`]; `_scratch` is not needed any
/// more and kept for callers).
pub fn eval_dir(c: &ShCoeffs, u: [f64; 3], _scratch: &mut Vec<f64>) -> f64 {
    PointEvaluator::new(c).eval_dir(u)
}

/// Rotates band-limited functions exactly by re-expansion on a Gauss–Legendre grid.
pub struct Rotator {
    plan: ShtPlan,
    dirs: Vec<[f64; 3]>,
}

impl Rotator {
    /// Plan the grid for particles of degree `degree`.
    pub fn new(degree: usize) -> Result<Self, StatsError> {
        let geom = Arc::new(GlGeometry::for_band_limit(degree));
        let plan = ShtPlan::with_geometry(degree, geom.clone(), 1)?;
        let mut dirs = Vec::new();
        for i in 0..geom.nlat() {
            for j in 0..geom.nlon {
                dirs.push(geom.direction(i, j));
            }
        }
        Ok(Rotator { plan, dirs })
    }

    /// r'(u) = r(Rᵀu): the particle turned by R (row-major; body = R · input).
    pub fn rotate(&self, c: &ShCoeffs, rot: &[[f64; 3]; 3]) -> Result<ShCoeffs, StatsError> {
        if c.degree() != self.plan.lmax() {
            return Err(StatsError::Invalid(format!(
                "rotator of degree {} given coefficients of degree {}",
                self.plan.lmax(),
                c.degree()
            )));
        }
        let mut g = GlGrid::zeros(self.plan.geometry().clone());
        let turned: Vec<[f64; 3]> = self
            .dirs
            .iter()
            .map(|u| {
                let mut v = [0.0; 3];
                for (j, vj) in v.iter_mut().enumerate() {
                    *vj = rot[0][j] * u[0] + rot[1][j] * u[1] + rot[2][j] * u[2];
                }
                v
            })
            .collect();
        PointEvaluator::new(c).eval_dirs(&turned, &mut g.values);
        let mut out = self.plan.analysis(&g)?;
        // b_n^0 must stay exactly 0.
        let deg = out.degree();
        let (_, b) = out.slices_mut();
        for n in 0..=deg {
            b[crate::math::coeffs::tri_index(n, 0)] = 0.0;
        }
        Ok(out)
    }
}

/// One particle after normalisation.
#[derive(Debug, Clone)]
pub struct Normalised {
    /// Shape of equivalent radius 1 in the principal frame (if pose normalisation is on).
    pub coeffs: ShCoeffs,
    /// The size divided out.
    pub equivalent_radius: f64,
    /// The rotation applied (body = R · input); identity without pose normalisation.
    pub rotation: [[f64; 3]; 3],
}

/// The identity rotation.
pub const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Normalise one particle: size by R_eq, pose by principal axes.
pub fn normalise(
    c: &ShCoeffs,
    measurer: &dyn ShapeMeasurer,
    rotator: &Rotator,
    pose: PoseNormalisation,
) -> Result<Normalised, StatsError> {
    let m = measurer.measure(c)?;
    let req = m.equivalent_radius();
    if !(req.is_finite() && req > 0.0) {
        return Err(StatsError::InvalidParticle {
            what: "shape".into(),
            msg: format!("equivalent radius {req}"),
        });
    }
    let (coeffs, rotation) = match pose {
        PoseNormalisation::PrincipalAxes => (rotator.rotate(c, &m.axes)?, m.axes),
        PoseNormalisation::None => (c.clone(), IDENTITY),
    };
    Ok(Normalised {
        coeffs: coeffs.scaled(1.0 / req),
        equivalent_radius: req,
        rotation,
    })
}

/// A uniformly distributed random rotation (from a normalised Gaussian quaternion).
pub fn random_rotation(s: &mut super::rng::Stream) -> [[f64; 3]; 3] {
    let mut q = [0.0f64; 4];
    loop {
        for v in &mut q {
            *v = s.normal();
        }
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if n > 1e-12 {
            for v in &mut q {
                *v /= n;
            }
            break;
        }
    }
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::descriptors::GridMeasurer;

    fn lumpy(deg: usize) -> ShCoeffs {
        let mut c = ShCoeffs::sphere(1.0, deg);
        c.set(1, 1, 0.05).unwrap();
        c.set(2, 0, 0.3).unwrap();
        c.set(2, 2, 0.15).unwrap();
        c.set(2, -1, 0.1).unwrap();
        c.set(3, -2, 0.06).unwrap();
        c.set(4, 3, 0.03).unwrap();
        c
    }

    #[test]
    fn rotation_matches_pointwise_and_alignment_is_idempotent() {
        let c = lumpy(6);
        let rot = Rotator::new(6).unwrap();
        let mut st = crate::stats::rng::Stream::new(1, 1);
        let r = random_rotation(&mut st);
        let c2 = rot.rotate(&c, &r).unwrap();
        let mut p = Vec::new();
        let u = [0.3f64, -0.5, 0.81];
        let nu = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        let u = [u[0] / nu, u[1] / nu, u[2] / nu];
        let ru: Vec<f64> = (0..3)
            .map(|j| (0..3).map(|i| r[i][j] * u[i]).sum())
            .collect();
        let want = eval_dir(&c, [ru[0], ru[1], ru[2]], &mut p);
        let got = eval_dir(&c2, u, &mut p);
        assert!((want - got).abs() < 1e-12, "{want} {got}");

        let m = GridMeasurer::new(6).unwrap();
        let n1 = normalise(&c2, &m, &rot, PoseNormalisation::PrincipalAxes).unwrap();
        let n0 = normalise(&c, &m, &rot, PoseNormalisation::PrincipalAxes).unwrap();
        // Same particle in two poses → same normalised coefficients.
        let d: f64 = n1
            .coeffs
            .a_slice()
            .iter()
            .zip(n0.coeffs.a_slice())
            .chain(n1.coeffs.b_slice().iter().zip(n0.coeffs.b_slice()))
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(d < 1e-9, "pose normalisation not invariant: {d}");
        let again = m.measure(&n0.coeffs).unwrap();
        assert!((again.axes[0][0] - 1.0).abs() < 1e-9 && (again.axes[2][2] - 1.0).abs() < 1e-9);
        assert!((again.equivalent_radius() - 1.0).abs() < 1e-12);
    }
}
