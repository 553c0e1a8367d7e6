//! Deepest points of a patch: depth batches, the local Newton ascent, the scan and starts.

use super::*;

/// The 8 directions of the stencil [`OFFS`] about `u` (step `h` rad along the tangent basis
/// e1, e2) and their [`depth_batch`] results into `out`.
#[inline]
fn stencil_at(
    ro: &Role,
    u: &Vector3<f64>,
    e1: &Vector3<f64>,
    e2: &Vector3<f64>,
    h: f64,
    out: &mut [(f64, Vector3<f64>, Vector3<f64>); 8],
) -> [Vector3<f64>; 8] {
    let us = OFFS.map(|(a, b)| (u + e1 * (a * h) + e2 * (b * h)).normalize());
    depth_batch(ro, &us, out);
    us
}

/// The deepest point of a stencil (`us`, their `depth_batch` results; the first of equal
/// depths): its index, and `best` raised to it when deeper.
#[inline]
fn stencil_best(
    us: &[Vector3<f64>; 8],
    out: &[(f64, Vector3<f64>, Vector3<f64>); 8],
    best: &mut Deep,
) -> usize {
    let mut arg = 0;
    for i in 1..8 {
        if out[i].0 > out[arg].0 {
            arg = i;
        }
    }
    if out[arg].0 > best.0 {
        *best = (out[arg].0, us[arg], out[arg].1, out[arg].2);
    }
    arg
}

/// The quadratic fit of the 8-point stencil `OFFS` (values `f(0..8)`, step `h` rad): the
/// gradient (g1, g2) by central differences and the Hessian (h11, h22, h12) in the tangent
/// basis (e1, e2).
#[inline]
fn stencil_fit(f: &impl Fn(usize) -> f64, h: f64) -> (f64, f64, f64, f64, f64) {
    (
        (f(1) - f(2)) / (2.0 * h),
        (f(3) - f(4)) / (2.0 * h),
        (f(1) - 2.0 * f(0) + f(2)) / (h * h),
        (f(3) - 2.0 * f(0) + f(4)) / (h * h),
        (f(5) - f(6) - f(3) + f(4)) / (2.0 * h * h),
    )
}

