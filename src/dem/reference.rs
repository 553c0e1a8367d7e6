//! Independent references for the contact tests and examples: overlap by dense sampling of
//! both surfaces (no hierarchy, no certified bounds, no nodes), the touching distance along a
//! line by bisection on it, and the overlap volume by quasi-Monte-Carlo.

use super::pose::Pose;
use super::rigid_shape::RigidShape;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::RngExt;

/// A bumpy star-shaped test surface of degree `degree`: the unit sphere plus every
/// coefficient (n ≥ 1) set to a deterministic pseudo-random value in ±0.3/n² (the internal
/// convention of `ShCoeffs`: real, orthonormal, no Condon–Shortley phase), the same in every test.
pub fn bumpy_sphere(degree: usize) -> crate::math::ShCoeffs {
    let mut c = crate::math::ShCoeffs::sphere(1.0, degree);
    let mut x = 0.37f64;
    for n in 1..=degree {
        for m in -(n as i64)..=(n as i64) {
            x = (x * 997.0 + 0.123).fract();
            c.set(n, m, (x - 0.5) * 0.6 / (n * n) as f64)
                .expect("n, m within the degree");
        }
    }
    c
}

/// A random rotation: the normalised quaternion of four uniform numbers in [−½, ½) (w first).
/// Four draws per call, so a seeded generator gives the same poses in every tool.
pub fn random_rotation<R: rand::Rng + ?Sized>(rng: &mut R) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        rng.random::<f64>() - 0.5,
        rng.random::<f64>() - 0.5,
        rng.random::<f64>() - 0.5,
        rng.random::<f64>() - 0.5,
    ))
}

/// A random unit vector, uniform on the sphere (rejection from the cube [−½, ½)³, keeping
/// lengths in (0.05, 0.5)).
pub fn random_unit<R: rand::Rng + ?Sized>(rng: &mut R) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
        );
        let n = v.norm();
        if n > 0.05 && n < 0.5 {
            return v / n;
        }
    }
}

/// Points of the degree-N surface (SH frame) on an equal-angle grid of `nt` × 2`nt`.
pub fn dense_surface(shape: &RigidShape, nt: usize) -> Vec<Vector3<f64>> {
    let np = 2 * nt;
    let mut dirs = Vec::with_capacity(nt * np);
    for i in 0..nt {
        let t = std::f64::consts::PI * (i as f64 + 0.5) / nt as f64;
        for j in 0..np {
            let p = std::f64::consts::TAU * j as f64 / np as f64;
            dirs.push([t.sin() * p.cos(), t.sin() * p.sin(), t.cos()]);
        }
    }
    let mut r = vec![0.0; dirs.len()];
    shape.top().evaluator.eval_dirs(&dirs, &mut r);
    dirs.iter()
        .zip(&r)
        .map(|(d, r)| Vector3::new(d[0], d[1], d[2]) * *r)
        .collect()
}

