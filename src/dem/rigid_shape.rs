//! A particle planned once for contact: [`RigidShape`].
//!
//! Frames (see `docs/contact.md`):
//! * **SH frame**: the coefficient file's axes, origin at the SH origin O (the point r is
//!   measured from). Nodes and evaluators work in it.
//! * **Body frame**: origin at the centroid of the degree-N shape, axes the principal axes of
//!   inertia in ascending order of moment, right-handed. A world [`Pose`] is the pose of the
//!   body frame. x_body = R_fb · (x_file − c_file), R_fb = [`RigidShape::file_to_body`].
//!
//! Queries rotate points into the SH frame; the coefficients are never rotated.

use super::DemError;
use super::nodes::{Cell, LevelBounds, NodeSet, RadialMap, surface_batch};
use super::pose::Pose;
use crate::math::{ByDegreeEvaluator, PointEvaluator, ShCoeffs};
use crate::shape::certify::{CertifyOptions, RatioPair, certify_ratios};
use crate::shape::hierarchy::{hierarchy, validate_levels};
use crate::shape::mass_properties::mass_moments;
use crate::shape::truncations::degree_sup_bounds;
use crate::shape::{Particle, SurfaceGeometry};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use std::sync::Arc;

/// Node density of the finest level (points on the equator, N_p of Eq. 7) used when none is
/// given: the smallest tested density whose force error is ≤ 1 % (`docs/contact.md`).
pub const DEFAULT_DENSITY: usize = 48;

/// Options of [`RigidShape::plan`].
#[derive(Debug, Clone)]
pub struct RigidShapeOptions {
    /// Hierarchy degrees (strictly increasing, ending at or below N; N is appended). `None`:
    /// [`default_levels`].
    pub levels: Option<Vec<usize>>,
    /// N_p of the finest level (the asperities).
    pub density: usize,
    /// N_p of the coarser levels (one per level below N); `None`: 2K + 8 for degree K.
    pub level_density: Option<Vec<usize>>,
    /// Add the NINT extra points (Sec. 3.3).
    pub nint: bool,
    /// Uniform scale applied to the particle (about its SH origin) before planning.
    pub size_scale: f64,
    /// Options of the certified bounds (hierarchy and radii).
    pub certify: CertifyOptions,
    /// Plan the levels' radial maps and node sets for contact (the default). `false`: at
    /// their coarsest (a 4 × 8-bin map, 4 nodes on the equator, no NINT points), and contact
    /// queries refuse the shape ([`crate::dem::query::contact_pair_with`] returns an error) —
    /// for a shape used for its mass, frames, radii, evaluation and display while another
    /// degree carries its contact (a scene's fidelity rules): every other quantity is the
    /// same, bit for bit.
    pub contact_tables: bool,
}

impl Default for RigidShapeOptions {
    fn default() -> Self {
        RigidShapeOptions {
            levels: None,
            density: DEFAULT_DENSITY,
            level_density: None,
            nint: true,
            size_scale: 1.0,
            certify: CertifyOptions::default(),
            contact_tables: true,
        }
    }
}

/// Default hierarchy for degree N: [0, N] up to N = 4, else [0, max(2, 2N/5), N] (0, 8, 20 at
/// N = 20 as in the paper's Sec. 4).
pub fn default_levels(n: usize) -> Vec<usize> {
    if n <= 4 {
        if n == 0 { vec![0] } else { vec![0, n] }
    } else {
        vec![0, (2 * n / 5).max(2), n]
    }
}

/// One level S_K r_SH(K) of the hierarchy, with its evaluator and bounds.
#[derive(Debug, Clone)]
pub struct Level {
    /// Degree K of the level.
    pub degree: usize,
    /// S_K (1 for the top level).
    pub scale: f64,
    /// Evaluator of S_K r_SH(K).
    pub evaluator: PointEvaluator,
    /// Σ_n n ‖r_n‖∞ (scaled): a bound of |∇_S r| (Bernstein).
    pub lipschitz: f64,
    /// Bounds for the cell balls of the level's nodes.
    pub bounds: LevelBounds,
    /// Certified max of S_K r_SH(K) over the sphere.
    pub max_radius: f64,
    /// Certified range of the level's r over direction bins and its maxima over caps.
    pub map: RadialMap,
    /// Surface nodes of the level.
    pub nodes: NodeSet,
}

