//! Pairs of asperities within a cut-off, and the paper's pairwise Lennard-Jones force
//! (Sec. 4; the law in [`crate::dem::law::lj_pair`]).
//!
//! Unlike the contact detection of `query/detect.rs`, which reports overlapping patches, an
//! interaction of range r_c acts before the surfaces touch, so every level is inflated by r_c:
//! 1. bounding spheres about the SH origins: apart by more than r_c → nothing;
//! 2. per role, the cell balls of the coarse levels' nodes (they contain the degree-N surface
//!    over their cells), inflated by r_c, against the certified radial map of the other's
//!    degree-N surface (the cap test: |q| − ρ − r_c > max r_o over the cone subtended) —
//!    survivors' cells select the next level's nodes;
//! 3. the selected degree-N nodes (the asperities, Eq. 7–8) as points: kept when the ball of
//!    radius r_c about them is not proven outside the other body.
//!
//! Every test is certified, so the kept sites contain every asperity with a partner closer
//! than r_c; the pairs are then found in a cell list of the plane across the line of centres
//! (`brute_force`: every asperity of both bodies, every pair tested). The forces are summed
//! pair by pair: f_ij = −a_i a_j φ'(r) (y_j − x_i)/r on B's asperity j and −f_ij on A's, so
//! `force_on_a` = −`force_on_b` exactly and τ_A + τ_B + c_A × F_A + c_B × F_B = Σ (y_j − x_i)
//! × f_ij = 0 to round-off.

use super::super::DemError;
use super::super::law::lj_pair::LjPair;
use super::super::pose::Pose;
use super::super::rigid_shape::RigidShape;
use super::tangent_basis;
use crate::dem::nodes::RadialMap;
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

/// One asperity kept for the pair search: world position, area of its cell.
#[derive(Debug, Clone, Copy)]
pub struct Site {
    /// World position of the surface point.
    pub point: Vector3<f64>,
    /// Area of the surface the node stands for.
    pub area: f64,
}

/// Reusable buffers of [`lj_pair_forces`] (no allocation once grown).
#[derive(Debug, Default, Clone)]
pub struct AsperityScratch {
    sites: [Vec<Site>; 2],
    cand: Vec<u32>,
    next: Vec<u32>,
    stamp: Vec<u32>,
    generation: u32,
    plane: Vec<[f64; 2]>,
    start: Vec<u32>,
    fill: Vec<u32>,
    items: Vec<u32>,
}

/// Result of [`lj_pair_forces`] (torques about each body's centroid, its `Pose.position`).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct LjPairResult {
    /// U = Σ a_i a_j φ(r_ij).
    pub energy: f64,
    /// Exactly −`force_on_b`.
    pub force_on_a: Vector3<f64>,
    /// Force on B (world).
    pub force_on_b: Vector3<f64>,
    /// About A's centroid.
    pub torque_on_a: Vector3<f64>,
    /// About B's centroid.
    pub torque_on_b: Vector3<f64>,
    /// Pairs closer than the cut-off.
    pub pairs: u64,
    /// Asperities kept per body (all of them with `brute_force`).
    pub sites: [usize; 2],
    /// Nodes tested at every level, both roles.
    pub nodes_tested: u64,
    /// Smallest asperity distance among the pairs (∞ without pairs).
    pub min_distance: f64,
    /// Non-fatal warnings.
    pub warnings: Vec<String>,
}

/// Whether the ball (centre `q` in the other's SH frame, radius `rho`) is proven outside the
/// surface of `map` (as `cap_clear` of the detection).
#[inline]
fn cap_clear(map: &RadialMap, q: &Vector3<f64>, rho: f64) -> bool {
    let d = q.norm();
    if d <= rho {
        return false;
    }
    if d - rho > map.max() * (1.0 + 1e-12) {
        return true;
    }
    let alpha = (rho / d).min(1.0).asin() * (1.0 + 1e-12);
    d - rho > map.max_over_cap(&[q.x, q.y, q.z], alpha) * (1.0 + 1e-12)
}

struct Frame {
    origin: Vector3<f64>,
    rot: Matrix3<f64>,
}

impl Frame {
    #[inline]
    fn world(&self, p: &[f64; 3]) -> Vector3<f64> {
        self.origin + self.rot * Vector3::new(p[0], p[1], p[2])
    }
    #[inline]
    fn local(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.rot.tr_mul(&(x - self.origin))
    }
}

