//! Overlap volume of a patch by quadrature over the overlap patch, and the volume gradient.
//!
//! Seen from my SH origin O, the overlap of a patch is the set of points t·u with
//! t_in(u) ≤ t ≤ r(u), for the directions u of the patch P (my surface point inside the
//! other body) and t_in the distance at which the ray enters the other body (0 if O is inside
//! it). So V = ∫_P (r³ − t_in³)/3 dΩ and ∂V/∂x_me = ∫_{my surface ∩ other} n dS =
//! ∫_P r (r u − ∇_S r) dΩ. P is written in polar coordinates (α, ψ) about the deepest
//! direction: trapezoid in ψ (periodic: spectral), Gauss–Legendre in α ∈ [0, α_max(ψ)], where
//! α_max(ψ) (my surface crosses the other's) and t_in are roots found by bisection. The
//! integrand of V vanishes at α_max, so an error in α_max enters only to second order.
//! Assumptions: P is star-shaped about the deepest direction in (α, ψ) and each ray enters the
//! other body once — true for two spheres and for the convex-looking caps of real contacts;
//! measured against quasi-Monte-Carlo in `docs/contact.md`.

use super::{Role, tangent_basis};
use crate::math::GaussLegendre;
use nalgebra::Vector3;
use std::sync::OnceLock;

const N_PSI: usize = 32;
const N_ALPHA: usize = 12;
const BISECT: usize = 48;

fn gl() -> &'static GaussLegendre {
    static G: OnceLock<GaussLegendre> = OnceLock::new();
    G.get_or_init(|| GaussLegendre::new(N_ALPHA))
}

/// Volume and gradient of one patch.
#[derive(Debug, Clone, Copy)]
pub(super) struct PatchVolume {
    pub volume: f64,
    /// ∂V/∂x_me (world).
    pub gradient: Vector3<f64>,
}

/// Inside margin r_other(w) − |q| of the points t_k·u_k (my SH frame), 8 at a time.
fn margin(ro: &Role, pts: &[Vector3<f64>], out: &mut [f64]) {
    let ev = &ro.other.shape.top().evaluator;
    let mut dirs = [[0.0; 3]; 8];
    let mut r = [0.0; 8];
    let mut d = [0.0; 8];
    for (ci, chunk) in pts.chunks(8).enumerate() {
        for (k, p) in chunk.iter().enumerate() {
            let q = ro.to_other(p);
            d[k] = q.norm();
            dirs[k] = if d[k] > 0.0 {
                [q.x, q.y, q.z]
            } else {
                [0.0, 0.0, 1.0]
            };
        }
        ev.eval_dirs(&dirs[..chunk.len()], &mut r[..chunk.len()]);
        for k in 0..chunk.len() {
            out[ci * 8 + k] = r[k] - d[k];
        }
    }
}

/// My surface point at SH direction u.
fn my_radius(ro: &Role, us: &[Vector3<f64>], out: &mut [f64]) {
    let ev = &ro.me.shape.top().evaluator;
    let mut dirs = [[0.0; 3]; 8];
    for (ci, chunk) in us.chunks(8).enumerate() {
        for (k, u) in chunk.iter().enumerate() {
            dirs[k] = [u.x, u.y, u.z];
        }
        ev.eval_dirs(&dirs[..chunk.len()], &mut out[ci * 8..ci * 8 + chunk.len()]);
    }
}

