//! Contact laws behind one trait ([`ContactLaw`]), after the LAMMPS `pair granular` split:
//! a normal elastic law, normal damping from a coefficient of restitution, and a tangential
//! Cundall–Strack spring with a Coulomb limit. The same functions serve particle–particle and
//! particle–wall contacts: they take the geometry of one patch.
//!
//! Sign conventions: `n` points from body A into body B; forces are those on B (A gets the
//! opposite); v_rel = velocity of B's material point minus A's at the contact point;
//! v_n = v_rel·n < 0 while approaching.

use super::DemError;
use nalgebra::{Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// The elastic normal law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum NormalLaw {
    /// F = k δ (δ: penetration depth of the patch).
    Hooke { stiffness: f64 },
    /// F = 4/3 E* √R* δ^{3/2}, with 1/E* = (1 − ν²)/E + (1 − ν²)/E (one material) and R* from
    /// the local mean curvatures of both surfaces at the contact.
    Hertz { youngs: f64, poisson: f64 },
    /// Feng's volume-based energy law W(V) = k V^m of the overlap volume V (Feng 2021); the
    /// force is −W'(V) ∂V/∂x (m = 1 behaves like Hooke, m = 5/4 like Hertz for spheres).
    Volume { stiffness: f64, exponent: f64 },
}

impl NormalLaw {
    /// Combined modulus E* of Hertz (one material).
    pub fn effective_modulus(youngs: f64, poisson: f64) -> f64 {
        youngs / (2.0 * (1.0 - poisson * poisson))
    }

    pub fn validate(&self) -> Result<(), DemError> {
        let bad = |w: &str, v: f64| {
            Err(DemError::InvalidParameter(format!(
                "{w} must be positive and finite, got {v}"
            )))
        };
        match *self {
            NormalLaw::Hooke { stiffness } => {
                if !(stiffness.is_finite() && stiffness > 0.0) {
                    return bad("stiffness", stiffness);
                }
            }
            NormalLaw::Hertz { youngs, poisson } => {
                if !(youngs.is_finite() && youngs > 0.0) {
                    return bad("Young's modulus", youngs);
                }
                if !(poisson.is_finite() && poisson > -1.0 && poisson < 0.5) {
                    return Err(DemError::InvalidParameter(format!(
                        "Poisson's ratio must be in (-1, 0.5), got {poisson}"
                    )));
                }
            }
            NormalLaw::Volume {
                stiffness,
                exponent,
            } => {
                if !(stiffness.is_finite() && stiffness > 0.0) {
                    return bad("stiffness", stiffness);
                }
                if !(exponent.is_finite() && exponent >= 1.0) {
                    return Err(DemError::InvalidParameter(format!(
                        "the volume-law exponent must be ≥ 1, got {exponent}"
                    )));
                }
            }
        }
        Ok(())
    }
}

/// Geometry and kinematics of one patch, input of a law.
#[derive(Debug, Clone, Copy, Default)]
pub struct PatchInput {
    /// Penetration depth δ ≥ 0.
    pub penetration: f64,
    /// Effective radius R* (1/R* = H_A + H_B).
    pub radius: f64,
    /// Overlap volume V.
    pub volume: f64,
    /// |∂V/∂x|: for spheres the contact area πa² (area-weighted normals, Feng's law).
    pub volume_gradient: f64,
    /// v_n = v_rel·n.
    pub normal_speed: f64,
    /// Effective mass m_A m_B / (m_A + m_B).
    pub effective_mass: f64,
}

/// Output of the normal part.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NormalOutput {
    /// Elastic force magnitude (repulsive > 0).
    pub elastic: f64,
    /// Damping force actually applied along n (on B); elastic + damping ≥ 0.
    pub damping: f64,
    /// dF/dδ (for the tangential stiffness and time steps).
    pub stiffness: f64,
    /// Elastic energy stored.
    pub energy: f64,
}

/// A contact law: normal elastic part plus damping.
pub trait ContactLaw {
    fn normal(&self, g: &PatchInput) -> NormalOutput;
}

/// Parameters of the contact between two materials.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactModel {
    pub normal: NormalLaw,
    /// Coefficient of restitution e ∈ (0, 1]; 1: no damping.
    pub restitution: f64,
    /// Coulomb coefficient μ ≥ 0 (0: no tangential force).
    pub friction: f64,
    /// k_t / k_n (k_n = dF/dδ at the current overlap).
    pub tangential_ratio: f64,
    /// Density of both bodies (effective mass for the damping).
    pub density: f64,
    /// Compute the overlap volume by quadrature over each patch (always for the volume law).
    pub compute_volume: bool,
}

impl Default for ContactModel {
    fn default() -> Self {
        ContactModel {
            normal: NormalLaw::Hooke { stiffness: 1.0 },
            restitution: 1.0,
            friction: 0.0,
            tangential_ratio: 2.0 / 7.0,
            density: 1.0,
            compute_volume: false,
        }
    }
}

