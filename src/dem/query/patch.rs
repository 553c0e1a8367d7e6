//! Patches: clustering asperities, joining maxima into contacts (regroup), local Hertz radius.

use super::*;

/// Whether the depth of role `ro` stays positive along the great-circle arc from `u` to `v`
/// (excluding `u`), sampled every `step` rad (at most 64 samples).
pub(super) fn arc_positive(ro: &Role, u: &Vector3<f64>, v: &Vector3<f64>, step: f64) -> bool {
    let ang = u.dot(v).clamp(-1.0, 1.0).acos();
    let n = ((ang / step.max(1e-9)).ceil() as usize).clamp(1, 64);
    let mut us = [Vector3::zeros(); 8];
    let mut out = [(0.0, Vector3::zeros(), Vector3::zeros()); 8];
    let mut k = 1;
    while k <= n {
        let m = (n + 1 - k).min(8);
        for (i, s) in us.iter_mut().take(m).enumerate() {
            let t = (k + i) as f64 / n as f64;
            *s = (u * (1.0 - t) + v * t).normalize();
        }
        depth_batch(ro, &us[..m], &mut out[..m]);
        if out[..m].iter().any(|o| o.0 <= 0.0) {
            return false;
        }
        k += m;
    }
    true
}

/// Contacts as connected parts of the overlap, independent of the node density: the
/// positive refined maxima (peaks) of all clusters, both roles, are joined when the depth stays
/// positive along the arc between them (a peak of B is joined to a peak of A along A's
/// directions, to the direction of B's deepest point seen from A's SH origin), sampled every
/// quarter of π/N; each group of peaks is one contact, its deepest peak per role its deepest
/// point. Clusters whose searches end on the same maximum become one contact; a cluster whose
/// maxima are not joined splits. The asperity statistics of a cluster go to the group of its
/// deepest peak (geos are one per cluster, in order, on entry).
pub(super) fn regroup(
    geos: Vec<PatchGeo>,
    ra: &Role,
    rb: &Role,
    mut find_cached: impl FnMut(&Vector3<f64>) -> Option<CachedPatch>,
) -> Vec<PatchGeo> {
    // (role, peak, cluster index)
    let mut peaks: Vec<(usize, Deep, usize)> = Vec::new();
    for (gi, g) in geos.iter().enumerate() {
        for r in 0..2 {
            for m in &g.maxima[r] {
                if m.0 > 0.0
                    && !peaks
                        .iter()
                        .any(|(pr, x, _)| *pr == r && x.1.dot(&m.1) > 1.0 - 1e-12)
                {
                    peaks.push((r, *m, gi));
                }
            }
        }
    }
    if peaks.len() <= 1 {
        return geos;
    }
    let step = |ro: &Role| 0.125 * std::f64::consts::PI / ro.me.shape.degree().max(1) as f64;
    let mut parent: Vec<u32> = (0..peaks.len() as u32).collect();
    for i in 0..peaks.len() {
        for j in i + 1..peaks.len() {
            let (ri, pi, _) = peaks[i];
            let (rj, pj, _) = peaks[j];
            if find(&mut parent, i as u32) == find(&mut parent, j as u32) {
                continue;
            }
            let joined = if ri == rj {
                let ro = if ri == 0 { ra } else { rb };
                arc_positive(ro, &pi.1, &pj.1, step(ro))
            } else {
                let (pa, pb) = if ri == 0 { (pi, pj) } else { (pj, pi) };
                let d = ra.me.rot.transpose() * (pb.2 - ra.me.origin);
                d.norm() > 0.0 && arc_positive(ra, &pa.1, &d.normalize(), step(ra))
            };
            if joined {
                let (x, y) = (find(&mut parent, i as u32), find(&mut parent, j as u32));
                parent[x.max(y) as usize] = x.min(y);
            }
        }
    }
    // every part of an overlap is bounded by both surfaces: a group with the peaks of one role
    // only (on a deep overlap the arc to the direction of B's deepest point can leave A's
    // overlap) joins the group of the nearest peak of the other role, else the overlap would be
    // two contacts with one role's whole depth each (a one-step spike of U)
    for k in 0..peaks.len() {
        let rk = find(&mut parent, k as u32);
        let other = 1 - peaks[k].0;
        let lacks =
            (0..peaks.len()).all(|j| peaks[j].0 != other || find(&mut parent, j as u32) != rk);
        if !lacks {
            continue;
        }
        let nearest = (0..peaks.len())
            .filter(|&j| peaks[j].0 == other)
            .min_by(|&x, &y| {
                (peaks[x].1.2 - peaks[k].1.2)
                    .norm_squared()
                    .total_cmp(&(peaks[y].1.2 - peaks[k].1.2).norm_squared())
            });
        if let Some(j) = nearest {
            let rj = find(&mut parent, j as u32);
            parent[rk.max(rj) as usize] = rk.min(rj);
        }
    }
    let roots: Vec<u32> = (0..peaks.len() as u32)
        .map(|i| find(&mut parent, i))
        .collect();
    let mut group_roots: Vec<u32> = Vec::new();
    for &r in &roots {
        if !group_roots.contains(&r) {
            group_roots.push(r);
        }
    }
    // the group of each cluster's deepest peak
    let main_group: Vec<Option<usize>> = (0..geos.len())
        .map(|gi| {
            (0..peaks.len())
                .filter(|&k| peaks[k].2 == gi)
                .max_by(|&x, &y| peaks[x].1.0.total_cmp(&peaks[y].1.0))
                .map(|k| group_roots.iter().position(|&r| r == roots[k]).unwrap_or(0))
        })
        .collect();
    let mut out = Vec::with_capacity(group_roots.len());
    for (gk, &root) in group_roots.iter().enumerate() {
        let members: Vec<usize> = (0..peaks.len()).filter(|&k| roots[k] == root).collect();
        let src = peaks[members[0]].2;
        let mut best: [Option<Deep>; 2] = [None, None];
        let mut maxima: [Vec<Deep>; 2] = [Vec::new(), Vec::new()];
        for &k in &members {
            let (r, m, _) = peaks[k];
            maxima[r].push(m);
            if best[r].is_none_or(|b| m.0 > b.0) {
                best[r] = Some(m);
            }
        }
        let (mut count, mut area, mut volume, mut vgrad) = ([0u32; 2], 0.0, 0.0, Vector3::zeros());
        for (gi, g) in geos.iter().enumerate() {
            if main_group[gi] == Some(gk) {
                count = [count[0] + g.count[0], count[1] + g.count[1]];
                area += g.area_mean;
                volume += g.volume;
                vgrad += g.vgrad;
            }
        }
        if count == [0, 0] {
            count = [maxima[0].len() as u32, maxima[1].len() as u32];
        }
        // a role without a peak: the source cluster's (non-positive) maxima, for tracking
        let shadow = |r: usize| -> Deep {
            let g = &geos[src];
            let d = if r == 0 { g.da } else { g.db };
            (d.0.min(0.0), d.1, d.2, d.3)
        };
        for (r, mr) in maxima.iter_mut().enumerate() {
            if mr.is_empty() {
                mr.extend(geos[src].maxima[r].iter().filter(|m| m.0 <= 0.0).copied());
            }
        }
        let da = best[0].unwrap_or_else(|| shadow(0));
        let db = best[1].unwrap_or_else(|| shadow(1));
        let (penetration, normal, point) = patch_frame(&da, &db, geos[src].point);
        out.push(PatchGeo {
            count,
            area_mean: area,
            volume,
            vgrad,
            vmoment: Vector3::zeros(),
            da,
            db,
            penetration,
            normal: normal.unwrap_or(geos[src].normal),
            point,
            cached: find_cached(&point),
            maxima,
        });
    }
    out
}

