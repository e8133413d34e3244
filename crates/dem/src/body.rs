//! Rigid bodies bounded by triangle meshes: kinematic (moved as prescribed) or free in
//! six degrees of freedom.

use std::sync::Arc;

use glam::{DMat3, DQuat, DVec3};

use crate::error::{finite_vec, positive, DemError};
use crate::material::MaterialId;
use crate::mesh::MeshShape;

/// How a body moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum BodyMotion {
    /// Moves with its set velocity and angular velocity, whatever pushes on it; the
    /// contact wrench is still measured (a board driven by an outer run loop, a plate
    /// withdrawn at a set speed).
    Kinematic,
    /// Integrated from gravity and the contact wrench.
    Free,
}

/// A rigid body: a mesh, a pose, a velocity and (when free) mass properties.
#[derive(Clone, Debug)]
pub struct RigidBody {
    /// The surface, in the body frame.
    pub shape: Arc<MeshShape>,
    /// Material id in the world's table.
    pub material: MaterialId,
    /// Kinematic or free.
    pub motion: BodyMotion,
    /// Mass (kg); used when free.
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com_local: DVec3,
    /// Inertia tensor about the centre of mass, body axes (kg·m²).
    pub inertia_local: DMat3,
    /// World position of the body frame's origin (m).
    pub position: DVec3,
    /// Orientation: body frame to world.
    pub orientation: DQuat,
    /// Velocity of the centre of mass (m/s).
    pub velocity: DVec3,
    /// Angular velocity, world axes (rad/s).
    pub angular_velocity: DVec3,
    /// Contact force of the last step (N).
    pub contact_force: DVec3,
    /// Contact torque of the last step about the centre of mass (N·m).
    pub contact_torque: DVec3,
}

impl RigidBody {
    /// A kinematic body at `position` with `orientation`, at rest.
    pub fn kinematic(
        shape: Arc<MeshShape>,
        material: MaterialId,
        position: DVec3,
        orientation: DQuat,
    ) -> Self {
        Self {
            shape,
            material,
            motion: BodyMotion::Kinematic,
            mass: 1.0,
            com_local: DVec3::ZERO,
            inertia_local: DMat3::IDENTITY,
            position,
            orientation: orientation.normalize(),
            velocity: DVec3::ZERO,
            angular_velocity: DVec3::ZERO,
            contact_force: DVec3::ZERO,
            contact_torque: DVec3::ZERO,
        }
    }

    /// A free body with the given mass properties (mass in kg, centre of mass in the body
    /// frame in m, inertia about it in body axes in kg·m²).
    pub fn free(
        shape: Arc<MeshShape>,
        material: MaterialId,
        mass: f64,
        com_local: DVec3,
        inertia_local: DMat3,
        position: DVec3,
        orientation: DQuat,
    ) -> Result<Self, DemError> {
        positive("body mass (kg)", mass)?;
        finite_vec("body centre of mass", com_local)?;
        let inv = inertia_local.inverse();
        if !inertia_local.is_finite() || !inv.is_finite() || inertia_local.determinant() <= 0.0 {
            return Err(DemError::InvalidParameter {
                what: "determinant of the body inertia tensor (kg^3 m^6)".into(),
                value: inertia_local.determinant(),
                valid: "the tensor must be finite, symmetric and positive definite",
            });
        }
        Ok(Self {
            motion: BodyMotion::Free,
            mass,
            com_local,
            inertia_local,
            ..Self::kinematic(shape, material, position, orientation)
        })
    }

    /// World position of the centre of mass (m).
    pub fn com(&self) -> DVec3 {
        self.position + self.orientation * self.com_local
    }

    /// Velocity of the body's material point at world position `x` (m/s).
    #[inline]
    pub fn velocity_at(&self, x: DVec3) -> DVec3 {
        self.velocity + self.angular_velocity.cross(x - self.com())
    }

    /// World point from a body-frame point.
    #[inline]
    pub fn to_world(&self, p: DVec3) -> DVec3 {
        self.position + self.orientation * p
    }

    /// Body-frame point from a world point.
    #[inline]
    pub fn to_local(&self, x: DVec3) -> DVec3 {
        self.orientation.inverse() * (x - self.position)
    }

    /// World-axis-aligned bounds of the mesh (m), from the local box's eight corners.
    pub fn world_aabb(&self) -> (DVec3, DVec3) {
        let (lo, hi) = self.shape.local_aabb();
        let mut wlo = DVec3::splat(f64::INFINITY);
        let mut whi = DVec3::splat(f64::NEG_INFINITY);
        for i in 0..8 {
            let c = DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            let w = self.to_world(c);
            wlo = wlo.min(w);
            whi = whi.max(w);
        }
        (wlo, whi)
    }

    /// Advances the pose by `dt` (s). A free body first takes the impulse of `gravity`
    /// (m/s²) and its contact wrench: linear momentum, then angular momentum in world
    /// axes, its angular velocity from the inertia at the current orientation, then the
    /// rotation (semi-implicit Euler, like the particles).
    pub fn advance(&mut self, gravity: DVec3, dt: f64) {
        let com = self.com();
        if self.motion == BodyMotion::Free {
            self.velocity += (gravity + self.contact_force / self.mass) * dt;
            let r = DMat3::from_quat(self.orientation);
            let inertia_world = r * self.inertia_local * r.transpose();
            let l = inertia_world * self.angular_velocity + self.contact_torque * dt;
            self.angular_velocity = inertia_world.inverse() * l;
        }
        let new_com = com + self.velocity * dt;
        let turn = DQuat::from_scaled_axis(self.angular_velocity * dt);
        self.orientation = (turn * self.orientation).normalize();
        self.position = new_com - self.orientation * self.com_local;
    }
}
