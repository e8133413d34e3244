//! Project tasks: `cargo xtask bench`, `bed-study`, `calibrate`, `validate` and
//! `diagnose`.
//!
//! `bench`, `calibrate` and `validate` are thin calls of the jobs in `carve-jobs` with
//! the same clap arguments as `carve bench`, `carve calibrate` and `carve validate`;
//! `diagnose` runs `carve diagnose` on the shipped cases and `bed-study` the bed study
//! (their own modules). Every task takes `--threads N`.

mod bed_study;
mod diagnose;

use std::process::ExitCode;

use carve_jobs::{bench::BenchArgs, calibrate::CalibrateArgs, validate::ValidateArgs, Threads};
use clap::Parser;

/// Project tasks (run as `cargo xtask TASK`).
#[derive(Debug, Parser)]
#[command(name = "xtask", bin_name = "cargo xtask", about, after_help = after_help())]
enum Task {
    /// Solver throughput on fixed cases, one JSON object per line on stdout
    /// (docs/bench/README.md); the same as `carve bench`.
    Bench(BenchArgs),
    /// Fit the DEM snow to an angle-of-repose test (docs/calibration.md); the same as
    /// `carve calibrate`.
    Calibrate(CalibrateArgs),
    /// The three paper boards on both snow models against recorded runs
    /// (docs/recordings.md); the same as `carve validate`.
    Validate(ValidateArgs),
    /// `carve diagnose` on the shipped cases (docs/diagnosis.md; `cargo xtask diagnose
    /// --help`).
    #[command(disable_help_flag = true)]
    Diagnose {
        /// The task's own arguments, and `--threads N`.
        #[arg(allow_hyphen_values = true, trailing_var_arg = true, num_args = 0..)]
        args: Vec<String>,
    },
    /// The three boards on each reading of the bed (docs/bed-study.md; `cargo xtask
    /// bed-study --help`).
    #[command(name = "bed-study", disable_help_flag = true)]
    BedStudy {
        /// The task's own arguments, and `--threads N`.
        #[arg(allow_hyphen_values = true, trailing_var_arg = true, num_args = 0..)]
        args: Vec<String>,
    },
}

fn after_help() -> String {
    format!("{}\n\n{}", bed_study::USAGE, diagnose::USAGE)
}

/// Takes `--threads N` out of a task's own arguments.
fn take_threads(args: &[String]) -> Result<(Threads, Vec<String>), String> {
    let mut rest = Vec::with_capacity(args.len());
    let mut threads = Threads::default();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "--threads" {
            let v = it.next().ok_or("--threads needs a value")?;
            let n: u16 = v
                .parse()
                .ok()
                .filter(|&n| n > 0)
                .ok_or(format!("--threads: '{v}' is not a positive whole number"))?;
            threads.threads = Some(n);
        } else {
            rest.push(a.clone());
        }
    }
    Ok((threads, rest))
}

/// Runs a hand-parsed task on the thread count its arguments ask for.
fn hand_parsed(
    name: &str,
    args: &[String],
    task: impl FnOnce(&[String]) -> Result<(), String> + Send,
) -> ExitCode {
    let result = take_threads(args).and_then(|(threads, rest)| {
        threads
            .install(|| task(&rest).map_err(Failure::Task))
            .map_err(|e| e.to_string())
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask {name}: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A hand-parsed task's failure, or its thread pool's.
enum Failure {
    Task(String),
    Job(carve_jobs::JobError),
}

impl From<carve_jobs::JobError> for Failure {
    fn from(e: carve_jobs::JobError) -> Self {
        Failure::Job(e)
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Task(e) => e.fmt(f),
            Failure::Job(e) => e.fmt(f),
        }
    }
}

fn main() -> ExitCode {
    carve_jobs::paths::install_cache_root();
    let (name, result) = match Task::parse() {
        Task::Bench(args) => ("bench", carve_jobs::bench::run(&args)),
        Task::Calibrate(args) => ("calibrate", carve_jobs::calibrate::run(&args)),
        Task::Validate(args) => ("validate", carve_jobs::validate::run(&args)),
        Task::Diagnose { args } => return hand_parsed("diagnose", &args, diagnose::run),
        Task::BedStudy { args } => return hand_parsed("bed-study", &args, bed_study::run),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask {name}: {e}");
            ExitCode::FAILURE
        }
    }
}
