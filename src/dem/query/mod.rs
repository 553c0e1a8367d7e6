//! Pair geometry and forces: [`contact_pair`].
//!
//! Detection goes down the hierarchy in stages. Stage 0: the certified bounding spheres about
//! the SH origins. Then, for each level (both roles: nodes of A against B's analytic level
//! and nodes of B against A's), every candidate node is tested with a ball that certainly
//! contains the degree-N surface over its cell ([`super::nodes::cell_ball`]) against a
//! certified bound of the other's level over the cone the ball subtends: a node whose ball is
//! proven outside is dropped — for its whole cell, not only its centre. The survivors' cells
//! select the candidate nodes of the next finer level. At the top level (degree N) a node
//! whose surface point is inside the other body is an asperity; a node that is neither inside
//! nor proven outside has its cell split (up to `max_refine` times) until every part is
//! either proven outside or yields an asperity. Asperities are clustered into patches; each
//! patch's deepest points (both roles) are the best of several refined local maxima (a scan
//! at the degree's resolution plus the asperities), the contacts are the groups of maxima
//! joined by positive depth, and the law is applied at their deepest points. A tracking
//! window follows those maxima between detections. See `docs/contact.md`.

pub mod asperity_pairs;
mod volume;
/// Particle–wall contact: plane and cylinder walls on the same contact laws as pairs.
pub mod wall;

use super::DemError;
use super::law::{ContactModel, PatchGeometry, TangentialSpring};
use super::nodes::{Cell, Node, RadialMap, make_nodes, surface_batch};
use super::pose::Pose;
use super::rigid_shape::{Level, RigidShape};
use crate::math::PointEvaluator;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Two unit vectors e1, e2 with (e1, e2, u) a right-handed orthonormal frame, for a unit `u`
/// (e1 from the x axis, or the y axis when u is within ~26° of x).
pub(crate) fn tangent_basis(u: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let seed = if u.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = (seed - u * u.dot(&seed)).normalize();
    (e1, u.cross(&e1))
}

/// Kinematic state of a body: pose of its body frame, velocity of its centroid and angular
/// velocity (world), and its mass (kg; `f64::INFINITY` for a fixed body), which the damping
/// uses through the pair's effective mass.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BodyState {
    /// Pose of the body frame (centroid, principal axes).
    pub pose: Pose,
    /// Velocity of the centroid (m/s, world).
    pub velocity: Vector3<f64>,
    /// Angular velocity (rad/s, world).
    pub angular_velocity: Vector3<f64>,
    /// Mass (kg); `f64::INFINITY` for a fixed body.
    pub mass: f64,
}

impl Default for BodyState {
    /// At rest at the identity pose, with mass 1.
    fn default() -> Self {
        BodyState {
            pose: Pose::default(),
            velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            mass: 1.0,
        }
    }
}

/// One patch carried between steps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CachedPatch {
    /// Identity of the patch, stable while the contact slides.
    pub id: u64,
    /// Contact point in A's body frame.
    pub point_in_a: Vector3<f64>,
    /// Deepest directions (SH frames of A and of B) for the warm start.
    pub deepest_a: [f64; 3],
    /// See [`Self::deepest_a`].
    pub deepest_b: [f64; 3],
    /// Tangential (Cundall–Strack) spring of the patch.
    pub spring: TangentialSpring,
    /// Hertz R* of the patch, frozen at its first step from the local mean curvatures there
    /// (0: not set).
    #[serde(default)]
    pub radius: f64,
}

/// What a pair carries from step to step (serde: restart files).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PairCache {
    /// Patches of the last step.
    pub patches: Vec<CachedPatch>,
    /// Next patch id.
    pub next_id: u64,
    /// Deepest stage of the hierarchy reached last step (0: bounding spheres apart).
    pub last_stage: u32,
    /// The top-level cells kept at the last full detection, for the next steps.
    #[serde(default)]
    pub detection: Option<DetectionCache>,
    /// Polar axes (SH frames of A and of B) of the overlap-volume quadrature, fixed from the
    /// first step of a contact until the bodies separate, so that V is a continuous function
    /// of the pose (the volume law).
    #[serde(default)]
    pub volume_axes: Option<[[f64; 3]; 2]>,
    /// The tracking window open at the last call, if any ([`TrackCache`]).
    #[serde(default)]
    pub track: Option<TrackCache>,
}

impl PairCache {
    /// The cached patch nearest to `point_in_a` (A's body frame) within `reach`, if any: the
    /// patch whose identity and spring a new patch there takes over.
    fn nearest_patch(&self, point_in_a: &Vector3<f64>, reach: f64) -> Option<CachedPatch> {
        self.patches
            .iter()
            .map(|c| ((c.point_in_a - point_in_a).norm(), c))
            .filter(|(d, _)| *d <= reach)
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .map(|(_, c)| *c)
    }
}

/// What a full detection leaves for the following steps (temporal coherence).
///
/// At a full detection, every top-level node of each role is tested with its ball inflated
/// by `margin`; the nodes not proven outside are `kept`. While the relative motion since
/// then moves no point of either body's bounding sphere by more than `margin` (in the
/// other's SH frame), every other node's ball stays inside its inflated ball, which is
/// proven outside: the next calls test only the kept nodes (the same top-level test and
/// refinement as a full detection), and skip the coarse levels.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DetectionCache {
    /// A's SH frame → B's SH frame at the detection: rotation (rows) and shift.
    pub rotation: [[f64; 3]; 3],
    /// See [`Self::rotation`].
    pub shift: [f64; 3],
    /// Motion allowance (length units of the shapes).
    pub margin: f64,
    /// Top-level node counts of A and B (the cache is for this pair of shapes only).
    pub node_counts: [u32; 2],
    /// Indices of the kept top-level nodes, nodes of A and nodes of B.
    pub kept: [Vec<u32>; 2],
}

impl DetectionCache {
    /// Largest displacement, since the detection, of a point of A's (B's) bounding sphere
    /// about its SH origin seen in B's (A's) SH frame, for the current map A → B.
    fn motion(&self, rot: &Matrix3<f64>, shift: &Vector3<f64>, ra: f64, rb: f64) -> f64 {
        map_motion(&self.rotation, &self.shift, rot, shift, ra, rb)
    }
}

/// An upper bound of the operator norm ‖M‖₂ of any 3 × 3 matrix: √ of the largest
/// Gershgorin row sum of MᵀM (≥ its largest eigenvalue), with relative slack 1e-12. For a
/// difference of two rotations θ apart it is 1 … 1.17 × the exact 2 sin(θ/2), where the
/// Frobenius norm is √2 × it.
fn op_norm_bound(m: &Matrix3<f64>) -> f64 {
    let g = m.transpose() * m;
    let row = |i: usize| g[(i, 0)].abs() + g[(i, 1)].abs() + g[(i, 2)].abs();
    row(0).max(row(1)).max(row(2)).sqrt() * (1.0 + 1e-12)
}

