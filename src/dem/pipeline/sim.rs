//! The simulation: bodies on planned shapes, the step (kick, drift, forces, kick), the energy
//! ledger, fidelity and abrasion switches, restart state.
//!
//! Representations. A particle ("family") has its full shape r_SH(N) about its SH origin. Its
//! physical representation at abrasion degree A is r^s(A) = s_A r_SH(A) (Eq. 12; A = N, s_N = 1
//! before any wear), which fixes the mass and the principal inertia; its contact geometry at
//! fidelity degree K ≤ A is s_A r_SH(K). Each (A, K) is planned once ([`RigidShape::plan`](crate::dem::RigidShape::plan)) and
//! cached. The integrated state is that of the physical body frame; the contact shape's pose
//! follows from the common SH origin and file axes, and its forces are moved to the physical
//! centroid (torque + (c_K − c_A) × F).
//!
//! Determinism. Pairs come from the cell list sorted by (i, j); each pair is evaluated in
//! parallel into its own slot and the forces are summed serially in pair order, so a run is
//! bit-identical for the same input whatever the thread count.

use super::SimError;
use super::broad::CellList;
use super::integrator::{MassProps, RigidState, rotate, to_unit_quaternion};
use super::periodic::{PeriodicBox, PeriodicCells};
use super::wall::{Wall, WallCache, WallQuadrature, WallResult, WallWindow};
use crate::dem::law::lj_pair::LjPair;
use crate::dem::law::{ContactModel, NormalLaw, hertz_stiffness};
use crate::dem::pose::Pose;
use crate::dem::query::{
    BodyState, ContactScratch, DetectOptions, PairCache, PairResult, PatchResult, contact_pair_with,
};
use crate::dem::rigid_shape::{RigidShape, RigidShapeOptions};
use crate::shape::Particle;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;

/// The pairwise Lennard-Jones asperity law in the simulator.
pub(crate) mod lj;

/// One planned representation (A, K) of a family.
#[derive(Debug)]
pub struct Representation {
    /// The planned rigid shape.
    pub shape: Arc<RigidShape>,
    /// Its wall quadrature (body-frame surface elements of the overlap volume V).
    pub wall_quadrature: WallQuadrature,
}

/// A particle's shape and its cached representations.
#[derive(Debug)]
pub struct Family {
    /// Full shape r_SH(N) (already scaled by size_scale), SH origin at the file's origin.
    pub particle: Particle,
    /// s_K of Eq. 12 for K = 0..=N (all 1 when abrasion is off).
    pub abrasion_scale: Vec<f64>,
    /// Degrees of the abrasion ladder, descending from N.
    pub ladder: Vec<usize>,
    /// V_N − V(A) for each ladder degree (same order).
    pub ladder_loss: Vec<f64>,
    reps: BTreeMap<(usize, usize), Arc<Representation>>,
    /// Physical shapes (A, A) planned without contact tables ([`Family::phys`]).
    phys_only: BTreeMap<usize, Arc<Representation>>,
}

impl Family {
    /// A family with no abrasion ladder (every s_K = 1).
    pub fn new(particle: Particle) -> Self {
        let n = particle.degree();
        Family {
            particle,
            abrasion_scale: vec![1.0; n + 1],
            ladder: vec![n],
            ladder_loss: vec![0.0],
            reps: BTreeMap::new(),
            phys_only: BTreeMap::new(),
        }
    }

    /// Degree N of the full shape.
    pub fn degree(&self) -> usize {
        self.particle.degree()
    }
}

/// The options every representation is planned with.
#[derive(Debug, Clone)]
pub struct PlanOptions {
    /// Hierarchy levels (the last is raised to each shape's degree).
    pub levels: Option<Vec<usize>>,
    /// Surface-node density (default: the contact module's).
    pub node_density: Option<usize>,
    /// The highest contact degree the scene's fidelity rules can ask for (its default and
    /// every rule's degree); `None`: no fidelity rules, contact at the physical degree.
    /// A physical shape of a higher degree is planned without contact tables
    /// ([`Family::phys`]).
    pub fidelity_max: Option<usize>,
}

impl PlanOptions {
    /// Whether the contact geometry of a body of physical degree `a` can be the degree-`a`
    /// shape itself.
    pub fn full_contact_at(&self, a: usize) -> bool {
        self.fidelity_max.is_none_or(|m| m >= a)
    }
}

impl Family {
    /// Representation (A, K) for contact (with contact tables), planned on first use.
    pub fn rep(
        &mut self,
        a: usize,
        k: usize,
        po: &PlanOptions,
    ) -> Result<Arc<Representation>, SimError> {
        if let Some(r) = self.reps.get(&(a, k)) {
            return Ok(r.clone());
        }
        let r = self.plan(a, k, po, true)?;
        self.reps.insert((a, k), r.clone());
        Ok(r)
    }

    /// The physical shape (A, A) (mass, frames, radii, display, the wall-stiffness sweep):
    /// [`Family::rep`]`(A, A)` when planned or when the scene's contact can be at degree A
    /// ([`PlanOptions::full_contact_at`]); else the same shape without contact tables,
    /// planned once — the same mass, frames and radii, bit for bit, for a fraction of the
    /// set-up (the scene skips the tables it cannot use).
    pub fn phys(&mut self, a: usize, po: &PlanOptions) -> Result<Arc<Representation>, SimError> {
        if let Some(r) = self.reps.get(&(a, a)) {
            return Ok(r.clone());
        }
        if po.full_contact_at(a) {
            return self.rep(a, a, po);
        }
        if let Some(r) = self.phys_only.get(&a) {
            return Ok(r.clone());
        }
        let r = self.plan(a, a, po, false)?;
        self.phys_only.insert(a, r.clone());
        Ok(r)
    }

    fn plan(
        &self,
        a: usize,
        k: usize,
        po: &PlanOptions,
        contact_tables: bool,
    ) -> Result<Arc<Representation>, SimError> {
        let p = self
            .particle
            .scaled_truncation(k, self.abrasion_scale[a])
            .map_err(|e| SimError::Setup(format!("truncating to degree {k}: {e}")))?;
        let mut opts = RigidShapeOptions {
            contact_tables,
            ..Default::default()
        };
        if let Some(l) = &po.levels {
            let v: Vec<usize> = l.iter().copied().filter(|&d| d < k).collect();
            opts.levels = Some(v);
        }
        if let Some(d) = po.node_density {
            opts.density = d;
        }
        let shape = RigidShape::plan(&p, &opts)
            .map_err(|e| SimError::Setup(format!("planning a degree-{k} shape: {e}")))?;
        let wall_quadrature = WallQuadrature::of(&shape);
        Ok(Arc::new(Representation {
            shape,
            wall_quadrature,
        }))
    }
}

