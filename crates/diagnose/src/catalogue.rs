//! The catalogue of candidate effects: physics a scenario may have left out, each a real
//! model term with one physical parameter (`docs/diagnosis.md`, "The catalogue";
//! the terms themselves: `docs/effects.md`).
//!
//! Every parameter is fitted as a change θ from the base scenario's value (θ = 0 is the
//! base scenario), so a scenario that already has some drag is diagnosed for more or
//! less of it.

use serde::Serialize;

use carve_scenario::{Drag, Scenario, SnowModel, SpeedFriction};

use crate::channels::Channel;

/// One candidate effect.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Effect {
    /// Aerodynamic drag ½ ρ C_d A |v| v on board and rider weight.
    Drag,
    /// Board–snow friction growing with sliding speed, Δμ = k_v |v|.
    SpeedFriction,
    /// Board–snow friction coefficient set wrong (static and dynamic together).
    Friction,
    /// Snow damping set wrong (linear spring: damping per unit area; DEM: the
    /// board–particle dashpots).
    Damping,
    /// Slope angle off by a small amount.
    SlopeAngle,
    /// Centre of gravity (ballast) off along the board.
    CogX,
    /// Centre of gravity (ballast) off across the board.
    CogY,
    /// Camera clock offset against the board's (and the motion sensor's) time.
    TimeOffset,
    /// Plastic sinkage of the linear spring snow: penetration hardness, the snow keeps a
    /// groove.
    Plastic,
}

/// Which snow model a scenario uses, as far as the catalogue cares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    /// The linear spring model.
    Spring,
    /// The DEM bed.
    Dem,
}

impl ModelKind {
    /// The kind of a scenario's snow model.
    pub fn of(s: &Scenario) -> Self {
        match s.snow {
            SnowModel::LinearSpring { .. } => ModelKind::Spring,
            SnowModel::Dem { .. } => ModelKind::Dem,
        }
    }
}

/// The fitted parameter of an effect.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Param {
    /// Name in report.json, with its unit as suffix.
    pub name: &'static str,
    /// Unit of the value.
    pub unit: &'static str,
    /// A typical size of the change θ: the finite-difference step of the sensitivities
    /// is a quarter of it, and an effect this size that moves no channel beyond a
    /// twentieth of the trials' scatter is declared not identifiable.
    pub scale: f64,
    /// Smallest allowed change θ.
    pub lo: f64,
    /// Largest allowed change θ.
    pub hi: f64,
}

impl Effect {
    /// Every effect, in catalogue order.
    pub const ALL: [Effect; 9] = [
        Effect::Drag,
        Effect::SpeedFriction,
        Effect::Friction,
        Effect::Damping,
        Effect::SlopeAngle,
        Effect::CogX,
        Effect::CogY,
        Effect::TimeOffset,
        Effect::Plastic,
    ];

