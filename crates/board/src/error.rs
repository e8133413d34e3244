//! Errors of the board crate.

use std::path::PathBuf;

/// Everything that can go wrong turning a board file into a [`crate::Board`].
#[derive(Debug, thiserror::Error)]
pub enum BoardError {
    /// The board file could not be read.
    #[error("{}: cannot read board file: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not valid RON for a [`crate::BoardSpec`] (syntax, unknown or missing
    /// field, wrong type). The message from ron names the field where it can.
    #[error("{}:{line}:{col}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        col: usize,
        /// What ron reported.
        message: String,
    },
    /// A field has a value outside its valid range, or fields contradict each other.
    #[error("{0}")]
    Invalid(Box<FieldError>),
    /// The mesh could not be built or handed to parry (should not happen for a valid spec).
    #[error("board mesh: {0}")]
    Mesh(String),
}

/// A semantic error in one field of a board file or spec.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{}field `{field}` = {value}: {reason}; valid range: {range}",
    location(path, line)
)]
pub struct FieldError {
    /// The file, when the spec came from one.
    pub path: Option<PathBuf>,
    /// 1-based line of the field in the file, when it could be located.
    pub line: Option<usize>,
    /// Dotted path of the field, e.g. `nose.angle_deg`.
    pub field: String,
    /// The offending value.
    pub value: String,
    /// What is wrong.
    pub reason: String,
    /// The field's valid range.
    pub range: String,
}

fn location(path: &Option<PathBuf>, line: &Option<usize>) -> String {
    carve_io::location(path.as_deref(), *line)
}

impl From<carve_io::ReadError> for BoardError {
    fn from(e: carve_io::ReadError) -> Self {
        BoardError::Io {
            path: e.path,
            source: e.source,
        }
    }
}

impl From<carve_io::ParseError> for BoardError {
    fn from(e: carve_io::ParseError) -> Self {
        BoardError::Parse {
            path: e.path,
            line: e.line,
            col: e.col,
            message: e.message,
        }
    }
}
