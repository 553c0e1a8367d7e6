//! Tracking windows between detections: motion bounds, watched nodes and their allowances,
//! the geometry of a tracked call, opening and renewing a window.

use super::*;

/// Largest displacement of a point of A's (B's) bounding sphere (radius `ra`, `rb` about its
/// SH origin) seen in B's (A's) SH frame between the map A → B (`r0`, `s0`) and (`rot`,
/// `shift`) ([`op_norm_bound`] of the change of the rotation).
pub(super) fn map_motion(
    r0: &[[f64; 3]; 3],
    s0: &[f64; 3],
    rot: &Matrix3<f64>,
    shift: &Vector3<f64>,
    ra: f64,
    rb: f64,
) -> f64 {
    let r0 = Matrix3::from_fn(|i, j| r0[i][j]);
    let s0 = Vector3::from(*s0);
    // ‖Mᵀ‖₂ = ‖M‖₂
    let dr = op_norm_bound(&(rot - r0));
    let m_a = dr * ra + (shift - s0).norm();
    let m_b = dr * rb + (rot.transpose() * shift - r0.transpose() * s0).norm();
    m_a.max(m_b)
}

/// One map A → B (rotation rows, shift), as stored in the caches.
pub type MapArrays = ([[f64; 3]; 3], [f64; 3]);

/// Slots of [`NodePoses`]: a re-certification that tests nodes when all are taken reuses the
/// oldest, and the nodes last tested there move onto the present pose (their allowance reduced
/// by their motion since, rule (o)).
pub const POSE_SLOTS: usize = 8;

/// The poses at which a window's watched nodes were last tested (rule (o), docs/contact.md).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct NodePoses {
    /// Maps A → B of the test poses, at most [`POSE_SLOTS`].
    pub maps: Vec<MapArrays>,
    /// Per watched node (nodes of A, of B, in [`TrackCache::watch`]'s order), its slot in `maps`.
    pub slot: [Vec<u8>; 2],
    /// The slot the next test pose takes once `maps` is full.
    pub next: u8,
}

impl NodePoses {
    /// Every allowance counting from the one pose `map` (restart files without `poses`).
    pub(super) fn at(map: MapArrays, counts: [usize; 2]) -> Self {
        NodePoses {
            maps: vec![map],
            slot: counts.map(|n| vec![0; n]),
            next: 0,
        }
    }
}

/// Role `ri`'s map (0: A → B, 1: B → A) from the map A → B (`rot`, `shift`).
pub(super) fn role_map(
    ri: usize,
    rot: &Matrix3<f64>,
    shift: &Vector3<f64>,
) -> (Matrix3<f64>, Vector3<f64>) {
    if ri == 0 {
        (*rot, *shift)
    } else {
        let rt = rot.transpose();
        (rt, -(rt * shift))
    }
}

/// The change of role `ri`'s map from the stored map A → B `from` to (`rot`, `shift`): ΔQ, Δu,
/// [`op_norm_bound`] of ΔQ and the scale |u₀| + |u₁| of the rounding slack ([`ball_motion`]).
pub(super) fn map_change(
    ri: usize,
    from: &MapArrays,
    rot: &Matrix3<f64>,
    shift: &Vector3<f64>,
) -> (Matrix3<f64>, Vector3<f64>, f64, f64) {
    let r0 = Matrix3::from_fn(|i, j| from.0[i][j]);
    let (q0, u0) = role_map(ri, &r0, &Vector3::from(from.1));
    let (q1, u1) = role_map(ri, rot, shift);
    let dq = q1 - q0;
    (dq, u1 - u0, op_norm_bound(&dq), u0.norm() + u1.norm())
}

/// Rule (o): the largest displacement, seen in the other's SH frame, of a point of the ball
/// (`c`, `rho`) of my SH frame under the change (ΔQ, Δu) of my map x ↦ Qx + u:
/// |ΔQ·c + Δu| + ‖ΔQ‖₂·ρ (`dr` ≥ ‖ΔQ‖₂), plus 1e-12 × the size of the terms for rounding.
#[inline]
pub(super) fn ball_motion(
    change: &(Matrix3<f64>, Vector3<f64>, f64, f64),
    c: &Vector3<f64>,
    rho: f64,
) -> f64 {
    let (dq, du, dr, scale) = change;
    (dq * c + du).norm() + dr * rho + 1e-12 * (c.norm() + rho + scale)
}

/// Per watched node `watch` of role `ri`, its allowance left at the map A → B (`rot`,
/// `shift`): its allowance `allow` from the pose of its slot in `maps` less its
/// [`ball_motion`] since (rule (o)); −∞ for all when `allow` or `slots` do not match `watch`.
/// Into `out`.
#[allow(clippy::too_many_arguments)]
pub(super) fn allowance_left(
    nodes: &[Node],
    watch: &[u32],
    allow: &[f64],
    slots: &[u8],
    maps: &[MapArrays],
    ri: usize,
    rot: &Matrix3<f64>,
    shift: &Vector3<f64>,
    out: &mut Vec<f64>,
) {
    out.clear();
    if allow.len() != watch.len() || slots.len() != watch.len() || maps.is_empty() {
        out.resize(watch.len(), f64::NEG_INFINITY);
        return;
    }
    let mut change = [(Matrix3::zeros(), Vector3::zeros(), 0.0, 0.0); POSE_SLOTS];
    for (k, m) in maps.iter().enumerate().take(POSE_SLOTS) {
        change[k] = map_change(ri, m, rot, shift);
    }
    out.extend(watch.iter().zip(allow).zip(slots).map(|((&j, &a), &k)| {
        let n = &nodes[j as usize];
        match change.get(k as usize) {
            Some(ch) if (k as usize) < maps.len() => {
                a - ball_motion(ch, &Vector3::from(n.ball_centre), n.ball_radius)
            }
            _ => f64::NEG_INFINITY,
        }
    }));
}

/// A ball (centre in role `ri`'s SH frame, radius) holding the balls of the nodes `watch`
/// (radius −1: none).
pub(super) fn reach_of(nodes: &[Node], watch: &[u32]) -> [f64; 4] {
    if watch.is_empty() {
        return [0.0, 0.0, 0.0, -1.0];
    }
    let (mut lo, mut hi) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for &j in watch {
        let c = Vector3::from(nodes[j as usize].ball_centre);
        lo = lo.inf(&c);
        hi = hi.sup(&c);
    }
    let w = 0.5 * (lo + hi);
    let r = watch.iter().fold(0.0f64, |m, &j| {
        let n = &nodes[j as usize];
        m.max((Vector3::from(n.ball_centre) - w).norm() + n.ball_radius)
    });
    [w.x, w.y, w.z, r * (1.0 + 1e-12)]
}

/// The window's trigger: the largest displacement of a point of a watched node's ball since
/// the window's pose ([`TrackCache::rotation`]) at the map A → B (`rot`, `shift`), by
/// [`ball_motion`] of each role's [`TrackCache::reach`] (without it, [`map_motion`] with the
/// bounding-sphere radii `ra`, `rb`).
pub(super) fn watch_motion(
    t: &TrackCache,
    rot: &Matrix3<f64>,
    shift: &Vector3<f64>,
    ra: f64,
    rb: f64,
) -> f64 {
    let Some(reach) = t.reach else {
        return map_motion(&t.rotation, &t.shift, rot, shift, ra, rb);
    };
    let from = (t.rotation, t.shift);
    (0..2)
        .filter(|&ri| reach[ri][3] >= 0.0)
        .map(|ri| {
            let w = Vector3::new(reach[ri][0], reach[ri][1], reach[ri][2]);
            ball_motion(&map_change(ri, &from, rot, shift), &w, reach[ri][3])
        })
        .fold(0.0, f64::max)
}

