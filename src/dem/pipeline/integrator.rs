//! Rigid-body time integration: velocity Verlet for the centre of mass and the NO_SQUISH
//! splitting for the orientation (Miller, Eleftheriou, Pattnaik, Ndirango, Newns & Martyna,
//! J. Chem. Phys. 116:8649, 2002).
//!
//! Conventions. The body frame is the principal frame of inertia with moments `inertia`
//! (I₁, I₂, I₃); the unit quaternion `q = (w, x, y, z)` turns body axes into world axes
//! (x_world = R(q) x_body + position). The rotational state is the quaternion and the world
//! angular momentum L about the centroid; NO_SQUISH's conjugate momentum `p = 2 q ⊗ (0, L_B)`,
//! L_B = Rᵀ L, is formed from them at each drift, so that ω_B = I⁻¹ L_B and
//! ω = R I⁻¹ Rᵀ L (Eq. 9). One step of length h is
//!
//! 1. kick: v += h/2 · F/m, L += h/2 · τ (the same map as p += h · q ⊗ (0, τ_B));
//! 2. drift: x += h v (compensated summation, see below); free rotation of (q, p) by the
//!    symmetric sequence R₃(h/2) R₂(h/2) R₁(h) R₂(h/2) R₃(h/2), each Rₖ the exact flow of
//!    L_k²/(2I_k) (a rotation in (q, p) space, so |q| stays 1); the new q is kept and L is
//!    left as it was (the free flow conserves the world L exactly);
//! 3. forces at the new positions, then kick again.
//!
//! The scheme is symplectic and time-reversible: the energy error stays bounded (no drift).
//! Round-off: carrying L in the world frame makes it constant to the last bit in free flight
//! (carrying p instead let |q| renormalisation and the sub-rotations drift L by ~2e-16 per
//! step), and the position update x += h v is summed with a Kahan compensation term, so that
//! the orbital momentum x × m v does not drift with the step count either.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A quaternion as four numbers, w first.
pub type Quat4 = [f64; 4];

/// Kinematic state of one rigid body (world frame unless stated).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RigidState {
    /// Centre of mass.
    pub position: [f64; 3],
    /// Body → world rotation, unit, w first.
    pub q: Quat4,
    /// Centre-of-mass velocity.
    pub velocity: [f64; 3],
    /// Angular momentum about the centre of mass (world frame).
    pub angular_momentum: [f64; 3],
    /// Kahan compensation of `position` (the low-order part lost by the last additions).
    #[serde(default)]
    pub position_carry: [f64; 3],
}

/// Mass properties in the principal body frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MassProps {
    /// Mass and principal inertia.
    pub mass: f64,
    /// Principal moments I₁, I₂, I₃ (body axes 1, 2, 3).
    pub inertia: [f64; 3],
}

