//! `shtool contact A B`: the contact between two particles at given poses, and
//! `shtool bench contact`: the time per pair on real particles.

use super::exit::BadInput;
use super::shape_common::{emit, load_particle};
use crate::dem::query::{DetectOptions, contact_pair_with};
use crate::dem::reference::{random_rotation, random_unit};
use crate::dem::rigid_shape::DEFAULT_DENSITY;
use crate::dem::{
    BodyState, ContactModel, ContactScratch, NormalLaw, PairCache, Pose, RigidShape,
    RigidShapeOptions,
};
use anyhow::{Context as _, Result};
use clap::{Args, ValueEnum};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Clone, Copy, ValueEnum, PartialEq)]
/// Normal contact law of `shtool contact`.
pub enum Law {
    /// Linear spring F = k·δ.
    Hooke,
    /// Hertz F = 4/3·E*·sqrt(R*)·δ^{3/2}.
    Hertz,
    /// Feng's volume-based law (energy of the overlap volume).
    Volume,
    /// The shifted repulsive Lennard-Jones branch of the paper's two-particle demonstration
    /// (parameters --epsilon, --sigma).
    #[value(name = "lj", alias = "lennard-jones")]
    Lj,
    /// The paper's pairwise 12-6 sum over the asperities of both surfaces, with attraction,
    /// within --cutoff (parameters --epsilon per unit area², --sigma).
    #[value(name = "lj-pair")]
    LjPair,
}

fn parse_pose(s: &str) -> Result<[f64; 7], String> {
    let v: Vec<&str> = s.split(',').map(str::trim).collect();
    if v.len() != 7 {
        return Err(format!(
            "a pose is 7 comma-separated numbers X,Y,Z,QW,QX,QY,QZ; got {} value(s)",
            v.len()
        ));
    }
    let mut out = [0.0; 7];
    for (i, t) in v.iter().enumerate() {
        out[i] = t
            .parse::<f64>()
            .map_err(|_| format!("pose value {} ('{t}') is not a number", i + 1))?;
    }
    Pose::from_xyz_wxyz(&out).map_err(|e| e.to_string())?;
    Ok(out)
}

fn positive(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("must be positive and finite, got {s}"))
    }
}

fn non_negative(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("must be ≥ 0 and finite, got {s}"))
    }
}

fn node_density(s: &str) -> Result<usize, String> {
    let v: i64 = s.parse().map_err(|_| format!("'{s}' is not an integer"))?;
    if v >= 4 {
        Ok(v as usize)
    } else {
        Err(format!(
            "the node density (points on the equator) must be ≥ 4, got {s}"
        ))
    }
}

#[derive(Debug, Args)]
/// Arguments of `shtool contact A B`.
pub struct ContactArgs {
    /// Coefficient file of particle A.
    pub a: PathBuf,
    /// Coefficient file of particle B.
    pub b: PathBuf,
    /// Pose of A: world position of its SH origin and the unit quaternion (w first) turning
    /// the file's axes into world axes.
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true, value_name = "X,Y,Z,QW,QX,QY,QZ")]
    pub pose_a: [f64; 7],
    /// Pose of B (as --pose-a).
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true, value_name = "X,Y,Z,QW,QX,QY,QZ")]
    pub pose_b: [f64; 7],
    /// Normal contact law.
    #[arg(long, value_enum, default_value = "hooke")]
    pub law: Law,
    /// Stiffness k (Hooke: F = k δ; volume: W = k V^m).
    #[arg(long, value_parser = positive, default_value = "1", allow_hyphen_values = true)]
    pub stiffness: f64,
    /// Young's modulus E (Hertz).
    #[arg(long, value_parser = positive, default_value = "1", allow_hyphen_values = true)]
    pub youngs: f64,
    /// Poisson's ratio ν (Hertz), in (−1, 0.5).
    #[arg(long, default_value_t = 0.3, allow_hyphen_values = true)]
    pub poisson: f64,
    /// Exponent m of the volume law W = k V^m.
    #[arg(long, default_value_t = 1.0)]
    pub volume_exponent: f64,
    /// Lennard-Jones well depth ε (J), for --law lj.
    #[arg(long, value_parser = positive, default_value = "1", allow_hyphen_values = true)]
    pub epsilon: f64,
    /// Lennard-Jones length σ (length units of the shapes), for --law lj; touching sits at
    /// the potential's minimum 2^(1/6) σ.
    #[arg(long, value_parser = positive, default_value = "1", allow_hyphen_values = true)]
    pub sigma: f64,
    /// Cut-off of --law lj-pair (default 2.5 σ).
    #[arg(long, value_parser = positive, allow_hyphen_values = true)]
    pub cutoff: Option<f64>,
    /// Coulomb friction coefficient μ.
    #[arg(long, value_parser = non_negative, default_value = "0", allow_hyphen_values = true)]
    pub friction: f64,
    /// Coefficient of restitution e in (0, 1] (normal damping; the relative velocity is 0 here).
    #[arg(long, value_parser = positive, default_value = "1", allow_hyphen_values = true)]
    pub restitution: f64,
    /// Hierarchy degrees, ending at the particles' degree N (e.g. 0,8,20).
    #[arg(long, value_delimiter = ',')]
    pub levels: Option<Vec<usize>>,
    /// Node density: points on the equator of the finest level (N_p of Eq. 7).
    #[arg(long, value_parser = node_density, default_value_t = DEFAULT_DENSITY, allow_hyphen_values = true)]
    pub density: usize,
    /// Read only degrees ≤ K of both files.
    #[arg(long)]
    pub max_degree: Option<usize>,
    /// Test every degree-N asperity of both particles (no hierarchy): the reference.
    #[arg(long)]
    pub brute_force: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the JSON here instead of stdout (an existing file is refused unless --force).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Replace an existing --output file.
    #[arg(long)]
    pub force: bool,
}

