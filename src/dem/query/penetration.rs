//! Penetration and its gradient from a patch's deepest points (normal, contact point, forces
//! as the gradient of the pair energy).

use super::*;

/// (penetration, normal A → B or `None`, contact point) of a patch from its deepest points.
pub(super) fn patch_frame(
    da: &Deep,
    db: &Deep,
    fallback: Vector3<f64>,
) -> (f64, Option<Vector3<f64>>, Vector3<f64>) {
    let (dep_a, dep_b) = (da.0.max(0.0), db.0.max(0.0));
    let penetration = match (dep_a > 0.0, dep_b > 0.0) {
        (true, true) => 0.5 * (dep_a + dep_b),
        (true, false) => dep_a,
        (false, true) => dep_b,
        _ => 0.0,
    };
    // normal A → B: A's normal at B's deepest point minus B's normal at A's deepest point
    let mut nrm = db.3 - da.3;
    if dep_a <= 0.0 {
        nrm = db.3;
    } else if dep_b <= 0.0 {
        nrm = -da.3;
    }
    let point = match (dep_a > 0.0, dep_b > 0.0) {
        (true, true) => 0.5 * (da.2 + db.2),
        (true, false) => da.2,
        (false, true) => db.2,
        _ => fallback,
    };
    let nl = nrm.norm();
    let normal = (nl > 1e-12 && nl.is_finite()).then(|| nrm / nl);
    (penetration, normal, point)
}

/// ∇_q D(q) of the depth D(q) = (r(ŵ) − |q|)(ŵ·n(ŵ)) of [`depth_batch`] of a point q (SH
/// frame of `ev`, ŵ = q/|q|, n the outward normal of the surface r of `ev`). With
/// s² = r² + r_θ² + r_φ²/sin²θ, ŵ·n = r/s =: c and
/// ∇_q D = −c ŵ + (r_θ c + (r − |q|) c_θ)/|q| θ̂ + (r_φ c + (r − |q|) c_φ)/(|q| sin θ) φ̂
/// from r and its second derivatives; central differences of D in q (one SIMD batch, step
/// 1e-6 |q|) within sin θ < 0.05 of the SH poles, where the (θ, φ) formulas are singular.
pub(super) fn depth_gradient(ev: &PointEvaluator, q: &Vector3<f64>) -> Vector3<f64> {
    let rho = q.norm();
    if !(rho > 0.0 && rho.is_finite()) {
        return Vector3::zeros();
    }
    let w = q / rho;
    let st = w.x.hypot(w.y);
    if st < 0.05 {
        let h = 1e-6 * rho;
        let mut qs = [Vector3::zeros(); 6];
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = h;
            qs[2 * k] = q + e;
            qs[2 * k + 1] = q - e;
        }
        let mut o = [(0.0, 0.0, Vector3::zeros()); 6];
        eval_other(ev, &qs, &mut o);
        let d = |i: usize| {
            let l = qs[i].norm();
            (o[i].0 - l) * (qs[i] / l).dot(&o[i].2).max(0.0)
        };
        return Vector3::new(d(0) - d(1), d(2) - d(3), d(4) - d(5)) / (2.0 * h);
    }
    let ct = w.z;
    let (cp, sp) = (w.x / st, w.y / st);
    let theta = st.atan2(ct);
    let phi = sp.atan2(cp);
    let crate::math::eval::Derivs2 {
        r,
        r_t,
        r_p,
        r_tt,
        r_tp,
        r_pp,
    } = ev.eval_d2(theta, phi);
    let s2 = r * r + r_t * r_t + r_p * r_p / (st * st);
    let s = s2.sqrt();
    let c = r / s;
    // ∂(s²)/∂θ, ∂(s²)/∂φ
    let s2_t =
        2.0 * (r * r_t + r_t * r_tt + r_p * r_tp / (st * st) - r_p * r_p * ct / (st * st * st));
    let s2_p = 2.0 * (r * r_p + r_t * r_tp + r_p * r_pp / (st * st));
    let c_t = r_t / s - 0.5 * r * s2_t / (s2 * s);
    let c_p = r_p / s - 0.5 * r * s2_p / (s2 * s);
    let gap = r - rho;
    let e_t = Vector3::new(ct * cp, ct * sp, -st);
    let e_p = Vector3::new(-sp, cp, 0.0);
    -c * w + e_t * ((r_t * c + gap * c_t) / rho) + e_p * ((r_p * c + gap * c_p) / (rho * st))
}

/// −∂δ/∂x_B and −∂δ/∂θ_B (B turned about the contact point `point`) of the penetration δ of
/// [`patch_frame`] at its deepest points `da`, `db` (A's SH frame `fa`, B's `fb`: origin and
/// SH → world). Each depth D_X is a maximum over X's surface directions, so by the envelope
/// theorem its derivative in the pose is the partial one at the maximiser: with G_A the world
/// gradient of B's depth function at A's deepest point p_A ([`depth_gradient`]) and G_B that
/// of A's at p_B, ∂D_A/∂x_B = −G_A, ∂D_B/∂x_B = G_B, and ∂D_X/∂θ_B = (p_X − c) × ∂D_X/∂x_B.
/// δ = ½(D_A + D_B) (one role's depth when the other is not positive), so
/// −∂δ/∂x_B = ½(G_A − G_B) and −∂δ/∂θ_B = ½((p_A − c) × G_A − (p_B − c) × G_B). A gets the
/// opposite force and the couple's opposite about the same point; δ is invariant under a rigid
/// motion of the pair, so these are A's gradients too.
pub(crate) fn penetration_gradient(
    a: &RigidShape,
    fa: &(Vector3<f64>, Matrix3<f64>),
    b: &RigidShape,
    fb: &(Vector3<f64>, Matrix3<f64>),
    da: &Deep,
    db: &Deep,
    point: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let (dep_a, dep_b) = (da.0 > 0.0, db.0 > 0.0);
    let (wa, wb) = match (dep_a, dep_b) {
        (true, true) => (0.5, 0.5),
        (true, false) => (1.0, 0.0),
        (false, true) => (0.0, 1.0),
        _ => return (Vector3::zeros(), Vector3::zeros()),
    };
    let mut grad = Vector3::zeros();
    let mut moment = Vector3::zeros();
    if dep_a {
        // A's point in B's SH frame, B's depth function
        let q = fb.1.transpose() * (da.2 - fb.0);
        let g = fb.1 * depth_gradient(&b.top().evaluator, &q);
        grad += g * wa;
        moment += (da.2 - point).cross(&g) * wa;
    }
    if dep_b {
        let q = fa.1.transpose() * (db.2 - fa.0);
        let g = fa.1 * depth_gradient(&a.top().evaluator, &q);
        grad -= g * wb;
        moment -= (db.2 - point).cross(&g) * wb;
    }
    (grad, moment)
}