/// One body.
#[derive(Debug, Clone)]
pub struct Body {
    /// Index of the shape family.
    pub family: usize,
    /// Index of the material.
    pub material: usize,
    /// Abrasion degree A (physical shape).
    pub phys_degree: usize,
    /// Fidelity degree K ≤ A (contact geometry).
    pub contact_degree: usize,
    /// Integrated rigid-body state (centroid, quaternion, momenta).
    pub state: RigidState,
    /// Mass and principal inertia.
    pub mass: MassProps,
    /// Force and torque (about the physical centroid) at the current positions.
    pub force: [f64; 3],
    /// Torque about the centroid (N m, world).
    pub torque: [f64; 3],
    /// Non-conservative part (damping, tangential) of force and torque, whose work is the
    /// ledger's `dissipated`.
    pub nc_force: [f64; 3],
    /// Its torque about the centroid (N m, world).
    pub nc_torque: [f64; 3],
    /// Archard volume Q accumulated (Eq. 16).
    pub wear: f64,
    /// Physical representation (mass, inertia).
    pub phys: Arc<Representation>,
    /// Contact representation (fidelity degree).
    pub contact: Arc<Representation>,
}

/// Running sums of the energy ledger.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Ledger {
    /// Work dissipated by damping and friction so far.
    pub dissipated: f64,
    /// Energy removed with abraded material (its kinetic and gravitational energy at degree
    /// switches) and released by the shapes switched (the contacts' elastic energy).
    pub abraded: f64,
    /// Volume of fines produced so far.
    pub fines_volume: f64,
    /// Elastic energy stored at the current positions.
    pub elastic: f64,
    /// Contacts (patches) at the current positions.
    pub contacts: u64,
    /// Power of the non-conservative forces at the last step (W): the row reports
    /// `dissipated` corrected by half of it, since the kinetic energy at a step has seen only
    /// the first half-kick of that step's forces (the trapezoid rule of the work).
    #[serde(default)]
    pub last_power: f64,
    /// Work done on the particles by moving walls so far: Σ F·v_wall(x_c) dt over the wall
    /// patches (force on the particle, surface velocity at the contact point), summed at the
    /// same instants as `dissipated`.
    #[serde(default)]
    pub wall_work: f64,
    /// Moving walls' power at the current positions (W).
    #[serde(default)]
    pub wall_power: f64,
    /// `wall_power` at the last step (the row's trapezoid correction, as `last_power`).
    #[serde(default)]
    pub last_wall_power: f64,
    /// −Σ m g·s over the periodic wraps x → x − s so far: added to the gravitational energy,
    /// it gives that of the unwrapped positions.
    #[serde(default)]
    pub wrap_potential: f64,
}

/// One row of `series.csv`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SeriesRow {
    /// Step number.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Σ ½ m v² (J).
    pub kinetic_translational: f64,
    /// Σ ½ ω·L (J).
    pub kinetic_rotational: f64,
    /// Elastic energy of the normal laws (J).
    pub elastic: f64,
    /// −Σ m g·x (J).
    pub gravitational: f64,
    /// Work of damping and tangential forces (J).
    pub dissipated: f64,
    /// Energy removed with abraded material (J).
    pub abraded: f64,
    /// Sum of the energies and the work (J): constant up to the integrator error.
    pub total: f64,
    /// Total linear momentum (kg m/s).
    pub p: [f64; 3],
    /// Total angular momentum about the world origin (kg m²/s).
    pub l: [f64; 3],
    /// Contact patches.
    pub contacts: u64,
    /// Σ particle volume (m³).
    pub particle_volume: f64,
    /// Volume of fines produced (m³).
    pub fines_volume: f64,
    /// Particles whose centroid is outside the domain box.
    pub outside: u64,
    /// Work done on the particles by moving walls (J): `total − wall_work` is constant.
    pub wall_work: f64,
}

/// Everything fixed for a run.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Time step (s).
    pub dt: f64,
    /// Steps of the run.
    pub steps: u64,
    /// Gravity (m/s², world).
    pub gravity: [f64; 3],
    /// Contact model per material pair, `models[a * nmat + b]`.
    pub models: Vec<ContactModel>,
    /// Number of materials.
    pub nmat: usize,
    /// Archard volume Q accumulated (Eq. 16, m³).
    pub wear: Vec<f64>,
    /// Density per material (kg/m³).
    pub densities: Vec<f64>,
    /// Walls with their material index.
    pub walls: Vec<(Wall, usize)>,
    /// Domain box [lo, hi] (m), for the `outside` count.
    pub domain: Option<[[f64; 3]; 2]>,
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// Options every representation is planned with.
    pub plan: PlanOptions,
    /// Fidelity rules.
    pub fidelity: Option<super::scene::Fidelity>,
    /// Abrasion during the run on or off.
    pub abrasion: bool,
    /// Refuse particle–particle overlaps at the start (default); off for a packing read back.
    pub check_initial_overlap: bool,
    /// Periodic axes of the domain (`None`: none).
    pub periodic: Option<PeriodicBox>,
    /// The pairwise Lennard-Jones law (`[contact] law = "lj-pair"`, module [`lj`]) in place of
    /// the per-patch contact models.
    pub lj_pair: Option<LjPair>,
}

/// The state that a restart file carries.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Step number.
    pub step: u64,
    /// Per-body state.
    pub bodies: Vec<BodySnapshot>,
    /// Pair caches keyed (i, j).
    pub pairs: Vec<(u32, u32, PairCache)>,
    /// Walls with their material index.
    pub walls: Vec<(u32, u32, WallCache)>,
    /// The energy ledger.
    pub ledger: Ledger,
    /// The time step the state was written with (absent in files before session 10): a
    /// restart whose scene now sets up another step is refused.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
}

/// One body in a restart file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodySnapshot {
    /// Abrasion degree A (physical shape).
    pub phys_degree: usize,
    /// Fidelity degree K ≤ A (contact geometry).
    pub contact_degree: usize,
    /// Integrated rigid-body state (centroid, quaternion, momenta).
    pub state: RigidState,
    /// Force at the current positions (N, world).
    pub force: [f64; 3],
    /// Torque about the centroid (N m, world).
    pub torque: [f64; 3],
    /// Non-conservative part of the force (N, world).
    pub nc_force: [f64; 3],
    /// Its torque about the centroid (N m, world).
    pub nc_torque: [f64; 3],
    /// Archard volume Q accumulated (Eq. 16, m³).
    pub wear: f64,
}

/// Pair slot of one step, boxed in [`Simulation`]'s list: carrying a pair over to the next
/// step's sorted list moves a pointer, not its cache (the serial part of a step).
#[derive(Debug, Default)]
struct PairSlot {
    cache: PairCache,
    result: Option<Result<PairResult, String>>,
}

/// What the serial reduction of a step reads of one pair's contact, made beside the contact
/// in the parallel loop and kept in one contiguous list (the results themselves sit behind the
/// boxed slots: reading them there is a cache miss per pair in the serial part). Every value
/// is computed by the same operations as the reduction did on the result: the sums are the
/// same bits.
#[derive(Debug, Default, Clone, Copy)]
struct PairSum {
    /// The call returned a result (else an error, read from the slot).
    ok: bool,
    in_contact: bool,
    nodes_tested: u64,
    force_on_a: Vector3<f64>,
    force_on_b: Vector3<f64>,
    /// About the bodies' centroids: the result's torques plus the contact offsets' moments.
    torque_a: Vector3<f64>,
    torque_b: Vector3<f64>,
    /// B's centroid as the contact saw it (the periodic image nearest A) and the pair's
    /// Archard W (the larger of the materials'): for patches beyond the inline ones.
    xj: Vector3<f64>,
    wear: f64,
    /// The patches, up to [`PairSum::INLINE`] (more: read from the slot's result).
    n_patches: usize,
    patches: [PatchSum; PairSum::INLINE],
}

