//! Errors of the calibration: every one names what is wrong and what would be valid.

use std::path::PathBuf;

use carve_dem::DemError;
use carve_io::Violation;

/// Everything the angle-of-repose test and the calibration refuse or detect.
#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    /// A file could not be read or written.
    #[error("{}: {action}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// "cannot read", "cannot write", ...
        action: &'static str,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not valid RON for the expected type: syntax, an unknown or missing
    /// field (ron's message names it), a wrong type.
    #[error("{}:{line}:{col}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What ron reported.
        message: String,
    },
    /// A field's value is out of range (or the container is too small for the particles).
    #[error("{}field `{field}` = {value}: {reason}", located(path, line))]
    Invalid {
        /// The file, when the value came from one.
        path: Option<PathBuf>,
        /// 1-based line of the field, when it could be located.
        line: Option<usize>,
        /// Dotted path of the field, e.g. `test.container.depth_m`.
        field: String,
        /// The offending value.
        value: String,
        /// What is wrong, with the valid range.
        reason: String,
    },
    /// The DEM solver refused the world or the run failed.
    #[error("{context}: {source}")]
    Dem {
        /// Which run (seed, parameters).
        context: String,
        /// What the solver reported.
        #[source]
        source: DemError,
    },
    /// The particles did not come to rest within the time allowed.
    #[error("{phase} did not come to rest within {max_time_s} s (seed {seed}): largest speed {max_speed:.3e} m/s, rest needs all but moving_fraction of the particles < {rest_speed:.3e} m/s for {rest_time_s} s; raise `{field}`")]
    NotAtRest {
        /// "settling behind the plate" or "the flow after the plate".
        phase: &'static str,
        /// Seed of the packing.
        seed: u64,
        /// The time limit (s).
        max_time_s: f64,
        /// Largest particle speed at the end (m/s).
        max_speed: f64,
        /// The rest speed (m/s).
        rest_speed: f64,
        /// How long speeds must stay under it (s).
        rest_time_s: f64,
        /// The field that sets the limit.
        field: &'static str,
    },
    /// The heap's surface could not be measured.
    #[error("cannot measure the angle of repose: {reason}")]
    Unmeasurable {
        /// Why.
        reason: String,
    },
    /// The target angle is outside what the free parameters reached.
    #[error("target angle {target_deg:.2} deg is out of reach: the free parameters ({free}) within their bounds gave angles from {lo_deg:.2} to {hi_deg:.2} deg over {evaluations} evaluations")]
    OutOfReach {
        /// The target (degrees).
        target_deg: f64,
        /// Smallest mean angle found (degrees).
        lo_deg: f64,
        /// Largest mean angle found (degrees).
        hi_deg: f64,
        /// The free parameters, with bounds.
        free: String,
        /// How many evaluations were made.
        evaluations: usize,
    },
}

/// `file:line: ` before a message (carve-io's [`carve_io::location`]); a value given in
/// code has neither.
fn located(path: &Option<PathBuf>, line: &Option<usize>) -> String {
    match path {
        Some(p) => carve_io::location(Some(p), *line),
        None => String::new(),
    }
}

impl CalibrateError {
    /// An unlocated range violation (values given in code, not read from a file).
    pub(crate) fn from_violation(v: Violation) -> Self {
        CalibrateError::Invalid {
            path: None,
            line: None,
            field: v.field,
            value: v.value,
            reason: v.reason,
        }
    }
}

impl From<carve_io::ReadError> for CalibrateError {
    fn from(e: carve_io::ReadError) -> Self {
        CalibrateError::Io {
            path: e.path,
            action: "cannot read",
            source: e.source,
        }
    }
}

impl From<carve_io::ParseError> for CalibrateError {
    fn from(e: carve_io::ParseError) -> Self {
        CalibrateError::Parse {
            path: e.path,
            line: e.line,
            col: e.col,
            message: e.message,
        }
    }
}

/// A snow material's error as the calibration's (same variants, same messages).
impl From<carve_bed::MaterialError> for CalibrateError {
    fn from(e: carve_bed::MaterialError) -> Self {
        match e {
            carve_bed::MaterialError::Read(e) => e.into(),
            carve_bed::MaterialError::Parse(e) => e.into(),
            carve_bed::MaterialError::Invalid {
                path,
                line,
                field,
                value,
                reason,
            } => CalibrateError::Invalid {
                path,
                line,
                field,
                value,
                reason,
            },
        }
    }
}

/// Locates a violation of `text` (read from `path`).
pub(crate) fn locate(v: Violation, text: &str, path: &std::path::Path) -> CalibrateError {
    CalibrateError::Invalid {
        path: Some(path.to_path_buf()),
        line: v.line_in(text),
        field: v.field,
        value: v.value,
        reason: v.reason,
    }
}