pub(super) fn map_arrays(rot: &Matrix3<f64>, shift: &Vector3<f64>) -> ([[f64; 3]; 3], [f64; 3]) {
    (
        [0, 1, 2].map(|i| [0, 1, 2].map(|j| rot[(i, j)])),
        [shift.x, shift.y, shift.z],
    )
}

/// One patch followed by [`TrackCache`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackedPatch {
    /// The refined local maxima of the depth (SH directions), role A then role B.
    pub maxima: [Vec<[f64; 3]>; 2],
    /// Whether each role's deepest depth was positive when the window opened.
    pub positive: [bool; 2],
    /// Asperity counts, mean area and asperity volume estimate at the window's start (kept
    /// for the patch result; the law does not use them except through the volume law, for
    /// which no window is opened).
    pub count: [u32; 2],
    /// See [`Self::count`].
    pub area: f64,
    /// See [`Self::count`].
    pub volume: f64,
}

/// A tracking window (`DetectOptions::track_steps`): the patches of a detection followed by
/// Newton steps from their last deepest points instead of a new detection.
///
/// Opened after a detection that left a [`DetectionCache`], with the largest motion
/// allowance μ ≤ `track_margin`·d_p under which every kept top-level node farther than the
/// patch link from the patch asperities stays cleared: by the certified ball test with the
/// ball inflated by μ, or by the top-level bound b (second-order bound, or the first-order
/// estimate unless `certified_top`) with b + 2Λμ < 0, Λ = 1 + (|∇r_o| + β S2_o)/(|q| − μ)
/// (β = asin(μ/(|q| − ρ))) the Lipschitz constant of the radial penetration F under a
/// displacement μ of the point (F's change, certified; the second Λμ covers the change of
/// the linear term, not bounded). While the motion since the
/// window's start stays ≤ μ (and the [`DetectionCache`] stays valid), no asperity can appear
/// outside the patches' neighbourhoods; each patch's deepest point is the best of its tracked
/// local maxima, each refined from its last position.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackCache {
    /// Map A's SH frame → B's at the window's start.
    pub rotation: [[f64; 3]; 3],
    /// See [`Self::rotation`].
    pub shift: [f64; 3],
    /// The map at the last call (sets the Newton stencil).
    pub last_rotation: [[f64; 3]; 3],
    /// See [`Self::last_rotation`].
    pub last_shift: [f64; 3],
    /// The least allowance left of the watched nodes at [`Self::rotation`] (≤ μ, length units
    /// of the shapes): the window re-certifies when [`watch_motion`] passes it.
    pub margin: f64,
    /// Calls left in the window.
    pub steps_left: u32,
    /// The window's call limit: `track_steps`, doubled (up to [`TRACK_LIMIT_GROWTH`] ×) each
    /// time the detection that ends a window finds the same patches and maxima again
    /// ([`same_patches`]). 0 (earlier restart files): `track_steps`.
    #[serde(default)]
    pub limit: u32,
    /// One entry per patch of [`PairCache::patches`], same order (none: a window of a pair
    /// not in contact).
    pub patches: Vec<TrackedPatch>,
    /// The kept top-level nodes outside the patches' neighbourhoods at the window's detection
    /// (nodes of A, nodes of B): when the motion passes the allowance they are tested again
    /// at the current pose for a new allowance from there. `None` (restart files of earlier
    /// versions): the window closes instead.
    #[serde(default)]
    pub watch: Option<[Vec<u32>; 2]>,
    /// Per watched node, the motion allowance certified for it at the pose of its last test
    /// ([`Self::poses`]); a re-certification tests again only the nodes whose allowance left
    /// ([`allowance_left`]) is below half the cap. `None` (earlier restart files): all are
    /// tested.
    #[serde(default)]
    pub allow: Option<[Vec<f64>; 2]>,
    /// The poses of the watched nodes' last tests (rule (o)). `None` (earlier restart files):
    /// every allowance counts from [`Self::rotation`].
    #[serde(default)]
    pub poses: Option<NodePoses>,
    /// Per role, a ball holding its watched nodes' balls ([`reach_of`]) for the window's
    /// trigger ([`watch_motion`]). `None` (earlier restart files): the bounding spheres.
    #[serde(default)]
    pub reach: Option<[[f64; 4]; 2]>,
    /// Sub-cells of the cells the window's tests split, per role ([`SplitSide`]); carried
    /// from window to window of the pair, not written to restart files.
    #[serde(skip)]
    pub(super) splits: SplitCache,
}

/// The kept nodes of role `ro` outside the patches' neighbourhoods (farther than `link` from
/// every asperity of that role's side), into `out`.
pub(super) fn watch_nodes(
    ro: &Role,
    kept: &[u32],
    asps: &[Asperity],
    link: f64,
    out: &mut Vec<u32>,
) {
    let nodes = &ro.me.shape.top().nodes.nodes;
    let l2 = link * link;
    out.clear();
    for &j in kept {
        let x = ro.me.origin + ro.me.rot * Vector3::from(nodes[j as usize].point);
        if asps.iter().all(|a| (a.world - x).norm_squared() > l2) {
            out.push(j);
        }
    }
}

/// The inflations (× μ, tried in this order) of [`track_safe`]'s cap test after the test at
/// μ: a node cleared at k·μ carries the allowance k·μ (rule (n), docs/contact.md).
pub(super) const WIDER: [f64; 2] = [2.0, 4.0];

