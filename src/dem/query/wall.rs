//! Particle–wall contact: planes (particles on the side the normal points to) and cylinders
//! (particles inside, the surface optionally turning about the axis: a rotating drum).
//!
//! One contact per particle and wall, whose elastic energy is U(V) of the overlap volume V of
//! the particle with the wall's outside (the half-space behind a plane, the exterior of a
//! cylinder): a continuous function of the pose, with no events at V > 0, so that the force
//! and torque, −U'(V) ∂V/∂x and −U'(V) ∂V/∂θ of the same discrete V, conserve energy
//! (docs/contact.md, "Walls"). V is the divergence theorem on the particle's surface,
//! V = ∫_{∂B ∩ wall} F·n dS, with a field F of divergence 1 that vanishes on the wall
//! (plane: F = −d n, d the depth behind the plane; cylinder of radius R_c: F = g(ρ) ρ̂,
//! g = ρ/2 − R_c²/(2ρ)), summed over fixed body-frame vector area elements of the degree-N
//! surface ([`WallQuadrature`], planned once per shape and degree), each element's cut
//! smoothed over a band of its own size (C¹ in the pose). Volume law: U = k V^m; the other
//! laws: U(δ_eq) of the sphere of radius R* (1/R* = 1/r̄ + 2 H_wall, fixed per shape),
//! V = π R* δ_eq² (so a sphere on a plane keeps Hertz to O(δ/R)).

use crate::dem::law::{ContactModel, PatchGeometry, TangentialSpring, hertz_radius};
use crate::dem::rigid_shape::RigidShape;
use crate::math::GaussLegendre;
use crate::math::eval::Derivs2;
use crate::math::ring_eval::{Longitudes, RingEvaluator, RingValues};
use crate::shape::local_geometry::from_derivs;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A wall in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Wall {
    /// Plane through `point` with unit `normal` pointing into the domain.
    Plane {
        /// A point of the plane (m, world).
        point: Vector3<f64>,
        /// Unit normal into the domain.
        normal: Vector3<f64>,
    },
    /// Inside of a cylinder of `radius` about the line through `point` along unit `axis`,
    /// its surface turning at `omega` rad/s about `axis`.
    Cylinder {
        /// A point of the axis (m, world).
        point: Vector3<f64>,
        /// Unit axis direction.
        axis: Vector3<f64>,
        /// Radius (m).
        radius: f64,
        /// Angular velocity of the surface about `axis` (rad/s).
        omega: f64,
    },
}

/// Fixed body-frame vector area elements of a shape's degree-N surface, for the wall overlap
/// volume: directions u on a reduced product grid in the SH frame (Gauss–Legendre rings in
/// cos θ, on each ring [`ring_longitudes`] uniform longitudes: elements about as long as wide
/// everywhere, also at the poles), surface points p = o + r(u) u and vector areas
/// n dS = r²/(u·n) n dΩ (exact for a star surface: Σ p·a/3 is the volume to the grid's
/// accuracy). The elements are also grouped into blocks ([`ElementBlocks`], built with them)
/// whose bounds let [`Wall::overlap`] skip the elements that cannot reach the wall: the
/// public fields are read-only after the build (editing them would leave the blocks stale).
#[derive(Debug, Clone)]
pub struct WallQuadrature {
    /// Surface points relative to the centroid (body frame, m).
    pub points: Vec<Vector3<f64>>,
    /// Outward vector area elements (body frame, m²).
    pub areas: Vec<Vector3<f64>>,
    /// Per element (ρ², H, C, reach): ρ² = |a|/π (the disc of its area), H the surface's mean
    /// curvature there, C = (k₁² + k₂²)/16 − k₁k₂/24 (the spread of the curvature term over
    /// the disc), and the depth below which the element is clear of the wall at any pose.
    pub cells: Vec<[f64; 4]>,
    /// Per element the cut's pose-independent numbers (|a|, √ρ², H ρ²/4, ρ⁴C − ρ²), computed
    /// once here by the same expressions the per-call code used (the same bits).
    consts: Vec<[f64; 4]>,
    /// The grid: rings in cos θ, longitudes on the equator.
    pub grid: (usize, usize),
    /// Longitudes of each ring, pole to pole (elements are stored ring by ring).
    pub ring_lons: Vec<usize>,
    /// The elements' blocks and their bounds (derived from `points` and `cells`).
    blocks: ElementBlocks,
    /// Unique per build (clones share it: same elements), for [`WallWindow`]s.
    id: u64,
}

/// Rings per block group of [`ElementBlocks`].
const BLOCK_RINGS: usize = 4;
/// Longitudes per block (about) on a group's longest ring; at most 64 blocks per group.
const BLOCK_LONS: usize = 4;

/// The elements of a [`WallQuadrature`] in blocks for culling: groups of [`BLOCK_RINGS`]
/// consecutive rings, each cut into longitude sectors of about [`BLOCK_LONS`] elements on its
/// longest ring; a block (group × sector) is one contiguous index range per ring. Its bound:
/// a centre c and the radii r_p = max |p_k − c|, r_r = max (|p_k − c| + reach_k) over its
/// elements (+∞ if any of them is not finite, −∞ for an empty block).
#[derive(Debug, Clone, Default)]
struct ElementBlocks {
    groups: Vec<BlockGroup>,
    bounds: Vec<BlockBound>,
    /// Per ring of a group, its sectors' start indices and the ring's end (sectors + 1 each).
    cuts: Vec<u32>,
    /// max |p_k| + max r_r (finite values): the scale of the culling tests' round-off margin.
    scale: f64,
    /// max |c| + r_p over the finite blocks: a bound of |p_k| of every element a test can skip.
    pmax: f64,
}

#[derive(Debug, Clone, Copy)]
struct BlockGroup {
    rings: u32,
    sectors: u32,
    block0: u32,
    cut0: u32,
}

#[derive(Debug, Clone, Copy)]
struct BlockBound {
    c: Vector3<f64>,
    rp: f64,
    rr: f64,
}

impl BlockGroup {
    /// The element range of sector `j` on ring `i` of the group.
    #[inline]
    fn range(&self, cuts: &[u32], i: usize, j: usize) -> std::ops::Range<usize> {
        let b = self.cut0 as usize + i * (self.sectors as usize + 1) + j;
        cuts[b] as usize..cuts[b + 1] as usize
    }
}

impl ElementBlocks {
    /// Calls `element(k)` in index order for the elements of every block whose bound may
    /// reach the band: not proved clear by t + κ r_r < `thr` (−tol; a window's −tol − A; t =
    /// `depth` of its centre, κ the caller's Lipschitz bound of the depth in the body-frame
    /// point, ≥ 1; NaN: visited), and `group(g, mask)` for each group with visited sectors.
    /// Returns the largest t + κ r_p of the skipped blocks (a bound of their depths) and that
    /// block (group, sector).
    #[inline(always)]
    fn visit(
        &self,
        kappa: f64,
        thr: f64,
        depth: impl Fn(&Vector3<f64>) -> f64,
        mut element: impl FnMut(usize),
        mut group: impl FnMut(usize, u64),
    ) -> (f64, (usize, usize)) {
        let mut ub = f64::NEG_INFINITY;
        let mut top = (usize::MAX, 0);
        for (gi, g) in self.groups.iter().enumerate() {
            let bounds = &self.bounds[g.block0 as usize..(g.block0 + g.sectors) as usize];
            let mut mask = 0u64;
            for (j, b) in bounds.iter().enumerate() {
                let t = depth(&b.c);
                if t + kappa * b.rr < thr {
                    let u = t + kappa * b.rp;
                    if u > ub {
                        (ub, top) = (u, (gi, j));
                    }
                } else {
                    mask |= 1 << j;
                }
            }
            if mask == 0 {
                continue;
            }
            group(gi, mask);
            for i in 0..g.rings as usize {
                let mut mm = mask;
                while mm != 0 {
                    let j = mm.trailing_zeros() as usize;
                    mm &= mm - 1;
                    for k in g.range(&self.cuts, i, j) {
                        element(k);
                    }
                }
            }
        }
        (ub, top)
    }

    /// The skipped blocks of [`ElementBlocks::visit`] (same `kappa`, `thr`, `depth`) whose
    /// depth bound t + κ r_p is not below `max_depth` − tol: their elements' `depth_of(k)`
    /// into `max_depth`; the block `top` of the largest bound first (the max does not depend
    /// on the order; it raises `max_depth` early so that fewer blocks pass).
    #[allow(clippy::too_many_arguments)]
    fn deepest_skipped(
        &self,
        kappa: f64,
        thr: f64,
        tol: f64,
        depth: impl Fn(&Vector3<f64>) -> f64,
        depth_of: impl Fn(usize) -> f64,
        top: (usize, usize),
        max_depth: &mut f64,
    ) {
        if let Some(g) = self.groups.get(top.0) {
            for i in 0..g.rings as usize {
                for k in g.range(&self.cuts, i, top.1) {
                    *max_depth = max_depth.max(depth_of(k));
                }
            }
        }
        for (gi, g) in self.groups.iter().enumerate() {
            let bounds = &self.bounds[g.block0 as usize..(g.block0 + g.sectors) as usize];
            for (j, b) in bounds.iter().enumerate() {
                let t = depth(&b.c);
                if (gi, j) == top
                    || !below(t + kappa * b.rr, thr)
                    || t + kappa * b.rp + tol < *max_depth
                {
                    continue;
                }
                for i in 0..g.rings as usize {
                    for k in g.range(&self.cuts, i, j) {
                        *max_depth = max_depth.max(depth_of(k));
                    }
                }
            }
        }
    }

