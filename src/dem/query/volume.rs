//! Overlap volume of a patch by quadrature over the overlap patch, and the volume gradient.
//!
//! Seen from my SH origin O, the overlap of a patch is the set of points t·u with
//! t_in(u) ≤ t ≤ r(u), for the directions u of the patch P (my surface point inside the
//! other body) and t_in the distance at which the ray enters the other body (0 if O is inside
//! it). So V = ∫_P (r³ − t_in³)/3 dΩ and ∂V/∂x_me = ∫_{my surface ∩ other} n dS =
//! ∫_P r (r u − ∇_S r) dΩ. P is written in polar coordinates (α, ψ) about the deepest
//! direction: trapezoid in ψ (periodic: spectral), Gauss–Legendre in α ∈ [0, α_max(ψ)], where
//! α_max(ψ) (my surface crosses the other's) and t_in are roots found by a bracketing march and
//! Illinois false position, converged to round-off so that V is a smooth function of the
//! poses. The integrand of V vanishes at α_max, so an error in α_max enters only to second
//! order. The moment ∫ (x − O) × n dS = −∫_P r² u × ∇_S r dΩ comes from the same nodes and
//! weights; the volume law's force and torque are W'(V) times these (see [`combined`]).
//! Every ray ψ is marched from the deepest direction to the patch's angular radius and
//! integrated over each interval where it is inside (P need not be star-shaped); it stops at
//! the bisector of another patch's deepest direction. Assumption left: each ray from my origin
//! enters the other body once. Measured in `docs/contact.md` and `docs/simulation.md`.

use super::{Role, tangent_basis};
use crate::math::GaussLegendre;
use nalgebra::Vector3;
use std::sync::OnceLock;

/// Default azimuths ψ and Gauss–Legendre points in α. The azimuthal rule is the one that
/// limits the accuracy on real grains (the patch boundary α_max(ψ) wiggles at degree 20):
/// measured on four ma165 degree-20 pairs (`tests/dem_energy.rs`), the closure
/// |S_A + S_B|/|S| is 4e-3 at 32 × 12, 3e-6 at 64 × 24, 1.2e-6 at 96 × 24, 7e-8 at 128 × 32.
const N_PSI: usize = 96;
const N_ALPHA: usize = 24;
/// Root-finding iterations (Illinois false position; each bracket shrinks superlinearly, so
/// the roots are at round-off well before this).
const ROOT_ITERS: usize = 40;
/// Steps of the march along each ray from the deepest direction to the patch's angular radius.
const N_MARCH: usize = 32;

/// Quadrature resolution (ψ azimuths, α Gauss–Legendre points); `SHTOOL_VOLUME_QUADRATURE=P,A`
/// overrides the default for convergence studies.
fn resolution() -> (usize, usize) {
    static R: OnceLock<(usize, usize)> = OnceLock::new();
    *R.get_or_init(|| {
        std::env::var("SHTOOL_VOLUME_QUADRATURE")
            .ok()
            .and_then(|v| {
                let (a, b) = v.split_once(',')?;
                Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
            })
            .filter(|&(a, b): &(usize, usize)| a >= 4 && b >= 2)
            .unwrap_or((N_PSI, N_ALPHA))
    })
}

fn gl() -> &'static GaussLegendre {
    static G: OnceLock<GaussLegendre> = OnceLock::new();
    G.get_or_init(|| GaussLegendre::new(resolution().1))
}