/// The largest motion allowance ≤ `mu` under which every top-level node `watch` of role `ro`
/// stays cleared from the current pose on ([`TrackCache`]); 0 when one is not cleared now. A
/// node whose ball inflated by k·`mu` passes the cap test needs no evaluation and gets the
/// allowance k·`mu` (the widest k of 1 and [`WIDER`], tried upwards, that passes: rule (n)); an
/// evaluated node whose ball test or bound (Λ at k·`mu`) holds at k·`mu` carries it too (rule
/// (n′)); a cell whose own bound would hold the allowance below a tenth of `mu` is split in four
/// (at most 3 times) and the parts are tested the same way (at `mu`).
///
/// `allow`: per watched node, its allowance from the pose of its last test (empty: none yet),
/// reduced here by `moved`, a bound of its ball's motion since that pose ([`certify_roles`]
/// passes the allowances left of rule (o) and 0). A node whose allowance left is ≥ `mu`/2 is
/// not tested again: the motion bounds the displacement of every point of its ball, so by the
/// triangle inequality every pose within the allowance left of this one is within the tested
/// allowance of the earlier pose. Tested nodes get their new allowance.
#[allow(clippy::too_many_arguments)]
pub(super) fn track_safe(
    ro: &Role,
    watch: &[u32],
    allow: &mut Vec<f64>,
    moved: f64,
    mu: f64,
    certified: bool,
    splits: &mut SplitSide,
    scratch: &mut ContactScratch,
) -> f64 {
    const SPLITS: usize = 3;
    let me = ro.me.shape;
    let other = ro.other.shape;
    let omap = &other.top().map;
    let tb = TopBounds::of(me, other);
    let s2_o = other.top().bounds.second;
    let mut cands = std::mem::take(&mut scratch.next);
    let mut split = std::mem::take(&mut scratch.cand);
    let mut cells = std::mem::take(&mut scratch.cells);
    let [mut owner, mut split_owner] = std::mem::take(&mut scratch.owner);
    let mut fresh = std::mem::take(&mut scratch.fresh);
    let mut fresh_at = std::mem::take(&mut scratch.fresh_at);
    splits.bind(me.top().nodes.id());
    if allow.len() == watch.len() {
        allow.iter_mut().for_each(|a| *a -= moved);
    } else {
        allow.clear();
        allow.resize(watch.len(), f64::NEG_INFINITY);
    }
    let retest = 0.5 * mu;
    cands.clear();
    owner.clear();
    let set = &me.top().nodes;
    // rule (n): the cap test at μ first (the nodes it does not clear are evaluated); a node
    // it clears is tried at the wider grades in turn and carries the widest that clears it
    let [mut pend, mut next, mut unc] = std::mem::take(&mut scratch.grade);
    pend.clear();
    let items = watch.iter().zip(allow.iter_mut()).enumerate();
    let items = items.filter_map(|(i, (&j, a))| {
        if *a >= retest {
            return None;
        }
        *a = mu;
        pend.push(i as u32);
        Some((i as u32, j))
    });
    for_each_uncleared(ro, omap, mu, set, items, |i, n| {
        cands.push(cand_of(n));
        owner.push(i);
    });
    // `next`: the nodes of `pend` that the last grade cleared (both lists ascending)
    let cleared = |pend: &[u32], unc: &[u32], next: &mut Vec<u32>| {
        next.clear();
        let mut u = unc.iter().peekable();
        for &i in pend {
            if u.next_if(|&&x| x == i).is_none() {
                next.push(i);
            }
        }
    };
    cleared(&pend, &owner, &mut next);
    for &k in &WIDER {
        std::mem::swap(&mut pend, &mut next);
        if pend.is_empty() {
            break;
        }
        unc.clear();
        let items = pend.iter().map(|&i| (i, watch[i as usize]));
        for_each_uncleared(ro, omap, k * mu, set, items, |i, _| unc.push(i));
        cleared(&pend, &unc, &mut next);
        next.iter().for_each(|&i| allow[i as usize] = k * mu);
    }
    scratch.grade = [pend, next, unc];
    let mut qs = [Vector3::zeros(); 8];
    let mut out = [(0.0, 0.0, Vector3::zeros()); 8];
    let mut allowed = mu;
    'levels: for depth in 0..=SPLITS {
        split.clear();
        split_owner.clear();
        for (chunk, och) in cands.chunks(8).zip(owner.chunks(8)) {
            for (k, c) in chunk.iter().enumerate() {
                qs[k] = ro.to_other(&c.centre);
            }
            eval_other(
                &other.top().evaluator,
                &qs[..chunk.len()],
                &mut out[..chunk.len()],
            );
            for (k, c) in chunk.iter().enumerate() {
                let q = qs[k];
                let d = q.norm();
                let (r, gn, n) = out[k];
                if d < r || d - c.rho - mu <= 0.0 {
                    allowed = 0.0;
                    break 'levels;
                }
                let slack = 1e-12 * (r + d);
                let alpha = ((c.rho + mu) / d).min(1.0).asin();
                let ball = r + alpha * gn + 0.5 * alpha * alpha * s2_o - (d - c.rho - mu) + slack;
                if ball < 0.0 {
                    // rule (n): the same ball test at k·μ, widest first (one candidate per node)
                    if depth == 0 {
                        for &g in WIDER.iter().rev() {
                            let m = g * mu;
                            if d - c.rho - m <= 0.0 {
                                continue;
                            }
                            let al = ((c.rho + m) / d).min(1.0).asin();
                            let bl = r + al * gn + 0.5 * al * al * s2_o - (d - c.rho - m) + slack;
                            if bl < 0.0 {
                                allow[och[k] as usize] = m;
                                break;
                            }
                        }
                    }
                    continue;
                }
                // Λ at the largest allowance (it grows with μ): μ ≤ −bound / (2Λ) keeps the node
                let w = q / d;
                let beta = (mu / (d - c.rho)).min(1.0).asin();
                let lip = 1.0 + (gn + beta * s2_o) / (d - mu);
                let (p2, first) = second_order_bound(ro, c, &tb, r - d, d, &w, r, gn, &n);
                let bound = if certified { p2 } else { p2.min(first) } + slack;
                let a = (-bound / (2.0 * lip)).max(0.0);
                if a < 0.1 * mu && depth < SPLITS {
                    split.push(*c);
                    split_owner.push(och[k]);
                    continue;
                }
                let o = och[k] as usize;
                allow[o] = allow[o].min(a);
                // rule (n) for an evaluated node (one candidate at depth 0): the ball test or the
                // bound with Λ at k·μ (Λ grows with the allowance, the bound is this pose's)
                if depth == 0 && a >= mu {
                    for &g in WIDER.iter().rev() {
                        let m = g * mu;
                        if d - c.rho - m <= 0.0 || d - m <= 0.0 {
                            continue;
                        }
                        let al = ((c.rho + m) / d).min(1.0).asin();
                        let bl = r + al * gn + 0.5 * al * al * s2_o - (d - c.rho - m) + slack;
                        let be = (m / (d - c.rho)).min(1.0).asin();
                        let lp = 1.0 + (gn + be * s2_o) / (d - m);
                        if bl < 0.0 || -bound / (2.0 * lp) >= m {
                            allow[o] = m;
                            break;
                        }
                    }
                }
                if a <= 0.0 {
                    allowed = 0.0;
                    break 'levels;
                }
            }
        }
        if split.is_empty() {
            break;
        }
        // the quarters of each split cell (fresh[4k..4k + 4] for split[k]): kept from an
        // earlier split, else made here (the misses together, eight evaluations at a time)
        // and kept
        cells.clear();
        fresh.clear();
        fresh_at.clear();
        for c in &split {
            match splits.get(&c.cell) {
                Some(q) => fresh.extend_from_slice(q),
                None => {
                    fresh_at.push(fresh.len() as u32);
                    fresh.extend_from_slice(&[*c; 4]);
                    cells.extend_from_slice(&c.cell.quarters());
                }
            }
        }
        if !cells.is_empty() {
            let top = me.top();
            make_nodes(
                &top.evaluator,
                &cells,
                top.bounds,
                Some(&top.map),
                |i, n| fresh[fresh_at[i / 4] as usize + i % 4] = cand_of(&n),
            );
        }
        cands.clear();
        owner.clear();
        let mut misses = fresh_at.iter().peekable();
        for (k, (s, &o)) in split.iter().zip(&split_owner).enumerate() {
            let q = &fresh[4 * k..4 * k + 4];
            if misses.next_if(|&&at| at as usize == 4 * k).is_some() {
                splits.put(&s.cell, [q[0], q[1], q[2], q[3]]);
            }
            for c in q {
                if !cap_clear(omap, &ro.to_other(&c.centre), c.rho + mu) {
                    cands.push(*c);
                    owner.push(o);
                }
            }
        }
    }
    if allowed > 0.0 {
        allowed = allow.iter().fold(allowed, |m, &a| m.min(a)).max(0.0);
    } else {
        // stopped part-way: some entries are not certified, none is kept
        allow.clear();
    }
    scratch.next = cands;
    scratch.cand = split;
    scratch.cells = cells;
    scratch.owner = [owner, split_owner];
    scratch.fresh = fresh;
    scratch.fresh_at = fresh_at;
    allowed
}

