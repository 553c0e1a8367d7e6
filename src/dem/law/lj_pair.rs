//! The paper's Lennard-Jones asperity interaction (Sec. 4, l. 273–274: "both particles were
//! discretised in order to calculate the interparticle force using a Lennard-Jones molecular
//! interaction"; l. 302–304: "the net force is calculated as the sum of the forces from each
//! individual asperity"). The paper gives neither the form of the sum nor ε, σ; here:
//!
//! U = Σ_i Σ_j a_i a_j φ(|x_i − y_j|)
//!
//! over the asperities x_i of A and y_j of B (the top-level surface nodes of Sec. 3.3, Eq. 7–8,
//! each with the area a_i of its cell), so that U tends to the surface double integral
//! ∫∫ φ(|x − y|) dA_x dA_y as the density grows (ε is then a well depth per unit area of each
//! surface, J/m⁴). φ is the 12-6 potential u(r) = 4ε[(σ/r)^{12} − (σ/r)^6], attractive beyond
//! r_m = 2^{1/6}σ, shifted in value and slope at the cut-off r_c (φ(r_c) = φ'(r_c) = 0, the
//! "shifted-force" truncation, so that force and energy are continuous when pairs enter the
//! cut-off), and continued below r_in = 0.8σ by its degree-2 Taylor polynomial (finite force
//! when surfaces overlap). [`LjPair::sphere_sphere`] is the closed form of the double integral
//! for two spheres (the independent check of the sum).

use crate::dem::DemError;
use std::f64::consts::PI;

/// Inner radius of the 12-6 branch, in units of σ.
pub const INNER: f64 = 0.8;

/// Default cut-off, in units of σ.
pub const DEFAULT_CUTOFF: f64 = 2.5;

/// Parameters of the pairwise asperity potential (module docs), with the shift constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LjPair {
    epsilon: f64,
    sigma: f64,
    cutoff: f64,
    /// u(r_c), u'(r_c)
    uc: [f64; 2],
    /// u(r_in), u'(r_in), u''(r_in)
    ui: [f64; 3],
}

/// u, u', u'' of the 12-6 potential.
fn lj(epsilon: f64, sigma: f64, r: f64) -> [f64; 3] {
    let x6 = (sigma / r).powi(6);
    let x12 = x6 * x6;
    [
        4.0 * epsilon * (x12 - x6),
        -24.0 * epsilon / r * (2.0 * x12 - x6),
        24.0 * epsilon / (r * r) * (26.0 * x12 - 7.0 * x6),
    ]
}

