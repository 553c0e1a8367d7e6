//! A particle: coefficients r_SH(N) in the internal real orthonormal convention plus the
//! origin O (in the input frame) that r(θ, φ) is measured from.

use super::ShapeError;
use super::truncations::{DegreeEvaluator, DegreeGrad, angles_of};
use crate::math::ShCoeffs;

/// A star-shaped particle r(θ, φ) = Σ c_n^m Y_n^m about an origin (paper Eq. 1–4).
#[derive(Debug, Clone, PartialEq)]
pub struct Particle {
    coeffs: ShCoeffs,
    centre: [f64; 3],
}

impl Particle {
    /// Coefficients must be finite.
    pub fn new(coeffs: ShCoeffs, centre: [f64; 3]) -> Result<Self, ShapeError> {
        coeffs.check_finite()?;
        if centre.iter().any(|v| !v.is_finite()) {
            return Err(ShapeError::Invalid(format!("non-finite centre {centre:?}")));
        }
        Ok(Particle { coeffs, centre })
    }

    /// Volume (Eq. 14) of the full expansion, exact by quadrature.
    pub fn volume(&self) -> f64 {
        super::mass_properties::volume(&self.coeffs)
    }

    /// Every measure of the full expansion ([`super::measure`] at the particle's degree).
    pub fn measure(&self, opts: &super::MeasureOptions) -> Result<super::Measures, ShapeError> {
        super::measure(self, None, opts)
    }

    /// The bounding hierarchy S_K (Eq. 5–6) at the degrees `levels` (increasing; the
    /// particle's degree is added when missing), certified with the default options.
    pub fn hierarchy(&self, levels: &[usize]) -> Result<super::Hierarchy, ShapeError> {
        super::hierarchy(self, levels, &super::certify::CertifyOptions::default())
    }

    /// The abrasion curve s_K, volume and area against K (Eq. 12–13), without a wear
    /// coefficient (so without sliding distances; see [`super::abrasion_curve`]).
    pub fn abrasion_curve(
        &self,
        opts: &super::abrasion::AbrasionOptions,
    ) -> Result<super::AbrasionCurve, ShapeError> {
        super::abrasion_curve(self, None, opts)
    }

    /// The coefficients r_SH(N) (internal real orthonormal convention, `docs/conventions.md`).
    pub fn coeffs(&self) -> &ShCoeffs {
        &self.coeffs
    }

    /// The origin O of r(θ, φ) in the input frame.
    pub fn centre(&self) -> [f64; 3] {
        self.centre
    }

    /// The degree N of the expansion.
    pub fn degree(&self) -> usize {
        self.coeffs.degree()
    }

    /// r_SH(K): the expansion cut at degree K.
    pub fn truncated(&self, k: usize) -> Result<Self, ShapeError> {
        Ok(Particle {
            coeffs: self.coeffs.truncated(k)?,
            centre: self.centre,
        })
    }

    /// s · r_SH (the scaled representations r^S(K) = S_K r_SH(K), r^s(K) = s_K r_SH(K)),
    /// about the same origin.
    pub fn scaled(&self, s: f64) -> Self {
        Particle {
            coeffs: self.coeffs.scaled(s),
            centre: self.centre,
        }
    }

    /// S · r_SH(K) in one step.
    pub fn scaled_truncation(&self, k: usize, s: f64) -> Result<Self, ShapeError> {
        Ok(self.truncated(k)?.scaled(s))
    }

    /// A reusable evaluator (per thread) for many directions.
    pub fn evaluator(&self) -> DegreeEvaluator {
        DegreeEvaluator::new(&self.coeffs)
    }

    /// r(θ, φ).
    pub fn radius(&self, theta: f64, phi: f64) -> f64 {
        self.evaluator()
            .eval(super::truncations::direction(theta, phi))
    }

    /// Whether point `x` (input frame) is inside or on the surface: |x − O| ≤ r(direction).
    pub fn contains(&self, x: [f64; 3]) -> bool {
        self.contains_with(&mut self.evaluator(), x)
    }

    /// [`Self::contains`] with a reused evaluator.
    pub fn contains_with(&self, ev: &mut DegreeEvaluator, x: [f64; 3]) -> bool {
        let d = [
            x[0] - self.centre[0],
            x[1] - self.centre[1],
            x[2] - self.centre[2],
        ];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if len == 0.0 {
            return true;
        }
        len <= ev.eval(d)
    }

    /// Outward unit normal of the surface at direction (θ, φ):
    /// n ∝ r·û − ∇_S r (∇_S r = r_θ θ̂ + (r_φ / sin θ) φ̂), finite at the poles.
    pub fn normal(&self, theta: f64, phi: f64) -> [f64; 3] {
        let d = super::truncations::direction(theta, phi);
        self.normal_at(d)
    }

    /// Outward unit normal at a direction vector.
    pub fn normal_at(&self, d: [f64; 3]) -> [f64; 3] {
        let mut ev = self.evaluator();
        let mut g = vec![DegreeGrad::default(); self.degree() + 1];
        ev.eval_grad_by_degree(d, &mut g);
        let (r, gt, gp) = g
            .iter()
            .fold((0.0, 0.0, 0.0), |a, x| (a.0 + x.v, a.1 + x.gt, a.2 + x.gp));
        let (c, s, phi) = angles_of(d);
        let (sp, cp) = phi.sin_cos();
        let u = [s * cp, s * sp, c];
        let th = [c * cp, c * sp, -s];
        let ph = [-sp, cp, 0.0];
        let n = [
            r * u[0] - gt * th[0] - gp * ph[0],
            r * u[1] - gt * th[1] - gp * ph[1],
            r * u[2] - gt * th[2] - gp * ph[2],
        ];
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        [n[0] / l, n[1] / l, n[2] / l]
    }
}