/// One contact patch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PatchResult {
    /// Patch identity (see [`CachedPatch::id`]).
    pub id: u64,
    /// World contact point (midway between the deepest points of both surfaces).
    pub point: Vector3<f64>,
    /// Unit normal from A into B.
    pub normal: Vector3<f64>,
    /// Overlap volume (quadrature when the law needs it, else the asperity estimate).
    pub overlap_volume: f64,
    /// Penetration δ: mean of the depths of each surface in the other.
    pub max_penetration: f64,
    /// Normal force on B along `normal` (elastic + damping, ≥ 0).
    pub normal_force: f64,
    /// Tangential force on B (world).
    pub tangential_force: Vector3<f64>,
    /// Slip length this step (Archard, Eq. 16).
    pub slip: f64,
    /// Energy of the normal elastic law (the tangential spring's is `tangential_energy`).
    pub elastic_energy: f64,
    /// ½ k_t |ξ|² of the patch's tangential spring.
    pub tangential_energy: f64,
    /// Damping (along the normal) plus tangential force on B: the non-conservative part of
    /// the patch force.
    pub nonconservative_force: Vector3<f64>,
    /// Rolling couple on B (A gets the opposite), non-conservative; zero (and absent from
    /// serde output) without rolling friction.
    #[serde(skip_serializing_if = "crate::dem::law::is_zero_vec")]
    pub rolling_couple: Vector3<f64>,
    /// ½ k_r |ξ_r|² of the patch's rolling spring.
    #[serde(skip_serializing_if = "crate::dem::law::is_zero")]
    pub rolling_energy: f64,
    /// Energy dissipated by normal damping this step.
    pub damping_dissipated: f64,
    /// Energy dissipated by friction this step.
    pub friction_dissipated: f64,
    /// Asperities of A inside B and of B inside A.
    pub asperities: [u32; 2],
    /// Area of the overlapping surface (both roles, averaged).
    pub area: f64,
}

/// Result of [`contact_pair`].
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct PairResult {
    /// Whether a point of one degree-N surface lies inside the other.
    pub in_contact: bool,
    /// Total force on A (world); exactly −`force_on_b`.
    pub force_on_a: Vector3<f64>,
    /// Total force on B (world).
    pub force_on_b: Vector3<f64>,
    /// About A's centroid (its `Pose.position`).
    pub torque_on_a: Vector3<f64>,
    /// About B's centroid (its `Pose.position`).
    pub torque_on_b: Vector3<f64>,
    /// One entry per contact patch.
    pub patches: Vec<PatchResult>,
    /// Nodes tested at every level, both roles.
    pub nodes_tested: u64,
    /// Top-level (degree-N) cells tested, refinements included.
    pub asperities_tested: u64,
    /// Cells left unresolved at the deepest refinement or when the refinement budget ran out
    /// (a penetration up to `hidden_penetration` could hide there).
    pub unresolved_cells: u64,
    /// Certified bound of the radial penetration that can hide in the top-level cells where
    /// the refinement stopped (outside the patches found); 0 when every cell was cleared.
    /// Below `DetectOptions::gap_tolerance` · outer radius unless `unresolved_cells` > 0.
    pub hidden_penetration: f64,
    /// Non-fatal warnings (coincident poses, nested particles).
    pub warnings: Vec<String>,
    /// Whether the call reused the cells kept by an earlier detection ([`DetectionCache`]).
    pub reused_detection: bool,
    /// Whether the call followed the patches of an earlier detection without a detection
    /// ([`TrackCache`]); `reused_detection` is then set too.
    pub tracked: bool,
}

/// Detection options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DetectOptions {
    /// Test every top-level node of both bodies (no hierarchy): the reference.
    pub brute_force: bool,
    /// Splits of an unresolved top-level cell (each splits it in four).
    pub max_refine: u32,
    /// A top-level cell stops being refined once the radial penetration that could hide in
    /// it is below `gap_tolerance` × the larger outer radius (a shallower penetration can be
    /// missed; see `docs/contact.md`).
    pub gap_tolerance: f64,
    /// At most this many refined sub-cells per role and call; the rest count as unresolved.
    pub refine_budget: u32,
    /// Clear a top-level cell only by a certified bound. `false` (default): a top-level cell
    /// is also cleared when the first-order estimate of its penetration, F(u) + δ|∇F(u)|, is
    /// negative (exact value and gradient of the radial penetration F at the node; the
    /// second-order remainder is not bounded), which misses only penetrations hidden within
    /// the curvature term between nodes (measured in `docs/contact.md`).
    pub certified_top: bool,
    /// Iterations of the deepest-point search.
    pub deepest_iterations: u32,
    /// Carry the detection between calls with the same [`PairCache`] ([`DetectionCache`]):
    /// while the relative motion stays below the margin, only the kept top-level cells are
    /// tested (the patches and their deepest-point searches are as in a full detection).
    pub coherence: bool,
    /// Motion allowance of [`DetectionCache`], as a fraction of the larger top-level node
    /// spacing d_p.
    pub coherence_margin: f64,
    /// Calls of a tracking window ([`TrackCache`]; needs `coherence`, not used with the volume
    /// law): the patches of a detection are followed by `track_iterations` Newton steps from
    /// their last deepest points for at most this many calls; 0: a detection every call.
    pub track_steps: u32,
    /// Motion allowance of a tracking window, as a fraction of the top-level node spacing.
    pub track_margin: f64,
    /// Newton iterations per tracked maximum and call.
    pub track_iterations: u32,
}

impl Default for DetectOptions {
    fn default() -> Self {
        DetectOptions {
            brute_force: false,
            max_refine: 12,
            gap_tolerance: 1e-6,
            refine_budget: 20_000,
            certified_top: false,
            deepest_iterations: 16,
            coherence: true,
            coherence_margin: 0.25,
            track_steps: 32,
            track_margin: 0.1,
            track_iterations: 3,
        }
    }
}

/// A candidate cell under test.
#[derive(Debug, Clone, Copy)]
struct Cand {
    cell: Cell,
    /// Ball centre (own SH frame) and radius.
    centre: Vector3<f64>,
    rho: f64,
    /// Surface point, normal (own SH frame), area (top level only).
    point: Vector3<f64>,
    normal: Vector3<f64>,
    area: f64,
    /// r at the sample direction, tangential gradient ∇_S r (own SH frame) there, and the
    /// cell's covering radius about it (rad).
    r: f64,
    grad: Vector3<f64>,
    delta: f64,
}

/// One asperity: a point of one body's degree-N surface inside the other.
#[derive(Debug, Clone, Copy)]
pub struct Asperity {
    /// 0: a point of A inside B; 1: of B inside A.
    pub role: u8,
    /// World position of the surface point.
    pub world: Vector3<f64>,
    /// Own outward normal (world).
    pub normal: Vector3<f64>,
    /// The other's outward normal at the radial projection (world).
    pub other_normal: Vector3<f64>,
    /// Area of the surface over the asperity's cell.
    pub area: f64,
    /// Depth along the other's normal (≈ distance to its surface).
    pub depth: f64,
    /// Own SH-frame direction.
    pub dir: Vector3<f64>,
}

/// Scratch buffers reused between calls (one per thread); nothing is allocated once they have
/// grown to the largest pair seen.
#[derive(Debug, Default)]
pub struct ContactScratch {
    cand: Vec<Cand>,
    keep: [Vec<Cand>; 2],
    next: Vec<Cand>,
    stamps: Vec<u32>,
    epoch: u32,
    refine: Vec<(Cand, f64)>,
    refine_next: Vec<(Cand, f64)>,
    cells: Vec<Cell>,
    /// Index of the watched node each candidate of [`track_safe`] belongs to (`next`, `cand`).
    owner: [Vec<u32>; 2],
    /// Asperities of the last call (both roles).
    pub asperities: Vec<Asperity>,
    parent: Vec<u32>,
    order: Vec<u32>,
    patch_buf: PatchBuf,
    /// Refined local maxima of the depth of the last patch searched, per role.
    maxima: [Vec<Deep>; 2],
}

/// A body seen from the pair: its SH frame in the world and the map into the other's SH frame.
struct Side<'s> {
    shape: &'s RigidShape,
    origin: Vector3<f64>,
    /// SH → world.
    rot: Matrix3<f64>,
}