/// Sites of `me` within `cutoff` of `other` (hierarchically, or all with `brute`); returns the
/// number of nodes tested.
#[allow(clippy::too_many_arguments)]
fn select(
    me: &RigidShape,
    fm: &Frame,
    other: &RigidShape,
    fo: &Frame,
    cutoff: f64,
    brute: bool,
    sc: &mut AsperityScratch,
    role: usize,
) -> u64 {
    let top = me.top();
    let mut sites = std::mem::take(&mut sc.sites[role]);
    sites.clear();
    if brute {
        sites.extend(top.nodes.nodes.iter().map(|n| Site {
            point: fm.world(&n.point),
            area: n.area,
        }));
        sc.sites[role] = sites;
        return top.nodes.len() as u64;
    }
    let omap = &other.top().map;
    let levels = me.levels();
    let nl = levels.len();
    let first = (0..nl)
        .find(|&j| levels[j].degree > 0 || j + 1 == nl)
        .unwrap_or(nl - 1);
    let mut tested = 0u64;
    sc.cand.clear();
    sc.cand.extend(0..levels[first].nodes.len() as u32);
    for j in first..nl {
        let lv = &levels[j];
        if j + 1 == nl {
            for &i in &sc.cand {
                let n = &lv.nodes.nodes[i as usize];
                let x = fm.world(&n.point);
                if !cap_clear(omap, &fo.local(&x), cutoff) {
                    sites.push(Site {
                        point: x,
                        area: n.area,
                    });
                }
            }
            tested += sc.cand.len() as u64;
            break;
        }
        // survivors' cells select the next level's nodes (each once: generation stamps)
        let nxt = &levels[j + 1].nodes;
        if sc.stamp.len() < nxt.len() {
            sc.stamp.resize(nxt.len(), 0);
        }
        sc.generation = sc.generation.wrapping_add(1);
        if sc.generation == 0 {
            sc.stamp.iter_mut().for_each(|s| *s = 0);
            sc.generation = 1;
        }
        let g = sc.generation;
        sc.next.clear();
        for &i in &sc.cand {
            let n = &lv.nodes.nodes[i as usize];
            let c = fm.world(&n.ball_centre);
            if cap_clear(omap, &fo.local(&c), n.ball_radius + cutoff) {
                continue;
            }
            let (stamp, next) = (&mut sc.stamp, &mut sc.next);
            nxt.for_each_meeting(&n.cell, |k| {
                if stamp[k] != g {
                    stamp[k] = g;
                    next.push(k as u32);
                }
            });
        }
        tested += sc.cand.len() as u64;
        std::mem::swap(&mut sc.cand, &mut sc.next);
    }
    sc.sites[role] = sites;
    tested
}

