//! `carve run SCENARIO --out DIR`: runs a scenario and writes `timeseries.csv` and
//! `summary.json` (`docs/outputs.md`), with a progress bar on stderr; with
//! `--vtk-every S` also a ParaView time series (`crate::vtk_series`); with
//! `--checkpoint-every S` / `--resume`, checkpoints and their continuation
//! (`crate::checkpoint`), and Ctrl-C stops a run with a checkpoint.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use crate::output::io_err;
use std::time::Instant;

use carve_ride::RideError;
use carve_scenario::ScenarioError;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Arguments of `carve run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The RON scenario file (see `scenarios/paper/` and `crates/scenario`).
    pub scenario: PathBuf,
    /// Output directory; created if missing. Must be empty unless `--force` is given.
    #[arg(long)]
    pub out: PathBuf,
    /// Write into a non-empty output directory, overwriting `timeseries.csv` and
    /// `summary.json`.
    #[arg(long)]
    pub force: bool,
    /// Write a ParaView time series every S seconds of simulated time: the board's mesh
    /// at its pose and, on a DEM bed, the particles (`vtk/*.vtp`, listed with their
    /// times in `board.pvd` and `particles.pvd`; docs/outputs.md).
    #[arg(long, value_name = "S", value_parser = positive_seconds)]
    pub vtk_every: Option<f64>,
    /// Write `DIR/checkpoint.bin` every S seconds of wall time (atomically), so that
    /// `--resume` can continue the run; 0 turns the periodic ones off (Ctrl-C still
    /// writes one). The file is removed when the run completes (docs/outputs.md).
    #[arg(long, value_name = "S", default_value_t = 60.0, value_parser = seconds_or_zero)]
    pub checkpoint_every: f64,
    /// Continue the run from `DIR/checkpoint.bin` (same scenario, same `--out`); the
    /// outputs are byte-identical to an uninterrupted run's, `wall_s` aside.
    #[arg(long)]
    pub resume: bool,
    /// Testing: stop after N steps with a checkpoint, as an interrupted run would.
    #[arg(long, value_name = "N", hide = true)]
    pub stop_after_steps: Option<u64>,
    /// Worker threads.
    #[command(flatten)]
    pub threads: carve_jobs::Threads,
}

/// Parses a finite number of seconds, zero or more.
fn seconds_or_zero(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("`{s}` is not a number of seconds (0 or more)")),
    }
}

/// Parses a positive, finite number of seconds.
fn positive_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("`{s}` is not a positive number of seconds")),
    }
}

/// What can go wrong in `carve run`.
#[derive(Debug, thiserror::Error)]
pub enum RunCmdError {
    /// The scenario (or its board) is unreadable or invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The run itself failed.
    #[error("{}: {source}", path.display())]
    Run {
        /// The scenario file.
        path: PathBuf,
        /// What the run loop reported.
        source: RideError,
    },
    /// The output directory cannot be used, or an output file cannot be written.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// An output file could not be written (the error names it); nothing was left under
    /// its name.
    #[error(transparent)]
    Write(#[from] carve_io::WriteError),
    /// The ParaView series could not be set up (the message names the file).
    #[error("--vtk-every: {0}")]
    Series(String),
    /// A checkpoint could not be written, read or used (the message names the file).
    #[error(transparent)]
    Checkpoint(#[from] crate::checkpoint::CheckpointError),
    /// Ctrl-C stopped the run after a step; its checkpoint was written whole.
    #[error(
        "interrupted after step {step} (t = {t_s} s): checkpoint {} written ({bytes} bytes); \
         continue with: {command}",
        checkpoint.display()
    )]
    Interrupted {
        /// The steps done.
        step: u64,
        /// Simulated time reached, s.
        t_s: f64,
        /// The checkpoint written.
        checkpoint: PathBuf,
        /// Its size, bytes.
        bytes: usize,
        /// The command that resumes the run.
        command: String,
    },
    /// Serialising the summary failed.
    #[error("summary.json: {0}")]
    Json(#[from] serde_json::Error),
}

/// Runs `carve run`.
pub fn run(args: &RunArgs) -> Result<(), RunCmdError> {
    use crate::checkpoint::{Checkpoint, CheckpointError};
    let ckpt_path = args.out.join(crate::checkpoint::FILE_NAME);
    // Refuse a non-empty output directory before the (possibly long) run; a resumed
    // run continues in its own directory.
    if !args.resume {
        crate::output::check(&args.out, args.force)?;
    }
    // A relative bed cache folder is the shared one under the data root, wherever the
    // command runs (carve_jobs::paths).
    let mut scenario = carve_scenario::load(&args.scenario)?;
    carve_jobs::paths::anchor_cache(&mut scenario);
    let mut kind = crate::checkpoint::snow_state_kind(&scenario);
    if args.vtk_every.is_some() && kind.is_ok() {
        kind = Err(
            "--vtk-every's series (its frame list) is not saved in checkpoints: a run \
             with --vtk-every is neither checkpointed nor resumed (run without it to \
             checkpoint or resume)"
                .into(),
        );
    }
    let unsupported = |reason: &String| CheckpointError::Unsupported {
        scenario: args.scenario.clone(),
        reason: reason.clone(),
    };
    if args.resume || args.stop_after_steps.is_some() {
        kind.as_ref().map_err(unsupported)?;
    }
    let mut prepared = scenario.prepare(&args.scenario)?;
    let hash = crate::checkpoint::scenario_hash(&prepared);
    let resume = if args.resume {
        let c = Checkpoint::read(&ckpt_path)?;
        if c.scenario_hash != hash {
            return Err(CheckpointError::ScenarioChanged {
                path: ckpt_path,
                scenario: args.scenario.clone(),
                saved: c.scenario_hash,
                now: hash,
            }
            .into());
        }
        let k = kind.as_ref().map_err(unsupported)?;
        if *k != c.snow_kind {
            return Err(CheckpointError::Damaged {
                path: ckpt_path,
                field: "snow_kind",
                message: format!("{:?}, this scenario's snow saves {k:?}", c.snow_kind),
            }
            .into());
        }
        // The snow's own state (the DEM bed's particles); settling is not repeated.
        prepared
            .snow
            .restore_state(&c.snow)
            .map_err(|e| CheckpointError::Damaged {
                path: ckpt_path.clone(),
                field: "snow",
                message: e.to_string(),
            })?;
        // The checkpoint resumed from is the last good one until the next is written.
        prepared.snow.checkpoint_written(&ckpt_path);
        eprintln!(
            "resuming {} from step {} (t = {} s)",
            ckpt_path.display(),
            c.run.step,
            c.run.step as f64 * prepared.config.dt
        );
        Some(c)
    } else {
        crate::output::prepare(&args.out, args.force)?;
        None
    };
    let checkpoint_every = match &kind {
        Ok(_) if args.checkpoint_every > 0.0 => Some(args.checkpoint_every),
        Ok(_) => None,
        Err(reason) => {
            if args.checkpoint_every > 0.0 {
                eprintln!("note: no checkpoints for this run: {reason}");
            }
            None
        }
    };
    let wall_before = resume.as_ref().map_or(0.0, |c| c.wall_s);
    let series = match args.vtk_every {
        Some(every) => Some(
            crate::vtk_series::install(&mut prepared, &args.out, every)
                .map_err(RunCmdError::Series)?,
        ),
        None => None,
    };

    let total = ((prepared.config.duration / prepared.config.dt) - 1e-9).ceil() as u64;
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    let style =
        ProgressStyle::with_template("{prefix} [{bar:24}] {pos}/{len} steps, {msg}, eta {eta}")
            .map(|s| s.progress_chars("=> "))
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    bar.set_prefix(format!(
        "{} on {}",
        prepared.board.name,
        prepared.snow.name()
    ));
    let started = Instant::now();
    let mut last_checkpoint = Instant::now();
    let mut checkpoint_err: Option<CheckpointError> = None;
    let mut written: Option<(u64, usize, f64)> = None;
    let snow_kind = kind.as_ref().ok().copied();
    // Ctrl-C: only where a checkpoint can be written; elsewhere it ends the process as
    // it always did.
    let interrupted = match snow_kind {
        Some(_) => install_interrupt(),
        None => None,
    };
    if interrupted.is_some() {
        eprintln!(
            "checkpoint {}: {}; Ctrl-C stops after the current step and writes it",
            ckpt_path.display(),
            match checkpoint_every {
                Some(every) => format!("every {every} s of wall time"),
                None => "no periodic ones".to_string(),
            }
        );
    }
    let is_interrupted = || {
        interrupted
            .as_ref()
            .is_some_and(|f| f.load(Ordering::SeqCst))
    };
    let outcome = {
        let bar = &bar;
        let mut on_progress = |p: &carve_ride::Progress| {
            bar.set_position(p.step);
            let rate = p.step as f64 / started.elapsed().as_secs_f64().max(1e-9);
            let note = p
                .note
                .as_deref()
                .map(|n| format!(", {n}"))
                .unwrap_or_default();
            bar.set_message(format!(
                "{rate:.0} steps/s, t = {:.3} s, board {:.3} m/s{note}",
                p.t, p.speed
            ));
        };
        let mut control = |k: u64,
                           snapshot: &dyn Fn() -> carve_ride::LoopState,
                           snow: &mut dyn carve_ride::Snow| {
            let stop = args.stop_after_steps == Some(k) || is_interrupted();
            let due = checkpoint_every
                .is_some_and(|every| last_checkpoint.elapsed().as_secs_f64() >= every);
            if let (Some(snow_kind), true) = (snow_kind, stop || due) {
                let t0 = Instant::now();
                let snow_bytes = match snow_kind {
                    crate::checkpoint::SnowStateKind::Stateless => Vec::new(),
                    crate::checkpoint::SnowStateKind::Dem
                    | crate::checkpoint::SnowStateKind::Groove => match snow.save_state() {
                        Some(b) => b,
                        // A model that should have state but gives none: a checkpoint
                        // without it would resume into a different run.
                        None => {
                            checkpoint_err = Some(CheckpointError::Unsupported {
                                scenario: args.scenario.clone(),
                                reason: format!(
                                    "the {} snow model gave no state to save",
                                    snow.name()
                                ),
                            });
                            return carve_ride::Control::Stop;
                        }
                    },
                };
                let c = Checkpoint {
                    scenario_hash: hash,
                    wall_s: wall_before + started.elapsed().as_secs_f64(),
                    snow_kind,
                    snow: snow_bytes,
                    run: snapshot(),
                };
                let bytes = c.to_bytes();
                match carve_io::write_atomic(&ckpt_path, &bytes) {
                    Ok(()) => written = Some((k, bytes.len(), t0.elapsed().as_secs_f64())),
                    Err(e) => {
                        checkpoint_err = Some(e.into());
                        return carve_ride::Control::Stop;
                    }
                }
                // A later blow-up of the DEM bed names this file.
                snow.checkpoint_written(&ckpt_path);
                last_checkpoint = Instant::now();
            }
            if stop {
                carve_ride::Control::Stop
            } else {
                carve_ride::Control::Continue
            }
        };
        carve_ride::run_controlled(
            &prepared.body,
            prepared.snow.as_mut(),
            &prepared.start,
            &prepared.config,
            resume.map(|c| c.run),
            &mut on_progress,
            &mut control,
        )
    };
    let wall_s = wall_before + started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let outcome = outcome.map_err(|source| RunCmdError::Run {
        path: args.scenario.clone(),
        source,
    })?;
    if let Some(e) = checkpoint_err {
        return Err(e.into());
    }
    let result = match outcome {
        carve_ride::RunOutcome::Finished(r) => r,
        carve_ride::RunOutcome::Stopped(state) => {
            let command = resume_command(args);
            let t_s = state.step as f64 * prepared.config.dt;
            let (_, bytes, write_s) = written.unwrap_or_default();
            if is_interrupted() {
                return Err(RunCmdError::Interrupted {
                    step: state.step,
                    t_s,
                    checkpoint: ckpt_path,
                    bytes,
                    command,
                });
            }
            eprintln!(
                "stopped after step {} (t = {t_s} s); checkpoint {} ({bytes} bytes, \
                 written in {write_s:.4} s); continue with: {command}",
                state.step,
                ckpt_path.display(),
            );
            return Ok(());
        }
    };
    if let Some((k, bytes, write_s)) = written {
        eprintln!("last checkpoint at step {k}: {bytes} bytes, written in {write_s:.4} s");
    }

    let csv_path = args.out.join("timeseries.csv");
    let mut w = carve_io::AtomicFile::create(&csv_path)?;
    carve_scenario::output::write_timeseries(&mut w, &result).map_err(io_err(&csv_path))?;
    w.flush().map_err(io_err(&csv_path))?;
    w.commit()?;

    // The snow model's own outputs (the DEM bed's groove).
    let path_xy: Vec<(f64, f64)> = result
        .samples
        .iter()
        .map(|s| (s.state.origin.x, s.state.origin.y))
        .collect();
    let extra = prepared
        .snow
        .write_outputs(&args.out, &path_xy)
        .map_err(|e| RunCmdError::Run {
            path: args.scenario.clone(),
            source: carve_ride::RideError::Snow {
                model: prepared.snow.name().to_string(),
                source: e,
            },
        })?;
    for f in &extra {
        eprintln!("wrote {}", f.display());
    }

    let summary = carve_scenario::output::summary(&prepared, &result, wall_s);
    let json_path = args.out.join("summary.json");
    let text = serde_json::to_string_pretty(&summary)?;
    carve_io::write_atomic(&json_path, text + "\n")?;
    if let Some(series) = &series {
        let (frames, particles, bytes, write_s) = series.summary();
        eprintln!(
            "wrote {frames} frames every {} s into {}/vtk ({}); open {}",
            args.vtk_every.unwrap_or_default(),
            args.out.display(),
            if particles {
                format!(
                    "particles {:.2} MB a frame, {:.3} s to write one",
                    bytes as f64 / 1e6,
                    write_s / frames.max(1) as f64
                )
            } else {
                "board only: no particles on this snow model".to_string()
            },
            if particles {
                "board.pvd and particles.pvd"
            } else {
                "board.pvd"
            }
        );
    }

    // The run is complete: its checkpoint has nothing left to continue.
    if ckpt_path.exists() {
        std::fs::remove_file(&ckpt_path).map_err(io_err(&ckpt_path))?;
    }

    let fmt = |v: &serde_json::Value, scale: f64, unit: &str| {
        v.as_f64()
            .map_or("n/a".to_string(), |x| format!("{:.4} {unit}", x * scale))
    };
    eprintln!(
        "{}: {} after {:.3} s simulated ({} steps, {:.2} s wall); at 0.8 s x = {}, y = {}, speed {}; \
         max |edge| {:.3} deg, max |attack| {:.3} deg; wrote {} and {}",
        prepared.board.name,
        result.end_reason.as_str(),
        result.t_end,
        result.steps,
        wall_s,
        fmt(&summary["x_at_0_8_m"], 1.0, "m"),
        fmt(&summary["y_at_0_8_m"], 1e3, "mm"),
        fmt(&summary["speed_at_0_8_m_s"], 1.0, "m/s"),
        result.max_abs_edge.to_degrees(),
        result.max_abs_attack.to_degrees(),
        csv_path.display(),
        json_path.display()
    );
    Ok(())
}

/// Installs the Ctrl-C handler of a run that can be checkpointed: the first Ctrl-C sets
/// the flag that the run loop's control reads after each step (it then writes a
/// checkpoint and stops); a second quits at once, which leaves the last checkpoint whole
/// (each is written under a temporary name and renamed). `None`, with a note, when the
/// handler cannot be installed: the run goes on with the default Ctrl-C.
fn install_interrupt() -> Option<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    let seen = Arc::clone(&flag);
    let set = ctrlc::set_handler(move || {
        if seen.swap(true, Ordering::SeqCst) {
            eprintln!("\ninterrupted again: quitting without a new checkpoint");
            // The conventional status of a process ended by SIGINT (128 + 2).
            std::process::exit(130);
        }
        // While the board is still being put down on the bed, the run's first step is
        // the next one to end.
        eprintln!(
            "\ninterrupted: stopping with a checkpoint after the run's current step \
             (Ctrl-C again quits at once)"
        );
    });
    match set {
        Ok(()) => Some(flag),
        Err(e) => {
            eprintln!("note: Ctrl-C will end the run without a checkpoint: {e}");
            None
        }
    }
}

/// The command that resumes this run: the same scenario, `--out` and the options that
/// change how it goes on (`--checkpoint-every`, `--threads`), with `--resume`; paths
/// quoted for a POSIX shell where they need it.
fn resume_command(args: &RunArgs) -> String {
    let mut c = format!(
        "carve run {} --out {} --resume",
        shell_quote(&args.scenario),
        shell_quote(&args.out)
    );
    // 60 is the flag's default (`RunArgs::checkpoint_every`).
    if args.checkpoint_every != 60.0 {
        c += &format!(" --checkpoint-every {}", args.checkpoint_every);
    }
    if let Some(n) = args.threads.threads {
        c += &format!(" --threads {n}");
    }
    c
}

/// `p` as one word of a POSIX shell: as it is when it holds only characters no shell
/// treats specially, else in single quotes (a quote inside as `'\''`).
fn shell_quote(p: &Path) -> String {
    let s = p.display().to_string();
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+:,@".contains(c));
    if plain {
        s
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Plain paths stay as they are; others are single-quoted, quotes inside escaped.
    #[test]
    fn paths_are_quoted_for_the_shell() {
        assert_eq!(shell_quote(Path::new("out/r600-dem")), "out/r600-dem");
        assert_eq!(shell_quote(Path::new("my runs/a")), "'my runs/a'");
        assert_eq!(shell_quote(Path::new("it's")), "'it'\\''s'");
        assert_eq!(shell_quote(Path::new("")), "''");
    }
}
