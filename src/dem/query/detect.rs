//! Hierarchical detection: sides and roles of a pair, the cap and second-order tests down the
//! levels, the kept nodes, refinement of unresolved top-level cells, asperities.

use super::*;
use crate::dem::nodes::NodeSet;

/// A body seen from the pair: its SH frame in the world and the map into the other's SH frame.
pub(super) struct Side<'s> {
    pub(super) shape: &'s RigidShape,
    pub(super) origin: Vector3<f64>,
    /// SH → world.
    pub(super) rot: Matrix3<f64>,
}

/// Role "me against other": my SH frame → the other's SH frame.
pub(super) struct Role<'s> {
    pub(super) me: &'s Side<'s>,
    pub(super) other: &'s Side<'s>,
    pub(super) rot: Matrix3<f64>,
    pub(super) shift: Vector3<f64>,
}

impl<'s> Role<'s> {
    pub(super) fn new(me: &'s Side<'s>, other: &'s Side<'s>) -> Self {
        let rt = other.rot.transpose();
        Role {
            me,
            other,
            rot: rt * me.rot,
            shift: rt * (me.origin - other.origin),
        }
    }

    #[inline]
    pub(super) fn to_other(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rot * p + self.shift
    }
}

/// r, |∇r| and the outward normal of `ev` at the directions of `qs` (other SH frame).
pub(super) fn eval_other(
    ev: &PointEvaluator,
    qs: &[Vector3<f64>],
    out: &mut [(f64, f64, Vector3<f64>)],
) {
    surface_batch(
        ev,
        qs.len(),
        |i| qs[i].into(),
        |i, r, _, n, gn| {
            out[i] = (r, gn, Vector3::from(n));
        },
    );
}

/// Outcome of testing a candidate against the other's level.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Verdict {
    /// The ball is proven outside.
    Clear,
    /// The surface point is inside (top level only): depth along the other's normal, normal.
    Inside(f64, Vector3<f64>),
    /// Neither: the bound of the radial penetration that can hide in the cell.
    Unresolved(f64),
}

/// Global bounds of the two top levels for the second-order cell test.
#[derive(Clone, Copy)]
pub(super) struct TopBounds {
    /// Σ n‖r_n‖∞ (bound of |∇_S r|) and Σ n²‖r_n‖∞ (of |d²r/dt²| along great circles), mine.
    pub(super) l_me: f64,
    pub(super) s2_me: f64,
    /// The same for the other body.
    pub(super) l_o: f64,
    pub(super) s2_o: f64,
}

impl TopBounds {
    pub(super) fn of(me: &RigidShape, other: &RigidShape) -> Self {
        TopBounds {
            l_me: me.top().lipschitz,
            s2_me: me.top().bounds.second,
            l_o: other.top().lipschitz,
            s2_o: other.top().bounds.second,
        }
    }
}

/// Second-order bound of the radial penetration F(v) = r_o(q̂) − |q|, q = my surface point
/// x(v) = r(v)·v in the other's SH frame, over my cell (directions v within δ of u):
/// F(v) ≤ F(u) + δ|∇F(u)| + ½δ²M (Taylor along great circles from u). ∇F(u) = J(u)ᵀ∇G,
/// G(q) = r_o(q̂) − |q|, ∇G = ∇_S r_o/|q| − q̂, J(u)e = r e + (∇_S r·e) u; M bounds |F''|:
/// |x'| ≤ sqrt(r_max² + L²), |x''| ≤ S2 + 2L + r_max, ‖∇²G‖ ≤ (S2_o + 2L_o)/|q|² + 1/|q|,
/// |∇G| ≤ 1 + L_o/|q|, with |q| ≥ d − ρ over the cell (ρ: the ball of [`crate::dem::nodes::cell_ball`]).
/// `f0` = F(u), `d` = |q(u)|, `w` = q̂(u), `(r_o, gn_o, n_o)` the other's surface at w.
/// Returns (the bound, its first-order part F(u) + δ|∇F(u)|).
#[allow(clippy::too_many_arguments)]
#[inline]
pub(super) fn second_order_bound(
    ro: &Role,
    c: &Cand,
    tb: &TopBounds,
    f0: f64,
    d: f64,
    w: &Vector3<f64>,
    r_o: f64,
    gn_o: f64,
    n_o: &Vector3<f64>,
) -> (f64, f64) {
    let dmin = d - c.rho;
    // the other's tangential gradient from its normal: n ∝ r q̂ − ∇_S r
    let g_o = w * r_o - n_o * (r_o * r_o + gn_o * gn_o).sqrt();
    let grad_g = g_o / d - w;
    let gam = ro.rot.transpose() * grad_g;
    let u = c.point / c.r;
    let ug = u.dot(&gam);
    let grad_f = (gam - u * ug) * c.r + c.grad * ug;
    let first = f0 + linear_reach(c, &u, &grad_f).min(c.delta * grad_f.norm());
    if dmin <= 0.0 {
        return (f64::INFINITY, first);
    }
    let rmax = c.r + c.delta * tb.l_me;
    let x1sq = rmax * rmax + tb.l_me * tb.l_me;
    let x2 = tb.s2_me + 2.0 * tb.l_me + rmax;
    let h = (tb.s2_o + 2.0 * tb.l_o) / (dmin * dmin) + 1.0 / dmin;
    let m = h * x1sq + (1.0 + tb.l_o / dmin) * x2;
    let dl = c.delta;
    (first + 0.5 * dl * dl * m, first)
}

