//! From a validated [`Scene`](crate::dem::pipeline::scene::Scene) and its loaded shapes to a [`Simulation`](crate::dem::pipeline::sim::Simulation) at step 0: families,
//! insertion of fingerprint draws on a lattice without overlap, contact models per material
//! pair, the time step (`dt = "auto"` or checked against the critical step), walls, fidelity
//! and the abrasion ladder.

use super::SimError;
use super::scene::{Dt, Scene, dot, norm, unit};
use super::sim::{
    BodyInit, Family, PlanOptions, Settings, Simulation, design_stiffness, model_for,
};
use super::wall::Wall;
use crate::dem::law::critical_time_step;
use crate::dem::pose::Pose;
use crate::shape::Particle;
use crate::shape::abrasion::abrasion_scales;
use crate::shape::certify::CertifyOptions;
use nalgebra::Vector3;
use rayon::prelude::*;

/// The shapes of one `[[particles]]` entry, loaded by the caller.
#[derive(Debug, Clone)]
pub enum Loaded {
    /// A `shape` entry.
    One(Particle),
    /// A `fingerprint` entry: the drawn particles (already randomly oriented if asked).
    Many(Vec<Particle>),
}

/// What [`build`] decided, for the log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetupReport {
    /// Time step (s).
    pub dt: f64,
    /// Critical time step (s).
    pub critical_dt: f64,
    /// Steps of the run.
    pub steps: u64,
    /// The `[[particles]]` entries.
    pub particles: usize,
    /// Impact speed the critical step was computed for (m/s).
    pub reference_speed: f64,
}