#[derive(Serialize)]
struct Out {
    in_contact: bool,
    overlap_volume: f64,
    max_penetration: f64,
    normal: Option<[f64; 3]>,
    contact_point: Option<[f64; 3]>,
    force_on_a: [f64; 3],
    force_on_b: [f64; 3],
    /// About A's SH origin.
    torque_on_a: [f64; 3],
    /// About B's SH origin.
    torque_on_b: [f64; 3],
    patches: Vec<crate::dem::PatchResult>,
    nodes_tested: u64,
    asperities_tested: u64,
    unresolved_cells: u64,
    warnings: Vec<String>,
    seconds: f64,
}

fn a3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

pub(super) fn shape_for(path: &Path, a: &ContactArgs) -> Result<std::sync::Arc<RigidShape>> {
    let p = load_particle(path, a.max_degree)?;
    if let Some(l) = &a.levels
        && l.last() != Some(&p.degree())
    {
        {
            return Err(BadInput(format!(
                "--levels {l:?} must end at the degree N = {} of {}",
                p.degree(),
                path.display()
            ))
            .into());
        }
    }
    RigidShape::plan(
        &p,
        &RigidShapeOptions {
            levels: a.levels.clone(),
            density: a.density,
            ..Default::default()
        },
    )
    .map_err(|e| BadInput(e.to_string()))
    .with_context(|| format!("planning {}", path.display()))
}

