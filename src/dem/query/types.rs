//! Types of the pair query: body states, caches kept across steps, results, options, scratch.

use super::*;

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
    pub(super) fn nearest_patch(
        &self,
        point_in_a: &Vector3<f64>,
        reach: f64,
    ) -> Option<CachedPatch> {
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
    pub(super) fn motion(&self, rot: &Matrix3<f64>, shift: &Vector3<f64>, ra: f64, rb: f64) -> f64 {
        map_motion(&self.rotation, &self.shift, rot, shift, ra, rb)
    }
}

/// An upper bound of the operator norm ‖M‖₂ of any 3 × 3 matrix: √ of the largest
/// Gershgorin row sum of MᵀM (≥ its largest eigenvalue), with relative slack 1e-12. For a
/// difference of two rotations θ apart it is 1 … 1.17 × the exact 2 sin(θ/2), where the
/// Frobenius norm is √2 × it.
pub(super) fn op_norm_bound(m: &Matrix3<f64>) -> f64 {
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
    /// Plan the kept cells ([`DetectionCache`]) and open a tracking window at a pair's first
    /// call too, for callers that call the pair again (the simulator: its step 1 is then
    /// tracked). `false` (default): from the second call on, so a single call does not pay.
    pub plan_first_call: bool,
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
            plan_first_call: false,
        }
    }
}

/// A candidate cell under test.
#[derive(Debug, Clone, Copy)]
pub(super) struct Cand {
    pub(super) cell: Cell,
    /// Ball centre (own SH frame) and radius.
    pub(super) centre: Vector3<f64>,
    pub(super) rho: f64,
    /// Surface point, normal (own SH frame), area (top level only).
    pub(super) point: Vector3<f64>,
    pub(super) normal: Vector3<f64>,
    pub(super) area: f64,
    /// r at the sample direction, tangential gradient ∇_S r (own SH frame) there, and the
    /// cell's covering radius about it (rad).
    pub(super) r: f64,
    pub(super) grad: Vector3<f64>,
    pub(super) delta: f64,
    /// [`Node::sin_max`] and the half-widths ½(θ₁ − θ₀), ½(φ₁ − φ₀) of the cell, for
    /// [`linear_reach`] (carried from the node: no `sin` per test).
    pub(super) sin_max: f64,
    pub(super) half_theta: f64,
    pub(super) half_phi: f64,
}

/// Most split cells a [`SplitSide`] holds (beyond: made afresh each time, not kept).
pub(super) const SPLIT_CELLS: usize = 32;

/// The four sub-cells' candidates of top-level cells that a re-certification split
/// ([`track_safe`]), for one role of a pair: they are pose-independent (my SH frame; my top
/// level's evaluator, bounds and map, identified by
/// [`crate::dem::nodes::NodeSet::id`]), so a later split of the
/// same cell reads them instead of evaluating the surface again. At most [`SPLIT_CELLS`]
/// cells; keys ascending.
#[derive(Debug, Clone, Default)]
pub(super) struct SplitSide {
    /// `NodeSet::id` of the top level the entries were made from (0: none).
    set: u64,
    /// The split cell's bits (θ₀, θ₁, φ₀, φ₁), ascending.
    keys: Vec<[u64; 4]>,
    /// Its quarters' candidates ([`Cell::quarters`] order).
    subs: Vec<[Cand; 4]>,
}

impl SplitSide {
    fn key(c: &Cell) -> [u64; 4] {
        [c.theta[0], c.theta[1], c.phi[0], c.phi[1]].map(f64::to_bits)
    }

    /// Empties the table unless it was made from the set `id`.
    pub(super) fn bind(&mut self, id: u64) {
        if self.set != id {
            self.keys.clear();
            self.subs.clear();
            self.set = id;
        }
    }

    /// The quarters of `c`, if held.
    #[inline]
    pub(super) fn get(&self, c: &Cell) -> Option<&[Cand; 4]> {
        let k = Self::key(c);
        self.keys.binary_search(&k).ok().map(|i| &self.subs[i])
    }

    /// Keeps the quarters `q` of `c` (nothing when full or already held).
    pub(super) fn put(&mut self, c: &Cell, q: [Cand; 4]) {
        let k = Self::key(c);
        if let Err(i) = self.keys.binary_search(&k)
            && self.keys.len() < SPLIT_CELLS
        {
            self.keys.insert(i, k);
            self.subs.insert(i, q);
        }
    }

    /// Cells held.
    #[cfg(test)]
    pub(super) fn len(&self) -> usize {
        self.keys.len()
    }
}

/// The split cells of both roles ([`SplitSide`]); a cache of values made from the shapes, so
/// two of them always compare equal and serde skips them (a restart makes them again).
#[derive(Debug, Clone, Default)]
pub(super) struct SplitCache(pub(super) [SplitSide; 2]);

impl PartialEq for SplitCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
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
    pub(super) cand: Vec<Cand>,
    pub(super) keep: [Vec<Cand>; 2],
    pub(super) next: Vec<Cand>,
    pub(super) stamps: Vec<u32>,
    pub(super) epoch: u32,
    pub(super) refine: Vec<(Cand, f64)>,
    pub(super) refine_next: Vec<(Cand, f64)>,
    pub(super) cells: Vec<Cell>,
    /// Index of the watched node each candidate of [`track_safe`] belongs to (`next`, `cand`).
    pub(super) owner: [Vec<u32>; 2],
    /// [`track_safe`]'s sub-cells made afresh, and per split cell the index of its first one
    /// there (`u32::MAX`: read from the [`SplitSide`]).
    pub(super) fresh: Vec<Cand>,
    pub(super) fresh_at: Vec<u32>,
    /// [`track_safe`]'s nodes tried at a grade of the inflated cap test, those it cleared and
    /// those it did not.
    pub(super) grade: [Vec<u32>; 3],
    /// Per role, the watched nodes' allowances left and a copy ([`certify_roles`],
    /// `certified_out`).
    pub(super) left: [[Vec<f64>; 2]; 2],
    /// `certified_out`'s node lists (query/pair.rs).
    pub(super) skip: [Vec<u32>; 2],
    /// Asperities of the last call (both roles).
    pub asperities: Vec<Asperity>,
    pub(super) parent: Vec<u32>,
    pub(super) order: Vec<u32>,
    pub(super) patch_buf: PatchBuf,
    /// Refined local maxima of the depth of the last patch searched, per role.
    pub(super) maxima: [Vec<Deep>; 2],
}

impl ContactScratch {
    pub(super) fn next_epoch(&mut self, n: usize) -> u32 {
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
