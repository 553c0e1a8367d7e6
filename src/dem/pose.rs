//! Rigid poses. A [`Pose`] maps body-frame coordinates to world coordinates:
//! x_world = position + rotation · x_body. Quaternions are w-first wherever they are written
//! as four numbers (files, CLI); internally nalgebra's `UnitQuaternion`.

use super::DemError;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Body frame → world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// World position of the body frame's origin (the centroid).
    pub position: Vector3<f64>,
    /// Rotation body axes → world axes.
    pub rotation: UnitQuaternion<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Pose::identity()
    }
}

impl Pose {
    /// The pose at the world origin with no rotation.
    pub fn identity() -> Self {
        Pose {
            position: Vector3::zeros(),
            rotation: UnitQuaternion::identity(),
        }
    }

    /// A pose from a position and a rotation.
    pub fn new(position: Vector3<f64>, rotation: UnitQuaternion<f64>) -> Self {
        Pose { position, rotation }
    }

    /// From 7 numbers x, y, z, qw, qx, qy, qz. The quaternion is normalised; a zero,
    /// non-finite or (relative to 1) tiny quaternion is an error.
    pub fn from_xyz_wxyz(v: &[f64]) -> Result<Self, DemError> {
        if v.len() != 7 {
            return Err(DemError::InvalidParameter(format!(
                "a pose is 7 numbers x,y,z,qw,qx,qy,qz; got {}",
                v.len()
            )));
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(DemError::NonFinite(format!(
                "pose component {} is {} (all 7 must be finite)",
                i + 1,
                v[i]
            )));
        }
        let q = Quaternion::new(v[3], v[4], v[5], v[6]);
        let n = q.norm();
        if n < 1e-12 {
            return Err(DemError::InvalidParameter(format!(
                "the quaternion ({}, {}, {}, {}) has norm {n:e}; give a non-zero unit quaternion, w first",
                v[3], v[4], v[5], v[6]
            )));
        }
        Ok(Pose {
            position: Vector3::new(v[0], v[1], v[2]),
            rotation: UnitQuaternion::from_quaternion(q),
        })
    }

    /// x, y, z, qw, qx, qy, qz.
    pub fn to_xyz_wxyz(&self) -> [f64; 7] {
        let q = self.rotation.quaternion();
        [
            self.position.x,
            self.position.y,
            self.position.z,
            q.w,
            q.i,
            q.j,
            q.k,
        ]
    }

    /// Body point → world.
    #[inline]
    pub fn transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.position + self.rotation * p
    }

    /// World point → body.
    #[inline]
    pub fn inverse_transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.inverse_transform_vector(&(p - self.position))
    }

    /// self ∘ other (apply `other` first).
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose {
            position: self.transform_point(&other.position),
            rotation: self.rotation * other.rotation,
        }
    }

    /// Whether position and quaternion are finite.
    pub fn is_finite(&self) -> bool {
        self.to_xyz_wxyz().iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_round_trip() {
        let p = Pose::from_xyz_wxyz(&[1.0, 2.0, 3.0, 2.0, 0.0, 0.0, 0.0]).unwrap();
        assert_eq!(p.to_xyz_wxyz(), [1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0]);
        assert!(Pose::from_xyz_wxyz(&[0.0; 6]).is_err());
        assert!(Pose::from_xyz_wxyz(&[0.0; 7]).is_err());
        assert!(Pose::from_xyz_wxyz(&[0., 0., 0., f64::NAN, 0., 0., 1.]).is_err());
        let q = Pose::from_xyz_wxyz(&[0.5, 0., 0., 0.3, 0.1, -0.7, 0.2]).unwrap();
        let x = Vector3::new(0.1, -0.4, 2.0);
        let back = q.inverse_transform_point(&q.transform_point(&x));
        assert!((back - x).norm() < 1e-14);
    }
}
