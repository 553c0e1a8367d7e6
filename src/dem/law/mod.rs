//! Contact laws behind one trait ([`ContactLaw`]), after the LAMMPS `pair granular` split:
//! a normal elastic law, normal damping from a coefficient of restitution, and a tangential
//! Cundall–Strack spring with a Coulomb limit. The same functions serve particle–particle and
//! particle–wall contacts: they take the geometry of one patch.
//!
//! Sign conventions: `n` points from body A into body B; forces are those on B (A gets the
//! opposite); v_rel = velocity of B's material point minus A's at the contact point;
//! v_n = v_rel·n < 0 while approaching.

pub mod lj_pair;
pub mod onset;
pub mod rolling;

use super::DemError;
use nalgebra::{Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// The elastic normal law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum NormalLaw {
    /// F = k δ (δ: penetration depth of the patch).
    Hooke {
        /// k (N/m).
        stiffness: f64,
    },
    /// F = 4/3 E* √R* δ^{3/2}, with 1/E* = (1 − ν²)/E + (1 − ν²)/E (one material). For a
    /// pair, R* is frozen per contact patch at its first step from the local mean curvatures
    /// at the deepest points (1/R* = H_A + H_B; [`hertz_radius`] of the mean radii where that
    /// is not defined), so that within a patch's life F derives from the potential
    /// U(δ) = 8/15 E* √R* δ^{5/2} of the penetration depth; walls use [`hertz_radius`].
    Hertz {
        /// Young's modulus E (Pa) of the equivalent material.
        youngs: f64,
        /// Poisson's ratio ν of the equivalent material.
        poisson: f64,
    },
    /// Feng's volume-based energy law W(V) = k V^m of the overlap volume V (Feng 2021); the
    /// force is −W'(V) ∂V/∂x (m = 1 behaves like Hooke, m = 5/4 like Hertz for spheres).
    Volume {
        /// k of W = k V^m (J/m^{3m}).
        stiffness: f64,
        /// m ≥ 1.
        exponent: f64,
    },
    /// The repulsive branch of a Lennard-Jones interaction of the asperities, shifted so that
    /// touching (δ = 0) sits at the potential's minimum r_m = 2^{1/6} σ: with the separation
    /// s = r_m − δ, U(δ) = 4ε[(σ/s)^{12} − (σ/s)^6] + ε and F = −dU/ds
    /// = 24ε/s [2(σ/s)^{12} − (σ/s)^6] (the molecular law of the paper's two-particle
    /// demonstration, Sec. 4, applied per patch). Below s = 0.8σ the potential continues as
    /// its second-order Taylor polynomial, so that the force stays finite ([`lennard_jones`]).
    LennardJones {
        /// Well depth ε (J).
        epsilon: f64,
        /// Length σ (m); the interaction range of the repulsive branch is r_m = 2^{1/6} σ.
        sigma: f64,
    },
}

impl NormalLaw {
    /// Combined modulus E* of Hertz (one material).
    pub fn effective_modulus(youngs: f64, poisson: f64) -> f64 {
        youngs / (2.0 * (1.0 - poisson * poisson))
    }