/// θ bins of each level's [`RadialMap`] (2× as many φ bins) and samples per bin side.
const MAP_BINS: usize = 64;
const MAP_SUB: usize = 4;
/// The same without contact tables ([`RigidShapeOptions::contact_tables`]), and its nodes.
const COARSE_MAP_BINS: usize = 4;
const COARSE_MAP_SUB: usize = 1;
const COARSE_DENSITY: usize = 4;

/// A particle planned for contact; share it with `Arc`.
#[derive(Debug, Clone)]
pub struct RigidShape {
    degree: usize,
    coeffs: ShCoeffs,
    volume: f64,
    principal: Vector3<f64>,
    file_to_body: UnitQuaternion<f64>,
    file_to_body_m: Matrix3<f64>,
    centroid_file: Vector3<f64>,
    origin_body: Vector3<f64>,
    r_max: f64,
    r_min: f64,
    mean_radius: f64,
    levels: Vec<Level>,
    geometry: SurfaceGeometry,
    contact_tables: bool,
}

fn sup_sums(c: &ShCoeffs) -> (f64, f64) {
    let sup = degree_sup_bounds(c);
    let l: f64 = sup.iter().enumerate().map(|(n, s)| n as f64 * s).sum();
    let s2: f64 = sup
        .iter()
        .enumerate()
        .map(|(n, s)| (n * n) as f64 * s)
        .sum();
    (l, s2)
}

impl RigidShape {
    /// Plans `particle`: measures, body frame, hierarchy, certified radii, nodes.
    pub fn plan(
        particle: &Particle,
        opts: &RigidShapeOptions,
    ) -> Result<Arc<RigidShape>, DemError> {
        if !(opts.size_scale.is_finite() && opts.size_scale > 0.0) {
            return Err(DemError::InvalidParameter(format!(
                "size scale must be positive and finite, got {}",
                opts.size_scale
            )));
        }
        if opts.density < 4 {
            return Err(DemError::InvalidParameter(format!(
                "node density (points on the equator) must be at least 4, got {}",
                opts.density
            )));
        }
        let p = if opts.size_scale == 1.0 {
            particle.clone()
        } else {
            let o = particle.centre();
            // about the SH origin: the coefficients scale, the origin stays
            Particle::new(particle.coeffs().scaled(opts.size_scale), o)?
        };
        let n = p.degree();
        let c = p.coeffs().clone();
        let levels = validate_levels(opts.levels.as_deref().unwrap_or(&default_levels(n)), n)?;
        // volume, centroid, inertia on the exact grid of measure (which then refines the area
        // and ∫H dA, unused here: same quantities within 1e-14, unit test in mass_properties)
        let m = mass_moments(&c)?;
        // Eq. 5–6, and r_N > 0 certified (the denominators of the ratios below)
        let h = hierarchy(&p, &levels, &opts.certify)?;
        // body frame: principal axes (rows), made right-handed
        let ax = m.principal_axes;
        let mut rows = [
            Vector3::from(ax[0]),
            Vector3::from(ax[1]),
            Vector3::from(ax[2]),
        ];
        if rows[0].cross(&rows[1]).dot(&rows[2]) < 0.0 {
            rows[2] = -rows[2];
        }
        let mm = Matrix3::from_rows(&[
            rows[0].transpose(),
            rows[1].transpose(),
            rows[2].transpose(),
        ]);
        let rot = Rotation3::from_matrix(&mm);
        let file_to_body = UnitQuaternion::from_rotation_matrix(&rot);
        let file_to_body_m = *file_to_body.to_rotation_matrix().matrix();
        let o = Vector3::from(p.centre());
        let cen = Vector3::from(m.centroid_offset) + o;
        let origin_body = file_to_body_m * (o - cen);
        // certified radii of r_N and the lower factors r_N ≥ r_K / M_K
        let r0 = c.mean();
        let mut pairs: Vec<RatioPair> = levels[..levels.len() - 1]
            .iter()
            .map(|&k| RatioPair { num: k, den: n })
            .collect();
        let (r_max, r_min, lower_m) = if n == 0 {
            (r0, r0, vec![])
        } else {
            let nk = pairs.len();
            pairs.push(RatioPair { num: n, den: 0 });
            // max r_0/r_N is the lowest level's M_K when that level is 0 (the same item:
            // certified once, the same number)
            let inv = RatioPair { num: 0, den: n };
            let i_min = pairs.iter().position(|&p| p == inv).unwrap_or_else(|| {
                pairs.push(inv);
                pairs.len() - 1
            });
            let ev = ByDegreeEvaluator::new(&c);
            let sup = degree_sup_bounds(&c);
            let res = certify_ratios(&ev, &sup, &pairs, &opts.certify)?;
            (
                r0 * res[nk].upper,
                r0 / res[i_min].upper,
                res[..nk].iter().map(|r| r.upper).collect::<Vec<_>>(),
            )
        };
        let mut out_levels = Vec::with_capacity(levels.len());
        for (j, hl) in h.levels.iter().enumerate() {
            let top = j + 1 == h.levels.len();
            let lc = c
                .truncated(hl.degree)
                .map_err(crate::shape::ShapeError::from)?
                .scaled(hl.scale);
            let ev = PointEvaluator::new(&lc);
            let (lip, second) = sup_sums(&lc);
            let lower_factor = if top {
                1.0
            } else {
                1.0 / (hl.scale * lower_m[j])
            };
            let bounds = LevelBounds {
                second,
                lower_factor,
            };
            let np = if top {
                opts.density
            } else {
                match &opts.level_density {
                    Some(v) => *v.get(j).ok_or_else(|| {
                        DemError::InvalidParameter(format!(
                            "{} level densities given for {} coarse levels",
                            v.len(),
                            levels.len() - 1
                        ))
                    })?,
                    None => 2 * hl.degree + 8,
                }
            };
            // the level's own certified maximum: S_K·max r_K ≤ S_K·(r_N max)·… ; use S_K r_K ≥ r_N
            // bounded by its mean plus the Bernstein sup of the rest
            let max_radius = if top {
                r_max
            } else {
                lc.mean() + degree_sup_bounds(&lc).iter().skip(1).sum::<f64>()
            };
            let (bins, sub, np, nint) = if opts.contact_tables {
                (MAP_BINS, MAP_SUB, np, opts.nint)
            } else {
                (COARSE_MAP_BINS, COARSE_MAP_SUB, COARSE_DENSITY, false)
            };
            let map = RadialMap::build(&ev, second, bins, sub);
            let max_radius = max_radius.min(map.max());
            let nodes = NodeSet::build(&ev, lc.mean(), np, bounds, nint, Some(&map));
            out_levels.push(Level {
                degree: hl.degree,
                scale: hl.scale,
                evaluator: ev,
                lipschitz: lip,
                bounds,
                max_radius,
                map,
                nodes,
            });
        }
        let geometry = SurfaceGeometry::new(&c)?;
        Ok(Arc::new(RigidShape {
            degree: n,
            coeffs: c,
            volume: m.volume,
            principal: Vector3::from(m.principal_moments),
            file_to_body,
            file_to_body_m,
            centroid_file: cen,
            origin_body,
            r_max,
            r_min,
            mean_radius: r0,
            levels: out_levels,
            geometry,
            contact_tables: opts.contact_tables,
        }))
    }