/// Max over a (θ, φ) cell of the linear term ∇F·(v − u), to first order in the cell size:
/// |∂F/∂θ|·Δθ/2 + |∇F·φ̂|·max sin θ·Δφ/2 (a cap: its angular radius × |∇F|). The cell's
/// quantities come with the candidate ([`Cand::sin_max`], half-widths, δ): no trigonometry.
#[inline]
pub(super) fn linear_reach(c: &Cand, u: &Vector3<f64>, grad: &Vector3<f64>) -> f64 {
    if c.cell.is_cap() {
        return c.delta * grad.norm();
    }
    let rxy = crate::dem::nodes::hypot_fast(u.x, u.y);
    if rxy < 1e-12 {
        return c.delta * grad.norm();
    }
    let (cp, sp) = (u.x / rxy, u.y / rxy);
    let th = Vector3::new(u.z * cp, u.z * sp, -rxy);
    let ph = Vector3::new(-sp, cp, 0.0);
    // (a·0.5)·b = a·(0.5·b) exactly (a power of two): the same f64 as the Δθ/2 form
    grad.dot(&th).abs() * c.half_theta + grad.dot(&ph).abs() * c.sin_max * c.half_phi
}

/// Tests a batch of candidates of role `ro` against the other's level `lvl`; `top`: also the
/// inside test of the surface point (the ball centre at the top level) and the second-order
/// cell bound.
pub(super) fn test_batch(
    ro: &Role,
    lvl: &Level,
    cands: &[Cand],
    top: Option<(&TopBounds, bool)>,
    mut f: impl FnMut(&Cand, Verdict),
) {
    let mut qs = [Vector3::zeros(); 8];
    let mut out = [(0.0, 0.0, Vector3::zeros()); 8];
    for chunk in cands.chunks(8) {
        for (k, c) in chunk.iter().enumerate() {
            qs[k] = ro.to_other(&c.centre);
        }
        eval_other(&lvl.evaluator, &qs[..chunk.len()], &mut out[..chunk.len()]);
        for (k, c) in chunk.iter().enumerate() {
            let q = qs[k];
            let d = q.norm();
            let (r, gn, n) = out[k];
            if top.is_some() && d < r {
                let w = q / d;
                f(c, Verdict::Inside((r - d) * w.dot(&n).max(0.0), n));
                continue;
            }
            let slack = 1e-12 * (r + d);
            // the ball test: bound of r_o − |y| over the ball
            let mut hidden = if d > c.rho {
                let alpha = (c.rho / d).min(1.0).asin();
                let bound = r + alpha * gn + 0.5 * alpha * alpha * lvl.bounds.second;
                bound - (d - c.rho) + slack
            } else {
                f64::INFINITY
            };
            let mut estimate = f64::INFINITY;
            if let Some((tb, _)) = top {
                let w = q / d;
                let (p2, first) = second_order_bound(ro, c, tb, r - d, d, &w, r, gn, &n);
                hidden = hidden.min(p2 + slack);
                estimate = first;
            }
            let certified = top.is_none_or(|(_, cert)| cert);
            if hidden < 0.0 {
                f(c, Verdict::Clear);
            } else if certified {
                f(c, Verdict::Unresolved(hidden));
            } else if estimate < 0.0 {
                f(c, Verdict::Clear);
            } else {
                f(c, Verdict::Unresolved(estimate));
            }
        }
    }
}

