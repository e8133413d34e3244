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
    /// The last line has no final newline: the file was most likely cut while being
    /// written or copied (a number cut short still parses), so it is not trusted.
    #[error(
        "the last line has no final newline: the file looks cut short (a number cut inside \
         still parses); re-export or re-copy it, or end the line if it is complete"
    )]
    NoFinalNewline,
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
    /// A file could not be written (the error names it, the step and the cause); no
    /// partial file was left under its name.
    #[error(transparent)]
    Write(#[from] carve_io::WriteError),
    /// A file is larger than the reader accepts: it would exhaust memory.
    #[error(
        "{}: {size} bytes, more than the {limit} bytes a {what} may have (about {estimate}); \
         refusing to read it",
        path.display()
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size, bytes.
        size: u64,
        /// The limit, bytes.
        limit: u64,
        /// What kind of file.
        what: &'static str,
        /// What the size would mean (rows, seconds of recording).
        estimate: String,
    },
    /// A trial is much shorter than the others of its set: a file cut at a line end, or a
    /// trial stopped early. It would shrink the window every trial is compared over.
    #[error(
        "{}:{line}: trial `{id}` spans {span_s:.3} s of camera frames, the set's median is \
         {median_s:.3} s (a trial under {ratio} of the median is refused): a file cut short? \
         Re-export it, or remove it from metadata.json's `trials` to validate without it",
        path.display()
    )]
    ShortTrial {
        /// The trial's CSV.
        path: PathBuf,
        /// Its last line (where the cut would be).
        line: usize,
        /// The trial's id.
        id: String,
        /// Its camera span, s.
        span_s: f64,
        /// The median span of the set's trials, s.
        median_s: f64,
        /// The ratio below which a trial is refused.
        ratio: f64,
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
            RecordingError::ShortTrial { line, .. } => Some(*line),
            RecordingError::Io { .. }
            | RecordingError::Write(_)
            | RecordingError::TooLarge { .. } => None,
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
    /// An output file could not be written (the error names it, the step and the
    /// cause); no partial file was left under its name.
    #[error(transparent)]
    Write(#[from] carve_io::WriteError),
    /// A figure could not be made.
    #[error(transparent)]
    Plot(#[from] carve_plot::PlotError),
}
