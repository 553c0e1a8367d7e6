//! Overlap volume of a pair by quadrature, and its gradient.
//!
//! Seen from my SH origin O (outside the other body), the overlap is the set of points t·u
//! with t_in(u) ≤ t ≤ r(u), for the directions u whose surface point r(u)·u is inside the
//! other body, t_in the distance at which the ray enters the other. So
//! V = ∫ (r³ − t_in³)/3 dΩ over those directions. The domain of integration is the cone of
//! my directions that can meet the other's certified bounding sphere, in polar coordinates
//! (α, ψ) about an axis fixed in my SH frame for the whole contact (kept in the pair's cache):
//! it does not depend on the patches found by detection, and V(pose) is continuous however
//! the overlap splits into lobes or merges ([`role_nodes`]). Trapezoid in ψ, Gauss–Legendre in
//! α on every interval where the ray is inside, interval ends and t_in by Illinois false
//! position to round-off.
//!
//! Gradient: for a rigid displacement δy of the other body, the entry point moves by
//! dt_in = (n_o·δy)/(n_o·u) (n_o the other's outward normal there), so at fixed ray directions
//! ∂V/∂x_other = Σ w t_in² n_o/|n_o·u| and ∂V/∂θ_other(c) = Σ w t_in² (p − c) × n_o/|n_o·u|
//! (p the entry point); the nodes also move with the interval ends (roots of the margin), and
//! that motion is differentiated through the Gauss–Legendre sum itself (∂V/∂a of the sum,
//! ∂a/∂y from the margin), so the force is the exact gradient of the computed V whatever the
//! resolution (Leibniz's rule at the ends, used before, is exact only where the α rule is, and
//! lost energy at 192 azimuths where h rises steeply at a tangency end). Both origins are used
//! and combined antisymmetrically in `contact_pair_with`, so the forces on A and B are exact
//! opposites and the torques consistent with them.
//! Assumption left: each ray from my origin enters the other body once before my surface.

use super::{Role, tangent_basis};
use crate::math::GaussLegendre;
use nalgebra::Vector3;
use std::sync::OnceLock;

/// Azimuths ψ and Gauss–Legendre points per inside interval in α at the top degree N of the
/// pair: 4N + 16 azimuths (32 to 96) and N + 4 points (16 to 24), so 96 and 24 at degree 20
/// and 32 and 16 at degree 4, fixed for a pair of shapes (V is one smooth function of the pose
/// while the degrees stay). The azimuthal rule limits the accuracy of V on real grains (see
/// `docs/contact.md`), not the consistency of V and its gradient.
fn default_resolution(degree: usize) -> (usize, usize) {
    ((4 * degree + 16).clamp(32, 96), (degree + 4).clamp(16, 24))
}
/// Root-finding iterations (Illinois false position; each bracket shrinks superlinearly, so
/// the roots are at round-off well before this).
const ROOT_ITERS: usize = 40;

/// Quadrature resolution (ψ azimuths, α Gauss–Legendre points) at top degree `degree`;
/// `SHTOOL_VOLUME_QUADRATURE=P,A` overrides it for convergence studies.
fn resolution(degree: usize) -> (usize, usize) {
    static R: OnceLock<Option<(usize, usize)>> = OnceLock::new();
    R.get_or_init(|| {
        std::env::var("SHTOOL_VOLUME_QUADRATURE")
            .ok()
            .and_then(|v| {
                let (a, b) = v.split_once(',')?;
                Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
            })
            .filter(|&(a, b): &(usize, usize)| a >= 4 && (2..=64).contains(&b))
    })
    .unwrap_or_else(|| default_resolution(degree))
}

/// Debug switches, read once per process: `SHTOOL_VOLDEBUG` (the grid of each call),
/// `SHTOOL_VOLFD` ([`fd_report`]), `SHTOOL_VOLFD_K` (its split by azimuth).
fn debug_flags() -> [bool; 3] {
    static F: OnceLock<[bool; 3]> = OnceLock::new();
    *F.get_or_init(|| {
        ["SHTOOL_VOLDEBUG", "SHTOOL_VOLFD", "SHTOOL_VOLFD_K"].map(|v| std::env::var_os(v).is_some())
    })
}

