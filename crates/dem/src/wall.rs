//! Infinite plane walls.

use glam::DVec3;

use crate::error::{finite_vec, DemError};
use crate::material::MaterialId;

/// A plane wall: particles live on the side its normal points to.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaneWall {
    /// A point on the plane (m).
    pub point: DVec3,
    /// Unit normal, pointing into the space where particles are.
    pub normal: DVec3,
    /// Velocity of the wall's translation (m/s); the point moves with it each step.
    pub velocity: DVec3,
    /// Material id in the world's table.
    pub material: MaterialId,
}

impl PlaneWall {
    /// A fixed wall through `point` with normal `normal` (normalised here).
    pub fn new(point: DVec3, normal: DVec3, material: MaterialId) -> Result<Self, DemError> {
        finite_vec("wall point", point)?;
        finite_vec("wall normal", normal)?;
        let len = normal.length();
        if len.is_nan() || len <= 1e-12 {
            return Err(DemError::InvalidParameter {
                what: "length of the wall normal".into(),
                value: len,
                valid: "must be > 0 (the normal's direction sets the wall)",
            });
        }
        Ok(Self {
            point,
            normal: normal / len,
            velocity: DVec3::ZERO,
            material,
        })
    }

    /// Signed distance (m) from the plane to `x`, positive on the particles' side.
    #[inline]
    pub fn distance(&self, x: DVec3) -> f64 {
        (x - self.point).dot(self.normal)
    }
}