    /// The name used on the command line and in reports.
    pub fn key(self) -> &'static str {
        match self {
            Effect::Drag => "drag",
            Effect::SpeedFriction => "speed_friction",
            Effect::Friction => "friction",
            Effect::Damping => "damping",
            Effect::SlopeAngle => "slope_angle",
            Effect::CogX => "cog_x",
            Effect::CogY => "cog_y",
            Effect::TimeOffset => "time_offset",
            Effect::Plastic => "plastic",
        }
    }

    /// The effect named `key`.
    pub fn from_key(key: &str) -> Option<Effect> {
        Effect::ALL.into_iter().find(|e| e.key() == key)
    }

    /// The effect in words.
    pub fn label(self) -> &'static str {
        match self {
            Effect::Drag => "aerodynamic drag",
            Effect::SpeedFriction => "speed-dependent board-snow friction",
            Effect::Friction => "board-snow friction coefficient",
            Effect::Damping => "snow damping",
            Effect::SlopeAngle => "slope angle",
            Effect::CogX => "centre of gravity along the board",
            Effect::CogY => "centre of gravity across the board",
            Effect::TimeOffset => "camera-sensor time offset (measurement)",
            Effect::Plastic => "plastic sinkage (penetration hardness)",
        }
    }

    /// The fitted parameter for a snow model.
    pub fn param(self, model: ModelKind) -> Param {
        let p = |name, unit, scale, lo, hi| Param {
            name,
            unit,
            scale,
            lo,
            hi,
        };
        match (self, model) {
            (Effect::Drag, _) => p("cd_area_m2", "m^2", 0.01, 0.0, 0.5),
            (Effect::SpeedFriction, _) => p("mu_per_m_s", "s/m", 0.02, 0.0, 0.5),
            (Effect::Friction, _) => p("delta_mu", "-", 0.02, -0.1, 0.3),
            (Effect::Damping, ModelKind::Spring) => {
                p("damping_n_s_per_m3", "N s/m^3", 500.0, 0.0, 2.0e4)
            }
            (Effect::Damping, ModelKind::Dem) => p("eta_factor_change", "-", 0.5, -0.9, 9.0),
            (Effect::SlopeAngle, _) => p("delta_angle_deg", "deg", 0.25, -3.0, 3.0),
            (Effect::CogX, _) => p("cog_shift_x_m", "m", 0.004, -0.03, 0.03),
            (Effect::CogY, _) => p("cog_shift_y_m", "m", 0.002, -0.03, 0.03),
            (Effect::TimeOffset, _) => p("camera_time_offset_s", "s", 0.005, -0.1, 0.1),
            (Effect::Plastic, _) => p("softness_per_pa", "1/Pa", 0.002, 0.0, 0.1),
        }
    }

    /// Why the effect cannot be judged on this snow model, if it cannot.
    pub fn unsupported(self, model: ModelKind) -> Option<&'static str> {
        match (self, model) {
            (Effect::Plastic, ModelKind::Dem) => Some(
                "not a term of the DEM model: its particles are displaced by the board and \
                 keep the groove themselves",
            ),
            _ => None,
        }
    }

    /// A channel without which the effect cannot be told from another candidate, with
    /// the reason.
    pub fn needs(self) -> Option<(Channel, &'static str)> {
        match self {
            Effect::SlopeAngle => Some((
                Channel::AccX,
                "a steeper slope and a lower friction both add a constant acceleration down \
                 the fall line; only the accelerometer tells them apart (gravity does not \
                 act on it, friction does)",
            )),
            _ => None,
        }
    }

    /// True for an effect of the measurement, not of the physics: it changes how the
    /// run is observed, not the run.
    pub fn is_measurement(self) -> bool {
        self == Effect::TimeOffset
    }

    /// The physics, in one sentence.
    pub fn physics(self) -> &'static str {
        match self {
            Effect::Drag => "air resistance F = -1/2 rho C_d A |v| v on board and weight",
            Effect::SpeedFriction => {
                "friction coefficient rising with sliding speed, mu = mu_b + k_v |v|"
            }
            Effect::Friction => "board-snow friction coefficient mu_b (DEM: mu_s and mu_d) off",
            Effect::Damping => "viscous damping of the snow under the board off",
            Effect::SlopeAngle => "the slope's inclination off by a small angle",
            Effect::CogX => "the ballast, hence the centre of gravity, misplaced along the board",
            Effect::CogY => "the ballast, hence the centre of gravity, misplaced across the board",
            Effect::TimeOffset => {
                "the camera's clock runs ahead of the motion sensor's by a fixed offset"
            }
            Effect::Plastic => {
                "the snow yields under the board (penetration hardness H) and keeps a groove"
            }
        }
    }

    /// Its signature in the residuals, in one sentence.
    pub fn signature(self) -> &'static str {
        match self {
            Effect::Drag => {
                "X falls behind as t^4 (a force growing with speed squared); the specific \
                 force along the board grows with speed squared; posture unchanged"
            }
            Effect::SpeedFriction => {
                "X falls behind as t^3 (a force growing with speed); the specific force along \
                 the board grows linearly with speed"
            }
            Effect::Friction => {
                "X and speed fall behind as t^2 and t (a constant force); the specific force \
                 along the board is offset by a constant"
            }
            Effect::Damping => {
                "the bounce of sinkage, pitch and edge angle decays faster or slower; nothing \
                 changes while the board slides steadily"
            }
            Effect::SlopeAngle => {
                "X as t^2 like friction, but the specific force along the board is unchanged"
            }
            Effect::CogX => "pitch and sinkage offset from release",
            Effect::CogY => "edge angle offset from release; Y drifts as the board turns",
            Effect::TimeOffset => {
                "X offset growing with speed (as t), speed offset constant in acceleration; \
                 sensor channels unchanged"
            }
            Effect::Plastic => {
                "deeper sinkage and larger edge angle on the loaded side; the tail rides in \
                 the nose's groove"
            }
        }
    }

    /// The parameter's value in the base scenario (0 where the base has none).
    pub fn base_value(self, s: &Scenario) -> f64 {
        let spring_hardness = || match &s.snow {
            SnowModel::LinearSpring { hardness_pa, .. } => *hardness_pa,
            _ => None,
        };
        match self {
            Effect::Drag => s.effects.drag.map(|d| d.cd_area_m2).unwrap_or(0.0),
            Effect::SpeedFriction => s
                .effects
                .speed_friction
                .map(|f| f.mu_per_m_s)
                .unwrap_or(0.0),
            Effect::Friction => match &s.snow {
                SnowModel::LinearSpring { mu_b, .. } => *mu_b,
                SnowModel::Dem { board_contact, .. } => board_contact.mu_dynamic,
            },
            Effect::Damping => match &s.snow {
                SnowModel::LinearSpring {
                    damping_n_s_per_m3, ..
                } => *damping_n_s_per_m3,
                SnowModel::Dem { .. } => 0.0,
            },
            Effect::SlopeAngle => s.slope.angle_deg,
            Effect::CogX => s.effects.cog_shift_m[0],
            Effect::CogY => s.effects.cog_shift_m[1],
            Effect::TimeOffset => 0.0,
            Effect::Plastic => spring_hardness().map(|h| 1.0 / h).unwrap_or(0.0),
        }
    }

    /// The physical value after a change θ, as a (name, value, unit) for reports: the
    /// scenario field the refit writes.
    pub fn physical(self, s: &Scenario, theta: f64) -> (&'static str, f64, &'static str) {
        let b = self.base_value(s);
        match self {
            Effect::Drag => ("cd_area_m2", b + theta, "m^2"),
            Effect::SpeedFriction => ("mu_per_m_s", b + theta, "s/m"),
            Effect::Friction => match ModelKind::of(s) {
                ModelKind::Spring => ("mu_b", b + theta, "-"),
                ModelKind::Dem => ("board_contact.mu_dynamic", b + theta, "-"),
            },
            Effect::Damping => match ModelKind::of(s) {
                ModelKind::Spring => ("damping_n_s_per_m3", b + theta, "N s/m^3"),
                ModelKind::Dem => ("board_contact.eta factor", 1.0 + theta, "-"),
            },
            Effect::SlopeAngle => ("slope.angle_deg", b + theta, "deg"),
            Effect::CogX => ("cog_shift_m[0]", b + theta, "m"),
            Effect::CogY => ("cog_shift_m[1]", b + theta, "m"),
            Effect::TimeOffset => ("camera_time_offset_s", theta, "s"),
            Effect::Plastic => {
                let soft = b + theta;
                let h = if soft > 0.0 {
                    1.0 / soft
                } else {
                    f64::INFINITY
                };
                ("hardness_pa", h, "Pa")
            }
        }
    }

    /// Applies a change θ to a scenario (measurement effects leave it unchanged).
    pub fn apply(self, s: &mut Scenario, theta: f64) {
        match self {
            Effect::Drag => {
                let mut d = s.effects.drag.unwrap_or_default();
                d.cd_area_m2 = (d.cd_area_m2 + theta).max(0.0);
                s.effects.drag = Some(Drag { ..d });
            }
            Effect::SpeedFriction => {
                let k = s
                    .effects
                    .speed_friction
                    .map(|f| f.mu_per_m_s)
                    .unwrap_or(0.0);
                s.effects.speed_friction = Some(SpeedFriction {
                    mu_per_m_s: (k + theta).max(0.0),
                });
            }
            Effect::Friction => match &mut s.snow {
                SnowModel::LinearSpring { mu_b, .. } => *mu_b = (*mu_b + theta).max(0.0),
                SnowModel::Dem { board_contact, .. } => {
                    board_contact.mu_static = (board_contact.mu_static + theta).max(0.0);
                    board_contact.mu_dynamic = (board_contact.mu_dynamic + theta).max(0.0);
                }
            },
            Effect::Damping => match &mut s.snow {
                SnowModel::LinearSpring {
                    damping_n_s_per_m3, ..
                } => *damping_n_s_per_m3 = (*damping_n_s_per_m3 + theta).max(0.0),
                SnowModel::Dem { board_contact, .. } => {
                    let f = (1.0 + theta).max(0.0);
                    board_contact.eta_n *= f;
                    board_contact.eta_s *= f;
                }
            },
            Effect::SlopeAngle => s.slope.angle_deg += theta,
            Effect::CogX => s.effects.cog_shift_m[0] += theta,
            Effect::CogY => s.effects.cog_shift_m[1] += theta,
            Effect::TimeOffset => {}
            Effect::Plastic => {
                if let SnowModel::LinearSpring { hardness_pa, .. } = &mut s.snow {
                    let soft = hardness_pa.map(|h| 1.0 / h).unwrap_or(0.0) + theta;
                    *hardness_pa = (soft > 0.0).then(|| 1.0 / soft);
                }
            }
        }
    }
}

/// The catalogue as a list of keys, for messages.
pub fn keys() -> String {
    Effect::ALL
        .iter()
        .map(|e| e.key())
        .collect::<Vec<_>>()
        .join(", ")
}
