//! Errors of the solver: every one says what is wrong and what would be valid.

use thiserror::Error;

/// Everything the solver refuses or detects.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum DemError {
    /// A parameter is outside its valid range.
    #[error("invalid {what}: {value} ({valid})")]
    InvalidParameter {
        /// Which parameter, e.g. "radius of particle 12".
        what: String,
        /// The offending value.
        value: f64,
        /// What would be valid, e.g. "must be finite and > 0".
        valid: &'static str,
    },
    /// A vector parameter has a non-finite component.
    #[error("invalid {what}: [{x}, {y}, {z}] (every component must be finite)")]
    NonFiniteVector {
        /// Which vector, e.g. "position of particle 3".
        what: String,
        /// x component.
        x: f64,
        /// y component.
        y: f64,
        /// z component.
        z: f64,
    },
    /// A material id that the material table does not hold.
    #[error("{what} names material {id}, but only {count} materials are defined")]
    UnknownMaterial {
        /// Who names it.
        what: String,
        /// The id given.
        id: u16,
        /// How many materials exist.
        count: usize,
    },
    /// Two materials meet but no contact parameters were given for the pair.
    #[error("no contact parameters for the material pair '{a}' / '{b}' (set them with MaterialTable::set_pair)")]
    MissingPair {
        /// First material name.
        a: String,
        /// Second material name.
        b: String,
    },
    /// The requested time step exceeds the stable limit.
    #[error("time step {requested:.3e} s exceeds the stable limit {limit:.3e} s ({reason}); use dt <= {limit:.3e} s")]
    UnstableTimeStep {
        /// The step asked for (s).
        requested: f64,
        /// The stable limit (s).
        limit: f64,
        /// Which contact limits it and with what numbers.
        reason: String,
    },
    /// Two particles (or a particle and a wall or body) overlap too much at the start.
    #[error("initial overlap too large: {what} overlap by {overlap:.3e} m, more than the tolerance {tolerance:.3e} m ({ratio:.3} of the radius allowed)")]
    InitialOverlap {
        /// Which pair.
        what: String,
        /// The overlap (m).
        overlap: f64,
        /// The tolerance (m).
        tolerance: f64,
        /// The tolerance as a fraction of the radius.
        ratio: f64,
    },
    /// The simulation blew up.
    #[error("simulation blew up at t = {time:.6} s (step {step}): {cause} (particle {particle}); {}", checkpoint_note(.checkpoint))]
    BlowUp {
        /// Simulated time (s).
        time: f64,
        /// Step number.
        step: u64,
        /// The particle concerned.
        particle: usize,
        /// What happened.
        cause: String,
        /// The last good checkpoint of this world, where one was written
        /// ([`crate::World::save_state`], [`crate::World::set_last_checkpoint`]).
        checkpoint: Option<std::path::PathBuf>,
    },
    /// A triangle mesh that cannot be used.
    #[error("invalid mesh for {what}: {reason}")]
    InvalidMesh {
        /// Which body.
        what: String,
        /// Why.
        reason: String,
    },
    /// The world would need more memory than is sensible.
    #[error("{what}: would need about {bytes} bytes, more than the limit {limit} bytes")]
    TooLarge {
        /// What was being built.
        what: String,
        /// Estimated bytes.
        bytes: u64,
        /// The limit.
        limit: u64,
    },
    /// An index out of range (a body or particle that does not exist).
    #[error("{what} {index} does not exist (there are {count})")]
    NoSuchIndex {
        /// What kind of thing.
        what: &'static str,
        /// The index asked for.
        index: usize,
        /// How many exist.
        count: usize,
    },
    /// An index given more than once where each must appear once (particles to remove,
    /// a reordering).
    #[error("{what} {index} is given more than once (each index at most once)")]
    DuplicateIndex {
        /// What kind of thing.
        what: &'static str,
        /// The repeated index.
        index: usize,
    },
    /// A list of indices of the wrong length: a reordering names every particle once.
    #[error("{what}: {len} indices given, {expected} expected (every index exactly once)")]
    WrongCount {
        /// What the list is, e.g. "particle order".
        what: &'static str,
        /// How many were given.
        len: usize,
        /// How many are needed.
        expected: usize,
    },
}

/// The blow-up message's last part: where to resume from.
fn checkpoint_note(checkpoint: &Option<std::path::PathBuf>) -> String {
    match checkpoint {
        Some(p) => format!("last good checkpoint: {}", p.display()),
        None => "no checkpoint was written".into(),
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(what: impl Into<String>, value: f64) -> Result<(), DemError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(DemError::InvalidParameter {
            what: what.into(),
            value,
            valid: "must be finite and > 0",
        })
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn non_negative(what: impl Into<String>, value: f64) -> Result<(), DemError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(DemError::InvalidParameter {
            what: what.into(),
            value,
            valid: "must be finite and >= 0",
        })
    }
}

/// Checks that every component of `v` is finite.
pub(crate) fn finite_vec(what: impl Into<String>, v: glam::DVec3) -> Result<(), DemError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(DemError::NonFiniteVector {
            what: what.into(),
            x: v.x,
            y: v.y,
            z: v.z,
        })
    }
}
