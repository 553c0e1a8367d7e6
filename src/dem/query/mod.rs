//! Pair geometry and forces: [`contact_pair`].

use super::DemError;
use super::law::{ContactModel, TangentialSpring};
use super::pose::Pose;
use super::rigid_shape::RigidShape;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Kinematic state of a body: pose of its body frame, velocity of its centroid and angular
/// velocity (world).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct BodyState {
    pub pose: Pose,
    pub velocity: Vector3<f64>,
    pub angular_velocity: Vector3<f64>,
}

/// One patch carried between steps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CachedPatch {
    pub id: u64,
    /// Contact point in A's body frame.
    pub point_in_a: Vector3<f64>,
    /// Deepest directions (SH frames of A and of B) for the warm start.
    pub deepest_a: [f64; 3],
    pub deepest_b: [f64; 3],
    pub spring: TangentialSpring,
}

/// What a pair carries from step to step (serde: restart files).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PairCache {
    pub patches: Vec<CachedPatch>,
    /// Next patch id.
    pub next_id: u64,
    /// Deepest stage of the hierarchy reached last step (0: bounding spheres apart).
    pub last_stage: u32,
}

/// One contact patch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PatchResult {
    pub id: u64,
    /// World contact point (midway between the deepest points of both surfaces).
    pub point: Vector3<f64>,
    /// Unit normal from A into B.
    pub normal: Vector3<f64>,
    pub overlap_volume: f64,
    pub max_penetration: f64,
    pub normal_force: f64,
    pub tangential_force: Vector3<f64>,
    pub slip: f64,
    pub elastic_energy: f64,
    pub damping_dissipated: f64,
    pub friction_dissipated: f64,
    /// Asperities of A inside B and of B inside A.
    pub asperities: [u32; 2],
    /// Area of the overlapping surface (both roles, averaged).
    pub area: f64,
}

/// Result of [`contact_pair`].
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct PairResult {
    pub in_contact: bool,
    pub force_on_a: Vector3<f64>,
    pub force_on_b: Vector3<f64>,
    /// About A's centroid (its `Pose.position`).
    pub torque_on_a: Vector3<f64>,
    pub torque_on_b: Vector3<f64>,
    pub patches: Vec<PatchResult>,
    pub nodes_tested: u64,
    pub asperities_tested: u64,
    /// Cells left unresolved at the deepest refinement (a contact could hide there).
    pub unresolved_cells: u64,
    /// Non-fatal warnings (coincident poses, nested particles).
    pub warnings: Vec<String>,
}

/// Scratch buffers reused between calls (one per thread).
#[derive(Debug, Default)]
pub struct ContactScratch {}

/// Contact between two bodies.
#[allow(clippy::too_many_arguments)]
pub fn contact_pair(
    a: &RigidShape,
    state_a: &BodyState,
    b: &RigidShape,
    state_b: &BodyState,
    model: &ContactModel,
    dt: f64,
    cache: &mut PairCache,
    scratch: &mut ContactScratch,
) -> Result<PairResult, DemError> {
    let _ = (a, state_a, b, state_b, model, dt, cache, scratch);
    Err(DemError::InvalidParameter(
        "contact_pair: body not committed yet".into(),
    ))
}
