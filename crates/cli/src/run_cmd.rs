//! `carve run SCENARIO --out DIR`: runs a scenario and writes `timeseries.csv` and
//! `summary.json` (`docs/outputs.md`), with a progress bar on stderr.

use std::io::Write;
use std::path::PathBuf;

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
    /// Serialising the summary failed.
    #[error("summary.json: {0}")]
    Json(#[from] serde_json::Error),
}

/// Runs `carve run`.
pub fn run(args: &RunArgs) -> Result<(), RunCmdError> {
    // Refuse a non-empty output directory before the (possibly long) run.
    crate::output::check(&args.out, args.force)?;
    let mut prepared = carve_scenario::prepare_file(&args.scenario)?;
    crate::output::prepare(&args.out, args.force)?;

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
    let result = {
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
        carve_ride::run(
            &prepared.body,
            prepared.snow.as_mut(),
            &prepared.start,
            &prepared.config,
            &mut on_progress,
        )
    };
    let wall_s = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let result = result.map_err(|source| RunCmdError::Run {
        path: args.scenario.clone(),
        source,
    })?;

    let csv_path = args.out.join("timeseries.csv");
    let file = std::fs::File::create(&csv_path).map_err(io_err(&csv_path))?;
    let mut w = std::io::BufWriter::new(file);
    carve_scenario::output::write_timeseries(&mut w, &result).map_err(io_err(&csv_path))?;
    w.flush().map_err(io_err(&csv_path))?;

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
    std::fs::write(&json_path, text + "\n").map_err(io_err(&json_path))?;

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
