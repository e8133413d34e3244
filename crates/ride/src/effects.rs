//! Optional forces on the board's body that no snow model gives: aerodynamic drag and a
//! speed-dependent board–snow friction (`docs/effects.md`). Both act at the centre of
//! mass (no moment) and work with every snow model; both are off by default.

use glam::DVec3;

use crate::body::BoardState;
use crate::error::RideError;

/// Regularisation speed of the speed-dependent friction's direction, m/s.
pub const SPEED_FRICTION_SLIP_SPEED_M_S: f64 = 1e-3;

/// Body effects added to the snow's force each step of the run loop. `Default`: all off
/// (both coefficients 0), which leaves the run bit-identical to a run without them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyEffects {
    /// ½ ρ C_d A of board and rider weight, kg/m: drag force −drag_kg_per_m |v| v at the
    /// centre of mass, v the centre-of-mass velocity (still air). 0 = off. Finite, ≥ 0.
    pub drag_kg_per_m: f64,
    /// Speed-dependent board–snow friction, s/m: an extra friction coefficient
    /// Δμ = k_v |v_t| (v_t the centre-of-mass velocity in the slope plane), force
    /// −k_v |v_t| F_n v_t/√(|v_t|² + v_s²) with F_n = max(0, Z component of the snow's
    /// force), v_s = [`SPEED_FRICTION_SLIP_SPEED_M_S`], applied at the centre of mass
    /// (no moment). 0 = off. Finite, ≥ 0.
    pub speed_friction_s_per_m: f64,
}

impl BodyEffects {
    /// True when every effect is off (the run loop then adds nothing).
    pub fn is_off(&self) -> bool {
        self.drag_kg_per_m == 0.0 && self.speed_friction_s_per_m == 0.0
    }

    /// Checks that both coefficients are finite and not negative.
    pub fn validate(&self) -> Result<(), RideError> {
        for (field, v) in [
            ("effects.drag_kg_per_m", self.drag_kg_per_m),
            (
                "effects.speed_friction_s_per_m",
                self.speed_friction_s_per_m,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(RideError::InvalidConfig {
                    field,
                    message: format!("must be finite and not negative, got {v}"),
                });
            }
        }
        Ok(())
    }

    /// The effects' force on the board at `state`, slope frame, N, given the snow's force
    /// on the board at the same instant `snow_force` (N, slope frame; its Z component is
    /// the normal load of the speed-dependent friction). Acts at the centre of mass.
    pub fn force(&self, state: &BoardState, snow_force: DVec3) -> DVec3 {
        let v = state.velocity;
        let mut f = DVec3::ZERO;
        if self.drag_kg_per_m != 0.0 {
            f -= self.drag_kg_per_m * v.length() * v;
        }
        if self.speed_friction_s_per_m != 0.0 {
            let vt = DVec3::new(v.x, v.y, 0.0);
            let s2 = vt.length_squared();
            let f_n = snow_force.z.max(0.0);
            let vs = SPEED_FRICTION_SLIP_SPEED_M_S;
            f -= vt * (self.speed_friction_s_per_m * s2.sqrt() * f_n / (s2 + vs * vs).sqrt());
        }
        f
    }
}