/// [`track_safe`] of both roles in turn (`roles`: A against B, then B against A), stopping
/// at the first that leaves no allowance: the window's allowance ≤ `mu` at the present pose
/// (`roles[0]`'s map). Each watched node's allowance left is its allowance less its
/// [`ball_motion`] since the pose of its last test (`poses`, rule (o)); the nodes tested here
/// take this pose's slot (a new one, else the oldest: its other nodes move onto this pose with
/// their allowance left).
#[allow(clippy::too_many_arguments)]
pub(super) fn certify_roles(
    roles: [&Role; 2],
    watch: &[Vec<u32>; 2],
    allow: &mut [Vec<f64>; 2],
    poses: &mut NodePoses,
    mu: f64,
    certified: bool,
    splits: &mut SplitCache,
    scratch: &mut ContactScratch,
) -> f64 {
    let (rot, shift) = (&roles[0].rot, &roles[0].shift);
    let retest = 0.5 * mu;
    let [mut left, mut was] = std::mem::take(&mut scratch.left);
    let mut any = false;
    for ri in 0..2 {
        allowance_left(
            &roles[ri].me.shape.top().nodes.nodes,
            &watch[ri],
            &allow[ri],
            &poses.slot[ri],
            &poses.maps,
            ri,
            rot,
            shift,
            &mut left[ri],
        );
        any |= left[ri].iter().any(|&l| l < retest);
    }
    // this pose's slot, when nodes are tested here
    let slot = if !any {
        u8::MAX
    } else if poses.maps.len() < POSE_SLOTS {
        poses.maps.push(map_arrays(rot, shift));
        (poses.maps.len() - 1) as u8
    } else {
        let k = poses.next;
        poses.next = (k + 1) % POSE_SLOTS as u8;
        poses.maps[k as usize] = map_arrays(rot, shift);
        k
    };
    let mut allowed = mu;
    for ri in 0..2 {
        was[ri].clone_from(&left[ri]);
        let ran = allowed > 0.0;
        if ran {
            let a = track_safe(
                roles[ri],
                &watch[ri],
                &mut left[ri],
                0.0,
                mu,
                certified,
                &mut splits.0[ri],
                scratch,
            );
            allowed = allowed.min(a);
        }
        let (al, sl) = (&mut allow[ri], &mut poses.slot[ri]);
        let n = watch[ri].len();
        if (ran && left[ri].len() != n) || ((al.len() != n || sl.len() != n) && !ran) {
            // stopped part-way (none is kept), or no allowances and none given
            al.clear();
            sl.clear();
        } else if al.len() != n || sl.len() != n {
            // every node was tested here
            al.clone_from(&left[ri]);
            sl.clear();
            sl.resize(n, slot);
        } else {
            for i in 0..n {
                if ran && was[ri][i] < retest {
                    al[i] = left[ri][i];
                    sl[i] = slot;
                } else if sl[i] == slot {
                    // the slot is reused: onto this pose
                    al[i] = was[ri][i];
                }
            }
        }
    }
    scratch.left = [left, was];
    allowed
}

/// The geometry of a tracked call ([`TrackCache`]), or `None` when the window is closed (out
/// of steps, motion above an allowance that cannot be re-certified, a patch whose roles
/// changed sign): the caller then runs a detection.
#[allow(clippy::too_many_arguments)]
pub(super) fn track_geos(
    sa: &Side,
    sb: &Side,
    cache: &mut PairCache,
    opts: &DetectOptions,
    counts: [u32; 2],
    h0: f64,
    link: f64,
    scratch: &mut ContactScratch,
) -> Option<Vec<PatchGeo>> {
    let (a, b) = (sa.shape, sb.shape);
    let ra = Role::new(sa, sb);
    let rb = Role::new(sb, sa);
    let (rad_a, rad_b) = (a.max_radius_about_origin(), b.max_radius_about_origin());
    let det = cache.detection.as_mut()?;
    if det.node_counts != counts {
        return None;
    }
    let t = cache.track.as_mut()?;
    // a window without patches has nothing a detection could refresh: no call limit
    let limited = !t.patches.is_empty();
    if (limited && t.steps_left == 0) || t.patches.len() != cache.patches.len() {
        return None;
    }
    // the detection's allowance is used up: its kept nodes anew at this pose, the window on
    let recert = if det.motion(&ra.rot, &ra.shift, rad_a, rad_b) > det.margin {
        // only a window without patches renews: one with patches ends in a detection, which
        // re-refines its maxima and finds ones the tracked ones missed (renewing them made the
        // pair energy jump more: docs/contact.md, rule (g))
        if limited {
            return None;
        }
        refresh_kept(sa, sb, det, t, &ra)?
    } else {
        false
    };
    if recert || watch_motion(t, &ra.rot, &ra.shift, rad_a, rad_b) > t.margin {
        // a watched node's allowance may be used up: the nodes whose allowance left is low are
        // tested again at this pose (the window's call count runs on, so a detection still
        // comes every `track_steps` calls)
        let watch = t.watch.as_ref()?;
        let mu = opts.track_margin.max(0.0) * 0.5 * link;
        let allow = t.allow.get_or_insert_with(Default::default);
        let poses = t.poses.get_or_insert_with(|| {
            NodePoses::at((t.rotation, t.shift), [allow[0].len(), allow[1].len()])
        });
        let allowed = certify_roles(
            [&ra, &rb],
            watch,
            allow,
            poses,
            mu,
            opts.certified_top,
            &mut t.splits,
            scratch,
        );
        if allowed < 0.01 * mu {
            return None;
        }
        (t.rotation, t.shift) = map_arrays(&ra.rot, &ra.shift);
        t.margin = allowed * (1.0 - 1e-9);
    }
    // Newton stencil: the angular motion since the last call
    let step = map_motion(
        &t.last_rotation,
        &t.last_shift,
        &ra.rot,
        &ra.shift,
        rad_a,
        rad_b,
    );
    let h = (step / a.mean_radius().min(b.mean_radius())).clamp(1e-5, h0);
    let mut geos = Vec::with_capacity(t.patches.len());
    for (pi, tp) in t.patches.iter_mut().enumerate() {
        let mut best: [Option<Deep>; 2] = [None, None];
        for (role, ro) in [&ra, &rb].into_iter().enumerate() {
            for m in tp.maxima[role].iter_mut() {
                let r = deepest_tracked(ro, Vector3::from(*m), h, opts.track_iterations);
                *m = [r.1.x, r.1.y, r.1.z];
                if best[role].is_none_or(|x| r.0 > x.0) {
                    best[role] = Some(r);
                }
            }
        }
        let (da, db) = (best[0]?, best[1]?);
        if (da.0 > 0.0) != tp.positive[0] || (db.0 > 0.0) != tp.positive[1] {
            return None;
        }
        let (penetration, normal, point) = patch_frame(&da, &db, da.2);
        geos.push(PatchGeo {
            count: tp.count,
            area_mean: tp.area,
            volume: tp.volume,
            vgrad: Vector3::zeros(),
            vmoment: Vector3::zeros(),
            da,
            db,
            penetration,
            normal: normal?,
            point,
            cached: Some(cache.patches[pi]),
            maxima: Default::default(),
        });
    }
    if limited {
        t.steps_left -= 1;
    }
    (t.last_rotation, t.last_shift) = map_arrays(&ra.rot, &ra.shift);
    Some(geos)
}