/// Whether any of `pts_a` (A's SH frame) is inside B, A and B at the given SH-frame poses
/// (origin, SH → world).
fn any_inside(
    pts: &[Vector3<f64>],
    fa: &(Vector3<f64>, Matrix3<f64>),
    b: &RigidShape,
    fb: &(Vector3<f64>, Matrix3<f64>),
    buf: &mut Vec<[f64; 3]>,
    rbuf: &mut Vec<f64>,
) -> bool {
    let m = fb.1.transpose() * fa.1;
    let s = fb.1.transpose() * (fa.0 - fb.0);
    buf.clear();
    buf.extend(pts.iter().map(|p| {
        let q = m * p + s;
        [q.x, q.y, q.z]
    }));
    rbuf.resize(buf.len(), 0.0);
    b.top().evaluator.eval_dirs(buf, rbuf);
    buf.iter()
        .zip(rbuf.iter())
        .any(|(q, r)| (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt() < *r)
}

/// Overlap of A and B at body poses by dense sampling (`pts_*` from [`dense_surface`]).
pub fn dense_overlap(
    a: &RigidShape,
    pts_a: &[Vector3<f64>],
    pa: &Pose,
    b: &RigidShape,
    pts_b: &[Vector3<f64>],
    pb: &Pose,
) -> bool {
    let fa = a.sh_frame(pa);
    let fb = b.sh_frame(pb);
    let (mut buf, mut rbuf) = (Vec::new(), Vec::new());
    any_inside(pts_a, &fa, b, &fb, &mut buf, &mut rbuf)
        || any_inside(pts_b, &fb, a, &fa, &mut buf, &mut rbuf)
}

/// A random touching configuration: A at the origin with a [`random_rotation`], B with another
/// and the direction e a [`random_unit`] (drawn in that order), and the distance s along e at
/// which they touch ([`touching_distance`] to `tol`). B at s·e (s scaled below 1) overlaps A.
/// None when they do not overlap along e from the origin.
pub fn random_touching<R: rand::Rng + ?Sized>(
    a: &RigidShape,
    pts_a: &[Vector3<f64>],
    b: &RigidShape,
    pts_b: &[Vector3<f64>],
    rng: &mut R,
    tol: f64,
) -> Option<(Pose, UnitQuaternion<f64>, Vector3<f64>, f64)> {
    let pa = Pose::new(Vector3::zeros(), random_rotation(rng));
    let rb = random_rotation(rng);
    let e = random_unit(rng);
    let s = touching_distance(a, pts_a, &pa, b, pts_b, rb, e, tol)?;
    Some((pa, rb, e, s))
}

/// Largest s with A at `pa` and B at `pb` shifted by s·`dir` in overlap (by [`dense_overlap`]),
/// bisected to relative `tol` between 0 and the bounding spheres' reach; B starts at
/// pb.position + s·dir. None if they do not overlap at s = 0.
#[allow(clippy::too_many_arguments)]
pub fn touching_distance(
    a: &RigidShape,
    pts_a: &[Vector3<f64>],
    pa: &Pose,
    b: &RigidShape,
    pts_b: &[Vector3<f64>],
    rot_b: nalgebra::UnitQuaternion<f64>,
    dir: Vector3<f64>,
    tol: f64,
) -> Option<f64> {
    let at = |s: f64| Pose::new(pa.position + dir * s, rot_b);
    if !dense_overlap(a, pts_a, pa, b, pts_b, &at(0.0)) {
        return None;
    }
    let (mut lo, mut hi) = (0.0, 2.0 * (a.outer_radius() + b.outer_radius()));
    while hi - lo > tol * hi {
        let mid = 0.5 * (lo + hi);
        if dense_overlap(a, pts_a, pa, b, pts_b, &at(mid)) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// Radical-inverse (Halton) coordinate of index i in base b.
fn halton(mut i: u64, b: u64) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while i > 0 {
        f /= b as f64;
        r += f * (i % b) as f64;
        i /= b;
    }
    r
}

/// Overlap volume by quasi-Monte-Carlo (Halton 2, 3, 5) over the box [lo, hi] (world), with the
/// inside test of both shapes; returns (volume, points inside both).
pub fn qmc_overlap_volume(
    a: &RigidShape,
    pa: &Pose,
    b: &RigidShape,
    pb: &Pose,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    n: u64,
) -> (f64, u64) {
    let ext = hi - lo;
    let mut inside = 0u64;
    for i in 1..=n {
        let x = lo
            + Vector3::new(
                ext.x * halton(i, 2),
                ext.y * halton(i, 3),
                ext.z * halton(i, 5),
            );
        if a.contains_body(&pa.inverse_transform_point(&x))
            && b.contains_body(&pb.inverse_transform_point(&x))
        {
            inside += 1;
        }
    }
    (ext.x * ext.y * ext.z * inside as f64 / n as f64, inside)
}

/// A real particle of the NIST set, `<root>/<family>/<family>-anm-<index:05>.dat`, read up to
/// `degree` (tests, benches and examples pass `../shared/data/sh/nist` beside the repo).
/// The error names the path.
pub fn nist_particle(
    root: &std::path::Path,
    family: &str,
    index: usize,
    degree: usize,
) -> Result<crate::shape::Particle, String> {
    let p = root
        .join(family)
        .join(format!("{family}-anm-{index:05}.dat"));
    let f = crate::io::CoeffFile::read(
        &p,
        crate::io::ReadOptions {
            max_degree: Some(degree),
            ..Default::default()
        },
    )
    .map_err(|e| format!("real data missing or unreadable: {}: {e}", p.display()))?;
    crate::shape::Particle::from_file(&f).map_err(|e| format!("{}: {e}", p.display()))
}