    /// Calls `element(k)` in index order for the elements of a window's blocks (`groups`:
    /// (group, sector mask), groups in increasing order).
    #[inline(always)]
    fn visit_window(&self, groups: &[(u32, u64)], mut element: impl FnMut(usize)) {
        for &(gi, mask) in groups {
            let g = &self.groups[gi as usize];
            for i in 0..g.rings as usize {
                let mut mm = mask;
                while mm != 0 {
                    let j = mm.trailing_zeros() as usize;
                    mm &= mm - 1;
                    for k in g.range(&self.cuts, i, j) {
                        element(k);
                    }
                }
            }
        }
    }

    /// The blocks outside a window (`groups` of [`ElementBlocks::visit_window`]) whose depth
    /// bound t + κ r_p at this pose is not below `max_depth` − tol: their elements'
    /// `depth_of(k)` into `max_depth` (the max does not depend on the order).
    fn deepest_outside(
        &self,
        groups: &[(u32, u64)],
        kappa: f64,
        tol: f64,
        depth: impl Fn(&Vector3<f64>) -> f64,
        depth_of: impl Fn(usize) -> f64,
        max_depth: &mut f64,
    ) {
        let mut w = groups.iter().peekable();
        for (gi, g) in self.groups.iter().enumerate() {
            let mask = w.next_if(|x| x.0 as usize == gi).map_or(0, |x| x.1);
            let bounds = &self.bounds[g.block0 as usize..(g.block0 + g.sectors) as usize];
            for (j, b) in bounds.iter().enumerate() {
                if mask >> j & 1 == 1 || depth(&b.c) + kappa * b.rp + tol < *max_depth {
                    continue;
                }
                for i in 0..g.rings as usize {
                    for k in g.range(&self.cuts, i, j) {
                        *max_depth = max_depth.max(depth_of(k));
                    }
                }
            }
        }
    }

    fn build(points: &[Vector3<f64>], cells: &[[f64; 4]], ring_lons: &[usize]) -> Self {
        let mut out = ElementBlocks::default();
        let mut ring0 = 0usize; // first element of the group's first ring
        for lons in ring_lons.chunks(BLOCK_RINGS) {
            let longest = lons.iter().copied().max().unwrap_or(0);
            let sectors = (longest / BLOCK_LONS).clamp(1, 64);
            let g = BlockGroup {
                rings: lons.len() as u32,
                sectors: sectors as u32,
                block0: out.bounds.len() as u32,
                cut0: out.cuts.len() as u32,
            };
            let mut start = ring0;
            for &nl in lons {
                for j in 0..=sectors {
                    out.cuts.push((start + j * nl / sectors) as u32);
                }
                start += nl;
            }
            for j in 0..sectors {
                let ks = || (0..lons.len()).flat_map(|i| g.range(&out.cuts, i, j));
                let (mut lo, mut hi) = (
                    Vector3::repeat(f64::INFINITY),
                    Vector3::repeat(-f64::INFINITY),
                );
                let mut finite = true;
                for k in ks() {
                    finite &= points[k].iter().all(|v| v.is_finite()) && cells[k][3].is_finite();
                    lo = lo.inf(&points[k]);
                    hi = hi.sup(&points[k]);
                }
                let mut b = BlockBound {
                    c: Vector3::zeros(),
                    rp: f64::NEG_INFINITY,
                    rr: f64::NEG_INFINITY,
                };
                if !finite {
                    (b.rp, b.rr) = (f64::INFINITY, f64::INFINITY);
                } else if lo.x <= hi.x {
                    b.c = 0.5 * (lo + hi);
                    for k in ks() {
                        let r = (points[k] - b.c).norm();
                        b.rp = b.rp.max(r);
                        b.rr = b.rr.max(r + cells[k][3]);
                    }
                    // round-off of the radii: the tests' margin covers it, this is cheap extra
                    b.rp *= 1.0 + 1e-12;
                    b.rr *= 1.0 + 1e-12;
                    out.scale = out.scale.max(b.c.norm() + b.rr);
                    out.pmax = out.pmax.max((b.c.norm() + b.rp) * (1.0 + 1e-12));
                }
                out.bounds.push(b);
            }
            out.groups.push(g);
            ring0 = start;
        }
        out
    }
}

/// A wall window's allowance A as a multiple of the quadrature's block scale (≈ the
/// particle's bounding radius): the bound of the elements' depth change since the anchor
/// pose up to which the window's blocks are reused ([`Wall::overlap_in_window`]).
const WINDOW_ALLOWANCE: f64 = 2e-3;
/// Block groups a [`WallWindow`] holds at most (a window needing more is not kept).
const WINDOW_GROUPS: usize = 12;

/// The blocks of a [`WallQuadrature`] that may reach a wall's band while the particle's motion
/// relative to the wall since the anchor pose changes no element's depth by more than the
/// allowance ([`Wall::overlap_in_window`]; docs/contact.md, "Session 14"). Not in restart
/// files: a restart renews it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallWindow {
    /// [`WallQuadrature`] id and the wall it was made for.
    quad: u64,
    wall: Wall,
    /// Anchor pose: plane (s, m = Rᵀn), drum (x − point, R).
    s: f64,
    v: Vector3<f64>,
    rot: Matrix3<f64>,
    /// A, the anchor's tol, and the largest depth bound t + κ r_p of the blocks left out.
    allowance: f64,
    tol: f64,
    ub: f64,
    /// (group, sector mask) of the blocks kept, groups in increasing order.
    n: u8,
    groups: [(u32, u64); WINDOW_GROUPS],
}

/// Running sums of the plane branch of [`Wall::overlap`] (body frame).
#[derive(Default)]
struct PlaneSums {
    v: f64,
    gs: f64,
    pv: Vector3<f64>,
    mom: Vector3<f64>,
    count: u32,
}

impl PlaneSums {
    /// The sums as the overlap's volume, gradients and moment (world frame; wall normal
    /// `normal`, body → world `rot`).
    fn write(&self, normal: &Vector3<f64>, rot: &Matrix3<f64>, o: &mut WallOverlap) {
        o.volume = self.v;
        o.grad_x = normal * self.gs;
        o.grad_theta = (rot * self.pv).cross(normal);
        o.moment = rot * self.mom;
        o.elements = self.count;
    }
}

/// The drum's culling terms at offset `x0` (grain SH origin − axis point) and rotation `rot`:
/// ‖P⊥‖ = max(1, |1 − |axis|²|), the Lipschitz bound κ = max(1, ‖R‖₂‖P⊥‖) of an element's
/// depth in its body-frame point (ρ_k ≤ ρ(y_c) + ‖P⊥‖ ‖R‖ |p_k − c|), and the round-off
/// tolerance of the block tests (1e-9 × the terms' scale; `scale`: the blocks' bounding scale).
fn cylinder_culling(
    rot: &Matrix3<f64>,
    axis: &Vector3<f64>,
    x0: &Vector3<f64>,
    rc: f64,
    scale: f64,
) -> (f64, f64, f64) {
    let a2 = axis.norm_squared();
    let pperp = (1.0f64).max((1.0 - a2).abs());
    let kappa = (spectral_bound(rot) * pperp).max(1.0);
    let tol = 1e-9 * ((1.0 + a2) * (x0.norm() + kappa * scale) + rc.abs());
    (pperp, kappa, tol)
}

/// Depth ρ − R of body-frame point `p` behind the drum wall (> 0: outside the drum's radius).
#[inline]
fn cylinder_depth(
    x0: &Vector3<f64>,
    rot: &Matrix3<f64>,
    axis: &Vector3<f64>,
    rc: f64,
    p: &Vector3<f64>,
) -> f64 {
    let y = x0 + rot * p;
    (y - axis * axis.dot(&y)).norm() - rc
}

/// Element `k` of the plane branch of [`Wall::overlap`] (wall at signed distance `s` of the
/// centroid, body-frame normal `m`): its depth into `max_depth`, its terms into `acc`.
#[inline(always)]
fn plane_element(
    q: &WallQuadrature,
    k: usize,
    s: f64,
    m: &Vector3<f64>,
    acc: &mut PlaneSums,
    max_depth: &mut f64,
) {
    let p = &q.points[k];
    let d = -s - m.dot(p);
    *max_depth = max_depth.max(d);
    let cell = &q.cells[k];
    if d <= -cell[3] {
        return;
    }
    let a = &q.areas[k];
    let pre = &q.consts[k];
    let ma = m.dot(a);
    let b = pre[0];
    let (sv, sd, smu) = cut(d, ma / b, cell, pre);
    if sv == 0.0 && sd == 0.0 {
        return;
    }
    let f = -sv * ma;
    acc.v += f;
    acc.gs += sd * ma;
    // ∂f/∂θ = [S_d (m·a) p − (S + μ S_μ) a] × m (body), μ = m·a/|a|
    acc.pv += p * (sd * ma) - a * (sv + ma / b * smu);
    acc.mom += p * f;
    acc.count += 1;
}