/// Role "me against other": my SH frame → the other's SH frame.
struct Role<'s> {
    me: &'s Side<'s>,
    other: &'s Side<'s>,
    rot: Matrix3<f64>,
    shift: Vector3<f64>,
}

impl<'s> Role<'s> {
    fn new(me: &'s Side<'s>, other: &'s Side<'s>) -> Self {
        let rt = other.rot.transpose();
        Role {
            me,
            other,
            rot: rt * me.rot,
            shift: rt * (me.origin - other.origin),
        }
    }

    #[inline]
    fn to_other(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rot * p + self.shift
    }
}

/// r, |∇r| and the outward normal of `ev` at the directions of `qs` (other SH frame).
fn eval_other(ev: &PointEvaluator, qs: &[Vector3<f64>], out: &mut [(f64, f64, Vector3<f64>)]) {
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
enum Verdict {
    /// The ball is proven outside.
    Clear,
    /// The surface point is inside (top level only): depth along the other's normal, normal.
    Inside(f64, Vector3<f64>),
    /// Neither: the bound of the radial penetration that can hide in the cell.
    Unresolved(f64),
}

/// Global bounds of the two top levels for the second-order cell test.
#[derive(Clone, Copy)]
struct TopBounds {
    /// Σ n‖r_n‖∞ (bound of |∇_S r|) and Σ n²‖r_n‖∞ (of |d²r/dt²| along great circles), mine.
    l_me: f64,
    s2_me: f64,
    /// The same for the other body.
    l_o: f64,
    s2_o: f64,
}

impl TopBounds {
    fn of(me: &RigidShape, other: &RigidShape) -> Self {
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
/// |∇G| ≤ 1 + L_o/|q|, with |q| ≥ d − ρ over the cell (ρ: the ball of [`super::nodes::cell_ball`]).
/// `f0` = F(u), `d` = |q(u)|, `w` = q̂(u), `(r_o, gn_o, n_o)` the other's surface at w.
/// Returns (the bound, its first-order part F(u) + δ|∇F(u)|).
#[allow(clippy::too_many_arguments)]
#[inline]
fn second_order_bound(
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
    let first = f0 + linear_reach(&c.cell, &u, &grad_f).min(c.delta * grad_f.norm());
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
/// |∂F/∂θ|·Δθ/2 + |∇F·φ̂|·max sin θ·Δφ/2 (a cap: its angular radius × |∇F|).
#[inline]
fn linear_reach(cell: &Cell, u: &Vector3<f64>, grad: &Vector3<f64>) -> f64 {
    if cell.is_cap() {
        return cell.sample_covering_radius() * grad.norm();
    }
    let rxy = crate::dem::nodes::hypot_fast(u.x, u.y);
    if rxy < 1e-12 {
        return cell.sample_covering_radius() * grad.norm();
    }
    let (cp, sp) = (u.x / rxy, u.y / rxy);
    let th = Vector3::new(u.z * cp, u.z * sp, -rxy);
    let ph = Vector3::new(-sp, cp, 0.0);
    let smax = if cell.theta[0] <= 0.5 * std::f64::consts::PI
        && cell.theta[1] >= 0.5 * std::f64::consts::PI
    {
        1.0
    } else {
        cell.theta[0].sin().max(cell.theta[1].sin())
    };
    grad.dot(&th).abs() * 0.5 * (cell.theta[1] - cell.theta[0])
        + grad.dot(&ph).abs() * smax * 0.5 * (cell.phi[1] - cell.phi[0])
}

/// Tests a batch of candidates of role `ro` against the other's level `lvl`; `top`: also the
/// inside test of the surface point (the ball centre at the top level) and the second-order
/// cell bound.
fn test_batch(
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

fn cand_of(n: &Node) -> Cand {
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
        delta: n.cell.sample_covering_radius(),
    }
}

/// Candidates for sub-cells of the top level of `shape` (evaluates the surface there, eight
/// at a time).
fn sub_cands(shape: &RigidShape, cells: &[Cell], out: &mut Vec<Cand>) {
    let top = shape.top();
    make_nodes(&top.evaluator, cells, top.bounds, Some(&top.map), |_, n| {
        out.push(cand_of(&n))
    });
}

/// Whether the ball (centre `q` in the other's SH frame, radius `rho`) is proven outside the
/// level whose map is `map`: |q| − ρ exceeds the map's maximum of r over the cone of
/// directions the ball subtends from the other's origin. No evaluation.
#[inline]
fn cap_clear(map: &RadialMap, q: &Vector3<f64>, rho: f64) -> bool {
    let d = q.norm();
    if d <= rho {
        return false;
    }
    if d - rho > map.max() * (1.0 + 1e-12) {
        return true;
    }
    d - rho > map.max_over_cap_sin(&[q.x, q.y, q.z], rho / d) * (1.0 + 1e-12)
}

/// Level indices used at each stage for a shape with `n_stages` stages (degree-0 levels are
/// replaced by the bounding sphere).
fn stage_levels(shape: &RigidShape) -> impl Iterator<Item = usize> + '_ {
    let l = shape.levels();
    (0..l.len()).filter(move |&j| l[j].degree > 0 || j + 1 == l.len())
}

fn level_at_stage(shape: &RigidShape, stage: usize, n_stages: usize) -> usize {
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

impl ContactScratch {
    fn next_epoch(&mut self, n: usize) -> u32 {
        if self.stamps.len() < n {
            self.stamps.resize(n, 0);
        }
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.stamps.iter_mut().for_each(|s| *s = 0);
            self.epoch = 1;
        }
        self.epoch
    }
}

/// Counters of one detection.
#[derive(Debug, Clone, Copy, Default)]
struct DetectStats {
    nodes_tested: u64,
    asperities_tested: u64,
    unresolved: u64,
    hidden: f64,
    deepest_stage: u32,
}

/// Detection: fills `scratch.asperities`.
fn detect(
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
                    let nodes = &my_level.nodes.nodes;
                    for &j in &warm.expect("warm")[ri] {
                        let n = &nodes[j as usize];
                        let q = ro.to_other(&Vector3::from(n.ball_centre));
                        if !cap_clear(omap, &q, n.ball_radius) {
                            scratch.cand.push(cand_of(n));
                        }
                    }
                }
                None => {
                    // the lens: nodes whose ball reaches the other's bounding sphere
                    for n in &my_level.nodes.nodes {
                        let q = ro.to_other(&Vector3::from(n.ball_centre));
                        if !cap_clear(omap, &q, n.ball_radius) {
                            scratch.cand.push(cand_of(n));
                        }
                    }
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
                                let n = &my_level.nodes.nodes[j];
                                let q = ro.to_other(&Vector3::from(n.ball_centre));
                                if !cap_clear(omap, &q, n.ball_radius) {
                                    scratch.cand.push(cand_of(n));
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
fn kept_nodes(sa: &Side, sb: &Side, margin: f64) -> [Vec<u32>; 2] {
    let ra = Role::new(sa, sb);
    let rb = Role::new(sb, sa);
    let mut out = [Vec::new(), Vec::new()];
    for (ri, ro) in [&ra, &rb].into_iter().enumerate() {
        let omap = &ro.other.shape.top().map;
        let reach = omap.max();
        for (j, n) in ro.me.shape.top().nodes.nodes.iter().enumerate() {
            let q = ro.to_other(&Vector3::from(n.ball_centre));
            let rho = n.ball_radius + margin;
            if q.norm() - rho > reach * (1.0 + 1e-12) {
                continue;
            }
            if !cap_clear(omap, &q, rho) {
                out[ri].push(j as u32);
            }
        }
    }
    out
}

/// Splits the unresolved top-level cells in `scratch.refine` until each is cleared, shows an
/// asperity, or can hide at most `eps` of radial penetration; cells within `link` of an
/// asperity already found are left to its patch.
#[allow(clippy::too_many_arguments)]
fn refine_top(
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

fn asperity(ro: &Role, role: u8, c: &Cand, depth: f64, n_other: &Vector3<f64>) -> Asperity {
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

/// Depth (along the other's normal) of my surface point at SH direction `u`, for a batch;
/// also the point (world) and the other's normal (world).
fn depth_batch(ro: &Role, us: &[Vector3<f64>], out: &mut [(f64, Vector3<f64>, Vector3<f64>)]) {
    let me = ro.me.shape.top();
    let ot = ro.other.shape.top();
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
fn deepest_point(ro: &Role, u0: Vector3<f64>, h0: f64, iters: u32) -> Deep {
    let mut u = u0.normalize();
    let mut h = h0.max(1e-6);
    let mut out = [(0.0, Vector3::zeros(), Vector3::zeros()); 8];
    let mut best = (f64::NEG_INFINITY, u, Vector3::zeros(), Vector3::zeros());
    for _ in 0..iters {
        let (e1, e2) = tangent_basis(&u);
        let offs = [
            (0.0, 0.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (0.0, 1.0),
            (0.0, -1.0),
            (1.0, 1.0),
            (1.0, -1.0),
            (-1.0, 1.0),
        ];
        let us: [Vector3<f64>; 8] =
            offs.map(|(a, b)| (u + e1 * (a * h) + e2 * (b * h)).normalize());
        depth_batch(ro, &us, &mut out);
        let f = |i: usize| out[i].0;
        if f(0) > best.0 {
            best = (f(0), us[0], out[0].1, out[0].2);
        }
        let mut arg = 0;
        for i in 1..8 {
            if f(i) > f(arg) {
                arg = i;
            }
        }
        if f(arg) > best.0 {
            best = (f(arg), us[arg], out[arg].1, out[arg].2);
        }
        let g1 = (f(1) - f(2)) / (2.0 * h);
        let g2 = (f(3) - f(4)) / (2.0 * h);
        let h11 = (f(1) - 2.0 * f(0) + f(2)) / (h * h);
        let h22 = (f(3) - 2.0 * f(0) + f(4)) / (h * h);
        let h12 = (f(5) - f(6) - f(3) + f(4)) / (2.0 * h * h);
        let det = h11 * h22 - h12 * h12;
        let (s1, s2) = if h11 < 0.0 && det > 0.0 {
            (-(h22 * g1 - h12 * g2) / det, -(-h12 * g1 + h11 * g2) / det)
        } else {
            let (a, b) = offs[arg];
            (a * h, b * h)
        };
        let len = crate::dem::nodes::hypot_fast(s1, s2);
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

/// Result of a deepest-point search: (depth, SH direction, world point, other's world normal).
type Deep = (f64, Vector3<f64>, Vector3<f64>, Vector3<f64>);

/// Most starts refined per patch and role by [`deepest_in_patch`].
const MAX_STARTS: usize = 4;
/// Most patches of a pair for which an unmatched patch continues a cached one's R*.
const MAX_INHERIT: usize = 16;
/// Most warm starts (the last step's maxima of a matched patch) per role in [`deepest_in_patch`].
const MAX_WARM: usize = 5;
/// Grid half-width (points each side) of the scan of [`deepest_in_patch`].
const SCAN_HALF: i32 = 10;

/// Scratch of [`deepest_in_patch`].
#[derive(Debug, Default)]
struct PatchBuf {
    /// Directions (my SH frame) of the patch's asperities, with my depth there (−∞ for the
    /// other role's asperities).
    dirs: Vec<(Vector3<f64>, f64)>,
    grid: Vec<f64>,
    gdir: Vec<Vector3<f64>>,
    idx: Vec<usize>,
    us: Vec<Vector3<f64>>,
    out: Vec<(f64, Vector3<f64>, Vector3<f64>)>,
    starts: Vec<(f64, Vector3<f64>)>,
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
fn deepest_in_patch(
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

/// Largest displacement of a point of A's (B's) bounding sphere (radius `ra`, `rb` about its
/// SH origin) seen in B's (A's) SH frame between the map A → B (`r0`, `s0`) and (`rot`,
/// `shift`) ([`op_norm_bound`] of the change of the rotation).
fn map_motion(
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

fn map_arrays(rot: &Matrix3<f64>, shift: &Vector3<f64>) -> ([[f64; 3]; 3], [f64; 3]) {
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
    /// Motion allowance μ (length units of the shapes).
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
    /// Per watched node, the motion allowance certified for it from the window's start pose
    /// ([`Self::rotation`]); a re-certification tests again only the nodes whose allowance
    /// left is below half the cap. `None` (earlier restart files): all are tested.
    #[serde(default)]
    pub allow: Option<[Vec<f64>; 2]>,
}

/// The kept nodes of role `ro` outside the patches' neighbourhoods (farther than `link` from
/// every asperity of that role's side), into `out`.
fn watch_nodes(ro: &Role, kept: &[u32], asps: &[Asperity], link: f64, out: &mut Vec<u32>) {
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

/// The largest motion allowance ≤ `mu` under which every top-level node `watch` of role `ro`
/// stays cleared from the current pose on ([`TrackCache`]); 0 when one is not cleared now. A
/// node whose ball inflated by `mu` passes the cap test needs no evaluation; a cell whose own
/// bound would hold the allowance below a tenth of `mu` is split in four (at most 3 times) and
/// the parts are tested the same way.
///
/// `allow`: per watched node, its allowance from the pose of its last test (empty: none yet),
/// reduced here by `moved`, the motion bound since that pose. A node whose allowance left is
/// ≥ `mu`/2 is not tested again: the motion bound bounds the displacement of every point, so
/// by the triangle inequality every pose within the allowance left of this one is within the
/// tested allowance of the earlier pose. Tested nodes get their new allowance.
fn track_safe(
    ro: &Role,
    watch: &[u32],
    allow: &mut Vec<f64>,
    moved: f64,
    mu: f64,
    certified: bool,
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
    if allow.len() == watch.len() {
        allow.iter_mut().for_each(|a| *a -= moved);
    } else {
        allow.clear();
        allow.resize(watch.len(), f64::NEG_INFINITY);
    }
    let retest = 0.5 * mu;
    cands.clear();
    owner.clear();
    for (i, &j) in watch.iter().enumerate() {
        if allow[i] >= retest {
            continue;
        }
        allow[i] = mu;
        let n = &me.top().nodes.nodes[j as usize];
        let q = ro.to_other(&Vector3::from(n.ball_centre));
        if !cap_clear(omap, &q, n.ball_radius + mu) {
            cands.push(cand_of(n));
            owner.push(i as u32);
        }
    }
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
                if a <= 0.0 {
                    allowed = 0.0;
                    break 'levels;
                }
            }
        }
        if split.is_empty() {
            break;
        }
        cells.clear();
        for c in &split {
            cells.extend_from_slice(&c.cell.quarters());
        }
        cands.clear();
        owner.clear();
        let top = me.top();
        make_nodes(
            &top.evaluator,
            &cells,
            top.bounds,
            Some(&top.map),
            |i, n| {
                let c = cand_of(&n);
                if !cap_clear(omap, &ro.to_other(&c.centre), c.rho + mu) {
                    cands.push(c);
                    owner.push(split_owner[i / 4]);
                }
            },
        );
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
    allowed
}

/// (penetration, normal A → B or `None`, contact point) of a patch from its deepest points.
fn patch_frame(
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
fn depth_gradient(ev: &PointEvaluator, q: &Vector3<f64>) -> Vector3<f64> {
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

/// The geometry of a tracked call ([`TrackCache`]), or `None` when the window is closed (out
/// of steps, motion above an allowance that cannot be re-certified, a patch whose roles
/// changed sign): the caller then runs a detection.
#[allow(clippy::too_many_arguments)]
fn track_geos(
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
    if recert || map_motion(&t.rotation, &t.shift, &ra.rot, &ra.shift, rad_a, rad_b) > t.margin {
        // the allowance is used up: test the watched nodes again at this pose (the window's
        // call count runs on, so a detection still comes every `track_steps` calls)
        let watch = t.watch.as_ref()?;
        let mu = opts.track_margin.max(0.0) * 0.5 * link;
        let moved = map_motion(&t.rotation, &t.shift, &ra.rot, &ra.shift, rad_a, rad_b);
        let allow = t.allow.get_or_insert_with(Default::default);
        let mut allowed = mu;
        for (ri, ro) in [&ra, &rb].into_iter().enumerate() {
            if allowed > 0.0 {
                let a = track_safe(
                    ro,
                    &watch[ri],
                    &mut allow[ri],
                    moved,
                    mu,
                    opts.certified_top,
                    scratch,
                );
                allowed = allowed.min(a);
            }
        }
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
                let r = deepest_point(ro, Vector3::from(*m), h, opts.track_iterations);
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
fn refresh_kept(
    sa: &Side,
    sb: &Side,
    det: &mut DetectionCache,
    t: &mut TrackCache,
    ra: &Role,
) -> Option<bool> {
    let watch = t.watch.as_mut()?;
    let kept = kept_nodes(sa, sb, det.margin);
    let allow = t.allow.get_or_insert_with(Default::default);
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
        let has = allow[ri].len() == old_watch.len();
        let new_allow: Vec<f64> = new_watch
            .iter()
            .map(|j| match old_watch.binary_search(j) {
                Ok(i) if has => allow[ri][i],
                _ => {
                    added = true;
                    f64::NEG_INFINITY
                }
            })
            .collect();
        watch[ri] = new_watch;
        allow[ri] = new_allow;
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
fn same_patches(prev: &TrackCache, geos: &[PatchGeo], tol: f64) -> bool {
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
#[allow(clippy::too_many_arguments)]
fn open_track(
    sa: &Side,
    sb: &Side,
    det: &DetectionCache,
    scratch: &mut ContactScratch,
    link: f64,
    opts: &DetectOptions,
    geos: &[PatchGeo],
    prev: Option<&TrackCache>,
) -> Option<TrackCache> {
    let mu = opts.track_margin.max(0.0) * 0.5 * link;
    if mu <= 0.0 {
        return None;
    }
    let ra = Role::new(sa, sb);
    let rb = Role::new(sb, sa);
    let mut allowed = mu;
    let mut watch: [Vec<u32>; 2] = Default::default();
    let mut allow: [Vec<f64>; 2] = Default::default();
    let (rad_a, rad_b) = (
        sa.shape.max_radius_about_origin(),
        sb.shape.max_radius_about_origin(),
    );
    for (ri, ro) in [&ra, &rb].into_iter().enumerate() {
        if allowed > 0.0 {
            watch_nodes(ro, &det.kept[ri], &scratch.asperities, link, &mut watch[ri]);
            let mut moved = 0.0;
            if let Some(p) = prev
                && let (Some(w), Some(a)) = (&p.watch, &p.allow)
                && w[ri] == watch[ri]
                && a[ri].len() == watch[ri].len()
            {
                allow[ri].clone_from(&a[ri]);
                moved = map_motion(&p.rotation, &p.shift, &ra.rot, &ra.shift, rad_a, rad_b);
            }
            let a = track_safe(
                ro,
                &watch[ri],
                &mut allow[ri],
                moved,
                mu,
                opts.certified_top,
                scratch,
            );
            allowed = allowed.min(a);
        }
    }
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
        watch: Some(watch),
        allow: Some(allow),
    })
}

/// Whether the depth of role `ro` stays positive along the great-circle arc from `u` to `v`
/// (excluding `u`), sampled every `step` rad (at most 64 samples).
fn arc_positive(ro: &Role, u: &Vector3<f64>, v: &Vector3<f64>, step: f64) -> bool {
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
fn regroup(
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
struct PatchGeo {
    count: [u32; 2],
    area_mean: f64,
    volume: f64,
    vgrad: Vector3<f64>,
    vmoment: Vector3<f64>,
    da: Deep,
    db: Deep,
    penetration: f64,
    normal: Vector3<f64>,
    point: Vector3<f64>,
    cached: Option<CachedPatch>,
    /// Refined local maxima of the depth, per role.
    maxima: [Vec<Deep>; 2],
}

/// Hertz R* from the mean curvatures of both degree-N surfaces at the deepest points of a
/// patch (1/R* = H_A + H_B, `shape::local_geometry`); `None` when a direction is within ~3° of
/// its SH pole (the (θ, φ) formulas are singular there), a depth is not positive, or the sum
/// is not positive (a concave contact).
fn local_hertz_radius(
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
type Deepest = (f64, Vector3<f64>, Vector3<f64>);

fn find(parent: &mut [u32], mut i: u32) -> u32 {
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
fn cluster(scratch: &mut ContactScratch, link: f64) -> usize {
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

/// Contact between two bodies with the default [`DetectOptions`].
#[allow(clippy::too_many_arguments)]
pub fn contact_pair(
    a: &RigidShape,
    state_a: &BodyState,
    b: &RigidShape,
    state_b: &BodyState,
    model: &ContactModel,
    dt: f64,
    cache: &mut PairCache,
    scratch: &mut ContactScratch,
) -> Result<PairResult, DemError> {
    contact_pair_with(
        a,
        state_a,
        b,
        state_b,
        model,
        dt,
        cache,
        scratch,
        &DetectOptions::default(),
    )
}

fn check_state(s: &BodyState, w: &str) -> Result<(), DemError> {
    if !s.pose.is_finite()
        || !s
            .velocity
            .iter()
            .chain(s.angular_velocity.iter())
            .all(|v| v.is_finite())
    {
        return Err(DemError::NonFinite(format!(
            "the state of body {w} is not finite"
        )));
    }
    Ok(())
}

/// [`contact_pair`] with explicit detection options.
#[allow(clippy::too_many_arguments)]
pub fn contact_pair_with(
    a: &RigidShape,
    state_a: &BodyState,
    b: &RigidShape,
    state_b: &BodyState,
    model: &ContactModel,
    dt: f64,
    cache: &mut PairCache,
    scratch: &mut ContactScratch,
    opts: &DetectOptions,
) -> Result<PairResult, DemError> {
    // stage 0: certified bounding spheres about the SH origins
    let oa = state_a.pose.position + state_a.pose.rotation * a.sh_origin_body();
    let ob = state_b.pose.position + state_b.pose.rotation * b.sh_origin_body();
    let reach = a.max_radius_about_origin() + b.max_radius_about_origin();
    let d2 = (oa - ob).norm_squared();
    if d2 > reach * reach {
        cache.patches.clear();
        cache.last_stage = 0;
        cache.detection = None;
        cache.volume_axes = None;
        return Ok(PairResult::default());
    }
    if !(dt.is_finite() && dt >= 0.0) {
        return Err(DemError::InvalidParameter(format!(
            "time step must be ≥ 0 and finite, got {dt}"
        )));
    }
    if !d2.is_finite() {
        return Err(DemError::NonFinite("a pose is not finite".into()));
    }
    check_state(state_a, "A")?;
    check_state(state_b, "B")?;
    let (o_a, m_a) = a.sh_frame(&state_a.pose);
    let (o_b, m_b) = b.sh_frame(&state_b.pose);
    let sa = Side {
        shape: a,
        origin: o_a,
        rot: m_a,
    };
    let sb = Side {
        shape: b,
        origin: o_b,
        rot: m_b,
    };
    let link = 2.0 * a.top().nodes.spacing.max(b.top().nodes.spacing);
    let rel = Role::new(&sa, &sb);
    let counts = [a.top().nodes.len() as u32, b.top().nodes.len() as u32];
    let coherent = opts.coherence && !opts.brute_force;
    let h0 = 0.5 * std::f64::consts::TAU
        / a.top()
            .nodes
            .equator_points
            .max(b.top().nodes.equator_points) as f64;
    let tracking = coherent && opts.track_steps > 0 && !model.needs_volume();
    if let Some(geos) = tracking
        .then(|| track_geos(&sa, &sb, cache, opts, counts, h0, link, scratch))
        .flatten()
    {
        let res = PairResult {
            in_contact: !geos.is_empty(),
            reused_detection: true,
            tracked: true,
            ..Default::default()
        };
        if geos.is_empty() {
            // a window without patches: no asperity can have appeared
            return Ok(res);
        }
        return apply_laws(res, geos, state_a, state_b, a, b, model, dt, cache);
    }
    let prev_track = cache.track.take();
    let warm = coherent
        && cache.detection.as_ref().is_some_and(|d| {
            d.node_counts == counts
                && d.motion(
                    &rel.rot,
                    &rel.shift,
                    a.max_radius_about_origin(),
                    b.max_radius_about_origin(),
                ) <= d.margin
        });
    if !warm {
        cache.detection = None;
    }
    let ds = detect(
        &sa,
        &sb,
        opts,
        link,
        scratch,
        cache.detection.as_ref().map(|d| &d.kept),
    );
    // the kept cells are planned from the second call of a pair near contact on (a single
    // call with a fresh cache does not pay for them)
    if coherent && !warm && cache.last_stage > 0 {
        let margin = opts.coherence_margin.max(0.0) * 0.5 * link;
        cache.detection = Some(DetectionCache {
            rotation: [0, 1, 2].map(|i| [0, 1, 2].map(|j| rel.rot[(i, j)])),
            shift: [rel.shift.x, rel.shift.y, rel.shift.z],
            margin,
            node_counts: counts,
            kept: kept_nodes(&sa, &sb, margin),
        });
    }
    cache.last_stage = ds.deepest_stage;
    let mut res = PairResult {
        reused_detection: warm,
        nodes_tested: ds.nodes_tested,
        asperities_tested: ds.asperities_tested,
        unresolved_cells: ds.unresolved,
        hidden_penetration: ds.hidden.max(0.0),
        ..Default::default()
    };
    if scratch.asperities.is_empty() {
        cache.patches.clear();
        cache.volume_axes = None;
        if tracking {
            // a window without patches: no detection while the kept nodes stay cleared
            cache.track = cache.detection.as_ref().and_then(|d| {
                let prev = prev_track.as_ref().filter(|_| warm);
                open_track(&sa, &sb, d, scratch, link, opts, &[], prev)
            });
        }
        return Ok(res);
    }
    res.in_contact = true;
    let n_patches = cluster(scratch, link);
    let ra = Role::new(&sa, &sb);
    let rb = Role::new(&sb, &sa);
    let mut geos: Vec<PatchGeo> = Vec::with_capacity(n_patches);
    for p in 0..n_patches {
        // deepest asperity of each role, areas, area-weighted normals
        let mut best: [Option<Deepest>; 2] = [None, None];
        let mut area = [0.0f64; 2];
        let mut vol_est = [0.0f64; 2];
        let mut grad = Vector3::zeros();
        let mut count = [0u32; 2];
        for (i, s) in scratch.asperities.iter().enumerate() {
            if scratch.parent[i] as usize != p {
                continue;
            }
            let r = s.role as usize;
            count[r] += 1;
            area[r] += s.area;
            vol_est[r] += s.area * s.depth;
            if r == 0 {
                grad += s.normal * s.area;
            } else {
                grad -= s.normal * s.area;
            }
            if best[r].is_none_or(|b| s.depth > b.0) {
                best[r] = Some((s.depth, s.dir, s.world));
            }
        }
        // warm start from the cache when a cached patch is near
        let centre_guess = best[0].or(best[1]).map(|b| b.2).unwrap_or(oa);
        let pa_guess = state_a.pose.inverse_transform_point(&centre_guess);
        let cached = cache.nearest_patch(&pa_guess, 3.0 * link);
        let start_a = match (best[0], cached) {
            (Some(b), _) => b.1,
            (None, Some(c)) => Vector3::from(c.deepest_a),
            (None, None) => {
                let w = best[1].map(|b| b.2).unwrap_or(o_b);
                (m_a.transpose() * (w - o_a)).normalize()
            }
        };
        let start_b = match (best[1], cached) {
            (Some(b), _) => b.1,
            (None, Some(c)) => Vector3::from(c.deepest_b),
            (None, None) => {
                let w = best[0].map(|b| b.2).unwrap_or(o_a);
                (m_b.transpose() * (w - o_b)).normalize()
            }
        };
        // warm starts: the cached patch's deepest directions and the maxima its tracking
        // window followed (a fixed array: no allocation)
        let mut warm = [[Vector3::zeros(); MAX_WARM]; 2];
        let mut n_warm = [0usize; 2];
        if let Some(c) = cached {
            let mut push = |r: usize, u: Vector3<f64>| {
                if n_warm[r] < MAX_WARM && u.norm() > 0.0 {
                    warm[r][n_warm[r]] = u;
                    n_warm[r] += 1;
                }
            };
            push(0, Vector3::from(c.deepest_a));
            push(1, Vector3::from(c.deepest_b));
            if let Some(t) = prev_track.as_ref()
                && let Some(k) = cache.patches.iter().position(|x| x.id == c.id)
                && let Some(tp) = t.patches.get(k)
            {
                for r in 0..2 {
                    for m in &tp.maxima[r] {
                        push(r, Vector3::from(*m));
                    }
                }
            }
        }
        scratch.maxima[0].clear();
        scratch.maxima[1].clear();
        let da = deepest_in_patch(
            &ra,
            0,
            p,
            start_a,
            &warm[0][..n_warm[0]],
            h0,
            opts.deepest_iterations,
            &scratch.asperities,
            &scratch.parent,
            &mut scratch.patch_buf,
            &mut scratch.maxima[0],
        );
        let db = deepest_in_patch(
            &rb,
            1,
            p,
            start_b,
            &warm[1][..n_warm[1]],
            h0,
            opts.deepest_iterations,
            &scratch.asperities,
            &scratch.parent,
            &mut scratch.patch_buf,
            &mut scratch.maxima[1],
        );
        let (penetration, normal, point) = patch_frame(&da, &db, centre_guess);
        let normal = normal.unwrap_or_else(|| {
            let d = ob - oa;
            res.warnings.push(
                "no contact normal could be found (coincident or nested particles): the line of SH origins is used".into(),
            );
            if d.norm() > 0.0 {
                d.normalize()
            } else {
                Vector3::z()
            }
        });
        let area_mean = if count[0] > 0 && count[1] > 0 {
            0.5 * (area[0] + area[1])
        } else {
            area[0].max(area[1])
        };
        let volume = if count[0] > 0 && count[1] > 0 {
            0.5 * (vol_est[0] + vol_est[1])
        } else {
            vol_est[0].max(vol_est[1])
        };
        let vgrad = 0.5 * grad;
        geos.push(PatchGeo {
            count,
            area_mean,
            volume,
            vgrad,
            vmoment: Vector3::zeros(),
            da,
            db,
            penetration,
            normal,
            point,
            cached,
            maxima: [0, 1].map(|r| scratch.maxima[r].clone()),
        });
    }
    {
        let find_cached = |point: &Vector3<f64>| {
            cache.nearest_patch(&state_a.pose.inverse_transform_point(point), 3.0 * link)
        };
        geos = regroup(geos, &ra, &rb, find_cached);
    }
    if model.needs_volume() {
        // the pair's overlap volume over a domain that does not depend on the patches
        // (`volume::role_nodes`), about axes fixed for the whole contact: the deepest
        // directions of the deepest patch at the first step, or the line of SH origins
        let axes = *cache.volume_axes.get_or_insert_with(|| {
            let pick = |r: usize, fallback: Vector3<f64>| {
                geos.iter()
                    .map(|g| if r == 0 { g.da } else { g.db })
                    .filter(|d| d.0 > 0.0)
                    .max_by(|x, y| x.0.total_cmp(&y.0))
                    .map(|d| d.1.normalize())
                    .unwrap_or(fallback)
            };
            let ab = (m_a.transpose() * (o_b - o_a)).normalize();
            let ba = (m_b.transpose() * (o_a - o_b)).normalize();
            let (x, y) = (pick(0, ab), pick(1, ba));
            [[x.x, x.y, x.z], [y.x, y.y, y.z]]
        });
        let step = 0.5 * h0;
        if volume::fd_debug() {
            volume::fd_report(&ra, Vector3::from(axes[0]), step, "A");
            volume::fd_report(&rb, Vector3::from(axes[1]), step, "B");
        }
        let mut nodes: [Vec<volume::VolNode>; 2] = [Vec::new(), Vec::new()];
        let ok = [
            volume::role_nodes(&ra, Vector3::from(axes[0]), step, &mut nodes[0]),
            volume::role_nodes(&rb, Vector3::from(axes[1]), step, &mut nodes[1]),
        ];
        // both origins outside the other: V = ½(V_A + V_B); one inside: the other's view
        let weight = match ok {
            [true, true] => [0.5, 0.5],
            [true, false] => [1.0, 0.0],
            [false, true] => [0.0, 1.0],
            [false, false] => {
                res.warnings.push(
                    "both SH origins are inside the other body: the overlap volume is the asperity estimate".into(),
                );
                [0.0, 0.0]
            }
        };
        if ok[0] || ok[1] {
            for g in geos.iter_mut() {
                g.volume = 0.0;
                g.vgrad = Vector3::zeros();
                g.vmoment = Vector3::zeros();
            }
            // each node's share goes to the nearest patch (only the split among the patches
            // depends on them; the pair's V, force and torque do not)
            for (r, list) in nodes.iter().enumerate() {
                let sign = if r == 0 { weight[r] } else { -weight[r] };
                for nd in list {
                    let gi = (0..geos.len())
                        .min_by(|&x, &y| {
                            (geos[x].point - nd.point)
                                .norm_squared()
                                .total_cmp(&(geos[y].point - nd.point).norm_squared())
                        })
                        .unwrap_or(0);
                    let g = &mut geos[gi];
                    g.volume += weight[r] * nd.dv;
                    g.vgrad += nd.dg * sign;
                    g.vmoment += (nd.point - g.point).cross(&nd.dg) * sign;
                }
            }
        }
    }
    let track = if tracking {
        cache.detection.as_ref().and_then(|d| {
            let prev = prev_track.as_ref().filter(|_| warm);
            open_track(&sa, &sb, d, scratch, link, opts, &geos, prev)
        })
    } else {
        None
    };
    let res = apply_laws(res, geos, state_a, state_b, a, b, model, dt, cache)?;
    cache.track = track;
    Ok(res)
}

/// The contact laws on the patches' geometry: forces, torques, springs, the new patch cache.
#[allow(clippy::too_many_arguments)]
fn apply_laws(
    mut res: PairResult,
    geos: Vec<PatchGeo>,
    state_a: &BodyState,
    state_b: &BodyState,
    a: &RigidShape,
    b: &RigidShape,
    model: &ContactModel,
    dt: f64,
    cache: &mut PairCache,
) -> Result<PairResult, DemError> {
    let meff = super::law::effective_mass(state_a.mass, state_b.mass);
    let hertz_r = super::law::hertz_radius(a.mean_radius(), b.mean_radius(), 0.0);
    let mut new_cache: Vec<CachedPatch> = Vec::with_capacity(geos.len());
    let xa = state_a.pose.position;
    let xb = state_b.pose.position;
    let v_total: f64 = geos.iter().map(|g| g.volume).sum();
    let volume_law = matches!(model.normal, super::law::NormalLaw::Volume { .. });
    let hertz_law = matches!(model.normal, super::law::NormalLaw::Hertz { .. });
    let (fa, fb) = (a.sh_frame(&state_a.pose), b.sh_frame(&state_b.pose));
    // Hertz: a patch without a cached match (its point moved more than the match reach, as
    // when a deeper maximum is found at the other end of a deep overlap) continues the nearest
    // cached patch that no other patch continues, one to one, and keeps its R*: U(δ) at fixed
    // δ does not jump with a re-frozen R*. Only patches beyond those get a new R*.
    let mut inherit = [0.0f64; MAX_INHERIT];
    if hertz_law && geos.len() <= MAX_INHERIT && geos.iter().any(|g| g.cached.is_none()) {
        let mut used = [false; MAX_INHERIT];
        let ncached = cache.patches.len().min(MAX_INHERIT);
        for g in &geos {
            if let Some(c) = g.cached
                && let Some(k) = cache.patches[..ncached].iter().position(|x| x.id == c.id)
            {
                used[k] = true;
            }
        }
        for (gi, g) in geos.iter().enumerate() {
            if g.cached.is_some() {
                continue;
            }
            let p = state_a.pose.inverse_transform_point(&g.point);
            let near = (0..ncached)
                .filter(|&k| !used[k] && cache.patches[k].radius > 0.0)
                .min_by(|&x, &y| {
                    (cache.patches[x].point_in_a - p)
                        .norm_squared()
                        .total_cmp(&(cache.patches[y].point_in_a - p).norm_squared())
                });
            if let Some(k) = near {
                used[k] = true;
                inherit[gi] = cache.patches[k].radius;
            }
        }
    }
    for (gi, g) in geos.into_iter().enumerate() {
        let PatchGeo {
            count,
            area_mean,
            volume,
            vgrad,
            vmoment,
            penetration,
            normal,
            point,
            cached,
            da,
            db,
            ..
        } = g;
        // kinematics at the contact point
        let va = state_a.velocity + state_a.angular_velocity.cross(&(point - xa));
        let vb = state_b.velocity + state_b.angular_velocity.cross(&(point - xb));
        let mut spring = cached
            .map(|c| c.spring)
            .unwrap_or(TangentialSpring::new(normal));
        // Hertz: R* frozen per patch at its first step, 1/R* = H_A + H_B at the deepest points
        let radius = match (hertz_law, cached) {
            (false, _) => hertz_r,
            (true, Some(c)) if c.radius > 0.0 => c.radius,
            (true, _) if gi < MAX_INHERIT && inherit[gi] > 0.0 => inherit[gi],
            (true, _) => local_hertz_radius(a, &da, b, &db).unwrap_or(hertz_r),
        };
        // the pair laws of δ: the elastic force and couple are −U'(δ) ∂δ/∂(x_B, θ_B)
        let (penetration_gradient, penetration_moment) = if volume_law {
            (Vector3::zeros(), Vector3::zeros())
        } else {
            penetration_gradient(a, &fa, b, &fb, &da, &db, &point)
        };
        let pf = model.patch_response(
            &PatchGeometry {
                penetration,
                penetration_gradient,
                penetration_moment,
                radius,
                // the volume law's energy is W of the pair's whole overlap volume, shared
                // among the patches in proportion to their volumes (a potential however the
                // overlap is split into patches)
                volume: if volume_law { v_total } else { volume },
                volume_gradient: if model.needs_volume() {
                    vgrad
                } else {
                    Vector3::zeros()
                },
                volume_moment: vmoment,
                normal,
                relative_velocity: vb - va,
                spin_about_normal: 0.5
                    * (state_a.angular_velocity + state_b.angular_velocity).dot(&normal),
                relative_angular_velocity: state_b.angular_velocity - state_a.angular_velocity,
                effective_mass: meff,
            },
            &mut spring,
            dt,
        );
        let elastic_energy = if volume_law && v_total > 0.0 {
            pf.elastic_energy * (volume / v_total)
        } else {
            pf.elastic_energy
        };
        let f_b = pf.force;
        let f_a = -f_b;
        res.force_on_b += f_b;
        res.force_on_a += f_a;
        res.torque_on_a += (point - xa).cross(&f_a) - pf.couple;
        res.torque_on_b += (point - xb).cross(&f_b) + pf.couple;
        if model.rolling_friction > 0.0 {
            res.torque_on_a -= pf.rolling_couple;
            res.torque_on_b += pf.rolling_couple;
        }
        let id = match cached {
            Some(c) if !new_cache.iter().any(|n| n.id == c.id) => c.id,
            _ => {
                cache.next_id += 1;
                cache.next_id
            }
        };
        new_cache.push(CachedPatch {
            id,
            point_in_a: state_a.pose.inverse_transform_point(&point),
            deepest_a: [da.1.x, da.1.y, da.1.z],
            deepest_b: [db.1.x, db.1.y, db.1.z],
            spring,
            radius: if hertz_law { radius } else { 0.0 },
        });
        res.patches.push(PatchResult {
            id,
            point,
            normal,
            overlap_volume: volume,
            max_penetration: penetration,
            normal_force: pf.normal_force,
            tangential_force: pf.tangential_force,
            slip: pf.slip,
            elastic_energy,
            tangential_energy: pf.tangential_energy,
            nonconservative_force: pf.nonconservative,
            rolling_couple: pf.rolling_couple,
            rolling_energy: pf.rolling_energy,
            damping_dissipated: pf.damping_dissipated,
            friction_dissipated: pf.friction_dissipated,
            asperities: count,
            area: area_mean,
        });
    }
    // the exact reaction: force on A is minus force on B, patch by patch
    res.force_on_a = -res.force_on_b;
    cache.patches = new_cache;
    if res.patches.iter().any(|p| !p.normal_force.is_finite()) {
        return Err(DemError::NonFinite("a contact force is not finite".into()));
    }
    Ok(res)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    /// `depth_gradient` against central differences of the depth of `depth_batch`,
    /// (r(ŵ) − |q|)(ŵ·n), in q on a bumpy degree-12 surface: points 3 % inside and 2 % outside
    /// at 40 directions, at sin θ = 0.06 (the (θ, φ) formulas' edge) and at 0.01 (the
    /// differences' fallback, step 1e-6 |q|, against a step of 3e-6 |q| here).
    #[test]
    fn depth_gradient_matches_central_differences() {
        let c = crate::dem::reference::bumpy_sphere(12);
        let ev = PointEvaluator::new(&c);
        let depth = |q: &Vector3<f64>| {
            let mut o = [(0.0, 0.0, Vector3::zeros())];
            eval_other(&ev, &[*q], &mut o);
            let l = q.norm();
            (o[0].0 - l) * (q / l).dot(&o[0].2).max(0.0)
        };
        let mut dirs = Vec::new();
        let mut x = 0.61f64;
        for _ in 0..40 {
            x = (x * 997.0 + 0.123).fract();
            let z = 2.0 * x - 1.0;
            x = (x * 997.0 + 0.123).fract();
            let p = std::f64::consts::TAU * x;
            let s = (1.0 - z * z).sqrt();
            dirs.push(Vector3::new(s * p.cos(), s * p.sin(), z));
        }
        for st in [0.06f64, 0.01] {
            for (p, z) in [(0.3f64, 1.0f64), (2.0, -1.0), (4.1, 1.0)] {
                dirs.push(Vector3::new(
                    st * p.cos(),
                    st * p.sin(),
                    z * (1.0 - st * st).sqrt(),
                ));
            }
        }
        let (mut worst, mut worst_pole) = (0.0f64, 0.0f64);
        for (i, u) in dirs.iter().enumerate() {
            for f in [0.97, 1.02] {
                let q = u * (f * ev.eval_dir([u.x, u.y, u.z]));
                let g = depth_gradient(&ev, &q);
                let h = 3e-6 * q.norm();
                let fd = Vector3::from_fn(|k, _| {
                    let mut e = Vector3::zeros();
                    e[k] = h;
                    (depth(&(q + e)) - depth(&(q - e))) / (2.0 * h)
                });
                let err = (g - fd).norm() / fd.norm();
                if i < 40 {
                    worst = worst.max(err);
                } else {
                    worst_pole = worst_pole.max(err);
                }
            }
        }
        eprintln!(
            "depth gradient against differences: {worst:.2e}, near the poles {worst_pole:.2e}"
        );
        assert!(worst <= 1e-7, "depth gradient {worst:e}");
        assert!(
            worst_pole <= 1e-7,
            "depth gradient near the poles {worst_pole:e}"
        );
    }

    /// `op_norm_bound` against the largest singular value (SVD), and its ratio to the exact
    /// ‖R − R0‖₂ = 2 sin(θ/2) of two rotations θ apart.
    #[test]
    fn op_norm_bound_is_above_the_largest_singular_value() {
        let mut worst_rot = 0.0f64;
        for k in 0..200 {
            let t = k as f64;
            let m =
                Matrix3::from_fn(|i, j| ((t + 1.0) * (i as f64 + 0.3) * (j as f64 + 1.7)).sin());
            let s = m.svd(false, false).singular_values.max();
            let b = op_norm_bound(&m);
            assert!(b >= s && b <= s * 3f64.sqrt() * (1.0 + 1e-9), "{b} vs {s}");
            let axis = Vector3::new(t.sin(), (2.0 * t).cos(), 0.3 + t.cos()).normalize();
            let theta = 1e-6 * (1.0 + t);
            let r0 = UnitQuaternion::from_scaled_axis(Vector3::new(0.2, -0.4, 0.9) * (t * 0.1));
            let r = UnitQuaternion::from_scaled_axis(axis * theta) * r0;
            let d = r.to_rotation_matrix().matrix() - r0.to_rotation_matrix().matrix();
            let exact = 2.0 * (0.5 * theta).sin();
            let b = op_norm_bound(&d);
            assert!(b >= exact * (1.0 - 1e-8), "{b} vs {exact}");
            worst_rot = worst_rot.max(b / exact);
        }
        // Gershgorin on (R − R0)ᵀ(R − R0) = 2(1 − cos θ)(I − nnᵀ): the largest row sum is at
        // most (1 + √3)/2 times its eigenvalue, so the bound is ≤ 1.17 × the exact norm
        assert!(worst_rot < 1.17, "{worst_rot}");
    }
}
