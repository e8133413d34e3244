//! The run loop: a rigid board integrated under gravity and a snow model's wrench.
//!
//! Scheme (semi-implicit, "symplectic" Euler, `docs/integration.md`): with the wrench
//! (F, M) of the snow at the state of time t,
//!
//! ```text
//! v   ← v + dt (F/m + g)                                  centre-of-mass velocity
//! ω_b ← ω_b + dt I⁻¹ (M_b − ω_b × I ω_b)                   body-frame angular velocity
//! c   ← c + dt v                                          centre of mass
//! q   ← exp(dt ω) q   (normalised)                        orientation
//! ```
//!
//! (the new velocities move the pose). It is first-order accurate, conserves the energy
//! of a linear oscillator up to a bounded error when the step is stable, and is what DEM
//! codes use for particles, so the board and the DEM bed advance with the same scheme.

use glam::DVec3;

use crate::body::{BoardState, Pose, RigidBody, Wrench};
use crate::effects::BodyEffects;
use crate::error::RideError;
use crate::loop_state::LoopState;
use crate::posture::Posture;
use crate::snow::{Hold, Snow};

/// The rectangle of the slope surface, slope frame, m. A run ends when the board centre
/// leaves it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlopeBounds {
    /// Uphill end of the slope (top edge), m.
    pub x_min: f64,
    /// Downhill end of the slope (bottom edge), m.
    pub x_max: f64,
    /// One side of the slope, m.
    pub y_min: f64,
    /// The other side of the slope, m.
    pub y_max: f64,
}

impl SlopeBounds {
    /// True when the in-plane point (x, y) lies on the slope (edges included).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x_min && x <= self.x_max && y >= self.y_min && y <= self.y_max
    }
}

/// Parameters of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunConfig {
    /// Time step, s (positive, at most the snow model's stable limit).
    pub dt: f64,
    /// Simulated duration, s (positive).
    pub duration: f64,
    /// Interval between recorded samples, s (rounded to a whole number of steps, at
    /// least one).
    pub output_interval: f64,
    /// Gravitational acceleration in the slope frame, m/s²: g (sin θ, 0, −cos θ).
    pub gravity: DVec3,
    /// The slope's rectangle; the run ends when the board centre leaves it.
    pub bounds: SlopeBounds,
    /// Time at which the state is reported separately (the paper's 0.8 s), s.
    pub report_time: f64,
    /// In-plane speed of the board centre below which the attack angle is undefined
    /// (not reported, not counted in its maximum), m/s.
    pub attack_min_speed: f64,
    /// Call the progress callback every this many steps (at least 1).
    pub progress_every: u64,
    /// Forces on the body that the snow model does not give (drag, speed-dependent
    /// friction), added to the snow's force each step. Default: all off.
    pub effects: BodyEffects,
}

/// How the board starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartState {
    /// Requested initial pose (board centre and orientation), slope frame.
    pub pose: Pose,
    /// Initial velocity of the board centre (board-frame origin), slope frame, m/s.
    pub velocity: DVec3,
    /// Initial angular velocity, slope frame, rad/s.
    pub angular_velocity: DVec3,
    /// When true, the snow model's [`Snow::settle`] adjusts the pose to rest on the snow.
    pub settle: bool,
    /// How [`Snow::settle`] holds the board while it comes to rest (with `settle`): free
    /// to find its full equilibrium, or held level with only its height solved.
    pub hold: Hold,
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The scenario's duration was reached.
    DurationReached,
    /// The board centre left the slope's rectangle.
    LeftSlope,
}

impl EndReason {
    /// The reason as written in reports (`duration_reached`, `left_slope`).
    pub fn as_str(&self) -> &'static str {
        match self {
            EndReason::DurationReached => "duration_reached",
            EndReason::LeftSlope => "left_slope",
        }
    }
}

/// One recorded instant of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Simulated time, s.
    pub t: f64,
    /// The board's full state at `t`.
    pub state: BoardState,
    /// Velocity of the board centre (board-frame origin), slope frame, m/s.
    pub centre_velocity: DVec3,
    /// Posture angles at `t`.
    pub posture: Posture,
    /// Total non-gravity wrench on the board at `t` (moment about the centre of mass),
    /// slope frame: the snow's wrench plus the [`RunConfig::effects`] force (which has no
    /// moment). With the effects off it is the snow's wrench alone. The board's
    /// acceleration is `wrench.force / m + gravity`.
    pub wrench: Wrench,
}

impl Sample {
    /// The bits of the state and wrench (centre, velocity, angular velocity, force,
    /// moment, then the orientation's w, x, y, z): equal exactly when two runs reached
    /// the same instant bit for bit, for checks of reproducibility.
    pub fn bits(&self) -> Vec<u64> {
        let mut out = Vec::with_capacity(19);
        for v in [
            self.state.origin,
            self.state.velocity,
            self.state.angular_velocity,
            self.wrench.force,
            self.wrench.moment,
        ] {
            out.extend(v.to_array().iter().map(|x| x.to_bits()));
        }
        let q = self.state.orientation;
        out.extend([q.w, q.x, q.y, q.z].iter().map(|x| x.to_bits()));
        out
    }
}

