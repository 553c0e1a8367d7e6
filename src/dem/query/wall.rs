//! Particle–wall geometry and forces: planes (particles on the side the normal points to) and
//! cylinders (particles inside, the surface optionally turning about the axis: a rotating drum).
//! The particle is represented by the surface nodes of its finest level (`RigidShape::nodes`):
//! one patch per particle and wall, whose penetration and contact point are the deepest node's
//! and whose effective radius is 1/R* = 1/r̄ + 2 H_wall (r̄ the particle's
//! mean radius, H_wall = 0 for a plane and −1/(2R) for the inside of a cylinder). The force comes from the same law functions as particle pairs
//! ([`ContactLaw`], [`tangential_step`]).

use crate::dem::law::{
    ContactLaw, ContactModel, PatchInput, TangentialSpring, rotate_spring, tangential_step,
};
use crate::dem::rigid_shape::RigidShape;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// A wall in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Wall {
    /// Plane through `point` with unit `normal` pointing into the domain.
    Plane {
        point: Vector3<f64>,
        normal: Vector3<f64>,
    },
    /// Inside of a cylinder of `radius` about the line through `point` along unit `axis`,
    /// its surface turning at `omega` rad/s about `axis`.
    Cylinder {
        point: Vector3<f64>,
        axis: Vector3<f64>,
        radius: f64,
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

/// What a wall contact carries between steps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct WallCache {
    pub spring: Option<TangentialSpring>,
}

/// Result of one particle–wall evaluation (force and torque on the particle, torque about its
/// centroid).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WallResult {
    pub in_contact: bool,
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
    pub normal_force: f64,
    pub slip: f64,
    /// Elastic energy of the normal law.
    pub elastic_energy: f64,
    /// Energy of the tangential spring (part of the tangential work, not of `elastic_energy`).
    pub tangential_energy: f64,
    pub damping_dissipated: f64,
    pub friction_dissipated: f64,
    pub max_penetration: f64,
    /// The non-conservative part of `force` (damping + tangential) and its torque.
    pub nc_force: Vector3<f64>,
    pub nc_torque: Vector3<f64>,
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

    /// Contact of the particle (`shape`, `nodes`, centroid `x`, rotation `rot` body → world,
    /// velocity `v`, angular velocity `w`, mass `mass`) with this wall.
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
        if self.ball_gap(x, shape.outer_radius()) > 0.0 {
            cache.spring = None;
            return WallResult::default();
        }
        // The deepest node: δ(pose) = max over nodes of their penetration, a continuous
        // function of the pose, so the elastic force derives from U(δ) between switches of the
        // deepest node.
        let mut best_gap = f64::INFINITY;
        let mut arm = Vector3::zeros();
        for p in nodes.points.iter() {
            let (g, _) = self.gap(&(x + rot * p));
            if g < best_gap {
                best_gap = g;
                arm = *p;
            }
        }
        if best_gap >= 0.0 {
            cache.spring = None;
            return WallResult::default();
        }
        let deepest = -best_gap;
        let xc = x + rot * arm;
        let (_, n) = self.gap(&xc);
        // Hertz radius: the particle's mean radius r̄ with the wall's curvature, fixed per
        // shape so that the elastic force derives from one potential U(δ_max(pose)); a local
        // curvature that jumps with the deepest node would make the law non-conservative.
        let hsum = 1.0 / shape.mean_radius() + 2.0 * self.mean_curvature();
        let radius = if hsum > 0.0 {
            1.0 / hsum
        } else {
            shape.mean_radius()
        };
        // Relative velocity of the particle's material point against the wall's surface; the
        // law's convention is "B relative to A" with n from A into B: A = wall, B = particle.
        let arm = xc - x;
        let vp = v + w.cross(&arm);
        let vrel = vp - self.surface_velocity(&xc);
        let vn = vrel.dot(&n);
        let input = PatchInput {
            penetration: deepest,
            radius,
            volume: 0.0,
            volume_gradient: 0.0,
            normal_speed: vn,
            effective_mass: mass,
        };
        let out = model.normal(&input);
        let fn_mag = out.elastic + out.damping;
        let mut force = n * fn_mag;
        let mut nc = n * out.damping;
        let damping_dissipated = -out.damping * vn * dt;
        let mut res = WallResult {
            in_contact: true,
            normal_force: fn_mag,
            elastic_energy: out.energy,
            damping_dissipated,
            max_penetration: deepest,
            ..Default::default()
        };
        if model.friction > 0.0 {
            let spin = w.dot(&n);
            let mut s = cache.spring.unwrap_or(TangentialSpring {
                xi: Vector3::zeros(),
                normal: n,
            });
            rotate_spring(&mut s, &n, spin, dt);
            let vt = vrel - n * vn;
            let kt = model.tangential_ratio * out.stiffness;
            let t = tangential_step(&mut s, &vt, dt, kt, model.friction, fn_mag);
            force += t.force;
            nc += t.force;
            res.slip = t.slip;
            res.tangential_energy = t.energy;
            res.friction_dissipated = t.dissipated;
            cache.spring = Some(s);
        } else {
            cache.spring = None;
        }
        res.force = force;
        res.torque = arm.cross(&force);
        res.nc_force = nc;
        res.nc_torque = arm.cross(&nc);
        res
    }
}