    /// Whether the levels carry contact tables ([`RigidShapeOptions::contact_tables`]).
    pub fn has_contact_tables(&self) -> bool {
        self.contact_tables
    }

    /// Degree N of the shape.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// Coefficients of the degree-N shape (SH frame).
    pub fn coeffs(&self) -> &ShCoeffs {
        &self.coeffs
    }

    /// Volume of the degree-N shape.
    pub fn volume(&self) -> f64 {
        self.volume
    }

    /// Principal moments of inertia for density 1, ascending (body axes).
    pub fn principal_inertia_unit_density(&self) -> Vector3<f64> {
        self.principal
    }

    /// Mass for a density (mass per volume).
    pub fn mass(&self, density: f64) -> f64 {
        density * self.volume
    }

    /// Principal moments for `density`.
    pub fn principal_inertia(&self, density: f64) -> Vector3<f64> {
        self.principal * density
    }

    /// Rotation file axes → body axes.
    pub fn file_to_body(&self) -> UnitQuaternion<f64> {
        self.file_to_body
    }

    /// Centroid in the file's coordinates (SH origin + offset).
    pub fn centroid_file(&self) -> Vector3<f64> {
        self.centroid_file
    }

    /// SH origin in the body frame.
    pub fn sh_origin_body(&self) -> Vector3<f64> {
        self.origin_body
    }

