//! Particle–wall geometry and forces: planes (particles on the side the normal points to) and
//! cylinders (particles inside, the surface optionally turning about the axis: a rotating drum).
//! One patch per particle and wall: the deepest point of the degree-N surface, found by a
//! local ascent from the deepest surface node of the finest level (or from last step's
//! point), gives the penetration δ and the contact point; the effective radius is
//! 1/R* = 1/r̄ + 2 H_wall (r̄ the particle's mean radius, H_wall = 0 for a plane and −1/(2R)
//! inside a cylinder), fixed per shape so that the elastic force derives from U(δ(pose)).
//! The force comes from the same law as particle pairs ([`ContactModel::patch_response`]); the
//! volume law takes the overlap of the sphere of radius R*, V = π R* δ².

use crate::dem::law::{ContactModel, NormalLaw, PatchGeometry, TangentialSpring, hertz_radius};
use crate::dem::query::tangent_basis;
use crate::dem::rigid_shape::RigidShape;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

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

/// Body-frame surface nodes of one shape, for wall contact.
#[derive(Debug, Clone)]
pub struct WallNodes {
    /// Node positions relative to the centroid (body frame).
    pub points: Vec<Vector3<f64>>,
    /// Node directions from the SH origin, body axes.
    pub body_dirs: Vec<Vector3<f64>>,
}

impl WallNodes {
    /// The finest level's nodes of `shape`, in its body frame.
    pub fn of(shape: &RigidShape) -> Self {
        let j = shape.levels().len() - 1;
        let set = shape.nodes(j).expect("a shape has a finest level");
        let m = shape.sh_to_body();
        let o = shape.sh_origin_body();
        let points = set
            .nodes
            .iter()
            .map(|n| o + m * Vector3::from(n.point))
            .collect();
        let body_dirs = set.nodes.iter().map(|n| m * Vector3::from(n.dir)).collect();
        WallNodes { points, body_dirs }
    }
}

/// One wall-contact patch carried between steps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WallPatch {
    /// Body-frame direction (from the SH origin) of the patch's deepest point: the warm start
    /// that keeps the patch on the same local maximum of the penetration.
    pub dir: [f64; 3],
    /// The tangential spring (zero without friction).
    pub spring: TangentialSpring,
}

/// What a particle–wall contact carries between steps: its patches.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WallCache {
    /// One entry per local maximum of the penetration found last step.
    pub patches: Vec<WallPatch>,
}