pub(super) fn cand_of(n: &Node) -> Cand {
    let u = Vector3::from(n.dir);
    let normal = Vector3::from(n.normal);
    // n ∝ r u − ∇_S r, |r u − ∇_S r| = sqrt(r² + |∇_S r|²)
    let grad = u * n.radius - normal * (n.radius * n.radius + n.grad_norm * n.grad_norm).sqrt();
    Cand {
        cell: n.cell,
        centre: Vector3::from(n.ball_centre),
        rho: n.ball_radius,
        point: Vector3::from(n.point),
        normal,
        area: n.area,
        r: n.radius,
        grad,
        delta: n.delta,
        sin_max: n.sin_max,
        half_theta: 0.5 * (n.cell.theta[1] - n.cell.theta[0]),
        half_phi: 0.5 * (n.cell.phi[1] - n.cell.phi[0]),
    }
}

/// Candidates for sub-cells of the top level of `shape` (evaluates the surface there, eight
/// at a time).
pub(super) fn sub_cands(shape: &RigidShape, cells: &[Cell], out: &mut Vec<Cand>) {
    let top = shape.top();
    make_nodes(&top.evaluator, cells, top.bounds, Some(&top.map), |_, n| {
        out.push(cand_of(&n))
    });
}

/// Whether the ball (centre `q` in the other's SH frame, radius `rho`) is proven outside the
/// level whose map is `map`: |q| − ρ exceeds the map's maximum of r over the cone of
/// directions the ball subtends from the other's origin. No evaluation.
#[inline]
pub(super) fn cap_clear(map: &RadialMap, q: &Vector3<f64>, rho: f64) -> bool {
    let d = q.norm();
    if d <= rho {
        return false;
    }
    if d - rho > map.max() * (1.0 + 1e-12) {
        return true;
    }
    d - rho > map.max_over_cap_sin_len(&[q.x, q.y, q.z], d, rho / d) * (1.0 + 1e-12)
}

/// [`cap_clear`] of the balls of `set` (`(tag, j)`: node `j`, read from the compact
/// [`NodeSet::balls`]; centre in my SH frame, radius the ball radius + `margin`) against `map`,
/// eight at a time: every table index first, then the loads (independent cache misses
/// overlap). `f(tag, &set.nodes[j])` for each ball NOT cleared, in order; the verdicts are
/// [`cap_clear`]'s, bit for bit.
#[inline]
pub(super) fn for_each_uncleared<'n>(
    ro: &Role,
    map: &RadialMap,
    margin: f64,
    set: &'n NodeSet,
    items: impl Iterator<Item = (u32, u32)>,
    mut f: impl FnMut(u32, &'n Node),
) {
    let reach = map.max() * (1.0 + 1e-12);
    let balls = set.balls();
    let nodes = &set.nodes;
    let mut buf = [(0u32, 0u32); 8];
    let mut len = 0;
    let mut flush = |buf: &[(u32, u32)]| {
        // NONE: cleared or refused without a load; GLOBAL: the global bound (fails here)
        const NONE: usize = usize::MAX;
        let mut slot = [NONE; 8];
        let mut gap = [0.0; 8];
        let mut clear = [false; 8];
        for (k, &(_, j)) in buf.iter().enumerate() {
            let b = &balls[j as usize];
            let q = ro.to_other(&Vector3::from(b.centre));
            let rho = b.radius + margin;
            let d = q.norm();
            if d <= rho {
                continue;
            }
            gap[k] = d - rho;
            if gap[k] > reach {
                clear[k] = true;
                continue;
            }
            if let Some(i) = map.cap_slot(&[q.x, q.y, q.z], d, rho / d) {
                slot[k] = i;
            }
        }
        for (k, &(tag, j)) in buf.iter().enumerate() {
            if slot[k] != NONE {
                clear[k] = gap[k] > map.cap_at(slot[k]) * (1.0 + 1e-12);
            }
            if !clear[k] {
                f(tag, &nodes[j as usize]);
            }
        }
    };
    for item in items {
        buf[len] = item;
        len += 1;
        if len == 8 {
            flush(&buf);
            len = 0;
        }
    }
    if len > 0 {
        flush(&buf[..len]);
    }
}

