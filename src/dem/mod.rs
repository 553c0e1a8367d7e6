//! Discrete-element contact between spherical-harmonic particles (the paper's Sec. 3–4).
//!
//! * [`pose`]: rigid poses (body frame → world).
//! * [`rigid_shape`]: a particle planned once for contact ([`RigidShape`]): body frame at the
//!   degree-N centroid with principal axes, mass properties, the certified levels S_K of
//!   Eq. 5–6 with one evaluator each, certified outer and inner radii, surface nodes.
//! * [`nodes`]: the surface nodes of Sec. 3.3 (Eq. 7, the NINT rule and Eq. 8).
//! * [`query`]: hierarchical, certified pair detection, patches, overlap volume, forces
//!   ([`contact_pair`]).
//! * [`law`]: contact laws behind one trait (Hooke, Hertz, Feng's volume law, Lennard-Jones),
//!   damping, Cundall–Strack friction, the critical time step.
//!
//! Design, guarantees and measurements: `docs/contact.md`.

pub mod law;
pub mod nodes;
pub mod pipeline;
pub mod pose;
pub mod query;
pub mod reference;
pub mod rigid_shape;

pub use law::{ContactModel, NormalLaw};
pub use pose::Pose;
pub use query::{BodyState, ContactScratch, PairCache, PairResult, PatchResult, contact_pair};
pub use rigid_shape::{RigidShape, RigidShapeOptions};

use crate::shape::ShapeError;

/// Errors of the DEM layer.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum DemError {
    /// A parameter is out of range (negative stiffness, zero quaternion, …).
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// A body state or pose is not finite.
    #[error("non-finite state: {0}")]
    NonFinite(String),
    /// The shape cannot be planned (not star-shaped, bound not certifiable, bad levels).
    #[error(transparent)]
    Shape(#[from] ShapeError),
}
