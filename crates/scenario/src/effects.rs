//! The optional `effects` section of a scenario: candidate model terms that no paper
//! model has, off by default (`docs/effects.md`). They work with both snow models.

use serde::{Deserialize, Serialize};

use carve_ride::BodyEffects;

use crate::friction_law::FrictionLaw;

/// Candidate effects on the board's body. Default: all off, which leaves a run exactly
/// as without the section.
///
/// ```ron
/// effects: (
///     drag: Some((cd_area_m2: 0.01)),
///     speed_friction: Some((mu_per_m_s: 0.02)),
///     cog_shift_m: (0.0, 0.003, 0.0),
/// )
/// ```
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Effects {
    /// Aerodynamic drag on board and rider weight in still air: −½ ρ C_d A |v| v at the
    /// centre of mass. Default None.
    #[serde(default)]
    pub drag: Option<Drag>,
    /// Speed-dependent board–snow friction: an extra friction coefficient
    /// Δμ = k_v |v_t| on the snow's normal force, at the centre of mass. Default None.
    #[serde(default)]
    pub speed_friction: Option<SpeedFriction>,
    /// Board–snow friction as a function of sliding speed, added to the snow model's
    /// own coefficient at the centre of mass: a signed slope and a static-to-dynamic
    /// decay, μ(v) = μ_d + (μ_s − μ_d) exp(−v/v_s) + k v (`crate::FrictionLaw`).
    /// Default None (the snow model is not wrapped: runs are bit for bit as without it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction_law: Option<FrictionLaw>,
    /// Shift of the board's centre of gravity from the board file's value, board frame,
    /// m (ballast misplaced). The inertia tensor stays the board file's, taken about the
    /// shifted centre (an approximation, `docs/effects.md`). Default (0, 0, 0). Each
    /// component in [−0.05, 0.05].
    #[serde(default)]
    pub cog_shift_m: [f64; 3],
}

/// Aerodynamic drag −½ ρ C_d A |v| v, v the centre-of-mass velocity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drag {
    /// Air density ρ, kg/m³. Default 1.2 (air near 20 °C at sea level; colder, higher
    /// air differs by about ±15 %). Range (0, 2].
    #[serde(default = "default_air_density")]
    pub air_density_kg_m3: f64,
    /// Drag area C_d A of board and ballast, m². Required. Range [0, 1].
    pub cd_area_m2: f64,
}

impl Default for Drag {
    /// ρ = 1.2 kg/m³, C_d A = 0 (no drag).
    fn default() -> Self {
        Self {
            air_density_kg_m3: default_air_density(),
            cd_area_m2: 0.0,
        }
    }
}

/// Speed-dependent board–snow friction: Δμ = k_v |v_t|.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedFriction {
    /// k_v, s/m: the extra friction coefficient per unit in-plane speed of the centre of
    /// mass. Required. Range [0, 1].
    pub mu_per_m_s: f64,
}

fn default_air_density() -> f64 {
    1.2
}

use carve_io::Violation;

/// carve-io's interval check (`valid range: [lo, hi] unit`).
use carve_io::check_interval as range;

impl Effects {
    /// Checks every field's range; on failure names the field, its value and the valid
    /// range.
    pub fn validate(&self) -> Result<(), Violation> {
        if let Some(d) = &self.drag {
            range(
                "effects.drag.air_density_kg_m3",
                d.air_density_kg_m3,
                0.0,
                2.0,
                true,
                "kg/m³",
            )?;
            range(
                "effects.drag.cd_area_m2",
                d.cd_area_m2,
                0.0,
                1.0,
                false,
                "m²",
            )?;
        }
        if let Some(s) = &self.speed_friction {
            range(
                "effects.speed_friction.mu_per_m_s",
                s.mu_per_m_s,
                0.0,
                1.0,
                false,
                "s/m",
            )?;
        }
        if let Some(l) = &self.friction_law {
            range(
                "effects.friction_law.slope_per_m_s",
                l.slope_per_m_s,
                -1.0,
                1.0,
                false,
                "s/m",
            )?;
            range(
                "effects.friction_law.static_excess",
                l.static_excess,
                0.0,
                1.0,
                false,
                "(dimensionless)",
            )?;
            range(
                "effects.friction_law.decay_speed_m_s",
                l.decay_speed_m_s,
                0.0,
                10.0,
                true,
                "m/s",
            )?;
        }
        for c in self.cog_shift_m {
            range(
                "effects.cog_shift_m",
                c,
                -0.05,
                0.05,
                false,
                "m per component",
            )?;
        }
        Ok(())
    }

    /// True when no effect is on (no drag or zero drag, no speed friction or zero, no
    /// friction law or one that adds nothing, no shift).
    pub fn is_off(&self) -> bool {
        self.body_effects().is_off()
            && self.cog_shift_m == [0.0; 3]
            && self.friction_law.is_none_or(|l| l.is_off())
    }

    /// True when the section equals its default (left out when a scenario is written).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The run loop's body effects: drag_kg_per_m = ½ ρ C_d A, speed_friction_s_per_m =
    /// k_v (zero where a section is absent).
    pub fn body_effects(&self) -> BodyEffects {
        BodyEffects {
            drag_kg_per_m: self
                .drag
                .map_or(0.0, |d| 0.5 * d.air_density_kg_m3 * d.cd_area_m2),
            speed_friction_s_per_m: self.speed_friction.map_or(0.0, |s| s.mu_per_m_s),
        }
    }
}
