//! Shapes for the DEM tests: real grains from `../shared/data/sh/nist` and their plans.
use nalgebra::{UnitQuaternion, Vector3};
use shtool::dem::law::ContactModel;
use shtool::dem::query::{
    BodyState, ContactScratch, DetectOptions, PairCache, PairResult, contact_pair_with,
};
use shtool::dem::{Pose, RigidShape, RigidShapeOptions};
use shtool::shape::Particle;
use std::path::PathBuf;
use std::sync::Arc;

/// Grain `i` of the NIST `family` truncated to `degree`; panics naming the file when the
/// shared data is missing or unreadable.
pub fn nist(family: &str, i: usize, degree: usize) -> Particle {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist");
    shtool::dem::reference::nist_particle(&root, family, i, degree)
        .unwrap_or_else(|e| panic!("{e}"))
}

/// `p` planned with the default options.
pub fn plan(p: &Particle) -> Arc<RigidShape> {
    RigidShape::plan(p, &RigidShapeOptions::default()).unwrap()
}

/// −∂U/∂x_B and −∂U/∂θ_B by central differences of `energy` over B's pose `pb`: steps `h`
/// (m) along each world axis and `ha` (rad) of rotation about each world axis through B's
/// origin. With U the contact's energy these are the force and torque on B a potential gives.
pub fn minus_gradient(
    pb: &Pose,
    h: f64,
    ha: f64,
    mut energy: impl FnMut(&Pose) -> f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let mut fd_f = Vector3::zeros();
    let mut fd_t = Vector3::zeros();
    for k in 0..3 {
        let mut ek = Vector3::zeros();
        ek[k] = 1.0;
        let shifted = |t: f64| Pose::new(pb.position + ek * t, pb.rotation);
        fd_f[k] = -(energy(&shifted(h)) - energy(&shifted(-h))) / (2.0 * h);
        let turned = |t: f64| Pose::new(pb.position, UnitQuaternion::new(ek * t) * pb.rotation);
        fd_t[k] = -(energy(&turned(ha)) - energy(&turned(-ha))) / (2.0 * ha);
    }
    (fd_f, fd_t)
}

/// One `contact_pair_with` of `a` at pose `pa` and `b` at `pb`, both at rest, dt 0, advancing
/// `cache`, with the detection options `opts`.
pub fn pair_at(
    a: &RigidShape,
    pa: &Pose,
    b: &RigidShape,
    pb: &Pose,
    model: &ContactModel,
    cache: &mut PairCache,
    opts: &DetectOptions,
) -> PairResult {
    let st = |pose: &Pose| BodyState {
        pose: *pose,
        ..Default::default()
    };
    contact_pair_with(
        a,
        &st(pa),
        b,
        &st(pb),
        model,
        0.0,
        cache,
        &mut ContactScratch::default(),
        opts,
    )
    .unwrap()
}
