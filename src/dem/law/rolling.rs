//! Rolling resistance: the elastic–plastic spring (EPSD, LAMMPS `pair granular` `rolling sds`
//! without its dashpot) on the relative rolling displacement of a patch (Luding 2008, Sec. 2.3;
//! Wang et al. 2015, Eq. 31).
//!
//! With ω_rel = ω_B − ω_A and n from A into B, the rolling displacement ξ_r (m, ⟂ n) grows as
//! dξ_r = R* (ω_rel − (ω_rel·n) n) dt (twisting about n excluded). The couple on B is
//! M_B = −k_r R* ξ_r, clipped to |M_B| ≤ μ_r R* |F_n| by shortening ξ_r (the slider), and A gets
//! −M_B: a pure couple, so the pair's angular momentum is unchanged. ξ_r is LAMMPS' rolling
//! history vector R*(ω_rel × n) turned by 90° about n, so that magnitudes and the limit are the
//! same. Its power is M_B·ω_rel; its stored energy is ½ k_r |ξ_r|².

use nalgebra::Vector3;

/// Result of [`rolling_step`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RollingOutput {
    /// Couple on B (N m, ⟂ n); A gets the opposite.
    pub couple: Vector3<f64>,
    /// ½ k_r |ξ_r|² after the step (J).
    pub energy: f64,
    /// Energy lost by the slider this step: ½ k_r (|ξ_trial|² − |ξ_r|²) (J).
    pub dissipated: f64,
}

/// One step of the rolling spring `xi` (kept per patch, ⟂ `n`): ξ ← ξ + R* ω_rel,⊥ dt,
/// F_r = −k_r ξ rescaled to μ_r |F_n| on slip, couple on B R* F_r.
#[allow(clippy::too_many_arguments)]
pub fn rolling_step(
    xi: &mut Vector3<f64>,
    n: &Vector3<f64>,
    omega_rel: &Vector3<f64>,
    radius: f64,
    dt: f64,
    kr: f64,
    mu_r: f64,
    normal_force: f64,
) -> RollingOutput {
    let w_perp = omega_rel - n * n.dot(omega_rel);
    let trial = *xi + w_perp * (radius * dt);
    let limit = mu_r * normal_force.max(0.0);
    let fl = kr * trial.norm();
    let new = if fl > limit && fl > 0.0 {
        trial * (limit / fl)
    } else {
        trial
    };
    let energy = 0.5 * kr * new.norm_squared();
    let dissipated = 0.5 * kr * trial.norm_squared() - energy;
    *xi = new;
    RollingOutput {
        couple: -new * (kr * radius),
        energy,
        dissipated,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spring_then_slider() {
        let n = Vector3::z();
        let mut xi = Vector3::zeros();
        // ω_rel along x with a twist along n: only the rolling part loads the spring
        let w = Vector3::new(2.0, 0.0, 5.0);
        let o = rolling_step(&mut xi, &n, &w, 0.5, 1e-3, 100.0, 0.1, 10.0);
        assert!((xi - Vector3::new(1e-3, 0.0, 0.0)).norm() < 1e-18);
        assert!((o.couple - Vector3::new(-0.05, 0.0, 0.0)).norm() < 1e-15);
        assert_eq!(o.dissipated, 0.0);
        // the couple opposes the relative rotation: negative power
        assert!(o.couple.dot(&w) < 0.0);
        // far past the limit: |M| = μ_r R* F_n, the excess energy is lost
        let o = rolling_step(&mut xi, &n, &w, 0.5, 1.0, 100.0, 0.1, 10.0);
        assert!((o.couple.norm() - 0.1 * 0.5 * 10.0).abs() < 1e-14);
        let trial = 1e-3 + 1.0;
        assert!((o.energy + o.dissipated - 0.5 * 100.0 * trial * trial).abs() < 1e-9);
    }
}