/// Whether `SHTOOL_VOLFD` is set.
pub(super) fn fd_debug() -> bool {
    debug_flags()[1]
}

/// The n-point Gauss–Legendre rule (2 ≤ n ≤ 64), built once.
fn gl(n: usize) -> &'static GaussLegendre {
    static G: [OnceLock<GaussLegendre>; 65] = [const { OnceLock::new() }; 65];
    G[n.clamp(2, 64)].get_or_init(|| GaussLegendre::new(n.clamp(2, 64)))
}

/// Illinois false-position root search of `f` on the brackets [lo, hi] (f(lo) > 0 ≥ f(hi)),
/// all brackets at once; `f(idx, xs, out)` evaluates bracket `idx[j]` at `xs[j]`, only the
/// brackets still open (a bracket closes at relative width 1e-15 or at a zero). Returns the
/// roots in `lo`.
fn illinois(
    lo: &mut [f64],
    hi: &mut [f64],
    flo: &mut [f64],
    fhi: &mut [f64],
    mut f: impl FnMut(&[usize], &[f64], &mut [f64]),
) {
    let n = lo.len();
    let mut side = vec![0i8; n];
    let mut last = vec![f64::NAN; n];
    let mut act: Vec<usize> = (0..n).collect();
    let mut x = vec![0.0; n];
    let mut fx = vec![0.0; n];
    for _ in 0..ROOT_ITERS {
        let mut m = 0;
        for j in 0..act.len() {
            let i = act[j];
            let w = hi[i] - lo[i];
            if w.abs() > 1e-15 * hi[i].abs().max(lo[i].abs()) && flo[i] != fhi[i] {
                let t = lo[i] + w * flo[i] / (flo[i] - fhi[i]);
                act[m] = i;
                x[m] = t.clamp(lo[i].min(hi[i]), lo[i].max(hi[i]));
                m += 1;
            }
        }
        act.truncate(m);
        if m == 0 {
            break;
        }
        f(&act, &x[..m], &mut fx[..m]);
        for j in 0..m {
            let i = act[j];
            last[i] = x[j];
            if fx[j] > 0.0 {
                lo[i] = x[j];
                flo[i] = fx[j];
                if side[i] == 1 {
                    fhi[i] *= 0.5;
                }
                side[i] = 1;
            } else {
                hi[i] = x[j];
                fhi[i] = fx[j];
                if side[i] == -1 {
                    flo[i] *= 0.5;
                }
                side[i] = -1;
            }
        }
    }
    let mut still_open = vec![false; n];
    for &i in &act {
        still_open[i] = true;
    }
    for i in 0..n {
        lo[i] = if flo[i] == 0.0 {
            lo[i]
        } else if fhi[i] == 0.0 {
            hi[i]
        } else if still_open[i] && last[i].is_finite() {
            last[i].clamp(lo[i].min(hi[i]), lo[i].max(hi[i]))
        } else {
            0.5 * (lo[i] + hi[i])
        };
    }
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

/// One quadrature node of the pair's overlap volume seen from one SH origin.
#[derive(Debug, Clone, Copy)]
pub(super) struct VolNode {
    /// World point where the node's ray enters the other body (on the other's surface).
    pub point: Vector3<f64>,
    /// Contribution to V: w (r³ − t_in³)/3.
    pub dv: f64,
    /// Contribution to ∂V/∂x_me = −∂V/∂x_other (world): −w t_in² n_o/|n_o·u|, the exact
    /// derivative of `dv` for a rigid displacement of the other body.
    pub dg: Vector3<f64>,
    /// Azimuth index of the node's ray (debug).
    pub k: u32,
}

/// Golden-section iterations of the search for a maximum of the margin between samples.
const GOLDEN_ITERS: usize = 40;

/// The overlap volume of the pair as quadrature nodes, from my SH origin, over the cone of my
/// directions about `axis` (fixed in my SH frame) that covers the other's certified bounding
/// sphere. Returns `false` (and no nodes) when my origin is inside the other body.
///
/// The grid: `n_psi` azimuths about `axis`; along each, samples at the fixed angles j·`step`
/// (fixed in my frame, so they do not move with the pose) up to the cone's edge, where no
/// point of mine can be inside the other; every sign change of the margin is refined to
/// round-off (Illinois), and a sampled local maximum of a negative margin is followed by a
/// golden-section search, so that an inside interval narrower than the samples is found as
/// soon as it exists (it then has zero width: V stays continuous). Gauss–Legendre on every
/// inside interval. Nothing depends on the patches found by detection.
pub(super) fn role_nodes(ro: &Role, axis: Vector3<f64>, step: f64, out: &mut Vec<VolNode>) -> bool {
    out.clear();
    let mut m0 = [0.0];
    margin(ro, &[Vector3::zeros()], &mut m0);
    if m0[0] > 0.0 {
        return false;
    }
    let pi = std::f64::consts::PI;
    let e = axis.normalize();
    let (e1, e2) = tangent_basis(&e);
    let dir = |a: f64, psi: f64| {
        let (sa, ca) = a.sin_cos();
        let (sp, cp) = psi.sin_cos();
        e * ca + (e1 * cp + e2 * sp) * sa
    };
    // cone about the axis covering the other's bounding sphere (other's origin c in my frame)
    let c = -(ro.rot.transpose() * ro.shift);
    let dc = c.norm();
    let r_o = ro.other.shape.max_radius_about_origin();
    let alpha_c = if dc <= r_o {
        pi
    } else {
        (e.dot(&(c / dc)).clamp(-1.0, 1.0).acos() + (r_o / dc).asin()).min(pi)
    };
    let step = step.clamp(1e-4, 0.1);
    let n_s = ((alpha_c / step).ceil() as usize).max(2);
    let alpha_at = |j: usize| {
        if j >= n_s { alpha_c } else { j as f64 * step }
    };
    let (n_psi, n_alpha) = resolution(
        ro.me
            .shape
            .top()
            .evaluator
            .degree()
            .max(ro.other.shape.top().evaluator.degree()),
    );
    let psis: Vec<f64> = (0..n_psi)
        .map(|k| std::f64::consts::TAU * k as f64 / n_psi as f64)
        .collect();
    // margins at the samples, m[k·(n_s + 1) + j], j = 0 the axis
    let stride = n_s + 1;
    let mut m = vec![0.0; n_psi * stride];
    // the margin at my surface points in the directions (azimuth k, α), 8 at a time
    let eval_at = |pts: &[(usize, f64)], out_m: &mut [f64]| {
        let mut us = [Vector3::zeros(); 8];
        let mut rr = [0.0; 8];
        for (ci, chunk) in pts.chunks(8).enumerate() {
            let l = chunk.len();
            for (u, &(k, a)) in us.iter_mut().zip(chunk) {
                *u = dir(a, psis[k]);
            }
            my_radius(ro, &us[..l], &mut rr[..l]);
            for i in 0..l {
                us[i] *= rr[i];
            }
            margin(ro, &us[..l], &mut out_m[ci * 8..ci * 8 + l]);
        }
    };
    {
        let pts: Vec<(usize, f64)> = (0..n_psi)
            .flat_map(|k| (0..=n_s).map(move |j| (k, j)))
            .map(|(k, j)| (k, alpha_at(j)))
            .collect();
        eval_at(&pts, &mut m);
        // the axis is one point for all azimuths
        for k in 1..n_psi {
            m[k * stride] = m[0];
        }
    }
    // brackets (inside end first)
    let (mut b_lo, mut b_hi, mut b_flo, mut b_fhi, mut b_k) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    // windows where the samples may hide a crossing pair: a sampled local maximum of a
    // negative margin (a lobe narrower than the samples, sign +1) or a sampled local minimum
    // of a positive one (a gap, sign −1): (k, a, b, f_a, f_b, sign)
    let mut sus: Vec<(usize, f64, f64, f64, f64, f64)> = Vec::new();
    for k in 0..n_psi {
        let mk = &m[k * stride..(k + 1) * stride];
        for j in 0..n_s {
            let (f0, f1) = (mk[j], mk[j + 1]);
            if (f0 > 0.0) != (f1 > 0.0) {
                let (a0, a1) = (alpha_at(j), alpha_at(j + 1));
                if f0 > 0.0 {
                    b_lo.push(a0);
                    b_flo.push(f0);
                    b_hi.push(a1);
                    b_fhi.push(f1);
                } else {
                    b_lo.push(a1);
                    b_flo.push(f1);
                    b_hi.push(a0);
                    b_fhi.push(f0);
                }
                b_k.push(k);
            }
            for sg in [1.0f64, -1.0] {
                let (g0, g1) = (sg * f0, sg * f1);
                // the axis sample is the extreme one: between the axis and the first sample
                if j == 0 && g0 <= 0.0 && g1 <= 0.0 && g0 >= g1 {
                    sus.push((k, 0.0, alpha_at(1), f0, f1, sg));
                }
                if j >= 1 {
                    let gm = sg * mk[j - 1];
                    if g0 <= 0.0 && gm <= 0.0 && g1 <= 0.0 && g0 >= gm && g0 > g1 {
                        sus.push((k, alpha_at(j - 1), alpha_at(j + 1), mk[j - 1], f1, sg));
                    }
                }
            }
        }
    }
    // golden-section search for the extremum in each window
    if !sus.is_empty() {
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let ns = sus.len();
        let sgn: Vec<f64> = sus.iter().map(|s| s.5).collect();
        let mut a: Vec<f64> = sus.iter().map(|s| s.1).collect();
        let mut b: Vec<f64> = sus.iter().map(|s| s.2).collect();
        let mut x1: Vec<f64> = (0..ns).map(|i| b[i] - g * (b[i] - a[i])).collect();
        let mut x2: Vec<f64> = (0..ns).map(|i| a[i] + g * (b[i] - a[i])).collect();
        let mut f1 = vec![0.0; ns];
        let mut f2 = vec![0.0; ns];
        let pts: Vec<(usize, f64)> = (0..ns).map(|i| (sus[i].0, x1[i])).collect();
        eval_at(&pts, &mut f1);
        let pts: Vec<(usize, f64)> = (0..ns).map(|i| (sus[i].0, x2[i])).collect();
        eval_at(&pts, &mut f2);
        for i in 0..ns {
            f1[i] *= sgn[i];
            f2[i] *= sgn[i];
        }
        // a window stays open until a point of the other sign is found (any such point seeds
        // the same roots) or the search has converged
        let mut act: Vec<usize> = (0..ns).filter(|&i| f1[i] <= 0.0 && f2[i] <= 0.0).collect();
        let mut fnew = vec![0.0; ns];
        let mut pts = vec![(0usize, 0.0f64); ns];
        let mut left = vec![false; ns];
        for _ in 0..GOLDEN_ITERS {
            if act.is_empty() {
                break;
            }
            for (j, &i) in act.iter().enumerate() {
                left[i] = f1[i] > f2[i];
                if left[i] {
                    b[i] = x2[i];
                    x2[i] = x1[i];
                    f2[i] = f1[i];
                    x1[i] = b[i] - g * (b[i] - a[i]);
                    pts[j] = (sus[i].0, x1[i]);
                } else {
                    a[i] = x1[i];
                    x1[i] = x2[i];
                    f1[i] = f2[i];
                    x2[i] = a[i] + g * (b[i] - a[i]);
                    pts[j] = (sus[i].0, x2[i]);
                }
            }
            eval_at(&pts[..act.len()], &mut fnew[..act.len()]);
            for (j, &i) in act.iter().enumerate() {
                if left[i] {
                    f1[i] = sgn[i] * fnew[j];
                } else {
                    f2[i] = sgn[i] * fnew[j];
                }
            }
            act.retain(|&i| f1[i] <= 0.0 && f2[i] <= 0.0);
        }
        for i in 0..ns {
            let (xs, gs) = if f1[i] > f2[i] {
                (x1[i], f1[i])
            } else {
                (x2[i], f2[i])
            };
            if gs > 0.0 {
                let (k, wa, wb, fa, fb, sg) = sus[i];
                let fs = sg * gs;
                if sg > 0.0 {
                    // a lobe: inside at xs
                    b_lo.extend([xs, xs]);
                    b_flo.extend([fs, fs]);
                    b_hi.extend([wa, wb]);
                    b_fhi.extend([fa, fb]);
                } else {
                    // a gap: outside at xs
                    b_lo.extend([wa, wb]);
                    b_flo.extend([fa, fb]);
                    b_hi.extend([xs, xs]);
                    b_fhi.extend([fs, fs]);
                }
                b_k.extend([k, k]);
            }
        }
    }
    let nb = b_k.len();
    if nb > 0 {
        let mut pts = vec![(0usize, 0.0f64); nb];
        illinois(
            &mut b_lo,
            &mut b_hi,
            &mut b_flo,
            &mut b_fhi,
            |idx, al, o| {
                for (j, &i) in idx.iter().enumerate() {
                    pts[j] = (b_k[i], al[j]);
                }
                eval_at(&pts[..idx.len()], o);
            },
        );
    }
    // inside intervals of each ray: toggle at the sorted crossings
    let mut roots: Vec<(usize, f64)> = (0..nb).map(|i| (b_k[i], b_lo[i])).collect();
    roots.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)));
    let mut intervals: Vec<(usize, f64, f64)> = Vec::new();
    let mut ri = 0;
    for k in 0..n_psi {
        let mut start = (m[0] > 0.0).then_some(0.0);
        while ri < roots.len() && roots[ri].0 == k {
            let a = roots[ri].1;
            match start {
                Some(a0) => {
                    if a > a0 {
                        intervals.push((k, a0, a));
                    }
                    start = None;
                }
                None => start = Some(a),
            }
            ri += 1;
        }
        if let Some(a0) = start {
            intervals.push((k, a0, alpha_c));
        }
    }
    if intervals.is_empty() {
        return true;
    }
    // Gauss–Legendre nodes on every interval, trapezoid in ψ
    let gq = gl(n_alpha);
    let n = intervals.len() * n_alpha;
    let w_psi = std::f64::consts::TAU / n_psi as f64;
    let mut node_u = Vec::with_capacity(n);
    let mut node_ua = Vec::with_capacity(n);
    let mut weight = Vec::with_capacity(n);
    let mut node_k: Vec<u32> = Vec::with_capacity(n);
    // per node: (interval, s = (α − a0)/L, c = W/(L sin α))
    let mut node_iv: Vec<(usize, f64, f64)> = Vec::with_capacity(n);
    for (iv, &(k, a0, a1)) in intervals.iter().enumerate() {
        let (sp, cp) = psis[k].sin_cos();
        let radial = e1 * cp + e2 * sp;
        for j in 0..n_alpha {
            // α = a0 + L(3x² − 2x³), x ∈ [0, 1]: where an end is a tangency of the ray to the
            // other's surface, t_in(α) has a square-root end, which this map makes smooth
            let x = 0.5 * (gq.cos_theta[j] + 1.0);
            let l = a1 - a0;
            let sx = x * x * (3.0 - 2.0 * x);
            let al = a0 + l * sx;
            let c = 0.5 * 6.0 * x * (1.0 - x) * gq.weights[j] * w_psi;
            node_k.push(k as u32);
            let (sa, ca) = al.sin_cos();
            node_u.push(e * ca + radial * sa);
            node_ua.push(-e * sa + radial * ca);
            weight.push(c * l * sa);
            node_iv.push((iv, sx, c));
        }
    }
    // the interval ends that move with the pose (roots of the margin; not the axis, not the
    // cone's edge): their motion enters the gradient (below)
    let mut ends: Vec<(usize, f64, f64, usize)> = Vec::new(); // (k, α_end, +1 upper / −1 lower, interval)
    for (iv, &(k, a0, a1)) in intervals.iter().enumerate() {
        if a0 > 0.0 {
            ends.push((k, a0, -1.0, iv));
        }
        if a1 < alpha_c {
            ends.push((k, a1, 1.0, iv));
        }
    }
    let n_gl = n;
    // my radius and outward normal at the nodes (my SH frame): dr/dα = −r (n·u_α)/(n·u)
    let mut r_me = vec![0.0; n];
    let mut n_me = vec![Vector3::zeros(); n];
    super::super::nodes::surface_batch(
        &ro.me.shape.top().evaluator,
        n,
        |i| node_u[i].into(),
        |i, r, _, nn, _| {
            r_me[i] = r;
            n_me[i] = Vector3::from(nn);
        },
    );
    // t_in: the root of the margin on [0, r] (outside at 0: my origin is outside the other),
    // in s = r − t so that the bracket is [inside, outside]
    let mut slo = vec![0.0; n];
    let mut shi = r_me.clone();
    let mut fslo = vec![0.0; n];
    margin(
        ro,
        &(0..n).map(|i| node_u[i] * r_me[i]).collect::<Vec<_>>(),
        &mut fslo,
    );
    // a node whose surface point is outside (a gap the search did not resolve) contributes
    // nothing, to V or to its gradient; one at an interval's end may sit on the surface
    let outside: Vec<bool> = fslo.iter().map(|&f| f < 0.0).collect();
    fslo.iter_mut().for_each(|f| *f = f.max(0.0));
    let mut fshi = vec![m0[0]; n];
    let mut p = vec![Vector3::zeros(); n];
    illinois(&mut slo, &mut shi, &mut fslo, &mut fshi, |idx, ss, o| {
        for (j, &i) in idx.iter().enumerate() {
            p[j] = node_u[i] * (r_me[i] - ss[j]);
        }
        margin(ro, &p[..idx.len()], o);
    });
    let tin: Vec<f64> = (0..n)
        .map(|i| (r_me[i] - slo[i]).clamp(0.0, r_me[i]))
        .collect();
    // the other's outward normal at the entry points (its SH frame → mine)
    let qs: Vec<Vector3<f64>> = (0..n).map(|i| ro.to_other(&(node_u[i] * tin[i]))).collect();
    let mut nrm = vec![(0.0, 0.0, Vector3::zeros()); n];
    super::eval_other(&ro.other.shape.top().evaluator, &qs, &mut nrm);
    if debug_flags()[0] {
        // rays with more than one entry into the other before my surface (32 samples)
        let mut multi = 0;
        for i in 0..n {
            let ps: Vec<Vector3<f64>> = (0..=32)
                .map(|j| node_u[i] * (r_me[i] * j as f64 / 32.0))
                .collect();
            let mut mm = vec![0.0; ps.len()];
            margin(ro, &ps, &mut mm);
            let changes = mm
                .windows(2)
                .filter(|w| (w[0] > 0.0) != (w[1] > 0.0))
                .count();
            if changes > 1 {
                multi += 1;
            }
        }
        let v: f64 = (0..n)
            .map(|i| weight[i] * (r_me[i].powi(3) - tin[i].powi(3)) / 3.0)
            .sum();
        let small = (0..n)
            .filter(|&i| {
                let n_o = ro.rot.transpose() * nrm[i].2;
                !outside[i] && n_o.dot(&node_u[i]) > -1e-2
            })
            .count();
        eprintln!(
            "VOLDEBUG alpha_c {alpha_c:.4} n_s {n_s} crossings {} suspects {} intervals {} nodes {n} multi-entry {multi} grazing {small} V {v:.9e}",
            nb,
            sus.len(),
            intervals.len()
        );
    }
    let rt = ro.rot.transpose();
    out.reserve(n_gl + ends.len());
    for i in 0..n_gl {
        let (r, t, u) = (r_me[i], tin[i], node_u[i]);
        let n_o = rt * nrm[i].2;
        // dt_in = (n_o·δy)/(n_o·u) for a displacement δy of the other (n_o·u < 0 at an
        // entry; the same implicit derivative holds at whichever crossing the search found)
        let c = n_o.dot(&u);
        let cosn = -c.signum() * c.abs().max(1e-12);
        let pt = u * t;
        if outside[i] {
            continue;
        }
        out.push(VolNode {
            point: ro.me.origin + ro.me.rot * pt,
            dv: weight[i] * (r * r * r - t * t * t) / 3.0,
            dg: ro.me.rot * (n_o * (-weight[i] * t * t / cosn)),
            k: node_k[i],
        });
    }
    // the ends' terms. The nodes sit at α_j = a0 + L s_j with weights W_j = c_j L sin α_j, so
    // the sum moves with the ends: ∂V/∂a1 = Σ_j [c_j (sin α_j + L cos α_j s_j) h_j + W_j h_α s_j],
    // ∂V/∂a0 = Σ_j [c_j (−sin α_j + L cos α_j (1 − s_j)) h_j + W_j h_α (1 − s_j)], with
    // h_α = r² r_α − t² t_α and t_α = −t (n·u_α)/(n·u) for either surface (the exact
    // derivative of the quadrature sum, not Leibniz's rule, which needs the α rule to be exact
    // and is not where h rises steeply at a tangency end). An end is a root of the margin m at
    // my surface point x: ∂a/∂y = −m_y/m_α, m_y = −∇_x m (a displacement y of the other moves x
    // by −y relative to it); central differences.
    if !ends.is_empty() {
        let rt = ro.rot.transpose();
        let mut dvda = vec![[0.0f64; 2]; intervals.len()];
        for i in 0..n_gl {
            if outside[i] {
                continue;
            }
            let (iv, sj, c) = node_iv[i];
            let (_, a0, a1) = intervals[iv];
            let l = a1 - a0;
            let (u, ua, r, t) = (node_u[i], node_ua[i], r_me[i], tin[i]);
            let n_o = rt * nrm[i].2;
            let slope = |nn: &Vector3<f64>, d: f64| {
                let c = nn.dot(&u);
                let c = if c.abs() < 1e-12 {
                    1e-12f64.copysign(c)
                } else {
                    c
                };
                -d * nn.dot(&ua) / c
            };
            let h = (r * r * r - t * t * t) / 3.0;
            let h_a = r * r * slope(&n_me[i], r) - t * t * slope(&n_o, t);
            let al = a0 + l * sj;
            let (sa, ca) = al.sin_cos();
            let w = c * l * sa;
            dvda[iv][1] += c * (sa + l * ca * sj) * h + w * h_a * sj;
            dvda[iv][0] += c * (-sa + l * ca * (1.0 - sj)) * h + w * h_a * (1.0 - sj);
        }
        let ne = ends.len();
        let da = 1e-7;
        let pts: Vec<(usize, f64)> = ends
            .iter()
            .flat_map(|&(k, a, _, _)| [(k, a + da), (k, a - da)])
            .collect();
        let mut ma = vec![0.0; 2 * ne];
        eval_at(&pts, &mut ma);
        let us: Vec<Vector3<f64>> = ends.iter().map(|&(k, a, _, _)| dir(a, psis[k])).collect();
        let mut re = vec![0.0; ne];
        my_radius(ro, &us, &mut re);
        let mut xs = Vec::with_capacity(6 * ne);
        for e in 0..ne {
            let x = us[e] * re[e];
            let eps = 1e-7 * re[e];
            for ax in 0..3 {
                let mut d = Vector3::zeros();
                d[ax] = eps;
                xs.push(x + d);
                xs.push(x - d);
            }
        }
        let mut mx = vec![0.0; 6 * ne];
        margin(ro, &xs, &mut mx);
        for (e, &(_, _, sg, iv)) in ends.iter().enumerate() {
            let dv = dvda[iv][if sg > 0.0 { 1 } else { 0 }];
            let m_alpha = (ma[2 * e] - ma[2 * e + 1]) / (2.0 * da);
            if dv == 0.0 || m_alpha.abs() < 1e-12 * re[e] {
                continue;
            }
            let eps = 1e-7 * re[e];
            let grad_x = Vector3::from_fn(|ax, _| {
                (mx[6 * e + 2 * ax] - mx[6 * e + 2 * ax + 1]) / (2.0 * eps)
            });
            // ∂V/∂y = ∂V/∂a · ∇_x m/m_α; dg = −∂V/∂y
            let dvdy = grad_x * (dv / m_alpha);
            out.push(VolNode {
                point: ro.me.origin + ro.me.rot * (us[e] * re[e]),
                dv: 0.0,
                dg: ro.me.rot * (-dvdy),
                k: ends[e].0 as u32,
            });
        }
    }
    true
}

