//! Shapes for the DEM tests: real grains from `../shared/data/sh/nist` and their plans.
use shtool::dem::{RigidShape, RigidShapeOptions};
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
