//! `carve diagnose SCENARIO --recordings DIR --out DIR`: where and why a scenario's runs
//! leave its recordings, which missing physics explains it, and the refitted scenario
//! (`docs/diagnosis.md`).

use std::path::PathBuf;
use std::time::Instant;

use carve_diagnose::{DiagnoseError, Effect, Options, Verdict};

/// Arguments of `carve diagnose`.
#[derive(Debug, clap::Args)]
pub struct DiagnoseArgs {
    /// The base scenario: what was simulated (RON, as for `carve run`).
    pub scenario: PathBuf,
    /// The recording set to compare with (`docs/recordings.md`).
    #[arg(long)]
    pub recordings: PathBuf,
    /// Output folder for report.json, report.md, before_after.png/.svg and
    /// refitted.ron; created if missing. Must be empty unless `--force` is given.
    #[arg(long)]
    pub out: PathBuf,
    /// Write into a non-empty output folder (its report files are overwritten).
    #[arg(long)]
    pub force: bool,
    /// The candidate effects to consider, comma-separated (default: the whole
    /// catalogue: drag, speed_friction, friction, damping, slope_angle, cog_x, cog_y,
    /// time_offset, plastic).
    #[arg(long, value_delimiter = ',')]
    pub effects: Vec<String>,
    /// Spacing of the compared time grid, s.
    #[arg(long, default_value_t = 0.01)]
    pub grid_step: f64,
    /// Significance level of the held-out test.
    #[arg(long, default_value_t = 0.01)]
    pub alpha: f64,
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
}

/// Runs `carve diagnose`.
pub fn run(args: &DiagnoseArgs) -> Result<(), DiagnoseCmdError> {
    let mut opts = Options::new(&args.scenario, &args.recordings);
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
    crate::output::check(&args.out, args.force)?;
    let started = Instant::now();
    let d = carve_diagnose::diagnose(&opts, &mut |line| eprintln!("{line}"))?;
    crate::output::prepare(&args.out, args.force)?;
    let files = carve_diagnose::report::write_outputs(&d, &args.out)?;
    let head = match d.verdict {
        Verdict::MissingPhysics => "missing physics found",
        Verdict::None => "no significant missing physics",
        Verdict::Unexplained => "unexplained mismatch: outside the catalogue",
        Verdict::NotJudged => "not judged",
    };
    println!(
        "{}: {head} ({} simulations, {:.1} s)\n{}\nwrote {}",
        d.board,
        d.simulations,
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
