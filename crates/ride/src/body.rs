//! The board as a rigid body: mass properties, kinematic state, contact wrench.

use glam::{DMat3, DQuat, DVec3};

use crate::error::RideError;

/// Mass properties of the rigid board (board plus ballast), in the board frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBody {
    /// Total mass, kg.
    pub mass: f64,
    /// Centre of mass in the board frame, m.
    pub cog: DVec3,
    /// Inertia tensor about the centre of mass, board axes, kg m².
    pub inertia: DMat3,
    /// Inverse of `inertia`, kg⁻¹ m⁻² (cached).
    inertia_inv: DMat3,
}

impl RigidBody {
    /// Builds a rigid body, checking that the mass is positive and finite, the centre of
    /// mass finite, and the inertia tensor symmetric and positive definite.
    pub fn new(mass: f64, cog: DVec3, inertia: DMat3) -> Result<Self, RideError> {
        if !(mass.is_finite() && mass > 0.0) {
            return Err(RideError::InvalidBody(format!(
                "mass must be positive and finite, got {mass} kg"
            )));
        }
        if !cog.is_finite() {
            return Err(RideError::InvalidBody(format!(
                "centre of mass must be finite, got {cog} m"
            )));
        }
        let a = inertia.to_cols_array_2d();
        let scale = a.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
        if !a.iter().flatten().all(|v| v.is_finite()) || scale <= 0.0 {
            return Err(RideError::InvalidBody(format!(
                "inertia must be finite and non-zero, got {inertia}"
            )));
        }
        let asym = [(0, 1), (0, 2), (1, 2)]
            .iter()
            .map(|&(i, j)| (a[i][j] - a[j][i]).abs())
            .fold(0.0_f64, f64::max);
        if asym > 1e-9 * scale {
            return Err(RideError::InvalidBody(format!(
                "inertia must be symmetric, got {inertia}"
            )));
        }
        // Sylvester's criterion on the leading principal minors.
        let m1 = a[0][0];
        let m2 = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        let m3 = inertia.determinant();
        let s = scale;
        if !(m1 > 1e-12 * s && m2 > 1e-12 * s * s && m3 > 1e-12 * s * s * s) {
            return Err(RideError::InvalidBody(format!(
                "inertia must be positive definite, got {inertia}"
            )));
        }
        Ok(Self {
            mass,
            cog,
            inertia,
            inertia_inv: inertia.inverse(),
        })
    }

    /// Inverse of the inertia tensor about the centre of mass, board axes.
    pub fn inertia_inv(&self) -> DMat3 {
        self.inertia_inv
    }
}

/// A pose of the board: where its frame sits in the slope frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position of the board-frame origin (centre of the flat base) in the slope frame, m.
    pub origin: DVec3,
    /// Rotation taking board-frame vectors to slope-frame vectors.
    pub orientation: DQuat,
}

/// The board's kinematic state as handed to a snow model each step. Slope frame, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardState {
    /// Position of the board-frame origin (centre of the flat base), m.
    pub origin: DVec3,
    /// Rotation taking board-frame vectors to slope-frame vectors (unit quaternion).
    pub orientation: DQuat,
    /// Velocity of the centre of mass, m/s.
    pub velocity: DVec3,
    /// Angular velocity, slope frame, rad/s.
    pub angular_velocity: DVec3,
    /// Centre of mass in the board frame (constant during a run), m.
    pub cog_offset: DVec3,
}

impl BoardState {
    /// The board at rest in `pose` with its centre of mass at `cog_offset` (board frame).
    pub fn at_rest(pose: Pose, cog_offset: DVec3) -> Self {
        Self {
            origin: pose.origin,
            orientation: pose.orientation,
            velocity: DVec3::ZERO,
            angular_velocity: DVec3::ZERO,
            cog_offset,
        }
    }

    /// The pose part of the state.
    pub fn pose(&self) -> Pose {
        Pose {
            origin: self.origin,
            orientation: self.orientation,
        }
    }

    /// Position of the centre of mass in the slope frame, m.
    pub fn cog(&self) -> DVec3 {
        self.to_slope(self.cog_offset)
    }

    /// Maps a point given in the board frame to the slope frame, m.
    pub fn to_slope(&self, p_board: DVec3) -> DVec3 {
        self.origin + self.orientation * p_board
    }

    /// Velocity of the material point at `p_slope` (slope frame, m), m/s.
    pub fn point_velocity(&self, p_slope: DVec3) -> DVec3 {
        self.velocity + self.angular_velocity.cross(p_slope - self.cog())
    }

    /// Velocity of the board-frame origin (the board centre), m/s.
    pub fn origin_velocity(&self) -> DVec3 {
        self.point_velocity(self.origin)
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.origin.is_finite()
            && self.orientation.is_finite()
            && self.velocity.is_finite()
            && self.angular_velocity.is_finite()
    }
}

/// Contact force and moment exerted by the snow on the board, slope frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// Total contact force on the board, N.
    pub force: DVec3,
    /// Total contact moment on the board about its centre of mass, N m.
    pub moment: DVec3,
}