/// Runs `shtool contact`: plans both shapes, evaluates the pair at the given file poses, prints
/// the result (text or JSON).
pub fn run(a: ContactArgs) -> Result<()> {
    // refuse before the work, not after it
    if let Some(p) = &a.output {
        super::population::refuse_overwrite(p, a.force)?;
    }
    if a.law == Law::LjPair {
        return super::contact_lj::run(&a);
    }
    let normal = match a.law {
        Law::Hooke => NormalLaw::Hooke {
            stiffness: a.stiffness,
        },
        Law::Hertz => NormalLaw::Hertz {
            youngs: a.youngs,
            poisson: a.poisson,
        },
        Law::Volume => NormalLaw::Volume {
            stiffness: a.stiffness,
            exponent: a.volume_exponent,
        },
        Law::Lj | Law::LjPair => NormalLaw::LennardJones {
            epsilon: a.epsilon,
            sigma: a.sigma,
        },
    };
    let model = ContactModel {
        normal,
        compute_volume: true,
        friction: a.friction,
        restitution: a.restitution,
        ..Default::default()
    };
    model.validate().map_err(|e| BadInput(e.to_string()))?;
    let sa = shape_for(&a.a, &a)?;
    let sb = shape_for(&a.b, &a)?;
    let fa = Pose::from_xyz_wxyz(&a.pose_a)?;
    let fb = Pose::from_xyz_wxyz(&a.pose_b)?;
    let pa = sa.pose_from_file_pose(&fa);
    let pb = sb.pose_from_file_pose(&fb);
    let st = |p: Pose| BodyState {
        pose: p,
        ..Default::default()
    };
    let opts = DetectOptions {
        brute_force: a.brute_force,
        ..Default::default()
    };
    let t0 = Instant::now();
    let r = contact_pair_with(
        &sa,
        &st(pa),
        &sb,
        &st(pb),
        &model,
        0.0,
        &mut PairCache::default(),
        &mut ContactScratch::default(),
        &opts,
    )?;
    let seconds = t0.elapsed().as_secs_f64();
    // torques about the SH origins: τ_O = τ_x + (x − O) × F
    let ta = r.torque_on_a + (pa.position - fa.position).cross(&r.force_on_a);
    let tb = r.torque_on_b + (pb.position - fb.position).cross(&r.force_on_b);
    let main = r
        .patches
        .iter()
        .max_by(|x, y| x.normal_force.total_cmp(&y.normal_force));
    let out = Out {
        in_contact: r.in_contact,
        overlap_volume: r.patches.iter().map(|p| p.overlap_volume).sum(),
        max_penetration: r
            .patches
            .iter()
            .map(|p| p.max_penetration)
            .fold(0.0, f64::max),
        normal: main.map(|p| a3(&p.normal)),
        contact_point: main.map(|p| a3(&p.point)),
        force_on_a: a3(&r.force_on_a),
        force_on_b: a3(&r.force_on_b),
        torque_on_a: a3(&ta),
        torque_on_b: a3(&tb),
        patches: r.patches.clone(),
        nodes_tested: r.nodes_tested,
        asperities_tested: r.asperities_tested,
        unresolved_cells: r.unresolved_cells,
        warnings: r.warnings.clone(),
        seconds,
    };
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    if r.unresolved_cells > 0 {
        eprintln!(
            "warning: {} cells could be neither cleared nor shown to overlap at the finest refinement",
            r.unresolved_cells
        );
    }
    let text = if a.json || a.output.is_some() {
        serde_json::to_string_pretty(&out)?
    } else {
        format!(
            "in contact: {}\npatches: {}\noverlap volume: {:.6e}\nmax penetration: {:.6e}\nforce on A: {:?}\nforce on B: {:?}\ntorque on A (about its SH origin): {:?}\ntorque on B (about its SH origin): {:?}\nnodes tested: {}, asperities tested: {}\nseconds: {:.3e}",
            out.in_contact,
            out.patches.len(),
            out.overlap_volume,
            out.max_penetration,
            out.force_on_a,
            out.force_on_b,
            out.torque_on_a,
            out.torque_on_b,
            out.nodes_tested,
            out.asperities_tested,
            out.seconds
        )
    };
    emit(a.output.as_deref(), &(text + "\n"), a.force)
}

#[derive(Debug, Args)]
/// Arguments of `shtool bench contact`.
pub struct BenchContactArgs {
    /// Degrees to time (the real particles are read up to each).
    #[arg(long, value_delimiter = ',', default_value = "10,20")]
    pub degrees: Vec<usize>,
    /// Random overlapping poses per degree.
    #[arg(long, default_value_t = 50)]
    pub pairs: usize,
    /// Node density (N_p) of the timed runs.
    #[arg(long, value_parser = node_density, default_value_t = DEFAULT_DENSITY)]
    pub density: usize,
    /// Node density of the converged reference for force_error.
    #[arg(long, value_parser = node_density, default_value_t = 192)]
    pub reference_density: usize,
    /// Hierarchy degrees (as `shtool contact --levels`; default: the shape's default levels).
    #[arg(long, value_delimiter = ',')]
    pub levels: Option<Vec<usize>>,
    /// Folder of anm files (real particles).
    #[arg(long, default_value = "../shared/data/sh/nist/ma165")]
    pub data: PathBuf,
    /// Print a JSON array of records.
    #[arg(long)]
    pub json: bool,
    /// Clear top-level cells only by certified bounds (`DetectOptions::certified_top`).
    #[arg(long)]
    pub certified: bool,
    /// Trajectories (of the first poses) for `seconds_per_step_in_contact`.
    #[arg(long, default_value_t = 6)]
    pub trajectories: usize,
}