/// Illinois false-position root search of `f` on the brackets [lo, hi] (f(lo) > 0 ≥ f(hi)),
/// all brackets at once; `f(xs, out)` evaluates a batch. Returns the roots in `lo`.
fn illinois(
    lo: &mut [f64],
    hi: &mut [f64],
    flo: &mut [f64],
    fhi: &mut [f64],
    x: &mut [f64],
    fx: &mut [f64],
    mut f: impl FnMut(&[f64], &mut [f64]),
) {
    let n = lo.len();
    let mut side = vec![0i8; n];
    for _ in 0..ROOT_ITERS {
        let mut open = false;
        for i in 0..n {
            let w = hi[i] - lo[i];
            x[i] = if w.abs() > 1e-15 * hi[i].abs().max(lo[i].abs()) && flo[i] != fhi[i] {
                open = true;
                let t = lo[i] + w * flo[i] / (flo[i] - fhi[i]);
                t.clamp(lo[i].min(hi[i]), lo[i].max(hi[i]))
            } else {
                0.5 * (lo[i] + hi[i])
            };
        }
        if !open {
            break;
        }
        f(x, fx);
        for i in 0..n {
            if fx[i] > 0.0 {
                lo[i] = x[i];
                flo[i] = fx[i];
                if side[i] == 1 {
                    fhi[i] *= 0.5;
                }
                side[i] = 1;
            } else {
                hi[i] = x[i];
                fhi[i] = fx[i];
                if side[i] == -1 {
                    flo[i] *= 0.5;
                }
                side[i] = -1;
            }
        }
    }
    for i in 0..n {
        lo[i] = if flo[i] == 0.0 {
            lo[i]
        } else if fhi[i] == 0.0 {
            hi[i]
        } else {
            x[i].clamp(lo[i].min(hi[i]), lo[i].max(hi[i]))
        };
    }
}

