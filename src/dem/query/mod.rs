//! Pair geometry and forces: [`contact_pair`].
//!
//! Detection goes down the hierarchy in stages. Stage 0: the certified bounding spheres about
//! the SH origins. Then, for each level (both roles: nodes of A against B's analytic level
//! and nodes of B against A's), every candidate node is tested with a ball that certainly
//! contains the degree-N surface over its cell ([`super::nodes::cell_ball`]) against a
//! certified bound of the other's level over the cone the ball subtends: a node whose ball is
//! proven outside is dropped — for its whole cell, not only its centre. The survivors' cells
//! select the candidate nodes of the next finer level. At the top level (degree N) a node
//! whose surface point is inside the other body is an asperity; a node that is neither inside
//! nor proven outside has its cell split (up to `max_refine` times) until every part is
//! either proven outside or yields an asperity. Asperities are clustered into patches; each
//! patch's deepest points (both roles) are the best of several refined local maxima (a scan
//! at the degree's resolution plus the asperities), the contacts are the groups of maxima
//! joined by positive depth, and the law is applied at their deepest points. A tracking
//! window follows those maxima between detections. See `docs/contact.md`.

pub mod asperity_pairs;
mod deepest;
mod detect;
mod pair;
mod patch;
mod penetration;
mod track;
mod types;
mod volume;
/// Particle–wall contact: plane and cylinder walls on the same contact laws as pairs.
pub mod wall;

use super::DemError;
use super::law::{ContactModel, PatchGeometry, TangentialSpring};
use super::nodes::{Cell, Node, RadialMap, make_nodes, surface_batch};
use super::pose::Pose;
use super::rigid_shape::{Level, RigidShape};
use crate::math::PointEvaluator;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use deepest::*;
use detect::*;
pub use pair::*;
use patch::*;
pub(crate) use penetration::*;
pub use track::*;
pub use types::*;

#[cfg(test)]
mod tests;