    /// Checks that every parameter is in range (positive stiffness, ν in (−1, 0.5), …).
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
            NormalLaw::LennardJones { epsilon, sigma } => {
                if !(epsilon.is_finite() && epsilon > 0.0) {
                    return bad("Lennard-Jones epsilon", epsilon);
                }
                if !(sigma.is_finite() && sigma > 0.0) {
                    return bad("Lennard-Jones sigma", sigma);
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
    /// The energy is U(V) of a wall contact's overlap volume ([`ContactModel::wall_elastic`]).
    pub wall_volume: bool,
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
    /// Normal force, stiffness and stored energy of one patch.
    fn normal(&self, g: &PatchInput) -> NormalOutput;
}

/// Parameters of the contact between two materials. The bodies' masses come with their
/// states (the damping uses the effective mass of the pair, [`effective_mass`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactModel {
    /// The elastic normal law.
    pub normal: NormalLaw,
    /// Coefficient of restitution e ∈ (0, 1]; 1: no damping.
    pub restitution: f64,
    /// Coulomb coefficient μ ≥ 0 (0: no tangential force).
    pub friction: f64,
    /// k_t / k_n (k_n = dF/dδ at the current overlap).
    pub tangential_ratio: f64,
    /// Compute the overlap volume by quadrature over each patch (always for the volume law).
    pub compute_volume: bool,
    /// Rolling friction μ_r ≥ 0 of the rolling spring ([`rolling::rolling_step`], k_r = k_t):
    /// the rolling couple is at most μ_r R* |F_n|. 0: off (then absent from serde output).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub rolling_friction: f64,
    /// Damping ratio η_r ∈ [0, 1] of the rolling dashpot ([`rolling::rolling_dashpot`], Ai et
    /// al. 2011), acting while the rolling spring holds; needs `rolling_friction` > 0. 0: off
    /// (then absent from serde output).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub rolling_damping: f64,
    /// Onset energy per unit mass e₀ (J/kg) of the wall law's power law (Hertz, volume):
    /// below V₀, where the pure law's U(V₀) = m e₀ (m the particle's mass), U continues as
    /// the quartic of [`onset::power_law`], so that a flat face's touch stiffness is bounded.
    /// Set by the scene's set-up from the design impact when `contact.wall_onset` asks for it
    /// (a study knob); 0: the pure law (the default; then absent from serde output).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub wall_onset: f64,
}

pub(crate) fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

pub(crate) fn is_zero_vec(v: &Vector3<f64>) -> bool {
    *v == Vector3::zeros()
}

fn zero_vec() -> Vector3<f64> {
    Vector3::zeros()
}

impl Default for ContactModel {
    fn default() -> Self {
        ContactModel {
            normal: NormalLaw::Hooke { stiffness: 1.0 },
            restitution: 1.0,
            friction: 0.0,
            tangential_ratio: 2.0 / 7.0,
            compute_volume: false,
            rolling_friction: 0.0,
            rolling_damping: 0.0,
            wall_onset: 0.0,
        }
    }
}

impl ContactModel {
    /// Checks the normal law and that e ∈ (0, 1], μ ≥ 0, k_t/k_n ≥ 0, μ_r ≥ 0, η_r ∈ [0, 1].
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
            ("rolling friction coefficient", self.rolling_friction),
            ("wall onset energy", self.wall_onset),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(DemError::InvalidParameter(format!(
                    "{w} must be ≥ 0 and finite, got {v}"
                )));
            }
        }
        if !(self.rolling_damping >= 0.0 && self.rolling_damping <= 1.0) {
            return Err(DemError::InvalidParameter(format!(
                "the rolling damping ratio must be in [0, 1], got {}",
                self.rolling_damping
            )));
        }
        Ok(())
    }

    /// Whether the law needs the overlap volume of each patch.
    pub fn needs_volume(&self) -> bool {
        self.compute_volume || matches!(self.normal, NormalLaw::Volume { .. })
    }

    /// ζ of the linear spring–dashpot with restitution e: −ln e / sqrt(π² + ln² e).
    pub fn damping_ratio(&self) -> f64 {
        let l = self.restitution.ln();
        -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
    }
}

impl ContactModel {
    /// (elastic force, dF/dδ, energy, damping ratio) of one patch of the pair laws.
    fn patch_elastic(&self, g: &PatchInput) -> (f64, f64, f64, f64) {
        let d = g.penetration.max(0.0);
        match self.normal {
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
            NormalLaw::LennardJones { epsilon, sigma } => {
                let (f, k, u) = lennard_jones(epsilon, sigma, d);
                (f, k, u, self.damping_ratio())
            }
        }
    }

    /// (elastic force |U'(V)| |∂V/∂x|, stiffness, energy U(V), damping ratio) of a wall
    /// contact of overlap volume V = `g.volume` and |∂V/∂x| = `g.volume_gradient`: the volume
    /// law's U = k V^m, the other laws' U(δ_eq) of the sphere of radius R* = `g.radius`,
    /// δ_eq = sqrt(V/(π R*)) (`g.penetration`), so U' = F(δ_eq)/(2π R* δ_eq) and a sphere on
    /// a plane, V ≈ π R δ², keeps the law's F(δ); the stiffness is the law's dF/dδ at δ_eq
    /// (exact for the sphere: W'' (dV/dδ)² + W' d²V/dδ² with dV/dδ = 2π R* δ). With
    /// `wall_onset` > 0 the power laws (Hertz, volume) take [`onset::power_law`] below V₀.
    pub fn wall_elastic(&self, g: &PatchInput) -> (f64, f64, f64, f64) {
        let v = g.volume.max(0.0);
        let a = g.volume_gradient;
        let r = g.radius.max(1e-300);
        let de = (v / (std::f64::consts::PI * r)).sqrt();
        if self.wall_onset > 0.0
            && let Some((k, m, zeta)) = self.wall_power_law(r)
        {
            let v0 = onset::onset_volume(k, m, g.effective_mass * self.wall_onset);
            if v < v0 {
                // the onset quartic; the stiffness W'' (dV/dδ)² + W' d²V/dδ² of the sphere
                let (u, u1, u2) = onset::power_law(k, m, v, v0);
                let tpr = 2.0 * std::f64::consts::PI * r;
                return (u1 * a, u2 * (tpr * de).powi(2) + u1 * tpr, u, zeta);
            }
        }
        match self.normal {
            NormalLaw::Volume {
                stiffness,
                exponent,
            } => {
                let dw = stiffness * exponent * v.powf(exponent - 1.0);
                let d2w = if exponent > 1.0 && v > 0.0 {
                    stiffness * exponent * (exponent - 1.0) * v.powf(exponent - 2.0)
                } else {
                    0.0
                };
                let dv = 2.0 * std::f64::consts::PI * r * de;
                (
                    dw * a,
                    d2w * dv * dv + dw * 2.0 * std::f64::consts::PI * r,
                    stiffness * v.powf(exponent),
                    self.damping_ratio(),
                )
            }
            _ => {
                let (f, k, u, zeta) = self.patch_elastic(&PatchInput {
                    penetration: de,
                    ..*g
                });
                let w1 = if de > 0.0 {
                    f / (2.0 * std::f64::consts::PI * r * de)
                } else {
                    0.0
                };
                (w1 * a, k, u, zeta)
            }
        }
    }
}

