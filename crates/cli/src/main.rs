//! The `carve` command: the user's door to carve.
//!
//! Each subcommand lives in its own module (`board_cmd`, later `run_cmd`, ...); this file
//! only parses the command line and dispatches.

use std::fmt::Display;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod board_cmd;
mod diagnose_cmd;
mod output;
mod run_cmd;
mod sweep_cmd;
mod synth_cmd;

/// carve: a rigid miniature snowboard riding DEM snow or a linear spring snow model.
#[derive(Debug, Parser)]
#[command(name = "carve", version, about)]
struct Cli {
    /// What to do.
    #[command(subcommand)]
    command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
enum Command {
    /// Build a board from a RON board file and write its mesh (STL), drawing (SVG) and
    /// mass properties (JSON).
    Board(board_cmd::BoardArgs),
    /// Run a scenario (board on a snow model) and write `timeseries.csv` and
    /// `summary.json`.
    Run(run_cmd::RunArgs),
    /// Make a synthetic recording set from a truth scenario (scenario plus sensor and
    /// scatter sections): N trials, deterministic from the seed, marked synthetic.
    Synth(synth_cmd::SynthArgs),
    /// Compare a scenario with recordings: locate where they part, attribute the gap to
    /// a catalogue of missing physics, refit, and write the report and the refitted
    /// scenario.
    Diagnose(diagnose_cmd::DiagnoseArgs),
    /// Run a design sweep (a base scenario and axes of boards, board fields and scenario
    /// fields) locally across points or as a Slurm job array, and gather `results.csv`
    /// and plots.
    Sweep(sweep_cmd::SweepArgs),
    /// One point of a sweep directory (a Slurm array task's work).
    #[command(hide = true)]
    SweepPoint(sweep_cmd::SweepPointArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Board(args) => finish(board_cmd::run(&args)),
        Command::Run(args) => finish(run_cmd::run(&args)),
        Command::Synth(args) => finish(synth_cmd::run(&args)),
        Command::Diagnose(args) => finish(diagnose_cmd::run(&args)),
        Command::Sweep(args) => finish(sweep_cmd::run(&args)),
        Command::SweepPoint(args) => finish(sweep_cmd::run_point(&args)),
    }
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