/// Element `k` of the cylinder branch of [`Wall::overlap`] (centroid − axis point `x0`, unit
/// `axis`, radius `rc`): its depth and terms into `o`.
#[inline(always)]
fn cylinder_element(
    q: &WallQuadrature,
    k: usize,
    x0: &Vector3<f64>,
    rot: &Matrix3<f64>,
    axis: &Vector3<f64>,
    rc: f64,
    o: &mut WallOverlap,
) {
    let r = rot * q.points[k];
    let y = x0 + r;
    let yp = y - axis * axis.dot(&y);
    let rho = yp.norm();
    let d = rho - rc;
    o.max_depth = o.max_depth.max(d);
    let cell = &q.cells[k];
    if d <= -cell[3] || rho <= 0.0 {
        return;
    }
    let big_a = rot * q.areas[k];
    let b = big_a.norm();
    let nu = big_a / b;
    let rh = yp / rho;
    let mu = rh.dot(&nu);
    // the cut's μ is the wall normal's (−ρ̂) cosine with ν
    let (sv, sd, smu) = cut(d, -mu, cell, &q.consts[k]);
    if sv == 0.0 && sd == 0.0 {
        return;
    }
    let smu = -smu;
    let af = (rho + rc) / (2.0 * rho * rho);
    let da = -(rho + 2.0 * rc) / (2.0 * rho * rho * rho);
    let fv = yp * af;
    let qa = fv.dot(&big_a);
    let f = sv * qa;
    let ap = big_a - axis * axis.dot(&big_a);
    // ∂μ/∂y = (ν⊥ − ρ̂ μ)/ρ, ∂μ/∂θ (ν fixed in the body) adds ν × ρ̂
    let nup = nu - axis * axis.dot(&nu);
    let dmu = (nup - rh * mu) / rho;
    // ∂f/∂y = S' (F·A) ρ̂ + S (∂F/∂y)ᵀ A + (F·A) ∂S/∂μ ∂μ/∂y,
    // ∂F/∂y = a P⊥ + a' ρ ρ̂ ρ̂ᵀ
    let gy = rh * (sd * qa) + (ap * af + rh * (da * rho * rh.dot(&big_a))) * sv + dmu * (qa * smu);
    o.volume += f;
    o.grad_x += gy;
    o.grad_theta += r.cross(&gy) + big_a.cross(&(fv * sv)) + nu.cross(&rh) * (qa * smu);
    o.moment += r * f;
    o.elements += 1;
}

/// a < b (false if either is NaN: a culling test that fails to prove visits).
#[inline(always)]
fn below(a: f64, b: f64) -> bool {
    a < b
}

/// An upper bound of the spectral norm of `a` (√ of the largest absolute row sum of aᵀa).
fn spectral_bound(a: &Matrix3<f64>) -> f64 {
    let g = a.transpose() * a;
    let row = (0..3)
        .map(|i| g.row(i).iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    row.sqrt() * (1.0 + 1e-12)
}

/// Default grid (rings, longitudes on the equator) for a degree-N shape: 2(N + 1) rings, at
/// least 72, and twice as many longitudes (72 × 144 reduced: 6812 elements up to degree 35);
/// `SHTOOL_WALL_QUADRATURE=RINGS,LONS` overrides it (studies).
pub fn wall_grid(degree: usize) -> (usize, usize) {
    static OVERRIDE: std::sync::OnceLock<Option<(usize, usize)>> = std::sync::OnceLock::new();
    let o = *OVERRIDE.get_or_init(|| {
        let s = std::env::var("SHTOOL_WALL_QUADRATURE").ok()?;
        let (a, b) = s.split_once(',')?;
        let (a, b) = (a.trim().parse().ok()?, b.trim().parse().ok()?);
        (a >= 2 && b >= 3).then_some((a, b))
    });
    o.unwrap_or_else(|| {
        let nt = (2 * (degree + 1)).max(72);
        (nt, 2 * nt)
    })
}

/// Longitudes of the ring at sin θ = `st` of a grid with `lons` on the equator:
/// ⌈lons sin θ⌉ + 2 (at most `lons`), so that an element's width sin θ · 2π/n is about its
/// height ≈ π/rings (a full-length ring near a pole has elements 1/sin θ times longer than
/// wide, too thin for the cut's disc: a sphere's cap on the grid's pole was 8.8 % off at
/// δ/R = 3e-3); the + 2 keeps the polar rings' Fourier sums exact enough for the surface's
/// orders there (a fully submerged grain's volume to ≤ 1.3e-10 at degree 20, 4e-9 without).
pub fn ring_longitudes(lons: usize, st: f64) -> usize {
    ((lons as f64 * st).ceil() as usize + 2).min(lons)
}

/// An element's mean curvature H and C = (k₁² + k₂²)/16 − k₁k₂/24 of the surface point `g`;
/// (0, 0) where r ≤ 0 (no surface).
fn element_curvature(g: &crate::shape::local_geometry::SurfacePoint) -> (f64, f64) {
    if g.radius.is_nan() || g.radius <= 0.0 {
        return (0.0, 0.0);
    }
    let [k1, k2] = g.principal_curvatures;
    (
        g.mean_curvature,
        (k1 * k1 + k2 * k2) / 16.0 - k1 * k2 / 24.0,
    )
}

/// The longitude tables of every ring of the grid `grid` (rings, longitudes; ring sizes
/// `ring_lons`) at order `lmax`, kept per (grid, order) for the last 8 of them. The shared
/// cache of `Longitudes::centred` clears itself past 64 tables: above degree 35 every degree
/// has its own grid of 2(N + 1) rings (≥ 37 tables), so shapes of two such degrees planned in
/// turn re-planned all their tables (session 13: 7.4 and 14.5 ms a quadrature at degrees
/// 40 and 50, against 2.4 and 4.1 ms warm). The tables are the same either way.
fn ring_tables(
    ring_lons: &[usize],
    grid: (usize, usize),
    lmax: usize,
) -> Arc<Vec<Arc<Longitudes>>> {
    type Tables = Arc<Vec<Arc<Longitudes>>>;
    type Cache = std::sync::Mutex<Vec<((usize, usize, usize), Tables)>>;
    static CACHE: std::sync::OnceLock<Cache> = std::sync::OnceLock::new();
    let key = (grid.0, grid.1, lmax);
    let cache = CACHE.get_or_init(Default::default);
    if let Some(t) = cache
        .lock()
        .ok()
        .and_then(|c| c.iter().find(|(k, _)| *k == key).map(|(_, t)| t.clone()))
    {
        return t;
    }
    let t: Tables = Arc::new(
        ring_lons
            .iter()
            .map(|&nl| Longitudes::centred(nl, lmax, false))
            .collect(),
    );
    if let Ok(mut c) = cache.lock()
        && !c.iter().any(|(k, _)| *k == key)
    {
        if c.len() >= 8 {
            c.remove(0);
        }
        c.push((key, t.clone()));
    }
    t
}

impl WallQuadrature {
    /// The quadrature of `shape` on the default grid [`wall_grid`].
    pub fn of(shape: &RigidShape) -> Self {
        let (nt, np) = wall_grid(shape.degree());
        Self::with_grid(shape, nt, np)
    }

    /// The quadrature of `shape` on `rings` Gauss–Legendre rings with up to `lons` longitudes
    /// ([`ring_longitudes`]). The surface points, normals and curvatures come a ring at a time
    /// (`math::ring_eval`, `local_geometry::from_derivs`) in the SH frame's own (θ, φ): every
    /// ring has sin θ ≥ sin θ₁ ≈ 2.4/(rings + ½), far from the parametrisation's poles.
    pub fn with_grid(shape: &RigidShape, rings: usize, lons: usize) -> Self {
        let gl = GaussLegendre::new(rings.max(2));
        let lons = lons.max(3);
        let ring_lons: Vec<usize> = gl
            .sin_theta
            .iter()
            .map(|&st| ring_longitudes(lons, st))
            .collect();
        let total: usize = ring_lons.iter().sum();
        let m = shape.sh_to_body();
        let o = shape.sh_origin_body();
        let mut points = Vec::with_capacity(total);
        let mut areas = Vec::with_capacity(total);
        let mut cells = Vec::with_capacity(total);
        let mut ring = RingEvaluator::new(shape.coeffs());
        // one table order for all degrees up to rings/2 − 1: the rings' longitude tables are
        // shared by every shape of those degrees ([`ring_tables`] keeps them per grid)
        let lmax = shape.degree().max(gl.weights.len() / 2 - 1);
        let tables = ring_tables(&ring_lons, (gl.weights.len(), lons), lmax);
        let mut rv = RingValues::default();
        for (kr, &nl) in ring_lons.iter().enumerate() {
            let (ct, st) = (gl.cos_theta[kr], gl.sin_theta[kr]);
            let lon = &tables[kr];
            debug_assert_eq!(lon.len(), nl.max(1));
            ring.ring(ct, st, lon, true, &mut rv);
            let w = gl.weights[kr] * (2.0 * std::f64::consts::PI / nl as f64);
            for j in 0..nl {
                let (sp, cp) = lon.phi(j).sin_cos();
                let u = [st * cp, st * sp, ct];
                let d = Derivs2 {
                    r: rv.r[j],
                    r_t: rv.r_t[j],
                    r_p: rv.r_p[j],
                    r_tt: rv.r_tt[j],
                    r_tp: rv.r_tp[j],
                    r_pp: rv.r_pp[j],
                };
                let g = from_derivs(u, d);
                let nrm = Vector3::from(g.normal);
                let un = Vector3::from(u).dot(&nrm).max(1e-3);
                let a = m * nrm * (g.radius * g.radius / un * w);
                let rho2 = a.norm() / std::f64::consts::PI;
                let (h, c) = element_curvature(&g);
                let reach = 0.25 * h.abs() * rho2 + (0.75 * rho2.max(rho2 * rho2 * c)).sqrt();
                cells.push([rho2, h, c.max(0.0), reach * (1.0 + 1e-12)]);
                points.push(o + m * Vector3::from(g.point));
                areas.push(a);
            }
        }
        let blocks = ElementBlocks::build(&points, &cells, &ring_lons);
        let consts = areas
            .iter()
            .zip(&cells)
            .map(|(a, &[rho2, h, c, _])| {
                [
                    a.norm(),
                    rho2.sqrt(),
                    0.25 * h * rho2,
                    rho2 * rho2 * c - rho2,
                ]
            })
            .collect();
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        WallQuadrature {
            points,
            areas,
            cells,
            consts,
            grid: (gl.weights.len(), lons),
            ring_lons,
            blocks,
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no elements.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Σ p·a / 3: the enclosed volume by the divergence theorem (a check of the elements).
    pub fn enclosed_volume(&self) -> f64 {
        self.points
            .iter()
            .zip(&self.areas)
            .map(|(p, a)| p.dot(a))
            .sum::<f64>()
            / 3.0
    }
}

/// The overlap of a particle with a wall's outside, and its exact derivatives.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WallOverlap {
    /// Overlap volume V_h (m³).
    pub volume: f64,
    /// ∂V_h/∂x of the particle's centroid (m², world).
    pub grad_x: Vector3<f64>,
    /// ∂V_h/∂θ for a rotation of the particle about its centroid (m³, world).
    pub grad_theta: Vector3<f64>,
    /// Σ over the elements of their volume share × (point − centroid) (m⁴, world): the
    /// overlap's first moment about the centroid (exact along a plane).
    pub moment: Vector3<f64>,
    /// Deepest element depth behind the wall (m; negative: no element behind it).
    pub max_depth: f64,
    /// Elements in or near the wall (the smoothed band included).
    pub elements: u32,
}

/// An element's smoothed cut: max(d, 0) averaged over depths spread uniformly on
/// [d − ε, d + ε]: (S, ∂S/∂d, ∂S/∂ε), C¹ in d and ε.
#[inline]
fn ramp(d: f64, e: f64) -> (f64, f64, f64) {
    if d >= e {
        (d, 1.0, 0.0)
    } else if d <= -e {
        (0.0, 0.0, 0.0)
    } else {
        let t = d + e;
        let ie = 1.0 / e;
        (
            0.25 * t * t * ie,
            0.5 * t * ie,
            0.25 * (e - d) * t * ie * ie,
        )
    }
}

/// The share S(d, μ) of an element (`cell` of [`WallQuadrature::cells`]) whose point is at
/// depth d behind the wall, its unit normal at cos⁻¹ μ from the wall's normal (μ = n·ν for
/// a plane): with S, ∂S/∂d, ∂S/∂μ. Across the wall the element is the disc of its area
/// on the curved surface, d + σ x₁ + ½ μ xᵀ II x (σ = sqrt(1 − μ²)): its depths have mean
/// d̄ = d + μ H ρ²/4 and variance σ² ρ²/4 + μ² ρ⁴ C/4, taken as uniform on [d̄ − ε, d̄ + ε]
/// (exact for a sphere's cap inside one element); deeper than ε + ρ the point value d
/// returns, blended back by a smooth step. C¹ in the pose. `pre`: the element's
/// [`WallQuadrature::consts`] (√ρ², H ρ²/4 and ρ⁴C − ρ² of `cell`, computed once).
#[inline]
fn cut(d: f64, mu: f64, cell: &[f64; 4], pre: &[f64; 4]) -> (f64, f64, f64) {
    let [rho2, _, c, _] = *cell;
    let [_, l, ddb, q4] = *pre;
    let db = d + mu * ddb;
    let e2 = 0.75 * ((1.0 - mu * mu) * rho2 + mu * mu * rho2 * rho2 * c);
    let (r, rd, rmu) = if e2 > 1e-30 * rho2 {
        let e = e2.sqrt();
        let de = 0.75 * mu * q4 / e;
        let (r, rd, re) = ramp(db, e);
        let u = (db - e) / l;
        if u <= 0.0 {
            (r, rd, rd * ddb + re * de)
        } else {
            // blend Δ = d − d̄ back in: S = ramp + Δ β(u), β = 3u² − 2u³
            let delta = -mu * ddb;
            let (b, bu) = if u >= 1.0 {
                (1.0, 0.0)
            } else {
                (u * u * (3.0 - 2.0 * u), 6.0 * u * (1.0 - u))
            };
            (
                r + delta * b,
                rd + delta * bu / l,
                rd * ddb + re * de - ddb * b + delta * bu * (ddb - de) / l,
            )
        }
    } else if db > 0.0 {
        (d, 1.0, 0.0)
    } else {
        (0.0, 0.0, 0.0)
    };
    (r, rd, rmu)
}

/// The wall-contact state carried between steps: one tangential spring per particle–wall
/// pair.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WallCache {
    /// The tangential (and rolling) spring, `None` out of contact.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spring: Option<TangentialSpring>,
    /// Restart files before session 9 carried one spring per local maximum of the
    /// penetration; read only: the first one's spring continues (never written).
    #[serde(default, skip_serializing)]
    pub patches: Vec<WallPatch>,
    /// Last evaluation's (U, elastic force, elastic torque, centroid, rotation), for the
    /// work audit of `SHTOOL_PAIRDEBUG` (not in restart files).
    #[serde(skip)]
    pub last: Option<Audit>,
    /// The overlap's block window ([`Wall::overlap_in_window`]; not in restart files).
    #[serde(skip)]
    pub window: Option<WallWindow>,
}

/// One per-maximum wall patch of restart files before session 9 (read only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WallPatch {
    /// Body-frame direction of the patch's deepest point (unused now).
    pub dir: [f64; 3],
    /// Its tangential spring.
    pub spring: TangentialSpring,
}