/// Level indices used at each stage for a shape with `n_stages` stages (degree-0 levels are
/// replaced by the bounding sphere).
pub(super) fn stage_levels(shape: &RigidShape) -> impl Iterator<Item = usize> + '_ {
    let l = shape.levels();
    (0..l.len()).filter(move |&j| l[j].degree > 0 || j + 1 == l.len())
}

pub(super) fn level_at_stage(shape: &RigidShape, stage: usize, n_stages: usize) -> usize {
    let v: [usize; 16] = {
        let mut v = [0usize; 16];
        for (i, j) in stage_levels(shape).take(16).enumerate() {
            v[i] = j;
        }
        v
    };
    let len = stage_levels(shape).count().min(16);
    let off = n_stages - len;
    v[stage.saturating_sub(off).min(len - 1)]
}

/// Counters of one detection.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct DetectStats {
    pub(super) nodes_tested: u64,
    pub(super) asperities_tested: u64,
    pub(super) unresolved: u64,
    pub(super) hidden: f64,
    pub(super) deepest_stage: u32,
}

/// Detection: fills `scratch.asperities`.
pub(super) fn detect(
    sa: &Side,
    sb: &Side,
    opts: &DetectOptions,
    link: f64,
    scratch: &mut ContactScratch,
    warm: Option<&[Vec<u32>; 2]>,
) -> DetectStats {
    scratch.asperities.clear();
    let mut st = DetectStats {
        deepest_stage: 1,
        ..Default::default()
    };
    let n_stages = if opts.brute_force || warm.is_some() {
        1
    } else {
        stage_levels(sa.shape)
            .count()
            .max(stage_levels(sb.shape).count())
    };
    let eps = opts.gap_tolerance * sa.shape.outer_radius().max(sb.shape.outer_radius());
    let ra = Role::new(sa, sb);
    let rb = Role::new(sb, sa);
    for (ri, ro) in [&ra, &rb].into_iter().enumerate() {
        let me = ro.me.shape;
        let other = ro.other.shape;
        let tb = TopBounds::of(me, other);
        let mut prev_level: Option<usize> = None;
        scratch.keep[ri].clear();
        for stage in 0..n_stages {
            let (lm, lo) = if opts.brute_force || warm.is_some() {
                (me.levels().len() - 1, other.levels().len() - 1)
            } else {
                (
                    level_at_stage(me, stage, n_stages),
                    level_at_stage(other, stage, n_stages),
                )
            };
            let my_level = &me.levels()[lm];
            let lvl_other = &other.levels()[lo];
            let omap = &lvl_other.map;
            let top = stage + 1 == n_stages;
            // candidates
            scratch.cand.clear();
            match prev_level {
                None if warm.is_some() => {
                    let set = &my_level.nodes;
                    let items = warm.expect("warm")[ri].iter().map(|&j| (j, j));
                    let cand = &mut scratch.cand;
                    for_each_uncleared(ro, omap, 0.0, set, items, |_, n| cand.push(cand_of(n)));
                }
                None => {
                    // the lens: nodes whose ball reaches the other's bounding sphere
                    let set = &my_level.nodes;
                    let items = (0..set.len() as u32).map(|j| (0, j));
                    let cand = &mut scratch.cand;
                    for_each_uncleared(ro, omap, 0.0, set, items, |_, n| cand.push(cand_of(n)));
                }
                Some(p) if p == lm => {
                    std::mem::swap(&mut scratch.cand, &mut scratch.keep[ri]);
                }
                Some(_) => {
                    let ep = scratch.next_epoch(my_level.nodes.len());
                    let keep = std::mem::take(&mut scratch.keep[ri]);
                    for k in &keep {
                        my_level.nodes.for_each_meeting(&k.cell, |j| {
                            if scratch.stamps[j] != ep {
                                scratch.stamps[j] = ep;
                                let b = &my_level.nodes.balls()[j];
                                let q = ro.to_other(&Vector3::from(b.centre));
                                if !cap_clear(omap, &q, b.radius) {
                                    scratch.cand.push(cand_of(&my_level.nodes.nodes[j]));
                                }
                            }
                        });
                    }
                    scratch.keep[ri] = keep;
                }
            }
            st.nodes_tested += scratch.cand.len() as u64;
            if top {
                st.asperities_tested += scratch.cand.len() as u64;
            }
            scratch.keep[ri].clear();
            let cands = std::mem::take(&mut scratch.cand);
            scratch.refine.clear();
            {
                let keep = &mut scratch.keep[ri];
                let refine = &mut scratch.refine;
                let asp = &mut scratch.asperities;
                test_batch(
                    ro,
                    lvl_other,
                    &cands,
                    top.then_some((&tb, opts.certified_top)),
                    |c, v| match v {
                        Verdict::Clear => {}
                        Verdict::Unresolved(h) => {
                            if top {
                                refine.push((*c, h))
                            } else {
                                keep.push(*c)
                            }
                        }
                        Verdict::Inside(depth, n_other) => {
                            asp.push(asperity(ro, ri as u8, c, depth, &n_other));
                        }
                    },
                );
            }
            scratch.cand = cands;
            if top {
                refine_top(
                    ro, ri as u8, lvl_other, &tb, opts, link, eps, scratch, &mut st,
                );
            }
            st.deepest_stage = st.deepest_stage.max(stage as u32 + 1);
            if scratch.keep[ri].is_empty() && !top {
                break;
            }
            prev_level = Some(lm);
        }
    }
    st
}

