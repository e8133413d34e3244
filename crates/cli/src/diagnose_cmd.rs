//! `carve diagnose SCENARIO --recordings DIR --out DIR`: where and why a scenario's runs
//! leave its recordings, which missing physics explains it, and the refitted scenario
//! (`docs/diagnosis.md`). With several scenarios, one `--recordings` each in the same
//! order, the boards are diagnosed at once: the snow's and the air's parameters shared,
//! each board's centre of gravity its own (`docs/diagnosis.md`, "Several boards").

use std::path::PathBuf;
use std::time::Instant;

use carve_diagnose::{BoardCase, DiagnoseError, Effect, Options, Verdict};

/// Arguments of `carve diagnose`.
#[derive(Debug, clap::Args)]
pub struct DiagnoseArgs {
    /// The base scenario: what was simulated (RON, as for `carve run`). Several, one per
    /// board, for a diagnosis of several boards at once.
    #[arg(required = true, num_args = 1..)]
    pub scenario: Vec<PathBuf>,
    /// The recording set to compare with (`docs/recordings.md`); repeated, one per
    /// scenario in the same order, for several boards.
    #[arg(long, required = true)]
    pub recordings: Vec<PathBuf>,
    /// Output folder for report.json, report.md, before_after.png/.svg and
    /// refitted.ron; created if missing. Must be empty unless `--force` is given.
    #[arg(long)]
    pub out: PathBuf,
    /// Write into a non-empty output folder (its report files are overwritten).
    #[arg(long)]
    pub force: bool,
    /// The candidate effects to consider, comma-separated (default: the whole
    /// catalogue: drag, speed_friction, static_friction, static_decay, friction,
    /// damping, stiffness, slope_angle, cog_x, cog_y, time_offset, plastic, marker_z, and
    /// on a DEM scenario the bed's own particle_friction, base_friction,
    /// particle_stiffness, particle_damping, rolling_resistance: each value of the
    /// particles' stiffness and damping settles a bed; the frictions ride the base's
    /// settled bed).
    #[arg(long, value_delimiter = ',')]
    pub effects: Vec<String>,
    /// Spacing of the compared time grid, s.
    #[arg(long, default_value_t = 0.01)]
    pub grid_step: f64,
    /// Significance level of the held-out test.
    #[arg(long, default_value_t = 0.01)]
    pub alpha: f64,
    /// Measure the sinkage Z from the board's height at rest, as X and Y are: for
    /// recordings whose snow surface is not at the base scenario's z = 0 (recordings
    /// made on a DEM bed diagnosed with the linear spring model; a camera origin off the
    /// snow). Only the change of sinkage after release is then compared.
    #[arg(long)]
    pub align_z: bool,
    /// Folder of the run cache: finished forward runs are reused from it on a re-run
    /// and new ones stored there (relative to the working directory; keyed by the
    /// resolved scenario, the observation and the build, `docs/diagnosis.md`).
    #[arg(long, default_value = carve_diagnose::runcache::DEFAULT_DIR)]
    pub run_cache: PathBuf,
    /// Simulate every forward run, reading and writing no run cache.
    #[arg(long)]
    pub no_run_cache: bool,
    /// Average every model run over N runs from seeded draws of the trials' release
    /// scatter (the same draws for every setting), for a model whose single runs are
    /// chaotic in its parameters (a poured DEM bed: `docs/diagnosis.md`, "Ensemble
    /// runs"). Costs N times the runs. 0: one nominal run per setting.
    #[arg(long, default_value_t = 0)]
    pub ensemble: usize,
    /// Seed of the ensemble's draws.
    #[arg(long, default_value_t = carve_harness::ensemble::EnsembleOptions::default().seed)]
    pub ensemble_seed: u64,
}

/// What can go wrong in `carve diagnose`.
#[derive(Debug, thiserror::Error)]
pub enum DiagnoseCmdError {
    /// Reading, simulating or writing failed.
    #[error(transparent)]
    Diagnose(#[from] DiagnoseError),
    /// The output folder is not usable.
    #[error(transparent)]
    Out(#[from] crate::output::OutputError),
    /// The scenarios and recording sets do not pair up.
    #[error(
        "{scenarios} scenarios and {recordings} --recordings: give one recording set per \
         scenario, in the same order"
    )]
    Pairs {
        /// Scenarios given.
        scenarios: usize,
        /// Recording sets given.
        recordings: usize,
    },
}

