//! Writing a plan into a sweep directory and running its points.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;

use crate::error::SweepError;
use crate::resolve::{Plan, Point, BOARD_FILE, MATERIAL_FILE, SCENARIO_FILE};

/// The plan's file in a sweep directory.
pub(crate) const PLAN_FILE: &str = "sweep.json";
/// A finished point's summary (written last, atomically).
pub(crate) const SUMMARY_FILE: &str = "summary.json";
/// A failed point's error.
pub(crate) const ERROR_FILE: &str = "error.txt";

/// The directory of point `id` in sweep directory `out`.
pub(crate) fn point_dir(out: &Path, id: &str) -> PathBuf {
    out.join("points").join(id)
}

fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` atomically ([`carve_io::write_atomic`]: a temporary file in
/// the same directory, synced, then renamed), so a reader sees the old file, or none, or
/// the whole new one; a failed write leaves no partial file and names `path`.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    carve_io::write_atomic(path, bytes).map_err(|e| SweepError::Write {
        path: e.path,
        source: e.source,
    })
}

/// Where a point stands in a sweep directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PointStatus {
    /// `summary.json` exists.
    Finished,
    /// No summary; `error.txt` holds this error.
    Failed(String),
    /// Neither: not run yet (or still running).
    Pending,
}

impl PointStatus {
    /// The status of point `id` in sweep directory `out`.
    pub fn of(out: &Path, id: &str) -> PointStatus {
        let dir = point_dir(out, id);
        if dir.join(SUMMARY_FILE).is_file() {
            PointStatus::Finished
        } else if let Ok(e) = std::fs::read_to_string(dir.join(ERROR_FILE)) {
            PointStatus::Failed(e.trim_end().to_string())
        } else {
            PointStatus::Pending
        }
    }
}

/// Writes the plan into `out`: `sweep.json` and each unfinished point's resolved files
/// (`points/<id>/scenario.ron`, `board.ron`, and `material.ron` where the scenario has
/// one). Finished points are left as they are.
pub fn write_plan(plan: &Plan, out: &Path) -> Result<(), SweepError> {
    std::fs::create_dir_all(out.join("points")).map_err(write_err(out))?;
    for p in &plan.points {
        let dir = point_dir(out, &p.id);
        if dir.join(SUMMARY_FILE).is_file() {
            continue;
        }
        std::fs::create_dir_all(&dir).map_err(write_err(&dir))?;
        write_atomic(&dir.join(SCENARIO_FILE), p.scenario_ron.as_bytes())?;
        write_atomic(&dir.join(BOARD_FILE), p.board_ron.as_bytes())?;
        if let Some(m) = &p.material_ron {
            write_atomic(&dir.join(MATERIAL_FILE), m.as_bytes())?;
        }
    }
    let json = serde_json::to_string_pretty(plan).map_err(|e| SweepError::Manifest {
        path: out.join(PLAN_FILE),
        message: e.to_string(),
    })?;
    write_atomic(&out.join(PLAN_FILE), (json + "\n").as_bytes())
}

/// Reads the plan of sweep directory `out` (`sweep.json`; the points' file texts are
/// left empty).
pub fn read_plan(out: &Path) -> Result<Plan, SweepError> {
    let path = out.join(PLAN_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| SweepError::Manifest {
        path: path.clone(),
        message: format!("{e} (run `carve sweep SWEEP.ron --out DIR` first)"),
    })?;
    serde_json::from_str(&text).map_err(|e| SweepError::Manifest {
        path,
        message: e.to_string(),
    })
}

/// Runs the point whose resolved files are in `dir` (as `carve run` does, through the
/// scenario crate) and writes `timeseries.csv`, the snow model's own outputs and, last
/// and atomically, `summary.json`; returns the summary. `on_steps` gets the run's steps
/// as they are done (increments).
pub fn run_point(
    dir: &Path,
    on_steps: &mut dyn FnMut(u64),
) -> Result<serde_json::Value, SweepError> {
    let path = dir.join(SCENARIO_FILE);
    let mut prepared =
        carve_scenario::prepare_file(&path).map_err(|source| SweepError::Prepare {
            path: path.clone(),
            source: Box::new(source),
        })?;
    let started = Instant::now();
    let mut done = 0u64;
    let result = {
        let mut on_progress = |p: &carve_ride::Progress| {
            if p.step > done {
                on_steps(p.step - done);
                done = p.step;
            }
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
    let result = result.map_err(|source| SweepError::Run {
        path: path.clone(),
        source: Box::new(source),
    })?;
    if result.steps > done {
        on_steps(result.steps - done);
    }

    let csv = dir.join("timeseries.csv");
    let mut buf = Vec::new();
    carve_scenario::output::write_timeseries(&mut buf, &result).map_err(write_err(&csv))?;
    write_atomic(&csv, &buf)?;
    let path_xy: Vec<(f64, f64)> = result
        .samples
        .iter()
        .map(|s| (s.state.origin.x, s.state.origin.y))
        .collect();
    prepared
        .snow
        .write_outputs(dir, &path_xy)
        .map_err(|e| SweepError::Run {
            path: path.clone(),
            source: Box::new(carve_ride::RideError::Snow {
                model: prepared.snow.name().to_string(),
                source: e,
            }),
        })?;
    let summary = carve_scenario::output::summary(&prepared, &result, wall_s);
    let text = serde_json::to_string_pretty(&summary).unwrap_or_else(|_| "{}".into());
    let _ = std::fs::remove_file(dir.join(ERROR_FILE));
    write_atomic(&dir.join(SUMMARY_FILE), (text + "\n").as_bytes())?;
    Ok(summary)
}

/// Records a failed point's error in its directory (`error.txt`, atomically).
pub(crate) fn record_failure(dir: &Path, error: &str) -> Result<(), SweepError> {
    write_atomic(&dir.join(ERROR_FILE), format!("{error}\n").as_bytes())
}

/// Runs point `index` of the plan in sweep directory `out` (the Slurm task's work,
/// `carve sweep-point DIR INDEX`). A finished point is skipped (returns `Ok(false)`); a
/// failure is recorded in `error.txt` and returned.
pub fn run_indexed(out: &Path, index: usize) -> Result<bool, SweepError> {
    let plan = read_plan(out)?;
    let point = plan
        .points
        .get(index)
        .ok_or_else(|| SweepError::NoSuchPoint {
            path: out.join(PLAN_FILE),
            index,
            count: plan.points.len(),
        })?;
    let dir = point_dir(out, &point.id);
    if dir.join(SUMMARY_FILE).is_file() {
        return Ok(false);
    }
    match run_point(&dir, &mut |_| {}) {
        Ok(_) => Ok(true),
        Err(e) => {
            record_failure(&dir, &e.to_string())?;
            Err(e)
        }
    }
}

/// What a local sweep reports as it goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// Before the first run: points in the sweep, those already finished (skipped), and
    /// the steps the others take together.
    Planned {
        /// Points in the sweep.
        points: usize,
        /// Points already finished, skipped.
        finished: usize,
        /// Run steps of the points to run.
        steps: u64,
    },
    /// Steps done by one of the runs (an increment).
    Steps(u64),
    /// A point finished.
    Finished {
        /// Its index.
        index: usize,
        /// Its id.
        id: String,
    },
    /// A point failed; its error is in its `error.txt`.
    Failed {
        /// Its index.
        index: usize,
        /// Its id.
        id: String,
        /// The error.
        error: String,
    },
}

/// What a local sweep did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outcome {
    /// Points run to completion now.
    pub ran: usize,
    /// Points skipped, finished before.
    pub skipped: usize,
    /// Points that failed now: index, id, error.
    pub failed: Vec<(usize, String, String)>,
}

/// Runs every unfinished point of `plan` into sweep directory `out`, in parallel across
/// points (`jobs` threads; default rayon's, one per core). A failed point's error goes
/// to its `error.txt` and the others go on. Writes the plan first ([`write_plan`]).
pub fn run_local(
    plan: &Plan,
    out: &Path,
    jobs: Option<usize>,
    progress: &(dyn Fn(Event) + Sync),
) -> Result<Outcome, SweepError> {
    write_plan(plan, out)?;
    let todo: Vec<&Point> = plan
        .points
        .iter()
        .filter(|p| PointStatus::of(out, &p.id) != PointStatus::Finished)
        .collect();
    let skipped = plan.points.len() - todo.len();
    progress(Event::Planned {
        points: plan.points.len(),
        finished: skipped,
        steps: todo.iter().map(|p| p.steps).sum(),
    });
    let ran = AtomicUsize::new(0);
    let failed = Mutex::new(Vec::new());
    let work = || {
        todo.par_iter().for_each(|p| {
            let dir = point_dir(out, &p.id);
            match run_point(&dir, &mut |n| progress(Event::Steps(n))) {
                Ok(_) => {
                    ran.fetch_add(1, Ordering::Relaxed);
                    progress(Event::Finished {
                        index: p.index,
                        id: p.id.clone(),
                    });
                }
                Err(e) => {
                    let error = e.to_string();
                    let error = match record_failure(&dir, &error) {
                        Ok(()) => error,
                        Err(w) => format!("{error} (and {w})"),
                    };
                    progress(Event::Failed {
                        index: p.index,
                        id: p.id.clone(),
                        error: error.clone(),
                    });
                    if let Ok(mut f) = failed.lock() {
                        f.push((p.index, p.id.clone(), error));
                    }
                }
            }
        })
    };
    match jobs {
        Some(n) => match rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
        {
            Ok(pool) => pool.install(work),
            Err(_) => work(),
        },
        None => work(),
    }
    let mut failed = failed.into_inner().unwrap_or_default();
    failed.sort();
    Ok(Outcome {
        ran: ran.into_inner(),
        skipped,
        failed,
    })
}