#[cfg(test)]
thread_local! {
    /// Depth batches evaluated by this thread (tests count a search's cost).
    pub(super) static BATCHES: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Depth (along the other's normal) of my surface point at SH direction `u`, for a batch;
/// also the point (world) and the other's normal (world).
pub(super) fn depth_batch(
    ro: &Role,
    us: &[Vector3<f64>],
    out: &mut [(f64, Vector3<f64>, Vector3<f64>)],
) {
    let me = ro.me.shape.top();
    let ot = ro.other.shape.top();
    #[cfg(test)]
    BATCHES.with(|c| c.set(c.get() + us.len().div_ceil(8) as u64));
    let mut dirs = [[0.0; 3]; 8];
    let mut r = [0.0; 8];
    let mut qs = [Vector3::zeros(); 8];
    let mut o = [(0.0, 0.0, Vector3::zeros()); 8];
    for (ci, chunk) in us.chunks(8).enumerate() {
        for (k, u) in chunk.iter().enumerate() {
            dirs[k] = [u.x, u.y, u.z];
        }
        me.evaluator
            .eval_dirs(&dirs[..chunk.len()], &mut r[..chunk.len()]);
        for (k, u) in chunk.iter().enumerate() {
            qs[k] = ro.to_other(&(u * r[k]));
        }
        eval_other(&ot.evaluator, &qs[..chunk.len()], &mut o[..chunk.len()]);
        for (k, u) in chunk.iter().enumerate() {
            let q = qs[k];
            let d = q.norm();
            let (ro_, _, n) = o[k];
            let w = q / d;
            let depth = (ro_ - d) * w.dot(&n).max(0.0);
            out[ci * 8 + k] = (
                depth,
                ro.me.origin + ro.me.rot * (u * r[k]),
                ro.other.rot * n,
            );
        }
    }
}

/// Local maximisation of the depth over my directions from `u0` (quadratic fits on an
/// 8-point stencil — the 3 × 3 square without one corner, one SIMD batch; the mixed
/// derivative from three corners is exact for quadratics — Newton steps where the fit is
/// concave). Returns (depth, SH direction, world
/// point, other's world normal).
///
/// Early stop: when the stencil's centre is its deepest point and the fit is concave, the
/// full Newton step s = −H⁻¹g gains g·s + ½ sᵀHs = ½ g·s on the quadratic model; when that is
/// at most [`DEPTH_STOP_REL`]·|D| + 4ε·r (r: my radius there, the depth's own rounding) and
/// |s| ≤ [`STEP_STOP`], the centre is returned without the step's evaluation.
pub(super) fn deepest_point(ro: &Role, u0: Vector3<f64>, h0: f64, iters: u32) -> Deep {
    deepest_point_with(ro, u0, h0, iters, true)
}

/// Relative depth change below which [`deepest_point`] stops (the model's predicted gain).
pub(super) const DEPTH_STOP_REL: f64 = 1e-13;
/// Longest Newton step (rad) after which [`deepest_point`] may stop: the centre is then within
/// about this of the maximum, so the point and the normal (the force's direction) are too; the
/// depth bound alone allows √(2·tol/D'') ≈ 1e-8 rad, more than the two-sphere test's 1e-8 on the
/// force direction.
pub(super) const STEP_STOP: f64 = 1e-9;

/// [`deepest_point`], with the early stop or without (`stop` false: every iteration and the
/// final evaluation run, the converged reference of the tests).
pub(super) fn deepest_point_with(
    ro: &Role,
    u0: Vector3<f64>,
    h0: f64,
    iters: u32,
    stop: bool,
) -> Deep {
    let mut u = u0.normalize();
    let mut h = h0.max(1e-6);
    let mut out = [(0.0, Vector3::zeros(), Vector3::zeros()); 8];
    let mut best = (f64::NEG_INFINITY, u, Vector3::zeros(), Vector3::zeros());
    for _ in 0..iters {
        let (e1, e2) = tangent_basis(&u);
        let us = stencil_at(ro, &u, &e1, &e2, h, &mut out);
        let f = |i: usize| out[i].0;
        if f(0) > best.0 {
            best = (f(0), us[0], out[0].1, out[0].2);
        }
        let arg = stencil_best(&us, &out, &mut best);
        let (g1, g2, h11, h22, h12) = stencil_fit(&f, h);
        let det = h11 * h22 - h12 * h12;
        let newton = h11 < 0.0 && det > 0.0;
        let (s1, s2) = if newton {
            (-(h22 * g1 - h12 * g2) / det, -(-h12 * g1 + h11 * g2) / det)
        } else {
            let (a, b) = OFFS[arg];
            (a * h, b * h)
        };
        let len = crate::dem::nodes::hypot_fast(s1, s2);
        if stop && newton && arg == 0 && len <= STEP_STOP.min(2.0 * h) {
            let gain = 0.5 * (g1 * s1 + g2 * s2);
            let r = (out[0].1 - ro.me.origin).norm();
            if gain <= DEPTH_STOP_REL * f(0).abs() + 4.0 * f64::EPSILON * r {
                return best;
            }
        }
        let step = len.min(2.0 * h);
        let sc = if len > 0.0 { step / len } else { 0.0 };
        let cand = (u + e1 * (s1 * sc) + e2 * (s2 * sc)).normalize();
        // accept the step only if it does not leave the best region; otherwise shrink
        u = if arg == 0 && step < 1e-14 { u } else { cand };
        if arg != 0 && !(h11 < 0.0 && det > 0.0) {
            u = best.1;
        }
        h = (step * 0.5).clamp(3e-6, h);
        if step < 1e-10 {
            break;
        }
    }
    let mut last = [(0.0, Vector3::zeros(), Vector3::zeros())];
    depth_batch(ro, &[u], &mut last);
    if last[0].0 > best.0 {
        best = (last[0].0, u, last[0].1, last[0].2);
    }
    best
}

/// Parameters of [`deepest_tracked_with`] (the tests' variants; [`TRACK_SEARCH`] is used).
#[derive(Debug, Clone, Copy)]
pub(super) struct TrackSearch {
    /// Largest stencil of the first iteration (rad; the motion's stencil above it is capped).
    pub(super) h_first: f64,
    /// Stencil after a Newton step and smallest stencil (rad).
    pub(super) h_fine: f64,
    /// Largest stencil on which a fit may end the search (rad).
    pub(super) h_acc: f64,
    /// Longest Newton step (rad) that ends the search on the fit's maximum.
    pub(super) s_acc: f64,
    /// End on the fit's maximum (quadratic interpolation of the point and the normal), not on
    /// an evaluation there.
    pub(super) model: bool,
    /// Not concave: uphill by the motion's stencil.
    pub(super) wide: bool,
}

/// The tracked calls' search ([`deepest_tracked`]).
pub(super) const TRACK_SEARCH: TrackSearch = TrackSearch {
    h_first: 1e-5,
    h_fine: 1e-5,
    h_acc: 1e-5,
    s_acc: 1e-5,
    model: true,
    wide: true,
};

/// The 8-point stencil's offsets (× h along e1, e2): the 3 × 3 square without one corner.
const OFFS: [(f64, f64); 8] = [
    (0.0, 0.0),
    (1.0, 0.0),
    (-1.0, 0.0),
    (0.0, 1.0),
    (0.0, -1.0),
    (1.0, 1.0),
    (1.0, -1.0),
    (-1.0, 1.0),
];

/// Quadratic interpolation at (s1, s2) of values `v` at the stencil [`OFFS`] × `h`.
fn stencil_interp(v: &[Vector3<f64>; 8], h: f64, s1: f64, s2: f64) -> Vector3<f64> {
    let (a, b) = (s1 / h, s2 / h);
    v[0] + (v[1] - v[2]) * (0.5 * a)
        + (v[3] - v[4]) * (0.5 * b)
        + (v[1] - v[0] * 2.0 + v[2]) * (0.5 * a * a)
        + (v[3] - v[0] * 2.0 + v[4]) * (0.5 * b * b)
        + (v[5] - v[6] - v[3] + v[4]) * (0.5 * a * b)
}

/// Tracked deepest point from the last maximum `u0` (`h_motion`: the motion since, rad), at
/// most `iters` stencils. Each stencil ([`OFFS`], 1e-5 rad: fit truncation ½h²·D‴/D″ and the
/// depth's rounding 4ε·r/(h·D″) both ≈ 1e-10 rad in the step) gives g and H; the Newton step
/// s = −H⁻¹g (at most 2·`h_motion`; uphill by `h_motion` where the fit is not concave). When
/// |s| ≤ 1e-5 rad the search ends on the fit's maximum: depth D₀ + ½ g·s, point and normal
/// interpolated quadratically from the stencil's ([`stencil_interp`]), no evaluation there.
/// Else it ends on the deepest evaluated point. Typically two stencils (docs/contact.md).
pub(super) fn deepest_tracked(ro: &Role, u0: Vector3<f64>, h_motion: f64, iters: u32) -> Deep {
    deepest_tracked_with(ro, u0, h_motion, iters, &TRACK_SEARCH)
}

/// [`deepest_tracked`] with parameters `p`.
pub(super) fn deepest_tracked_with(
    ro: &Role,
    u0: Vector3<f64>,
    h_motion: f64,
    iters: u32,
    p: &TrackSearch,
) -> Deep {
    let mut u = u0.normalize();
    let trust = 2.0 * h_motion.max(p.h_fine);
    let mut h = h_motion.min(p.h_first).max(p.h_fine);
    let mut out = [(0.0, Vector3::zeros(), Vector3::zeros()); 8];
    let mut best = (f64::NEG_INFINITY, u, Vector3::zeros(), Vector3::zeros());
    for _ in 0..iters {
        let (e1, e2) = tangent_basis(&u);
        let us = stencil_at(ro, &u, &e1, &e2, h, &mut out);
        let f = |i: usize| out[i].0;
        let arg = stencil_best(&us, &out, &mut best);
        let (g1, g2, h11, h22, h12) = stencil_fit(&f, h);
        let det = h11 * h22 - h12 * h12;
        if !(h11 < 0.0 && det > 0.0) {
            if p.wide {
                // not concave: uphill by the motion's stencil
                let gl = crate::dem::nodes::hypot_fast(g1, g2);
                if gl.is_nan() || gl <= 0.0 {
                    break;
                }
                let sc = h_motion.max(p.h_fine) / gl;
                u = (u + e1 * (g1 * sc) + e2 * (g2 * sc)).normalize();
                continue;
            }
            // not concave: on from the deepest point seen, or stop when it is the centre
            if arg == 0 {
                break;
            }
            u = best.1;
            continue;
        }
        let s1 = -(h22 * g1 - h12 * g2) / det;
        let s2 = -(-h12 * g1 + h11 * g2) / det;
        let len = crate::dem::nodes::hypot_fast(s1, s2);
        if len <= p.s_acc && h <= p.h_acc {
            let us_ = (u + e1 * s1 + e2 * s2).normalize();
            if p.model {
                let d = f(0) + 0.5 * (g1 * s1 + g2 * s2);
                if d >= best.0 {
                    let pts = out.map(|o| o.1);
                    let nrm = out.map(|o| o.2);
                    let n = stencil_interp(&nrm, h, s1, s2).normalize();
                    return (d, us_, stencil_interp(&pts, h, s1, s2), n);
                }
                // a stencil point above the fit's maximum: on from there
                u = best.1;
                continue;
            }
            let mut e = [(0.0, Vector3::zeros(), Vector3::zeros())];
            depth_batch(ro, &[us_], &mut e);
            return (e[0].0, us_, e[0].1, e[0].2);
        }
        let sc = len.min(trust) / len;
        u = (u + e1 * (s1 * sc) + e2 * (s2 * sc)).normalize();
        h = p.h_fine;
    }
    let mut last = [(0.0, Vector3::zeros(), Vector3::zeros())];
    depth_batch(ro, &[u], &mut last);
    if last[0].0 > best.0 {
        best = (last[0].0, u, last[0].1, last[0].2);
    }
    best
}

/// Result of a deepest-point search: (depth, SH direction, world point, other's world normal).
pub(super) type Deep = (f64, Vector3<f64>, Vector3<f64>, Vector3<f64>);

/// Most starts refined per patch and role by [`deepest_in_patch`].
pub(super) const MAX_STARTS: usize = 4;
/// Most patches of a pair for which an unmatched patch continues a cached one's R*.
pub(super) const MAX_INHERIT: usize = 16;
/// Most warm starts (the last step's maxima of a matched patch) per role in [`deepest_in_patch`].
pub(super) const MAX_WARM: usize = 5;
/// Grid half-width (points each side) of the scan of [`deepest_in_patch`].
pub(super) const SCAN_HALF: i32 = 10;

/// Scratch of [`deepest_in_patch`].
#[derive(Debug, Default)]
pub(super) struct PatchBuf {
    /// Directions (my SH frame) of the patch's asperities, with my depth there (−∞ for the
    /// other role's asperities).
    pub(super) dirs: Vec<(Vector3<f64>, f64)>,
    pub(super) grid: Vec<f64>,
    pub(super) gdir: Vec<Vector3<f64>>,
    pub(super) idx: Vec<usize>,
    pub(super) us: Vec<Vector3<f64>>,
    pub(super) out: Vec<(f64, Vector3<f64>, Vector3<f64>)>,
    pub(super) starts: Vec<(f64, Vector3<f64>)>,
}

/// Global maximum of the depth D(u) of my surface in the other body over patch `p` (role
/// `role`, asperities grouped by `parent`).
///
/// The patch region is the set of my directions within one node spacing (2·`h0`) of a
/// direction of one of its asperities (either role, projected from my SH origin); separate
/// patches are more than 2 spacings apart, so their regions are disjoint. The region is
/// scanned on a grid of spacing π/(2N) (N: my degree; a density-independent resolution of the
/// surface's bumps; coarser only when the patch is wider than 2·`SCAN_HALF` grid steps); the
/// grid's local maxima and the asperities deeper than their neighbours are the starts; the
/// [`MAX_STARTS`] deepest distinct starts are refined by [`deepest_point`] and the deepest
/// result inside the region is returned. Every distinct refined maximum is appended to
/// `maxima`.
#[allow(clippy::too_many_arguments)]
pub(super) fn deepest_in_patch(
    ro: &Role,
    role: u8,
    p: usize,
    start: Vector3<f64>,
    warm: &[Vector3<f64>],
    h0: f64,
    iters: u32,
    asps: &[Asperity],
    parent: &[u32],
    buf: &mut PatchBuf,
    maxima: &mut Vec<Deep>,
) -> Deep {
    let mt = ro.me.rot.transpose();
    buf.dirs.clear();
    for (i, a) in asps.iter().enumerate() {
        if parent[i] as usize != p {
            continue;
        }
        if a.role == role {
            buf.dirs.push((a.dir, a.depth));
        } else {
            let d = mt * (a.world - ro.me.origin);
            let n = d.norm();
            if n > 0.0 {
                buf.dirs.push((d / n, f64::NEG_INFINITY));
            }
        }
    }
    let c = start.normalize();
    if buf.dirs.is_empty() {
        let r = deepest_point(ro, c, h0, iters);
        maxima.push(r);
        return r;
    }
    let pad = 2.0 * h0;
    let cos_pad = pad.min(std::f64::consts::PI).cos();
    let in_region = |dirs: &[(Vector3<f64>, f64)], u: &Vector3<f64>| {
        dirs.iter().any(|(d, _)| d.dot(u) >= cos_pad)
    };
    let mut alpha = 0.0f64;
    for (d, _) in &buf.dirs {
        alpha = alpha.max(c.dot(d).clamp(-1.0, 1.0).acos());
    }
    alpha = (alpha + pad).min(0.45 * std::f64::consts::PI);
    let n_deg = ro.me.shape.degree().max(1) as f64;
    let mut hg = 0.5 * std::f64::consts::PI / n_deg;
    let mut k = (alpha.tan() / hg).ceil() as i32;
    if k > SCAN_HALF {
        k = SCAN_HALF;
        hg = alpha.tan() / SCAN_HALF as f64;
    }
    let w = (2 * k + 1) as usize;
    let (e1, e2) = tangent_basis(&c);
    buf.grid.clear();
    buf.grid.resize(w * w, f64::NEG_INFINITY);
    buf.gdir.clear();
    buf.idx.clear();
    buf.us.clear();
    for i in -k..=k {
        for j in -k..=k {
            let u = (c + e1 * (i as f64 * hg) + e2 * (j as f64 * hg)).normalize();
            buf.gdir.push(u);
            if in_region(&buf.dirs, &u) {
                buf.idx.push(buf.gdir.len() - 1);
                buf.us.push(u);
            }
        }
    }
    buf.out.clear();
    buf.out
        .resize(buf.us.len(), (0.0, Vector3::zeros(), Vector3::zeros()));
    depth_batch(ro, &buf.us, &mut buf.out);
    for (m, &g) in buf.idx.iter().enumerate() {
        buf.grid[g] = buf.out[m].0;
    }
    buf.starts.clear();
    for &g in &buf.idx {
        let (gi, gj) = ((g / w) as i32, (g % w) as i32);
        let v = buf.grid[g];
        let mut is_max = true;
        for di in -1..=1 {
            for dj in -1..=1 {
                let (ni, nj) = (gi + di, gj + dj);
                if (di, dj) == (0, 0) || ni < 0 || nj < 0 || ni >= w as i32 || nj >= w as i32 {
                    continue;
                }
                if buf.grid[ni as usize * w + nj as usize] > v {
                    is_max = false;
                }
            }
        }
        if is_max {
            buf.starts.push((v, buf.gdir[g]));
        }
    }
    // asperities of mine deeper than every asperity of mine within 1.5 node spacings
    let cos_nb = (3.0 * h0).min(std::f64::consts::PI).cos();
    for (d, v) in &buf.dirs {
        if *v == f64::NEG_INFINITY {
            continue;
        }
        if buf.dirs.iter().all(|(e, x)| *x <= *v || e.dot(d) < cos_nb) {
            buf.starts.push((*v, *d));
        }
    }
    buf.starts.sort_by(|x, y| y.0.total_cmp(&x.0));
    // distinct starts: more than half a grid step apart
    let cos_sep = (0.5 * hg.min(pad)).cos();
    let mut n_kept = 0;
    for s in 0..buf.starts.len() {
        let u = buf.starts[s].1;
        if buf.starts[..n_kept]
            .iter()
            .all(|(_, x)| x.dot(&u) < cos_sep)
        {
            buf.starts[n_kept] = buf.starts[s];
            n_kept += 1;
            if n_kept == MAX_STARTS {
                break;
            }
        }
    }
    let h_start = h0.min(0.5 * hg);
    let mut best: Option<Deep> = None;
    let mut best_any: Option<Deep> = None;
    for s in 0..n_kept {
        let r = deepest_point(ro, buf.starts[s].1, h_start, iters);
        if maxima.iter().all(|m| m.1.dot(&r.1) < 1.0 - 1e-14) {
            maxima.push(r);
        }
        if best_any.is_none_or(|b| r.0 > b.0) {
            best_any = Some(r);
        }
        if in_region(&buf.dirs, &r.1) && best.is_none_or(|b| r.0 > b.0) {
            best = Some(r);
        }
    }
    // the maxima this patch followed at the last step, refined again: a maximum that still
    // exists is found whatever the grid's starts, so D does not drop (or flicker between two
    // maxima) on a detection; such a result counts inside the region
    for u in warm {
        let r = deepest_point(ro, *u, h_start, iters);
        if maxima.iter().all(|m| m.1.dot(&r.1) < 1.0 - 1e-14) {
            maxima.push(r);
        }
        if best.is_none_or(|b| r.0 > b.0) {
            best = Some(r);
        }
    }
    best.or(best_any)
        .unwrap_or_else(|| deepest_point(ro, c, h0, iters))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::Particle;
    use nalgebra::UnitQuaternion;

    /// Tracked searches (3 iterations from the last maximum, stencil = the motion, with the
    /// early stop) against converged searches (40 iterations, no early stop) from the same
    /// start, over 60 poses of two grains overlapping by 0.3–3 % of the radius, each moved by
    /// 1e-4–3e-3 rad and as much shift: depths within 1e-12 relative of the converged ones (where
    /// the plain 3 iterations converge) and of the plain 3 iterations (all); the stop engages.
    #[test]
    fn early_stop_keeps_tracked_depths_of_converged_searches() {
        let pa = Particle::read("data/samples/sample-00001.json").unwrap();
        let pb = Particle::read("data/samples/sample-00002.json").unwrap();
        let opts = crate::dem::RigidShapeOptions::default();
        let a = RigidShape::plan(&pa.truncated(6).unwrap(), &opts).unwrap();
        let b = RigidShape::plan(&pb.truncated(6).unwrap(), &opts).unwrap();
        let (ra, rb) = (a.outer_radius(), b.outer_radius());
        let sa = Side {
            shape: &a,
            origin: Vector3::zeros(),
            rot: Matrix3::identity(),
        };
        let (mut worst, mut worst_plain, mut stopped, mut n) = (0.0f64, 0.0f64, 0, 0);
        let mut x = 0.427f64;
        let mut rnd = || {
            x = (x * 997.0 + 0.123).fract();
            x
        };
        for i in 0..60 {
            let e = Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
            let rot = UnitQuaternion::from_scaled_axis(
                Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 6.0,
            );
            let h0 = 0.05;
            // touching distance along e by bisection on the converged depth of A in B
            let depth_at = |dist: f64, rot: &UnitQuaternion<f64>, shift: Vector3<f64>| {
                let sb = Side {
                    shape: &b,
                    origin: e * dist + shift,
                    rot: *rot.to_rotation_matrix().matrix(),
                };
                let ro = Role::new(&sa, &sb);
                let u0 = ro.me.rot.transpose() * e;
                let mut d = deepest_point_with(&ro, u0, h0, 40, false);
                for s in [0.6, -0.6] {
                    let t = Vector3::new(s, 0.3, -0.2).cross(&e).normalize();
                    let r = deepest_point_with(&ro, (u0 + 0.3 * t).normalize(), h0, 40, false);
                    if r.0 > d.0 {
                        d = r;
                    }
                }
                d
            };
            let (mut lo, mut hi) = (0.0, ra + rb);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                if depth_at(mid, &rot, Vector3::zeros()).0 > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let dist = lo - (0.003 + 0.027 * rnd()) * ra.min(rb);
            let start = depth_at(dist, &rot, Vector3::zeros());
            // the motion of one step
            let ang = 1e-4 * 30f64.powf(rnd());
            let w = Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize() * ang;
            let moved = UnitQuaternion::from_scaled_axis(w) * rot;
            let shift = Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * (ang * ra);
            let sb = Side {
                shape: &b,
                origin: e * dist + shift,
                rot: *moved.to_rotation_matrix().matrix(),
            };
            let ro = Role::new(&sa, &sb);
            let h = (2.0 * ang).clamp(1e-5, h0);
            let conv = deepest_point_with(&ro, start.1, h, 40, false);
            let track = deepest_point(&ro, start.1, h, 3);
            let plain = deepest_point_with(&ro, start.1, h, 3, false);
            assert!(conv.0 > 0.0, "pose {i}: depth {}", conv.0);
            // the early stop against the plain 3 iterations, every pose
            worst_plain = worst_plain.max((track.0 - plain.0).abs() / conv.0);
            stopped += usize::from(track.0.to_bits() != plain.0.to_bits() || track.1 != plain.1);
            // against the converged search where 3 plain iterations reach it (at large motion
            // they may not: a property of the tracked search, not of the stop)
            if (plain.0 - conv.0).abs() > 1e-13 * conv.0 {
                continue;
            }
            worst = worst.max((track.0 - conv.0).abs() / conv.0);
            n += 1;
        }
        eprintln!(
            "tracked depth with the early stop: vs converged {worst:.2e} ({n} poses where the \
             plain search converges), vs the plain 3 iterations {worst_plain:.2e} (60 poses, \
             {stopped} stopped early)"
        );
        assert!(worst <= 1e-12, "early stop vs converged {worst:e}");
        assert!(worst_plain <= 1e-12, "early stop vs plain {worst_plain:e}");
        assert!(stopped > 0, "the early stop never engaged");
        assert!(n >= 40, "{n} poses on the same maximum");
    }

    /// [`deepest_tracked`] (3 stencils at most, from the last maximum, the motion's size)
    /// against converged searches from the same start (Newton steps on 1e-5 stencils until a
    /// step is ≤ 1e-10 rad, evaluated there), both roles of 40 poses of two real grains at
    /// degree 4 and at degree 10 overlapping by 0.3–3 % of the radius, each moved by
    /// 1e-4–3e-3 rad (random axis) and as much shift: depth within 1e-12 relative (+ 8ε·r, the
    /// depth's own rounding), direction within 3e-9 rad, normal within 1e-8 (dem_contact's
    /// force direction; the direction's 1e-9 held on these poses, not on every pose set tried
    /// at degree 10: 1.24e-9 on another; the worst are printed); the detection's
    /// converged search ([`deepest_point_with`], 40 iterations) on the same maximum (≤ 1e-6
    /// rad: it returns its deepest evaluated point, located only to the depth's rounding).
    /// Teeth: the search with one stencil fewer (one Newton step, evaluated), or ending on its
    /// first fit, fails on at least half the searches.
    #[test]
    fn tracked_search_matches_converged_searches() {
        let pa = Particle::read("data/samples/sample-00001.json").unwrap();
        let pb = Particle::read("data/samples/sample-00002.json").unwrap();
        let opts = crate::dem::RigidShapeOptions::default();
        let ang = |x: &Vector3<f64>, y: &Vector3<f64>| x.cross(y).norm().atan2(x.dot(y));
        let mut x = 0.327f64;
        let mut rnd = || {
            x = (x * 997.0 + 0.123).fract();
            x
        };
        for deg in [4, 10] {
            let a = RigidShape::plan(&pa.truncated(deg).unwrap(), &opts).unwrap();
            let b = RigidShape::plan(&pb.truncated(deg).unwrap(), &opts).unwrap();
            let (ra, rb) = (a.outer_radius(), b.outer_radius());
            let sa = Side {
                shape: &a,
                origin: Vector3::zeros(),
                rot: Matrix3::identity(),
            };
            let (mut n, mut far, mut fewer, mut first, mut w_old) = (0, 0, 0, 0, 0.0f64);
            let (mut w_dir, mut w_depth, mut w_n, mut batches) = (0.0f64, 0.0f64, 0.0f64, 0u64);
            for _ in 0..40 {
                let e = Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
                let rot = UnitQuaternion::from_scaled_axis(
                    Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 6.0,
                );
                let side_b = |dist: f64, rot: &UnitQuaternion<f64>, shift: Vector3<f64>| Side {
                    shape: &b,
                    origin: e * dist + shift,
                    rot: *rot.to_rotation_matrix().matrix(),
                };
                // the deepest point of A in B along e (best of three converged starts)
                let deepest = |ro: &Role, e: &Vector3<f64>| {
                    let u0 = ro.me.rot.transpose() * e;
                    let mut d = deepest_point_with(ro, u0, 0.05, 40, false);
                    for s in [0.6, -0.6] {
                        let t = Vector3::new(s, 0.3, -0.2).cross(e).normalize();
                        let u = (u0 + 0.3 * (ro.me.rot.transpose() * t)).normalize();
                        let r = deepest_point_with(ro, u, 0.05, 40, false);
                        if r.0 > d.0 {
                            d = r;
                        }
                    }
                    d
                };
                let (mut lo, mut hi) = (0.0, ra + rb);
                for _ in 0..30 {
                    let mid = 0.5 * (lo + hi);
                    let sb = side_b(mid, &rot, Vector3::zeros());
                    if deepest(&Role::new(&sa, &sb), &e).0 > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let dist = lo - (0.003 + 0.027 * rnd()) * ra.min(rb);
                let sb0 = side_b(dist, &rot, Vector3::zeros());
                let starts = [
                    deepest(&Role::new(&sa, &sb0), &e),
                    deepest(&Role::new(&sb0, &sa), &-e),
                ];
                let ang_m = 1e-4 * 30f64.powf(rnd());
                let w = Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize() * ang_m;
                let moved = UnitQuaternion::from_scaled_axis(w) * rot;
                let shift = Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * (ang_m * ra);
                let sb = side_b(dist, &moved, shift);
                let h = (2.0 * ang_m).clamp(1e-5, 0.05);
                for (k, ro) in [Role::new(&sa, &sb), Role::new(&sb, &sa)]
                    .iter()
                    .enumerate()
                {
                    // (B's search along −e may miss its overlap: no tracked maximum then)
                    if starts[k].0 <= 0.0 {
                        continue;
                    }
                    let u0 = starts[k].1;
                    // converged: Newton steps on 1e-5 stencils until one is ≤ 1e-10 rad (at
                    // most 30), evaluated where it ends
                    let exact = TrackSearch {
                        s_acc: 1e-10,
                        model: false,
                        ..TRACK_SEARCH
                    };
                    let conv = deepest_tracked_with(ro, u0, h, 30, &exact);
                    assert!(conv.0 > 0.0, "degree {deg}: depth {}", conv.0);
                    // and the detection's search, to its own reproducibility
                    // a maximum that moved farther than the motion's stencil is out of the
                    // tracked search's reach (as of the detection's 3 iterations)
                    if ang(&u0, &conv.1) > h {
                        far += 1;
                        continue;
                    }
                    let old = deepest_point_with(ro, u0, h, 40, false);
                    w_old = w_old.max(ang(&old.1, &conv.1));
                    n += 1;
                    let r = (conv.2 - ro.me.origin).norm();
                    let tol = 1e-12 * conv.0 + 8.0 * f64::EPSILON * r;
                    let ok = |t: &Deep| {
                        (t.0 - conv.0).abs() <= tol
                            && ang(&t.1, &conv.1) <= 3e-9
                            && (t.3 - conv.3).norm() <= 1e-8
                    };
                    let b0 = BATCHES.with(|c| c.get());
                    let t = deepest_tracked(ro, u0, h, 3);
                    batches += BATCHES.with(|c| c.get()) - b0;
                    w_depth = w_depth.max((t.0 - conv.0).abs() / tol);
                    w_dir = w_dir.max(ang(&t.1, &conv.1));
                    w_n = w_n.max((t.3 - conv.3).norm());
                    assert!(
                        ok(&t),
                        "degree {deg} role {k}: {t:?} vs converged {conv:?} from {:?}",
                        starts[k]
                    );
                    // teeth: one stencil fewer; the search ending on its first fit
                    fewer += usize::from(!ok(&deepest_tracked_with(ro, u0, h, 1, &TRACK_SEARCH)));
                    let p1 = TrackSearch {
                        s_acc: 1.0,
                        h_acc: 1.0,
                        ..TRACK_SEARCH
                    };
                    first += usize::from(!ok(&deepest_tracked_with(ro, u0, h, 3, &p1)));
                }
            }
            eprintln!(
                "degree {deg}: {n} searches ({far} maxima moved out of reach), worst direction {w_dir:.2e} rad (the detection's \
                 converged search {w_old:.2e}), normal {w_n:.2e}, depth {w_depth:.2e} × the \
                 tolerance, {:.2} batches per search; one stencil fewer fails {fewer}, ending \
                 on the first fit fails {first}",
                batches as f64 / n as f64
            );
            assert!(n >= 60, "{n} searches");
            assert!(w_old <= 1e-6, "the detection's search {w_old:e} rad away");
            assert!(
                fewer * 2 >= n,
                "one stencil fewer fails only {fewer} of {n}"
            );
            assert!(
                first * 2 >= n,
                "ending on the first fit fails only {first} of {n}"
            );
        }
    }
}