/// Geometry of one patch between the deepest-point search and the law.
pub(super) struct PatchGeo {
    pub(super) count: [u32; 2],
    pub(super) area_mean: f64,
    pub(super) volume: f64,
    pub(super) vgrad: Vector3<f64>,
    pub(super) vmoment: Vector3<f64>,
    pub(super) da: Deep,
    pub(super) db: Deep,
    pub(super) penetration: f64,
    pub(super) normal: Vector3<f64>,
    pub(super) point: Vector3<f64>,
    pub(super) cached: Option<CachedPatch>,
    /// Refined local maxima of the depth, per role.
    pub(super) maxima: [Vec<Deep>; 2],
}

/// Hertz R* from the mean curvatures of both degree-N surfaces at the deepest points of a
/// patch (1/R* = H_A + H_B, `shape::local_geometry`); `None` when a direction is within ~3° of
/// its SH pole (the (θ, φ) formulas are singular there), a depth is not positive, or the sum
/// is not positive (a concave contact).
pub(super) fn local_hertz_radius(
    a: &RigidShape,
    da: &(f64, Vector3<f64>, Vector3<f64>, Vector3<f64>),
    b: &RigidShape,
    db: &(f64, Vector3<f64>, Vector3<f64>, Vector3<f64>),
) -> Option<f64> {
    let h = |s: &RigidShape, d: &(f64, Vector3<f64>, Vector3<f64>, Vector3<f64>)| {
        let u = d.1.normalize();
        (d.0 > 0.0 && u.x.hypot(u.y) > 0.05).then(|| {
            crate::shape::local_geometry::local(&s.top().evaluator, [u.x, u.y, u.z]).mean_curvature
        })
    };
    let k = h(a, da)? + h(b, db)?;
    (k > 0.0 && k.is_finite()).then(|| 1.0 / k)
}

/// (depth, SH direction, world point) of an asperity.
pub(super) type Deepest = (f64, Vector3<f64>, Vector3<f64>);

pub(super) fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[parent[i as usize] as usize];
        parent[i as usize] = p;
        i = p;
    }
    i
}

/// Clusters the asperities into patches (linked when closer than `link`); returns the number
/// of patches and leaves `scratch.order` sorted by patch, `scratch.parent` holding each
/// asperity's patch index.
pub(super) fn cluster(scratch: &mut ContactScratch, link: f64) -> usize {
    let n = scratch.asperities.len();
    scratch.parent.clear();
    scratch.parent.extend(0..n as u32);
    let l2 = link * link;
    for i in 0..n {
        for j in i + 1..n {
            if (scratch.asperities[i].world - scratch.asperities[j].world).norm_squared() <= l2 {
                let (a, b) = (
                    find(&mut scratch.parent, i as u32),
                    find(&mut scratch.parent, j as u32),
                );
                if a != b {
                    scratch.parent[a.max(b) as usize] = a.min(b);
                }
            }
        }
    }
    // relabel roots 0..k
    let mut k = 0u32;
    scratch.order.clear();
    scratch.order.resize(n, u32::MAX);
    for i in 0..n {
        let r = find(&mut scratch.parent, i as u32) as usize;
        if scratch.order[r] == u32::MAX {
            scratch.order[r] = k;
            k += 1;
        }
    }
    for i in 0..n {
        let r = find(&mut scratch.parent, i as u32) as usize;
        let lbl = scratch.order[r];
        scratch.parent[i] = lbl;
    }
    k as usize
}