/// Progress report handed to the callback.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    /// Steps done.
    pub step: u64,
    /// Steps the full duration takes.
    pub total_steps: u64,
    /// Simulated time, s.
    pub t: f64,
    /// Speed of the board centre, m/s.
    pub speed: f64,
    /// The snow model's own note ([`Snow::progress_note`]), e.g. awake particles.
    pub note: Option<String>,
}

/// Everything a run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// Samples at the output interval, plus the last instant.
    pub samples: Vec<Sample>,
    /// Why the run ended.
    pub end_reason: EndReason,
    /// Simulated time at the end, s.
    pub t_end: f64,
    /// Steps integrated.
    pub steps: u64,
    /// The state at the report time, if the run got there.
    pub at_report: Option<Sample>,
    /// Largest |edge angle| over every step of the run, rad.
    pub max_abs_edge: f64,
    /// Largest |attack angle| over every step with the centre faster than the threshold,
    /// rad (0 if none).
    pub max_abs_attack: f64,
    /// The pose the run started from (after settling).
    pub start_pose: Pose,
    /// The snow model's stable step limit, s.
    pub dt_max: f64,
}

fn check_positive(field: &'static str, v: f64) -> Result<(), RideError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(RideError::InvalidConfig {
            field,
            message: format!("must be positive and finite, got {v}"),
        })
    }
}

/// Runs the board `body` on `snow` from `start` under `cfg`, calling `progress` every
/// `cfg.progress_every` steps and once at the end.
pub fn run(
    body: &RigidBody,
    snow: &mut dyn Snow,
    start: &StartState,
    cfg: &RunConfig,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunResult, RideError> {
    match run_controlled(body, snow, start, cfg, None, progress, &mut |_, _, _| {
        Control::Continue
    })? {
        RunOutcome::Finished(r) => Ok(r),
        // The control above never stops.
        RunOutcome::Stopped(s) => Err(RideError::InvalidConfig {
            field: "control",
            message: format!("run stopped at step {}", s.step),
        }),
    }
}

/// What the run loop does after a step ([`run_controlled`]'s `control`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Take the next step.
    Continue,
    /// Stop here; the run returns [`RunOutcome::Stopped`] with the loop's state.
    Stop,
}

/// [`run_controlled`]'s `control`, asked after every step: the step count, a function
/// that builds the loop's state there, and the snow model at the same step.
pub type RunControl<'a> = dyn FnMut(u64, &dyn Fn() -> LoopState, &mut dyn Snow) -> Control + 'a;

/// How a [`run_controlled`] run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunOutcome {
    /// The run reached its end.
    Finished(RunResult),
    /// The control stopped it between two steps; with the snow model's state this
    /// continues the run (pass it as `resume`).
    Stopped(LoopState),
}