    /// Certified bound of max r_N about the SH origin.
    pub fn max_radius_about_origin(&self) -> f64 {
        self.r_max
    }

    /// Certified bound of min r_N about the SH origin.
    pub fn min_radius_about_origin(&self) -> f64 {
        self.r_min
    }

    /// Mean radius r̄ = a_00 Y_00.
    pub fn mean_radius(&self) -> f64 {
        self.mean_radius
    }

    /// Certified radius about the centroid of a ball containing the particle.
    pub fn outer_radius(&self) -> f64 {
        self.origin_body.norm() + self.r_max
    }

    /// Certified radius about the centroid of a ball inside the particle (0 if the centroid is
    /// closer to the surface than the SH origin's inner ball allows to prove).
    pub fn inner_radius(&self) -> f64 {
        (self.r_min - self.origin_body.norm()).max(0.0)
    }

    /// The levels of the hierarchy, coarsest first; the last is degree N.
    pub fn levels(&self) -> &[Level] {
        &self.levels
    }

    /// Nodes of level `j` (the last level's nodes are the asperities).
    pub fn nodes(&self, j: usize) -> Option<&NodeSet> {
        self.levels.get(j).map(|l| &l.nodes)
    }

    /// The finest level (degree N): its nodes are the asperities.
    pub fn top(&self) -> &Level {
        self.levels.last().expect("a shape has at least one level")
    }

    /// Local geometry (curvatures) of the degree-N surface.
    pub fn geometry(&self) -> &SurfaceGeometry {
        &self.geometry
    }

    /// Body-frame rotation of the SH frame: SH-frame vector → body-frame vector.
    pub fn sh_to_body(&self) -> &Matrix3<f64> {
        &self.file_to_body_m
    }

    /// World pose of the SH frame for a body pose: (origin in world, rotation SH → world).
    pub fn sh_frame(&self, body: &Pose) -> (Vector3<f64>, Matrix3<f64>) {
        let r = *body.rotation.to_rotation_matrix().matrix();
        (
            body.position + r * self.origin_body,
            r * self.file_to_body_m,
        )
    }

    /// Body pose from a file pose (world position of the SH origin, rotation file axes →
    /// world).
    pub fn pose_from_file_pose(&self, file_pose: &Pose) -> Pose {
        let rot = file_pose.rotation * self.file_to_body.inverse();
        Pose {
            position: file_pose.position - rot * self.origin_body,
            rotation: rot,
        }
    }

    /// Inverse of [`Self::pose_from_file_pose`].
    pub fn file_pose_from_pose(&self, pose: &Pose) -> Pose {
        Pose {
            position: pose.position + pose.rotation * self.origin_body,
            rotation: pose.rotation * self.file_to_body,
        }
    }

    /// r_N along body-frame direction `dir` (from the SH origin, body axes).
    pub fn radius_in_body(&self, dir: &Vector3<f64>) -> f64 {
        let v = self.file_to_body_m.transpose() * dir;
        self.top().evaluator.eval_dir([v.x, v.y, v.z])
    }

    /// Surface points (relative to the centroid) and outward unit normals of the degree-N
    /// surface, body frame, at body-frame directions from the SH origin. Allocates nothing.
    pub fn surface_in_body(
        &self,
        dirs: &[Vector3<f64>],
        points: &mut [Vector3<f64>],
        normals: &mut [Vector3<f64>],
    ) {
        assert!(dirs.len() == points.len() && dirs.len() == normals.len());
        let mt = self.file_to_body_m.transpose();
        let ev = &self.top().evaluator;
        surface_batch(
            ev,
            dirs.len(),
            |i| (mt * dirs[i]).into(),
            |i, _, x, nrm, _| {
                points[i] = self.origin_body + self.file_to_body_m * Vector3::from(x);
                normals[i] = self.file_to_body_m * Vector3::from(nrm);
            },
        );
    }

    /// Whether a body-frame point is inside (or on) the degree-N surface.
    pub fn contains_body(&self, x: &Vector3<f64>) -> bool {
        let v = self.file_to_body_m.transpose() * (x - self.origin_body);
        let d = v.norm();
        d == 0.0 || d <= self.top().evaluator.eval_dir([v.x, v.y, v.z])
    }

    /// Every node cell of the finest level (for brute-force references).
    pub fn top_cells(&self) -> impl Iterator<Item = Cell> + '_ {
        self.top().nodes.nodes.iter().map(|n| n.cell)
    }
}