/// Result of one particle–wall evaluation (force and torque on the particle, torque about its
/// centroid).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WallResult {
    /// Whether the particle touches the wall.
    pub in_contact: bool,
    /// Force on the particle (N, world).
    pub force: Vector3<f64>,
    /// Torque on the particle about its centroid (N m, world).
    pub torque: Vector3<f64>,
    /// Sum of the patches' normal force magnitudes (elastic + damping).
    pub normal_force: f64,
    /// Σ over patches of normal force × slip length this step (N m): Archard's F_n·l_t.
    pub normal_slip: f64,
    /// Patches (local maxima of the penetration).
    pub patches: u32,
    /// Elastic energy of the normal law.
    pub elastic_energy: f64,
    /// Energy of the tangential spring (part of the tangential work, not of `elastic_energy`).
    pub tangential_energy: f64,
    /// Damping work estimate this step.
    pub damping_dissipated: f64,
    /// Sliding loss this step.
    pub friction_dissipated: f64,
    /// Largest penetration depth δ over the patches.
    pub max_penetration: f64,
    /// The non-conservative part of `force` (damping + tangential).
    pub nc_force: Vector3<f64>,
    /// Its torque about the centroid.
    pub nc_torque: Vector3<f64>,
    /// Power of the wall on the particle, Σ over patches of force · surface velocity at the
    /// contact point (W; 0 for a fixed wall).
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

    /// Penetration of the wall by the surface point in body-frame direction `u` (from the SH
    /// origin) of a particle at centroid `x` with rotation `rot`: (depth, point − centroid
    /// in the world).
    #[inline]
    fn depth_at(
        &self,
        shape: &RigidShape,
        u: &Vector3<f64>,
        x: &Vector3<f64>,
        rot: &Matrix3<f64>,
    ) -> (f64, Vector3<f64>) {
        let p = shape.sh_origin_body() + u * shape.radius_in_body(u);
        let arm = rot * p;
        (-self.gap(&(x + arm)).0, arm)
    }

    /// Deepest point of the degree-N surface by a local Newton ascent on the sphere of body
    /// directions from `u0` (nine-point stencil, step `h0` rad, quartered on failure): a smooth
    /// function of the pose while the same local maximum stays the deepest, unlike the
    /// deepest node, which jumps from node to node.
    fn deepest(
        &self,
        shape: &RigidShape,
        u0: Vector3<f64>,
        h0: f64,
        x: &Vector3<f64>,
        rot: &Matrix3<f64>,
    ) -> (f64, Vector3<f64>, Vector3<f64>) {
        let mut u = u0.normalize();
        let mut h = h0;
        let (mut best, mut arm) = self.depth_at(shape, &u, x, rot);
        for _ in 0..40 {
            let (e1, e2) = tangent_basis(&u);
            let at = |a: f64, b: f64| {
                let v = (u + e1 * (a * h) + e2 * (b * h)).normalize();
                (self.depth_at(shape, &v, x, rot).0, v)
            };
            let f0 = best;
            let (f1, _) = at(1.0, 0.0);
            let (f2, _) = at(-1.0, 0.0);
            let (f3, _) = at(0.0, 1.0);
            let (f4, _) = at(0.0, -1.0);
            let (f5, _) = at(1.0, 1.0);
            let (f6, _) = at(1.0, -1.0);
            let (f7, _) = at(-1.0, 1.0);
            let (f8, _) = at(-1.0, -1.0);
            let g1 = (f1 - f2) / (2.0 * h);
            let g2 = (f3 - f4) / (2.0 * h);
            let h11 = (f1 - 2.0 * f0 + f2) / (h * h);
            let h22 = (f3 - 2.0 * f0 + f4) / (h * h);
            let h12 = (f5 - f6 - f7 + f8) / (4.0 * h * h);
            let det = h11 * h22 - h12 * h12;
            let (mut s1, mut s2) = if h11 < 0.0 && det > 0.0 {
                (-(h22 * g1 - h12 * g2) / det, -(-h12 * g1 + h11 * g2) / det)
            } else {
                (g1.signum() * h, g2.signum() * h)
            };
            let len = s1.hypot(s2);
            if len > 2.0 * h {
                s1 *= 2.0 * h / len;
                s2 *= 2.0 * h / len;
            }
            let v = (u + e1 * s1 + e2 * s2).normalize();
            let (fv, av) = self.depth_at(shape, &v, x, rot);
            if fv > best {
                best = fv;
                arm = av;
                let moved = (v - u).norm();
                u = v;
                if moved < 1e-8 {
                    break;
                }
                h = h.min(moved.max(1e-6));
            } else {
                h *= 0.25;
                if h < 1e-8 {
                    break;
                }
            }
        }
        (best, u, arm)
    }

    /// Whether two ascent end points (depth, body direction) are the same local maximum: closer
    /// than 8 stencil steps, and the depth along the great circle between them (15 points)
    /// stays within 1e-3 of the shallower end's depth (two true maxima have a valley between).
    fn same_maximum(
        &self,
        shape: &RigidShape,
        a: (f64, Vector3<f64>),
        b: (f64, Vector3<f64>),
        h0: f64,
        x: &Vector3<f64>,
        rot: &Matrix3<f64>,
    ) -> bool {
        if (a.1 - b.1).norm() > 8.0 * h0 {
            return false;
        }
        let floor = a.0.min(b.0) * (1.0 - 1e-3);
        (1..16).all(|k| {
            let t = k as f64 / 16.0;
            let v = (a.1 * (1.0 - t) + b.1 * t).normalize();
            self.depth_at(shape, &v, x, rot).0 >= floor
        })
    }

    /// Contact of the particle (`shape`, `nodes`, centroid `x`, rotation `rot` body → world,
    /// velocity `v`, angular velocity `w`, mass `mass`) with this wall. Each local maximum of
    /// the penetration of the degree-N surface is a patch: its deepest point is found by
    /// `Wall::deepest` from last step's patch directions and from the surface nodes of the
    /// finest level closer to the wall than one node spacing (deepest first, skipping nodes
    /// near the start or end of an earlier ascent), maxima closer than half a spacing merged. Each patch's elastic force derives from U(δ_k), a smooth function of
    /// the pose while the maximum persists; a maximum can appear or vanish at δ > 0 (a
    /// saddle-node on a flat face), and U(δ_k) then jumps (docs/simulation.md, "The ledger on
    /// 60 grains"). The law is
    /// [`ContactModel::patch_response`] with the effective mass `mass` (the wall is fixed)
    /// and R* of [`hertz_radius`] from the particle's mean radius and the wall's curvature.
    #[allow(clippy::too_many_arguments)]
    pub fn contact(
        &self,
        shape: &RigidShape,
        nodes: &WallNodes,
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
        if self.ball_gap(x, shape.outer_radius()) > 0.0 {
            cache.patches.clear();
            return res;
        }
        let spacing = shape.top().nodes.spacing;
        let h0 = (0.5 * spacing / shape.mean_radius().max(1e-300)).clamp(1e-4, 0.3);
        let merge = 0.5 * h0;
        let radius = hertz_radius(shape.mean_radius(), f64::INFINITY, self.mean_curvature());
        let old = std::mem::take(&mut cache.patches);
        // maxima found this step: (depth, dir, arm, spring from the cache)
        type Found = Vec<(f64, Vector3<f64>, Vector3<f64>, Option<TangentialSpring>)>;
        let push = |found: &mut Found,
                    c: (f64, Vector3<f64>, Vector3<f64>),
                    spring: Option<TangentialSpring>| {
            if c.0 <= 0.0 {
                return;
            }
            if let Some(f) = found.iter_mut().find(|f| (f.1 - c.1).norm() < merge) {
                if c.0 > f.0 {
                    f.0 = c.0;
                    f.1 = c.1;
                    f.2 = c.2;
                }
                if f.3.is_none() {
                    f.3 = spring;
                }
            } else {
                found.push((c.0, c.1, c.2, spring));
            }
        };
        let mut found: Found = vec![];
        // every ascent's end point, in contact or not: a node in its basin adds nothing
        let mut explored: Vec<Vector3<f64>> = Vec::with_capacity(old.len() + 4);
        for p in &old {
            let c = self.deepest(shape, Vector3::from(p.dir), h0, x, rot);
            explored.push(c.1);
            push(&mut found, c, Some(p.spring));
        }
        // candidate nodes closer to the wall than one spacing, deepest first
        let mut near: Vec<(f64, usize)> = nodes
            .points
            .iter()
            .enumerate()
            .filter_map(|(k, p)| {
                let (g, _) = self.gap(&(x + rot * p));
                (g <= spacing).then_some((g, k))
            })
            .collect();
        near.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(_, k) in &near {
            let u = nodes.body_dirs[k];
            if explored.iter().any(|e| (e - u).norm() < 2.0 * h0) {
                continue;
            }
            let c = self.deepest(shape, u, h0, x, rot);
            explored.push(c.1);
            explored.push(u);
            push(&mut found, c, None);
        }
        // two ascents that stop apart on a flat top of the penetration (a nearly singular
        // Hessian) are one maximum, not two patches for a step: merge maxima joined by a
        // path that does not dip below the shallower one
        let mut i = 0;
        while i < found.len() {
            let mut j = i + 1;
            while j < found.len() {
                let (a, b) = (&found[i], &found[j]);
                if self.same_maximum(shape, (a.0, a.1), (b.0, b.1), h0, x, rot) {
                    let b = found.swap_remove(j);
                    let a = &mut found[i];
                    if b.0 > a.0 {
                        (a.0, a.1, a.2) = (b.0, b.1, b.2);
                    }
                    if a.3.is_none() {
                        a.3 = b.3;
                    }
                } else {
                    j += 1;
                }
            }
            i += 1;
        }
        // SHTOOL_WALLDEBUG: the maxima of each wall contact, their depths and the lowest depth on
        // the great circle between two (docs/simulation.md, "The ledger on 60 grains")
        static DEBUG: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        if *DEBUG.get_or_init(|| std::env::var_os("SHTOOL_WALLDEBUG").is_some()) {
            for (k, f) in found.iter().enumerate() {
                let mut line = format!(
                    "WMAX k {k} depth {:.6e} dir {:.5} {:.5} {:.5} old {}",
                    f.0,
                    f.1.x,
                    f.1.y,
                    f.1.z,
                    f.3.is_some()
                );
                for g in found.iter().skip(k + 1) {
                    let lo = (1..16)
                        .map(|q| {
                            let t = q as f64 / 16.0;
                            let v = (f.1 * (1.0 - t) + g.1 * t).normalize();
                            self.depth_at(shape, &v, x, rot).0
                        })
                        .fold(f64::INFINITY, f64::min);
                    line += &format!(
                        " | to {:.6e}: sep {:.4} h0 {:.4} saddle {:.6e}",
                        g.0,
                        (f.1 - g.1).norm(),
                        h0,
                        lo
                    );
                }
                eprintln!("{line}");
            }
        }
        for (depth, u, arm, spring) in found {
            let xc = x + arm;
            let (_, n) = self.gap(&xc);
            // the law's convention is "B relative to A" with n from A into B: A = wall, B = particle
            let vrel = v + w.cross(&arm) - self.surface_velocity(&xc);
            let mut spring = spring.unwrap_or(TangentialSpring {
                xi: Vector3::zeros(),
                normal: n,
                rolling: Vector3::zeros(),
            });
            // The volume law against a wall: the lens of the sphere of radius R*, V = π R* δ²,
            // ∂V/∂x = 2π R* δ n (W = k V^m with the Hertz mapping of `shtool export lammps`
            // is then Hertz's energy); without it the law had no volume and gave no force.
            let (volume, volume_gradient) = if matches!(model.normal, NormalLaw::Volume { .. }) {
                let a = std::f64::consts::PI * radius;
                (a * depth * depth, n * (2.0 * a * depth))
            } else {
                (0.0, Vector3::zeros())
            };
            let pf = model.patch_response(
                &PatchGeometry {
                    penetration: depth,
                    radius,
                    volume,
                    volume_gradient,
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
            cache.patches.push(WallPatch {
                dir: [u.x, u.y, u.z],
                spring,
            });
            res.in_contact = true;
            res.patches += 1;
            res.force += pf.force;
            res.torque += arm.cross(&pf.force);
            res.normal_force += pf.normal_force;
            res.normal_slip += pf.normal_force.max(0.0) * pf.slip;
            res.elastic_energy += pf.elastic_energy;
            res.tangential_energy += pf.tangential_energy;
            res.damping_dissipated += pf.damping_dissipated;
            res.friction_dissipated += pf.friction_dissipated;
            res.max_penetration = res.max_penetration.max(depth);
            res.nc_force += pf.nonconservative;
            res.nc_torque += arm.cross(&pf.nonconservative);
            res.wall_power += pf.force.dot(&self.surface_velocity(&xc));
            if model.rolling_friction > 0.0 {
                // a pure couple on the particle; the wall's share of its power, M·ω_wall, is
                // work of the moving wall like F·v_wall
                let m = pf.rolling_couple;
                res.torque += m;
                res.nc_torque += m;
                res.wall_power += m.dot(&self.angular_velocity());
            }
        }
        res
    }
}