impl LjPair {
    /// Well depth `epsilon` (> 0, per unit area², J/m⁴), length `sigma` (> 0), cut-off
    /// (default 2.5 σ; must exceed r_in = 0.8 σ).
    pub fn new(epsilon: f64, sigma: f64, cutoff: Option<f64>) -> Result<Self, DemError> {
        let bad = |w: &str, v: f64| {
            DemError::InvalidParameter(format!("{w} must be positive and finite, got {v}"))
        };
        if !(epsilon.is_finite() && epsilon > 0.0) {
            return Err(bad("Lennard-Jones epsilon", epsilon));
        }
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(bad("Lennard-Jones sigma", sigma));
        }
        let cutoff = cutoff.unwrap_or(DEFAULT_CUTOFF * sigma);
        if !(cutoff.is_finite() && cutoff > INNER * sigma) {
            return Err(DemError::InvalidParameter(format!(
                "the Lennard-Jones cut-off must be finite and > {INNER} sigma = {}, got {cutoff}",
                INNER * sigma
            )));
        }
        let c = lj(epsilon, sigma, cutoff);
        Ok(LjPair {
            epsilon,
            sigma,
            cutoff,
            uc: [c[0], c[1]],
            ui: lj(epsilon, sigma, INNER * sigma),
        })
    }

    /// ε.
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }

    /// σ.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// Cut-off r_c.
    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }

    /// (φ(r), φ'(r)) of one pair of unit areas; (0, 0) at r ≥ r_c.
    #[inline]
    pub fn potential(&self, r: f64) -> (f64, f64) {
        if r >= self.cutoff {
            return (0.0, 0.0);
        }
        let ri = INNER * self.sigma;
        let (u, du) = if r >= ri {
            let x6 = (self.sigma / r).powi(6);
            let x12 = x6 * x6;
            (
                4.0 * self.epsilon * (x12 - x6),
                -24.0 * self.epsilon / r * (2.0 * x12 - x6),
            )
        } else {
            let t = r - ri;
            (
                self.ui[0] + t * (self.ui[1] + 0.5 * t * self.ui[2]),
                self.ui[1] + t * self.ui[2],
            )
        };
        (
            u - self.uc[0] - (r - self.cutoff) * self.uc[1],
            du - self.uc[1],
        )
    }

    /// P(s) = ∫ φ(s) s ds and Q(s) = ∫ P(s) ds on [r_in, r_c] (closed forms).
    fn pq(&self, s: f64) -> (f64, f64) {
        let (e, s6) = (self.epsilon, self.sigma.powi(6));
        let s12 = s6 * s6;
        let a0 = self.uc[0] - self.cutoff * self.uc[1];
        let b = self.uc[1];
        let p = 4.0 * e * (-s12 / (10.0 * s.powi(10)) + s6 / (4.0 * s.powi(4)))
            - a0 * s * s / 2.0
            - b * s.powi(3) / 3.0;
        let q = 4.0 * e * (s12 / (90.0 * s.powi(9)) - s6 / (12.0 * s.powi(3)))
            - a0 * s.powi(3) / 6.0
            - b * s.powi(4) / 12.0;
        (p, q)
    }

    /// Closed form of U = ∫∫ φ(|x − y|) dA dA over two spheres of radii `r1`, `r2` at centre
    /// distance `d`, and the force on sphere 2 along the line of centres F = −dU/dd (> 0
    /// repulsive). With the shell identity ∫_{S1} f(|x − p|) dA = (2π r1/D) ∫_{|D−r1|}^{D+r1}
    /// f(s) s ds and the distribution dA_2 = (2π r2/d) D dD of the distance D of B's points
    /// from A's centre: U = (4π² r1 r2/d) H(g), g = d − r1 − r2,
    /// H(g) = P(r_c)(r_c − g) − Q(r_c) + Q(g) for r_in ≤ g < r_c (0 beyond). `None` outside
    /// the range of the closed form (g < r_in, or a radius below r_c/2).
    pub fn sphere_sphere(&self, r1: f64, r2: f64, d: f64) -> Option<(f64, f64)> {
        let g = d - r1 - r2;
        if g < INNER * self.sigma || r1.min(r2) < 0.5 * self.cutoff {
            return None;
        }
        if g >= self.cutoff {
            return Some((0.0, 0.0));
        }
        let (pc, qc) = self.pq(self.cutoff);
        let (pg, qg) = self.pq(g);
        let h = pc * (self.cutoff - g) - qc + qg;
        let dh = pg - pc;
        let k = 4.0 * PI * PI * r1 * r2;
        Some((k / d * h, k / (d * d) * h - k / d * dh))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn potential_is_smooth_at_the_cutoff_and_inner_radius() {
        let l = LjPair::new(2.0, 0.1, None).unwrap();
        let rc = l.cutoff();
        let (u, du) = l.potential(rc * (1.0 - 1e-9));
        assert!(u.abs() < 1e-12 && du.abs() < 1e-6, "{u} {du}");
        assert_eq!(l.potential(rc), (0.0, 0.0));
        let ri = INNER * 0.1;
        let (a, da) = l.potential(ri * (1.0 + 1e-12));
        let (b, db) = l.potential(ri * (1.0 - 1e-12));
        assert!((a - b).abs() < 1e-6 * a.abs() && (da - db).abs() < 1e-6 * da.abs());
        // φ' = dφ/dr by central differences, both branches; attraction beyond r_m
        for r in [0.03, 0.07, 0.1, 0.112, 0.15, 0.2, 0.24] {
            let h = 1e-7;
            let fd = (l.potential(r + h).0 - l.potential(r - h).0) / (2.0 * h);
            let (_, d) = l.potential(r);
            assert!((fd - d).abs() <= 1e-6 * d.abs().max(1.0), "{r}: {fd} {d}");
        }
        assert!(l.potential(0.15).1 > 0.0 && l.potential(0.1).1 < 0.0);
    }

    #[test]
    fn sphere_closed_form_matches_its_own_derivative() {
        let l = LjPair::new(1.0, 0.1, None).unwrap();
        for g in [0.09, 0.11, 0.13, 0.2] {
            let d = 1.7 + g;
            let (_, f) = l.sphere_sphere(1.0, 0.7, d).unwrap();
            let h = 1e-6;
            let fd = -(l.sphere_sphere(1.0, 0.7, d + h).unwrap().0
                - l.sphere_sphere(1.0, 0.7, d - h).unwrap().0)
                / (2.0 * h);
            assert!((fd - f).abs() <= 1e-7 * f.abs(), "{g}: {fd} {f}");
        }
        assert!(l.sphere_sphere(1.0, 0.7, 1.7 + 0.05).is_none());
    }

    #[test]
    fn bad_parameters_are_errors() {
        assert!(LjPair::new(0.0, 1.0, None).is_err());
        assert!(LjPair::new(1.0, f64::NAN, None).is_err());
        assert!(LjPair::new(1.0, 1.0, Some(0.5)).is_err());
        assert!(LjPair::new(1.0, 1.0, Some(f64::INFINITY)).is_err());
    }
}