impl ContactModel {
    /// (k, m, damping ratio) of the wall law as k V^m, for the laws that are power laws of V
    /// at a wall of R* = `r`: the volume law, Hertz (U = 8/15 E* √R* δ_eq^{5/2}
    /// = 8/15 E* π^{−5/4} R*^{−3/4} V^{5/4}).
    fn wall_power_law(&self, r: f64) -> Option<(f64, f64, f64)> {
        match self.normal {
            NormalLaw::Volume {
                stiffness,
                exponent,
            } => Some((stiffness, exponent, self.damping_ratio())),
            NormalLaw::Hertz { youngs, poisson } => Some((
                8.0 / 15.0
                    * NormalLaw::effective_modulus(youngs, poisson)
                    * std::f64::consts::PI.powf(-1.25)
                    * r.powf(-0.75),
                1.25,
                self.damping_ratio() * (5.0f64 / 6.0).sqrt(),
            )),
            _ => None,
        }
    }
}

impl ContactLaw for ContactModel {
    fn normal(&self, g: &PatchInput) -> NormalOutput {
        let (elastic, stiffness, energy, zeta) = if g.wall_volume {
            self.wall_elastic(g)
        } else {
            self.patch_elastic(g)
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
    /// Rolling displacement ξ_r (world, ⟂ normal) of [`rolling::rolling_step`]; zero (and
    /// absent from serde output) without rolling friction.
    #[serde(default = "zero_vec", skip_serializing_if = "is_zero_vec")]
    pub rolling: Vector3<f64>,
    /// ½ k_r |ξ_r|² at the last step, with that step's k_r (J): the start of the next step's
    /// booking ([`rolling::rolling_step`]); zero (and absent from serde output) without it.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub rolling_energy: f64,
}

impl TangentialSpring {
    /// An unloaded spring (both displacements zero) on the normal `n`.
    pub fn new(n: Vector3<f64>) -> Self {
        TangentialSpring {
            xi: Vector3::zeros(),
            normal: n,
            rolling: Vector3::zeros(),
            rolling_energy: 0.0,
        }
    }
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

/// Carries ξ (and the rolling displacement ξ_r) to the new contact frame: the minimal rotation
/// from the old normal to `n`, then the twist about `n` by the mean spin of the bodies about it
/// over `dt`; magnitudes kept.
pub fn rotate_spring(s: &mut TangentialSpring, n: &Vector3<f64>, spin_about_n: f64, dt: f64) {
    let twist = spin_about_n * dt;
    if s.rolling != Vector3::zeros() {
        s.rolling = carry(s.rolling, &s.normal, n, twist);
    }
    s.xi = carry(s.xi, &s.normal, n, twist);
    s.normal = *n;
}

/// `v` (⟂ `old`) turned from `old` to `n`, twisted by `twist` about `n`, projected on the
/// plane ⟂ `n` and rescaled to its length.
fn carry(v: Vector3<f64>, old: &Vector3<f64>, n: &Vector3<f64>, twist: f64) -> Vector3<f64> {
    let len = v.norm();
    if len == 0.0 {
        return v;
    }
    let mut v = v;
    if let Some(q) = UnitQuaternion::rotation_between(old, n) {
        v = q * v;
    }
    if twist != 0.0 {
        v = UnitQuaternion::from_axis_angle(&Unit::new_unchecked(*n), twist) * v;
    }
    let t = v - n * n.dot(&v);
    let tl = t.norm();
    if tl > 0.0 {
        t * (len / tl)
    } else {
        Vector3::zeros()
    }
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

/// Shifted repulsive Lennard-Jones branch of [`NormalLaw::LennardJones`] at penetration
/// `delta`: (force, dF/dδ, energy), all zero at δ = 0. With s = 2^{1/6}σ − δ:
/// U = 4ε[(σ/s)^{12} − (σ/s)^6] + ε, F = −dU/ds = 24ε/s [2(σ/s)^{12} − (σ/s)^6]; for
/// s < 0.8σ the Taylor polynomial of degree 2 about 0.8σ (finite force at any depth).
pub fn lennard_jones(epsilon: f64, sigma: f64, delta: f64) -> (f64, f64, f64) {
    let rm = 2f64.powf(1.0 / 6.0) * sigma;
    let d = delta.max(0.0);
    let u = |s: f64| {
        let x6 = (sigma / s).powi(6);
        4.0 * epsilon * (x6 * x6 - x6) + epsilon
    };
    let f = |s: f64| {
        let x6 = (sigma / s).powi(6);
        24.0 * epsilon / s * (2.0 * x6 * x6 - x6)
    };
    // dF/dδ = −dF/ds = d²U/ds²
    let k = |s: f64| {
        let x6 = (sigma / s).powi(6);
        24.0 * epsilon / (s * s) * (26.0 * x6 * x6 - 7.0 * x6)
    };
    if d == 0.0 {
        return (0.0, k(rm), 0.0);
    }
    let sc = 0.8 * sigma;
    let s = rm - d;
    if s >= sc {
        (f(s), k(s), u(s))
    } else {
        let t = sc - s;
        (
            f(sc) + k(sc) * t,
            k(sc),
            u(sc) + f(sc) * t + 0.5 * k(sc) * t * t,
        )
    }
}

/// Effective mass m_A m_B / (m_A + m_B) = 1 / (1/m_A + 1/m_B); an infinite mass (a wall, a
/// fixed body) gives the other's mass.
pub fn effective_mass(mass_a: f64, mass_b: f64) -> f64 {
    1.0 / (1.0 / mass_a + 1.0 / mass_b)
}

/// Hertz effective radius R* of a pair from the bodies' mean radii r̄ (radius a_00 Y_00 of
/// the degree-0 term) and an extra mean curvature `h_extra` (a wall's: 0 for a plane,
/// −1/(2R) inside a cylinder of radius R): 1/R* = 1/r̄_A + 1/r̄_B + 2 h_extra, with
/// `f64::INFINITY` for an absent body. Fixed per pair of shapes, so that the Hertz force is a
/// potential force (a radius taken from the local curvature at a moving contact point is not).
/// Non-positive sums (a body larger than the drum) fall back to the smaller mean radius.
pub fn hertz_radius(mean_a: f64, mean_b: f64, h_extra: f64) -> f64 {
    let k = 1.0 / mean_a + 1.0 / mean_b + 2.0 * h_extra;
    if k > 0.0 { 1.0 / k } else { mean_a.min(mean_b) }
}

/// Geometry and kinematics of one patch, input of [`ContactModel::patch_response`].
#[derive(Debug, Clone, Copy, Default)]
pub struct PatchGeometry {
    /// Penetration depth δ ≥ 0 (m).
    pub penetration: f64,
    /// −∂δ/∂x_B = ∂δ/∂x_A (dimensionless, ≈ the normal): the pair laws of δ (Hooke, Hertz,
    /// Lennard-Jones) apply their elastic force F(δ) = U'(δ) along it, so that it is minus
    /// the gradient of U(δ(pose)). Zero: along `normal` (walls, the volume law).
    pub penetration_gradient: Vector3<f64>,
    /// −∂δ/∂θ_B (m) for a rotation of B about the contact point: the elastic couple on B about
    /// it is F(δ) times this (A gets the opposite).
    pub penetration_moment: Vector3<f64>,
    /// Effective radius R* (m) for Hertz.
    pub radius: f64,
    /// Overlap volume V (m³), for the volume law.
    pub volume: f64,
    /// −∂V/∂x_B = ∂V/∂x_A (m²): the vector area ½(∫_{∂A∩B} n_A dS − ∫_{∂B∩A} n_B dS), the
    /// volume law's force direction; zero for the other laws.
    pub volume_gradient: Vector3<f64>,
    /// ½(M_A(c) − M_B(c)) (m³) with M_X(c) = ∫_{∂X∩other} (x − c) × n_X dS about the contact
    /// point c: −∂V/∂θ_B for a rotation of B about c. With it the volume law's torque on B
    /// about c is W'(V) times this couple (zero for the other laws).
    pub volume_moment: Vector3<f64>,
    /// Unit normal from A into B.
    pub normal: Vector3<f64>,
    /// Velocity of B's material point minus A's at the contact point (m/s).
    pub relative_velocity: Vector3<f64>,
    /// Mean spin of the two bodies about the normal (rad/s), for the spring's twist.
    pub spin_about_normal: f64,
    /// ω_B − ω_A (rad/s), for the rolling spring (unused without rolling friction).
    pub relative_angular_velocity: Vector3<f64>,
    /// Effective mass of the pair (kg), [`effective_mass`].
    pub effective_mass: f64,
}

/// Forces of one patch from [`ContactModel::patch_response`] (on B; A gets the opposite).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PatchForces {
    /// Total force on B (N), acting at the contact point.
    pub force: Vector3<f64>,
    /// Couple on B about the contact point (N m; A gets the opposite): W'(V) times
    /// [`PatchGeometry::volume_moment`] for the volume law, F(δ) times
    /// [`PatchGeometry::penetration_moment`] for the laws of δ. It is elastic
    /// (part of the potential force, not of `nonconservative`).
    pub couple: Vector3<f64>,
    /// Its non-conservative part (damping + tangential), whose work with the full-step
    /// velocities is the energy dissipated (the tangential spring's stored energy included).
    pub nonconservative: Vector3<f64>,
    /// Normal force magnitude, elastic + damping (N).
    pub normal_force: f64,
    /// Tangential force on B (⟂ n).
    pub tangential_force: Vector3<f64>,
    /// Energy of the normal elastic law (J); the tangential spring is not in it.
    pub elastic_energy: f64,
    /// ½ k_t |ξ|² of the tangential spring (J).
    pub tangential_energy: f64,
    /// Damping power estimate −F_d v_n times dt (J).
    pub damping_dissipated: f64,
    /// Energy lost by Coulomb sliding this step (J).
    pub friction_dissipated: f64,
    /// Slip length this step (m), for Archard wear.
    pub slip: f64,
    /// Normal tangent stiffness dF/dδ (N/m).
    pub stiffness: f64,
    /// Rolling couple on B (N m, ⟂ n; A gets the opposite): non-conservative, its work with
    /// the full-step angular velocities is dissipated (the rolling spring's energy included).
    pub rolling_couple: Vector3<f64>,
    /// ½ k_r |ξ_r|² of the rolling spring (J).
    pub rolling_energy: f64,
    /// Work taken by the rolling couple this step minus the change of the rolling spring's
    /// energy (J): slider, dashpot and the spring's change of stiffness, so that over a
    /// trajectory −Σ M·ω_⊥ dt = Δ(½ k_r |ξ_r|²) + Σ of this ([`rolling::rolling_step`]).
    pub rolling_dissipated: f64,
}

impl ContactModel {
    /// The whole law of one patch: normal force (elastic + clipped damping, along the volume
    /// gradient for the volume law) and the Cundall–Strack spring `spring`, carried to the
    /// patch's normal (twist included) and stepped with the tangential velocity over `dt`.
    /// Shared by particle pairs and walls.
    pub fn patch_response(
        &self,
        g: &PatchGeometry,
        spring: &mut TangentialSpring,
        dt: f64,
    ) -> PatchForces {
        self.response(g, false, spring, dt)
    }

    /// [`Self::patch_response`] of a wall contact: the energy is U(V) of the overlap volume
    /// `g.volume` for every law ([`Self::wall_elastic`]), the force U'(V) `g.volume_gradient`
    /// and the couple U'(V) `g.volume_moment`.
    pub fn wall_response(
        &self,
        g: &PatchGeometry,
        spring: &mut TangentialSpring,
        dt: f64,
    ) -> PatchForces {
        self.response(g, true, spring, dt)
    }

    fn response(
        &self,
        g: &PatchGeometry,
        wall_volume: bool,
        spring: &mut TangentialSpring,
        dt: f64,
    ) -> PatchForces {
        let n = g.normal;
        let vn = g.relative_velocity.dot(&n);
        let vt = g.relative_velocity - n * vn;
        let gl = g.volume_gradient.norm();
        let no = self.normal(&PatchInput {
            penetration: g.penetration,
            radius: g.radius,
            volume: g.volume,
            volume_gradient: gl,
            normal_speed: vn,
            effective_mass: g.effective_mass,
            wall_volume,
        });
        let f_normal = no.elastic + no.damping;
        let volume_law =
            (wall_volume || matches!(self.normal, NormalLaw::Volume { .. })) && gl > 0.0;
        let dir = if volume_law {
            g.volume_gradient / gl
        } else {
            n
        };
        // W'(V) = elastic / |∂V/∂x|
        let couple = if volume_law {
            g.volume_moment * (no.elastic / gl)
        } else {
            g.penetration_moment * no.elastic
        };
        // the elastic force: −U' times the gradient of the law's variable (V or δ)
        let elastic_force = if volume_law {
            dir * no.elastic
        } else if g.penetration_gradient != Vector3::zeros() {
            g.penetration_gradient * no.elastic
        } else {
            n * no.elastic
        };
        rotate_spring(spring, &n, g.spin_about_normal, dt);
        let kt = self.tangential_ratio * no.stiffness;
        let to = if self.friction > 0.0 && kt > 0.0 {
            tangential_step(spring, &vt, dt, kt, self.friction, f_normal)
        } else {
            spring.xi = Vector3::zeros();
            TangentialOutput::default()
        };
        // the rolling spring, k_r = k_t (Luding 2008 takes k_r of the order of k_t)
        let ro = if self.rolling_friction > 0.0 && kt > 0.0 {
            rolling::rolling_step(
                &mut spring.rolling,
                &mut spring.rolling_energy,
                &n,
                &g.relative_angular_velocity,
                g.radius,
                dt,
                kt,
                self.rolling_friction,
                f_normal,
                rolling::rolling_dashpot(self.rolling_damping, kt, g.radius, g.effective_mass),
            )
        } else {
            spring.rolling = Vector3::zeros();
            spring.rolling_energy = 0.0;
            rolling::RollingOutput::default()
        };
        PatchForces {
            force: elastic_force + dir * no.damping + to.force,
            couple,
            nonconservative: dir * no.damping + to.force,
            normal_force: f_normal,
            tangential_force: to.force,
            elastic_energy: no.energy,
            tangential_energy: to.energy,
            damping_dissipated: -no.damping * vn * dt,
            friction_dissipated: to.dissipated,
            slip: to.slip,
            stiffness: no.stiffness,
            rolling_couple: ro.couple,
            rolling_energy: ro.energy,
            rolling_dissipated: ro.dissipated,
        }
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

    /// The elastic force of every law is −dU/dδ of its energy (central differences), and
    /// Hertz and Hooke match their closed forms.
    #[test]
    fn forces_derive_from_the_energies() {
        let laws = [
            NormalLaw::Hooke { stiffness: 3e4 },
            NormalLaw::Hertz {
                youngs: 1e8,
                poisson: 0.25,
            },
            NormalLaw::LennardJones {
                epsilon: 2e-6,
                sigma: 1e-4,
            },
        ];
        for law in laws {
            let m = ContactModel {
                normal: law,
                ..Default::default()
            };
            let at = |d: f64| {
                m.normal(&PatchInput {
                    penetration: d,
                    radius: 1e-3,
                    effective_mass: 1.0,
                    ..Default::default()
                })
            };
            assert_eq!(at(0.0).elastic, 0.0);
            assert!(at(0.0).energy.abs() < 1e-25, "{law:?}");
            // LJ: on both sides of the switch to the Taylor continuation (δ = 0.3225 σ)
            for d in [1e-6, 3e-6, 2e-5, 3.1e-5, 3.3e-5, 5e-5] {
                let h = 1e-9;
                let fd = (at(d + h).energy - at(d - h).energy) / (2.0 * h);
                let f = at(d).elastic;
                assert!(
                    (fd - f).abs() <= 1e-6 * f.abs(),
                    "{law:?} δ={d}: {fd} vs {f}"
                );
                let kd = (at(d + h).elastic - at(d - h).elastic) / (2.0 * h);
                assert!(
                    (kd - at(d).stiffness).abs() <= 1e-5 * kd.abs(),
                    "{law:?} δ={d}: stiffness {kd} vs {}",
                    at(d).stiffness
                );
                let exact = match law {
                    NormalLaw::Hooke { stiffness } => stiffness * d,
                    NormalLaw::Hertz { youngs, poisson } => {
                        let es = youngs / (2.0 * (1.0 - poisson * poisson));
                        4.0 / 3.0 * es * (1e-3f64).sqrt() * d.powf(1.5)
                    }
                    NormalLaw::LennardJones { epsilon, sigma } => {
                        let s = 2f64.powf(1.0 / 6.0) * sigma - d;
                        if s >= 0.8 * sigma {
                            24.0 * epsilon / s * (2.0 * (sigma / s).powi(12) - (sigma / s).powi(6))
                        } else {
                            f
                        }
                    }
                    NormalLaw::Volume { .. } => unreachable!(),
                };
                assert!(
                    (f - exact).abs() <= 1e-12 * exact,
                    "{law:?}: {f} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn pair_helpers_and_patch_split() {
        // an infinite mass (a wall) leaves the other's mass
        assert_eq!(effective_mass(2.0, f64::INFINITY), 2.0);
        assert!((effective_mass(2.0, 2.0) - 1.0).abs() < 1e-15);
        // two equal spheres: R* = r/2; a sphere on a plane: R* = r; inside a drum of radius
        // 4r: 1/R* = 1/r − 1/(4r)
        assert!((hertz_radius(1.0, 1.0, 0.0) - 0.5).abs() < 1e-15);
        assert_eq!(hertz_radius(1.0, f64::INFINITY, 0.0), 1.0);
        assert!((hertz_radius(1.0, f64::INFINITY, -0.5 / 4.0) - 4.0 / 3.0).abs() < 1e-15);
        // the non-conservative part is the damping along n plus the tangential force
        let m = ContactModel {
            normal: NormalLaw::Hooke { stiffness: 1e3 },
            restitution: 0.5,
            friction: 0.3,
            ..Default::default()
        };
        let n = Vector3::new(0.0, 0.6, 0.8);
        let mut spring = TangentialSpring::new(n);
        let v = Vector3::new(0.2, 0.1, -0.3);
        let pf = m.patch_response(
            &PatchGeometry {
                penetration: 1e-3,
                normal: n,
                relative_velocity: v,
                effective_mass: 0.1,
                ..Default::default()
            },
            &mut spring,
            1e-4,
        );
        let elastic = n * 1.0;
        assert!((pf.force - pf.nonconservative - elastic).norm() < 1e-14);
        assert!(pf.tangential_force.dot(&n).abs() < 1e-15);
        let vn = v.dot(&n);
        let gamma = 2.0 * m.damping_ratio() * (0.1f64 * 1e3).sqrt();
        let damping = (pf.nonconservative - pf.tangential_force).dot(&n);
        assert!(
            (damping + gamma * vn).abs() < 1e-14,
            "{damping} vs {}",
            -gamma * vn
        );
        assert!((pf.elastic_energy - 0.5 * 1e3 * 1e-6).abs() < 1e-18);
    }

    #[test]
    fn coulomb_limit_and_energy() {
        let mut s = TangentialSpring::new(Vector3::z());
        let o = tangential_step(&mut s, &Vector3::new(1.0, 0.0, 0.0), 0.1, 10.0, 0.5, 1.0);
        assert!((o.force.norm() - 0.5).abs() < 1e-15 && o.slip > 0.0);
        assert!((o.energy + o.dissipated - 0.5 * 10.0 * 0.01).abs() < 1e-15);
        // twist of 90° about z turns ξ from x to y
        rotate_spring(&mut s, &Vector3::z(), std::f64::consts::FRAC_PI_2, 1.0);
        assert!(s.xi.x.abs() < 1e-15 && s.xi.y > 0.0);
    }

    /// Runs `steps` steps of one patch through `respond` (geometry of step k from `at`) and
    /// checks the rolling spring's booking: the work taken by the rolling couple with the
    /// step's ω_rel, −Σ M·ω_rel dt, equals the spring's final energy (it starts unloaded) plus
    /// Σ `rolling_dissipated`, to round-off. Returns (steps held, steps at the slider).
    fn rolling_booking(
        m: &ContactModel,
        steps: usize,
        dt: f64,
        at: impl Fn(f64) -> PatchGeometry,
        respond: impl Fn(&ContactModel, &PatchGeometry, &mut TangentialSpring) -> PatchForces,
    ) -> (usize, usize) {
        let mut spring = TangentialSpring::new(at(0.0).normal);
        let (mut work, mut lost, mut scale) = (0.0, 0.0, 0.0);
        let (mut held, mut slid, mut e_max) = (0, 0, 0.0f64);
        for k in 0..steps {
            let g = at(k as f64 * dt);
            let pf = respond(m, &g, &mut spring);
            let w = -pf.rolling_couple.dot(&g.relative_angular_velocity) * dt;
            work += w;
            lost += pf.rolling_dissipated;
            scale += w.abs() + pf.rolling_dissipated.abs();
            assert_eq!(pf.rolling_energy, spring.rolling_energy);
            e_max = e_max.max(pf.rolling_energy);
            let cap = m.rolling_friction * g.radius * pf.normal_force;
            if (pf.rolling_couple.norm() / cap - 1.0).abs() < 1e-9 {
                slid += 1;
            } else {
                held += 1;
            }
        }
        let e = spring.rolling_energy;
        assert!(
            (work - e - lost).abs() <= 1e-12 * scale,
            "work {work:e} vs stored {e:e} + dissipated {lost:e}: {:e} of {scale:e}",
            work - e - lost
        );
        // the spring was loaded and the slider acted
        assert!(
            e_max > 0.0 && lost > 0.0,
            "largest stored {e_max:e}, dissipated {lost:e}, held {held}, slid {slid}"
        );
        (held, slid)
    }

    /// A sphere (R = 1 mm, m = 1.1e-5 kg) rolling to and fro on a plane, the wall law with Hertz
    /// (k_r follows the breathing overlap), with and without the rolling dashpot.
    #[test]
    fn rolling_work_is_stored_plus_dissipated_for_a_sphere_on_a_plane() {
        let (r, mass, d0) = (1e-3, 1.1e-5, 1e-6);
        let tau = std::f64::consts::TAU;
        for eta in [0.0, 0.3] {
            let m = ContactModel {
                normal: NormalLaw::Hertz {
                    youngs: 1e7,
                    poisson: 0.25,
                },
                restitution: 0.5,
                friction: 0.5,
                rolling_friction: 0.05,
                rolling_damping: eta,
                ..Default::default()
            };
            let at = |t: f64| {
                let d = d0 * (1.0 + 0.3 * (tau * t / 1.3e-3).sin());
                let dd = d0 * 0.3 * tau / 1.3e-3 * (tau * t / 1.3e-3).cos();
                let n = Vector3::z();
                PatchGeometry {
                    penetration: d,
                    radius: r,
                    volume: std::f64::consts::PI * r * d * d,
                    volume_gradient: n * (tau * r * d),
                    normal: n,
                    relative_velocity: -n * dd,
                    relative_angular_velocity: Vector3::new(0.0, (tau * t / 1e-3).sin(), 0.0),
                    effective_mass: mass,
                    ..Default::default()
                }
            };
            let (held, slid) =
                rolling_booking(&m, 4000, 1e-6, at, |m, g, s| m.wall_response(g, s, 1e-6));
            assert!(held > 200 && slid > 200, "held {held}, slid {slid}");
        }
    }

    /// Two grains (R* = 0.5 mm) pressed and rolled on each other: the volume law's k_r with the
    /// overlap, the normal turning (the spring carried), both spins changing, the dashpot on.
    #[test]
    fn rolling_work_is_stored_plus_dissipated_for_two_grains() {
        let (r, mass, d0) = (5e-4, 6e-6, 1e-6);
        let tau = std::f64::consts::TAU;
        let m = ContactModel {
            normal: NormalLaw::Volume {
                stiffness: 2.1e6,
                exponent: 1.25,
            },
            restitution: 0.5,
            friction: 0.5,
            rolling_friction: 0.05,
            rolling_damping: 0.3,
            ..Default::default()
        };
        let at = |t: f64| {
            let d = d0 * (1.0 + 0.5 * (tau * t / 0.9e-3).sin());
            let dd = d0 * 0.5 * tau / 0.9e-3 * (tau * t / 0.9e-3).cos();
            let th = 0.3 * (tau * t / 2.1e-3).sin();
            let n = Vector3::new(0.0, th.sin(), th.cos());
            let wa = Vector3::new(
                (tau * t / 1.1e-3).cos(),
                0.4 * (tau * t / 0.7e-3).sin(),
                3.0,
            );
            let wb = Vector3::new(
                -0.5 * (tau * t / 1.7e-3).sin(),
                0.8 * (tau * t / 1e-3).cos(),
                -1.0,
            );
            let v = std::f64::consts::PI * r * d * d;
            PatchGeometry {
                penetration: d,
                radius: r,
                volume: v,
                volume_gradient: n * (tau * r * d),
                normal: n,
                relative_velocity: -n * dd,
                spin_about_normal: 0.5 * (wa + wb).dot(&n),
                relative_angular_velocity: wb - wa,
                effective_mass: mass,
                ..Default::default()
            }
        };
        let (held, slid) =
            rolling_booking(&m, 4000, 1e-6, at, |m, g, s| m.patch_response(g, s, 1e-6));
        assert!(held > 200 && slid > 200, "held {held}, slid {slid}");
    }
}
