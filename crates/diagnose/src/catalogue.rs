//! The catalogue of candidate effects: physics a scenario may have left out, each a real
//! model term with one physical parameter (`docs/diagnosis.md`, "The catalogue";
//! the terms themselves: `docs/effects.md`).
//!
//! Every parameter is fitted as a change θ from the base scenario's value (θ = 0 is the
//! base scenario), so a scenario that already has some drag is diagnosed for more or
//! less of it.

use serde::Serialize;

use carve_scenario::{Drag, FrictionLaw, Scenario, SnowModel, SpeedFriction};

use crate::channels::{Channel, Measurement};

/// The channels a camera sees (positions and what is derived from them).
const CAMERA_CHANNELS: [Channel; 5] = [
    Channel::X,
    Channel::Y,
    Channel::Z,
    Channel::Speed,
    Channel::Attack,
];

/// The channels of the motion sensor alone (orientation and specific force).
const SENSOR_CHANNELS: [Channel; 4] = [Channel::Edge, Channel::Pitch, Channel::AccX, Channel::AccZ];

/// One candidate effect.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Effect {
    /// Aerodynamic drag ½ ρ C_d A |v| v on board and rider weight.
    Drag,
    /// Board–snow friction changing linearly with sliding speed, Δμ = k_v |v|, k_v of
    /// either sign (negative: friction falling with speed).
    SpeedFriction,
    /// Static-to-dynamic friction: Δμ = (μ_s − μ_d) exp(−|v|/v_s), high at release and
    /// decaying as the board speeds up (Stribeck-like).
    StaticFriction,
    /// The decay speed v_s of the static-to-dynamic friction: fitted only together with
    /// [`Effect::StaticFriction`] (it means nothing while the static excess is 0).
    StaticDecay,
    /// Board–snow friction coefficient set wrong (static and dynamic together).
    Friction,
    /// Snow damping set wrong (linear spring: damping per unit area; DEM: the
    /// board–particle dashpots).
    Damping,
    /// Snow stiffness set wrong (linear spring: the spring constant per unit area K;
    /// DEM: the board–particle contact springs k_n, k_s), scaled by (1 + θ).
    Stiffness,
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
    /// The marker sits higher or lower on the board than the recordings' metadata says
    /// (`marker_offset_m` wrong along the board's Z): a measurement effect.
    MarkerZ,
    /// The DEM bed's particle–particle friction μ_t set wrong (static and dynamic
    /// together). A bed parameter ([`Effect::is_bed`]) that acts from the board's release
    /// on the base's settled packing (`snow.bed.ride_friction.mu_static` and
    /// `mu_dynamic`): one packing for every value, so that the runs are smooth in it.
    ParticleFriction,
    /// The friction of the plane under the DEM bed set wrong (the friction plane's, or
    /// the plane under a rough base's fixed layer; `snow.bed.ride_friction.base_mu`). A
    /// bed parameter, acting from the release on the base's packing.
    BaseFriction,
    /// The DEM particles' contact springs set wrong: k_n and k_s of
    /// `snow.bed.particle_contact` scaled together by (1 + θ) (they also carry the
    /// particles' contacts with the base and the walls). A bed parameter.
    ParticleStiffness,
    /// The DEM particles' contact dashpots set wrong: η_n and η_s of
    /// `snow.bed.particle_contact` scaled together by (1 + θ). A bed parameter.
    ParticleDamping,
    /// The DEM particles' rolling resistance μ_r (eq. (3)-(4)) scaled by (1 + θ): the bed
    /// reading's continuous parameter. A bed parameter, acting from the release on the
    /// base's packing (`snow.bed.ride_friction.mu_roll`).
    RollingResistance,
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
    pub const ALL: [Effect; 18] = [
        Effect::Drag,
        Effect::SpeedFriction,
        Effect::StaticFriction,
        Effect::StaticDecay,
        Effect::Friction,
        Effect::Damping,
        Effect::Stiffness,
        Effect::SlopeAngle,
        Effect::CogX,
        Effect::CogY,
        Effect::TimeOffset,
        Effect::Plastic,
        Effect::MarkerZ,
        Effect::ParticleFriction,
        Effect::BaseFriction,
        Effect::ParticleStiffness,
        Effect::ParticleDamping,
        Effect::RollingResistance,
    ];

    /// The name used on the command line and in reports.
    pub fn key(self) -> &'static str {
        match self {
            Effect::Drag => "drag",
            Effect::SpeedFriction => "speed_friction",
            Effect::StaticFriction => "static_friction",
            Effect::StaticDecay => "static_decay",
            Effect::Friction => "friction",
            Effect::Damping => "damping",
            Effect::Stiffness => "stiffness",
            Effect::SlopeAngle => "slope_angle",
            Effect::CogX => "cog_x",
            Effect::CogY => "cog_y",
            Effect::TimeOffset => "time_offset",
            Effect::Plastic => "plastic",
            Effect::MarkerZ => "marker_z",
            Effect::ParticleFriction => "particle_friction",
            Effect::BaseFriction => "base_friction",
            Effect::ParticleStiffness => "particle_stiffness",
            Effect::ParticleDamping => "particle_damping",
            Effect::RollingResistance => "rolling_resistance",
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
            Effect::SpeedFriction => "speed-dependent board-snow friction (linear, either sign)",
            Effect::StaticFriction => "static-to-dynamic board-snow friction (decay with speed)",
            Effect::StaticDecay => "decay speed of the static-to-dynamic friction",
            Effect::Friction => "board-snow friction coefficient",
            Effect::Damping => "snow damping",
            Effect::Stiffness => {
                "snow stiffness (spring constant per area K; DEM: board-particle springs)"
            }
            Effect::SlopeAngle => "slope angle",
            Effect::CogX => "centre of gravity along the board",
            Effect::CogY => "centre of gravity across the board",
            Effect::TimeOffset => "camera-sensor time offset (measurement)",
            Effect::Plastic => "plastic sinkage (penetration hardness)",
            Effect::MarkerZ => "marker height on the board (measurement: marker_offset_m)",
            Effect::ParticleFriction => "DEM particle-particle friction mu_t",
            Effect::BaseFriction => "DEM base friction (the plane under the bed)",
            Effect::ParticleStiffness => "DEM particle contact stiffness (k_n, k_s)",
            Effect::ParticleDamping => "DEM particle contact damping (eta_n, eta_s)",
            Effect::RollingResistance => "DEM particle rolling resistance mu_r",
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
            (Effect::SpeedFriction, _) => p("mu_per_m_s", "s/m", 0.02, -0.1, 0.5),
            (Effect::StaticFriction, _) => p("static_excess", "-", 0.02, 0.0, 0.5),
            (Effect::StaticDecay, _) => p("delta_decay_speed_m_s", "m/s", 0.1, -0.15, 2.0),
            (Effect::Friction, _) => p("delta_mu", "-", 0.02, -0.1, 0.3),
            (Effect::Damping, ModelKind::Spring) => {
                p("damping_n_s_per_m3", "N s/m^3", 500.0, 0.0, 2.0e4)
            }
            (Effect::Damping, ModelKind::Dem) => p("eta_factor_change", "-", 0.5, -0.9, 9.0),
            // A factor change: K is known only to its order (Table 3 gives one value for
            // one snow), and a spring must stay positive.
            (Effect::Stiffness, _) => p("k_factor_change", "-", 0.25, -0.9, 4.0),
            (Effect::SlopeAngle, _) => p("delta_angle_deg", "deg", 0.25, -3.0, 3.0),
            (Effect::CogX, _) => p("cog_shift_x_m", "m", 0.004, -0.03, 0.03),
            (Effect::CogY, _) => p("cog_shift_y_m", "m", 0.002, -0.03, 0.03),
            (Effect::TimeOffset, _) => p("camera_time_offset_s", "s", 0.005, -0.1, 0.1),
            (Effect::Plastic, _) => p("softness_per_pa", "1/Pa", 0.002, 0.0, 0.1),
            (Effect::MarkerZ, _) => p("marker_shift_z_m", "m", 0.002, -0.03, 0.03),
            (Effect::ParticleFriction, _) => p("delta_mu_t", "-", 0.02, -0.1, 0.5),
            (Effect::BaseFriction, _) => p("delta_mu_base", "-", 0.05, -0.4, 1.0),
            (Effect::ParticleStiffness, _) => p("k_factor_change", "-", 0.25, -0.8, 4.0),
            (Effect::ParticleDamping, _) => p("eta_factor_change", "-", 0.5, -0.9, 9.0),
            (Effect::RollingResistance, _) => p("mu_roll_factor_change", "-", 0.5, -0.99, 9.0),
        }
    }

    /// Why the effect cannot be judged on this snow model, if it cannot.
    pub fn unsupported(self, model: ModelKind) -> Option<&'static str> {
        match (self, model) {
            (Effect::Plastic, ModelKind::Dem) => Some(
                "not a term of the DEM model: its particles are displaced by the board and \
                 keep the groove themselves",
            ),
            (e, ModelKind::Spring) if e.is_bed() => {
                Some("a parameter of the DEM bed: the linear spring model has no particles")
            }
            _ => None,
        }
    }

    /// True for a parameter of the DEM bed itself (the particles, their contact law,
    /// the base). The springs and dashpots change the settled bed, so every value the
    /// fit tries of them settles a bed of its own once, cached by the bed's key
    /// (`carve_bed::key`), which every later run of that value reuses; the frictions
    /// ([`Effect::settles_anew`] false) act from the release on the base's packing
    /// (`docs/diagnosis.md`, "The DEM bed's own physics"). These effects belong to DEM
    /// scenarios only: a spring scenario's catalogue does not list them
    /// ([`Effect::catalogue`]).
    pub fn is_bed(self) -> bool {
        matches!(
            self,
            Effect::ParticleFriction
                | Effect::BaseFriction
                | Effect::ParticleStiffness
                | Effect::ParticleDamping
                | Effect::RollingResistance
        )
    }

    /// True for a bed parameter whose every value settles a bed of its own (the
    /// particles' springs and dashpots); false for the frictions, which ride the base's
    /// packing (`carve_bed::RideFriction`).
    pub fn settles_anew(self) -> bool {
        matches!(self, Effect::ParticleStiffness | Effect::ParticleDamping)
    }

    /// The effects of `effects` that a scenario of `model` lists: all of them on a DEM
    /// scenario; on a spring scenario all but the DEM bed's own parameters
    /// ([`Effect::is_bed`]), which the spring model does not have.
    pub fn catalogue(effects: &[Effect], model: ModelKind) -> Vec<Effect> {
        effects
            .iter()
            .copied()
            .filter(|e| model == ModelKind::Dem || !e.is_bed())
            .collect()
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
        matches!(self, Effect::TimeOffset | Effect::MarkerZ)
    }

    /// Adds a measurement effect's change θ to the flaws a run is observed with
    /// (physical effects leave them unchanged).
    pub fn measure(self, m: &mut Measurement, theta: f64) {
        match self {
            Effect::TimeOffset => m.camera_time_offset_s += theta,
            Effect::MarkerZ => m.marker_shift_m.z += theta,
            _ => {}
        }
    }

    /// The channels the effect cannot move at all, whatever its size: a measurement
    /// effect of the camera leaves the motion sensor's channels (edge angle, pitch,
    /// specific force) untouched. A physical effect changes the motion, which every
    /// channel sees, so it has none.
    pub fn cannot_move(self) -> &'static [Channel] {
        match self {
            Effect::TimeOffset | Effect::MarkerZ => &SENSOR_CHANNELS,
            _ => &[],
        }
    }

    /// The channels the effect can move: every channel but [`Effect::cannot_move`]
    /// (for a camera effect: X, Y, sinkage Z, speed, attack angle).
    pub fn can_move(self) -> Vec<Channel> {
        if self.is_measurement() {
            return CAMERA_CHANNELS.to_vec();
        }
        Channel::ALL
            .into_iter()
            .filter(|c| !self.cannot_move().contains(c))
            .collect()
    }

    /// The effect this one is fitted with, if it means nothing alone: the decay speed
    /// needs a static excess. Forward selection offers it once the other is in a
    /// candidate.
    pub fn companion_of(self) -> Option<Effect> {
        match self {
            Effect::StaticDecay => Some(Effect::StaticFriction),
            _ => None,
        }
    }

    /// A caveat the report states whenever this effect is fitted, if any.
    pub fn caveat(self) -> Option<&'static str> {
        match self {
            Effect::Plastic => Some(
                "the plastic term is this model's law (virgin curve p = K d / (1 + K d / H), \
                 elastic unloading, a groove that only deepens; docs/effects.md): a fitted \
                 hardness H stands in for whatever law the snow really follows (another \
                 yield curve, rate dependence, compaction) and is not a measured hardness",
            ),
            Effect::StaticFriction => Some(
                "without static_decay in the candidate, the decay speed v_s is held at the \
                 scenario's value (0.2 m/s unless effects.friction_law sets one); only the \
                 static excess mu_s - mu_d is fitted",
            ),
            _ => None,
        }
    }

    /// The physics, in one sentence.
    pub fn physics(self) -> &'static str {
        match self {
            Effect::Drag => "air resistance F = -1/2 rho C_d A |v| v on board and weight",
            Effect::SpeedFriction => {
                "friction coefficient changing linearly with sliding speed, mu = mu_b + k_v |v| \
                 (k_v of either sign)"
            }
            Effect::StaticFriction => {
                "friction high at rest and decaying while sliding, mu = mu_d + (mu_s - mu_d) \
                 exp(-|v|/v_s)"
            }
            Effect::StaticDecay => {
                "the speed v_s over which the static friction excess decays (with \
                 static_friction)"
            }
            Effect::Friction => "board-snow friction coefficient mu_b (DEM: mu_s and mu_d) off",
            Effect::Damping => "viscous damping of the snow under the board off",
            Effect::Stiffness => {
                "the snow's spring constant per unit area K off by a factor (DEM: the \
                 board-particle contact springs): how far the snow gives under the board"
            }
            Effect::SlopeAngle => "the slope's inclination off by a small angle",
            Effect::CogX => "the ballast, hence the centre of gravity, misplaced along the board",
            Effect::CogY => "the ballast, hence the centre of gravity, misplaced across the board",
            Effect::TimeOffset => {
                "the camera's clock runs ahead of the motion sensor's by a fixed offset"
            }
            Effect::Plastic => {
                "the snow yields under the board (penetration hardness H) and keeps a groove"
            }
            Effect::MarkerZ => {
                "the marker sphere sits higher or lower on the board than the recordings' \
                 metadata (marker_offset_m) says"
            }
            Effect::ParticleFriction => {
                "the particles' friction with each other mu_t (static and dynamic) off: how \
                 much the bed resists being sheared and ploughed"
            }
            Effect::BaseFriction => {
                "the friction between the particles and the plane under the bed off: what \
                 holds the first layer against the board's drag and the slope"
            }
            Effect::ParticleStiffness => {
                "the particles' contact springs k_n, k_s off by a factor: how far the bed \
                 gives under the board's weight"
            }
            Effect::ParticleDamping => {
                "the particles' contact dashpots eta_n, eta_s off by a factor: how fast the \
                 bed's own vibrations under the board die out"
            }
            Effect::RollingResistance => {
                "the particles' rolling resistance mu_r (eq. (3)-(4)) off by a factor: how \
                 freely the particles turn as the board passes"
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
                "X falls behind (k_v > 0) or runs ahead (k_v < 0) as t^3 (a force growing \
                 with speed); the specific force along the board changes linearly with speed"
            }
            Effect::StaticFriction => {
                "the specific force along the board departs first, from release, and the \
                 gap shrinks as the board speeds up; X and speed fall behind early, then \
                 the gap grows only linearly (a constant speed deficit)"
            }
            Effect::StaticDecay => {
                "with a static excess: how long after release the specific force along the \
                 board stays apart"
            }
            Effect::Friction => {
                "X and speed fall behind as t^2 and t (a constant force); the specific force \
                 along the board is offset by a constant"
            }
            Effect::Damping => {
                "the bounce of sinkage, pitch and edge angle decays faster or slower; nothing \
                 changes while the board slides steadily"
            }
            Effect::Stiffness => {
                "sinkage offset from release, and an edge angle held further onto the loaded \
                 side under an off-centre load (softer snow), so Y drifts further as the board \
                 turns; the bounce after release is slower"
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
            Effect::MarkerZ => {
                "a constant sinkage gap from release, with the posture in step; sensor \
                 channels unchanged"
            }
            Effect::ParticleFriction => {
                "where the board moves particles (a yielding bed, the loaded edge): X and \
                 speed behind, a deeper groove and a larger edge angle with lower mu_t; on \
                 a bed the board does not disturb, nothing"
            }
            Effect::BaseFriction => {
                "only where particles slide on the base under the board: X and speed; \
                 nothing while the first layer holds"
            }
            Effect::ParticleStiffness => {
                "sinkage Z (the bed's give under the board) and the bounce of Z, pitch and \
                 edge angle after release; a stiffer bed also ploughs differently"
            }
            Effect::ParticleDamping => {
                "the decay of the bounce of Z, pitch and edge angle after release; nothing \
                 while the board slides steadily"
            }
            Effect::RollingResistance => {
                "only where particles turn: under the literal mu_r = 28.6 none does and a \
                 change moves nothing; where they roll, X, speed and the groove"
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
            Effect::SpeedFriction => {
                s.effects
                    .speed_friction
                    .map(|f| f.mu_per_m_s)
                    .unwrap_or(0.0)
                    + s.effects.friction_law.map_or(0.0, |l| l.slope_per_m_s)
            }
            Effect::StaticFriction => s.effects.friction_law.map_or(0.0, |l| l.static_excess),
            Effect::StaticDecay => s.effects.friction_law.unwrap_or_default().decay_speed_m_s,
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
            Effect::TimeOffset | Effect::MarkerZ => 0.0,
            Effect::Plastic => spring_hardness().map(|h| 1.0 / h).unwrap_or(0.0),
            Effect::ParticleFriction => match &s.snow {
                SnowModel::Dem { bed, .. } => bed.ride_spec().particle_contact.mu_dynamic,
                _ => 0.0,
            },
            Effect::BaseFriction => match &s.snow {
                SnowModel::Dem { bed, .. } => bed.ride_spec().base.plane_mu(),
                _ => 0.0,
            },
            // Factor changes: the base scenario is θ = 0.
            Effect::Stiffness
            | Effect::ParticleStiffness
            | Effect::ParticleDamping
            | Effect::RollingResistance => 0.0,
        }
    }

    /// The physical value after a change θ, as a (name, value, unit) for reports: the
    /// scenario field the refit writes.
    pub fn physical(self, s: &Scenario, theta: f64) -> (&'static str, f64, &'static str) {
        let b = self.base_value(s);
        match self {
            Effect::Drag => ("cd_area_m2", b + theta, "m^2"),
            Effect::SpeedFriction if b + theta < 0.0 => ("slope_per_m_s", b + theta, "s/m"),
            Effect::SpeedFriction => ("mu_per_m_s", b + theta, "s/m"),
            Effect::StaticFriction => ("static_excess", b + theta, "-"),
            Effect::StaticDecay => ("decay_speed_m_s", b + theta, "m/s"),
            Effect::Friction => match ModelKind::of(s) {
                ModelKind::Spring => ("mu_b", b + theta, "-"),
                ModelKind::Dem => ("board_contact.mu_dynamic", b + theta, "-"),
            },
            Effect::Damping => match ModelKind::of(s) {
                ModelKind::Spring => ("damping_n_s_per_m3", b + theta, "N s/m^3"),
                ModelKind::Dem => ("board_contact.eta factor", 1.0 + theta, "-"),
            },
            Effect::Stiffness => match &s.snow {
                SnowModel::LinearSpring { k_n_per_m3, .. } => {
                    ("k_n_per_m3", k_n_per_m3 * stiffness_factor(theta), "N/m^3")
                }
                SnowModel::Dem { board_contact, .. } => (
                    "board_contact.k_n",
                    board_contact.k_n * stiffness_factor(theta),
                    "N/m",
                ),
            },
            Effect::SlopeAngle => ("slope.angle_deg", b + theta, "deg"),
            Effect::CogX => ("cog_shift_m[0]", b + theta, "m"),
            Effect::CogY => ("cog_shift_m[1]", b + theta, "m"),
            Effect::TimeOffset => ("camera_time_offset_s", theta, "s"),
            Effect::MarkerZ => ("marker_offset_m[2] correction", theta, "m"),
            Effect::Plastic => {
                let soft = b + theta;
                let h = if soft > 0.0 {
                    1.0 / soft
                } else {
                    f64::INFINITY
                };
                ("hardness_pa", h, "Pa")
            }
            Effect::ParticleFriction => ("bed.ride_friction.mu_dynamic", b + theta, "-"),
            Effect::BaseFriction => ("bed.ride_friction.base_mu", b + theta, "-"),
            Effect::ParticleStiffness => match &s.snow {
                SnowModel::Dem { bed, .. } => (
                    "bed.particle_contact.k_n",
                    bed.particle_contact.k_n * stiffness_factor(theta),
                    "N/m",
                ),
                _ => ("bed.particle_contact.k_n factor", 1.0 + theta, "-"),
            },
            Effect::ParticleDamping => match &s.snow {
                SnowModel::Dem { bed, .. } => (
                    "bed.particle_contact.eta_n",
                    bed.particle_contact.eta_n * (1.0 + theta).max(0.0),
                    "N s/m",
                ),
                _ => ("bed.particle_contact.eta_n factor", 1.0 + theta, "-"),
            },
            Effect::RollingResistance => match &s.snow {
                SnowModel::Dem { bed, .. } => (
                    "bed.ride_friction.mu_roll",
                    bed.ride_spec().particle_contact.mu_roll * (1.0 + theta).max(0.0),
                    "-",
                ),
                _ => ("bed.particle_contact.mu_roll factor", 1.0 + theta, "-"),
            },
        }
    }

    /// How much the reported field ([`Effect::physical`]) changes per unit of θ where
    /// it is linear in θ: 1 for an additive change, the base value for a factor change
    /// (the bed's k_n, η_n, μ_r), so the field's standard error is the change's times
    /// this. (The hardness, 1/softness, is not linear: the report carries it by the
    /// delta method.)
    pub fn field_per_change(self, s: &Scenario) -> f64 {
        let bed = match &s.snow {
            SnowModel::Dem { bed, .. } => Some(bed.ride_spec().particle_contact),
            _ => None,
        };
        match (self, bed) {
            (Effect::Stiffness, _) => match &s.snow {
                SnowModel::LinearSpring { k_n_per_m3, .. } => *k_n_per_m3,
                SnowModel::Dem { board_contact, .. } => board_contact.k_n,
            },
            (Effect::ParticleStiffness, Some(c)) => c.k_n,
            (Effect::ParticleDamping, Some(c)) => c.eta_n,
            (Effect::RollingResistance, Some(c)) => c.mu_roll,
            _ => 1.0,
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
                // A rising slope is the run loop's speed friction; a falling one (which
                // the run loop's term refuses) is the friction law's signed slope. Both
                // are Δμ = k |v_t| F_n at the centre of mass with the same
                // regularisation, so the fit sees one continuous parameter.
                let k = Effect::SpeedFriction.base_value(s) + theta;
                let mut law = s.effects.friction_law.unwrap_or_default();
                if k >= 0.0 {
                    s.effects.speed_friction = Some(SpeedFriction { mu_per_m_s: k });
                    law.slope_per_m_s = 0.0;
                } else {
                    s.effects.speed_friction = None;
                    law.slope_per_m_s = k;
                }
                s.effects.friction_law =
                    (!law.is_off() || s.effects.friction_law.is_some()).then_some(law);
            }
            Effect::StaticFriction => {
                let mut law: FrictionLaw = s.effects.friction_law.unwrap_or_default();
                law.static_excess = (law.static_excess + theta).max(0.0);
                s.effects.friction_law = Some(law);
            }
            Effect::StaticDecay => {
                let mut law: FrictionLaw = s.effects.friction_law.unwrap_or_default();
                law.decay_speed_m_s = (law.decay_speed_m_s + theta).max(0.01);
                s.effects.friction_law = Some(law);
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
            Effect::Stiffness => match &mut s.snow {
                SnowModel::LinearSpring { k_n_per_m3, .. } => {
                    *k_n_per_m3 *= stiffness_factor(theta)
                }
                SnowModel::Dem { board_contact, .. } => {
                    let f = stiffness_factor(theta);
                    board_contact.k_n *= f;
                    board_contact.k_s *= f;
                }
            },
            Effect::SlopeAngle => s.slope.angle_deg += theta,
            Effect::CogX => s.effects.cog_shift_m[0] += theta,
            Effect::CogY => s.effects.cog_shift_m[1] += theta,
            Effect::TimeOffset | Effect::MarkerZ => {}
            Effect::Plastic => {
                if let SnowModel::LinearSpring { hardness_pa, .. } = &mut s.snow {
                    let soft = hardness_pa.map(|h| 1.0 / h).unwrap_or(0.0) + theta;
                    *hardness_pa = (soft > 0.0).then(|| 1.0 / soft);
                }
            }
            // The bed's frictions act from the release on the base's settled packing
            // (`BedSpec::ride_friction`, not part of the bed's key): a friction changed
            // in the spec itself would settle a new random packing for every value, and
            // the fit could not follow runs that jump with the packing. A scenario's
            // material file would replace the bed's fields when it is prepared: the
            // simulator folds it into the bed first (`Simulator::new`).
            Effect::ParticleFriction => {
                if let SnowModel::Dem { bed, .. } = &mut s.snow {
                    let c = bed.ride_spec().particle_contact;
                    let r = bed.ride_friction.get_or_insert_with(Default::default);
                    r.mu_static = Some((c.mu_static + theta).max(0.0));
                    r.mu_dynamic = Some((c.mu_dynamic + theta).max(0.0));
                }
            }
            Effect::BaseFriction => {
                if let SnowModel::Dem { bed, .. } = &mut s.snow {
                    let mu = bed.ride_spec().base.plane_mu();
                    let r = bed.ride_friction.get_or_insert_with(Default::default);
                    r.base_mu = Some((mu + theta).max(0.0));
                }
            }
            Effect::ParticleStiffness => {
                if let SnowModel::Dem { bed, .. } = &mut s.snow {
                    let f = stiffness_factor(theta);
                    bed.particle_contact.k_n *= f;
                    bed.particle_contact.k_s *= f;
                }
            }
            Effect::ParticleDamping => {
                if let SnowModel::Dem { bed, .. } = &mut s.snow {
                    let f = (1.0 + theta).max(0.0);
                    bed.particle_contact.eta_n *= f;
                    bed.particle_contact.eta_s *= f;
                }
            }
            Effect::RollingResistance => {
                if let SnowModel::Dem { bed, .. } = &mut s.snow {
                    let mu_roll = bed.ride_spec().particle_contact.mu_roll;
                    let r = bed.ride_friction.get_or_insert_with(Default::default);
                    r.mu_roll = Some(mu_roll * (1.0 + theta).max(0.0));
                }
            }
        }
    }
}

