//! What can stop a diagnosis before it reaches a verdict.

use std::path::PathBuf;

/// Why `carve diagnose` could not run. Limits of judgement (too few trials, a channel a
/// candidate needs) are not errors: they are stated in the report's verdict.
#[derive(Debug, thiserror::Error)]
pub enum DiagnoseError {
    /// The scenario file could not be read, parsed or prepared.
    #[error(transparent)]
    Scenario(#[from] carve_scenario::ScenarioError),
    /// The recording set could not be read.
    #[error(transparent)]
    Recording(#[from] carve_harness::RecordingError),
    /// A simulation or the harness failed.
    #[error(transparent)]
    Harness(#[from] carve_harness::HarnessError),
    /// The recordings belong to another board than the scenario's.
    #[error(
        "{}: recordings of board `{recorded}` cannot diagnose scenario {} of board `{simulated}`",
        recordings.display(), scenario.display()
    )]
    BoardMismatch {
        /// The recording set.
        recordings: PathBuf,
        /// The scenario file.
        scenario: PathBuf,
        /// Board named in the recordings' metadata.
        recorded: String,
        /// Board of the scenario.
        simulated: String,
    },
    /// The scenario's board file could not be read.
    #[error("{}: board: {message}", scenario.display())]
    Board {
        /// The scenario file.
        scenario: PathBuf,
        /// What failed.
        message: String,
    },
    /// An option is out of range.
    #[error("option `{name}` = {value}: {valid}")]
    Option {
        /// The option.
        name: &'static str,
        /// Its value.
        value: String,
        /// What would be valid.
        valid: String,
    },
    /// An effect name given on the command line is not in the catalogue.
    #[error("unknown effect `{0}`; the catalogue has: {1}")]
    UnknownEffect(String, String),
    /// A simulation thread failed in a way that left shared state unusable.
    #[error("internal error: {0}")]
    Internal(String),
    /// An output could not be written.
    #[error("{}: {message}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}
