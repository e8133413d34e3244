//! Errors of the calibration: every one names what is wrong and what would be valid.

use std::path::PathBuf;

use carve_dem::DemError;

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

fn located(path: &Option<PathBuf>, line: &Option<usize>) -> String {
    match (path, line) {
        (Some(p), Some(l)) => format!("{}:{l}: ", p.display()),
        (Some(p), None) => format!("{}: ", p.display()),
        _ => String::new(),
    }
}

/// A range violation before it is located in a file: (field, value, reason).
pub(crate) type Violation = (String, String, String);

/// Ok when `ok` and `v` is finite, else a violation of `field` stating `range`.
pub(crate) fn check(field: &str, v: f64, ok: bool, range: &str) -> Result<(), Violation> {
    if v.is_finite() && ok {
        Ok(())
    } else {
        Err((
            field.to_string(),
            format!("{v}"),
            format!("valid range: {range}"),
        ))
    }
}

impl CalibrateError {
    /// An unlocated range violation (values given in code, not read from a file).
    pub(crate) fn from_violation(v: Violation) -> Self {
        let (field, value, reason) = v;
        CalibrateError::Invalid {
            path: None,
            line: None,
            field,
            value,
            reason,
        }
    }
}

/// Parses RON text into `T`; `path` names the file in errors.
pub(crate) fn parse_ron<T: serde::de::DeserializeOwned>(
    text: &str,
    path: &std::path::Path,
) -> Result<T, CalibrateError> {
    ron::from_str(text).map_err(|e| CalibrateError::Parse {
        path: path.to_path_buf(),
        line: e.span.start.line,
        col: e.span.start.col,
        message: e.code.to_string(),
    })
}

/// Reads a file to a string.
pub(crate) fn read(path: &std::path::Path) -> Result<String, CalibrateError> {
    std::fs::read_to_string(path).map_err(|source| CalibrateError::Io {
        path: path.to_path_buf(),
        action: "cannot read",
        source,
    })
}

/// Locates a violation of `text` (read from `path`).
pub(crate) fn locate(v: Violation, text: &str, path: &std::path::Path) -> CalibrateError {
    let (field, value, reason) = v;
    CalibrateError::Invalid {
        path: Some(path.to_path_buf()),
        line: carve_board::locate_field(text, &field),
        field,
        value,
        reason,
    }
}