/// The top-level nodes of each role whose ball inflated by `margin` is not proven outside the
/// other's top level ([`DetectionCache::kept`]).
pub(super) fn kept_nodes(sa: &Side, sb: &Side, margin: f64) -> [Vec<u32>; 2] {
    let ra = Role::new(sa, sb);
    let rb = Role::new(sb, sa);
    let mut out = [Vec::new(), Vec::new()];
    for (ri, ro) in [&ra, &rb].into_iter().enumerate() {
        let omap = &ro.other.shape.top().map;
        let set = &ro.me.shape.top().nodes;
        let items = (0..set.len() as u32).map(|j| (j, j));
        let o = &mut out[ri];
        for_each_uncleared(ro, omap, margin, set, items, |j, _| o.push(j));
    }
    out
}

/// Splits the unresolved top-level cells in `scratch.refine` until each is cleared, shows an
/// asperity, or can hide at most `eps` of radial penetration; cells within `link` of an
/// asperity already found are left to its patch.
#[allow(clippy::too_many_arguments)]
pub(super) fn refine_top(
    ro: &Role,
    role: u8,
    lvl_other: &Level,
    tb: &TopBounds,
    opts: &DetectOptions,
    link: f64,
    eps: f64,
    scratch: &mut ContactScratch,
    st: &mut DetectStats,
) {
    let me = ro.me.shape;
    let mut budget = opts.refine_budget as u64;
    let l2 = link * link;
    for depth in 0..=opts.max_refine {
        let asp = &scratch.asperities;
        let last = depth == opts.max_refine;
        let mut stop_hidden = 0.0f64;
        scratch.refine.retain(|(c, h)| {
            if *h <= eps {
                stop_hidden = stop_hidden.max(*h);
                return false;
            }
            let x = ro.me.origin + ro.me.rot * c.point;
            asp.iter().all(|a| (a.world - x).norm_squared() > l2)
        });
        st.hidden = st.hidden.max(stop_hidden);
        if scratch.refine.is_empty() {
            return;
        }
        if last || budget < 4 * scratch.refine.len() as u64 {
            st.unresolved += scratch.refine.len() as u64;
            for (_, h) in &scratch.refine {
                st.hidden = st.hidden.max(*h);
            }
            scratch.refine.clear();
            return;
        }
        let mut cells = std::mem::take(&mut scratch.cells);
        cells.clear();
        for (c, _) in &scratch.refine {
            cells.extend_from_slice(&c.cell.quarters());
        }
        let mut sub = std::mem::take(&mut scratch.next);
        sub.clear();
        sub_cands(me, &cells, &mut sub);
        sub.retain(|c| !cap_clear(&lvl_other.map, &ro.to_other(&c.centre), c.rho));
        budget -= sub.len() as u64;
        st.asperities_tested += sub.len() as u64;
        scratch.refine_next.clear();
        {
            let rn = &mut scratch.refine_next;
            let asp = &mut scratch.asperities;
            test_batch(
                ro,
                lvl_other,
                &sub,
                Some((tb, opts.certified_top)),
                |c, v| match v {
                    Verdict::Clear => {}
                    Verdict::Unresolved(h) => rn.push((*c, h)),
                    Verdict::Inside(depth, n_other) => {
                        asp.push(asperity(ro, role, c, depth, &n_other));
                    }
                },
            );
        }
        scratch.next = sub;
        scratch.cells = cells;
        std::mem::swap(&mut scratch.refine, &mut scratch.refine_next);
    }
}