/// Runs `carve diagnose`.
pub fn run(args: &DiagnoseArgs) -> Result<(), DiagnoseCmdError> {
    if args.scenario.len() != args.recordings.len() || args.scenario.is_empty() {
        return Err(DiagnoseCmdError::Pairs {
            scenarios: args.scenario.len(),
            recordings: args.recordings.len(),
        });
    }
    let mut opts = Options::new(&args.scenario[0], &args.recordings[0]);
    if !args.effects.is_empty() {
        opts.effects = args
            .effects
            .iter()
            .map(|k| {
                Effect::from_key(k.trim()).ok_or_else(|| {
                    DiagnoseError::UnknownEffect(k.clone(), carve_diagnose::catalogue::keys())
                })
            })
            .collect::<Result<_, _>>()?;
    }
    opts.observe.grid_step_s = args.grid_step;
    opts.alpha = args.alpha;
    opts.observe.align_z = args.align_z;
    opts.run_cache = (!args.no_run_cache).then(|| args.run_cache.clone());
    opts.ensemble_runs = args.ensemble;
    opts.ensemble_seed = args.ensemble_seed;
    crate::output::check(&args.out, args.force)?;
    let started = Instant::now();
    if args.scenario.len() > 1 {
        return run_boards(args, &opts, started);
    }
    let d = carve_diagnose::diagnose(&opts, &mut |line| eprintln!("{line}"))?;
    crate::output::prepare(&args.out, args.force)?;
    let files = carve_diagnose::report::write_outputs(&d, &args.out)?;
    let head = headline(
        d.verdict,
        d.residual_mismatch,
        d.smoothness.iter().any(|m| !m.smooth),
        opts.ensemble_runs > 1,
    );
    println!(
        "{}: {head} ({} simulations, {} of them from the run cache; {:.1} s)\n{}\nwrote {}",
        d.board,
        d.simulations,
        d.simulations - d.simulated,
        started.elapsed().as_secs_f64(),
        d.verdict_text,
        files
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    for n in &d.not_judged {
        let what = n.effect.map(|e| e.key()).unwrap_or("verdict");
        eprintln!("not judged: {what}: {}", n.reason);
    }
    Ok(())
}

/// The verdict in a few words, for the first line the command prints, read as the
/// verdict's text reads it: a partial answer (`residual`: the refit leaves a held-out
/// loss beyond the scatter) says more is missing, unless the runs are chaotic (the
/// value is not to be trusted) or averaged over an `ensemble` (the residual may be its
/// noise); a mismatch the fit could not follow is not physics outside the catalogue.
fn headline(verdict: Verdict, residual: bool, chaotic: bool, ensemble: bool) -> &'static str {
    match verdict {
        Verdict::MissingPhysics if residual && ensemble => {
            "missing physics found (a residual the ensemble's noise may explain)"
        }
        Verdict::MissingPhysics if residual && chaotic => {
            "missing physics found, not to be trusted (chaotic runs)"
        }
        Verdict::MissingPhysics if residual => "missing physics found, in part (more is missing)",
        Verdict::MissingPhysics => "missing physics found",
        Verdict::None => "no significant missing physics",
        Verdict::Unexplained if chaotic => "unexplained mismatch: beyond the fit (chaotic runs)",
        Verdict::Unexplained => "unexplained mismatch: outside the catalogue",
        Verdict::NotJudged => "not judged",
    }
}

/// `carve diagnose` over several boards at once.
fn run_boards(
    args: &DiagnoseArgs,
    opts: &Options,
    started: Instant,
) -> Result<(), DiagnoseCmdError> {
    let cases: Vec<BoardCase> = args
        .scenario
        .iter()
        .zip(&args.recordings)
        .map(|(s, r)| BoardCase {
            scenario: s.clone(),
            recordings: r.clone(),
        })
        .collect();
    let d = carve_diagnose::diagnose_boards(&cases, opts, &mut |line| eprintln!("{line}"))?;
    crate::output::prepare(&args.out, args.force)?;
    let files = carve_diagnose::boards::write_boards_outputs(&d, &args.out)?;
    println!(
        "{}: {} ({} simulations, {} of them from the run cache; {:.1} s)\n{}\nwrote {}",
        d.boards
            .iter()
            .map(|b| b.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        headline(
            d.verdict,
            d.residual_mismatch,
            false,
            opts.ensemble_runs > 1
        ),
        d.simulations,
        d.simulations - d.simulated,
        started.elapsed().as_secs_f64(),
        d.verdict_text,
        files
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    for (e, why) in &d.not_judged {
        eprintln!("not judged: {}: {why}", e.key());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_partial_answer_never_reads_as_a_full_one() {
        let full = headline(Verdict::MissingPhysics, false, false, false);
        for (chaotic, ensemble) in [(false, false), (true, false), (false, true), (true, true)] {
            let part = headline(Verdict::MissingPhysics, true, chaotic, ensemble);
            assert_ne!(part, full);
            // Only a residual that neither chaos nor an ensemble's noise can account
            // for is called more missing physics.
            assert_eq!(part.contains("more is missing"), !chaotic && !ensemble);
        }
        // The reading of the verdict's text is kept apart from the reading of the fit.
        assert_ne!(
            headline(Verdict::Unexplained, false, true, false),
            headline(Verdict::Unexplained, false, false, false)
        );
    }
}