/// Small deterministic generator for the lattice shuffle.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Build the simulation.
pub fn build(scene: &Scene, loaded: Vec<Loaded>) -> Result<(Simulation, SetupReport), SimError> {
    if loaded.len() != scene.particles.len() {
        return Err(SimError::Setup(
            "one loaded entry per [[particles]] needed".into(),
        ));
    }
    let plan = PlanOptions {
        levels: scene.contact.levels.clone(),
        node_density: scene.contact.node_density,
    };
    // Families and where they go.
    let mut families = vec![];
    for (e, l) in scene.particles.iter().zip(loaded) {
        let prep = |p: Particle| -> Result<Particle, SimError> {
            let p = match e.degree {
                Some(k) if k < p.degree() => p
                    .truncated(k)
                    .map_err(|err| SimError::Setup(format!("degree {k}: {err}")))?,
                _ => p,
            };
            Ok(if e.size_scale != 1.0 {
                p.scaled(e.size_scale)
            } else {
                p
            })
        };
        match l {
            Loaded::One(p) => {
                families.push(Family::new(prep(p)?));
            }
            Loaded::Many(v) => {
                for p in v {
                    families.push(Family::new(prep(p)?));
                }
            }
        }
    }
    // Abrasion ladders (certified s_K, Eq. 12) where a material wears.
    let wears = scene.material.iter().any(|m| m.wear_coefficient > 0.0);
    let abrasion = wears || scene.abrasion.is_some();
    // Plan the full representation of every family (in parallel: shapes are independent).
    let results: Vec<Result<(), SimError>> = families
        .par_iter_mut()
        .map(|f| {
            let n = f.degree();
            f.rep(n, n, &plan)?;
            if abrasion && n > 0 {
                let s = abrasion_scales(&f.particle, &CertifyOptions::default())
                    .map_err(|e| SimError::Setup(format!("abrasion scales: {e}")))?;
                f.abrasion_scale = s.s;
                let lowest = scene.abrasion.as_ref().map_or(0, |a| a.lowest);
                let mut ladder: Vec<usize> =
                    match scene.abrasion.as_ref().and_then(|a| a.degrees.clone()) {
                        Some(d) => d.into_iter().filter(|&k| k < n).collect(),
                        None => (lowest..n).collect(),
                    };
                ladder.sort_unstable_by(|a, b| b.cmp(a));
                ladder.dedup();
                let v0 = f.rep(n, n, &plan)?.shape.volume();
                let mut loss = vec![0.0];
                let mut degs = vec![n];
                for k in ladder {
                    let v = f.rep(k, k, &plan)?.shape.volume();
                    loss.push(v0 - v);
                    degs.push(k);
                }
                f.ladder = degs;
                f.ladder_loss = loss;
            }
            Ok(())
        })
        .collect();
    for r in results {
        r?;
    }
    // Bodies.
    let mut inits = vec![];
    let mut fam_i = 0usize;
    for (ei, e) in scene.particles.iter().enumerate() {
        let mat = scene.material_index(&e.material).expect("validated");
        if e.shape.is_some() {
            let q = e.orientation.unwrap_or([1.0, 0.0, 0.0, 0.0]);
            inits.push(BodyInit {
                family: fam_i,
                material: mat,
                file_position: e.position.expect("validated"),
                orientation: q,
                velocity: e.velocity,
                angular_velocity: e.angular_velocity,
            });
            fam_i += 1;
            continue;
        }
        let count = e.count.expect("validated");
        let region = e.region.as_ref().expect("validated");
        let first = fam_i;
        fam_i += count;
        // Lattice of cubes of side 2 r_max (+1 %) inside the region's box, then a seeded shuffle.
        let rmax = families[first..fam_i]
            .iter_mut()
            .map(|f| {
                let n = f.degree();
                f.rep(n, n, &plan).map(|r| r.shape.outer_radius())
            })
            .collect::<Result<Vec<_>, _>>()?
            .into_iter()
            .fold(0.0, f64::max);
        let side = 2.02 * rmax;
        let (lo, hi) = match (&region.aabb, &region.cylinder) {
            (Some(b), _) => (b[0], b[1]),
            (None, Some(c)) => {
                let r = c.radius + c.half_length;
                (
                    [c.point[0] - r, c.point[1] - r, c.point[2] - r],
                    [c.point[0] + r, c.point[1] + r, c.point[2] + r],
                )
            }
            _ => unreachable!("validated"),
        };
        let mut slots = vec![];
        let nx = ((hi[0] - lo[0]) / side).floor() as i64;
        let ny = ((hi[1] - lo[1]) / side).floor() as i64;
        let nz = ((hi[2] - lo[2]) / side).floor() as i64;
        for k in 0..nz.max(0) {
            for j in 0..ny.max(0) {
                for i in 0..nx.max(0) {
                    let c = [
                        lo[0] + (i as f64 + 0.5) * side,
                        lo[1] + (j as f64 + 0.5) * side,
                        lo[2] + (k as f64 + 0.5) * side,
                    ];
                    // The whole bounding ball must be in the region.
                    let inside = match (&region.aabb, &region.cylinder) {
                        (Some(_), _) => true,
                        (None, Some(cy)) => {
                            let a = unit(cy.axis);
                            let d = [c[0] - cy.point[0], c[1] - cy.point[1], c[2] - cy.point[2]];
                            let t = dot(d, a);
                            let r = (dot(d, d) - t * t).max(0.0).sqrt();
                            t.abs() + rmax <= cy.half_length && r + rmax <= cy.radius
                        }
                        _ => false,
                    };
                    if inside {
                        slots.push(c);
                    }
                }
            }
        }
        if slots.len() < count {
            return Err(SimError::Scene {
                key: format!("particles[{ei}].region"),
                msg: format!(
                    "room for only {} of {count} particles (lattice spacing {side:.3e} = 2.02 x the largest bounding radius); enlarge the region or lower count/size_scale",
                    slots.len()
                ),
            });
        }
        // Lowest layers first (a settling pile), shuffled within the layers used.
        let mut st = scene.simulation.seed ^ (ei as u64).wrapping_mul(0x1234_5678_9ABC_DEF1);
        let used = &mut slots[..count];
        for i in (1..used.len()).rev() {
            let j = (splitmix(&mut st) % (i as u64 + 1)) as usize;
            used.swap(i, j);
        }
        for (k, c) in used.iter().enumerate() {
            let f = &mut families[first + k];
            let n = f.degree();
            let rep = f.rep(n, n, &plan)?;
            // Body centroid at c with identity file orientation.
            let p0 = rep.shape.pose_from_file_pose(&Pose::identity()).position;
            inits.push(BodyInit {
                family: first + k,
                material: mat,
                file_position: [c[0] - p0.x, c[1] - p0.y, c[2] - p0.z],
                orientation: [1.0, 0.0, 0.0, 0.0],
                velocity: e.velocity,
                angular_velocity: e.angular_velocity,
            });
        }
    }
    // Contact models per material pair.
    let nmat = scene.material.len();
    let mut models = vec![];
    for a in &scene.material {
        for b in &scene.material {
            models.push(model_for(&scene.contact, a, b)?);
        }
    }
    let walls: Vec<(Wall, usize)> = scene
        .walls
        .iter()
        .map(|w| {
            let m = scene.material_index(&w.material).expect("validated");
            let wall = if let Some(p) = &w.plane {
                Wall::Plane {
                    point: Vector3::from(p.point),
                    normal: Vector3::from(unit(p.normal)),
                }
            } else {
                let c = w.cylinder.as_ref().expect("validated");
                Wall::Cylinder {
                    point: Vector3::from(c.point),
                    axis: Vector3::from(unit(c.axis)),
                    radius: c.radius,
                    omega: c.angular_velocity,
                }
            };
            (wall, m)
        })
        .collect();
    // Time step: the stiffest contact at the largest expected speed, lightest body.
    let g = norm(scene.simulation.gravity);
    let height = scene
        .domain
        .as_ref()
        .map(|d| {
            norm([
                d.aabb[1][0] - d.aabb[0][0],
                d.aabb[1][1] - d.aabb[0][1],
                d.aabb[1][2] - d.aabb[0][2],
            ])
        })
        .unwrap_or(0.0);
    let mut vref: f64 = (2.0 * g * height).sqrt();
    let mut mmin = f64::INFINITY;
    let mut rmin = f64::INFINITY;
    let mut rmax_all: f64 = 0.0;
    for b in &inits {
        let f = &mut families[b.family];
        let n = f.degree();
        let rep = f.rep(n, n, &plan)?;
        let m = rep.shape.mass(scene.material[b.material].density);
        mmin = mmin.min(m);
        let r = rep.shape.outer_radius();
        // the Hertz R* of a pair comes from the mean radii (law::hertz_radius)
        rmin = rmin.min(rep.shape.mean_radius());
        rmax_all = rmax_all.max(r);
        vref = vref.max(norm(b.velocity) * 2.0 + 2.0 * norm(b.angular_velocity) * r);
    }
    for (w, _) in &walls {
        if let Wall::Cylinder { radius, omega, .. } = w {
            vref = vref.max(2.0 * omega.abs() * radius);
        }
    }
    let vref = vref.max(1e-3 * rmax_all.max(1e-300));
    let mut kmax: f64 = 0.0;
    for m in &models {
        kmax = kmax.max(design_stiffness(m, 0.5 * mmin, 0.5 * rmin, vref));
    }
    // A wall contact: effective mass m, radius R.
    for m in &models {
        kmax = kmax.max(design_stiffness(m, mmin, rmin, vref));
    }
    let crit = critical_time_step(kmax, 0.5 * mmin);
    let dt = match scene.simulation.dt {
        Dt::Seconds(dt) => {
            if dt > crit {
                return Err(SimError::Scene {
                    key: "simulation.dt".into(),
                    msg: format!(
                        "{dt:e} s is above the critical time step {crit:e} s (stiffness {kmax:.3e} at impact speed {vref:.3e}, lightest mass {mmin:.3e}); use a smaller dt or dt = \"auto\""
                    ),
                });
            }
            dt
        }
        Dt::Word(_) => scene.simulation.safety * crit,
    };
    let steps = match (scene.simulation.steps, scene.simulation.duration) {
        (Some(n), _) => n,
        (None, Some(d)) => (d / dt).ceil().max(1.0) as u64,
        _ => unreachable!("validated"),
    };
    let settings = Settings {
        dt,
        steps,
        gravity: scene.simulation.gravity,
        models,
        nmat,
        wear: scene.material.iter().map(|m| m.wear_coefficient).collect(),
        densities: scene.material.iter().map(|m| m.density).collect(),
        walls,
        domain: scene.domain.as_ref().map(|d| d.aabb),
        threads: scene.simulation.threads,
        plan,
        fidelity: scene.fidelity.clone(),
        abrasion,
    };
    let n = inits.len();
    let sim = Simulation::new(families, &inits, settings)?;
    Ok((
        sim,
        SetupReport {
            dt,
            critical_dt: crit,
            steps,
            particles: n,
            reference_speed: vref,
        },
    ))
}
