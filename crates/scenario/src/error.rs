//! Errors of scenario loading and preparation.

use std::path::PathBuf;

/// Everything that can go wrong turning a scenario file into a run.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The scenario file could not be read.
    #[error("{}: cannot read scenario file: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not valid RON for a [`crate::Scenario`]: syntax, an unknown or missing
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
    /// A field's value is out of range.
    #[error("{}:{}: field `{field}` = {value}: {reason}", path.display(), line.map_or("?".to_string(), |l| l.to_string()))]
    Invalid {
        /// The file.
        path: PathBuf,
        /// 1-based line of the field, when it could be located.
        line: Option<usize>,
        /// Dotted path of the field, e.g. `slope.angle_deg`.
        field: String,
        /// The offending value.
        value: String,
        /// What is wrong, with the valid range.
        reason: String,
    },
    /// The board file named by the scenario could not be loaded.
    #[error("{}:{}: field `board`: {source}", path.display(), line.map_or("?".to_string(), |l| l.to_string()))]
    Board {
        /// The scenario file.
        path: PathBuf,
        /// 1-based line of the `board` field, when it could be located.
        line: Option<usize>,
        /// What the board crate reported (it names the board file).
        #[source]
        source: carve_board::BoardError,
    },
    /// The snow model could not be built from the board and the scenario.
    #[error("{}: snow model: {message}", path.display())]
    Snow {
        /// The scenario file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl From<carve_io::ReadError> for ScenarioError {
    fn from(e: carve_io::ReadError) -> Self {
        ScenarioError::Io {
            path: e.path,
            source: e.source,
        }
    }
}

impl From<carve_io::ParseError> for ScenarioError {
    fn from(e: carve_io::ParseError) -> Self {
        ScenarioError::Parse {
            path: e.path,
            line: e.line,
            col: e.col,
            message: e.message,
        }
    }
}
