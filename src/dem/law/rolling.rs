//! Rolling resistance: the elastic–plastic spring–dashpot (EPSD) of Ai et al. (2011), model C,
//! on the relative rolling displacement of a patch (Luding 2008, Sec. 2.3; Wang et al. 2015,
//! Eq. 31; LAMMPS `pair granular` `rolling sds`, whose `gamma_roll` is the dashpot).
//!
//! With ω_rel = ω_B − ω_A and n from A into B, the rolling displacement ξ_r (m, ⟂ n) grows as
//! dξ_r = R* ω_⊥ dt, ω_⊥ = ω_rel − (ω_rel·n) n (twisting about n excluded). The spring couple
//! on B is M_k = −k_r R* ξ_r, clipped to |M_k| ≤ μ_r R* |F_n| by shortening ξ_r (the slider).
//! While the spring holds, a dashpot adds M_d = −c_r ω_⊥; at full mobilisation it is off (Ai et
//! al.'s f = 0). A gets −M_B: a pure couple, so the pair's angular momentum is unchanged. ξ_r is
//! LAMMPS' rolling history vector R*(ω_rel × n) turned by 90° about n, so that magnitudes and
//! the limit are the same. The power is M_B·ω_rel; the stored energy ½ k_r |ξ_r|².
//!
//! Ai, Chen, Rotter, Ooi (2011), Assessment of rolling resistance models in discrete element
//! simulations, Powder Technol. 206, 269–282: c_r = η_r · 2 sqrt(I_r K_r) with the rotational
//! stiffness K_r = k_r R*² and I_r the moment of inertia of the rocking mode. Here I_r = 7/5 m*
//! R*² ([`rolling_dashpot`]), exact for a sphere rocking on a plane about its contact point.

use nalgebra::Vector3;

/// Result of [`rolling_step`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RollingOutput {
    /// Couple on B (N m, ⟂ n); A gets the opposite.
    pub couple: Vector3<f64>,
    /// ½ k_r |ξ_r|² after the step (J).
    pub energy: f64,
    /// Work taken from the bodies this step, −M·ω_⊥ dt with the step's ω_rel, minus the change
    /// of the stored energy (J): the slider's loss, the dashpot's, the end-of-step spring's
    /// ½ k_r |Δξ|² and the energy change of a changed k_r. Over a trajectory −Σ M·ω_⊥ dt =
    /// Δ(½ k_r |ξ_r|²) + Σ `dissipated` to round-off.
    pub dissipated: f64,
    /// The dashpot's share of `dissipated`, c_r |ω_⊥|² dt (J).
    pub damping_dissipated: f64,
}

/// Dashpot coefficient c_r = η_r · 2 sqrt(I_r K_r) (N m s) of damping ratio `eta` for the
/// rocking mode of a patch: K_r = k_r R*², I_r = 7/5 m* R*² (a sphere of radius R* and mass m*
/// rocking on a plane about its contact point; Ai et al. 2011 take I_r from the bodies' inertia
/// about the contact point, which a shape-agnostic patch does not know).
pub fn rolling_dashpot(eta: f64, kr: f64, radius: f64, effective_mass: f64) -> f64 {
    2.0 * eta * radius * radius * (1.4 * effective_mass * kr).max(0.0).sqrt()
}