/// Hamilton product a ⊗ b (w first).
#[inline]
pub fn qmul(a: &Quat4, b: &Quat4) -> Quat4 {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// Conjugate of a quaternion.
#[inline]
pub fn qconj(a: &Quat4) -> Quat4 {
    [a[0], -a[1], -a[2], -a[3]]
}

/// R(q) v: rotate a body-frame vector into the world frame.
#[inline]
pub fn rotate(q: &Quat4, v: [f64; 3]) -> [f64; 3] {
    let r = qmul(&qmul(q, &[0.0, v[0], v[1], v[2]]), &qconj(q));
    [r[1], r[2], r[3]]
}

/// R(q)ᵀ v: a world vector in the body frame.
#[inline]
pub fn rotate_inv(q: &Quat4, v: [f64; 3]) -> [f64; 3] {
    rotate(&qconj(q), v)
}

/// nalgebra view of a unit quaternion (w first).
pub fn to_unit_quaternion(q: &Quat4) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// Four numbers (w first) of a nalgebra unit quaternion.
pub fn from_unit_quaternion(q: &UnitQuaternion<f64>) -> Quat4 {
    [q.w, q.i, q.j, q.k]
}

/// The permutation P_k of NO_SQUISH applied to a quaternion (k = 1, 2, 3).
#[inline]
fn perm(k: usize, a: &Quat4) -> Quat4 {
    match k {
        1 => [-a[1], a[0], a[3], -a[2]],
        2 => [-a[2], -a[3], a[0], a[1]],
        _ => [-a[3], a[2], -a[1], a[0]],
    }
}

/// Exact free rotation about body axis k for time h (one factor of NO_SQUISH).
#[inline]
fn free_rotate(k: usize, q: &mut Quat4, p: &mut Quat4, inertia: &[f64; 3], h: f64) {
    let pq = perm(k, q);
    let pp = perm(k, p);
    let ik = inertia[k - 1];
    if ik <= 0.0 {
        return;
    }
    let zeta = (p[0] * pq[0] + p[1] * pq[1] + p[2] * pq[2] + p[3] * pq[3]) / (4.0 * ik);
    let (s, c) = (h * zeta).sin_cos();
    for i in 0..4 {
        q[i] = c * q[i] + s * pq[i];
        p[i] = c * p[i] + s * pp[i];
    }
}

impl RigidState {
    /// A state from world-frame velocity and angular velocity.
    pub fn new(
        position: [f64; 3],
        q: Quat4,
        velocity: [f64; 3],
        angular_velocity: [f64; 3],
        m: &MassProps,
    ) -> Self {
        let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        let q = [q[0] / n, q[1] / n, q[2] / n, q[3] / n];
        let wb = rotate_inv(&q, angular_velocity);
        let lb = [
            m.inertia[0] * wb[0],
            m.inertia[1] * wb[1],
            m.inertia[2] * wb[2],
        ];
        RigidState {
            position,
            q,
            velocity,
            angular_momentum: rotate(&q, lb),
            position_carry: [0.0; 3],
        }
    }

    /// Angular momentum in the body frame, L_B = Rᵀ L.
    #[inline]
    pub fn angular_momentum_body(&self) -> [f64; 3] {
        rotate_inv(&self.q, self.angular_momentum)
    }

    /// Angular momentum about the centre of mass, world frame.
    #[inline]
    pub fn angular_momentum(&self) -> [f64; 3] {
        self.angular_momentum
    }

    /// NO_SQUISH's conjugate momentum p = 2 q ⊗ (0, L_B).
    #[inline]
    pub fn conjugate_momentum(&self) -> Quat4 {
        let lb = self.angular_momentum_body();
        qmul(&self.q, &[0.0, lb[0], lb[1], lb[2]]).map(|v| 2.0 * v)
    }

    /// ω = R I⁻¹ Rᵀ L (Eq. 9), world frame.
    #[inline]
    pub fn angular_velocity(&self, m: &MassProps) -> [f64; 3] {
        let lb = self.angular_momentum_body();
        let wb = [
            safe_div(lb[0], m.inertia[0]),
            safe_div(lb[1], m.inertia[1]),
            safe_div(lb[2], m.inertia[2]),
        ];
        rotate(&self.q, wb)
    }

    /// ½ m v².
    pub fn kinetic_translational(&self, m: &MassProps) -> f64 {
        let v = self.velocity;
        0.5 * m.mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    }

    /// ½ Σ L_k² / I_k.
    pub fn kinetic_rotational(&self, m: &MassProps) -> f64 {
        let lb = self.angular_momentum_body();
        0.5 * (0..3)
            .map(|k| safe_div(lb[k] * lb[k], m.inertia[k]))
            .sum::<f64>()
    }

    /// Half kick: v += h/2 F/m and L += h/2 τ (world force and torque; for NO_SQUISH's
    /// momentum this is p += h q ⊗ (0, τ_B)).
    #[inline]
    pub fn kick(&mut self, m: &MassProps, force: [f64; 3], torque: [f64; 3], h: f64) {
        let a = 0.5 * h / m.mass;
        for (vi, fi) in self.velocity.iter_mut().zip(force.iter()) {
            *vi += a * fi;
        }
        for (li, ti) in self.angular_momentum.iter_mut().zip(torque.iter()) {
            *li += 0.5 * h * ti;
        }
    }

    /// Drift: x += h v (Kahan-compensated) and the free rotation
    /// R₃(h/2) R₂(h/2) R₁(h) R₂(h/2) R₃(h/2) of (q, p) with p formed from the world L; the new
    /// quaternion is renormalised (a round-off correction only) and L is unchanged.
    #[inline]
    pub fn drift(&mut self, m: &MassProps, h: f64) {
        for i in 0..3 {
            // Kahan: add h v to the pair (position, −carry)
            let y = h * self.velocity[i] - self.position_carry[i];
            let t = self.position[i] + y;
            self.position_carry[i] = (t - self.position[i]) - y;
            self.position[i] = t;
        }
        let mut p = self.conjugate_momentum();
        let mut q = self.q;
        free_rotate(3, &mut q, &mut p, &m.inertia, 0.5 * h);
        free_rotate(2, &mut q, &mut p, &m.inertia, 0.5 * h);
        free_rotate(1, &mut q, &mut p, &m.inertia, h);
        free_rotate(2, &mut q, &mut p, &m.inertia, 0.5 * h);
        free_rotate(3, &mut q, &mut p, &m.inertia, 0.5 * h);
        let n = (q.iter().map(|v| v * v).sum::<f64>()).sqrt();
        for v in q.iter_mut() {
            *v /= n;
        }
        self.q = q;
    }

    /// Position and orientation as nalgebra types.
    pub fn pose_parts(&self) -> (Vector3<f64>, UnitQuaternion<f64>) {
        (Vector3::from(self.position), to_unit_quaternion(&self.q))
    }
}

#[inline]
fn safe_div(a: f64, b: f64) -> f64 {
    if b > 0.0 { a / b } else { 0.0 }
}

/// Critical time step of a mass–spring pair, 2 √(m/k) (the stability limit of velocity Verlet
/// for a linear spring), for the smallest mass and the largest contact stiffness of a scene.
pub fn critical_time_step(mass: f64, stiffness: f64) -> f64 {
    2.0 * (mass / stiffness).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternion_round_trip() {
        let m = MassProps {
            mass: 2.0,
            inertia: [1.0, 2.0, 3.0],
        };
        let q = [0.9, 0.1, -0.3, 0.2];
        let w = [0.3, -1.0, 2.0];
        let s = RigidState::new([0.0; 3], q, [0.0; 3], w, &m);
        let w2 = s.angular_velocity(&m);
        for i in 0..3 {
            assert!((w[i] - w2[i]).abs() < 1e-14);
        }
    }
}