/// Result of one particle–wall evaluation (force and torque on the particle, torque about its
/// centroid).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WallResult {
    /// Whether the particle touches the wall (V_h > 0).
    pub in_contact: bool,
    /// Force on the particle (N, world).
    pub force: Vector3<f64>,
    /// Torque on the particle about its centroid (N m, world).
    pub torque: Vector3<f64>,
    /// Normal force magnitude (elastic + damping, N).
    pub normal_force: f64,
    /// Normal force × slip length this step (N m): Archard's F_n·l_t.
    pub normal_slip: f64,
    /// Contacts: 1 in contact, else 0.
    pub patches: u32,
    /// Elastic energy U(V) of the normal law.
    pub elastic_energy: f64,
    /// Energy of the tangential spring (part of the tangential work, not of `elastic_energy`).
    pub tangential_energy: f64,
    /// Damping work estimate this step.
    pub damping_dissipated: f64,
    /// Sliding loss this step.
    pub friction_dissipated: f64,
    /// Deepest surface sample behind the wall (m; ≤ 0: none behind it).
    pub max_penetration: f64,
    /// Overlap volume V_h (m³).
    pub volume: f64,
    /// ΔU + ½(F_el + F_el,last)·Δx + ½(T_el + T_el,last)·Δθ since the last evaluation (J): the
    /// elastic work's departure from −ΔU by the trapezoid rule, O(h³) per step for a potential
    /// (0 at the first evaluation or without motion).
    pub work_residual: f64,
    /// The non-conservative part of `force` (damping + tangential).
    pub nc_force: Vector3<f64>,
    /// Its torque about the centroid.
    pub nc_torque: Vector3<f64>,
    /// Power of the wall on the particle: the non-conservative force · surface velocity at
    /// the contact point, plus the rolling couple · the wall's angular velocity (W; 0 for a
    /// fixed wall). The elastic force does no work on a turning cylinder: V does not change
    /// when the wall turns about its axis.
    pub wall_power: f64,
}

impl Wall {
    /// Signed gap of world point `x` (negative inside the wall) and the wall's unit normal
    /// there (pointing into the domain).
    #[inline]
    pub fn gap(&self, x: &Vector3<f64>) -> (f64, Vector3<f64>) {
        match *self {
            Wall::Plane { point, normal } => ((x - point).dot(&normal), normal),
            Wall::Cylinder {
                point,
                axis,
                radius,
                ..
            } => {
                let d = x - point;
                let perp = d - axis * axis.dot(&d);
                let l = perp.norm();
                let n = if l > 0.0 { -perp / l } else { Vector3::zeros() };
                (radius - l, n)
            }
        }
    }

    /// Velocity of the wall's surface at world point `x`.
    #[inline]
    pub fn surface_velocity(&self, x: &Vector3<f64>) -> Vector3<f64> {
        match *self {
            Wall::Plane { .. } => Vector3::zeros(),
            Wall::Cylinder {
                point, axis, omega, ..
            } => (axis * omega).cross(&(x - point)),
        }
    }

    /// Angular velocity of the wall's surface (zero for a plane, ω along the axis for a
    /// cylinder), for the rolling spring.
    pub fn angular_velocity(&self) -> Vector3<f64> {
        match *self {
            Wall::Plane { .. } => Vector3::zeros(),
            Wall::Cylinder { axis, omega, .. } => axis * omega,
        }
    }

    /// Mean curvature of the wall seen from the domain (0 for a plane, −1/(2R) inside a
    /// cylinder).
    fn mean_curvature(&self) -> f64 {
        match *self {
            Wall::Plane { .. } => 0.0,
            Wall::Cylinder { radius, .. } => -0.5 / radius,
        }
    }

    /// Lower bound of the gap of a ball (centre `c`, radius `r`): no contact if positive.
    #[inline]
    pub fn ball_gap(&self, c: &Vector3<f64>, r: f64) -> f64 {
        self.gap(c).0 - r
    }

