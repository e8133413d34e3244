//! Posture quantities (`docs/frames.md`): heading, pitch, edge
//! angle and attack angle, from the board's orientation and the velocity of its centre.
//!
//! The orientation is decomposed as q = Rz(heading) · Ry(pitch) · Rx(edge) (intrinsic
//! Z-Y-X, Tait–Bryan angles relative to the slope frame), all right-handed:
//!
//! - heading ψ: angle in the slope plane from the fall line (+X) to the board's
//!   centreline, positive toward +Y;
//! - pitch θ: rotation about the board's Y axis, positive when the nose dips into the
//!   snow;
//! - edge angle φ: tilt of the base against the slope surface about the board's X axis,
//!   positive when the board's +Y edge rises (its −Y edge is in the snow);
//! - attack angle α: in the slope plane, angle from the travel direction of the board
//!   centre to the centreline, α = ψ − atan2(v_y, v_x), wrapped to (−π, π], positive
//!   when the nose points more toward +Y than the travel direction.

use glam::{DQuat, DVec3};

/// Posture angles of the board, radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Posture {
    /// Heading ψ: from the fall line to the centreline in the slope plane, rad.
    pub heading: f64,
    /// Pitch θ about the board's Y axis, nose down positive, rad.
    pub pitch: f64,
    /// Edge angle φ about the board's X axis, +Y edge up positive, rad.
    pub edge: f64,
    /// Attack angle α, rad; `None` while the centre moves slower than the threshold
    /// given to [`Posture::new`] (the travel direction is then undefined).
    pub attack: Option<f64>,
}

impl Posture {
    /// Posture of a board with orientation `q` (board → slope) whose centre moves with
    /// `centre_velocity` (slope frame, m/s); the attack angle is reported only when the
    /// in-plane speed is at least `attack_min_speed` m/s.
    pub fn new(q: DQuat, centre_velocity: DVec3, attack_min_speed: f64) -> Self {
        let xb = q * DVec3::X;
        let yb = q * DVec3::Y;
        let zb = q * DVec3::Z;
        let heading = xb.y.atan2(xb.x);
        let pitch = (-xb.z).clamp(-1.0, 1.0).asin();
        let edge = yb.z.atan2(zb.z);
        let vxy =
            (centre_velocity.x * centre_velocity.x + centre_velocity.y * centre_velocity.y).sqrt();
        let attack = if vxy >= attack_min_speed && vxy > 0.0 {
            Some(wrap_angle(
                heading - centre_velocity.y.atan2(centre_velocity.x),
            ))
        } else {
            None
        };
        Self {
            heading,
            pitch,
            edge,
            attack,
        }
    }
}

/// The orientation with the given heading, pitch and edge angle (radians):
/// Rz(heading) · Ry(pitch) · Rx(edge).
pub fn orientation_from_angles(heading: f64, pitch: f64, edge: f64) -> DQuat {
    (DQuat::from_rotation_z(heading) * DQuat::from_rotation_y(pitch) * DQuat::from_rotation_x(edge))
        .normalize()
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let mut r = a.rem_euclid(TAU);
    if r > PI {
        r -= TAU;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    /// Angles recovered from constructed poses equal the angles used to build them.
    #[test]
    fn angles_from_constructed_poses() {
        let d = std::f64::consts::PI / 180.0;
        for &heading in &[-30.0, -5.0, 0.0, 7.5, 40.0] {
            for &pitch in &[-10.0, 0.0, 3.0] {
                for &edge in &[-25.0, -2.0, 0.0, 4.0, 30.0] {
                    let q = orientation_from_angles(heading * d, pitch * d, edge * d);
                    let p = Posture::new(q, DVec3::new(1.0, 0.0, 0.0), 1e-3);
                    assert_abs_diff_eq!(p.heading, heading * d, epsilon = 1e-12);
                    assert_abs_diff_eq!(p.pitch, pitch * d, epsilon = 1e-12);
                    assert_abs_diff_eq!(p.edge, edge * d, epsilon = 1e-12);
                    // Travelling straight down the fall line: attack = heading.
                    assert_abs_diff_eq!(p.attack.unwrap(), heading * d, epsilon = 1e-12);
                }
            }
        }
    }

    /// The attack angle is the angle from the velocity to the centreline, signed.
    #[test]
    fn attack_angle_signed() {
        let d = std::f64::consts::PI / 180.0;
        for &(heading, course, want) in &[
            (10.0, 0.0, 10.0),
            (0.0, 10.0, -10.0),
            (20.0, 15.0, 5.0),
            (-170.0, 175.0, 15.0),
        ] {
            let q = orientation_from_angles(heading * d, 0.0, 5.0 * d);
            let v = DVec3::new((course * d).cos(), (course * d).sin(), 0.3) * 2.0;
            let p = Posture::new(q, v, 1e-3);
            assert_abs_diff_eq!(p.attack.unwrap(), want * d, epsilon = 1e-12);
        }
        let q = orientation_from_angles(0.1, 0.0, 0.0);
        assert!(Posture::new(q, DVec3::new(1e-4, 0.0, 0.0), 1e-3)
            .attack
            .is_none());
    }

    /// A positive edge angle lifts the board's +Y edge.
    #[test]
    fn edge_sign_convention() {
        let q = orientation_from_angles(0.0, 0.0, 0.1);
        assert!((q * DVec3::Y).z > 0.0);
        let q = orientation_from_angles(0.0, 0.1, 0.0);
        assert!((q * DVec3::X).z < 0.0, "positive pitch dips the nose");
    }
}
