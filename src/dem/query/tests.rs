use super::*;
use nalgebra::UnitQuaternion;

/// `depth_gradient` against central differences of the depth of `depth_batch`,
/// (r(ŵ) − |q|)(ŵ·n), in q on a bumpy degree-12 surface: points 3 % inside and 2 % outside
/// at 40 directions, at sin θ = 0.06 (the (θ, φ) formulas' edge) and at 0.01 (the
/// differences' fallback, step 1e-6 |q|, against a step of 3e-6 |q| here).
#[test]
fn depth_gradient_matches_central_differences() {
    let c = crate::dem::reference::bumpy_sphere(12);
    let ev = PointEvaluator::new(&c);
    let depth = |q: &Vector3<f64>| {
        let mut o = [(0.0, 0.0, Vector3::zeros())];
        eval_other(&ev, &[*q], &mut o);
        let l = q.norm();
        (o[0].0 - l) * (q / l).dot(&o[0].2).max(0.0)
    };
    let mut dirs = Vec::new();
    let mut x = 0.61f64;
    for _ in 0..40 {
        x = (x * 997.0 + 0.123).fract();
        let z = 2.0 * x - 1.0;
        x = (x * 997.0 + 0.123).fract();
        let p = std::f64::consts::TAU * x;
        let s = (1.0 - z * z).sqrt();
        dirs.push(Vector3::new(s * p.cos(), s * p.sin(), z));
    }
    for st in [0.06f64, 0.01] {
        for (p, z) in [(0.3f64, 1.0f64), (2.0, -1.0), (4.1, 1.0)] {
            dirs.push(Vector3::new(
                st * p.cos(),
                st * p.sin(),
                z * (1.0 - st * st).sqrt(),
            ));
        }
    }
    let (mut worst, mut worst_pole) = (0.0f64, 0.0f64);
    for (i, u) in dirs.iter().enumerate() {
        for f in [0.97, 1.02] {
            let q = u * (f * ev.eval_dir([u.x, u.y, u.z]));
            let g = depth_gradient(&ev, &q);
            let h = 3e-6 * q.norm();
            let fd = Vector3::from_fn(|k, _| {
                let mut e = Vector3::zeros();
                e[k] = h;
                (depth(&(q + e)) - depth(&(q - e))) / (2.0 * h)
            });
            let err = (g - fd).norm() / fd.norm();
            if i < 40 {
                worst = worst.max(err);
            } else {
                worst_pole = worst_pole.max(err);
            }
        }
    }
    eprintln!("depth gradient against differences: {worst:.2e}, near the poles {worst_pole:.2e}");
    assert!(worst <= 1e-7, "depth gradient {worst:e}");
    assert!(
        worst_pole <= 1e-7,
        "depth gradient near the poles {worst_pole:e}"
    );
}

/// `op_norm_bound` against the largest singular value (SVD), and its ratio to the exact
/// ‖R − R0‖₂ = 2 sin(θ/2) of two rotations θ apart.
#[test]
fn op_norm_bound_is_above_the_largest_singular_value() {
    let mut worst_rot = 0.0f64;
    for k in 0..200 {
        let t = k as f64;
        let m = Matrix3::from_fn(|i, j| ((t + 1.0) * (i as f64 + 0.3) * (j as f64 + 1.7)).sin());
        let s = m.svd(false, false).singular_values.max();
        let b = op_norm_bound(&m);
        assert!(b >= s && b <= s * 3f64.sqrt() * (1.0 + 1e-9), "{b} vs {s}");
        let axis = Vector3::new(t.sin(), (2.0 * t).cos(), 0.3 + t.cos()).normalize();
        let theta = 1e-6 * (1.0 + t);
        let r0 = UnitQuaternion::from_scaled_axis(Vector3::new(0.2, -0.4, 0.9) * (t * 0.1));
        let r = UnitQuaternion::from_scaled_axis(axis * theta) * r0;
        let d = r.to_rotation_matrix().matrix() - r0.to_rotation_matrix().matrix();
        let exact = 2.0 * (0.5 * theta).sin();
        let b = op_norm_bound(&d);
        assert!(b >= exact * (1.0 - 1e-8), "{b} vs {exact}");
        worst_rot = worst_rot.max(b / exact);
    }
    // Gershgorin on (R − R0)ᵀ(R − R0) = 2(1 − cos θ)(I − nnᵀ): the largest row sum is at
    // most (1 + √3)/2 times its eigenvalue, so the bound is ≤ 1.17 × the exact norm
    assert!(worst_rot < 1.17, "{worst_rot}");
}