/// Volume and gradient of one patch.
#[derive(Debug, Clone, Copy)]
pub(super) struct PatchVolume {
    pub volume: f64,
    /// ∂V/∂x_me = ∫_{my surface ∩ other} n dS (world).
    pub gradient: Vector3<f64>,
    /// ∫_{my surface ∩ other} (x − O) × n dS about my SH origin O (world): ∂V/∂θ_me for a
    /// rotation of my body about O.
    pub moment: Vector3<f64>,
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
pub(super) fn patch_volume(
    ro: &Role,
    axis: Vector3<f64>,
    alpha_lim: f64,
    others: &[Vector3<f64>],
) -> PatchVolume {
    let e = axis.normalize();
    let (e1, e2) = tangent_basis(&e);
    let dir = |a: f64, psi: f64| {
        let (sa, ca) = a.sin_cos();
        let (sp, cp) = psi.sin_cos();
        e * ca + (e1 * cp + e2 * sp) * sa
    };
    let (n_psi, n_alpha) = resolution();
    let psis: Vec<f64> = (0..n_psi)
        .map(|k| std::f64::consts::TAU * k as f64 / n_psi as f64)
        .collect();
    let pi = std::f64::consts::PI;
    // each ray ends at the patch's angular radius, or earlier where the direction is nearer
    // another patch's deepest direction (the bisecting great circle of the two axes):
    // u(α)·(e − e_q) = A cos α + B sin α vanishes at α = atan2(B, A) + π/2
    let a_end: Vec<f64> = psis
        .iter()
        .map(|&psi| {
            let (sp, cp) = psi.sin_cos();
            let t = e1 * cp + e2 * sp;
            let mut end = alpha_lim.clamp(1e-6, pi);
            for q in others {
                let d = e - q.normalize();
                let a = e.dot(&d);
                if a > 1e-15 {
                    end = end.min(t.dot(&d).atan2(a) + 0.5 * pi);
                }
            }
            end
        })
        .collect();
    let mut us = vec![Vector3::zeros(); n_psi];
    let mut rr = vec![0.0; n_psi];
    let mut pts = vec![Vector3::zeros(); n_psi];
    let mut m = vec![0.0; n_psi];
    // margin at the axis (inside)
    let m_axis = {
        my_radius(ro, &[e], &mut rr[..1]);
        let mut m0 = [0.0];
        margin(ro, &[e * rr[0]], &mut m0);
        m0[0]
    };
    // march every ray from the axis to α_lim; each sign change of the margin is a crossing
    // of the two surfaces (a ray may leave the patch and enter it again)
    let mut prev = vec![m_axis; n_psi];
    let (mut b_lo, mut b_hi, mut b_flo, mut b_fhi, mut b_k) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for j in 1..=N_MARCH {
        let f_prev = (j - 1) as f64 / N_MARCH as f64;
        let f_now = j as f64 / N_MARCH as f64;
        for k in 0..n_psi {
            us[k] = dir(a_end[k] * f_now, psis[k]);
        }
        my_radius(ro, &us, &mut rr);
        for k in 0..n_psi {
            pts[k] = us[k] * rr[k];
        }
        margin(ro, &pts, &mut m);
        for k in 0..n_psi {
            let (a_prev, a_now) = (a_end[k] * f_prev, a_end[k] * f_now);
            if (prev[k] > 0.0) != (m[k] > 0.0) {
                // the inside end first
                if prev[k] > 0.0 {
                    b_lo.push(a_prev);
                    b_flo.push(prev[k]);
                    b_hi.push(a_now);
                    b_fhi.push(m[k]);
                } else {
                    b_lo.push(a_now);
                    b_flo.push(m[k]);
                    b_hi.push(a_prev);
                    b_fhi.push(prev[k]);
                }
                b_k.push(k);
            }
            prev[k] = m[k];
        }
    }
    let nb = b_k.len();
    let mut x = vec![0.0; nb];
    let mut fx = vec![0.0; nb];
    let mut bu = vec![Vector3::zeros(); nb];
    let mut br = vec![0.0; nb];
    let mut bp = vec![Vector3::zeros(); nb];
    illinois(
        &mut b_lo,
        &mut b_hi,
        &mut b_flo,
        &mut b_fhi,
        &mut x,
        &mut fx,
        |al, out| {
            for i in 0..nb {
                bu[i] = dir(al[i], psis[b_k[i]]);
            }
            my_radius(ro, &bu, &mut br);
            for i in 0..nb {
                bp[i] = bu[i] * br[i];
            }
            margin(ro, &bp, out);
        },
    );
    // inside intervals of each ray (crossings are in marching order per ray)
    let mut intervals: Vec<(usize, f64, f64)> = Vec::new();
    let mut start: Vec<Option<f64>> = vec![Some(0.0); n_psi];
    for i in 0..nb {
        let k = b_k[i];
        match start[k] {
            Some(a0) => {
                intervals.push((k, a0, b_lo[i]));
                start[k] = None;
            }
            None => start[k] = Some(b_lo[i]),
        }
    }
    for (k, s0) in start.iter().enumerate() {
        if let Some(a0) = s0 {
            intervals.push((k, *a0, a_end[k]));
        }
    }
    // quadrature nodes: Gauss–Legendre on every interval, trapezoid in ψ
    let g = gl();
    let n = intervals.len() * n_alpha;
    let mut node_u = Vec::with_capacity(n);
    let mut weight = Vec::with_capacity(n);
    for &(k, a0, a1) in &intervals {
        for j in 0..n_alpha {
            let al = a0 + 0.5 * (a1 - a0) * (g.cos_theta[j] + 1.0);
            node_u.push(dir(al, psis[k]));
            weight.push(
                0.5 * (a1 - a0) * g.weights[j] * al.sin() * std::f64::consts::TAU / n_psi as f64,
            );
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
    // t_in: the root of the margin on [0, r] (outside at 0 unless my origin is inside the
    // other), in s = r − t so that the bracket is [inside, outside]
    let mut origin_m = [0.0];
    margin(ro, &[Vector3::zeros()], &mut origin_m);
    let mut tin = vec![0.0; n];
    if origin_m[0] <= 0.0 {
        let mut slo = vec![0.0; n];
        let mut shi = r_me.clone();
        let mut fslo = vec![0.0; n];
        margin(
            ro,
            &(0..n).map(|i| node_u[i] * r_me[i]).collect::<Vec<_>>(),
            &mut fslo,
        );
        // a node at the boundary α_max may sit on the surface: keep the bracket valid
        fslo.iter_mut().for_each(|f| *f = f.max(0.0));
        let mut fshi = vec![origin_m[0]; n];
        let mut p = vec![Vector3::zeros(); n];
        let mut sx = vec![0.0; n];
        let mut fsx = vec![0.0; n];
        illinois(
            &mut slo,
            &mut shi,
            &mut fslo,
            &mut fshi,
            &mut sx,
            &mut fsx,
            |ss, out| {
                for i in 0..n {
                    p[i] = node_u[i] * (r_me[i] - ss[i]);
                }
                margin(ro, &p, out);
            },
        );
        for i in 0..n {
            tin[i] = (r_me[i] - slo[i]).max(0.0);
        }
    }
    let mut v = 0.0;
    let mut gsum = Vector3::zeros();
    let mut msum = Vector3::zeros();
    for i in 0..n {
        let r = r_me[i];
        let t = tin[i].min(r);
        v += weight[i] * (r * r * r - t * t * t) / 3.0;
        gsum += nds[i] * weight[i];
        msum += (node_u[i] * r).cross(&nds[i]) * weight[i];
    }
    PatchVolume {
        volume: v,
        gradient: ro.me.rot * gsum,
        moment: ro.me.rot * msum,
    }
}

/// Volume V, vector area G = −∂V/∂x_B and couple H = −∂V/∂θ_B about `point` of one patch,
/// from A's origin (`ra`, when A's deepest direction `ua` is inside B), from B's (`rb`, `ub`),
/// or both, combined antisymmetrically: G = ½(S_A − S_B), H = ½(M_A(c) − M_B(c)) with
/// S_X = ∫_{∂X∩other} n_X dS and M_X(c) = ∫_{∂X∩other} (x − c) × n_X dS. Since the closed
/// surface of the overlap has ∮ n dS = 0 and ∮ (x − c) × n dS = 0, S_A = −S_B and
/// M_A = −M_B in exact arithmetic, and the combination keeps the forces on A and B exact
/// opposites and the torques consistent with them.
#[allow(clippy::too_many_arguments)]
pub(super) fn combined(
    ra: &Role,
    rb: &Role,
    use_a: bool,
    use_b: bool,
    ua: Vector3<f64>,
    ub: Vector3<f64>,
    alpha_lim: [f64; 2],
    others: &[Vec<Vector3<f64>>; 2],
    point: Vector3<f64>,
) -> (f64, Vector3<f64>, Vector3<f64>) {
    // M(c) = M(O) + (O − c) × S
    let about = |q: &PatchVolume, o: Vector3<f64>| q.moment + (o - point).cross(&q.gradient);
    let qa = use_a.then(|| patch_volume(ra, ua, alpha_lim[0], &others[0]));
    let qb = use_b.then(|| patch_volume(rb, ub, alpha_lim[1], &others[1]));
    if std::env::var_os("SHTOOL_VOLDEBUG").is_some() {
        if let (Some(x), Some(y)) = (&qa, &qb) {
            eprintln!(
                "VOLDEBUG V_A {:.9e} V_B {:.9e} |S_A+S_B|/|S| {:.2e}",
                x.volume,
                y.volume,
                (x.gradient + y.gradient).norm() / x.gradient.norm(),
            );
        } else {
            eprintln!("VOLDEBUG one role only");
        }
    }
    match (qa, qb) {
        (Some(x), Some(y)) => (
            0.5 * (x.volume + y.volume),
            0.5 * (x.gradient - y.gradient),
            0.5 * (about(&x, ra.me.origin) - about(&y, rb.me.origin)),
        ),
        (Some(x), None) => (x.volume, x.gradient, about(&x, ra.me.origin)),
        (None, Some(y)) => (y.volume, -y.gradient, -about(&y, rb.me.origin)),
        (None, None) => (0.0, Vector3::zeros(), Vector3::zeros()),
    }
}