    /// The overlap of the particle (quadrature `q`, centroid `x`, rotation `rot` body → world)
    /// with the wall's outside: V_h = Σ_k S_k(d_k) F(y_k)·A_k over the elements (d_k the
    /// depth of the element's point behind the wall, S_k its smoothed cut, F the field of
    /// divergence 1 that vanishes on the wall), with its derivatives in the centroid and in a
    /// rotation about it (the same sum differentiated: exact for V_h). Only the blocks of
    /// elements whose bound reaches the band are visited, in index order: the sums, the
    /// count and `max_depth` are those of the loop over every element bit for bit
    /// (docs/contact.md, "Session 13"). Allocates nothing.
    pub fn overlap(&self, q: &WallQuadrature, x: &Vector3<f64>, rot: &Matrix3<f64>) -> WallOverlap {
        let mut o = WallOverlap {
            max_depth: f64::NEG_INFINITY,
            ..Default::default()
        };
        let bl = &q.blocks;
        match *self {
            Wall::Plane { point, normal } => {
                // body frame: d = −s − m·p, F·A = −m·a (F = −d n, m = Rᵀn); ∂f/∂y = S' (m·a) n
                let s = (x - point).dot(&normal);
                let m = rot.transpose() * normal;
                // d_k ≤ −s − m·c + |m| |p_k − c|
                let kappa = m.norm().max(1.0);
                let tol = 1e-9 * (s.abs() + kappa * bl.scale);
                let depth = |c: &Vector3<f64>| -s - m.dot(c);
                let mut acc = PlaneSums::default();
                let md = &mut o.max_depth;
                let (ub, top) = bl.visit(
                    kappa,
                    -tol,
                    depth,
                    |k| plane_element(q, k, s, &m, &mut acc, md),
                    |_, _| {},
                );
                if !below(ub + tol, o.max_depth) {
                    let depth_of = |k: usize| depth(&q.points[k]);
                    bl.deepest_skipped(kappa, -tol, tol, depth, depth_of, top, &mut o.max_depth);
                }
                acc.write(&normal, rot, &mut o);
            }
            Wall::Cylinder {
                point,
                axis,
                radius,
                ..
            } => {
                // F = a(ρ) y⊥, a = (ρ + R)/(2ρ²) (= g(ρ) ρ̂), d = ρ − R
                let rc = radius;
                let x0 = x - point;
                let (_, kappa, tol) = cylinder_culling(rot, &axis, &x0, rc, bl.scale);
                let depth = |p: &Vector3<f64>| cylinder_depth(&x0, rot, &axis, rc, p);
                let (ub, top) = bl.visit(
                    kappa,
                    -tol,
                    depth,
                    |k| cylinder_element(q, k, &x0, rot, &axis, rc, &mut o),
                    |_, _| {},
                );
                if !below(ub + tol, o.max_depth) {
                    let depth_of = |k: usize| depth(&q.points[k]);
                    bl.deepest_skipped(kappa, -tol, tol, depth, depth_of, top, &mut o.max_depth);
                }
            }
        }
        o
    }

    /// [`Wall::overlap`] with temporal coherence: while the particle's motion relative to the
    /// wall since the anchor pose of `window` bounds every element's depth change by at most
    /// the window's allowance A, only the window's blocks are visited (no block tests); the
    /// others, proved clear by A at the anchor, stay clear. Otherwise (or on another wall or
    /// quadrature) the blocks are tested at this pose with the margin A and the window renewed
    /// here. The same sums and `max_depth` as [`Wall::overlap`], bit for bit (docs/contact.md,
    /// "Session 14"). Allocates nothing.
    pub fn overlap_in_window(
        &self,
        q: &WallQuadrature,
        x: &Vector3<f64>,
        rot: &Matrix3<f64>,
        window: &mut Option<WallWindow>,
    ) -> WallOverlap {
        let mut o = WallOverlap {
            max_depth: f64::NEG_INFINITY,
            ..Default::default()
        };
        let bl = &q.blocks;
        let allowance = WINDOW_ALLOWANCE * bl.scale;
        let valid = window
            .as_ref()
            .filter(|w| w.quad == q.id && w.wall == *self);
        let mut anchor = WallWindow {
            quad: q.id,
            wall: *self,
            s: 0.0,
            v: Vector3::zeros(),
            rot: *rot,
            allowance,
            tol: 0.0,
            ub: f64::NEG_INFINITY,
            n: 0,
            groups: [(0, 0); WINDOW_GROUPS],
        };
        let mut full = false;
        let mut record = |gi: usize, mask: u64| {
            if anchor.n as usize == WINDOW_GROUPS {
                full = true;
            } else {
                anchor.groups[anchor.n as usize] = (gi as u32, mask);
                anchor.n += 1;
            }
        };
        match *self {
            Wall::Plane { point, normal } => {
                let s = (x - point).dot(&normal);
                let m = rot.transpose() * normal;
                let kappa = m.norm().max(1.0);
                let tol = 1e-9 * (s.abs() + kappa * bl.scale);
                let depth = |c: &Vector3<f64>| -s - m.dot(c);
                let depth_of = |k: usize| depth(&q.points[k]);
                let mut acc = PlaneSums::default();
                let md = &mut o.max_depth;
                // |Δd_k| ≤ |s − s₀| + |m − m₀| |p_k|
                let moved = valid.map(|w| (w, (s - w.s).abs() + (m - w.v).norm() * bl.pmax));
                if let Some((w, dl)) = moved.filter(|(w, dl)| *dl <= w.allowance) {
                    let groups = &w.groups[..w.n as usize];
                    bl.visit_window(groups, |k| plane_element(q, k, s, &m, &mut acc, md));
                    if !below(w.ub + dl + w.tol, o.max_depth) {
                        bl.deepest_outside(groups, kappa, tol, depth, depth_of, &mut o.max_depth);
                    }
                } else {
                    let thr = -tol - allowance;
                    let (ub, top) = bl.visit(
                        kappa,
                        thr,
                        depth,
                        |k| plane_element(q, k, s, &m, &mut acc, md),
                        &mut record,
                    );
                    if !below(ub + tol, o.max_depth) {
                        bl.deepest_skipped(kappa, thr, tol, depth, depth_of, top, &mut o.max_depth);
                    }
                    (anchor.s, anchor.v, anchor.tol, anchor.ub) = (s, m, tol, ub);
                    *window = (!full).then_some(anchor);
                }
                acc.write(&normal, rot, &mut o);
            }
            Wall::Cylinder {
                point,
                axis,
                radius,
                ..
            } => {
                let rc = radius;
                let x0 = x - point;
                let (pperp, kappa, tol) = cylinder_culling(rot, &axis, &x0, rc, bl.scale);
                let depth = |p: &Vector3<f64>| cylinder_depth(&x0, rot, &axis, rc, p);
                let depth_of = |k: usize| depth(&q.points[k]);
                // |Δρ_k| ≤ ‖P⊥‖ (|Δx₀| + ‖ΔR‖_F |p_k|)
                let moved = valid.map(|w| {
                    let dl = pperp * ((x0 - w.v).norm() + (rot - w.rot).norm() * bl.pmax);
                    (w, dl)
                });
                if let Some((w, dl)) = moved.filter(|(w, dl)| *dl <= w.allowance) {
                    let groups = &w.groups[..w.n as usize];
                    bl.visit_window(groups, |k| {
                        cylinder_element(q, k, &x0, rot, &axis, rc, &mut o)
                    });
                    if !below(w.ub + dl + w.tol, o.max_depth) {
                        bl.deepest_outside(groups, kappa, tol, depth, depth_of, &mut o.max_depth);
                    }
                } else {
                    let thr = -tol - allowance;
                    let (ub, top) = bl.visit(
                        kappa,
                        thr,
                        depth,
                        |k| cylinder_element(q, k, &x0, rot, &axis, rc, &mut o),
                        &mut record,
                    );
                    if !below(ub + tol, o.max_depth) {
                        bl.deepest_skipped(kappa, thr, tol, depth, depth_of, top, &mut o.max_depth);
                    }
                    (anchor.v, anchor.tol, anchor.ub) = (x0, tol, ub);
                    *window = (!full).then_some(anchor);
                }
            }
        }
        o
    }

    /// [`Wall::overlap`] by the loop over every element (the reference of the culling).
    #[cfg(test)]
    fn overlap_every_element(
        &self,
        q: &WallQuadrature,
        x: &Vector3<f64>,
        rot: &Matrix3<f64>,
    ) -> WallOverlap {
        let mut o = WallOverlap {
            max_depth: f64::NEG_INFINITY,
            ..Default::default()
        };
        match *self {
            Wall::Plane { point, normal } => {
                let s = (x - point).dot(&normal);
                let m = rot.transpose() * normal;
                let mut acc = PlaneSums::default();
                for k in 0..q.len() {
                    plane_element(q, k, s, &m, &mut acc, &mut o.max_depth);
                }
                acc.write(&normal, rot, &mut o);
            }
            Wall::Cylinder {
                point,
                axis,
                radius,
                ..
            } => {
                let x0 = x - point;
                for k in 0..q.len() {
                    cylinder_element(q, k, &x0, rot, &axis, radius, &mut o);
                }
            }
        }
        o
    }