/// V and ∂V/∂x_me of the patch around my SH direction `axis` (my surface point there must be
/// inside the other body); `h0`: a first angular step for the boundary search.
pub(super) fn patch_volume(ro: &Role, axis: Vector3<f64>, h0: f64) -> PatchVolume {
    let e = axis.normalize();
    let (e1, e2) = tangent_basis(&e);
    let dir = |a: f64, psi: f64| {
        let (sa, ca) = a.sin_cos();
        let (sp, cp) = psi.sin_cos();
        e * ca + (e1 * cp + e2 * sp) * sa
    };
    let psis: [f64; N_PSI] =
        std::array::from_fn(|k| std::f64::consts::TAU * k as f64 / N_PSI as f64);
    // bracket α_max(ψ): inside at lo, outside at hi (or hi = π)
    let mut lo = [0.0; N_PSI];
    let mut hi = [0.0; N_PSI];
    let mut done = [false; N_PSI];
    let mut step = h0.max(1e-3);
    let mut us = [Vector3::zeros(); N_PSI];
    let mut rr = [0.0; N_PSI];
    let mut pts = [Vector3::zeros(); N_PSI];
    let mut m = [0.0; N_PSI];
    let pi = std::f64::consts::PI;
    let mut a = step;
    while done.iter().any(|d| !d) {
        let a_now = a.min(pi);
        for k in 0..N_PSI {
            us[k] = dir(a_now, psis[k]);
        }
        my_radius(ro, &us, &mut rr);
        for k in 0..N_PSI {
            pts[k] = us[k] * rr[k];
        }
        margin(ro, &pts, &mut m);
        for k in 0..N_PSI {
            if done[k] {
                continue;
            }
            if m[k] <= 0.0 {
                hi[k] = a_now;
                done[k] = true;
            } else {
                lo[k] = a_now;
                if a_now >= pi {
                    hi[k] = pi;
                    done[k] = true;
                }
            }
        }
        step *= 1.5;
        a += step;
    }
    let whole = |k: usize, lo: &[f64; N_PSI], hi: &[f64; N_PSI]| lo[k] >= pi || hi[k] <= lo[k];
    for _ in 0..BISECT {
        for k in 0..N_PSI {
            us[k] = dir(0.5 * (lo[k] + hi[k]), psis[k]);
        }
        my_radius(ro, &us, &mut rr);
        for k in 0..N_PSI {
            pts[k] = us[k] * rr[k];
        }
        margin(ro, &pts, &mut m);
        for k in 0..N_PSI {
            if whole(k, &lo, &hi) {
                continue;
            }
            let mid = 0.5 * (lo[k] + hi[k]);
            if m[k] > 0.0 {
                lo[k] = mid;
            } else {
                hi[k] = mid;
            }
        }
    }
    let amax: [f64; N_PSI] = std::array::from_fn(|k| {
        if lo[k] >= pi {
            pi
        } else {
            0.5 * (lo[k] + hi[k])
        }
    });
    // quadrature nodes
    let g = gl();
    let n = N_PSI * N_ALPHA;
    let mut node_u = vec![Vector3::zeros(); n];
    let mut weight = vec![0.0; n];
    for k in 0..N_PSI {
        for j in 0..N_ALPHA {
            let x = g.cos_theta[j];
            let al = 0.5 * amax[k] * (x + 1.0);
            node_u[k * N_ALPHA + j] = dir(al, psis[k]);
            weight[k * N_ALPHA + j] =
                0.5 * amax[k] * g.weights[j] * al.sin() * std::f64::consts::TAU / N_PSI as f64;
        }
    }
    // r and ∇r of my surface at the nodes
    let ev = &ro.me.shape.top().evaluator;
    let mut r_me = vec![0.0; n];
    let mut nds = vec![Vector3::zeros(); n];
    let mut ang = [(0.0, 0.0); 8];
    let mut gr = [crate::math::eval::RGrad::default(); 8];
    for (ci, chunk) in node_u.chunks(8).enumerate() {
        for (k, u) in chunk.iter().enumerate() {
            ang[k] = super::angles([u.x, u.y, u.z]);
        }
        ev.eval_grad_batch(&ang[..chunk.len()], &mut gr[..chunk.len()]);
        for k in 0..chunk.len() {
            let (t, p) = ang[k];
            let pole = if t.sin().abs() < 1e-12 {
                super::eval_point(ev, t, p).1
            } else {
                None
            };
            let (_, nrm, gn) = super::surface_from_grad(t, p, gr[k], pole);
            let r = gr[k].r;
            // r (r u − ∇r) = r sqrt(r² + |∇r|²) n
            nds[ci * 8 + k] = Vector3::from(nrm) * (r * (r * r + gn * gn).sqrt());
            r_me[ci * 8 + k] = r;
        }
    }
    // t_in: bisection on [0, r] (outside at 0 unless my origin is inside the other)
    let mut origin_m = [0.0];
    margin(ro, &[Vector3::zeros()], &mut origin_m);
    let mut tin = vec![0.0; n];
    if origin_m[0] <= 0.0 {
        let mut tlo = vec![0.0; n];
        let mut thi = r_me.clone();
        let mut p = vec![Vector3::zeros(); n];
        let mut mm = vec![0.0; n];
        for _ in 0..BISECT {
            for i in 0..n {
                p[i] = node_u[i] * (0.5 * (tlo[i] + thi[i]));
            }
            margin(ro, &p, &mut mm);
            for i in 0..n {
                let mid = 0.5 * (tlo[i] + thi[i]);
                if mm[i] > 0.0 {
                    thi[i] = mid;
                } else {
                    tlo[i] = mid;
                }
            }
        }
        for i in 0..n {
            tin[i] = 0.5 * (tlo[i] + thi[i]);
        }
    }
    let mut v = 0.0;
    let mut gsum = Vector3::zeros();
    for i in 0..n {
        let r = r_me[i];
        let t = tin[i].min(r);
        v += weight[i] * (r * r * r - t * t * t) / 3.0;
        gsum += nds[i] * weight[i];
    }
    PatchVolume {
        volume: v,
        gradient: ro.me.rot * gsum,
    }
}