#[derive(Serialize)]
struct BenchRecord {
    degree: usize,
    density: usize,
    pairs: usize,
    seconds_per_pair: f64,
    seconds_per_pair_p10: f64,
    seconds_per_pair_p90: f64,
    seconds_per_far_pair: f64,
    force_error: f64,
    force_error_p90: f64,
    nodes: usize,
    asperities: f64,
    /// `seconds_per_pair` is timed with a fresh `PairCache` per call.
    cache: &'static str,
    certified_top: bool,
    /// Median CPU time per in-contact step of B moving through a contact in small steps
    /// (one `PairCache` carried along, as the simulator calls it).
    seconds_per_step_in_contact: f64,
    /// The same steps without temporal coherence (full detection each step).
    seconds_per_step_in_contact_cold: f64,
    /// Mean CPU time per in-contact step, warm (all trajectories' steps; the throughput
    /// figure, since tracked and detecting steps alternate).
    seconds_per_step_in_contact_mean: f64,
    /// See [`Self::seconds_per_step_in_contact_mean`], full detection each step.
    seconds_per_step_in_contact_cold_mean: f64,
    /// Fraction of the in-contact steps that reused the kept cells.
    reused_fraction: f64,
    /// Fraction of the in-contact steps that followed the patches without a detection
    /// (`DetectOptions::track_steps`).
    tracked_fraction: f64,
    /// Worst relative difference of the force on A, warm against cold, over the steps.
    warm_cold_force_difference: f64,
    /// Median of the same over the in-contact steps.
    warm_cold_force_difference_median: f64,
    simd: &'static str,
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// The ISA path the kernels dispatch to on this machine.
pub fn simd_path() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return "avx512";
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return "avx2";
        }
    }
    "scalar"
}