    /// Contact of the particle (`shape`, its wall quadrature `nodes`, centroid `x`, rotation
    /// `rot` body → world, velocity `v`, angular velocity `w`, mass `mass`) with this wall: one
    /// contact of energy U(V_h) of [`Wall::overlap`] (`ContactModel::wall_response`), force −U'(V_h) ∂V_h/∂x and torque −U'(V_h) ∂V_h/∂θ; damping and the one
    /// tangential spring of the pair act at the contact point, the overlap's centroid moved
    /// onto the wall along its normal. `dt = 0` re-evaluates without advancing the spring.
    #[allow(clippy::too_many_arguments)]
    pub fn contact(
        &self,
        shape: &RigidShape,
        nodes: &WallQuadrature,
        x: &Vector3<f64>,
        rot: &Matrix3<f64>,
        v: &Vector3<f64>,
        w: &Vector3<f64>,
        mass: f64,
        model: &ContactModel,
        dt: f64,
        cache: &mut WallCache,
    ) -> WallResult {
        let mut res = WallResult::default();
        let legacy = std::mem::take(&mut cache.patches);
        let last = cache.last.take();
        if self.ball_gap(x, shape.outer_radius()) > 0.0 {
            cache.spring = None;
            cache.window = None;
            return res;
        }
        let o = self.overlap_in_window(nodes, x, rot, &mut cache.window);
        res.max_penetration = o.max_depth;
        let gl = o.grad_x.norm();
        debug_wall(&o);
        if !(o.volume > 0.0 && gl > 0.0) {
            cache.spring = None;
            let now = (0.0, Vector3::zeros(), Vector3::zeros(), *x, *rot);
            if let Some(l) = last {
                res.work_residual = audit(&l, now);
            }
            cache.last = Some(now);
            return res;
        }
        let radius = hertz_radius(shape.mean_radius(), f64::INFINITY, self.mean_curvature());
        let n = -o.grad_x / gl;
        // contact point: the overlap's centroid, moved onto the wall
        let cv = x + o.moment / o.volume;
        let (g, nw) = self.gap(&cv);
        let xc = cv - nw * g;
        let arm = xc - x;
        let vw = self.surface_velocity(&xc);
        let vrel = v + w.cross(&arm) - vw;
        let mut spring = cache
            .spring
            .take()
            .or_else(|| legacy.first().map(|p| p.spring))
            .unwrap_or(TangentialSpring::new(n));
        let de = (o.volume / (std::f64::consts::PI * radius)).sqrt();
        // the law's convention is "B relative to A" with n from A into B: A = wall, B = particle;
        // −∂V/∂x_B and −∂V/∂θ_B about the contact point
        let pf = model.wall_response(
            &PatchGeometry {
                penetration: de,
                radius,
                volume: o.volume,
                volume_gradient: -o.grad_x,
                volume_moment: -(o.grad_theta - arm.cross(&o.grad_x)),
                normal: n,
                relative_velocity: vrel,
                spin_about_normal: w.dot(&n),
                relative_angular_velocity: w - self.angular_velocity(),
                effective_mass: mass,
                ..Default::default()
            },
            &mut spring,
            dt,
        );
        cache.spring = Some(spring);
        // the elastic part: −U'(V) ∂V/∂x and −U'(V) ∂V/∂θ
        let w1 = (pf.force - pf.nonconservative).norm() / gl;
        let now = (
            pf.elastic_energy,
            -o.grad_x * w1,
            -o.grad_theta * w1,
            *x,
            *rot,
        );
        if let Some(l) = last {
            res.work_residual = audit(&l, now);
        }
        cache.last = Some(now);
        res.in_contact = true;
        res.patches = 1;
        res.volume = o.volume;
        res.force = pf.force;
        res.torque = arm.cross(&pf.force) + pf.couple;
        res.normal_force = pf.normal_force;
        res.normal_slip = pf.normal_force.max(0.0) * pf.slip;
        res.elastic_energy = pf.elastic_energy;
        res.tangential_energy = pf.tangential_energy;
        res.damping_dissipated = pf.damping_dissipated;
        res.friction_dissipated = pf.friction_dissipated;
        res.nc_force = pf.nonconservative;
        res.nc_torque = arm.cross(&pf.nonconservative);
        res.wall_power = pf.nonconservative.dot(&vw);
        if model.rolling_friction > 0.0 {
            // a pure couple on the particle; the wall's share of its power, M·ω_wall, is
            // work of the moving wall like F·v_wall
            let m = pf.rolling_couple;
            res.torque += m;
            res.nc_torque += m;
            res.wall_power += m.dot(&self.angular_velocity());
        }
        res
    }
}

/// (U, elastic force, elastic torque, centroid, rotation) of one evaluation.
pub type Audit = (f64, Vector3<f64>, Vector3<f64>, Vector3<f64>, Matrix3<f64>);

/// ΔU + trapezoid work of the elastic force and torque between two evaluations (0 if the
/// pose did not change: a re-evaluation after a degree switch).
fn audit(a: &Audit, b: Audit) -> f64 {
    let dx = b.3 - a.3;
    let dr = nalgebra::Rotation3::from_matrix_unchecked(b.4 * a.4.transpose()).scaled_axis();
    if dx == Vector3::zeros() && dr == Vector3::zeros() {
        return 0.0;
    }
    (b.0 - a.0) + 0.5 * (a.1 + b.1).dot(&dx) + 0.5 * (a.2 + b.2).dot(&dr)
}

/// SHTOOL_WALLDEBUG: one stderr line per wall contact evaluation past the bounding sphere:
/// V_h, the elements in the band, the deepest sample, |∂V/∂x| (docs/simulation.md, "The
/// ledger on 60 grains"). Read once per process.
fn debug_wall(o: &WallOverlap) {
    static DEBUG: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    if *DEBUG.get_or_init(|| std::env::var_os("SHTOOL_WALLDEBUG").is_some()) {
        eprintln!(
            "WVOL V {:.6e} elements {} depth {:.6e} grad {:.6e}",
            o.volume,
            o.elements,
            o.max_depth,
            o.grad_x.norm()
        );
    }
}