impl PairSum {
    const INLINE: usize = 2;
}

/// One patch of a [`PairSum`].
#[derive(Debug, Default, Clone, Copy)]
struct PatchSum {
    elastic: f64,
    /// The non-conservative force on B (on A: its negative).
    nc_force: Vector3<f64>,
    /// Its moments about A's and B's centroids.
    nc_torque_a: Vector3<f64>,
    nc_torque_b: Vector3<f64>,
    rolling_couple: Vector3<f64>,
    /// Archard's W·F_n·slip (Eq. 16), 0 without wear.
    wear: f64,
}

impl PatchSum {
    fn of(
        p: &PatchResult,
        xi: &Vector3<f64>,
        oi: &Vector3<f64>,
        xj: &Vector3<f64>,
        oj: &Vector3<f64>,
        wij: f64,
    ) -> Self {
        let f = p.nonconservative_force;
        PatchSum {
            elastic: p.elastic_energy,
            nc_force: f,
            nc_torque_a: (p.point - xi + oi).cross(&(-f)),
            nc_torque_b: (p.point - xj + oj).cross(&f),
            rolling_couple: p.rolling_couple,
            wear: if wij > 0.0 {
                wij * p.normal_force.max(0.0) * p.slip
            } else {
                0.0
            },
        }
    }
}

/// A running simulation.
pub struct Simulation {
    /// Shape families.
    pub families: Vec<Family>,
    /// Per-body state.
    pub bodies: Vec<Body>,
    /// Settings of the run.
    pub settings: Settings,
    /// Step number.
    pub step: u64,
    /// The energy ledger.
    pub ledger: Ledger,
    cells: CellList,
    pcells: PeriodicCells,
    pair_keys: Vec<(u32, u32)>,
    /// Boxed on purpose (clippy's vec_box): the sorted list is rebuilt every step and a carried
    /// slot moves as a pointer ([`PairSlot`]).
    #[allow(clippy::vec_box)]
    slots: Vec<Box<PairSlot>>,
    /// The last step's [`PairSum`]s (kept for their allocation).
    pair_sums: Vec<PairSum>,
    /// Wall caches keyed (body, wall).
    wall_caches: BTreeMap<(u32, u32), WallCache>,
    /// The block windows of (body, wall) slots out of contact ([`WallCache::window`]): kept
    /// while the bounding ball reaches the wall (not in restart files, like the window).
    wall_windows: BTreeMap<(u32, u32), WallWindow>,
    pool: Option<rayon::ThreadPool>,
    /// Counters of the last force evaluation.
    pub last_nodes_tested: u64,
}

/// Everything needed to start a body.
#[derive(Debug, Clone)]
pub struct BodyInit {
    /// Index of the shape family.
    pub family: usize,
    /// Index of the material.
    pub material: usize,
    /// World position of the SH origin.
    pub file_position: [f64; 3],
    /// File axes → world, w first.
    pub orientation: [f64; 4],
    /// Velocity (m/s, world).
    pub velocity: [f64; 3],
    /// Angular velocity (rad/s, world).
    pub angular_velocity: [f64; 3],
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::from(a)
}

/// Periodic shift that takes body `b`'s contact centre to its image nearest to `a`'s.
#[inline]
fn image_shift(pb: &PeriodicBox, a: &BodyState, b: &BodyState) -> Vector3<f64> {
    v3(pb.image_shift(&a.pose.position.into(), &b.pose.position.into()))
}

/// Mass properties of a representation for a density.
pub fn mass_props(shape: &RigidShape, density: f64) -> MassProps {
    let i = shape.principal_inertia(density);
    MassProps {
        mass: shape.mass(density),
        inertia: [i.x, i.y, i.z],
    }
}

/// Contact model between materials `a` and `b` under the `[contact]` table `c`.
pub fn model_for(
    c: &super::scene::ContactSection,
    a: &super::scene::Material,
    b: &super::scene::Material,
) -> Result<ContactModel, SimError> {
    let stiffness = c.stiffness;
    let exponent = c.exponent;
    let (damping, friction) = (c.damping, c.friction);
    let normal = match c.law.as_str() {
        "hooke" => NormalLaw::Hooke {
            stiffness: stiffness.ok_or_else(|| SimError::Scene {
                key: "contact.stiffness".into(),
                msg: "the hooke law needs a stiffness (force per length)".into(),
            })?,
        },
        "volume" => NormalLaw::Volume {
            stiffness: stiffness.ok_or_else(|| SimError::Scene {
                key: "contact.stiffness".into(),
                msg: "the volume law needs a stiffness k of W = k V^m".into(),
            })?,
            exponent,
        },
        "lennard-jones" => {
            let (epsilon, sigma) = c.epsilon.zip(c.sigma).ok_or_else(|| SimError::Scene {
                key: "contact.epsilon".into(),
                msg: "the lennard-jones law needs epsilon and sigma".into(),
            })?;
            NormalLaw::LennardJones { epsilon, sigma }
        }
        _ => {
            // One pair of materials as one equivalent material with a's Poisson ratio:
            // 1/E* = (1 − ν_a²)/E_a + (1 − ν_b²)/E_b, and E = 2 E* (1 − ν_a²).
            let es = 1.0
                / ((1.0 - a.poisson * a.poisson) / a.youngs_modulus
                    + (1.0 - b.poisson * b.poisson) / b.youngs_modulus);
            NormalLaw::Hertz {
                youngs: 2.0 * es * (1.0 - a.poisson * a.poisson),
                poisson: a.poisson,
            }
        }
    };
    let m = ContactModel {
        normal,
        restitution: if damping {
            0.5 * (a.restitution + b.restitution)
        } else {
            1.0
        },
        friction: if friction {
            0.5 * (a.friction + b.friction)
        } else {
            0.0
        },
        rolling_friction: if friction {
            0.5 * (a.rolling_friction + b.rolling_friction)
        } else {
            0.0
        },
        rolling_damping: if friction {
            0.5 * (a.rolling_damping + b.rolling_damping)
        } else {
            0.0
        },
        ..ContactModel::default()
    };
    m.validate().map_err(|e| SimError::Scene {
        key: "material".into(),
        msg: e.to_string(),
    })?;
    Ok(m)
}