/// Largest s at which B at s·e is in contact with A (our detection), by bisection.
fn touching(
    a: &RigidShape,
    pa: &Pose,
    b: &RigidShape,
    rb: UnitQuaternion<f64>,
    e: Vector3<f64>,
    model: &ContactModel,
    scratch: &mut ContactScratch,
) -> Result<f64> {
    let (mut lo, mut hi) = (0.0, a.outer_radius() + b.outer_radius());
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        let sb = BodyState {
            pose: Pose::new(e * mid, rb),
            ..Default::default()
        };
        let st = BodyState {
            pose: *pa,
            ..Default::default()
        };
        let r = crate::dem::contact_pair(
            a,
            &st,
            b,
            &sb,
            model,
            0.0,
            &mut PairCache::default(),
            scratch,
        )?;
        if r.in_contact {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

/// Times are the calling thread's CPU time (robust on a loaded machine; one core).
pub fn bench(a: BenchContactArgs) -> Result<()> {
    let cpu = super::bench::thread_cpu_seconds;
    let mut files: Vec<PathBuf> = std::fs::read_dir(&a.data)
        .with_context(|| format!("reading the data folder {}", a.data.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().ends_with(".dat"))
        .collect();
    files.sort();
    if files.len() < 2 {
        return Err(BadInput(format!(
            "{} holds fewer than two .dat files",
            a.data.display()
        ))
        .into());
    }
    let files = &files[..files.len().min(8)];
    let model = ContactModel {
        normal: NormalLaw::Hertz {
            youngs: 1e6,
            poisson: 0.3,
        },
        restitution: 0.8,
        friction: 0.5,
        ..Default::default()
    };
    let opts = crate::dem::query::DetectOptions {
        certified_top: a.certified,
        ..Default::default()
    };
    let mut records = Vec::new();
    for &deg in &a.degrees {
        let plan = |p: &Path, d: usize| -> Result<std::sync::Arc<RigidShape>> {
            let part = load_particle(p, Some(deg))?;
            Ok(RigidShape::plan(
                &part,
                &RigidShapeOptions {
                    density: d,
                    levels: a.levels.as_ref().map(|l| {
                        l.iter()
                            .copied()
                            .filter(|&k| k < deg)
                            .chain([deg])
                            .collect()
                    }),
                    ..Default::default()
                },
            )?)
        };
        let shapes: Vec<_> = files
            .iter()
            .map(|p| plan(p, a.density))
            .collect::<Result<_>>()?;
        let refs: Vec<_> = files
            .iter()
            .map(|p| plan(p, a.reference_density))
            .collect::<Result<_>>()?;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2024 + deg as u64);
        let mut scratch = ContactScratch::default();
        let (mut times, mut errs, mut asps) = (Vec::new(), Vec::new(), Vec::new());
        let mut far_t = Vec::new();
        let (mut step_warm, mut step_cold) = (Vec::new(), Vec::new());
        let (mut reused, mut in_contact_steps, mut warm_diff) = (0usize, 0usize, 0.0f64);
        let mut tracked = 0usize;
        let mut warm_diffs = Vec::new();
        let (mut sum_warm, mut sum_cold) = (0.0f64, 0.0f64);
        let mut tries = 0;
        while times.len() < a.pairs && tries < 20 * a.pairs {
            tries += 1;
            let i = rng.random_range(0..shapes.len());
            let j = (i + 1 + rng.random_range(0..shapes.len() - 1)) % shapes.len();
            let (sa, sb) = (&shapes[i], &shapes[j]);
            let pa = Pose::new(Vector3::zeros(), random_rotation(&mut rng));
            let rb = random_rotation(&mut rng);
            let e = random_unit(&mut rng);
            let s = touching(sa, &pa, sb, rb, e, &model, &mut scratch)?;
            if s <= 0.0 {
                continue;
            }
            // overlap depth ≈ 0.5–2 % of the centre distance
            let f = 1.0 - 0.005 - 0.015 * rng.random::<f64>();
            let st_a = BodyState {
                pose: pa,
                ..Default::default()
            };
            let st_b = BodyState {
                pose: Pose::new(e * (s * f), rb),
                velocity: Vector3::new(0.01, 0.0, 0.0),
                ..Default::default()
            };
            // One contact evaluation with A at `st_a` (dt 1e-5 s); the far-pair loop passes its
            // shape through `black_box` so the bounding-sphere test is not hoisted.
            let eval = |sa: &RigidShape,
                        sb: &RigidShape,
                        st_b: &BodyState,
                        cache: &mut PairCache,
                        scratch: &mut ContactScratch| {
                crate::dem::query::contact_pair_with(
                    sa, &st_a, sb, st_b, &model, 1e-5, cache, scratch, &opts,
                )
            };
            let mut cache = PairCache::default();
            let r0 = eval(sa, sb, &st_b, &mut cache, &mut scratch)?;
            if !r0.in_contact {
                continue;
            }
            // cold calls: a fresh PairCache each time (nothing carried from a previous step)
            let reps = 20;
            let t0 = cpu();
            for _ in 0..reps {
                let r = eval(sa, sb, &st_b, &mut PairCache::default(), &mut scratch)?;
                std::hint::black_box(&r);
            }
            times.push((cpu() - t0) / reps as f64);
            asps.push(r0.asperities_tested as f64);
            let rr = eval(
                &refs[i],
                &refs[j],
                &st_b,
                &mut PairCache::default(),
                &mut scratch,
            )?;
            let fr = rr.force_on_a.norm();
            if fr > 0.0 {
                errs.push((r0.force_on_a - rr.force_on_a).norm() / fr);
            }
            // far pair: bounding spheres apart
            let st_far = BodyState {
                pose: Pose::new(e * (2.5 * (sa.outer_radius() + sb.outer_radius())), rb),
                ..Default::default()
            };
            let n_far = 200_000;
            let t0 = cpu();
            for _ in 0..n_far {
                let r = eval(
                    std::hint::black_box(sa),
                    sb,
                    &st_far,
                    &mut cache,
                    &mut scratch,
                )?;
                std::hint::black_box(&r);
            }
            far_t.push((cpu() - t0) / n_far as f64);
            // a trajectory through the contact: B from 1.004 s to 0.985 s along e in 200
            // steps, turning 1e-4 rad per step about a random axis
            if step_warm.len() < a.trajectories {
                let axis = random_unit(&mut rng);
                let steps = 200;
                let mut cache = PairCache::default();
                // the cold calls carry their own cache (same friction history) without
                // temporal coherence
                let mut cache_cold = PairCache::default();
                let opts_cold = crate::dem::query::DetectOptions {
                    coherence: false,
                    ..opts
                };
                let (mut tw, mut tc) = (Vec::new(), Vec::new());
                for k in 0..steps {
                    let f = 1.004 - 0.019 * k as f64 / (steps - 1) as f64;
                    let rot = UnitQuaternion::from_scaled_axis(axis * (1e-4 * k as f64)) * rb;
                    let st = BodyState {
                        pose: Pose::new(e * (s * f), rot),
                        velocity: -e * 0.01,
                        ..Default::default()
                    };
                    let t0 = cpu();
                    let rw = eval(sa, sb, &st, &mut cache, &mut scratch)?;
                    let t1 = cpu();
                    let rc = crate::dem::query::contact_pair_with(
                        sa,
                        &st_a,
                        sb,
                        &st,
                        &model,
                        1e-5,
                        &mut cache_cold,
                        &mut scratch,
                        &opts_cold,
                    )?;
                    let t2 = cpu();
                    if rc.in_contact {
                        in_contact_steps += 1;
                        reused += rw.reused_detection as usize;
                        tracked += rw.tracked as usize;
                        tw.push(t1 - t0);
                        tc.push(t2 - t1);
                        sum_warm += t1 - t0;
                        sum_cold += t2 - t1;
                        let fc = rc.force_on_a.norm();
                        if fc > 0.0 {
                            let dw = (rw.force_on_a - rc.force_on_a).norm() / fc;
                            warm_diff = warm_diff.max(dw);
                            warm_diffs.push(dw);
                        }
                    }
                }
                if !tw.is_empty() {
                    step_warm.push(quantile(&mut tw, 0.5));
                    step_cold.push(quantile(&mut tc, 0.5));
                }
            }
        }
        let n = times.len();
        records.push(BenchRecord {
            degree: deg,
            density: a.density,
            pairs: n,
            seconds_per_pair: quantile(&mut times, 0.5),
            seconds_per_pair_p10: quantile(&mut times, 0.1),
            seconds_per_pair_p90: quantile(&mut times, 0.9),
            seconds_per_far_pair: quantile(&mut far_t, 0.5),
            force_error: quantile(&mut errs, 0.5),
            force_error_p90: quantile(&mut errs, 0.9),
            nodes: shapes[0].top().nodes.len(),
            asperities: quantile(&mut asps, 0.5),
            cache: "cold",
            certified_top: a.certified,
            seconds_per_step_in_contact: quantile(&mut step_warm, 0.5),
            seconds_per_step_in_contact_cold: quantile(&mut step_cold, 0.5),
            seconds_per_step_in_contact_mean: sum_warm / in_contact_steps.max(1) as f64,
            seconds_per_step_in_contact_cold_mean: sum_cold / in_contact_steps.max(1) as f64,
            reused_fraction: reused as f64 / in_contact_steps.max(1) as f64,
            tracked_fraction: tracked as f64 / in_contact_steps.max(1) as f64,
            warm_cold_force_difference: warm_diff,
            warm_cold_force_difference_median: quantile(&mut warm_diffs, 0.5),
            simd: simd_path(),
        });
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&records)?);
    } else {
        for r in &records {
            println!(
                "degree {:>3}  density {:>3}  {:>4} pairs  {:.3e} s/pair cold (p10 {:.2e}, p90 {:.2e})  far {:.1} ns  force error {:.2e} (p90 {:.2e})  nodes {}  asperities {:.0}  step in contact {:.2e} s (cold {:.2e}; means {:.2e}, {:.2e}; reused {:.2}, tracked {:.2}, warm−cold {:.1e}, median {:.1e})  [{}]",
                r.degree,
                r.density,
                r.pairs,
                r.seconds_per_pair,
                r.seconds_per_pair_p10,
                r.seconds_per_pair_p90,
                r.seconds_per_far_pair * 1e9,
                r.force_error,
                r.force_error_p90,
                r.nodes,
                r.asperities,
                r.seconds_per_step_in_contact,
                r.seconds_per_step_in_contact_cold,
                r.seconds_per_step_in_contact_mean,
                r.seconds_per_step_in_contact_cold_mean,
                r.reused_fraction,
                r.tracked_fraction,
                r.warm_cold_force_difference,
                r.warm_cold_force_difference_median,
                r.simd
            );
        }
    }
    Ok(())
}
