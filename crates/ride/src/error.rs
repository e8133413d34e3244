//! Errors of the run loop.

use crate::snow::SnowError;

/// Why a rigid body could not be built or a run could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RideError {
    /// A rigid-body property is out of range (non-finite, mass not positive, inertia not
    /// symmetric positive definite).
    #[error("invalid rigid body: {0}")]
    InvalidBody(String),
    /// A run parameter is out of range.
    #[error("invalid run parameter `{field}`: {message}")]
    InvalidConfig {
        /// The offending parameter.
        field: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// The time step exceeds the snow model's stable limit.
    #[error(
        "time step {dt_s:e} s exceeds the stable limit {dt_max_s:e} s of the {model} snow model ({reason})"
    )]
    UnstableStep {
        /// The requested step, s.
        dt_s: f64,
        /// The snow model's stable limit, s.
        dt_max_s: f64,
        /// The snow model's name.
        model: String,
        /// How the limit was obtained, with its numbers.
        reason: String,
    },
    /// The snow model failed.
    #[error("snow model {model}: {source}")]
    Snow {
        /// The snow model's name.
        model: String,
        /// What it reported.
        #[source]
        source: SnowError,
    },
    /// The state became non-finite (the integration diverged).
    #[error("the board's state became non-finite at t = {t_s} s (step {step}): the integration diverged")]
    Diverged {
        /// Simulated time, s.
        t_s: f64,
        /// Step index.
        step: u64,
    },
}