/// Renews the [`DetectionCache`] `det` of an open window `t` at the current pose (map `ra`)
/// when the motion has passed its allowance, instead of a new detection: the kept nodes
/// ([`kept_nodes`], the cap test of every top-level node) at this pose; the window's watched
/// nodes become the new kept ones outside the patches' neighbourhoods (the old kept nodes
/// that were not watched). Every node then stays cleared by the new cache, or is watched, or
/// lies in a patch's neighbourhood, as at the window's opening. Returns whether watched
/// nodes were added (they have no allowance yet: the caller re-certifies), `None` when the
/// window has no watched nodes (earlier restart files).
pub(super) fn refresh_kept(
    sa: &Side,
    sb: &Side,
    det: &mut DetectionCache,
    t: &mut TrackCache,
    ra: &Role,
) -> Option<bool> {
    let watch = t.watch.as_mut()?;
    let kept = kept_nodes(sa, sb, det.margin);
    let allow = t.allow.get_or_insert_with(Default::default);
    let poses = t.poses.get_or_insert_with(|| {
        NodePoses::at((t.rotation, t.shift), [allow[0].len(), allow[1].len()])
    });
    let reach = t.reach.get_or_insert([[0.0; 4]; 2]);
    let mut added = false;
    for ri in 0..2 {
        // kept and watched lists are ascending node indices
        let (old_kept, old_watch) = (&det.kept[ri], &watch[ri]);
        let near =
            |j: &u32| old_kept.binary_search(j).is_ok() && old_watch.binary_search(j).is_err();
        let new_watch: Vec<u32> = kept[ri].iter().copied().filter(|j| !near(j)).collect();
        if new_watch == *old_watch {
            continue;
        }
        let has = allow[ri].len() == old_watch.len() && poses.slot[ri].len() == old_watch.len();
        let (new_allow, new_slot): (Vec<f64>, Vec<u8>) = new_watch
            .iter()
            .map(|j| match old_watch.binary_search(j) {
                Ok(i) if has => (allow[ri][i], poses.slot[ri][i]),
                _ => {
                    added = true;
                    (f64::NEG_INFINITY, 0)
                }
            })
            .unzip();
        watch[ri] = new_watch;
        allow[ri] = new_allow;
        poses.slot[ri] = new_slot;
    }
    for (ri, s) in [sa, sb].into_iter().enumerate() {
        reach[ri] = reach_of(&s.shape.top().nodes.nodes, &watch[ri]);
    }
    det.kept = kept;
    (det.rotation, det.shift) = map_arrays(&ra.rot, &ra.shift);
    Some(added)
}

/// Most calls of a window, as a multiple of `track_steps` ([`TrackCache::limit`]).
pub const TRACK_LIMIT_GROWTH: u32 = 1;

/// Whether the detection that ended window `prev` found its patches again: as many patches,
/// each with the same depth signs and, per role, as many local maxima, each within `tol` (SH
/// direction, rad) of one that the window tracked.
pub(super) fn same_patches(prev: &TrackCache, geos: &[PatchGeo], tol: f64) -> bool {
    let near = |m: &Vector3<f64>, ts: &[[f64; 3]]| {
        ts.iter()
            .any(|t| (Vector3::from(*t) - m).norm_squared() <= tol * tol)
    };
    !geos.is_empty()
        && prev.patches.len() == geos.len()
        && geos.iter().all(|g| {
            prev.patches.iter().any(|p| {
                p.positive == [g.da.0 > 0.0, g.db.0 > 0.0]
                    && (0..2).all(|r| {
                        p.maxima[r].len() == g.maxima[r].len()
                            && g.maxima[r].iter().all(|m| near(&m.1, &p.maxima[r]))
                    })
            })
        })
}