/// The quadrature nodes of role `ro` with the other body displaced by `y` (my frame), for the
/// finite differences of [`fd_report`].
fn shifted_role_nodes(ro: &Role, y: Vector3<f64>, axis: Vector3<f64>, step: f64) -> Vec<VolNode> {
    let moved = Role {
        me: ro.me,
        other: ro.other,
        rot: ro.rot,
        shift: ro.shift - ro.rot * y,
    };
    let mut nodes = Vec::new();
    role_nodes(&moved, axis, step, &mut nodes);
    nodes
}

/// Debug (`SHTOOL_VOLFD=1`): V of one role and its gradient in a translation of the other
/// against central differences of V; printed to stderr.
pub(super) fn fd_report(ro: &Role, axis: Vector3<f64>, step: f64, tag: &str) {
    let mut nodes = Vec::new();
    if !role_nodes(ro, axis, step, &mut nodes) {
        eprintln!("VOLFD {tag} origin inside");
        return;
    }
    let v = |nodes: &[VolNode]| nodes.iter().map(|n| n.dv).sum::<f64>();
    let v0 = v(&nodes);
    // dV/dy (my frame) for a displacement y of the other: −R_me^T Σ dg
    let g: Vector3<f64> =
        -(ro.me.rot.transpose() * nodes.iter().map(|n| n.dg).sum::<Vector3<f64>>());
    let h = 1e-7 * ro.me.shape.max_radius_about_origin();
    let mut fd = Vector3::zeros();
    for k in 0..3 {
        let mut e = Vector3::zeros();
        e[k] = h;
        let at = |s: f64| v(&shifted_role_nodes(ro, e * s, axis, step));
        fd[k] = (at(1.0) - at(-1.0)) / (2.0 * h);
    }
    if debug_flags()[2] {
        let per_k = |nodes: &[VolNode], g: bool| {
            let mut out = std::collections::BTreeMap::<u32, (f64, Vector3<f64>)>::new();
            for n in nodes {
                let e = out.entry(n.k).or_insert((0.0, Vector3::zeros()));
                e.0 += n.dv;
                if g {
                    e.1 -= ro.me.rot.transpose() * n.dg;
                }
            }
            out
        };
        let base = per_k(&nodes, true);
        let mut fdk = std::collections::BTreeMap::<u32, Vector3<f64>>::new();
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = h;
            let at = |s: f64| per_k(&shifted_role_nodes(ro, e * s, axis, step), false);
            let (p, m) = (at(1.0), at(-1.0));
            let keys: std::collections::BTreeSet<u32> = p
                .keys()
                .chain(m.keys())
                .chain(base.keys())
                .copied()
                .collect();
            for kk in keys {
                let d =
                    (p.get(&kk).map_or(0.0, |x| x.0) - m.get(&kk).map_or(0.0, |x| x.0)) / (2.0 * h);
                fdk.entry(kk).or_insert(Vector3::zeros())[k] = d;
            }
        }
        for (kk, d) in &fdk {
            let (vk, gk) = base.get(kk).copied().unwrap_or((0.0, Vector3::zeros()));
            let err = (gk - d).norm();
            if err > 1e-4 * g.norm() {
                eprintln!(
                    "VOLFD_K {tag} k {kk} V {vk:.6e} grad {:.4e} {:.4e} {:.4e} fd {:.4e} {:.4e} {:.4e} err {:.2e}",
                    gk.x,
                    gk.y,
                    gk.z,
                    d.x,
                    d.y,
                    d.z,
                    err / g.norm()
                );
            }
        }
    }
    eprintln!(
        "VOLFD {tag} V {v0:.9e} grad {:.6e} {:.6e} {:.6e} fd {:.6e} {:.6e} {:.6e} rel {:.2e}",
        g.x,
        g.y,
        g.z,
        fd.x,
        fd.y,
        fd.z,
        (g - fd).norm() / fd.norm()
    );
}
