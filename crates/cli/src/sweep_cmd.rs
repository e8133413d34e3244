//! `carve sweep SWEEP --out DIR`: a design sweep (`docs/sweep.md`), locally across
//! points or as a Slurm job array (`--slurm`, `docs/cluster.md`); and the hidden
//! `carve sweep-point DIR INDEX`, one array task's work.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use carve_sweep::slurm::{self, SlurmOptions};
use carve_sweep::{Event, Gathered, PointStatus, SweepError};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Arguments of `carve sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// The RON sweep file (see `scenarios/sweeps/` and `docs/sweep.md`).
    pub sweep: PathBuf,
    /// The sweep directory; created if missing. Finished points in it are skipped.
    #[arg(long)]
    pub out: PathBuf,
    /// Allow more points than the limit (1000).
    #[arg(long)]
    pub force: bool,
    /// Points run at once locally (default: one per core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Write `DIR/sweep.sbatch` (a job array, one task per unfinished point) and submit
    /// it with `sbatch` instead of running locally.
    #[arg(long, conflicts_with = "gather")]
    pub slurm: bool,
    /// Slurm partition.
    #[arg(long, requires = "slurm")]
    pub partition: Option<String>,
    /// Time per task (Slurm's forms, e.g. `30`, `01:00:00`, `1-00`); default estimated
    /// from the scenarios.
    #[arg(long, requires = "slurm")]
    pub time: Option<String>,
    /// Memory per task (e.g. `2G`); default estimated from the scenarios.
    #[arg(long, requires = "slurm")]
    pub mem: Option<String>,
    /// Cores per task (the DEM solver's threads).
    #[arg(long, requires = "slurm", default_value_t = 1)]
    pub cpus_per_task: usize,
    /// The carve binary the tasks run, on a filesystem the nodes share (default: this
    /// one).
    #[arg(long, requires = "slurm")]
    pub carve: Option<PathBuf>,
    /// Wait for the array to finish, then gather.
    #[arg(long, requires = "slurm")]
    pub wait: bool,
    /// Give up waiting after this many seconds (with `--wait`).
    #[arg(long, requires = "wait")]
    pub wait_timeout: Option<u64>,
    /// Gather the points in DIR into `results.csv` and plots, running nothing (after a
    /// Slurm array).
    #[arg(long)]
    pub gather: bool,
}

/// Arguments of the hidden `carve sweep-point`.
#[derive(Debug, clap::Args)]
pub struct SweepPointArgs {
    /// The sweep directory (holding `sweep.json`).
    pub dir: PathBuf,
    /// The point's index.
    pub index: usize,
}

/// What can go wrong in `carve sweep`.
#[derive(Debug, thiserror::Error)]
pub enum SweepCmdError {
    /// Planning, running, submitting or gathering failed.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// The sweep directory holds another sweep's plan.
    #[error("{}: holds the plan of another sweep (its points differ from {}'s); choose another directory", dir.display(), sweep.display())]
    OtherSweep {
        /// The sweep directory.
        dir: PathBuf,
        /// The sweep file.
        sweep: PathBuf,
    },
    /// The job array left the queue with points that have neither a summary nor an
    /// error (a task killed for its time or memory, a node lost).
    #[error("job {job} is done but {pending} points have no result (first: point {index}); see the task logs in {}", logs.display())]
    Unfinished {
        /// The Slurm job id.
        job: String,
        /// Points without a result.
        pending: usize,
        /// The first such point's index.
        index: usize,
        /// The tasks' log folder.
        logs: PathBuf,
    },
    /// Some points failed (the others finished and were gathered).
    #[error("{failed} of {total} points failed; the first: point {index}: {error}")]
    PointsFailed {
        /// Failed points.
        failed: usize,
        /// Points in the sweep.
        total: usize,
        /// The first failed point's index.
        index: usize,
        /// Its error.
        error: String,
    },
}

/// Runs `carve sweep-point DIR INDEX`.
pub fn run_point(args: &SweepPointArgs) -> Result<(), SweepError> {
    match carve_sweep::run_indexed(&args.dir, args.index)? {
        true => eprintln!("point {} finished", args.index),
        false => eprintln!("point {} was already finished", args.index),
    }
    Ok(())
}

/// Runs `carve sweep`.
pub fn run(args: &SweepArgs) -> Result<(), SweepCmdError> {
    if let Some(t) = &args.time {
        slurm::check_time(t)?;
    }
    if let Some(m) = &args.mem {
        slurm::check_mem(m)?;
    }
    // Every point is resolved and checked before anything is written or submitted.
    let plan = carve_sweep::plan_file(&args.sweep, args.force)?;

    if args.gather {
        let written = carve_sweep::read_plan(&args.out)?;
        let ids = |p: &carve_sweep::Plan| p.points.iter().map(|q| q.id.clone()).collect::<Vec<_>>();
        if ids(&written) != ids(&plan) {
            return Err(SweepCmdError::OtherSweep {
                dir: args.out.clone(),
                sweep: args.sweep.clone(),
            });
        }
        return report(&carve_sweep::gather(&args.out)?, plan.points.len());
    }

    if args.slurm {
        if slurm::find_program("sbatch").is_none() {
            return Err(SweepError::NoSlurm {
                program: "sbatch".into(),
            }
            .into());
        }
        carve_sweep::write_plan(&plan, &args.out)?;
        let mut todo = Vec::new();
        for p in &plan.points {
            match PointStatus::of(&args.out, &p.id) {
                PointStatus::Finished => {}
                PointStatus::Failed(_) | PointStatus::Pending => {
                    // A stale error would read as done while the task runs again.
                    let _ =
                        std::fs::remove_file(args.out.join("points").join(&p.id).join("error.txt"));
                    todo.push(p.index);
                }
            }
        }
        if todo.is_empty() {
            eprintln!("all {} points are finished; gathering", plan.points.len());
            return report(&carve_sweep::gather(&args.out)?, plan.points.len());
        }
        let carve = match &args.carve {
            Some(c) => c.clone(),
            None => std::env::current_exe().map_err(|source| SweepError::Io {
                path: PathBuf::from("carve"),
                source,
            })?,
        };
        let opts = SlurmOptions {
            partition: args.partition.clone(),
            time: args.time.clone(),
            mem: args.mem.clone(),
            cpus_per_task: args.cpus_per_task,
            carve,
            workdir: std::env::current_dir().unwrap_or_else(|_| PathBuf::from(".")),
        };
        let script = slurm::write_script(&plan, &args.out, &todo, &opts)?;
        let est = slurm::estimate_plan(&plan, opts.cpus_per_task);
        let job = slurm::submit(&script, &args.out)?;
        eprintln!(
            "submitted job {job}: {} of {} points ({} finished before), {} per task, {} per task \
             ({}; {})",
            todo.len(),
            plan.points.len(),
            plan.points.len() - todo.len(),
            opts.time
                .clone()
                .unwrap_or_else(|| slurm::format_time(est.time_s)),
            opts.mem
                .clone()
                .unwrap_or_else(|| format!("{}M", est.mem_mib)),
            script.display(),
            args.out.join("slurm").display()
        );
        if !args.wait {
            eprintln!(
                "when it is done: carve sweep {} --out {} --gather",
                args.sweep.display(),
                args.out.display()
            );
            return Ok(());
        }
        let bar =
            ProgressBar::with_draw_target(Some(todo.len() as u64), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template("job {prefix} [{bar:24}] {pos}/{len} points, {elapsed}")
                .map(|s| s.progress_chars("=> "))
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_prefix(job.clone());
        let before = plan.points.len() - todo.len();
        slurm::wait(
            &plan,
            &args.out,
            &job,
            Duration::from_millis(500),
            args.wait_timeout.map(Duration::from_secs),
            &mut |pending| {
                bar.set_position((plan.points.len() - pending - before) as u64);
            },
        )?;
        bar.finish_and_clear();
        let gathered = carve_sweep::gather(&args.out)?;
        report(&gathered, plan.points.len())?;
        if let Some((index, _)) = gathered.pending.first() {
            return Err(SweepCmdError::Unfinished {
                job,
                pending: gathered.pending.len(),
                index: *index,
                logs: args.out.join("slurm"),
            });
        }
        return Ok(());
    }

    // Locally: every point, in parallel across points, one display for the sweep.
    let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:24}] {percent}% of the steps, {msg}, {elapsed}, eta {eta}",
        )
        .map(|s| s.progress_chars("=> "))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(format!("sweep {}", plan.name));
    let total = AtomicUsize::new(plan.points.len());
    let done = AtomicUsize::new(0);
    let failed = AtomicUsize::new(0);
    let started = Instant::now();
    let message = |done: usize, failed: usize| {
        format!(
            "{done}/{} points done, {failed} failed",
            total.load(Ordering::Relaxed)
        )
    };
    let on_event = |e: Event| match e {
        Event::Planned {
            points,
            finished,
            steps,
        } => {
            total.store(points, Ordering::Relaxed);
            done.store(finished, Ordering::Relaxed);
            bar.set_length(steps.max(1));
            if finished > 0 {
                bar.suspend(|| eprintln!("{finished} of {points} points finished before: skipped"));
            }
            bar.set_message(message(finished, 0));
        }
        Event::Steps(n) => bar.inc(n),
        Event::Finished { .. } => {
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            bar.set_message(message(d, failed.load(Ordering::Relaxed)));
        }
        Event::Failed { index, error, .. } => {
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            let f = failed.fetch_add(1, Ordering::Relaxed) + 1;
            bar.suspend(|| eprintln!("point {index} failed: {error}"));
            bar.set_message(message(d, f));
        }
    };
    let outcome = carve_sweep::run_local(&plan, &args.out, args.jobs, &on_event)?;
    bar.finish_and_clear();
    eprintln!(
        "sweep {}: {} points run, {} skipped, {} failed in {:.1} s",
        plan.name,
        outcome.ran,
        outcome.skipped,
        outcome.failed.len(),
        started.elapsed().as_secs_f64()
    );
    report(&carve_sweep::gather(&args.out)?, plan.points.len())
}

/// Prints what was gathered; an error when points failed or are missing.
fn report(g: &Gathered, total: usize) -> Result<(), SweepCmdError> {
    eprintln!(
        "wrote {} ({} of {total} points finished) and {} figures in {}",
        g.csv.display(),
        g.finished,
        g.plots.len(),
        g.plots
            .first()
            .and_then(|p| p.parent())
            .map_or(String::new(), |p| p.display().to_string())
    );
    if !g.pending.is_empty() {
        eprintln!(
            "{} points have no result yet (first: point {}); gather again when they are done",
            g.pending.len(),
            g.pending[0].0
        );
    }
    match g.failed.first() {
        Some((index, _, error)) => Err(SweepCmdError::PointsFailed {
            failed: g.failed.len(),
            total,
            index: *index,
            error: error.clone(),
        }),
        None => Ok(()),
    }
}
