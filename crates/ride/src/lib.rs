//! carve-ride: a rigid board riding a snow model.
//!
//! The run loop is written once around the [`Snow`] trait, which both the linear spring
//! terrain (`carve-terrain`) and the DEM bed implement. The loop owns the board's
//! rigid-body integration (semi-implicit Euler, see `docs/integration.md`); each step it
//! hands the snow model the board's current [`BoardState`] and the step `dt`, and the
//! snow model returns the contact [`Wrench`] on the board (force, and moment about the
//! board's centre of mass, both in the slope frame) and advances its own state by `dt`.
//! [`BodyEffects`] (aerodynamic drag, speed-dependent friction; off by default, see
//! `docs/effects.md`) add a force at the centre of mass to the snow's each step.
//!
//! Frames (`docs/frames.md`): the slope frame has X down the fall
//! line, Y across the slope, Z out of the snow surface; the board frame has its origin at
//! the centre of the flat base, X toward the nose, Y across, Z up from the base.

mod body;
mod effects;
mod error;
mod loop_state;
mod posture;
mod run;
mod slope;
mod snow;

pub use body::{BoardState, Pose, RigidBody, Wrench};
pub use effects::{BodyEffects, SPEED_FRICTION_SLIP_SPEED_M_S};
pub use error::RideError;
pub use loop_state::{LoopState, LoopStateError, LOOP_STATE_VERSION, RUN_RESULT_VERSION};
pub use posture::{orientation_from_angles, wrap_angle, Posture};
pub use run::{
    run, run_controlled, Control, EndReason, Progress, RunConfig, RunControl, RunOutcome,
    RunResult, Sample, SlopeBounds, StartState,
};
pub use slope::{Slope, STANDARD_GRAVITY_M_S2};
pub use snow::{stable_step_limit, Hold, Snow, SnowError, StableStep};