pub(super) fn asperity(
    ro: &Role,
    role: u8,
    c: &Cand,
    depth: f64,
    n_other: &Vector3<f64>,
) -> Asperity {
    let me = ro.me;
    Asperity {
        role,
        world: me.origin + me.rot * c.point,
        normal: me.rot * c.normal,
        other_normal: ro.other.rot * n_other,
        area: c.area,
        depth,
        dir: c.point.normalize(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::rigid_shape::RigidShapeOptions;
    use crate::shape::Particle;
    use nalgebra::UnitQuaternion;

    /// Every level's compact ball array is its nodes' balls, same order, same bits, 32 bytes
    /// each on a 32-byte boundary (one cache line per ball).
    #[test]
    fn node_balls_are_the_nodes_balls() {
        let p = Particle::read("data/samples/sample-00001.json").unwrap();
        let p = p.truncated(6).unwrap();
        let shape = RigidShape::plan(&p, &RigidShapeOptions::default()).unwrap();
        assert_eq!(std::mem::size_of::<crate::dem::nodes::Ball>(), 32);
        assert_eq!(std::mem::align_of::<crate::dem::nodes::Ball>(), 32);
        let mut total = 0;
        for level in shape.levels() {
            let set = &level.nodes;
            assert_eq!(set.balls().len(), set.nodes.len());
            for (b, n) in set.balls().iter().zip(&set.nodes) {
                for i in 0..3 {
                    assert_eq!(b.centre[i].to_bits(), n.ball_centre[i].to_bits());
                }
                assert_eq!(b.radius.to_bits(), n.ball_radius.to_bits());
            }
            total += set.len();
        }
        assert!(total > 100, "{total} nodes");
    }

    /// The batched cap tests give `cap_clear`'s verdict for every node, in order, at poses from
    /// overlapping to apart, with and without a margin (also partial last batches).
    #[test]
    fn batched_cap_tests_are_cap_clear() {
        let p = Particle::read("data/samples/sample-00001.json").unwrap();
        let p = p.truncated(6).unwrap();
        let shape = RigidShape::plan(&p, &RigidShapeOptions::default()).unwrap();
        let r = shape.outer_radius();
        let a = Side {
            shape: &shape,
            origin: Vector3::zeros(),
            rot: Matrix3::identity(),
        };
        let nodes = &shape.top().nodes.nodes;
        let (mut cleared, mut kept) = (0, 0);
        for (i, dist) in [0.5, 1.2, 1.6, 1.9, 2.05, 2.5].into_iter().enumerate() {
            let axis = Vector3::new(0.3, -0.5 + 0.2 * i as f64, 0.8).normalize();
            let rot = UnitQuaternion::from_scaled_axis(axis * (0.7 * i as f64));
            let b = Side {
                shape: &shape,
                origin: Vector3::new(dist * r, 0.1 * r * i as f64, -0.05 * r),
                rot: *rot.to_rotation_matrix().matrix(),
            };
            for ro in [Role::new(&a, &b), Role::new(&b, &a)] {
                let omap = &ro.other.shape.top().map;
                for margin in [0.0, 1e-3 * r, 3e-2 * r] {
                    for take in [nodes.len(), 13] {
                        let mut got = Vec::new();
                        let set = &shape.top().nodes;
                        let items = (0..set.len() as u32).map(|j| (j, j)).take(take);
                        for_each_uncleared(&ro, omap, margin, set, items, |j, _| got.push(j));
                        let want: Vec<u32> = (0u32..)
                            .zip(nodes)
                            .take(take)
                            .filter(|(_, n)| {
                                let q = ro.to_other(&Vector3::from(n.ball_centre));
                                !cap_clear(omap, &q, n.ball_radius + margin)
                            })
                            .map(|(j, _)| j)
                            .collect();
                        assert_eq!(got, want, "distance {dist}, margin {margin}");
                        kept += want.len();
                        cleared += take - want.len();
                    }
                }
            }
        }
        // both verdicts occur
        assert!(
            kept > 100 && cleared > 100,
            "{kept} kept, {cleared} cleared"
        );
    }
}
