//! `carve synth TRUTH.ron --trials N --seed S --out DIR`: a synthetic recording set
//! from a truth scenario (`docs/recordings.md`).

use std::path::PathBuf;
use std::time::Instant;

use carve_harness::HarnessError;

/// Arguments of `carve synth`.
#[derive(Debug, clap::Args)]
pub struct SynthArgs {
    /// The truth scenario: an ordinary scenario file with `sensor` and (optionally)
    /// `scatter` sections (see `scenarios/truth/`).
    pub truth: PathBuf,
    /// Number of trials.
    #[arg(long, default_value_t = 5)]
    pub trials: usize,
    /// Seed of the scatter and the sensor noise: the same seed gives the same files.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder for `metadata.json` and `trial-K.csv`; created if missing. Must be
    /// empty unless `--force` is given.
    #[arg(long)]
    pub out: PathBuf,
    /// Write into a non-empty output folder (its set files are overwritten).
    #[arg(long)]
    pub force: bool,
}

/// What can go wrong in `carve synth`.
#[derive(Debug, thiserror::Error)]
pub enum SynthCmdError {
    /// The truth scenario, a run or the writing failed.
    #[error(transparent)]
    Harness(#[from] HarnessError),
    /// The output folder is not usable.
    #[error(transparent)]
    Out(#[from] crate::output::OutputError),
}

fn check_out(args: &SynthArgs) -> Result<(), SynthCmdError> {
    Ok(crate::output::prepare(&args.out, args.force)?)
}

/// Runs `carve synth`.
pub fn run(args: &SynthArgs) -> Result<(), SynthCmdError> {
    if args.trials == 0 {
        return Err(HarnessError::Invalid("--trials must be at least 1".into()).into());
    }
    // Check the truth scenario before touching the output folder.
    let scenario = carve_scenario::load(&args.truth).map_err(HarnessError::from)?;
    if scenario.sensor.is_none() {
        return Err(HarnessError::NotTruth(args.truth.clone()).into());
    }
    check_out(args)?;
    let started = Instant::now();
    let summary = carve_harness::synth::synthesise_with(
        &args.truth,
        args.trials,
        args.seed,
        &args.out,
        &mut |line| eprintln!("synth: {line}"),
    )?;
    let ends: Vec<String> = summary
        .end_positions
        .iter()
        .map(|p| format!("({:.3} m, {:.1} mm)", p.x, p.y * 1e3))
        .collect();
    eprintln!(
        "{}: {} SYNTHETIC trials of {} (seed {}) in {:.2} s; ends at {}; wrote {}",
        args.truth.display(),
        args.trials,
        summary.meta.board,
        args.seed,
        started.elapsed().as_secs_f64(),
        ends.join(", "),
        args.out.display()
    );
    Ok(())
}
