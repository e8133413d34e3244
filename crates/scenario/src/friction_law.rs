//! Board–snow friction as a function of sliding speed (`effects.friction_law`,
//! `docs/effects.md`): a term added to the snow model's own friction, applied at the
//! centre of mass by wrapping the snow model. Off (absent or all zero), the snow model
//! is not wrapped, so a run is bit for bit as without it.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use carve_ride::{
    stable_step_limit, BoardState, Hold, Pose, RigidBody, Snow, SnowError, StableStep,
};

/// Regularisation speed of the law's direction, m/s: the speed-friction term's
/// ([`carve_ride::SPEED_FRICTION_SLIP_SPEED_M_S`], defined there once): the force is
/// −Δμ F_n v_t / √(|v_t|² + v_r²).
pub const FRICTION_LAW_SLIP_SPEED_M_S: f64 = carve_ride::SPEED_FRICTION_SLIP_SPEED_M_S;

/// The change of the friction coefficient with the in-plane speed v = |v_t| of the
/// centre of mass, added to the snow model's own coefficient μ_d (the spring model's
/// μ_b, the DEM contact's μ_dynamic):
///
/// ```text
/// μ(v) = μ_d + (μ_s − μ_d) exp(−v / v_s) + k v,   Δμ(v) = μ(v) − μ_d ≥ −μ_d
/// ```
///
/// `static_excess` = μ_s − μ_d is the static-to-dynamic decay (high at release, lower
/// when sliding: Stribeck-like); `slope_per_m_s` = k is a linear slope of either sign
/// (a negative one: friction falling with speed). The total never falls below 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionLaw {
    /// k, s/m: the friction coefficient's slope with speed, either sign. Default 0.
    /// Range [−1, 1].
    #[serde(default)]
    pub slope_per_m_s: f64,
    /// μ_s − μ_d, dimensionless: how much higher the friction is at rest than when
    /// sliding fast. Default 0. Range [0, 1].
    #[serde(default)]
    pub static_excess: f64,
    /// v_s, m/s: the speed over which the static excess decays by 1/e. Default 0.2.
    /// Range (0, 10].
    #[serde(default = "default_decay_speed")]
    pub decay_speed_m_s: f64,
}

fn default_decay_speed() -> f64 {
    0.2
}

impl Default for FrictionLaw {
    /// All off: k = 0, μ_s − μ_d = 0, v_s = 0.2 m/s.
    fn default() -> Self {
        Self {
            slope_per_m_s: 0.0,
            static_excess: 0.0,
            decay_speed_m_s: default_decay_speed(),
        }
    }
}

impl FrictionLaw {
    /// True when the law adds nothing (k = 0 and μ_s − μ_d = 0).
    pub fn is_off(&self) -> bool {
        self.slope_per_m_s == 0.0 && self.static_excess == 0.0
    }

    /// Δμ at in-plane speed `v` (m/s), not below `-mu_base` (the total friction stays ≥ 0).
    pub fn delta_mu(&self, v: f64, mu_base: f64) -> f64 {
        let decay = if self.static_excess != 0.0 {
            self.static_excess * (-v / self.decay_speed_m_s).exp()
        } else {
            0.0
        };
        (self.slope_per_m_s * v + decay).max(-mu_base)
    }

    /// The largest |Δμ| over speeds `0..=v_max` (for the stable step), not below the
    /// floor `-mu_base`.
    fn max_abs_delta(&self, v_max: f64, mu_base: f64) -> f64 {
        (0..=100)
            .map(|i| self.delta_mu(v_max * i as f64 / 100.0, mu_base).abs())
            .fold(0.0, f64::max)
    }
}

/// A snow model with the friction law added at the centre of mass: each step the inner
/// model's wrench plus −Δμ(|v_t|) F_n v_t / √(|v_t|² + v_r²), F_n = max(0, Z component
/// of the inner model's force), v_t = (v_x, v_y, 0) the centre-of-mass velocity in the
/// slope plane. No moment (the wrench's moment is about the centre of mass).
pub struct FrictionLawSnow {
    inner: Box<dyn Snow>,
    law: FrictionLaw,
    mu_base: f64,
}

impl FrictionLawSnow {
    /// Wraps `inner`, whose own friction coefficient is `mu_base` (the floor of Δμ).
    pub fn new(inner: Box<dyn Snow>, law: FrictionLaw, mu_base: f64) -> Self {
        Self {
            inner,
            law,
            mu_base,
        }
    }

    /// The law's force for the inner force `f_snow` at centre-of-mass velocity `v`, N.
    pub fn force(&self, f_snow: DVec3, v: DVec3) -> DVec3 {
        let vt = DVec3::new(v.x, v.y, 0.0);
        let s2 = vt.length_squared();
        let f_n = f_snow.z.max(0.0);
        let vr = FRICTION_LAW_SLIP_SPEED_M_S;
        -vt * (self.law.delta_mu(s2.sqrt(), self.mu_base) * f_n / (s2 + vr * vr).sqrt())
    }
}

impl Snow for FrictionLawSnow {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn settle(
        &mut self,
        body: &RigidBody,
        gravity: DVec3,
        requested: Pose,
        hold: Hold,
    ) -> Result<Pose, SnowError> {
        self.inner.settle(body, gravity, requested, hold)
    }

    /// The inner model's limit, or the law's if lower: near rest the regularised force
    /// is a damping of rate γ = |Δμ| F_n / (m v_r) with F_n ≤ 2 m |g| (a generous bound
    /// on the normal load), stable for γ dt < 2.
    fn max_stable_step(&self, body: &RigidBody, gravity: DVec3) -> StableStep {
        let inner = self.inner.max_stable_step(body, gravity);
        let dmu = self.law.max_abs_delta(10.0, self.mu_base);
        let gamma = dmu * 2.0 * gravity.length() / FRICTION_LAW_SLIP_SPEED_M_S;
        let own = stable_step_limit(0.0, gamma);
        if own < inner.dt_max {
            StableStep {
                dt_max: own,
                reason: format!(
                    "the friction law (effects.friction_law): |dmu| up to {dmu:.4} on a \
                     normal load up to 2 m|g|, regularised at {FRICTION_LAW_SLIP_SPEED_M_S} \
                     m/s, damps at up to {gamma:.4e} 1/s; stable for gamma dt < 2"
                ),
            }
        } else {
            inner
        }
    }

    fn step(&mut self, state: &BoardState, dt: f64) -> Result<carve_ride::Wrench, SnowError> {
        let mut w = self.inner.step(state, dt)?;
        w.force += self.force(w.force, state.velocity);
        Ok(w)
    }

    fn progress_note(&self) -> Option<String> {
        self.inner.progress_note()
    }

    fn write_outputs(
        &self,
        dir: &std::path::Path,
        path_xy: &[(f64, f64)],
    ) -> Result<Vec<std::path::PathBuf>, SnowError> {
        self.inner.write_outputs(dir, path_xy)
    }

    // The law itself keeps no state (its force depends on the board's state and the
    // inner model's force alone): the state is the inner model's.
    fn save_state(&self) -> Option<Vec<u8>> {
        self.inner.save_state()
    }

    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), SnowError> {
        self.inner.restore_state(bytes)
    }

    fn checkpoint_written(&mut self, path: &std::path::Path) {
        self.inner.checkpoint_written(path)
    }
}
