//! Errors of sweeps.

use std::path::PathBuf;

fn at_line(l: &Option<usize>) -> String {
    l.map_or("?".to_string(), |l| l.to_string())
}

/// Everything that can go wrong planning, running, submitting or gathering a sweep.
/// Errors about the sweep file name the file, the line and the axis's field.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file or directory could not be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file or directory.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The sweep file is not valid RON for a [`crate::SweepFile`].
    #[error("{}:{line}:{col}: {message}", path.display())]
    Parse {
        /// The sweep file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What ron reported.
        message: String,
    },
    /// The sweep has no axes.
    #[error("{}: field `axes` is empty: a sweep needs at least one axis", path.display())]
    NoAxes {
        /// The sweep file.
        path: PathBuf,
    },
    /// An axis has no values.
    #[error("{}:{}: axis `{field}` has no values: an axis needs at least one", path.display(), at_line(.line))]
    EmptyAxis {
        /// The sweep file.
        path: PathBuf,
        /// 1-based line of the axis, when it could be located.
        line: Option<usize>,
        /// The axis's field.
        field: String,
    },
    /// Two axes name the same field.
    #[error("{}:{}: axis `{field}` appears twice", path.display(), at_line(.line))]
    DuplicateAxis {
        /// The sweep file.
        path: PathBuf,
        /// 1-based line of the axis.
        line: Option<usize>,
        /// The field.
        field: String,
    },
    /// An axis names a field the scenario or board does not have.
    #[error("{}:{}: axis `{field}`: {detail}", path.display(), at_line(.line))]
    UnknownField {
        /// The sweep file.
        path: PathBuf,
        /// 1-based line of the axis.
        line: Option<usize>,
        /// The axis's field.
        field: String,
        /// Which segment does not exist, where, and the names that exist there: "the
        /// scenario's `snow` has no field `Dem`; it has `LinearSpring`".
        detail: String,
    },
    /// An axis value cannot be set on its field (wrong type, out of range, a field
    /// inside a `None`).
    #[error("{}:{}: axis `{field}` = {value}: {reason}", path.display(), at_line(.line))]
    BadValue {
        /// The sweep file.
        path: PathBuf,
        /// 1-based line of the axis.
        line: Option<usize>,
        /// The axis's field.
        field: String,
        /// The value.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// The axes of a `List` sweep have different lengths.
    #[error("{}: combine: List needs axes of one length; {detail}", path.display())]
    ListLengths {
        /// The sweep file.
        path: PathBuf,
        /// The axes and their lengths.
        detail: String,
    },
    /// The sweep has more points than [`crate::MAX_POINTS`] and was not forced.
    #[error(
        "{}: {count} points, more than the limit of {limit}; pass --force to run them anyway",
        path.display()
    )]
    TooManyPoints {
        /// The sweep file.
        path: PathBuf,
        /// How many points the axes make.
        count: u128,
        /// The limit.
        limit: usize,
    },
    /// The base scenario (or its board) is unreadable or invalid.
    #[error("base scenario: {0}")]
    Base(Box<carve_scenario::ScenarioError>),
    /// The base scenario's board file is unreadable or invalid.
    #[error("base board: {0}")]
    BaseBoard(Box<carve_board::BoardError>),
    /// A resolved point is not a valid scenario or board.
    #[error("{}: point {index} ({values}): {message}", path.display())]
    PointInvalid {
        /// The sweep file.
        path: PathBuf,
        /// The point's index.
        index: usize,
        /// The point's axis values, `field = value, ...`.
        values: String,
        /// What the scenario or board check reported.
        message: String,
    },
    /// A point's run could not be prepared (its scenario, board or snow model); the
    /// scenario crate's message names the file.
    #[error("{source}")]
    Prepare {
        /// The point's scenario file.
        path: PathBuf,
        /// What the scenario crate reported.
        source: Box<carve_scenario::ScenarioError>,
    },
    /// A point's run failed.
    #[error("{}: run: {source}", path.display())]
    Run {
        /// The point's scenario file.
        path: PathBuf,
        /// What the run loop reported.
        source: Box<carve_ride::RideError>,
    },
    /// A sweep directory's `sweep.json` is missing or unreadable.
    #[error("{}: not a sweep plan: {message}", path.display())]
    Manifest {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A point index outside the plan.
    #[error("{}: no point {index}: the plan has {count} points", path.display())]
    NoSuchPoint {
        /// The plan file.
        path: PathBuf,
        /// The index asked for.
        index: usize,
        /// How many points there are.
        count: usize,
    },
    /// A figure could not be drawn.
    #[error("plot: {0}")]
    Plot(#[from] carve_plot::PlotError),
    /// A Slurm command is not on the PATH.
    #[error(
        "`{program}` not found on the PATH: --slurm needs a Slurm client (docs/cluster.md); nothing was written or submitted"
    )]
    NoSlurm {
        /// The program looked for (`sbatch`).
        program: String,
    },
    /// A `--time` or `--mem` value Slurm would not accept.
    #[error("--{option} {value}: {reason}")]
    SlurmOption {
        /// The option.
        option: String,
        /// The value given.
        value: String,
        /// The accepted forms.
        reason: String,
    },
    /// `sbatch` (or `squeue`) failed.
    #[error("{command} failed ({status}): {stderr}")]
    Slurm {
        /// The command line.
        command: String,
        /// Its exit status.
        status: String,
        /// Its standard error.
        stderr: String,
    },
    /// Waiting for the job array took longer than allowed.
    #[error("job {job} not finished after {waited_s} s ({pending} points pending); gather later with --gather")]
    WaitTimeout {
        /// The Slurm job id.
        job: String,
        /// Seconds waited.
        waited_s: u64,
        /// Points without a result.
        pending: usize,
    },
}

impl From<carve_scenario::ScenarioError> for SweepError {
    fn from(e: carve_scenario::ScenarioError) -> Self {
        SweepError::Base(Box::new(e))
    }
}

impl From<carve_board::BoardError> for SweepError {
    fn from(e: carve_board::BoardError) -> Self {
        SweepError::BaseBoard(Box::new(e))
    }
}