/// [`run`], continuing from `resume` (a [`LoopState`] taken from a run of the same
/// scenario, with `snow` restored to the same step; settling is then skipped) and
/// asking `control` after every step whether to go on. `control` gets the step count,
/// a function that builds the loop's state at that point (for a checkpoint; it copies
/// the samples, so call it only when a checkpoint is due) and the snow model at the
/// same step, for saving its state ([`Snow::save_state`]) and telling it where the
/// checkpoint went ([`Snow::checkpoint_written`]); the control must not step it. With
/// a control that always continues it is [`run`], bit for bit; a run stopped and
/// resumed gives the same samples, bit for bit, as one that was not.
pub fn run_controlled(
    body: &RigidBody,
    snow: &mut dyn Snow,
    start: &StartState,
    cfg: &RunConfig,
    resume: Option<LoopState>,
    progress: &mut dyn FnMut(&Progress),
    control: &mut RunControl<'_>,
) -> Result<RunOutcome, RideError> {
    check_positive("dt", cfg.dt)?;
    check_positive("duration", cfg.duration)?;
    check_positive("output_interval", cfg.output_interval)?;
    if !cfg.gravity.is_finite() {
        return Err(RideError::InvalidConfig {
            field: "gravity",
            message: format!("must be finite, got {}", cfg.gravity),
        });
    }
    if !(cfg.attack_min_speed.is_finite() && cfg.attack_min_speed >= 0.0) {
        return Err(RideError::InvalidConfig {
            field: "attack_min_speed",
            message: format!(
                "must be finite and not negative, got {}",
                cfg.attack_min_speed
            ),
        });
    }
    cfg.effects.validate()?;
    let stable = snow.max_stable_step(body, cfg.gravity);
    if cfg.dt > stable.dt_max {
        return Err(RideError::UnstableStep {
            dt_s: cfg.dt,
            dt_max_s: stable.dt_max,
            model: snow.name().to_string(),
            reason: stable.reason,
        });
    }
    let model = snow.name().to_string();
    let snow_err = |source| RideError::Snow {
        model: model.clone(),
        source,
    };

    let pose = if let Some(r) = &resume {
        r.start_pose
    } else if start.settle {
        snow.settle(body, cfg.gravity, start.pose, start.hold)
            .map_err(snow_err)?
    } else {
        start.pose
    };
    let q0 = pose.orientation.normalize();
    let mut state = BoardState {
        origin: pose.origin,
        orientation: q0,
        velocity: DVec3::ZERO,
        angular_velocity: start.angular_velocity,
        cog_offset: body.cog,
    };
    // The start velocity is the board centre's; move it to the centre of mass.
    state.velocity = start.velocity + start.angular_velocity.cross(state.cog() - state.origin);
    if !state.is_finite() {
        return Err(RideError::InvalidConfig {
            field: "start",
            message: "initial state must be finite".into(),
        });
    }

    let dt = cfg.dt;
    let total_steps = ((cfg.duration / dt) - 1e-9).ceil().max(1.0) as u64;
    let out_every = ((cfg.output_interval / dt).round() as u64).max(1);
    let report_step = if cfg.report_time.is_finite() && cfg.report_time >= 0.0 {
        Some((cfg.report_time / dt).round() as u64)
    } else {
        None
    };
    let progress_every = cfg.progress_every.max(1);
    let effects_off = cfg.effects.is_off();
    let m = body.mass;
    let i_body = body.inertia;
    let i_inv = body.inertia_inv();

    let mut samples = Vec::with_capacity((total_steps / out_every + 2).min(1 << 20) as usize);
    let mut at_report = None;
    let mut max_abs_edge = 0.0_f64;
    let mut max_abs_attack = 0.0_f64;
    let mut k: u64 = 0;
    if let Some(r) = resume {
        if !r.state.is_finite() || r.step > total_steps {
            return Err(RideError::InvalidConfig {
                field: "resume",
                message: format!(
                    "the saved state (step {} of {total_steps}) does not continue this run",
                    r.step
                ),
            });
        }
        k = r.step;
        state = r.state;
        samples = r.samples;
        at_report = r.at_report;
        max_abs_edge = r.max_abs_edge;
        max_abs_attack = r.max_abs_attack;
    }
    let end_reason;
    loop {
        let t = k as f64 * dt;
        let mut wrench = snow.step(&state, dt).map_err(snow_err)?;
        if !effects_off {
            wrench.force += cfg.effects.force(&state, wrench.force);
        }
        if !(wrench.force.is_finite() && wrench.moment.is_finite()) {
            return Err(RideError::Diverged { t_s: t, step: k });
        }
        let centre_velocity = state.origin_velocity();
        let posture = Posture::new(state.orientation, centre_velocity, cfg.attack_min_speed);
        max_abs_edge = max_abs_edge.max(posture.edge.abs());
        if let Some(a) = posture.attack {
            max_abs_attack = max_abs_attack.max(a.abs());
        }
        let end = if k >= total_steps {
            Some(EndReason::DurationReached)
        } else if !cfg.bounds.contains(state.origin.x, state.origin.y) {
            Some(EndReason::LeftSlope)
        } else {
            None
        };
        let sample = Sample {
            t,
            state,
            centre_velocity,
            posture,
            wrench,
        };
        if k.is_multiple_of(out_every) || end.is_some() {
            samples.push(sample);
        }
        if report_step == Some(k) {
            at_report = Some(sample);
        }
        if k.is_multiple_of(progress_every) || end.is_some() {
            progress(&Progress {
                step: k,
                total_steps,
                t,
                speed: centre_velocity.length(),
                note: snow.progress_note(),
            });
        }
        if let Some(e) = end {
            end_reason = e;
            break;
        }

        // Semi-implicit Euler: velocities first, then the pose with the new velocities.
        state.velocity += dt * (wrench.force / m + cfg.gravity);
        let q = state.orientation;
        let q_inv = q.inverse();
        let mut w_b = q_inv * state.angular_velocity;
        let tau_b = q_inv * wrench.moment;
        w_b += dt * (i_inv * (tau_b - w_b.cross(i_body * w_b)));
        state.angular_velocity = q * w_b;
        let cog = state.cog() + dt * state.velocity;
        let q_new = (glam::DQuat::from_scaled_axis(dt * state.angular_velocity) * q).normalize();
        state.orientation = q_new;
        state.origin = cog - q_new * state.cog_offset;
        k += 1;
        if !state.is_finite() {
            return Err(RideError::Diverged {
                t_s: k as f64 * dt,
                step: k,
            });
        }
        let snapshot = || LoopState {
            step: k,
            state,
            samples: samples.clone(),
            at_report,
            max_abs_edge,
            max_abs_attack,
            start_pose: pose,
        };
        if control(k, &snapshot, &mut *snow) == Control::Stop {
            return Ok(RunOutcome::Stopped(snapshot()));
        }
    }

    Ok(RunOutcome::Finished(RunResult {
        samples,
        end_reason,
        t_end: k as f64 * dt,
        steps: k,
        at_report,
        max_abs_edge,
        max_abs_attack,
        start_pose: pose,
        dt_max: stable.dt_max,
    }))
}