/// Largest normal stiffness dF/dδ expected in a collision of two bodies of effective mass
/// `meff` and effective radius `r` at relative speed `v` (Hertz: at the maximum overlap
/// δ = (15 m* v² / (16 E* √R*))^(2/5)).
pub fn design_stiffness(model: &ContactModel, meff: f64, r: f64, v: f64) -> f64 {
    match model.normal {
        NormalLaw::Hooke { stiffness } => stiffness,
        NormalLaw::Hertz { youngs, poisson } => {
            let es = NormalLaw::effective_modulus(youngs, poisson);
            let d = (15.0 * meff * v * v / (16.0 * es * r.sqrt())).powf(0.4);
            hertz_stiffness(es, r, d.max(1e-6 * r))
        }
        NormalLaw::Volume {
            stiffness,
            exponent,
        } => {
            // Two spheres of radius 2R*: V ≈ π R* δ², |∂V/∂x| ≈ 2π R* δ; δ where W = ½ m* v².
            let e = 0.5 * meff * v * v;
            let vol = (e / stiffness).powf(1.0 / exponent);
            let d = (vol / (std::f64::consts::PI * r)).sqrt().max(1e-6 * r);
            let f = |d: f64| {
                let vv = std::f64::consts::PI * r * d * d;
                stiffness * exponent * vv.powf(exponent - 1.0) * 2.0 * std::f64::consts::PI * r * d
            };
            (f(d * 1.001) - f(d * 0.999)) / (0.002 * d)
        }
        NormalLaw::LennardJones { epsilon, sigma } => {
            // the depth where U(δ) = ½ m* v², by bisection on the monotone U
            let e = 0.5 * meff * v * v;
            let (mut lo, mut hi) = (0.0f64, 2f64.powf(1.0 / 6.0) * sigma);
            while crate::dem::law::lennard_jones(epsilon, sigma, hi).2 < e {
                hi *= 2.0;
            }
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if crate::dem::law::lennard_jones(epsilon, sigma, mid).2 < e {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            crate::dem::law::lennard_jones(epsilon, sigma, hi).1
        }
    }
}

impl Simulation {
    /// A simulation at step 0: bodies placed, forces at the start computed. Overlaps between
    /// particles or with walls at the start are errors.
    pub fn new(
        mut families: Vec<Family>,
        inits: &[BodyInit],
        settings: Settings,
    ) -> Result<Self, SimError> {
        let pool = if settings.threads > 0 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(settings.threads)
                    .build()
                    .map_err(|e| SimError::Setup(format!("cannot start threads: {e}")))?,
            )
        } else {
            None
        };
        let mut bodies = Vec::with_capacity(inits.len());
        for b in inits {
            let fam = &mut families[b.family];
            let n = fam.degree();
            // the contact geometry is set by apply_fidelity below when the physical shape has
            // no contact tables (or the rules ask for another degree)
            let phys = fam.phys(n, &settings.plan)?;
            let mass = mass_props(&phys.shape, settings.densities[b.material]);
            let fp = Pose::new(v3(b.file_position), to_unit_quaternion(&b.orientation));
            let mut pose = phys.shape.pose_from_file_pose(&fp);
            if let Some(pb) = &settings.periodic {
                pose.position = v3(pb.wrapped(pose.position.into()));
            }
            let q = [
                pose.rotation.w,
                pose.rotation.i,
                pose.rotation.j,
                pose.rotation.k,
            ];
            let state = RigidState::new(
                pose.position.into(),
                q,
                b.velocity,
                b.angular_velocity,
                &mass,
            );
            bodies.push(Body {
                family: b.family,
                material: b.material,
                phys_degree: n,
                contact_degree: n,
                state,
                mass,
                force: [0.0; 3],
                torque: [0.0; 3],
                nc_force: [0.0; 3],
                nc_torque: [0.0; 3],
                wear: 0.0,
                contact: phys.clone(),
                phys,
            });
        }
        let mut sim = Simulation {
            families,
            bodies,
            settings,
            step: 0,
            ledger: Ledger::default(),
            cells: CellList::new(),
            pcells: PeriodicCells::new(),
            pair_keys: vec![],
            slots: vec![],
            pair_sums: vec![],
            wall_caches: BTreeMap::new(),
            wall_windows: BTreeMap::new(),
            pool,
            last_nodes_tested: 0,
        };
        sim.apply_fidelity()?;
        if let Some(l) = &sim.settings.lj_pair {
            lj::check_spacing(l, &sim.bodies)?;
        }
        let check = sim.settings.check_initial_overlap;
        sim.compute_forces(check, sim.settings.dt)?;
        Ok(sim)
    }

    fn in_pool<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match &self.pool {
            Some(p) => p.install(f),
            None => f(),
        }
    }

    /// World state of a body's contact representation.
    fn contact_state(b: &Body) -> (BodyState, Vector3<f64>) {
        let (pos, rot) = b.state.pose_parts();
        let pose = Pose::new(pos, rot);
        let w = v3(b.state.angular_velocity(&b.mass));
        let v = v3(b.state.velocity);
        if Arc::ptr_eq(&b.phys, &b.contact) {
            return (
                BodyState {
                    pose,
                    velocity: v,
                    angular_velocity: w,
                    mass: b.mass.mass,
                },
                Vector3::zeros(),
            );
        }
        let fp = b.phys.shape.file_pose_from_pose(&pose);
        let cp = b.contact.shape.pose_from_file_pose(&fp);
        let off = cp.position - pose.position;
        (
            BodyState {
                pose: cp,
                velocity: v + w.cross(&off),
                angular_velocity: w,
                mass: b.mass.mass,
            },
            off,
        )
    }

    /// Pairs whose bounding spheres are within `margin` of each other (sorted), through the
    /// periodic images when the box is periodic; refuses a period too short for one image.
    fn neighbour_pairs(
        &mut self,
        cs: &[(BodyState, Vector3<f64>)],
        margin: f64,
    ) -> Result<Vec<(u32, u32)>, SimError> {
        let centres: Vec<[f64; 3]> = cs.iter().map(|c| c.0.pose.position.into()).collect();
        let radii: Vec<f64> = self
            .bodies
            .iter()
            .map(|b| b.contact.shape.outer_radius())
            .collect();
        let (centres, radii) = (&centres[..], &radii[..]);
        let Some(pb) = self.settings.periodic else {
            return Ok(self.cells.pairs(centres, radii, margin).to_vec());
        };
        let rmax = radii.iter().cloned().fold(0.0, f64::max);
        if 2.0 * (2.0 * rmax + margin) > pb.min_period() {
            let what = if margin > 0.0 {
                format!(
                    "two bounding diameters plus the cut-off, {:.4e}, exceed half the shortest period {:.4e}",
                    2.0 * rmax + margin,
                    0.5 * pb.min_period()
                )
            } else {
                format!(
                    "a bounding radius {rmax:.4e} is above a quarter of the shortest period {:.4e}",
                    pb.min_period()
                )
            };
            return Err(SimError::Scene {
                key: "domain.box".into(),
                msg: format!(
                    "at step {}: {what} (a particle could meet two images of another); make the periodic box at least two bounding diameters long",
                    self.step
                ),
            });
        }
        Ok(self.pcells.pairs(&pb, centres, radii, margin).to_vec())
    }

    /// Forces and torques at the current positions (and the elastic energy, contact count,
    /// dissipation of this step). `check_overlap`: refuse overlaps (the initial state).
    /// `dt` advances the contact history (springs, slip, wear); 0 re-evaluates the forces at
    /// the same positions without advancing it (after a switch of shapes).
    fn compute_forces(&mut self, check_overlap: bool, dt: f64) -> Result<(), SimError> {
        if let Some(law) = self.settings.lj_pair {
            return self.compute_lj_forces(&law, check_overlap);
        }
        let n = self.bodies.len();
        // in the pool: the serial part of a step leaves the other thread idle
        let cs: Vec<(BodyState, Vector3<f64>)> =
            self.in_pool(|| self.bodies.par_iter().map(Self::contact_state).collect());
        let periodic = self.settings.periodic;
        let keys = self.neighbour_pairs(&cs, 0.0)?;
        // Carry the slots of pairs that are still near (both lists are sorted); a carried
        // slot's last result is replaced in the parallel loop, the slots of pairs that left
        // are dropped here
        let mut old = std::mem::take(&mut self.slots).into_iter();
        let old_keys = std::mem::take(&mut self.pair_keys);
        let mut oi = 0usize;
        let mut cur = old.next();
        let mut slots = Vec::with_capacity(keys.len());
        for k in &keys {
            while oi < old_keys.len() && old_keys[oi] < *k {
                oi += 1;
                cur = old.next();
            }
            match cur.take() {
                Some(slot) if oi < old_keys.len() && old_keys[oi] == *k => slots.push(slot),
                other => {
                    cur = other;
                    slots.push(Box::default());
                }
            }
        }
        let bodies = &self.bodies;
        let settings = &self.settings;
        let cs_ref = &cs;
        // every pair is called again next step: its first call (the set-up's force
        // evaluation, a new pair) plans its kept cells and window, so its next call is tracked
        let detect = DetectOptions {
            plan_first_call: true,
            ..Default::default()
        };
        let detect = &detect;
        // the loop writes every field the reduction reads: the last step's entries stay
        let mut sums = std::mem::take(&mut self.pair_sums);
        sums.resize(keys.len(), PairSum::default());
        let wear_of = &self.settings.wear;
        self.in_pool(|| {
            slots
                .par_iter_mut()
                .zip(sums.par_iter_mut())
                .zip(keys.par_iter())
                .for_each_init(
                    ContactScratch::default,
                    |scratch, ((slot, sum), &(i, j))| {
                        let (bi, bj) = (&bodies[i as usize], &bodies[j as usize]);
                        let model = &settings.models[bi.material * settings.nmat + bj.material];
                        let mut sj = cs_ref[j as usize].0;
                        if let Some(pb) = &periodic {
                            sj.pose.position += image_shift(pb, &cs_ref[i as usize].0, &sj);
                        }
                        let r = contact_pair_with(
                            &bi.contact.shape,
                            &cs_ref[i as usize].0,
                            &bj.contact.shape,
                            &sj,
                            model,
                            dt,
                            &mut slot.cache,
                            scratch,
                            detect,
                        );
                        sum.ok = r.is_ok();
                        if let Ok(r) = &r {
                            let (ci, cj) = (&cs_ref[i as usize], &cs_ref[j as usize]);
                            sum.in_contact = r.in_contact;
                            sum.nodes_tested = r.nodes_tested;
                            if r.in_contact {
                                sum.force_on_a = r.force_on_a;
                                sum.force_on_b = r.force_on_b;
                                sum.torque_a = r.torque_on_a + ci.1.cross(&r.force_on_a);
                                sum.torque_b = r.torque_on_b + cj.1.cross(&r.force_on_b);
                                let wij = wear_of[bi.material].max(wear_of[bj.material]);
                                let (xi, xj) = (ci.0.pose.position, sj.pose.position);
                                (sum.xj, sum.wear) = (xj, wij);
                                sum.n_patches = r.patches.len();
                                for (ps, p) in sum.patches.iter_mut().zip(&r.patches) {
                                    *ps = PatchSum::of(p, &xi, &ci.1, &xj, &cj.1, wij);
                                }
                            }
                        }
                        slot.result = Some(r.map_err(|e| e.to_string()));
                    },
                );
        });
        // Walls: one slot per (body, wall) whose bounding ball reaches the wall.
        let mut wall_keys = vec![];
        for (bi, c) in cs.iter().enumerate() {
            for (wi, (w, _)) in self.settings.walls.iter().enumerate() {
                if w.ball_gap(
                    &c.0.pose.position,
                    self.bodies[bi].contact.shape.outer_radius(),
                ) <= 0.0
                {
                    wall_keys.push((bi as u32, wi as u32));
                }
            }
        }
        let mut wall_slots: Vec<(WallCache, WallResult)> = wall_keys
            .iter()
            .map(|k| {
                (
                    {
                        let mut c = self.wall_caches.remove(k).unwrap_or_default();
                        if c.window.is_none() {
                            c.window = self.wall_windows.get(k).copied();
                        }
                        c
                    },
                    WallResult::default(),
                )
            })
            .collect();
        self.in_pool(|| {
            wall_slots
                .par_iter_mut()
                .zip(wall_keys.par_iter())
                .for_each(|(slot, &(bi, wi))| {
                    let b = &bodies[bi as usize];
                    let (wall, wm) = &settings.walls[wi as usize];
                    let model = &settings.models[b.material * settings.nmat + *wm];
                    let st = &cs_ref[bi as usize].0;
                    let rot: Matrix3<f64> = *st.pose.rotation.to_rotation_matrix().matrix();
                    slot.1 = wall.contact(
                        &b.contact.shape,
                        &b.contact.wall_quadrature,
                        &st.pose.position,
                        &rot,
                        &st.velocity,
                        &st.angular_velocity,
                        b.mass.mass,
                        model,
                        dt,
                        &mut slot.0,
                    );
                });
        });
        // Serial, ordered reduction.
        let g = self.settings.gravity;
        let mut force: Vec<[f64; 3]> = self
            .bodies
            .iter()
            .map(|b| [b.mass.mass * g[0], b.mass.mass * g[1], b.mass.mass * g[2]])
            .collect();
        let mut torque = vec![[0.0f64; 3]; n];
        let mut ncf = vec![[0.0f64; 3]; n];
        let mut nct = vec![[0.0f64; 3]; n];
        let add = |f: &mut [f64; 3], v: &Vector3<f64>| {
            f[0] += v.x;
            f[1] += v.y;
            f[2] += v.z;
        };
        let mut elastic = 0.0;
        let mut contacts = 0u64;
        let mut nodes_tested = 0u64;
        let mut wear = vec![0.0f64; n];
        let mut wall_power = 0.0;
        // SHTOOL_PAIRDEBUG: one stderr line per pair near contact and per wall contact per
        // evaluation (docs/simulation.md, "The ledger on 60 grains")
        static DEBUG: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        let dbg = *DEBUG.get_or_init(|| std::env::var_os("SHTOOL_PAIRDEBUG").is_some());
        for (k, (slot, &(i, j))) in slots.iter().zip(keys.iter()).enumerate() {
            if let (true, Some(Ok(r))) = (dbg && slot.cache.last_stage > 0, slot.result.as_ref()) {
                let e: f64 = r.patches.iter().map(|p| p.elastic_energy).sum();
                let d = r
                    .patches
                    .iter()
                    .map(|p| p.max_penetration)
                    .fold(0.0, f64::max);
                eprintln!(
                    "PAIR step {} dt {dt:e} {i} {j} stage {} in {} np {} e {e:.6e} pen {d:.6e} reused {} tracked {} hidden {:.3e}",
                    self.step,
                    slot.cache.last_stage,
                    r.in_contact,
                    r.patches.len(),
                    r.reused_detection,
                    r.tracked,
                    r.hidden_penetration
                );
            }
            let sum = &sums[k];
            if !sum.ok {
                if let Some(Err(e)) = slot.result.as_ref() {
                    return Err(SimError::NonFinite {
                        step: self.step,
                        msg: format!("contact of particles {i} and {j}: {e}"),
                    });
                }
                continue;
            }
            nodes_tested += sum.nodes_tested;
            if !sum.in_contact {
                continue;
            }
            if check_overlap {
                let r = match slot.result.as_ref() {
                    Some(Ok(r)) => r,
                    _ => continue,
                };
                return Err(SimError::Setup(format!(
                    "particles {i} and {j} overlap at the start (penetration {:.3e}); move them apart",
                    r.patches
                        .iter()
                        .map(|p| p.max_penetration)
                        .fold(0.0, f64::max)
                )));
            }
            let (i, j) = (i as usize, j as usize);
            add(&mut force[i], &sum.force_on_a);
            add(&mut force[j], &sum.force_on_b);
            add(&mut torque[i], &sum.torque_a);
            add(&mut torque[j], &sum.torque_b);
            let mut add_patch = |p: &PatchSum| {
                contacts += 1;
                elastic += p.elastic;
                add(&mut ncf[i], &(-p.nc_force));
                add(&mut ncf[j], &p.nc_force);
                add(&mut nct[i], &p.nc_torque_a);
                add(&mut nct[j], &p.nc_torque_b);
                if p.rolling_couple != Vector3::zeros() {
                    // the rolling couple: a pure couple, non-conservative
                    add(&mut nct[i], &(-p.rolling_couple));
                    add(&mut nct[j], &p.rolling_couple);
                }
                if p.wear != 0.0 {
                    wear[i] += p.wear;
                    wear[j] += p.wear;
                }
            };
            if sum.n_patches <= PairSum::INLINE {
                sum.patches[..sum.n_patches].iter().for_each(add_patch);
            } else if let Some(Ok(r)) = slot.result.as_ref() {
                // more patches than the inline ones: from the result, the same operations
                let xi = cs[i].0.pose.position;
                for p in &r.patches {
                    add_patch(&PatchSum::of(p, &xi, &cs[i].1, &sum.xj, &cs[j].1, sum.wear));
                }
            }
        }
        self.wall_caches.clear();
        self.wall_windows.clear();
        for (slot, &(bi, wi)) in wall_slots.iter().zip(wall_keys.iter()) {
            if let Some(w) = slot.0.window {
                self.wall_windows.insert((bi, wi), w);
            }
            let r = &slot.1;
            if dbg && (r.in_contact || r.work_residual != 0.0) {
                eprintln!(
                    "WALL step {} dt {dt:e} {bi} {wi} np {} e {:.6e} pen {:.6e} vol {:.6e} res {:.6e}",
                    self.step,
                    r.patches,
                    r.elastic_energy,
                    r.max_penetration,
                    r.volume,
                    r.work_residual
                );
            }
            if dbg {
                // keep the audit's last evaluation while the bounding ball reaches the wall
                self.wall_caches.insert((bi, wi), slot.0.clone());
            }
            if !r.in_contact {
                continue;
            }
            // the smoothed cut reaches half an element in front of the wall: an overlap at
            // the start is a surface sample behind it
            if check_overlap && r.max_penetration > 0.0 {
                return Err(SimError::Setup(format!(
                    "particle {bi} overlaps wall {wi} at the start (penetration {:.3e}); move it away",
                    r.max_penetration
                )));
            }
            self.wall_caches.insert((bi, wi), slot.0.clone());
            let b = bi as usize;
            let t = r.torque + cs[b].1.cross(&r.force);
            add(&mut force[b], &r.force);
            add(&mut torque[b], &t);
            let tn = r.nc_torque + cs[b].1.cross(&r.nc_force);
            add(&mut ncf[b], &r.nc_force);
            add(&mut nct[b], &tn);
            contacts += r.patches as u64;
            elastic += r.elastic_energy;
            wall_power += r.wall_power;
            let wm = self.settings.walls[wi as usize].1;
            let w = self.settings.wear[self.bodies[b].material].max(self.settings.wear[wm]);
            if w > 0.0 {
                wear[b] += w * r.normal_slip;
            }
        }
        for (k, b) in self.bodies.iter_mut().enumerate() {
            finite_load(self.step, k, &force[k], &torque[k])?;
            b.force = force[k];
            b.torque = torque[k];
            b.nc_force = ncf[k];
            b.nc_torque = nct[k];
            b.wear += wear[k];
        }
        self.ledger.elastic = elastic;
        self.ledger.contacts = contacts;
        self.ledger.wall_power = wall_power;
        self.last_nodes_tested = nodes_tested;
        self.pair_keys = keys;
        self.slots = slots;
        self.pair_sums = sums;
        Ok(())
    }

    /// One time step.
    pub fn advance(&mut self) -> Result<(), SimError> {
        let dt = self.settings.dt;
        let bodies = &mut self.bodies;
        let kick_drift = |b: &mut Body| {
            b.state.kick(&b.mass, b.force, b.torque, dt);
            b.state.drift(&b.mass, dt);
        };
        match &self.pool {
            Some(p) => p.install(|| bodies.par_iter_mut().for_each(kick_drift)),
            None => bodies.par_iter_mut().for_each(kick_drift),
        }
        self.wrap_periodic();
        self.compute_forces(false, dt)?;
        let mut work = 0.0;
        for b in self.bodies.iter_mut() {
            b.state.kick(&b.mass, b.force, b.torque, dt);
            // Work of the non-conservative forces with the full-step velocities: for velocity
            // Verlet the two half kicks of one force change the kinetic energy by exactly F·v h.
            let w = b.state.angular_velocity(&b.mass);
            let v = b.state.velocity;
            work += (0..3)
                .map(|k| b.nc_force[k] * v[k] + b.nc_torque[k] * w[k])
                .sum::<f64>();
        }
        self.ledger.dissipated -= work * dt;
        self.ledger.last_power = work;
        self.ledger.wall_work += self.ledger.wall_power * dt;
        self.ledger.last_wall_power = self.ledger.wall_power;
        self.step += 1;
        let mut switched = false;
        if self.settings.abrasion {
            switched |= self.apply_abrasion()?;
        }
        if let Some(f) = &self.settings.fidelity
            && self.step.is_multiple_of(f.every)
        {
            switched |= self.apply_fidelity()?;
        }
        if switched {
            self.reevaluate_after_switch()?;
        }
        for (k, b) in self.bodies.iter().enumerate() {
            let s = &b.state;
            if !(s
                .position
                .iter()
                .chain(s.velocity.iter())
                .chain(s.angular_momentum.iter())
                .chain(s.q.iter())
                .all(|v| v.is_finite()))
            {
                return Err(SimError::NonFinite {
                    step: self.step,
                    msg: format!("particle {k}"),
                });
            }
        }
        Ok(())
    }

    /// After a switch of shapes (abrasion or fidelity) the contacts are evaluated again at the
    /// same positions with the new shapes and the history not advanced (dt = 0): the next
    /// half-kick uses their forces, and the elastic energy the switch released (or stored)
    /// goes to `abraded`, so `total` does not jump. The trapezoid corrections of `dissipated`
    /// and `wall_work` take the new forces' power at the new velocities, the rows' values
    /// kept.
    fn reevaluate_after_switch(&mut self) -> Result<(), SimError> {
        let dt = self.settings.dt;
        let old_elastic = self.ledger.elastic;
        self.compute_forces(false, 0.0)?;
        self.ledger.abraded += old_elastic - self.ledger.elastic;
        let mut power = 0.0;
        for b in &self.bodies {
            let w = b.state.angular_velocity(&b.mass);
            let v = b.state.velocity;
            power += (0..3)
                .map(|k| b.nc_force[k] * v[k] + b.nc_torque[k] * w[k])
                .sum::<f64>();
        }
        self.ledger.dissipated += 0.5 * (self.ledger.last_power - power) * dt;
        self.ledger.last_power = power;
        self.ledger.wall_work += 0.5 * (self.ledger.wall_power - self.ledger.last_wall_power) * dt;
        self.ledger.last_wall_power = self.ledger.wall_power;
        Ok(())
    }

    /// Wrap the centroids into the box along the periodic axes; the gravitational energy of
    /// the jump goes to the ledger's `wrap_potential`.
    fn wrap_periodic(&mut self) {
        let Some(pb) = self.settings.periodic else {
            return;
        };
        let g = self.settings.gravity;
        for b in self.bodies.iter_mut() {
            let x = b.state.position;
            let w = pb.wrapped(x);
            if w != x {
                let s = [x[0] - w[0], x[1] - w[1], x[2] - w[2]];
                self.ledger.wrap_potential -=
                    b.mass.mass * (g[0] * s[0] + g[1] * s[1] + g[2] * s[2]);
                b.state.position = w;
            }
        }
    }

    /// Degree of the contact geometry from the fidelity rules.
    fn fidelity_degree(&self, b: &Body) -> usize {
        let Some(f) = &self.settings.fidelity else {
            return b.phys_degree;
        };
        let t = self.step as f64 * self.settings.dt;
        let x = b.state.position;
        let mut k = None::<usize>;
        for r in &f.rule {
            if r.from.is_some_and(|a| t < a) || r.until.is_some_and(|u| t >= u) {
                continue;
            }
            if r.region.as_ref().is_some_and(|reg| !reg.contains(x)) {
                continue;
            }
            k = Some(k.map_or(r.degree, |v| v.max(r.degree)));
        }
        k.unwrap_or(f.default).min(b.phys_degree)
    }

    /// Plan, in parallel over families, the representations (family, A, K) of `want` that are
    /// not cached yet. Planning does not depend on the thread count, so neither does the run.
    fn plan_missing(&mut self, want: &[(usize, usize, usize)]) -> Result<(), SimError> {
        let mut need: Vec<Vec<(usize, usize)>> = vec![vec![]; self.families.len()];
        for &(f, a, k) in want {
            if !self.families[f].reps.contains_key(&(a, k)) && !need[f].contains(&(a, k)) {
                need[f].push((a, k));
            }
        }
        if need.iter().all(|v| v.is_empty()) {
            return Ok(());
        }
        let plan = &self.settings.plan;
        let families = &mut self.families;
        let need = &need;
        let mut work = move || {
            families
                .par_iter_mut()
                .zip(need.par_iter())
                .try_for_each(|(f, ks)| {
                    ks.iter()
                        .try_for_each(|&(a, k)| f.rep(a, k, plan).map(|_| ()))
                })
        };
        match &self.pool {
            Some(p) => p.install(work),
            None => work(),
        }
    }

    /// Switch contact representations where the fidelity rules ask for it.
    fn apply_fidelity(&mut self) -> Result<bool, SimError> {
        let want: Vec<(usize, usize, usize)> = self
            .bodies
            .iter()
            .filter_map(|b| {
                let k = self.fidelity_degree(b);
                let planned = b.contact.shape.has_contact_tables();
                (k != b.contact_degree || !planned).then_some((b.family, b.phys_degree, k))
            })
            .collect();
        if want.is_empty() {
            return Ok(false);
        }
        self.plan_missing(&want)?;
        for i in 0..self.bodies.len() {
            let k = self.fidelity_degree(&self.bodies[i]);
            let b = &self.bodies[i];
            if k != b.contact_degree || !b.contact.shape.has_contact_tables() {
                let a = b.phys_degree;
                let rep = self.families[b.family].rep(a, k, &self.settings.plan)?;
                let b = &mut self.bodies[i];
                b.contact_degree = k;
                if k == a {
                    // the same shape with its tables: one representation, as without rules
                    b.phys = rep.clone();
                }
                b.contact = rep;
            }
        }
        Ok(true)
    }

    /// Drop particles whose Archard volume passed the next step of their abrasion ladder.
    fn apply_abrasion(&mut self) -> Result<bool, SimError> {
        let mut switched = false;
        for i in 0..self.bodies.len() {
            let b = &self.bodies[i];
            let fam = &self.families[b.family];
            let mut target = b.phys_degree;
            for (d, loss) in fam.ladder.iter().zip(fam.ladder_loss.iter()) {
                if *d < target && *loss <= b.wear {
                    target = *d;
                }
            }
            if target == b.phys_degree {
                continue;
            }
            let old_vol = b.phys.shape.volume();
            let gv = self.settings.gravity;
            // −m g·x: the lost mass takes its potential energy too
            let grav = |b: &Body| {
                let x = b.state.position;
                -b.mass.mass * (gv[0] * x[0] + gv[1] * x[1] + gv[2] * x[2])
            };
            let old_e = b.state.kinetic_translational(&b.mass)
                + b.state.kinetic_rotational(&b.mass)
                + grav(b);
            let k = self.fidelity_degree(b).min(target);
            let density = self.settings.densities[b.material];
            let fam = &mut self.families[b.family];
            // contact first: at k = target the physical shape is that representation
            let contact = fam.rep(target, k, &self.settings.plan)?;
            let phys = fam.phys(target, &self.settings.plan)?;
            let b = &mut self.bodies[i];
            // The SH origin and file axes stay where they are; the new centroid moves with
            // the old body's rigid motion.
            let (pos, rot) = b.state.pose_parts();
            let w = b.state.angular_velocity(&b.mass);
            let fp = b.phys.shape.file_pose_from_pose(&Pose::new(pos, rot));
            let np = phys.shape.pose_from_file_pose(&fp);
            let off = np.position - pos;
            let v = v3(b.state.velocity) + v3(w).cross(&off);
            let mass = mass_props(&phys.shape, density);
            b.state = RigidState::new(
                np.position.into(),
                [np.rotation.w, np.rotation.i, np.rotation.j, np.rotation.k],
                v.into(),
                w,
                &mass,
            );
            b.mass = mass;
            let new_e = b.state.kinetic_translational(&b.mass)
                + b.state.kinetic_rotational(&b.mass)
                + grav(b);
            self.ledger.abraded += old_e - new_e;
            self.ledger.fines_volume += old_vol - phys.shape.volume();
            b.phys_degree = target;
            b.contact_degree = k;
            b.phys = phys;
            b.contact = contact;
            switched = true;
        }
        Ok(switched)
    }

    /// The ledger and momenta now.
    pub fn row(&self) -> SeriesRow {
        let g = self.settings.gravity;
        let dt = self.settings.dt;
        // The moving walls' work enters `dissipated` (as −F·v_c at the wall contacts) with
        // the opposite sign: adding it back leaves the loss −F_nc·(v_c − v_wall).
        let wall_work = self.ledger.wall_work - 0.5 * self.ledger.last_wall_power * dt;
        let mut r = SeriesRow {
            step: self.step,
            time: self.step as f64 * dt,
            elastic: self.ledger.elastic,
            dissipated: self.ledger.dissipated + 0.5 * self.ledger.last_power * dt + wall_work,
            wall_work,
            gravitational: self.ledger.wrap_potential,
            abraded: self.ledger.abraded,
            contacts: self.ledger.contacts,
            fines_volume: self.ledger.fines_volume,
            ..Default::default()
        };
        for b in &self.bodies {
            let s = &b.state;
            r.kinetic_translational += s.kinetic_translational(&b.mass);
            r.kinetic_rotational += s.kinetic_rotational(&b.mass);
            let x = s.position;
            r.gravitational -= b.mass.mass * (g[0] * x[0] + g[1] * x[1] + g[2] * x[2]);
            let m = b.mass.mass;
            let p = [m * s.velocity[0], m * s.velocity[1], m * s.velocity[2]];
            let l = s.angular_momentum();
            let xl = v3(x).cross(&v3(p));
            for k in 0..3 {
                r.p[k] += p[k];
                r.l[k] += xl[k] + l[k];
            }
            r.particle_volume += b.phys.shape.volume();
            let per = self.settings.periodic.map_or([false; 3], |p| p.periodic);
            if let Some(d) = &self.settings.domain
                && (0..3).any(|k| !per[k] && (x[k] < d[0][k] || x[k] > d[1][k]))
            {
                r.outside += 1;
            }
        }
        r.total = r.kinetic_translational
            + r.kinetic_rotational
            + r.elastic
            + r.gravitational
            + r.dissipated
            + r.abraded;
        r
    }

    /// World position of the SH origin and the file → world quaternion (w first) of body `i`.
    pub fn file_pose(&self, i: usize) -> ([f64; 3], [f64; 4]) {
        let b = &self.bodies[i];
        let (pos, rot) = b.state.pose_parts();
        let fp = b.phys.shape.file_pose_from_pose(&Pose::new(pos, rot));
        (
            fp.position.into(),
            [fp.rotation.w, fp.rotation.i, fp.rotation.j, fp.rotation.k],
        )
    }

    /// Angular velocity of body `i` (world).
    pub fn angular_velocity(&self, i: usize) -> [f64; 3] {
        self.bodies[i].state.angular_velocity(&self.bodies[i].mass)
    }

    /// Body-frame → world rotation applied to a body-frame vector.
    pub fn to_world(&self, i: usize, v: [f64; 3]) -> [f64; 3] {
        let b = &self.bodies[i];
        let x = rotate(&b.state.q, v);
        [
            x[0] + b.state.position[0],
            x[1] + b.state.position[1],
            x[2] + b.state.position[2],
        ]
    }

    /// Everything a restart needs.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            step: self.step,
            bodies: self
                .bodies
                .iter()
                .map(|b| BodySnapshot {
                    phys_degree: b.phys_degree,
                    contact_degree: b.contact_degree,
                    state: b.state,
                    force: b.force,
                    torque: b.torque,
                    nc_force: b.nc_force,
                    nc_torque: b.nc_torque,
                    wear: b.wear,
                })
                .collect(),
            pairs: self
                .pair_keys
                .iter()
                .zip(self.slots.iter())
                .map(|(k, s)| (k.0, k.1, s.cache.clone()))
                .collect(),
            walls: self
                .wall_caches
                .iter()
                .map(|(k, c)| (k.0, k.1, c.clone()))
                .collect(),
            ledger: self.ledger,
            dt: Some(self.settings.dt),
        }
    }

    /// Continue from a snapshot of the same scene.
    pub fn restore(&mut self, s: &Snapshot) -> Result<(), SimError> {
        if let Some(dt) = s.dt
            && dt.to_bits() != self.settings.dt.to_bits()
        {
            return Err(SimError::Restart(format!(
                "the restart file was written with dt = {dt:e} s, the scene now sets up dt = {:e} s (the critical step covers the abrasion ladder since session 10); rerun from the start",
                self.settings.dt
            )));
        }
        if s.bodies.len() != self.bodies.len() {
            return Err(SimError::Restart(format!(
                "the restart file has {} particles, the scene {}",
                s.bodies.len(),
                self.bodies.len()
            )));
        }
        let mut want = Vec::with_capacity(2 * s.bodies.len());
        for (b, bs) in self.bodies.iter().zip(s.bodies.iter()) {
            if bs.phys_degree <= self.families[b.family].degree()
                && bs.contact_degree <= bs.phys_degree
            {
                want.push((b.family, bs.phys_degree, bs.phys_degree));
                want.push((b.family, bs.phys_degree, bs.contact_degree));
            }
        }
        self.plan_missing(&want)?;
        for (b, bs) in self.bodies.iter_mut().zip(s.bodies.iter()) {
            let fam = &mut self.families[b.family];
            if bs.phys_degree > fam.degree() || bs.contact_degree > bs.phys_degree {
                return Err(SimError::Restart(
                    "a degree does not match the scene".into(),
                ));
            }
            b.contact = fam.rep(bs.phys_degree, bs.contact_degree, &self.settings.plan)?;
            b.phys = fam.phys(bs.phys_degree, &self.settings.plan)?;
            b.mass = mass_props(&b.phys.shape, self.settings.densities[b.material]);
            b.phys_degree = bs.phys_degree;
            b.contact_degree = bs.contact_degree;
            b.state = bs.state;
            b.force = bs.force;
            b.torque = bs.torque;
            b.nc_force = bs.nc_force;
            b.nc_torque = bs.nc_torque;
            b.wear = bs.wear;
        }
        self.step = s.step;
        self.ledger = s.ledger;
        self.pair_keys = s.pairs.iter().map(|p| (p.0, p.1)).collect();
        self.slots = s
            .pairs
            .iter()
            .map(|p| {
                Box::new(PairSlot {
                    cache: p.2.clone(),
                    result: None,
                })
            })
            .collect();
        self.wall_caches = s.walls.iter().map(|w| ((w.0, w.1), w.2.clone())).collect();
        Ok(())
    }
}

/// A particle's summed force and torque must be finite: the error names the step and particle.
fn finite_load(step: u64, k: usize, force: &[f64], torque: &[f64]) -> Result<(), SimError> {
    if force.iter().chain(torque).all(|v| v.is_finite()) {
        return Ok(());
    }
    Err(SimError::NonFinite {
        step,
        msg: format!("force on particle {k} is {force:?}"),
    })
}
