//! The `carve` command: the user's door to carve.
//!
//! Each subcommand lives in its own module (`board_cmd`, `run_cmd`, ...) or, for the
//! jobs `cargo xtask` runs too (`validate`, `calibrate`, `bench`), in `carve-jobs`; this
//! file only parses the command line and dispatches. Every subcommand takes
//! `--threads N` (the solver's worker threads; results do not depend on it).

use std::fmt::Display;
use std::process::ExitCode;

use carve_jobs::{JobError, Threads};
use clap::{Parser, Subcommand};

mod board_cmd;
mod checkpoint;
mod diagnose_cmd;
mod output;
mod run_cmd;
mod sweep_cmd;
mod synth_cmd;
mod vtk_series;

/// carve: a rigid miniature snowboard riding DEM snow or a linear spring snow model.
#[derive(Debug, Parser)]
#[command(name = "carve", version, about)]
struct Cli {
    /// What to do.
    #[command(subcommand)]
    command: Command,
}

/// The subcommands. Those defined in another module get `--threads` here.
#[derive(Debug, Subcommand)]
enum Command {
    /// Build a board from a RON board file and write its mesh (STL), drawing (SVG) and
    /// mass properties (JSON).
    Board {
        #[command(flatten)]
        args: board_cmd::BoardArgs,
        #[command(flatten)]
        threads: Threads,
    },
    /// Run a scenario (board on a snow model) and write `timeseries.csv` and
    /// `summary.json` (and, with `--vtk-every`, a ParaView time series).
    Run(run_cmd::RunArgs),
    /// Make a synthetic recording set from a truth scenario (scenario plus sensor and
    /// scatter sections): N trials, deterministic from the seed, marked synthetic.
    Synth {
        #[command(flatten)]
        args: synth_cmd::SynthArgs,
        #[command(flatten)]
        threads: Threads,
    },
    /// Compare a scenario with recordings: locate where they part, attribute the gap to
    /// a catalogue of missing physics, refit, and write the report and the refitted
    /// scenario.
    Diagnose {
        #[command(flatten)]
        args: diagnose_cmd::DiagnoseArgs,
        #[command(flatten)]
        threads: Threads,
    },
    /// The three paper boards on both snow models against recorded runs: writes
    /// report.md, summary.json and the Figure 9 and 10 style figures.
    Validate(carve_jobs::validate::ValidateArgs),
    /// Fit the DEM snow's contact parameters to an angle-of-repose test: writes the
    /// material file and a report.
    Calibrate(carve_jobs::calibrate::CalibrateArgs),
    /// Solver throughput on fixed cases, one JSON object per line on stdout.
    Bench(carve_jobs::bench::BenchArgs),
    /// Run a design sweep (a base scenario and axes of boards, board fields and scenario
    /// fields) locally across points or as a Slurm job array, and gather `results.csv`
    /// and plots.
    Sweep {
        #[command(flatten)]
        args: sweep_cmd::SweepArgs,
        #[command(flatten)]
        threads: Threads,
    },
    /// One point of a sweep directory (a Slurm array task's work).
    #[command(hide = true)]
    SweepPoint {
        #[command(flatten)]
        args: sweep_cmd::SweepPointArgs,
        #[command(flatten)]
        threads: Threads,
    },
}

fn main() -> ExitCode {
    carve_jobs::paths::install_cache_root();
    let cli = Cli::parse();
    match cli.command {
        Command::Board { args, threads } => on(threads, || board_cmd::run(&args)),
        Command::Run(args) => {
            let result = args
                .threads
                .install(|| run_cmd::run(&args).map_err(Failure::Command));
            // A run stopped by Ctrl-C (with its checkpoint) ends as a process ended by
            // SIGINT does, 128 + 2, so scripts see it was not finished.
            let interrupted = matches!(
                result,
                Err(Failure::Command(run_cmd::RunCmdError::Interrupted { .. }))
            );
            let code = finish(result);
            if interrupted {
                ExitCode::from(130)
            } else {
                code
            }
        }
        Command::Synth { args, threads } => on(threads, || synth_cmd::run(&args)),
        Command::Diagnose { args, threads } => on(threads, || diagnose_cmd::run(&args)),
        Command::Validate(args) => finish(carve_jobs::validate::run(&args)),
        Command::Calibrate(args) => finish(carve_jobs::calibrate::run(&args)),
        Command::Bench(args) => finish(carve_jobs::bench::run(&args)),
        Command::Sweep { args, threads } => on(threads, || sweep_cmd::run(&args)),
        Command::SweepPoint { args, threads } => on(threads, || sweep_cmd::run_point(&args)),
    }
}

/// An error of a subcommand or of its thread pool.
enum Failure<E> {
    /// The subcommand failed.
    Command(E),
    /// The pool could not be built.
    Job(JobError),
}

impl<E> From<JobError> for Failure<E> {
    fn from(e: JobError) -> Self {
        Failure::Job(e)
    }
}

impl<E: Display> Display for Failure<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Command(e) => e.fmt(f),
            Failure::Job(e) => e.fmt(f),
        }
    }
}

/// Runs a subcommand on the thread count asked for.
fn on<E: Display + Send>(threads: Threads, job: impl FnOnce() -> Result<(), E> + Send) -> ExitCode {
    finish(threads.install(|| job().map_err(Failure::Command)))
}

/// Prints an error (if any) to stderr and turns the result into an exit code.
fn finish<E: Display>(result: Result<(), E>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