impl ContactModel {
    pub fn validate(&self) -> Result<(), DemError> {
        self.normal.validate()?;
        if !(self.restitution > 0.0 && self.restitution <= 1.0) {
            return Err(DemError::InvalidParameter(format!(
                "the coefficient of restitution must be in (0, 1], got {}",
                self.restitution
            )));
        }
        for (w, v) in [
            ("friction coefficient", self.friction),
            ("tangential stiffness ratio", self.tangential_ratio),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(DemError::InvalidParameter(format!(
                    "{w} must be ≥ 0 and finite, got {v}"
                )));
            }
        }
        if !(self.density.is_finite() && self.density > 0.0) {
            return Err(DemError::InvalidParameter(format!(
                "density must be positive and finite, got {}",
                self.density
            )));
        }
        Ok(())
    }

    pub fn needs_volume(&self) -> bool {
        self.compute_volume || matches!(self.normal, NormalLaw::Volume { .. })
    }

    /// ζ of the linear spring–dashpot with restitution e: −ln e / sqrt(π² + ln² e).
    pub fn damping_ratio(&self) -> f64 {
        let l = self.restitution.ln();
        -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
    }
}

impl ContactLaw for ContactModel {
    fn normal(&self, g: &PatchInput) -> NormalOutput {
        let d = g.penetration.max(0.0);
        let (elastic, stiffness, energy, zeta) = match self.normal {
            NormalLaw::Hooke { stiffness } => (
                stiffness * d,
                stiffness,
                0.5 * stiffness * d * d,
                self.damping_ratio(),
            ),
            NormalLaw::Hertz { youngs, poisson } => {
                let e = NormalLaw::effective_modulus(youngs, poisson);
                let sr = g.radius.max(0.0).sqrt();
                let sd = d.sqrt();
                (
                    4.0 / 3.0 * e * sr * d * sd,
                    2.0 * e * sr * sd,
                    8.0 / 15.0 * e * sr * d * d * sd,
                    // Tsuji et al. (1992): ζ scaled by sqrt(5/6) for the Hertz spring
                    self.damping_ratio() * (5.0f64 / 6.0).sqrt(),
                )
            }
            NormalLaw::Volume {
                stiffness,
                exponent,
            } => {
                let v = g.volume.max(0.0);
                let dw = stiffness * exponent * v.powf(exponent - 1.0);
                // dF/dδ ≈ W'' (dV/dδ)² + W' d²V/dδ²; the first term, with dV/dδ = |∂V/∂x|
                let d2w = if exponent > 1.0 && v > 0.0 {
                    stiffness * exponent * (exponent - 1.0) * v.powf(exponent - 2.0)
                } else {
                    0.0
                };
                let a = g.volume_gradient;
                (
                    dw * a,
                    d2w * a * a + dw * a / d.max(1e-300) * 0.5,
                    stiffness * v.powf(exponent),
                    self.damping_ratio(),
                )
            }
        };
        let gamma = 2.0 * zeta * (g.effective_mass * stiffness).max(0.0).sqrt();
        // no tension: damping never makes the normal force attractive, so the rebound is a
        // little livelier than the dashpot's e (0.632 for e = 0.6 with Hooke)
        let mut damping = -gamma * g.normal_speed;
        if elastic + damping < 0.0 {
            damping = -elastic;
        }
        NormalOutput {
            elastic,
            damping,
            stiffness,
            energy,
        }
    }
}

/// Tangential Cundall–Strack spring of one patch, kept between steps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TangentialSpring {
    /// Elastic tangential displacement ξ (world, ⟂ normal).
    pub xi: Vector3<f64>,
    /// The normal ξ was last projected on.
    pub normal: Vector3<f64>,
}

/// Result of [`tangential_step`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TangentialOutput {
    /// Force on B (⟂ n).
    pub force: Vector3<f64>,
    /// Slip length this step (|ξ_trial − ξ_new|), for Archard wear.
    pub slip: f64,
    /// ½ k_t |ξ|² after the step.
    pub energy: f64,
    /// Energy dissipated by sliding this step: ½ k_t (|ξ_trial|² − |ξ_new|²).
    pub dissipated: f64,
}

/// Carries ξ to the new contact frame: the minimal rotation from the old normal to `n`, then
/// the twist about `n` by the mean spin of the bodies about it over `dt`; magnitude kept.
pub fn rotate_spring(s: &mut TangentialSpring, n: &Vector3<f64>, spin_about_n: f64, dt: f64) {
    let len = s.xi.norm();
    if len == 0.0 {
        s.normal = *n;
        return;
    }
    if let Some(q) = UnitQuaternion::rotation_between(&s.normal, n) {
        s.xi = q * s.xi;
    }
    let twist = spin_about_n * dt;
    if twist != 0.0 {
        s.xi = UnitQuaternion::from_axis_angle(&Unit::new_unchecked(*n), twist) * s.xi;
    }
    let t = s.xi - n * n.dot(&s.xi);
    let tl = t.norm();
    s.xi = if tl > 0.0 {
        t * (len / tl)
    } else {
        Vector3::zeros()
    };
    s.normal = *n;
}

