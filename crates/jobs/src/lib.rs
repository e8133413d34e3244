//! carve-jobs: the jobs a carve user runs most, as library functions with their
//! command-line arguments (clap), so that the `carve` binary (`carve validate`,
//! `carve calibrate`, `carve bench`) and `cargo xtask` run the same code with the same
//! flags.
//!
//! - [`validate`]: the three-board comparison against recorded runs
//!   (`carve_harness::validate`), `docs/recordings.md`.
//! - [`calibrate`]: the DEM snow's friction fitted to an angle of repose
//!   (`carve_calibrate`), `docs/calibration.md`.
//! - [`bench`](mod@bench): solver throughput on fixed cases, one JSON object per line,
//!   `docs/bench/README.md`.
//! - [`paths`]: where the shipped scenarios, recordings and the DEM bed cache are found
//!   when a path is not given (not the working directory).
//! - [`Threads`]: the `--threads N` option every job takes.
//!
//! Data flows one way: this crate uses the harness, the calibration and the solver;
//! nothing below it knows about it.

pub mod bench;
pub mod calibrate;
pub mod fixtures;
pub mod paths;
pub mod validate;

use std::path::PathBuf;

/// What a job can fail with. Each variant names the file (and, through the wrapped
/// error, the line and field) where the input came from a file.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The validation failed (a recording set, a scenario or an output file).
    #[error(transparent)]
    Harness(#[from] carve_harness::HarnessError),
    /// The calibration failed (its file, the simulated test or an output file).
    #[error(transparent)]
    Calibrate(#[from] carve_calibrate::CalibrateError),
    /// A scenario is unreadable or invalid.
    #[error(transparent)]
    Scenario(#[from] carve_scenario::ScenarioError),
    /// The DEM bed could not be laid, settled or loaded.
    #[error(transparent)]
    Bed(#[from] carve_bed::BedError),
    /// The solver refused or failed.
    #[error(transparent)]
    Dem(#[from] carve_dem::DemError),
    /// A board run failed.
    #[error("{}: {source}", path.display())]
    Ride {
        /// The scenario file.
        path: PathBuf,
        /// What the run loop reported.
        source: carve_ride::RideError,
    },
    /// A scenario is of the wrong kind for the job (e.g. not a DEM scenario).
    #[error("{}: {reason}", path.display())]
    WrongScenario {
        /// The scenario file.
        path: PathBuf,
        /// Why it does not fit.
        reason: String,
    },
    /// A file could not be written.
    #[error("{}: cannot write: {message}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What the writer reported.
        message: String,
    },
    /// The thread pool of `--threads` could not be built.
    #[error("--threads {threads}: {source}")]
    Threads {
        /// The requested count.
        threads: usize,
        /// What rayon reported.
        source: rayon::ThreadPoolBuildError,
    },
    /// Serialising a record failed.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// The job ran to its end but did not reach its goal (the outputs hold the best
    /// found).
    #[error("{0}")]
    NotReached(String),
}

/// The `--threads N` option: the number of worker threads the job's parallel solver
/// passes use. Results do not depend on it (the solver's sums are ordered); only the
/// wall time does. Without it rayon's default applies (`RAYON_NUM_THREADS`, else one
/// thread per core).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::Args)]
pub struct Threads {
    /// Worker threads for the solver (default: one per core, or `RAYON_NUM_THREADS`).
    /// Results do not depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub threads: Option<u16>,
}

impl Threads {
    /// Runs `job` on a pool of the requested size (or on rayon's global pool when no
    /// count was given).
    pub fn install<T, E>(&self, job: impl FnOnce() -> Result<T, E> + Send) -> Result<T, E>
    where
        T: Send,
        E: Send + From<JobError>,
    {
        match self.threads {
            None => job(),
            Some(n) => {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(n as usize)
                    .build()
                    .map_err(|source| {
                        E::from(JobError::Threads {
                            threads: n as usize,
                            source,
                        })
                    })?;
                pool.install(job)
            }
        }
    }
}
