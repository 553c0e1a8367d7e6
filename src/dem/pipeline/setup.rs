//! From a validated [`Scene`](crate::dem::pipeline::scene::Scene) and its loaded shapes to a [`Simulation`](crate::dem::pipeline::sim::Simulation) at step 0: families,
//! insertion of fingerprint draws without overlap (shelf packing of the bounding balls), contact models per material
//! pair, the time step (`dt = "auto"` or checked against the critical step), walls, fidelity
//! and the abrasion ladder.

use super::SimError;
use super::periodic::PeriodicBox;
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
    /// A `fingerprint` entry with `poses`: the drawn particles and one pose per particle.
    Posed(Vec<Particle>, Vec<PoseRow>),
}

/// A particle's state as `final.csv` writes it: the SH origin's world position, the file →
/// world quaternion (w first), velocity and angular velocity (world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseRow {
    /// World position of the SH origin (m).
    pub position: [f64; 3],
    /// File axes → world, w first.
    pub orientation: [f64; 4],
    /// Velocity of the centroid (m/s).
    pub velocity: [f64; 3],
    /// Angular velocity (rad/s).
    pub angular_velocity: [f64; 3],
}

/// The rows of a `final.csv` (columns `id,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,…`), in file
/// order; an error names the line.
pub fn parse_final_csv(text: &str) -> Result<Vec<PoseRow>, String> {
    let mut lines = text.lines();
    let head = lines.next().unwrap_or("");
    if !head.starts_with("id,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz") {
        return Err(
            "line 1: not a final.csv header (id,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,...)".into(),
        );
    }
    let mut rows = vec![];
    for (n, l) in lines.enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let v: Vec<f64> = l
            .split(',')
            .skip(1)
            .take(13)
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("line {}: {e}", n + 2))?;
        if v.len() < 13 || v.iter().any(|x| !x.is_finite()) {
            return Err(format!(
                "line {}: needs 13 finite numbers after the id",
                n + 2
            ));
        }
        rows.push(PoseRow {
            position: [v[0], v[1], v[2]],
            orientation: [v[3], v[4], v[5], v[6]],
            velocity: [v[7], v[8], v[9]],
            angular_velocity: [v[10], v[11], v[12]],
        });
    }
    Ok(rows)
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
        fidelity_max: scene
            .fidelity
            .as_ref()
            .map(|f| f.rule.iter().map(|r| r.degree).fold(f.default, usize::max)),
    };
    // Families and where they go.
    let mut families = vec![];
    let mut entry_poses: Vec<Option<Vec<PoseRow>>> = vec![];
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
                entry_poses.push(None);
            }
            Loaded::Many(v) => {
                for p in v {
                    families.push(Family::new(prep(p)?));
                }
                entry_poses.push(None);
            }
            Loaded::Posed(v, poses) => {
                for p in v {
                    families.push(Family::new(prep(p)?));
                }
                entry_poses.push(Some(poses));
            }
        }
    }
    // Abrasion ladders (certified s_K, Eq. 12) where a material wears.
    let wears = scene.material.iter().any(|m| m.wear_coefficient > 0.0);
    let abrasion = wears || scene.abrasion.is_some();
    // Plan the physical shape of every family (in parallel: shapes are independent); its
    // contact tables only where the fidelity rules can use them (`Family::phys`).
    let results: Vec<Result<(), SimError>> = families
        .par_iter_mut()
        .map(|f| {
            let n = f.degree();
            f.phys(n, &plan)?;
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
                let v0 = f.phys(n, &plan)?.shape.volume();
                let mut loss = vec![0.0];
                let mut degs = vec![n];
                for k in ladder {
                    let v = f.phys(k, &plan)?.shape.volume();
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
        let first = fam_i;
        fam_i += count;
        let tile = e.tile.unwrap_or([1, 1, 1]);
        let period = e.tile_period.unwrap_or([0.0; 3]);
        let mut copies = vec![];
        for c in 0..tile[2] {
            for b in 0..tile[1] {
                for a in 0..tile[0] {
                    copies.push([
                        a as f64 * period[0],
                        b as f64 * period[1],
                        c as f64 * period[2],
                    ]);
                }
            }
        }
        if let Some(poses) = &entry_poses[ei] {
            if poses.len() < count {
                return Err(SimError::Scene {
                    key: format!("particles[{ei}].poses"),
                    msg: format!(
                        "{} rows for {count} particles; give the final.csv of a run of the same entry",
                        poses.len()
                    ),
                });
            }
            for off in &copies {
                for (k, p) in poses[..count].iter().enumerate() {
                    inits.push(BodyInit {
                        family: first + k,
                        material: mat,
                        file_position: [
                            p.position[0] + off[0],
                            p.position[1] + off[1],
                            p.position[2] + off[2],
                        ],
                        orientation: p.orientation,
                        velocity: p.velocity,
                        angular_velocity: p.angular_velocity,
                    });
                }
            }
            continue;
        }
        let region = e.region.as_ref().expect("validated");
        // Shelf packing of the bounding balls, largest first: rows along x, rows stacked in
        // y into layers, layers stacked upwards from the bottom of the region's box. Each
        // ball sits in its own box (its diameter + 1 % along x, the row's first and largest
        // diameter along y, the layer's along z), so no two balls overlap.
        let radii = families[first..fam_i]
            .iter_mut()
            .map(|f| {
                let n = f.degree();
                f.phys(n, &plan).map(|r| r.shape.outer_radius())
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut order: Vec<usize> = (0..count).collect();
        order.sort_by(|&a, &b| radii[b].total_cmp(&radii[a]).then(a.cmp(&b)));
        let (lo, hi) = match (&region.aabb, &region.cylinder) {
            (Some(b), _) => (b[0], b[1]),
            (None, Some(c)) => {
                let a = unit(c.axis);
                // the cylinder's bounding box
                let mut lo = [0.0; 3];
                let mut hi = [0.0; 3];
                for k in 0..3 {
                    let ext =
                        c.half_length * a[k].abs() + c.radius * (1.0 - a[k] * a[k]).max(0.0).sqrt();
                    lo[k] = c.point[k] - ext;
                    hi[k] = c.point[k] + ext;
                }
                (lo, hi)
            }
            _ => unreachable!("validated"),
        };
        let inside = |c: [f64; 3], r: f64| match (&region.aabb, &region.cylinder) {
            (Some(_), _) => true,
            (None, Some(cy)) => {
                let a = unit(cy.axis);
                let d = [c[0] - cy.point[0], c[1] - cy.point[1], c[2] - cy.point[2]];
                let t = dot(d, a);
                let rr = (dot(d, d) - t * t).max(0.0).sqrt();
                t.abs() + r <= cy.half_length && rr + r <= cy.radius
            }
            _ => false,
        };
        let mut centre = vec![[0.0f64; 3]; count];
        let (mut x, mut y, mut z) = (lo[0], lo[1], lo[2]);
        let (mut row, mut layer) = (0.0f64, 0.0f64);
        let mut placed = 0usize;
        'place: for &k in &order {
            let d = 2.02 * radii[k];
            if row == 0.0 {
                row = d;
            }
            if layer == 0.0 {
                layer = d;
            }
            loop {
                if x + d > hi[0] {
                    x = lo[0];
                    y += row;
                    row = d;
                }
                if y + row > hi[1] {
                    y = lo[1];
                    z += layer;
                    layer = d;
                    row = d;
                }
                if z + layer > hi[2] {
                    break 'place;
                }
                let c = [x + 0.5 * d, y + 0.5 * d, z + 0.5 * d];
                x += d;
                if inside(c, radii[k]) {
                    centre[k] = c;
                    placed += 1;
                    break;
                }
            }
        }
        if placed < count {
            return Err(SimError::Scene {
                key: format!("particles[{ei}].region"),
                msg: format!(
                    "room for only {placed} of {count} particles (bounding balls packed in rows, largest first, radii {:.3e} to {:.3e}); enlarge the region or lower count/size_scale",
                    radii[order[count - 1]],
                    radii[order[0]]
                ),
            });
        }
        for off in &copies {
            for (k, c) in centre.iter().enumerate() {
                let f = &mut families[first + k];
                let n = f.degree();
                let rep = f.phys(n, &plan)?;
                // Body centroid at c with identity file orientation.
                let p0 = rep.shape.pose_from_file_pose(&Pose::identity()).position;
                inits.push(BodyInit {
                    family: first + k,
                    material: mat,
                    file_position: [
                        c[0] - p0.x + off[0],
                        c[1] - p0.y + off[1],
                        c[2] - p0.z + off[2],
                    ],
                    orientation: [1.0, 0.0, 0.0, 0.0],
                    velocity: e.velocity,
                    angular_velocity: e.angular_velocity,
                });
            }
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
    // the lightest body at the lowest degree of its abrasion ladder (body, degree)
    let mut lightest = (0usize, 0usize);
    for (bi, b) in inits.iter().enumerate() {
        let f = &mut families[b.family];
        let n = f.degree();
        let rep = f.phys(n, &plan)?;
        let r = rep.shape.outer_radius();
        rmax_all = rmax_all.max(r);
        vref = vref.max(norm(b.velocity) * 2.0 + 2.0 * norm(b.angular_velocity) * r);
        // Every representation the body can reach (its ladder, planned above): abrasion
        // lowers the mass, and the step is fixed for the whole run.
        let ladder = f.ladder.clone();
        for a in ladder {
            let rep = f.phys(a, &plan)?;
            let m = rep.shape.mass(scene.material[b.material].density);
            if m < mmin {
                mmin = m;
                lightest = (bi, a);
            }
            // the Hertz R* of a pair comes from the mean radii (law::hertz_radius)
            rmin = rmin.min(rep.shape.mean_radius());
        }
    }
    for (w, _) in &walls {
        if let Wall::Cylinder { radius, omega, .. } = w {
            vref = vref.max(2.0 * omega.abs() * radius);
        }
    }
    let periodic = scene
        .domain
        .as_ref()
        .and_then(|d| PeriodicBox::new(d.aabb, d.periodic));
    if let Some(pb) = &periodic {
        check_periodic_size(pb, rmax_all)?;
    }
    let vref = vref.max(1e-3 * rmax_all.max(1e-300));
    // The wall law's onset (law::onset, `contact.wall_onset`, off by default): the pure law
    // above the volume where its energy is a fraction of the design impact's ½ m v_ref²
    // (docs/contact.md, "Walls").
    let onset = scene.contact.wall_onset * 0.5 * vref * vref;
    for m in &mut models {
        m.wall_onset = onset;
    }
    let mut kmax: f64 = 0.0;
    for m in &models {
        kmax = kmax.max(design_stiffness(m, 0.5 * mmin, 0.5 * rmin, vref));
    }
    // A wall contact: effective mass m, radius R.
    for m in &models {
        kmax = kmax.max(design_stiffness(m, mmin, rmin, vref));
    }
    let lj_pair = super::sim::lj::law_of(scene)?;
    let mut crit = match &lj_pair {
        Some(l) => super::sim::lj::critical_step(l, 0.5 * mmin, rmin, vref),
        None => critical_time_step(kmax, 0.5 * mmin),
    };
    // `simulation.wall_stiffness_directions`: the wall stiffness of the actual start shapes,
    // swept over landing directions (query::wall::max_wall_stiffness), once per distinct
    // (family, material).
    let nd = scene.simulation.wall_stiffness_directions;
    if nd > 0 && !walls.is_empty() {
        // the sweep presses onto one plane: walls of the same material give the same stiffness
        let wall_materials: std::collections::BTreeSet<usize> =
            walls.iter().map(|(_, wm)| *wm).collect();
        let mut seen = std::collections::BTreeSet::new();
        let mut jobs = vec![];
        for b in &inits {
            if !seen.insert((b.family, b.material)) {
                continue;
            }
            let f = &mut families[b.family];
            let n = f.degree();
            let rep = f.phys(n, &plan)?;
            let m = rep.shape.mass(scene.material[b.material].density);
            let r = crate::dem::law::hertz_radius(rep.shape.mean_radius(), f64::INFINITY, 0.0);
            for &wm in &wall_materials {
                jobs.push((rep.clone(), m, r, b.material * nmat + wm));
            }
        }
        // in parallel over the shapes (and their directions); the min is order-free
        let k_crit = jobs
            .par_iter()
            .map(|(rep, m, r, mi)| {
                let k = super::wall::max_wall_stiffness(
                    &rep.wall_quadrature,
                    &models[*mi],
                    *m,
                    *r,
                    vref,
                    nd,
                );
                if k > 0.0 {
                    critical_time_step(k, 0.5 * m)
                } else {
                    f64::INFINITY
                }
            })
            .reduce(|| f64::INFINITY, f64::min);
        crit = crit.min(k_crit);
    }
    let dt = match scene.simulation.dt {
        Dt::Seconds(dt) => {
            if dt > crit {
                return Err(SimError::Scene {
                    key: "simulation.dt".into(),
                    msg: format!(
                        "{dt:e} s is above the critical time step {crit:e} s (stiffness {kmax:.3e} at impact speed {vref:.3e}, lightest mass {mmin:.3e}: particle {} at degree {}{}); use a smaller dt or dt = \"auto\"",
                        lightest.0,
                        lightest.1,
                        if lightest.1 < families[inits[lightest.0].family].degree() {
                            ", the bottom of its abrasion ladder"
                        } else {
                            ""
                        }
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
        check_initial_overlap: !scene.simulation.allow_initial_overlap,
        periodic,
        lj_pair,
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

/// A periodic axis must be at least two bounding diameters long (4 r_max), so that a pair in
/// reach has one nearest image and no body touches its own images.
fn check_periodic_size(pb: &PeriodicBox, rmax: f64) -> Result<(), SimError> {
    for k in 0..3 {
        if pb.periodic[k] && pb.len[k] < 4.0 * rmax {
            return Err(SimError::Scene {
                key: "domain.box".into(),
                msg: format!(
                    "periodic along {}: the box is {:.4e} long, less than two bounding diameters of the largest particle (4 r = {:.4e}); enlarge the box or make that axis non-periodic",
                    ["x", "y", "z"][k],
                    pb.len[k],
                    4.0 * rmax
                ),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::Particle;
    use std::sync::Arc;

    /// Two degree-10 grains apart above a floor, with `fidelity` appended to the scene.
    fn two_grains(fidelity: &str) -> Simulation {
        let text = format!(
            r#"[simulation]
dt = "auto"
steps = 10
output_every = 10
threads = 1
gravity = [0.0, 0.0, -9.81]

[contact]
levels = [0, 4, 10]

[[material]]
name = "sand"
density = 2650.0
youngs_modulus = 1.0e7
poisson = 0.25
restitution = 0.5
friction = 0.5

[[particles]]
shape = "a.json"
material = "sand"
position = [0.0, 0.0, 0.03]

[[particles]]
shape = "b.json"
material = "sand"
position = [0.06, 0.0, 0.03]
orientation = [0.9238795325112867, 0.3826834323650898, 0.0, 0.0]

[[walls]]
plane = {{ point = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0] }}
material = "sand"
{fidelity}
"#
        );
        let scene = Scene::from_toml(&text, "two-grains.toml").unwrap();
        let grain = |f: &str| {
            let p = Particle::read(f).unwrap().truncated(10).unwrap();
            Loaded::One(p.scaled(1.0e-3))
        };
        let loaded = vec![
            grain("data/samples/sample-00001.json"),
            grain("data/samples/sample-00004.json"),
        ];
        build(&scene, loaded).unwrap().0
    }

    /// A scene whose fidelity rules keep contact below the grains' degree plans their
    /// physical shapes without contact tables, with the same mass, frames and radii as the
    /// scene without rules (bit for bit), and contact shapes with tables; a rule that can
    /// reach the full degree keeps the full shape's tables.
    #[test]
    fn physical_shapes_skip_the_contact_tables_a_scene_cannot_use() {
        let plain = two_grains("");
        let low = two_grains("[fidelity]\ndefault = 4\n");
        let high = two_grains(
            "[fidelity]\ndefault = 4\n[[fidelity.rule]]\ndegree = 12\nregion = { box = [[0.5, 0.5, 0.5], [0.6, 0.6, 0.6]] }\n",
        );
        assert_eq!(plain.bodies.len(), 2);
        for ((p, l), h) in plain.bodies.iter().zip(&low.bodies).zip(&high.bodies) {
            // without rules: one representation with its tables
            assert!(Arc::ptr_eq(&p.phys, &p.contact));
            assert!(p.phys.shape.has_contact_tables());
            assert_eq!((p.phys_degree, p.contact_degree), (10, 10));
            // rules at most 4: the degree-10 shape without tables, contact at 4 with them
            assert!(
                !l.phys.shape.has_contact_tables(),
                "phys planned with tables"
            );
            assert!(l.contact.shape.has_contact_tables());
            assert_eq!((l.phys_degree, l.contact_degree), (10, 4));
            assert!(l.phys.shape.top().nodes.len() < p.phys.shape.top().nodes.len() / 10);
            // a rule that can reach degree 10 (in a region nobody is in): tables planned
            assert!(h.phys.shape.has_contact_tables());
            assert_eq!(h.contact_degree, 4);
            for b in [l, h] {
                let (sp, sb) = (&p.phys.shape, &b.phys.shape);
                assert_eq!(b.mass.mass.to_bits(), p.mass.mass.to_bits());
                for k in 0..3 {
                    assert_eq!(b.mass.inertia[k].to_bits(), p.mass.inertia[k].to_bits());
                    assert_eq!(b.state.position[k].to_bits(), p.state.position[k].to_bits());
                    let (ob, op) = (sb.sh_origin_body(), sp.sh_origin_body());
                    assert_eq!(ob[k].to_bits(), op[k].to_bits());
                }
                assert_eq!(sb.file_to_body(), sp.file_to_body());
                assert_eq!(sb.volume().to_bits(), sp.volume().to_bits());
                assert_eq!(sb.outer_radius().to_bits(), sp.outer_radius().to_bits());
                assert_eq!(b.phys.wall_quadrature.len(), p.phys.wall_quadrature.len());
            }
        }
        // a shape without contact tables is refused by the contact query, clearly
        let st = |x: f64| crate::dem::query::BodyState {
            pose: crate::dem::pose::Pose::new(Vector3::new(x, 0.0, 0.0), Default::default()),
            velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            mass: 1.0,
        };
        let (lp, lc) = (&low.bodies[0].phys.shape, &low.bodies[0].contact.shape);
        let call = |a: &crate::dem::rigid_shape::RigidShape,
                    b: &crate::dem::rigid_shape::RigidShape| {
            crate::dem::query::contact_pair(
                a,
                &st(0.0),
                b,
                &st(0.5),
                &low.settings.models[0],
                1e-6,
                &mut Default::default(),
                &mut Default::default(),
            )
        };
        let err = call(lp, lc).unwrap_err().to_string();
        assert!(err.contains("without contact tables"), "{err}");
        assert!(call(lc, lp).is_err());
        assert!(call(lc, lc).is_ok());
        // the wall-stiffness sweep ran on the same degree-10 quadrature: the same step
        assert_eq!(low.settings.dt.to_bits(), plain.settings.dt.to_bits());
        assert_eq!(high.settings.dt.to_bits(), plain.settings.dt.to_bits());
    }
}
