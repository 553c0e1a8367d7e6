//! NO_SQUISH on a torque-free asymmetric top started near its unstable middle axis: the kinetic
//! energy and the world angular momentum are invariants of the exact motion.

use shtool::dem::pipeline::integrator::{MassProps, RigidState};

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[test]
fn torque_free_top_near_middle_axis() {
    let m = MassProps {
        mass: 1.0,
        inertia: [1.0, 2.0, 3.0],
    };
    // Spin about the middle axis with a small perturbation: the body tumbles (Dzhanibekov).
    let w0 = [1e-3, 1.0, 1e-3];
    let mut s = RigidState::new([0.0; 3], [0.8, 0.2, -0.4, 0.4], [0.0; 3], w0, &m);
    let e0 = s.kinetic_rotational(&m);
    let l0 = s.angular_momentum();
    let h = 1e-3;
    let mut worst_e: f64 = 0.0;
    let mut worst_l: f64 = 0.0;
    let mut min_w2 = f64::INFINITY;
    for step in 0..100_000 {
        s.kick(&m, [0.0; 3], [0.0; 3], h);
        s.drift(&m, h);
        s.kick(&m, [0.0; 3], [0.0; 3], h);
        if step % 10 == 0 {
            let e = s.kinetic_rotational(&m);
            worst_e = worst_e.max(((e - e0) / e0).abs());
            let l = s.angular_momentum();
            let dl = [l[0] - l0[0], l[1] - l0[1], l[2] - l0[2]];
            worst_l = worst_l.max(norm(dl) / norm(l0));
            let lb = s.angular_momentum_body();
            min_w2 = min_w2.min(lb[1] / m.inertia[1]);
        }
    }
    eprintln!("max relative energy error {worst_e:.3e}, angular momentum {worst_l:.3e}");
    // The run must really tumble: the body-frame spin about axis 2 reverses.
    assert!(min_w2 < -0.5, "no flip: min omega_2 = {min_w2}");
    assert!(worst_e <= 1e-6, "energy error {worst_e}");
    assert!(worst_l <= 1e-6, "angular momentum error {worst_l}");
    let qn: f64 = s.q.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((qn - 1.0).abs() < 1e-14);
}

#[test]
fn constant_torque_spins_up_linearly() {
    // τ about a principal axis from rest: L(t) = τ t exactly (the kick is exact for that).
    let m = MassProps {
        mass: 1.0,
        inertia: [1.0, 2.0, 3.0],
    };
    let mut s = RigidState::new([0.0; 3], [1.0, 0.0, 0.0, 0.0], [0.0; 3], [0.0; 3], &m);
    let h = 1e-3;
    let tau = [0.0, 0.0, 0.5];
    for _ in 0..1000 {
        s.kick(&m, [0.0; 3], tau, h);
        s.drift(&m, h);
        s.kick(&m, [0.0; 3], tau, h);
    }
    let l = s.angular_momentum();
    assert!((l[2] - 0.5).abs() < 1e-12, "L_z = {}", l[2]);
    // θ(t) = τ t² / (2 I₃) = 0.5/(6) about z; velocity Verlet is exact for constant torque.
    let ang = 2.0 * s.q[3].atan2(s.q[0]);
    assert!((ang - 0.5 / 6.0).abs() < 1e-9, "angle {ang}");
}
