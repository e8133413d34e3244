//! Errors of the harness: reading recordings, synthesising, validating.

use std::path::PathBuf;

/// What is wrong at one place of a trial's CSV.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CsvProblem {
    /// A required column is absent from the header.
    #[error("missing column `{0}`")]
    MissingColumn(String),
    /// A column names a known quantity with a unit other than the format's.
    #[error("column `{column}` has the wrong unit: expected `{expected}` (SI units only)")]
    WrongUnit {
        /// The column as written.
        column: String,
        /// The column the format expects.
        expected: String,
    },
    /// The header names a column twice.
    #[error("column `{0}` appears twice")]
    DuplicateColumn(String),
    /// A row has a different number of fields than the header.
    #[error("{found} fields, the header has {expected}")]
    FieldCount {
        /// Fields in the header.
        expected: usize,
        /// Fields in the row.
        found: usize,
    },
    /// A cell is not a number.
    #[error("`{0}` is not a number")]
    NotANumber(String),
    /// A cell is NaN or infinite.
    #[error("`{0}` is not finite")]
    NonFinite(String),
    /// A cell of a group (time, marker, orientation, gyro, accelerometer) is empty while
    /// others of the group are filled.
    #[error("empty cell in a group of columns that is partly filled (or a time left empty)")]
    EmptyCell,
    /// The same time appears twice.
    #[error("duplicate time {0} s")]
    DuplicateTime(f64),
    /// A time is earlier than the one before.
    #[error("time {t} s is earlier than the previous row's {prev} s (times must increase)")]
    TimeGoesBack {
        /// This row's time, s.
        t: f64,
        /// The previous row's time, s.
        prev: f64,
    },
    /// Consecutive samples of one stream are further apart than the limit.
    #[error(
        "{stream} gap from {from} s to {to} s exceeds the limit {limit} s (metadata `max_gap_s`)"
    )]
    Gap {
        /// `camera` or `sensor`.
        stream: &'static str,
        /// Time of the previous sample, s.
        from: f64,
        /// Time of this sample, s.
        to: f64,
        /// The limit, s.
        limit: f64,
    },
    /// A quaternion's norm is far from 1.
    #[error("orientation quaternion has norm {0}, not 1")]
    NotUnit(f64),
    /// Too few samples of a stream to make a trajectory.
    #[error("fewer than two {0}")]
    TooShort(&'static str),
    /// Anything else, described.
    #[error("{0}")]
    Other(String),
}

/// Everything that can go wrong with recordings.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// `metadata.json` is not valid JSON for the format (syntax, unknown or missing key,
    /// wrong type).
    #[error("{}:{line}:{column}: {message}", path.display())]
    Metadata {
        /// The file.
        path: PathBuf,
        /// 1-based line (0: unknown).
        line: usize,
        /// 1-based column (0: unknown).
        column: usize,
        /// What the JSON reader reported.
        message: String,
    },
    /// A metadata field has a bad value.
    #[error("{}:{}: field `{field}` {message}", path.display(), line.map_or("?".to_string(), |l| l.to_string()))]
    MetadataField {
        /// The file.
        path: PathBuf,
        /// 1-based line, when found.
        line: Option<usize>,
        /// The field.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A trial's CSV is malformed.
    #[error("{}:{line}:{column}: {problem}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line (the header is line 1).
        line: usize,
        /// 1-based column (field number; 0 when the problem is not in one field).
        column: usize,
        /// What is wrong.
        problem: CsvProblem,
    },
}

impl RecordingError {
    /// The line of a CSV or metadata error, if it has one.
    pub fn line(&self) -> Option<usize> {
        match self {
            RecordingError::Csv { line, .. } | RecordingError::Metadata { line, .. } => Some(*line),
            RecordingError::MetadataField { line, .. } => *line,
            RecordingError::Io { .. } => None,
        }
    }
}

/// Errors of `carve synth` and of the validation run.
#[derive(Debug, thiserror::Error)]
pub enum HarnessError {
    /// A scenario could not be loaded or prepared.
    #[error(transparent)]
    Scenario(#[from] carve_scenario::ScenarioError),
    /// A recording could not be read or written.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// A run failed.
    #[error("{}: run failed: {source}", path.display())]
    Run {
        /// The scenario.
        path: PathBuf,
        /// What the run loop reported.
        source: carve_ride::RideError,
    },
    /// A truth scenario lacks its sensor section.
    #[error("{}: not a truth scenario: it has no `sensor` section (docs/recordings.md)", .0.display())]
    NotTruth(PathBuf),
    /// A recording set is of another board than the scenario it is compared with.
    #[error(
        "recording set {} is of board `{recorded}`, but scenario {} rides board `{simulated}`: \
         refusing to compare different boards",
        set.display(),
        scenario.display()
    )]
    BoardMismatch {
        /// The set's folder.
        set: PathBuf,
        /// Its board.
        recorded: String,
        /// The scenario.
        scenario: PathBuf,
        /// The scenario's board.
        simulated: String,
    },
    /// Bad arguments or data that make the comparison impossible.
    #[error("{0}")]
    Invalid(String),
    /// Writing an output failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A figure could not be made.
    #[error(transparent)]
    Plot(#[from] carve_plot::PlotError),
}