/// Opens a tracking window after a detection ([`TrackCache`]), or `None` when a kept node
/// outside the patches is not safe for the window's motion allowance. `prev`: the window that
/// ended at this call, on the same kept nodes (a warm detection); a role whose watched nodes
/// are the same carries their allowances on (reduced by the motion since, [`track_safe`]).
/// `splits`: the pair's split cells so far ([`TrackCache::splits`]), kept by the new window.
#[allow(clippy::too_many_arguments)]
pub(super) fn open_track(
    sa: &Side,
    sb: &Side,
    det: &DetectionCache,
    scratch: &mut ContactScratch,
    link: f64,
    opts: &DetectOptions,
    geos: &[PatchGeo],
    prev: Option<&TrackCache>,
    mut splits: SplitCache,
) -> Option<TrackCache> {
    let mu = opts.track_margin.max(0.0) * 0.5 * link;
    if mu <= 0.0 {
        return None;
    }
    let ra = Role::new(sa, sb);
    let rb = Role::new(sb, sa);
    let mut watch: [Vec<u32>; 2] = Default::default();
    let mut allow: [Vec<f64>; 2] = Default::default();
    // the earlier window's test poses: its allowances count from them (rule (o))
    let mut poses = match prev {
        Some(p) if p.poses.is_some() => p.poses.clone().unwrap_or_default(),
        Some(p) => NodePoses::at((p.rotation, p.shift), [0, 0]),
        None => NodePoses::default(),
    };
    let old_slots = std::mem::take(&mut poses.slot);
    for (ri, ro) in [&ra, &rb].into_iter().enumerate() {
        watch_nodes(ro, &det.kept[ri], &scratch.asperities, link, &mut watch[ri]);
        if let Some(p) = prev
            && let (Some(w), Some(a)) = (&p.watch, &p.allow)
            && a[ri].len() == w[ri].len()
        {
            // node by node (both lists ascending): a node watched before keeps its
            // allowance and its test pose, a new one has none and is tested
            for &j in &watch[ri] {
                let got = w[ri].binary_search(&j).ok().and_then(|i| {
                    let k = match p.poses {
                        Some(_) => *old_slots[ri].get(i)?,
                        None => 0,
                    };
                    Some((a[ri][i], k))
                });
                let (al, k) = got.unwrap_or((f64::NEG_INFINITY, 0));
                allow[ri].push(al);
                poses.slot[ri].push(k);
            }
        }
    }
    let allowed = certify_roles(
        [&ra, &rb],
        &watch,
        &mut allow,
        &mut poses,
        mu,
        opts.certified_top,
        &mut splits,
        scratch,
    );
    // below 1 % of the largest allowance a window would close at once
    if allowed < 0.01 * mu {
        return None;
    }
    let mu = allowed * (1.0 - 1e-9);
    let (rot, shift) = map_arrays(&ra.rot, &ra.shift);
    // a window ended by its call limit whose patches were found again: twice the limit
    let base = opts.track_steps;
    let tol = 0.05 * link / sa.shape.mean_radius().max(sb.shape.mean_radius());
    let limit = match prev {
        Some(p) if p.steps_left == 0 && same_patches(p, geos, tol) => {
            let last = if p.limit == 0 { base } else { p.limit };
            last.saturating_mul(2)
                .min(base.saturating_mul(TRACK_LIMIT_GROWTH))
        }
        _ => base,
    };
    Some(TrackCache {
        rotation: rot,
        shift,
        last_rotation: rot,
        last_shift: shift,
        margin: mu,
        steps_left: limit,
        limit,
        patches: geos
            .iter()
            .map(|g| TrackedPatch {
                maxima: [0, 1].map(|r| g.maxima[r].iter().map(|m| [m.1.x, m.1.y, m.1.z]).collect()),
                positive: [g.da.0 > 0.0, g.db.0 > 0.0],
                count: g.count,
                area: g.area_mean,
                volume: g.volume,
            })
            .collect(),
        reach: Some([0, 1].map(|ri| reach_of(&[sa, sb][ri].shape.top().nodes.nodes, &watch[ri]))),
        watch: Some(watch),
        allow: Some(allow),
        poses: Some(poses),
        splits,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::nodes::direction;
    use crate::dem::rigid_shape::RigidShapeOptions;
    use crate::shape::Particle;
    use nalgebra::UnitQuaternion;
    use std::sync::Arc;

    /// sample-00001 truncated to degree 6, planned with the default options (the tests' shape).
    fn degree6_sample() -> Arc<RigidShape> {
        let p = Particle::read("data/samples/sample-00001.json").unwrap();
        RigidShape::plan(&p.truncated(6).unwrap(), &RigidShapeOptions::default()).unwrap()
    }

    /// Smallest r_o(q̂) − |q| margin, sign flipped (> 0: every sample outside), of the
    /// surface of `me` over `cell` sampled on a 12 × 12 (θ, φ) grid, seen through `ro`'s map
    /// with the extra shift `s` (the other's SH frame).
    fn sampled_gap(ro: &Role, cell: &Cell, s: &Vector3<f64>) -> f64 {
        sampled_gap_at(ro, cell, &ro.rot, &(ro.shift + s))
    }

    /// [`sampled_gap`] with my map to the other's SH frame replaced by x ↦ `q`·x + `u`.
    fn sampled_gap_at(ro: &Role, cell: &Cell, q: &Matrix3<f64>, u: &Vector3<f64>) -> f64 {
        const K: usize = 12;
        let mut dirs = [[0.0; 3]; K * K];
        for a in 0..K {
            for b in 0..K {
                let t =
                    cell.theta[0] + (a as f64 + 0.5) / K as f64 * (cell.theta[1] - cell.theta[0]);
                let p = cell.phi[0] + (b as f64 + 0.5) / K as f64 * (cell.phi[1] - cell.phi[0]);
                dirs[a * K + b] = direction(t, p);
            }
        }
        let mut r = [0.0; K * K];
        ro.me.shape.top().evaluator.eval_dirs(&dirs, &mut r);
        let qs: Vec<[f64; 3]> = (0..K * K)
            .map(|i| {
                let x = Vector3::from(dirs[i]) * r[i];
                let q = q * x + u;
                [q.x, q.y, q.z]
            })
            .collect();
        let mut ro_r = vec![0.0; K * K];
        ro.other.shape.top().evaluator.eval_dirs(&qs, &mut ro_r);
        qs.iter()
            .zip(&ro_r)
            .map(|(q, r)| Vector3::from(*q).norm() - r)
            .fold(f64::INFINITY, f64::min)
    }

    /// Rule (n): a watched node's allowance A (a grade k·μ of the inflated cap test, or
    /// evaluated, certified) holds for a motion just under A: the node's cell, moved by
    /// 0.999 999·A straight at the other (along −q̂ and along the other's −normal), stays
    /// outside at 144 samples. All four kinds of allowance occur; for some node the samples
    /// penetrate below 4 A along one of those lines (a rule that gave 4 × what its test
    /// proved would fail here). Item 2: the test run again on the split cells it kept gives
    /// the same allowances, bit for bit.
    #[test]
    fn watched_allowances_hold_under_the_motion_they_allow() {
        let shape = degree6_sample();
        let r = shape.outer_radius();
        let d_p = shape.top().nodes.spacing;
        let mu = 0.1 * d_p;
        let a = Side {
            shape: &shape,
            origin: Vector3::zeros(),
            rot: Matrix3::identity(),
        };
        let mut scratch = ContactScratch::default();
        let mut grades = [0usize; 4];
        let (mut checked, mut reused) = (0, 0);
        // per grade, the least multiple of the allowance at which the samples penetrate
        let mut first = [f64::INFINITY; 4];
        // four orientations, each at the first few distances (from near contact outwards) at
        // which the watched nodes are certified
        let mut poses = 0;
        for (i, k) in (0..4).flat_map(|i| (0..48).map(move |k| (i, k))) {
            if k == 0 {
                poses = 0;
            }
            if poses >= 4 {
                continue;
            }
            let dist = 1.5 + 0.0075 * k as f64;
            let axis = Vector3::new(0.2, 0.7 - 0.3 * i as f64, 0.5).normalize();
            let rot = UnitQuaternion::from_scaled_axis(axis * (0.9 + 0.6 * i as f64));
            let b = Side {
                shape: &shape,
                origin: Vector3::new(dist * r, 0.05 * r * i as f64, 0.1 * r),
                rot: *rot.to_rotation_matrix().matrix(),
            };
            let kept = kept_nodes(&a, &b, 6.0 * mu);
            for (ri, ro) in [Role::new(&a, &b), Role::new(&b, &a)].iter().enumerate() {
                let watch = &kept[ri];
                let mut allow = Vec::new();
                let mut splits = SplitSide::default();
                let got = track_safe(
                    ro,
                    watch,
                    &mut allow,
                    0.0,
                    mu,
                    true,
                    &mut splits,
                    &mut scratch,
                );
                if got <= 0.0 || watch.is_empty() {
                    continue;
                }
                poses += 1;
                assert_eq!(allow.len(), watch.len());
                // the same test reading the split cells kept by the first: the same bits
                let mut again = Vec::new();
                let held = splits.len();
                assert!(held <= SPLIT_CELLS);
                let got2 = track_safe(
                    ro,
                    watch,
                    &mut again,
                    0.0,
                    mu,
                    true,
                    &mut splits,
                    &mut scratch,
                );
                assert_eq!(got2.to_bits(), got.to_bits());
                assert!(
                    again
                        .iter()
                        .zip(&allow)
                        .all(|(x, y)| x.to_bits() == y.to_bits())
                );
                reused += held;
                let nodes = &ro.me.shape.top().nodes.nodes;
                for (&j, &al) in watch.iter().zip(&allow) {
                    assert!(al > 0.0 && al <= WIDER[1] * mu, "allowance {al}, μ {mu}");
                    let g = [WIDER[1], WIDER[0], 1.0]
                        .iter()
                        .position(|&k| al == k * mu)
                        .unwrap_or(3);
                    grades[g] += 1;
                    let n = &nodes[j as usize];
                    let q = ro.to_other(&Vector3::from(n.ball_centre));
                    let mut nr = [0.0];
                    ro.other
                        .shape
                        .top()
                        .evaluator
                        .eval_dirs(&[[q.x, q.y, q.z]], &mut nr);
                    let mut no = [(0.0, 0.0, Vector3::zeros())];
                    eval_other(&ro.other.shape.top().evaluator, &[q], &mut no);
                    let mut pierce = f64::INFINITY;
                    for e in [-q.normalize(), -no[0].2] {
                        // a translation by s·e moves every point by exactly s: the motion bound
                        let s = e * (al * (1.0 - 1e-6));
                        let (r0, s0) = map_arrays(&ro.rot, &ro.shift);
                        let m = map_motion(&r0, &s0, &ro.rot, &(ro.shift + s), 0.0, 0.0);
                        assert!(m <= al, "motion {m} over the allowance {al}");
                        let gap = sampled_gap(ro, &n.cell, &s);
                        assert!(
                            gap > 0.0,
                            "node {j}: allowance {al} (μ {mu}), gap {gap} under it"
                        );
                        // the first penetrating multiple of the allowance along e (coarse)
                        let mut f = 1.0;
                        while f < 8.0 && sampled_gap(ro, &n.cell, &(e * f * al)) > 0.0 {
                            f += 0.25;
                        }
                        pierce = pierce.min(f);
                    }
                    checked += 1;
                    first[g] = first[g].min(pierce);
                }
            }
        }
        println!(
            "grades 4μ/2μ/μ/evaluated {grades:?}, checked {checked}, split cells read again \
             {reused}, first penetration at {first:?} × the allowance"
        );
        assert!(grades.iter().all(|&g| g > 0), "{grades:?}");
        assert!(reused > 0, "no split cell was read again");
        // teeth: a rule that gave a node 4 × what its test proved (a μ node the 4μ grade)
        // would fail the check above for some node
        let least = first.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(least < WIDER[1], "{first:?}: the check has no teeth");
    }

    /// Rule (o): a watched node's charged motion ([`ball_motion`] of its ball since the pose
    /// of its test) bounds the displacement of every point of its ball, and a motion charged
    /// just under its allowance keeps its cell outside. For every node certified by
    /// [`track_safe`] (three allowance caps μ, four orientations, the first distances at which
    /// both roles certify) and five rigid motions with rotations (about the other's origin,
    /// about my origin, about the node's centre, about a point beyond it, each with a
    /// translation at the other), scaled so that the charge is 0.999 999 × the allowance: 26
    /// points of the ball's surface move by at most the charge (and the farthest by ≥ ½ of it:
    /// a rule that charged half fails the first check), and the cell's 144 samples stay
    /// outside. Dozens of evaluated nodes carry the wider grades of rule (n′).
    #[test]
    fn charged_motion_bounds_the_ball_and_keeps_the_cell_outside() {
        let shape = degree6_sample();
        let r = shape.outer_radius();
        let d_p = shape.top().nodes.spacing;
        let a = Side {
            shape: &shape,
            origin: Vector3::zeros(),
            rot: Matrix3::identity(),
        };
        let mut scratch = ContactScratch::default();
        // the ball's surface: the 26 directions of {−1, 0, 1}³ ∖ 0
        let dirs: Vec<Vector3<f64>> = (0..27)
            .filter(|&i| i != 13)
            .map(|i| {
                Vector3::new(
                    (i / 9) as f64 - 1.0,
                    (i / 3 % 3) as f64 - 1.0,
                    (i % 3) as f64 - 1.0,
                )
                .normalize()
            })
            .collect();
        let (mut checked, mut wide_eval, mut motions) = (0, 0, 0);
        let mut tight = 0.0f64;
        let mut least_gap = f64::INFINITY;
        for mu_f in [0.1, 0.03, 0.015] {
            let mu = mu_f * d_p;
            for i in 0..4 {
                let mut poses = 0;
                for k in 0..64 {
                    if poses >= 4 {
                        break;
                    }
                    let dist = 1.5 + 0.006 * k as f64;
                    let axis = Vector3::new(0.2, 0.7 - 0.3 * i as f64, 0.5).normalize();
                    let rot = UnitQuaternion::from_scaled_axis(axis * (0.9 + 0.6 * i as f64));
                    let b = Side {
                        shape: &shape,
                        origin: Vector3::new(dist * r, 0.05 * r * i as f64, 0.1 * r),
                        rot: *rot.to_rotation_matrix().matrix(),
                    };
                    let kept = kept_nodes(&a, &b, (6.0 * mu).max(0.3 * d_p));
                    let roles = [Role::new(&a, &b), Role::new(&b, &a)];
                    let mut allows: [Vec<f64>; 2] = Default::default();
                    let mut ok = true;
                    for ri in 0..2 {
                        let mut splits = SplitSide::default();
                        let got = track_safe(
                            &roles[ri],
                            &kept[ri],
                            &mut allows[ri],
                            0.0,
                            mu,
                            true,
                            &mut splits,
                            &mut scratch,
                        );
                        ok &= got > 0.0 && !kept[ri].is_empty();
                    }
                    if !ok {
                        continue;
                    }
                    poses += 1;
                    for (ri, ro) in roles.iter().enumerate() {
                        let nodes = &ro.me.shape.top().nodes.nodes;
                        let omap = &ro.other.shape.top().map;
                        for (&j, &al) in kept[ri].iter().zip(&allows[ri]) {
                            let n = &nodes[j as usize];
                            let c = Vector3::from(n.ball_centre);
                            let qc = ro.to_other(&c);
                            if al >= WIDER[0] * mu && !cap_clear(omap, &qc, n.ball_radius + mu) {
                                wide_eval += 1;
                            }
                            let at = -qc.normalize();
                            let side = at.cross(&Vector3::new(0.3, -0.5, 0.8)).normalize();
                            // (pivot, axis, translation per unit angle)
                            let pivots = [
                                (Vector3::zeros(), side, at * r),
                                (ro.shift, side, at * r),
                                (qc, at.cross(&side), at * r),
                                (qc - at * (2.0 * r), side, at * (0.5 * r)),
                                (qc, at, Vector3::zeros()),
                            ];
                            for (pv, ax, tr) in pivots {
                                let motion = |lam: f64| {
                                    let rm = *UnitQuaternion::from_scaled_axis(ax * lam)
                                        .to_rotation_matrix()
                                        .matrix();
                                    let q1 = rm * ro.rot;
                                    let u1 = rm * (ro.shift - pv) + pv + tr * lam;
                                    (q1, u1)
                                };
                                // as the window charges it: from the maps A → B
                                let charge = |lam: f64| {
                                    let (q1, u1) = motion(lam);
                                    let (r1, s1) = role_map(ri, &q1, &u1);
                                    let from = map_arrays(&roles[0].rot, &roles[0].shift);
                                    let ch = map_change(ri, &from, &r1, &s1);
                                    ball_motion(&ch, &c, n.ball_radius)
                                };
                                // the largest scale charged ≤ 0.999 999 A (bisection)
                                let target = al * (1.0 - 1e-6);
                                let (mut lo, mut hi) = (0.0, 1e-3);
                                while charge(hi) < target && hi < 1.0 {
                                    hi *= 2.0;
                                }
                                if charge(hi) < target {
                                    continue;
                                }
                                for _ in 0..60 {
                                    let m = 0.5 * (lo + hi);
                                    if charge(m) <= target {
                                        lo = m;
                                    } else {
                                        hi = m;
                                    }
                                }
                                let ch = charge(lo);
                                assert!(
                                    ch <= al && ch > 0.99 * target,
                                    "charge {ch}, allowance {al}"
                                );
                                let (q1, u1) = motion(lo);
                                let far = dirs
                                    .iter()
                                    .map(|e| {
                                        let x = c + e * n.ball_radius;
                                        (q1 * x + u1 - ro.to_other(&x)).norm()
                                    })
                                    .chain(std::iter::once((q1 * c + u1 - qc).norm()))
                                    .fold(0.0, f64::max);
                                assert!(far <= ch, "node {j}: a point moves {far}, charged {ch}");
                                tight = tight.max(far / ch);
                                let gap = sampled_gap_at(ro, &n.cell, &q1, &u1);
                                assert!(gap > 0.0, "node {j}: allowance {al} (μ {mu}), gap {gap}");
                                least_gap = least_gap.min(gap / al);
                                motions += 1;
                            }
                            checked += 1;
                        }
                    }
                }
            }
        }
        println!(
            "nodes {checked}, motions {motions}, evaluated nodes at a wider grade {wide_eval}, \
             largest sampled displacement / charge {tight}, least gap / allowance {least_gap}"
        );
        assert!(checked > 1000, "{checked}");
        assert!(
            wide_eval >= 24,
            "{wide_eval} evaluated nodes at a wider grade"
        );
        // teeth: for some node the farthest point moves by more than half the charge
        assert!(tight > 0.5, "{tight}");
    }

    /// Rule (o)'s bookkeeping: [`certify_roles`] along a rattle of B (rotation about its centre
    /// and a sideways shift, oscillating; 16 re-certifications that test nodes, so the 8 slots
    /// are reused), the window re-certifying when [`reach_of`]'s ball moves past its margin.
    /// At every pose and for every watched node: its allowance left ([`allowance_left`]) is ≥ 0
    /// (the trigger's guarantee), it is ≤ the allowance the node got at its last test less its
    /// charge since that pose (recomputed here from the trajectory, independently of the slots:
    /// a wrong slot or a slot reused without moving its nodes would give more), and the node's
    /// cell stays outside at 144 samples.
    #[test]
    fn certify_roles_along_a_rattle_keeps_its_books() {
        let shape = degree6_sample();
        let r = shape.outer_radius();
        let d_p = shape.top().nodes.spacing;
        let mu = 0.1 * d_p;
        let a = Side {
            shape: &shape,
            origin: Vector3::zeros(),
            rot: Matrix3::identity(),
        };
        let axis = Vector3::new(0.2, 0.4, 0.5).normalize();
        let base = *UnitQuaternion::from_scaled_axis(axis * 1.5)
            .to_rotation_matrix()
            .matrix();
        let spin = Vector3::new(0.3, -0.8, 0.5).normalize();
        let pose = |dist: f64, k: usize| {
            let th = 1.5 * mu / r * (0.9 * k as f64).sin();
            let rm = *UnitQuaternion::from_scaled_axis(spin * th)
                .to_rotation_matrix()
                .matrix();
            Side {
                shape: &shape,
                origin: Vector3::new(dist * r, 0.0, 0.1 * r)
                    + Vector3::new(0.0, 0.8 * mu * (1.3 * k as f64).cos(), 0.0),
                rot: rm * base,
            }
        };
        // the nearest distance at which both roles certify with room
        let mut scratch = ContactScratch::default();
        let dist = (0..80)
            .map(|k| 1.5 + 0.006 * k as f64)
            .find(|&d| {
                let b = pose(d, 0);
                let kept = kept_nodes(&a, &b, 6.0 * mu);
                let roles = [&Role::new(&a, &b), &Role::new(&b, &a)];
                let mut allow = Default::default();
                let mut poses = NodePoses::default();
                let got = certify_roles(
                    roles,
                    &kept,
                    &mut allow,
                    &mut poses,
                    mu,
                    true,
                    &mut SplitCache::default(),
                    &mut scratch,
                );
                got > 0.3 * mu && !kept[0].is_empty() && !kept[1].is_empty()
            })
            .unwrap();
        let b0 = pose(dist, 0);
        let watch = kept_nodes(&a, &b0, 6.0 * mu);
        let reach = [0, 1].map(|ri| reach_of(&shape.top().nodes.nodes, &watch[ri]));
        let mut allow: [Vec<f64>; 2] = Default::default();
        let mut poses = NodePoses::default();
        let mut splits = SplitCache::default();
        // per node: (the pose index of its last test, its allowance then)
        let mut last: [Vec<(usize, f64)>; 2] = [0, 1].map(|ri| vec![(0, 0.0); watch[ri].len()]);
        let mut maps: Vec<(Matrix3<f64>, Vector3<f64>)> = Vec::new();
        let (mut window, mut margin) = (map_arrays(&Matrix3::zeros(), &Vector3::zeros()), -1.0);
        let (mut tests, mut checks) = (0, 0);
        let mut left = Vec::new();
        for k in 0..400 {
            let b = pose(dist, k);
            let (ra, rb) = (Role::new(&a, &b), Role::new(&b, &a));
            let roles = [&ra, &rb];
            maps.push((ra.rot, ra.shift));
            let trig = (0..2)
                .map(|ri| {
                    let w = Vector3::new(reach[ri][0], reach[ri][1], reach[ri][2]);
                    ball_motion(
                        &map_change(ri, &window, &ra.rot, &ra.shift),
                        &w,
                        reach[ri][3],
                    )
                })
                .fold(0.0, f64::max);
            if trig > margin {
                let mut low = [Vec::new(), Vec::new()];
                for ri in 0..2 {
                    allowance_left(
                        &shape.top().nodes.nodes,
                        &watch[ri],
                        &allow[ri],
                        &poses.slot[ri],
                        &poses.maps,
                        ri,
                        &ra.rot,
                        &ra.shift,
                        &mut left,
                    );
                    low[ri] = left.iter().map(|&l| l < 0.5 * mu).collect::<Vec<bool>>();
                }
                let got = certify_roles(
                    roles,
                    &watch,
                    &mut allow,
                    &mut poses,
                    mu,
                    true,
                    &mut splits,
                    &mut scratch,
                );
                assert!(got >= 0.01 * mu, "pose {k}: the rattle closed the window");
                if low.iter().flatten().any(|&x| x) {
                    tests += 1;
                }
                for ri in 0..2 {
                    assert_eq!(allow[ri].len(), watch[ri].len());
                    for (i, &lw) in low[ri].iter().enumerate() {
                        if lw {
                            last[ri][i] = (k, allow[ri][i]);
                        }
                    }
                }
                window = map_arrays(&ra.rot, &ra.shift);
                margin = got * (1.0 - 1e-9);
            }
            for (ri, ro) in roles.into_iter().enumerate() {
                allowance_left(
                    &shape.top().nodes.nodes,
                    &watch[ri],
                    &allow[ri],
                    &poses.slot[ri],
                    &poses.maps,
                    ri,
                    &ra.rot,
                    &ra.shift,
                    &mut left,
                );
                for (i, &j) in watch[ri].iter().enumerate() {
                    let n = &shape.top().nodes.nodes[j as usize];
                    let (kt, at) = last[ri][i];
                    let from = map_arrays(&maps[kt].0, &maps[kt].1);
                    let ch = ball_motion(
                        &map_change(ri, &from, &ra.rot, &ra.shift),
                        &Vector3::from(n.ball_centre),
                        n.ball_radius,
                    );
                    assert!(
                        left[i] >= 0.0,
                        "pose {k}, node {j}: allowance left {}",
                        left[i]
                    );
                    assert!(
                        left[i] <= at - ch + 1e-12 * r,
                        "pose {k}, node {j}: left {} over {at} − {ch}",
                        left[i]
                    );
                    if k % 8 == 0 {
                        assert!(sampled_gap(ro, &n.cell, &Vector3::zeros()) > 0.0);
                    }
                    checks += 1;
                }
            }
            if tests >= 2 * POSE_SLOTS {
                break;
            }
        }
        println!("re-certifications that tested nodes {tests}, node checks {checks}");
        assert!(tests >= 2 * POSE_SLOTS, "{tests}");
        assert_eq!(poses.maps.len(), POSE_SLOTS);
    }
}