/// One step of the rolling spring `xi` (kept per patch, ⟂ `n`): ξ ← ξ + R* ω_⊥ dt,
/// F_r = −k_r ξ rescaled to μ_r |F_n| on slip, couple on B R* F_r, plus the dashpot −c_r ω_⊥
/// (`damping` = c_r of [`rolling_dashpot`]) unless the slider acts. `stored` is the spring's
/// energy at the last step (with that step's k_r) and becomes ½ k_r |ξ|².
#[allow(clippy::too_many_arguments)]
pub fn rolling_step(
    xi: &mut Vector3<f64>,
    stored: &mut f64,
    n: &Vector3<f64>,
    omega_rel: &Vector3<f64>,
    radius: f64,
    dt: f64,
    kr: f64,
    mu_r: f64,
    normal_force: f64,
    damping: f64,
) -> RollingOutput {
    let w_perp = omega_rel - n * n.dot(omega_rel);
    let step = w_perp * (radius * dt);
    let trial = *xi + step;
    let limit = mu_r * normal_force.max(0.0);
    let fl = kr * trial.norm();
    let slips = fl > limit && fl > 0.0;
    let new = if slips { trial * (limit / fl) } else { trial };
    let energy = 0.5 * kr * new.norm_squared();
    let c = if slips { 0.0 } else { damping };
    let damping_dissipated = c * w_perp.norm_squared() * dt;
    // −M·ω_⊥ dt of the spring couple −k_r R* ξ_new: k_r ξ_new·Δξ
    let work = kr * new.dot(&step) + damping_dissipated;
    let dissipated = work - (energy - *stored);
    *xi = new;
    *stored = energy;
    RollingOutput {
        couple: -new * (kr * radius) - w_perp * c,
        energy,
        dissipated,
        damping_dissipated,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spring_then_slider() {
        let n = Vector3::z();
        let (mut xi, mut e) = (Vector3::zeros(), 0.0);
        // ω_rel along x with a twist along n: only the rolling part loads the spring
        let w = Vector3::new(2.0, 0.0, 5.0);
        let o = rolling_step(&mut xi, &mut e, &n, &w, 0.5, 1e-3, 100.0, 0.1, 10.0, 0.0);
        assert!((xi - Vector3::new(1e-3, 0.0, 0.0)).norm() < 1e-18);
        assert!((o.couple - Vector3::new(-0.05, 0.0, 0.0)).norm() < 1e-15);
        // the couple's work k_r ξ·Δξ = 1e-4 J: half stored, half the end-of-step spring's loss
        assert!((o.energy - 5e-5).abs() < 1e-19 && (o.dissipated - 5e-5).abs() < 1e-19);
        assert_eq!(e, o.energy);
        // the couple opposes the relative rotation: negative power
        assert!(o.couple.dot(&w) < 0.0);
        // far past the limit: |M| = μ_r R* F_n; the couple's work k_r ξ_new·Δξ = 1 J is the
        // stored energy's change plus the loss
        let o = rolling_step(&mut xi, &mut e, &n, &w, 0.5, 1.0, 100.0, 0.1, 10.0, 0.0);
        assert!((o.couple.norm() - 0.1 * 0.5 * 10.0).abs() < 1e-14);
        assert!((o.energy - 0.5 * 100.0 * 0.01 * 0.01).abs() < 1e-15);
        assert!((o.energy - 5e-5 + o.dissipated - 1.0).abs() < 1e-14);
    }

    /// A sphere rocking on the spring–dashpot about its contact point (I_r θ'' = M, θ = ξ/R)
    /// has the log decrement of the linear oscillator, 2π η / sqrt(1 − η²), between maxima.
    #[test]
    fn dashpot_gives_the_damping_ratio_of_the_rocking_mode() {
        let (r, m, kr, eta) = (1e-3, 2e-5, 50.0, 0.1);
        let c = rolling_dashpot(eta, kr, r, m);
        let inertia = 1.4 * m * r * r;
        let w0 = (kr * r * r / inertia).sqrt();
        let dt = 2.0 * std::f64::consts::PI / w0 / 4000.0;
        let n = Vector3::z();
        let (mut xi, mut stored, mut w) = (Vector3::zeros(), 0.0, 1.0);
        let (mut peaks, mut prev, mut rising) = (vec![], 0.0, true);
        let mut lost = 0.0;
        let e0 = 0.5 * inertia * w * w;
        for _ in 0..40_000 {
            let o = rolling_step(
                &mut xi,
                &mut stored,
                &n,
                &Vector3::new(w, 0.0, 0.0),
                r,
                dt,
                kr,
                1e9,
                1.0,
                c,
            );
            lost += o.damping_dissipated;
            w += o.couple.x / inertia * dt;
            let theta = xi.x / r;
            if rising && theta < prev {
                peaks.push(prev);
            }
            rising = theta > prev;
            prev = theta;
        }
        assert!(peaks.len() >= 8, "{} maxima", peaks.len());
        let k = peaks.len() - 1;
        let dec = (peaks[0] / peaks[k]).ln() / k as f64;
        let exact = 2.0 * std::f64::consts::PI * eta / (1.0 - eta * eta).sqrt();
        assert!(
            (dec / exact - 1.0).abs() < 5e-3,
            "log decrement {dec} vs {exact}"
        );
        // the dashpot's estimate of its work: all the energy, to the step's accuracy
        let e = 0.5 * inertia * w * w + 0.5 * kr * xi.norm_squared();
        assert!(((lost + e) / e0 - 1.0).abs() < 5e-3, "{lost} + {e} vs {e0}");
        // at full mobilisation the dashpot is off: |M| = μ_r R* F_n exactly
        let (mut xi, mut e) = (Vector3::zeros(), 0.0);
        let w = Vector3::x() * 10.0;
        let o = rolling_step(&mut xi, &mut e, &n, &w, r, 1.0, kr, 0.1, 1.0, c);
        assert!((o.couple.norm() - 0.1 * r).abs() < 1e-18 && o.damping_dissipated == 0.0);
    }
}