/// The largest secant normal stiffness (N/m) of a wall contact of the law `model` for the shape
/// of `q` (mass `mass`, R* `radius`) pressed onto a plane along `directions` Fibonacci
/// directions, from touch to the depth where U = ½ `mass` `speed`², over depth steps of
/// δ_s/30 (δ_s: the sphere of R* at that energy, V = π R* δ²), with V and |∂V/∂x| of
/// [`Wall::overlap`] (the same terms, summed in another order). For the auto step of walled
/// scenes (`simulation.wall_stiffness_directions`, off by default; docs/simulation.md,
/// "Session 11: flat faces"). Per direction the elements are sorted once by the depth at
/// which they enter the band; a depth step visits only the elements between entry and
/// submersion (the submerged ones are two running sums: their S is the depth); the directions
/// run in parallel (rayon; the max does not depend on the order).
pub fn max_wall_stiffness(
    q: &WallQuadrature,
    model: &ContactModel,
    mass: f64,
    radius: f64,
    speed: f64,
    directions: usize,
) -> f64 {
    use rayon::prelude::*;
    let pi = std::f64::consts::PI;
    let e_imp = 0.5 * mass * speed * speed;
    let law = |v: f64, a: f64| wall_law(model, mass, radius, v, a);
    // δ_s of the sphere by bisection on U(π R* δ²)
    let (mut lo, mut hi) = (0.0f64, radius);
    while law(pi * radius * hi * hi, 2.0 * pi * radius * hi).1 < e_imp && hi < 1e3 * radius {
        hi *= 2.0;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if law(pi * radius * mid * mid, 2.0 * pi * radius * mid).1 < e_imp {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let step = hi / 30.0;
    let reach = 2.0 * q.points.iter().map(|p| p.norm()).fold(0.0, f64::max);
    let n = directions.max(1);
    (0..n)
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(buf, band): &mut (Vec<Entry>, Vec<Banded>), i| {
                // the body turned so that u points down: the wall's normal in the body frame is
                // m = Rᵀ ẑ; at depth d past first touch an element is at depth h + d, h = −m·p − z₀
                let m = sweep_rotation(i, n).transpose() * Vector3::z();
                let z0 = q
                    .points
                    .iter()
                    .map(|p| -m.dot(p))
                    .fold(f64::NEG_INFINITY, f64::max);
                buf.clear();
                for (k, (p, a)) in q.points.iter().zip(&q.areas).enumerate() {
                    let h = -m.dot(p) - z0;
                    let ma = m.dot(a);
                    // in the band (overlap's test: depth > −reach) once d > −reach − h
                    buf.push((-q.cells[k][3] - h, h, ma, ma / a.norm(), k));
                }
                buf.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
                band.clear();
                let (mut kmax, mut f0, mut next) = (0.0f64, 0.0, 0usize);
                // submerged elements (S = depth, ∂S/∂d = 1): Σ h (m·a) and Σ m·a
                let (mut sub_h, mut sub_a) = (0.0, 0.0);
                for j in 1.. {
                    let d = step * j as f64;
                    while next < buf.len() && buf[next].0 < d {
                        let (_, h, ma, mu, k) = buf[next];
                        band.push(Banded {
                            h,
                            ma,
                            mu,
                            k,
                            deep: submerged_depth(mu, &q.cells[k]),
                        });
                        next += 1;
                    }
                    let (mut v, mut gs) = (0.0, 0.0);
                    let mut e = 0;
                    while e < band.len() {
                        let b = band[e];
                        if b.h + d > b.deep {
                            sub_h += b.h * b.ma;
                            sub_a += b.ma;
                            band.swap_remove(e);
                            continue;
                        }
                        let (sv, sd, _) = cut(b.h + d, b.mu, &q.cells[b.k], &q.consts[b.k]);
                        v -= sv * b.ma;
                        gs += sd * b.ma;
                        e += 1;
                    }
                    v -= sub_h + d * sub_a;
                    gs += sub_a;
                    let (f, u) = law(v, gs.abs());
                    kmax = kmax.max((f - f0) / step);
                    f0 = f;
                    if u >= e_imp || d >= reach {
                        break;
                    }
                }
                kmax
            },
        )
        .reduce(|| 0.0, f64::max)
}

/// An element of the sweep in its order of entry: (entry depth, h, m·a, μ, index).
type Entry = (f64, f64, f64, f64, usize);

/// An element in the sweep's band: depth offset h, m·a, μ, index, and the depth past which
/// its cut is the point value ([`submerged_depth`]).
#[derive(Debug, Clone, Copy)]
struct Banded {
    h: f64,
    ma: f64,
    mu: f64,
    k: usize,
    deep: f64,
}

/// The depth past which [`cut`] of an element (cosine `mu` with the wall normal) is the point
/// value S = d, ∂S/∂d = 1 (to round-off): the blend's u = (d̄ − ε)/ρ ≥ 1, or d̄ > 0 for an
/// element with no spread.
fn submerged_depth(mu: f64, cell: &[f64; 4]) -> f64 {
    let [rho2, h, c, _] = *cell;
    let ddb = 0.25 * h * rho2;
    let e2 = 0.75 * ((1.0 - mu * mu) * rho2 + mu * mu * rho2 * rho2 * c);
    if e2 > 1e-30 * rho2 {
        e2.sqrt() + rho2.sqrt() - mu * ddb
    } else {
        -mu * ddb
    }
}

/// (force, energy) of the wall law `model` at overlap volume `v` and |∂V/∂x| = `a` for a body
/// of `mass` and R* `radius` (`ContactModel::wall_elastic` through δ_eq = sqrt(V/(π R*))).
pub fn wall_law(model: &ContactModel, mass: f64, radius: f64, v: f64, a: f64) -> (f64, f64) {
    use crate::dem::law::PatchInput;
    let (f, _, u, _) = model.wall_elastic(&PatchInput {
        penetration: (v.max(0.0) / (std::f64::consts::PI * radius)).sqrt(),
        radius,
        volume: v,
        volume_gradient: a,
        effective_mass: mass,
        wall_volume: true,
        ..Default::default()
    });
    (f, u)
}

/// Rotation (body → world) of direction `i` of the `n` Fibonacci landing directions u of
/// [`max_wall_stiffness`]: the one that turns u onto −ẑ.
pub fn sweep_rotation(i: usize, n: usize) -> Matrix3<f64> {
    let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
    let phi = 2.399_963_229_728_653 * i as f64;
    let s = (1.0 - z * z).max(0.0).sqrt();
    let u = Vector3::new(s * phi.cos(), s * phi.sin(), z);
    let rot =
        nalgebra::UnitQuaternion::rotation_between(&u, &(-Vector3::z())).unwrap_or_else(|| {
            nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        });
    *rot.to_rotation_matrix().matrix()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::rigid_shape::RigidShapeOptions;
    use crate::shape::Particle;
    use std::sync::Arc;

    /// Two drawn shapes (degree 10 and 20, `data/samples`), planned, with their wall quadrature
    /// on 64 rings × 128 longitudes and its Gauss–Legendre rule.
    fn drawn_quadratures() -> Vec<(
        &'static str,
        usize,
        Arc<RigidShape>,
        WallQuadrature,
        GaussLegendre,
    )> {
        [("sample-00001.json", 10usize), ("sample-00004.json", 20)]
            .into_iter()
            .map(|(f, k)| {
                let p = Particle::read(format!("data/samples/{f}")).unwrap();
                let p = p.truncated(k).unwrap();
                let shape = RigidShape::plan(&p, &RigidShapeOptions::default()).unwrap();
                let q = WallQuadrature::with_grid(&shape, 64, 128);
                (f, k, shape, q, GaussLegendre::new(64))
            })
            .collect()
    }

    /// The elements' points and vector areas from the rings against the batched gradient
    /// evaluation `RigidShape::surface_in_body` at the same directions (a different
    /// computation of r and the normal), over the largest |p| and |a|.
    #[test]
    fn element_points_match_the_batched_surface() {
        for (f, k, shape, q, gl) in drawn_quadratures() {
            let mut dirs = vec![];
            let mut weights = vec![];
            for (kr, &nl) in q.ring_lons.iter().enumerate() {
                for j in 0..nl {
                    let phi = (j as f64 + 0.5) * (2.0 * std::f64::consts::PI / nl as f64);
                    let (st, ct) = (gl.sin_theta[kr], gl.cos_theta[kr]);
                    dirs.push(
                        shape.sh_to_body() * Vector3::new(st * phi.cos(), st * phi.sin(), ct),
                    );
                    weights.push(gl.weights[kr] * 2.0 * std::f64::consts::PI / nl as f64);
                }
            }
            let mut pts = vec![Vector3::zeros(); dirs.len()];
            let mut nrm = vec![Vector3::zeros(); dirs.len()];
            shape.surface_in_body(&dirs, &mut pts, &mut nrm);
            let o = shape.sh_origin_body();
            let (mut ep, mut ea, mut sp, mut sa) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for i in 0..dirs.len() {
                let r = (pts[i] - o).norm();
                let a = nrm[i] * (r * r / dirs[i].dot(&nrm[i]).max(1e-3) * weights[i]);
                ep = ep.max((pts[i] - q.points[i]).norm());
                ea = ea.max((a - q.areas[i]).norm());
                sp = sp.max(pts[i].norm());
                sa = sa.max(a.norm());
            }
            eprintln!(
                "{f} degree {k}: points {:.2e}, areas {:.2e}",
                ep / sp,
                ea / sa
            );
            assert!(ep < 1e-13 * sp && ea < 1e-13 * sa, "{f}: {ep:e} {ea:e}");
        }
    }

    /// The ring-at-a-time curvatures of the elements against the one-point
    /// `SurfaceGeometry::at` (which switches to the rotated expansion near the poles) on drawn
    /// shapes of degree 10 and 20, over each quantity's largest magnitude.
    #[test]
    fn element_curvatures_match_the_one_point_geometry() {
        for (f, k, shape, q, gl) in drawn_quadratures() {
            let (mut err, mut scale) = ([0.0f64; 2], [0.0f64; 2]);
            let mut e = 0;
            for (kr, &nl) in q.ring_lons.iter().enumerate() {
                for j in 0..nl {
                    let cell = &q.cells[e];
                    e += 1;
                    let phi = (j as f64 + 0.5) * (2.0 * std::f64::consts::PI / nl as f64);
                    let (st, ct) = (gl.sin_theta[kr], gl.cos_theta[kr]);
                    let g = shape
                        .geometry()
                        .at([st * phi.cos(), st * phi.sin(), ct])
                        .unwrap();
                    let [k1, k2] = g.principal_curvatures;
                    let want = [
                        g.mean_curvature,
                        (k1 * k1 + k2 * k2) / 16.0 - k1 * k2 / 24.0,
                    ];
                    for i in 0..2 {
                        err[i] = err[i].max((cell[1 + i] - want[i]).abs());
                        scale[i] = scale[i].max(want[i].abs());
                    }
                }
            }
            assert_eq!(e, q.len());
            let rel = [err[0] / scale[0], err[1] / scale[1]];
            eprintln!("{f} degree {k}: H {:.2e}, C {:.2e}", rel[0], rel[1]);
            assert!(rel[0] < 1e-12 && rel[1] < 1e-12, "{f}: {rel:?}");
        }
    }

    /// A splitmix64 stream: uniform in [0, 1).
    struct Draw(u64);
    impl Draw {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn unit(&mut self) -> Vector3<f64> {
            let z = 2.0 * self.next() - 1.0;
            let ph = 2.0 * std::f64::consts::PI * self.next();
            let s = (1.0 - z * z).sqrt();
            Vector3::new(s * ph.cos(), s * ph.sin(), z)
        }
        fn rotation(&mut self) -> Matrix3<f64> {
            let ax = nalgebra::Unit::new_normalize(self.unit());
            let ang = 2.0 * std::f64::consts::PI * self.next();
            *nalgebra::UnitQuaternion::from_axis_angle(&ax, ang)
                .to_rotation_matrix()
                .matrix()
        }
    }

    /// The bits of every field of an overlap (NaN and −0 told apart).
    fn bits(o: &WallOverlap) -> Vec<u64> {
        let mut v = vec![o.volume.to_bits(), o.max_depth.to_bits(), o.elements as u64];
        for w in [o.grad_x, o.grad_theta, o.moment] {
            v.extend(w.iter().map(|c| c.to_bits()));
        }
        v
    }

    /// The culled [`Wall::overlap`] against the loop over every element, bit for bit (volume,
    /// gradients, moment, element count, deepest depth), on drawn grains (`data/samples`,
    /// degree 10 and 20), the 1:2:5 ellipsoid, a spike of height 0.8 R on the grid's pole
    /// (degree 24), on the default grid and two odd ones (13 × 40; 8 × 600: the 64-sector
    /// cap), for random poses against random planes (the grain clear by 1.5 R to fully behind,
    /// grazing at ±1e-6 R, cut to 0.5 R) and drums (inside, grazing, cut, outside); a few
    /// with a non-orthonormal rotation, a non-unit normal or axis (the bounds' Lipschitz
    /// factors). Also: the share of the elements the plane's culling visits in shallow cuts.
    #[test]
    fn culled_overlap_is_the_full_loop_bit_for_bit() {
        let mut shapes: Vec<(String, Arc<RigidShape>)> = vec![];
        let opts = RigidShapeOptions::default();
        for (f, k) in [
            ("samples/sample-00001.json", 10usize),
            ("samples/sample-00004.json", 20),
            ("ellipsoid-1-2-5.json", 10),
        ] {
            let p = Particle::read(format!("data/{f}")).unwrap();
            let p = p.truncated(k.min(p.coeffs().degree())).unwrap();
            shapes.push((format!("{f}@{k}"), RigidShape::plan(&p, &opts).unwrap()));
        }
        // r = 1 + 0.8 × a Fejér-weighted zonal kernel Σ w_n (2n+1)/(4π) P_n(cos θ)
        let n_max = 24;
        let mut c = crate::math::ShCoeffs::sphere(1.0, n_max);
        let w = |n: usize| 1.0 - n as f64 / (n_max + 1) as f64;
        let four_pi = 4.0 * std::f64::consts::PI;
        let peak: f64 = (1..=n_max)
            .map(|n| w(n) * (2 * n + 1) as f64 / four_pi)
            .sum();
        for n in 1..=n_max {
            let v = 0.8 / peak * w(n) * ((2 * n + 1) as f64 / four_pi).sqrt();
            c.set(n, 0, v).unwrap();
        }
        let spike = Particle::new(c, [0.0; 3]).unwrap();
        shapes.push(("spike@24".into(), RigidShape::plan(&spike, &opts).unwrap()));
        let mut rng = Draw(13);
        let (mut cases, mut touching) = (0usize, 0usize);
        let (mut visited, mut elements) = (0usize, 0usize);
        for (name, shape) in &shapes {
            let rb = shape.outer_radius();
            let mut quads = vec![WallQuadrature::of(shape)];
            if name.starts_with("samples/sample-00001") {
                quads.push(WallQuadrature::with_grid(shape, 13, 40));
                quads.push(WallQuadrature::with_grid(shape, 8, 600));
            }
            for q in &quads {
                // the blocks: ring by ring, sector by sector, they are 0..len in order, and
                // their radii cover their elements' points and reaches
                let bl = &q.blocks;
                let mut next = 0usize;
                for g in &bl.groups {
                    for i in 0..g.rings as usize {
                        for j in 0..g.sectors as usize {
                            let b = bl.bounds[g.block0 as usize + j];
                            for k in g.range(&bl.cuts, i, j) {
                                assert_eq!(k, next);
                                next += 1;
                                let r = (q.points[k] - b.c).norm();
                                assert!(r <= b.rp && r + q.cells[k][3] <= b.rr, "{name} {k}");
                            }
                        }
                    }
                }
                assert_eq!(next, q.len());
                for pose in 0..60 {
                    let mut rot = rng.rotation();
                    let odd = pose % 10 == 9;
                    if odd {
                        rot *= 1.05;
                    }
                    let n = rng.unit() * if odd { 1.3 } else { 1.0 };
                    let point = (rng.unit() * 2.0 - Vector3::repeat(1.0)) * rb;
                    // deepest element depth −s + max(−m·p) = δ rb
                    let m = rot.transpose() * n;
                    let z = q
                        .points
                        .iter()
                        .map(|p| -m.dot(p))
                        .fold(f64::NEG_INFINITY, f64::max);
                    let mut deltas = vec![
                        -1.5, -0.3, -0.03, -1e-3, -1e-6, 0.0, 1e-6, 1e-3, 0.02, 0.1, 0.5, 3.0,
                    ];
                    deltas.push(0.2 * rng.next() - 0.05);
                    let mut check = |wall: Wall, x: Vector3<f64>| {
                        let full = wall.overlap_every_element(q, &x, &rot);
                        let fast = wall.overlap(q, &x, &rot);
                        assert_eq!(
                            bits(&fast),
                            bits(&full),
                            "{name} grid {:?} {wall:?} x {x:?} rot {rot:?}\n{fast:?}\n{full:?}",
                            q.grid
                        );
                        cases += 1;
                        touching += (full.elements > 0) as usize;
                    };
                    for &d in &deltas {
                        let s = (z - d * rb) / n.norm();
                        let wall = Wall::Plane { point, normal: n };
                        let x = point + n / n.norm() * s;
                        check(wall, x);
                        if (0.0..=0.02).contains(&d) && !odd {
                            // the plane's culling test as in `overlap`: elements visited
                            let s = (x - point).dot(&n);
                            let kappa = m.norm().max(1.0);
                            let tol = 1e-9 * (s.abs() + kappa * q.blocks.scale);
                            let mut k = 0usize;
                            let depth = |c: &Vector3<f64>| -s - m.dot(c);
                            q.blocks.visit(kappa, -tol, depth, |_| k += 1, |_, _| {});
                            visited += k;
                            elements += q.len();
                        }
                    }
                    // a drum of radius 3–8 rb about a random axis
                    let axis = rng.unit() * if odd { 1.1 } else { 1.0 };
                    let rc = (3.0 + 5.0 * rng.next()) * rb;
                    let drum = Wall::Cylinder {
                        point,
                        axis,
                        radius: rc,
                        omega: 1.0,
                    };
                    let e = {
                        let a = axis / axis.norm();
                        let v = rng.unit();
                        (v - a * a.dot(&v)).normalize()
                    };
                    for &d in &[-2.0, -0.3, -0.02, -1e-6, 0.0, 1e-6, 0.01, 0.2, 3.0] {
                        let mut x = point + e * (rc - rb);
                        for _ in 0..4 {
                            let md = drum.overlap_every_element(q, &x, &rot).max_depth;
                            x -= e * (md - d * rb);
                        }
                        check(drum, x);
                    }
                    check(drum, point);
                }
            }
        }
        let frac = visited as f64 / elements as f64;
        eprintln!(
            "{cases} poses bit for bit, {touching} with elements in the band; planes cut to 0–0.02 rb: {:.1} % of the elements visited",
            100.0 * frac
        );
        assert!(touching > cases / 3, "{touching} of {cases}");
        assert!(frac < 0.5, "culling visits {frac}");
    }

    /// [`Wall::overlap_in_window`] along slow walks (planes and drums; a drawn grain of degree
    /// 10 and the 1:2:5 ellipsoid; each step up to A/2 into the wall for 50 steps, then out;
    /// small slides and turns) against the loop over every element, all fields bit for bit;
    /// and at each call served by a window, every block left out of it would also be skipped
    /// by the block test at this pose (t + κ r_r < −tol, 1 % slack for the change of tol): the
    /// allowance's claim itself, which a too generous allowance breaks (docs/contact.md,
    /// "Session 14": A × 2 fails).
    #[test]
    fn windowed_overlap_is_the_full_loop_bit_for_bit() {
        let opts = RigidShapeOptions::default();
        let mut rng = Draw(14);
        let (mut calls, mut served, mut touching) = (0usize, 0usize, 0usize);
        for f in ["samples/sample-00001.json", "ellipsoid-1-2-5.json"] {
            let p = Particle::read(format!("data/{f}")).unwrap();
            let p = p.truncated(10.min(p.coeffs().degree())).unwrap();
            let shape = RigidShape::plan(&p, &opts).unwrap();
            let q = WallQuadrature::of(&shape);
            let bl = &q.blocks;
            let rb = shape.outer_radius();
            let a = WINDOW_ALLOWANCE * bl.scale;
            for walk in 0..8 {
                let drum = walk % 2 == 1;
                let n = rng.unit();
                let point = rng.unit() * rb;
                let rc = (3.0 + 5.0 * rng.next()) * rb;
                let (wall, e) = if drum {
                    let v = rng.unit();
                    let wall = Wall::Cylinder {
                        point,
                        axis: n,
                        radius: rc,
                        omega: 1.0,
                    };
                    (wall, (v - n * n.dot(&v)).normalize())
                } else {
                    (Wall::Plane { point, normal: n }, -n)
                };
                let mut rot = rng.rotation();
                // the deepest element from 1 % R clear to 1 % R behind
                let d0 = (0.02 * rng.next() - 0.01) * rb;
                let mut x = point + if drum { e * (rc - rb) } else { n * rb };
                for _ in 0..4 {
                    let md = wall.overlap_every_element(&q, &x, &rot).max_depth;
                    x += e * (d0 - md);
                }
                let mut window = None;
                for step in 0..80 {
                    let sign = if step < 50 { 1.0 } else { -1.0 };
                    x += e * (sign * 0.5 * a * rng.next()) + rng.unit() * (0.05 * a);
                    let ax = nalgebra::Unit::new_normalize(rng.unit());
                    let turn = nalgebra::Rotation3::from_axis_angle(&ax, 0.1 * a / rb);
                    rot = turn.matrix() * rot;
                    let before = window;
                    let fast = wall.overlap_in_window(&q, &x, &rot, &mut window);
                    let full = wall.overlap_every_element(&q, &x, &rot);
                    assert_eq!(
                        bits(&fast),
                        bits(&full),
                        "{f} {wall:?} step {step}\n{fast:?}\n{full:?}"
                    );
                    calls += 1;
                    touching += (full.elements > 0) as usize;
                    let Some(w) = window.filter(|w| before == Some(*w)) else {
                        continue;
                    };
                    served += 1;
                    // the block test at this pose on the blocks left out
                    type Depth = Box<dyn Fn(&Vector3<f64>) -> f64>;
                    let (kappa, tol, depth): (f64, f64, Depth) = match wall {
                        Wall::Plane { point, normal } => {
                            let s = (x - point).dot(&normal);
                            let m = rot.transpose() * normal;
                            let kappa = m.norm().max(1.0);
                            let tol = 1e-9 * (s.abs() + kappa * bl.scale);
                            (kappa, tol, Box::new(move |c| -s - m.dot(c)))
                        }
                        Wall::Cylinder {
                            point,
                            axis,
                            radius,
                            ..
                        } => {
                            let x0 = x - point;
                            let a2 = axis.norm_squared();
                            let kappa =
                                (spectral_bound(&rot) * (1.0f64).max((1.0 - a2).abs())).max(1.0);
                            let tol =
                                1e-9 * ((1.0 + a2) * (x0.norm() + kappa * bl.scale) + radius.abs());
                            let depth = move |c: &Vector3<f64>| {
                                let y = x0 + rot * c;
                                (y - axis * axis.dot(&y)).norm() - radius
                            };
                            (kappa, tol, Box::new(depth))
                        }
                    };
                    let groups = &w.groups[..w.n as usize];
                    for (gi, g) in bl.groups.iter().enumerate() {
                        let mask = groups
                            .iter()
                            .find(|x| x.0 as usize == gi)
                            .map_or(0, |x| x.1);
                        for j in 0..g.sectors as usize {
                            let b = bl.bounds[g.block0 as usize + j];
                            let t = depth(&b.c) + kappa * b.rr;
                            assert!(
                                mask >> j & 1 == 1 || t < -0.99 * tol,
                                "{f} {wall:?} step {step}: block ({gi}, {j}) left out at {t:e}"
                            );
                        }
                    }
                }
            }
        }
        eprintln!("{calls} calls bit for bit, {served} served by a window, {touching} touching");
        assert!(
            served > calls / 2 && touching > calls / 3,
            "{served} {touching} of {calls}"
        );
    }
}