/// The paper's Lennard-Jones interaction between the asperities of two particles at body
/// poses `pose_a`, `pose_b` (module docs; U = Σ_i Σ_j a_i a_j φ(|x_i − y_j|) over the pairs
/// closer than the cut-off).
pub fn lj_pair_forces(
    a: &RigidShape,
    pose_a: &Pose,
    b: &RigidShape,
    pose_b: &Pose,
    law: &LjPair,
    brute_force: bool,
    sc: &mut AsperityScratch,
) -> Result<LjPairResult, DemError> {
    if !(pose_a.is_finite() && pose_b.is_finite()) {
        return Err(DemError::NonFinite("a pose is not finite".into()));
    }
    let rc = law.cutoff();
    let (oa, ma) = a.sh_frame(pose_a);
    let (ob, mb) = b.sh_frame(pose_b);
    let reach = a.max_radius_about_origin() + b.max_radius_about_origin() + rc;
    let mut res = LjPairResult {
        min_distance: f64::INFINITY,
        ..Default::default()
    };
    let d = ob - oa;
    if d.norm_squared() > reach * reach {
        return Ok(res);
    }
    let fa = Frame {
        origin: oa,
        rot: ma,
    };
    let fb = Frame {
        origin: ob,
        rot: mb,
    };
    res.nodes_tested = select(a, &fa, b, &fb, rc, brute_force, sc, 0)
        + select(b, &fb, a, &fa, rc, brute_force, sc, 1);
    res.sites = [sc.sites[0].len(), sc.sites[1].len()];
    let (ca, cb) = (pose_a.position, pose_b.position);
    let rc2 = rc * rc;
    let mut acc = Acc {
        min_r: f64::INFINITY,
        ..Default::default()
    };
    let pair = |x: &Site, y: &Site, acc: &mut Acc| {
        let dv = y.point - x.point;
        let r2 = dv.norm_squared();
        if r2 >= rc2 {
            return;
        }
        let r = r2.sqrt();
        let w = x.area * y.area;
        let (phi, dphi) = law.potential(r);
        acc.energy += w * phi;
        acc.pairs += 1;
        acc.min_r = acc.min_r.min(r);
        if r > 0.0 {
            let f = dv * (-w * dphi / r);
            acc.force += f;
            acc.torque_b += (y.point - cb).cross(&f);
            acc.torque_a -= (x.point - ca).cross(&f);
        }
    };
    let (sa, sb) = (&sc.sites[0], &sc.sites[1]);
    if brute_force {
        for x in sa {
            for y in sb {
                pair(x, y, &mut acc);
            }
        }
    } else if !sa.is_empty() && !sb.is_empty() {
        // cell list of B's sites in the plane across the line of centres, cells ≥ r_c
        let e = if d.norm() > 0.0 {
            d.normalize()
        } else {
            Vector3::z()
        };
        let (t1, t2) = tangent_basis(&e);
        sc.plane.clear();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for y in sb {
            let p = [y.point.dot(&t1), y.point.dot(&t2)];
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
            sc.plane.push(p);
        }
        const MAX_CELLS: f64 = 512.0;
        let cell = rc
            .max((hi[0] - lo[0]) / MAX_CELLS)
            .max((hi[1] - lo[1]) / MAX_CELLS);
        let nx = ((hi[0] - lo[0]) / cell) as usize + 1;
        let ny = ((hi[1] - lo[1]) / cell) as usize + 1;
        let idx = |p: &[f64; 2]| -> (i64, i64) {
            (
                ((p[0] - lo[0]) / cell).floor() as i64,
                ((p[1] - lo[1]) / cell).floor() as i64,
            )
        };
        sc.start.clear();
        sc.start.resize(nx * ny + 1, 0);
        for p in &sc.plane {
            let (i, j) = idx(p);
            let (i, j) = ((i as usize).min(nx - 1), (j as usize).min(ny - 1));
            sc.start[j * nx + i + 1] += 1;
        }
        for k in 0..nx * ny {
            sc.start[k + 1] += sc.start[k];
        }
        sc.items.clear();
        sc.items.resize(sb.len(), 0);
        sc.fill.clear();
        sc.fill.extend_from_slice(&sc.start[..nx * ny]);
        for (m, p) in sc.plane.iter().enumerate() {
            let (i, j) = idx(p);
            let (i, j) = ((i as usize).min(nx - 1), (j as usize).min(ny - 1));
            let k = j * nx + i;
            sc.items[sc.fill[k] as usize] = m as u32;
            sc.fill[k] += 1;
        }
        for x in sa {
            let (i, j) = idx(&[x.point.dot(&t1), x.point.dot(&t2)]);
            for jj in (j - 1).max(0)..=(j + 1).min(ny as i64 - 1) {
                for ii in (i - 1).max(0)..=(i + 1).min(nx as i64 - 1) {
                    let k = jj as usize * nx + ii as usize;
                    for &m in &sc.items[sc.start[k] as usize..sc.start[k + 1] as usize] {
                        pair(x, &sb[m as usize], &mut acc);
                    }
                }
            }
        }
    }
    res.energy = acc.energy;
    res.force_on_b = acc.force;
    res.force_on_a = -acc.force;
    res.torque_on_a = acc.torque_a;
    res.torque_on_b = acc.torque_b;
    res.pairs = acc.pairs;
    res.min_distance = acc.min_r;
    let dp = a.top().nodes.spacing.max(b.top().nodes.spacing);
    if acc.pairs > 0 && dp > law.sigma() {
        // docs/contact.md: errors ≈ 2e-3 need d_p ≈ 0.65 σ (N_p = 192 at σ = 0.05 r̄)
        res.warnings.push(format!(
            "node spacing {dp:.3e} > sigma {:.3e}: the asperity sum is far from converged (use a higher density)",
            law.sigma()
        ));
    }
    if acc.min_r < super::super::law::lj_pair::INNER * law.sigma() {
        res.warnings.push(format!(
            "asperities {:.3e} apart, closer than 0.8 sigma: the core is the potential's quadratic continuation",
            acc.min_r
        ));
    }
    Ok(res)
}

#[derive(Default)]
struct Acc {
    energy: f64,
    force: Vector3<f64>,
    torque_a: Vector3<f64>,
    torque_b: Vector3<f64>,
    pairs: u64,
    min_r: f64,
}