/// One Cundall–Strack step: ξ ← ξ + v_t dt, F_t = −k_t ξ on B, rescaled to μ F_n on slip.
pub fn tangential_step(
    s: &mut TangentialSpring,
    v_t: &Vector3<f64>,
    dt: f64,
    kt: f64,
    mu: f64,
    normal_force: f64,
) -> TangentialOutput {
    let trial = s.xi + v_t * dt;
    let limit = mu * normal_force.max(0.0);
    let f = trial * kt;
    let fl = f.norm();
    let (xi, slip) = if fl > limit && fl > 0.0 {
        let nx = trial * (limit / fl);
        (nx, (trial - nx).norm())
    } else {
        (trial, 0.0)
    };
    let e_trial = 0.5 * kt * trial.norm_squared();
    let energy = 0.5 * kt * xi.norm_squared();
    s.xi = xi;
    TangentialOutput {
        force: -xi * kt,
        slip,
        energy,
        dissipated: e_trial - energy,
    }
}

/// Critical time step of a spring k between masses with effective mass m: the explicit
/// (velocity-Verlet) stability limit 2/ω = 2 sqrt(m/k). Use a fraction (≤ 0.2) of it.
pub fn critical_time_step(stiffness: f64, effective_mass: f64) -> f64 {
    2.0 * (effective_mass / stiffness).sqrt()
}

/// Hertz's tangent stiffness 2 E* sqrt(R* δ) (for [`critical_time_step`] at a design overlap).
pub fn hertz_stiffness(effective_modulus: f64, radius: f64, penetration: f64) -> f64 {
    2.0 * effective_modulus * (radius * penetration).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One head-on collision of a linear spring–dashpot with effective mass `meff`, under the
    /// normal force `force(δ, separation speed)`; returns the rebound speed for impact speed 1.
    fn rebound_speed(meff: f64, force: impl Fn(f64, f64) -> f64) -> f64 {
        let (mut x, mut v) = (0.0f64, -1.0f64); // x = −δ, v = separation speed
        let dt = 1e-6;
        loop {
            let f = if -x > 0.0 { force(-x, v) } else { 0.0 };
            v += f / meff * dt;
            x += v * dt;
            if x > 0.0 && v > 0.0 {
                return v;
            }
        }
    }

    #[test]
    fn restitution_of_the_linear_dashpot() {
        let (k, e, meff) = (1e4, 0.6, 0.5);
        let m = ContactModel {
            normal: NormalLaw::Hooke { stiffness: k },
            restitution: e,
            ..Default::default()
        };
        // the damping ratio of `damping_ratio` gives e for the textbook dashpot F = kδ − γ v
        let gamma = 2.0 * m.damping_ratio() * (meff * k).sqrt();
        let textbook = rebound_speed(meff, |d, v| k * d - gamma * v);
        assert!((textbook - e).abs() < 2e-3, "textbook e = {textbook}");
        // the law clips the damping so that the force never pulls (no tension at separation)
        let law = rebound_speed(meff, |d, v| {
            let o = m.normal(&PatchInput {
                penetration: d,
                normal_speed: v,
                effective_mass: meff,
                ..Default::default()
            });
            assert!(o.elastic + o.damping >= 0.0);
            o.elastic + o.damping
        });
        let clipped = rebound_speed(meff, |d, v| (k * d - gamma * v).max(0.0));
        assert!(
            (law - clipped).abs() < 1e-12,
            "law {law}, clipped dashpot {clipped}"
        );
        // the clip dissipates less than the textbook dashpot: e = 0.6 rebounds at about 0.632
        assert!(law > textbook && law < e + 0.05, "e = {law}");
    }

    #[test]
    fn coulomb_limit_and_energy() {
        let mut s = TangentialSpring {
            xi: Vector3::zeros(),
            normal: Vector3::z(),
        };
        let o = tangential_step(&mut s, &Vector3::new(1.0, 0.0, 0.0), 0.1, 10.0, 0.5, 1.0);
        assert!((o.force.norm() - 0.5).abs() < 1e-15 && o.slip > 0.0);
        assert!((o.energy + o.dissipated - 0.5 * 10.0 * 0.01).abs() < 1e-15);
        // twist of 90° about z turns ξ from x to y
        rotate_spring(&mut s, &Vector3::z(), std::f64::consts::FRAC_PI_2, 1.0);
        assert!(s.xi.x.abs() < 1e-15 && s.xi.y > 0.0);
    }
}
