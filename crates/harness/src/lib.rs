//! carve-harness: the validation harness of carve (`docs/recordings.md`).
//!
//! - [`recording`]: the recording format a rig produces (one CSV per trial and a
//!   `metadata.json` per set), its writer and its reader, which rejects malformed input
//!   with file, line and column ([`RecordingError`]).
//! - [`track`]: a trial or a simulated run as a board-centre trajectory with its
//!   posture maxima.
//! - [`stats`]: mean, Student t quantile (implemented here, tested against tables),
//!   95 % confidence intervals with n − 1 degrees of freedom; a seeded Gaussian stream.
//! - [`metrics`]: confidence band, fraction inside it, 0.8 s rectangle, RMSE, posture
//!   maxima against the trials' mean ± CI, and which model is closer.
//! - [`synth`]: synthetic recording sets from a truth scenario (`carve synth`).
//! - [`ensemble`]: like with like: a model run as an ensemble with the recordings'
//!   scatter, read through their rig, against the trials (the validation's check).
//! - [`runcache`]: the validation's forward runs kept on disk and taken from there on a
//!   re-run (`carve_io::runcache`).
//! - [`validate`]: the three-board comparison (`cargo xtask validate`): report.md,
//!   summary.json and the Figure 9 and Figure 10 style figures.
//!
//! Units: SI inside (m, s, rad); angles in reports and CSVs in degrees where the name
//! says `_deg`.

pub mod ensemble;
pub mod error;
pub mod metrics;
pub mod recording;
pub mod runcache;
pub mod stats;
pub mod synth;
pub mod track;
pub mod validate;

pub use error::{CsvProblem, HarnessError, RecordingError};
pub use recording::{read_set, Kind, Metadata, RecordingSet};
pub use synth::synthesise;
pub use track::{Track, TrackOptions};