/// The factor (1 + θ) a stiffness change scales a spring by, kept above 1 %: a spring
/// must stay positive, also where the fitter's trial step overshoots the lower bound.
fn stiffness_factor(theta: f64) -> f64 {
    (1.0 + theta).max(0.01)
}

/// The catalogue as a list of keys, for messages.
pub fn keys() -> String {
    Effect::ALL
        .iter()
        .map(|e| e.key())
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped(name: &str) -> Scenario {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios/paper")
            .join(name);
        carve_scenario::load(&p).unwrap()
    }

    #[test]
    fn a_stiffness_change_scales_each_models_own_springs() {
        let base = shipped("r600-spring.ron");
        let SnowModel::LinearSpring { k_n_per_m3: k0, .. } = base.snow else {
            panic!("a spring scenario")
        };
        let mut s = base.clone();
        Effect::Stiffness.apply(&mut s, -0.3);
        let SnowModel::LinearSpring { k_n_per_m3: k, .. } = s.snow else {
            unreachable!()
        };
        assert_eq!(k, k0 * 0.7);
        assert_eq!(
            Effect::Stiffness.physical(&base, -0.3),
            ("k_n_per_m3", k0 * 0.7, "N/m^3")
        );
        assert_eq!(Effect::Stiffness.field_per_change(&base), k0);
        // A step past the lower bound keeps the spring positive.
        let mut soft = base.clone();
        Effect::Stiffness.apply(&mut soft, -5.0);
        let SnowModel::LinearSpring { k_n_per_m3: k, .. } = soft.snow else {
            unreachable!()
        };
        assert!(k > 0.0);

        let base = shipped("r600-dem.ron");
        let SnowModel::Dem {
            board_contact: b0,
            bed: bed0,
            ..
        } = &base.snow
        else {
            panic!("a DEM scenario")
        };
        let mut s = base.clone();
        Effect::Stiffness.apply(&mut s, 0.5);
        let SnowModel::Dem {
            board_contact: b,
            bed,
            ..
        } = &s.snow
        else {
            unreachable!()
        };
        assert_eq!((b.k_n, b.k_s), (b0.k_n * 1.5, b0.k_s * 1.5));
        // The board's springs only: the bed (and so its cache key) is untouched.
        assert_eq!(bed.particle_contact, bed0.particle_contact);
        assert_eq!(
            Effect::Stiffness.physical(&base, 0.5).0,
            "board_contact.k_n"
        );
        assert_eq!(Effect::Stiffness.base_value(&base), 0.0);
    }
}
