//! The three-board comparison (`cargo xtask validate`, `docs/recordings.md`): each
//! paper board on each snow model against its recording set, written as `report.md`,
//! `summary.json`, `trajectories.{png,svg}` (Figure 9 style) and `postures.{png,svg}`
//! (Figure 10 style).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use carve_plot::{Chart, ErrorPoint, Figure, LegendPos, Marker, Rgb};

use crate::ensemble::{check_scenario_with, EnsembleCheck, EnsembleOptions};
use crate::error::HarnessError;
use crate::metrics::{band, compare, score, Band, Score, Verdict, MARK_TIME_S};
use crate::recording::{read_set, Kind, Provenance, RecordingSet};
use crate::runcache::Runs;
use crate::track::{run_track, trial_track, Track, TrackOptions};

/// The snow models compared. Adding one is one arm in [`Model::scenario_file`] (and
/// its names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Model {
    /// The particle bed (section 3.1).
    Dem,
    /// The linear spring model (section 3.2).
    LinearSpring,
}

impl Model {
    /// Every model, in report order.
    pub const ALL: [Model; 2] = [Model::Dem, Model::LinearSpring];

    /// Name as in run summaries (`dem`, `linear-spring`).
    pub fn name(self) -> &'static str {
        match self {
            Model::Dem => "dem",
            Model::LinearSpring => "linear-spring",
        }
    }

    /// Name in prose and legends.
    pub fn label(self) -> &'static str {
        match self {
            Model::Dem => "DEM",
            Model::LinearSpring => "linear spring",
        }
    }

    /// The scenario file of board `key` (`r600`, ...) on this model, in the scenarios
    /// folder. `quick`: the reduced variant for CI (`<board>-dem-quick.ron`; the spring
    /// model is cheap and has none).
    pub fn scenario_file(self, key: &str, quick: bool) -> String {
        match self {
            Model::LinearSpring => format!("{key}-spring.ron"),
            Model::Dem if quick => format!("{key}-dem-quick.ron"),
            Model::Dem => format!("{key}-dem.ron"),
        }
    }

    fn colour(self) -> Rgb {
        match self {
            Model::Dem => Rgb::BLUE,
            Model::LinearSpring => Rgb::GREEN,
        }
    }
}

/// What `validate` compares and where it writes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Options {
    /// Folder of recording sets, one subfolder per board key (`r600/`, `r1000/`,
    /// `rst/`). Default `scenarios/recordings/synthetic-paper`.
    pub recordings: PathBuf,
    /// Folder of the model scenarios (`<board>-spring.ron`, `<board>-dem.ron`). Default
    /// `scenarios/paper`.
    pub scenarios: PathBuf,
    /// Output folder. Default `out/validate`.
    pub out: PathBuf,
    /// Use the reduced DEM scenarios (`<board>-dem-quick.ron`).
    pub quick: bool,
    /// Board keys. Default `r600`, `r1000`, `rst`.
    pub boards: Vec<String>,
    /// Track options (velocity fit, attack-angle threshold).
    pub track: TrackOptions,
    /// Spacing of the common times of the band, s. Default 0.01.
    pub band_step_s: f64,
    /// The ensemble check (`crate::ensemble`): seeded runs with the recordings'
    /// scatter, observed through their rig, compared like with like. `runs: 0` turns
    /// it off.
    pub ensemble: EnsembleOptions,
    /// Run the ensemble check on the DEM model too (each DEM run takes about a minute
    /// at paper scale, so it is off by default).
    pub ensemble_dem: bool,
    /// The folder of the run cache (`crate::runcache`): finished forward runs are taken
    /// from it and new ones stored there. Default `None` (every run simulated).
    pub run_cache: Option<PathBuf>,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            recordings: PathBuf::from("scenarios/recordings/synthetic-paper"),
            scenarios: PathBuf::from("scenarios/paper"),
            out: PathBuf::from("out/validate"),
            quick: false,
            boards: vec!["r600".into(), "r1000".into(), "rst".into()],
            track: TrackOptions::default(),
            band_step_s: 0.01,
            ensemble: EnsembleOptions::default(),
            ensemble_dem: false,
            run_cache: None,
        }
    }
}

/// One model's run for one board.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum ModelRun {
    /// Ran and scored.
    Ran {
        /// The scenario file.
        scenario: PathBuf,
        /// Wall-clock seconds of the run (loading and settling included) when it was
        /// simulated: a run taken from the run cache keeps its time.
        wall_s: f64,
        /// How the run ended (`duration_reached`, `left_slope`).
        end_reason: String,
        /// The measures of the nominal run.
        score: Box<Score>,
        /// The like-with-like check: an ensemble with the recordings' scatter, read
        /// through their rig (the pass/fail of the comparison).
        check: Check,
        /// The board-centre track (not in summary.json).
        #[serde(skip)]
        track: Track,
    },
    /// Not run, with the reason.
    NotRun {
        /// The scenario file looked for.
        scenario: PathBuf,
        /// Why not.
        reason: String,
    },
}

/// The ensemble check of one model, or why it was not made.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Check {
    /// Made.
    Checked(Box<EnsembleCheck>),
    /// Not made, with the reason.
    Skipped {
        /// Why not.
        reason: String,
    },
}

impl Check {
    /// Whether the model passed; `None` when the check was not made.
    pub fn passes(&self) -> Option<bool> {
        match self {
            Check::Checked(c) => Some(c.passes),
            Check::Skipped { .. } => None,
        }
    }
}

/// Everything for one board.
#[derive(Debug, Clone, Serialize)]
pub struct BoardResult {
    /// Board key (`r600`).
    pub key: String,
    /// Board name (`R600`).
    pub board: String,
    /// The recording set's folder.
    pub recordings: PathBuf,
    /// Measured or synthetic.
    pub kind: Kind,
    /// How a synthetic set was made.
    pub provenance: Option<Provenance>,
    /// Trial ids.
    pub trial_ids: Vec<String>,
    /// Per trial: max |edge| and max |attack|, degrees.
    pub trial_maxima_deg: Vec<(f64, Option<f64>)>,
    /// The trials' band.
    pub band: Band,
    /// The models, in [`Model::ALL`] order.
    pub models: Vec<(Model, ModelRun)>,
    /// Which model is closer on each measure (when two ran).
    pub verdicts: Vec<Verdict>,
    /// The trials' tracks (not in summary.json).
    #[serde(skip)]
    pub trials: Vec<Track>,
}

/// The whole comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Validation {
    /// The options it ran with.
    pub options: Options,
    /// Per board.
    pub boards: Vec<BoardResult>,
    /// Wall-clock seconds of the whole comparison (this one: not in report.md, so a
    /// comparison from the run cache writes the same report).
    pub wall_s: f64,
    /// Forward runs simulated (not in summary.json).
    #[serde(skip)]
    pub simulated: usize,
    /// Forward runs taken from the run cache (not in summary.json).
    #[serde(skip)]
    pub from_cache: usize,
}

/// Reads a set and turns its trials into tracks.
pub fn set_tracks(set: &RecordingSet, opts: &TrackOptions) -> Vec<Track> {
    set.trials
        .iter()
        .map(|t| trial_track(t, &set.meta, opts))
        .collect()
}

/// Runs `scenario` and returns its track, refusing a scenario whose board is not the
/// set's (a clear error, not a silent comparison).
pub fn run_against(
    set: &RecordingSet,
    scenario: &Path,
    opts: &TrackOptions,
) -> Result<(Track, String, f64), HarnessError> {
    run_against_with(set, scenario, opts, &Runs::new(None))
}

/// [`run_against`] with its run simulated or taken from `runs`' cache; the wall time
/// is the run's when it was simulated.
pub fn run_against_with(
    set: &RecordingSet,
    scenario: &Path,
    opts: &TrackOptions,
    runs: &Runs,
) -> Result<(Track, String, f64), HarnessError> {
    let f = runs.run(scenario, None)?;
    if f.board != set.meta.board {
        return Err(HarnessError::BoardMismatch {
            set: set.dir.clone(),
            recorded: set.meta.board.clone(),
            scenario: scenario.to_path_buf(),
            simulated: f.board,
        });
    }
    let track = run_track(&f.model, &f.result, opts);
    Ok((track, f.result.end_reason.as_str().to_string(), f.wall_s))
}

/// Scores `scenario` against the set in `set_dir` (band from the set's trials).
pub fn score_scenario(
    set_dir: &Path,
    scenario: &Path,
    opts: &TrackOptions,
    band_step_s: f64,
) -> Result<Score, HarnessError> {
    let set = read_set(set_dir)?;
    let trials = set_tracks(&set, opts);
    let b = band(&trials, band_step_s)?;
    let (track, _, _) = run_against(&set, scenario, opts)?;
    score(&b, &trials, &track)
}

fn run_model(
    model: Model,
    key: &str,
    set: &RecordingSet,
    trials: &[Track],
    b: &Band,
    opts: &Options,
    runs: &Runs,
) -> Result<ModelRun, HarnessError> {
    let scenario = opts.scenarios.join(model.scenario_file(key, opts.quick));
    if !scenario.exists() {
        let reason = match model {
            Model::Dem
                if opts.quick
                    && opts
                        .scenarios
                        .join(model.scenario_file(key, false))
                        .exists() =>
            {
                format!(
                "--quick: no reduced-bed scenario {} (the full bed is too slow for a quick run)",
                scenario.display()
            )
            }
            Model::Dem => format!(
                "{} does not exist yet (see docs/dem-bed.md for the DEM bed scenarios)",
                scenario.display()
            ),
            Model::LinearSpring => {
                return Err(HarnessError::Invalid(format!(
                    "{}: linear spring scenario missing",
                    scenario.display()
                )))
            }
        };
        return Ok(ModelRun::NotRun { scenario, reason });
    }
    match run_against_with(set, &scenario, &opts.track, runs) {
        Ok((track, end_reason, wall_s)) => {
            let check = if opts.ensemble.runs == 0 {
                Check::Skipped {
                    reason: "ensemble check off (0 runs)".into(),
                }
            } else if model == Model::Dem && !opts.ensemble_dem {
                Check::Skipped {
                    reason: "DEM ensemble off (a run takes about a minute; --ensemble-dem)".into(),
                }
            } else {
                match check_scenario_with(
                    set,
                    trials,
                    &scenario,
                    &opts.ensemble,
                    &opts.track,
                    opts.band_step_s,
                    runs,
                ) {
                    Ok(c) => Check::Checked(Box::new(c)),
                    Err(e) if model == Model::Dem => Check::Skipped {
                        reason: format!("the ensemble could not be run: {e}"),
                    },
                    Err(e) => return Err(e),
                }
            };
            Ok(ModelRun::Ran {
                score: Box::new(score(b, trials, &track)?),
                check,
                scenario,
                wall_s,
                end_reason,
                track,
            })
        }
        Err(e @ HarnessError::BoardMismatch { .. }) => Err(e),
        Err(e) if model == Model::Dem => Ok(ModelRun::NotRun {
            scenario,
            reason: format!("could not be run: {e}"),
        }),
        Err(e) => Err(e),
    }
}

/// Runs the comparison (no files written; see [`write_outputs`]), its forward runs
/// taken from the run cache in `opts.run_cache` when it holds them.
pub fn validate(opts: &Options) -> Result<Validation, HarnessError> {
    let started = Instant::now();
    let runs = Runs::new(opts.run_cache.as_deref());
    let mut boards = Vec::new();
    for key in &opts.boards {
        let dir = opts.recordings.join(key);
        let set = read_set(&dir)?;
        let trials = set_tracks(&set, &opts.track);
        let b = band(&trials, opts.band_step_s)?;
        let mut models = Vec::new();
        for m in Model::ALL {
            models.push((m, run_model(m, key, &set, &trials, &b, opts, &runs)?));
        }
        let ran: Vec<(&str, &Score)> = models
            .iter()
            .filter_map(|(m, r)| match r {
                ModelRun::Ran { score, .. } => Some((m.label(), score.as_ref())),
                ModelRun::NotRun { .. } => None,
            })
            .collect();
        let verdicts = if ran.len() == 2 {
            compare(ran[0], ran[1])
        } else {
            Vec::new()
        };
        boards.push(BoardResult {
            key: key.clone(),
            board: set.meta.board.clone(),
            recordings: dir,
            kind: set.meta.kind,
            provenance: set.meta.synthetic.clone(),
            trial_ids: set.trials.iter().map(|t| t.id.clone()).collect(),
            trial_maxima_deg: trials
                .iter()
                .map(|t| (t.max_abs_edge_deg, t.max_abs_attack_deg))
                .collect(),
            band: b,
            models,
            verdicts,
            trials,
        });
    }
    Ok(Validation {
        options: opts.clone(),
        boards,
        wall_s: started.elapsed().as_secs_f64(),
        simulated: runs.simulated(),
        from_cache: runs.from_cache(),
    })
}

fn mm(v: f64) -> String {
    format!("{:.1}", v * 1e3)
}

/// The report (`report.md`) as text.
pub fn report(v: &Validation) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# carve validation: the three-board comparison (Figures 9 and 10)\n"
    );
    let synthetic: Vec<&BoardResult> = v
        .boards
        .iter()
        .filter(|b| b.kind == Kind::Synthetic)
        .collect();
    if !synthetic.is_empty() {
        let _ = writeln!(
            s,
            "> **The recordings compared here are SYNTHETIC, not measurements.** The paper's \
             recordings are not public. Each set was made by `carve synth` from a truth \
             scenario:\n>"
        );
        for b in &synthetic {
            if let Some(p) = &b.provenance {
                let _ = writeln!(
                    s,
                    "> - {}: `{}` ({} snow model), seed {}, {} trials, {}",
                    b.board,
                    p.truth_scenario,
                    p.model,
                    p.seed,
                    b.trial_ids.len(),
                    p.tool
                );
            }
        }
        let models: Vec<&str> = synthetic
            .iter()
            .filter_map(|b| b.provenance.as_ref().map(|p| p.model.as_str()))
            .collect();
        let model = models.first().copied().unwrap_or("?");
        // What a reader should take the rows for depends on which model made the sets.
        let fairer = if model == "dem" {
            "The spring model's rows are then the paper's own comparison: the model it \
             calls conventional against the particle bed (`docs/diagnosis.md`, \
             \"Across models\"); the real test is the paper's measurements."
        } else {
            "A fairer test is a truth scenario with a deliberately different setting, or \
             the sets made on the DEM bed (`scenarios/recordings/dem-made`); the real test \
             is the paper's measurements."
        };
        let _ = writeln!(
            s,
            ">\n> A set synthesised from a model favours that model: scored against the \
             model it came from, a run differs from the trials only by the trial-to-trial \
             scatter and the sensor noise, so those rows test the harness's \
             self-consistency, not the model. Here the sets come from the `{model}` model. \
             {fairer}\n"
        );
    }
    let _ = writeln!(
        s,
        "Bands and intervals: 95 % Student t with n − 1 degrees of freedom over the trials, \
         at common times every {} s. Attack angles only while the board centre is faster \
         than {} m/s; recorded velocities from a straight-line fit over ±{} s of camera \
         frames. Measures: `docs/recordings.md`.\n",
        v.options.band_step_s,
        v.options.track.attack_min_speed_m_s,
        v.options.track.velocity_half_window_s
    );
    let _ = writeln!(s, "## Runs\n");
    let _ = writeln!(s, "| board | model | status | scenario | wall (s) |");
    let _ = writeln!(s, "| --- | --- | --- | --- | --- |");
    for b in &v.boards {
        for (m, r) in &b.models {
            match r {
                ModelRun::Ran {
                    scenario,
                    wall_s,
                    end_reason,
                    ..
                } => {
                    let _ = writeln!(
                        s,
                        "| {} | {} | ran ({end_reason}) | `{}` | {wall_s:.2} |",
                        b.board,
                        m.label(),
                        scenario.display()
                    );
                }
                ModelRun::NotRun { scenario, reason } => {
                    let _ = writeln!(
                        s,
                        "| {} | {} | **not run**: {reason} | `{}` | – |",
                        b.board,
                        m.label(),
                        scenario.display()
                    );
                }
            }
        }
    }
    if v.boards.iter().any(|b| {
        b.models
            .iter()
            .any(|(m, r)| *m == Model::Dem && matches!(r, ModelRun::Ran { .. }))
    }) {
        let _ = writeln!(
            s,
            "\n**The DEM bed.** The shipped DEM scenarios pour Table 2's particles, with the \
             calibrated friction, onto a rough base of fixed particles (`docs/dem-bed.md`). \
             Over eighteen pours at paper scale the boards cut a groove 1-4 mm deep under the \
             loaded edge, edge angles grow as the sidecut radius shrinks, and 107 of the 108 \
             DEM runs are slower than the spring model's. A single run's lateral offset \
             (as here) also carries the push of the packing under its path, tens of \
             millimetres either way: read from runs with the ballast as built and mirrored, \
             the boards turn toward their loaded side in the sidecut's order in the mean, \
             R600 more than Rst on seventeen pours of eighteen and more than R1000 on \
             fourteen, and R1000 more than Rst in the mean but on only eleven of them. The \
             study of every reading and its numbers is \
             `docs/bed-study.md`."
        );
    }
    check_section(&mut s, v);
    let _ = writeln!(s, "\n## Trajectories (Figure 9)\n");
    let _ = writeln!(
        s,
        "Inside the band: fraction of the common times with the run's X and Y both inside \
         the trials' 95 % band (same time), and fraction of the run's path whose Y is inside \
         the band at the mean path's same X (Figure 9's reading). RMSE against the trials' \
         mean over the common times.\n"
    );
    let _ = writeln!(
        s,
        "| board | model | inside X | inside Y | inside X and Y | inside (path) | RMSE X (mm) | RMSE Y (mm) |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- |");
    for b in &v.boards {
        for (m, r) in &b.models {
            if let ModelRun::Ran { score: sc, .. } = r {
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} |",
                    b.board,
                    m.label(),
                    sc.fraction_x,
                    sc.fraction_y,
                    sc.fraction_xy,
                    sc.fraction_path,
                    mm(sc.rmse_x_m),
                    mm(sc.rmse_y_m)
                );
            } else {
                let _ = writeln!(s, "| {} | {} | not run | | | | | |", b.board, m.label());
            }
        }
    }
    let _ = writeln!(
        s,
        "\n## Board centre at {MARK_TIME_S} s (Figure 9's rectangles)\n"
    );
    let _ = writeln!(
        s,
        "| board | test X (m) | test Y (mm) | model | X (m) | Y (mm) | inside X | inside Y | distance (CI units) |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for b in &v.boards {
        for (m, r) in &b.models {
            match r {
                ModelRun::Ran { score: sc, .. } => match &sc.at_0_8 {
                    Some(rc) => {
                        let _ = writeln!(
                            s,
                            "| {} | {:.4} ± {:.4} | {} ± {} | {} | {:.4} | {} | {} | {} | {:.2} |",
                            b.board,
                            rc.x.mean,
                            rc.x.half_width,
                            mm(rc.y.mean),
                            mm(rc.y.half_width),
                            m.label(),
                            rc.sim_x_m,
                            mm(rc.sim_y_m),
                            yes(rc.inside_x),
                            yes(rc.inside_y),
                            rc.distance_ci
                        );
                    }
                    None => {
                        let _ = writeln!(
                            s,
                            "| {} | | | {} | did not reach 0.8 s | | | | |",
                            b.board,
                            m.label()
                        );
                    }
                },
                ModelRun::NotRun { .. } => {
                    let _ = writeln!(s, "| {} | | | {} | not run | | | | |", b.board, m.label());
                }
            }
        }
    }
    let _ = writeln!(s, "\n## Posture maxima (Figure 10)\n");
    let _ = writeln!(
        s,
        "Test: mean ± 95 % CI of the trials' maxima. Degrees.\n\n| board | measure | test | model | value | difference | inside |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- |");
    for b in &v.boards {
        for (name, pick) in [("max abs edge", 0usize), ("max abs attack", 1)] {
            for (m, r) in &b.models {
                match r {
                    ModelRun::Ran { score: sc, .. } => {
                        let a = if pick == 0 {
                            sc.max_edge
                        } else {
                            sc.max_attack
                        };
                        match a {
                            Some(a) => {
                                let _ = writeln!(
                                    s,
                                    "| {} | {name} | {:.3} ± {:.3} | {} | {:.3} | {:+.3} | {} |",
                                    b.board,
                                    a.trials.mean,
                                    a.trials.half_width,
                                    m.label(),
                                    a.sim_deg,
                                    a.diff_deg,
                                    yes(a.inside)
                                );
                            }
                            None => {
                                let _ = writeln!(
                                    s,
                                    "| {} | {name} | n/a | {} | n/a | | |",
                                    b.board,
                                    m.label()
                                );
                            }
                        }
                    }
                    ModelRun::NotRun { .. } => {
                        let _ = writeln!(
                            s,
                            "| {} | {name} | | {} | not run | | |",
                            b.board,
                            m.label()
                        );
                    }
                }
            }
        }
    }
    let _ = writeln!(s, "\n## Which model is closer\n");
    let any = v.boards.iter().any(|b| !b.verdicts.is_empty());
    if any {
        let _ = writeln!(s, "| board | measure | closer |");
        let _ = writeln!(s, "| --- | --- | --- |");
        for b in &v.boards {
            for vd in &b.verdicts {
                let _ = writeln!(s, "| {} | {} | {} |", b.board, vd.measure, vd.closer);
            }
        }
    } else {
        let _ = writeln!(
            s,
            "No board has both models run, so no model is named closer (the DEM rows are \
             not run; see Runs)."
        );
    }
    let _ = writeln!(
        s,
        "\nFigures: `trajectories.png`/`.svg` (Figure 9 style), `postures.png`/`.svg` \
         (Figure 10 style). Every number: `summary.json`. Wall times are the runs' when \
         they were simulated (a run from the run cache keeps its time)."
    );
    s
}

/// The pass/fail section: each model's ensemble against the trials.
fn check_section(s: &mut String, v: &Validation) {
    let e = &v.options.ensemble;
    let _ = writeln!(s, "\n## The check: like with like\n");
    let _ = writeln!(
        s,
        "Each model is run as an ensemble: once with each trial's own draws (start \
         offsets, heading, ballast angle, sensor biases) when the set documents them (a \
         synthetic set's metadata), otherwise {} times with seeded draws of the scatter \
         `carve synth` draws (seed {}); every run is observed through the same noisy rig \
         and read back as the recorded trials are. A single run at the nominal start is not comparable with the trials: \
         they carry scatter and noise, and the maximum of a noisy signal is biased high. \
         The ensemble's mean is compared with the trials' by two-sample Student intervals \
         (pooled variance: under the hypothesis tested both share one scatter) \
         at {:.4} each (family-wise {} over four measures: X and Y of the mean trajectory, \
         mean max |edge|, mean max |attack|). A model passes when its mean trajectory is \
         inside at {:.0} % of the common times or more and both maxima are inside. Rig and \
         scatter: the set's provenance when synthetic, the defaults of \
         `docs/recordings.md` when measured. Differences are ensemble − trials.\n",
        e.runs,
        e.seed,
        1.0 - (1.0 - e.level) / crate::ensemble::MEASURES as f64,
        e.level,
        100.0 * e.min_fraction
    );
    let _ = writeln!(
        s,
        "| board | model | runs | rig | inside X and Y | X at 0.8 s (mm) | Y at 0.8 s (mm) | max abs edge (°) | max abs attack (°) | passes |"
    );
    let _ = writeln!(
        s,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    let diff = |d: Option<crate::ensemble::Difference>, k: f64, p: usize| match d {
        Some(d) => format!(
            "{:.p$} vs {:.p$}: {:+.p$} ± {:.p$}",
            d.ensemble_mean * k,
            d.trials_mean * k,
            d.diff * k,
            d.half_width * k
        ),
        None => "n/a".into(),
    };
    for b in &v.boards {
        for (m, r) in &b.models {
            let line = match r {
                ModelRun::Ran {
                    check: Check::Checked(c),
                    ..
                } => format!(
                    "{} {:?} | {:?} | {:.2} | {} | {} | {} | {} | {}",
                    c.runs,
                    c.draws,
                    c.rig,
                    c.fraction_xy,
                    diff(c.x_at_0_8, 1e3, 1),
                    diff(c.y_at_0_8, 1e3, 1),
                    diff(c.max_edge, 1.0, 3),
                    diff(c.max_attack, 1.0, 3),
                    if c.passes { "**yes**" } else { "**no**" }
                ),
                ModelRun::Ran {
                    check: Check::Skipped { reason },
                    ..
                } => format!("– | | | | | | | not checked: {reason}"),
                ModelRun::NotRun { .. } => "– | | | | | | | not run".into(),
            };
            let _ = writeln!(s, "| {} | {} | {line} |", b.board, m.label());
        }
    }
    for b in &v.boards {
        for (m, r) in &b.models {
            if let ModelRun::Ran {
                check: Check::Checked(c),
                ..
            } = r
            {
                for f in &c.failures {
                    let _ = writeln!(s, "\n- {} {}: {f}", b.board, m.label());
                }
            }
        }
    }
    let _ = writeln!(
        s,
        "\nThe tables below score the single nominal run against the trials' 95 % band of \
         the mean, as Figures 9 and 10 do; they read that run, not the check."
    );
}

fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

/// The Figure 9 style figure: per board, y against x with the trials' band, their mean,
/// each trial, each model, the 0.8 s marks and the trials' 0.8 s rectangle.
pub fn trajectories_figure(v: &Validation) -> Figure {
    let panels = v
        .boards
        .iter()
        .map(|b| {
            let bx: Vec<f64> = b.band.points.iter().map(|p| p.x.mean).collect();
            let mut c = Chart::new(format!("{} ({} trials)", b.board, b.trial_ids.len()))
                .x_label("x down the fall line (m)")
                .y_label("y across the slope (mm)")
                .band(
                    "test 95% CI",
                    bx.clone(),
                    b.band.points.iter().map(|p| p.y.lo() * 1e3).collect(),
                    b.band.points.iter().map(|p| p.y.hi() * 1e3).collect(),
                    Rgb::RED,
                );
            for (i, t) in b.trials.iter().enumerate() {
                let name = if i == 0 { "trials" } else { "" };
                c = c.layer(carve_plot::Layer::Line {
                    name: name.into(),
                    points: t.centre.iter().map(|p| (p.x, p.y * 1e3)).collect(),
                    color: Rgb(200, 200, 200),
                    width: 1,
                    dashed: false,
                });
            }
            c = c.line(
                "test mean",
                b.band
                    .points
                    .iter()
                    .map(|p| (p.x.mean, p.y.mean * 1e3))
                    .collect(),
                Rgb::RED,
            );
            for (m, r) in &b.models {
                if let ModelRun::Ran { track, .. } = r {
                    c = c.line(
                        m.label(),
                        track.centre.iter().map(|p| (p.x, p.y * 1e3)).collect(),
                        m.colour(),
                    );
                    if let Some(p) = track.position_at(MARK_TIME_S) {
                        c = c.scatter("", vec![(p.x, p.y * 1e3)], m.colour(), Marker::Circle);
                    }
                }
            }
            let rect = b.models.iter().find_map(|(_, r)| match r {
                ModelRun::Ran { score, .. } => score.at_0_8,
                ModelRun::NotRun { .. } => None,
            });
            if let Some(r) = rect {
                c = c.rect(
                    "test 0.8 s 95% CI",
                    (r.x.lo(), r.y.lo() * 1e3),
                    (r.x.hi(), r.y.hi() * 1e3),
                    Rgb::RED,
                );
                c = c.scatter(
                    "",
                    vec![(r.x.mean, r.y.mean * 1e3)],
                    Rgb::RED,
                    Marker::Cross,
                );
            }
            c.legend(LegendPos::UpperLeft).into()
        })
        .collect();
    let kind = if v.boards.iter().any(|b| b.kind == Kind::Synthetic) {
        " (SYNTHETIC recordings)"
    } else {
        ""
    };
    Figure::grid(panels, v.boards.len().max(1))
        .title(format!("Board-centre trajectories{kind}"))
        .panel_size(520, 480)
}

/// The Figure 10 style figure: maximum |edge| and |attack| angles per board, the
/// trials' mean ± 95 % CI as error bars and each model's value.
pub fn postures_figure(v: &Validation) -> Figure {
    let ticks: Vec<(f64, String)> = v
        .boards
        .iter()
        .enumerate()
        .map(|(i, b)| (i as f64, b.board.clone()))
        .collect();
    let n = v.boards.len() as f64;
    let panel = |title: &str, label: &str, pick: usize| {
        let mut c = Chart::new(title)
            .x_label("board")
            .y_label(label)
            .x_range(-0.5, n - 0.5)
            .x_ticks(ticks.clone())
            .legend(LegendPos::UpperRight);
        let test: Vec<ErrorPoint> = v
            .boards
            .iter()
            .enumerate()
            .filter_map(|(i, b)| {
                let vals: Vec<f64> = b
                    .trial_maxima_deg
                    .iter()
                    .map(|(e, a)| if pick == 0 { *e } else { a.unwrap_or(f64::NAN) })
                    .collect();
                crate::stats::mean_ci95(&vals).map(|ci| ErrorPoint {
                    x: i as f64,
                    y: ci.mean,
                    lo: ci.lo(),
                    hi: ci.hi(),
                })
            })
            .collect();
        c = c.error_bars("test mean ± 95% CI", test, Rgb::RED);
        for (k, m) in Model::ALL.iter().enumerate() {
            let pts: Vec<(f64, f64)> = v
                .boards
                .iter()
                .enumerate()
                .filter_map(|(i, b)| {
                    b.models.iter().find_map(|(mm, r)| match r {
                        ModelRun::Ran { track, .. } if mm == m => {
                            let val = if pick == 0 {
                                Some(track.max_abs_edge_deg)
                            } else {
                                track.max_abs_attack_deg
                            };
                            val.map(|y| (i as f64 + 0.12 * (k as f64 + 1.0), y))
                        }
                        _ => None,
                    })
                })
                .collect();
            if !pts.is_empty() {
                let marker = if *m == Model::Dem {
                    Marker::Triangle
                } else {
                    Marker::Square
                };
                c = c.scatter(m.label(), pts, m.colour(), marker);
            }
        }
        c.into()
    };
    Figure::grid(
        vec![
            panel("Maximum edge angle", "max |edge angle| (deg)", 0),
            panel("Maximum attack angle", "max |attack angle| (deg)", 1),
        ],
        2,
    )
    .title("Board posture maxima")
    .panel_size(520, 450)
}

/// Writes report.md, summary.json and both figures (PNG and SVG) into `out` (created
/// if missing); returns the files written. The text files are written atomically
/// (`carve-io`): a failed write leaves no partial file under its name.
pub fn write_outputs(v: &Validation, out: &Path) -> Result<Vec<PathBuf>, HarnessError> {
    std::fs::create_dir_all(out).map_err(|source| HarnessError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let write = |name: &str, text: String| -> Result<PathBuf, HarnessError> {
        let p = out.join(name);
        carve_io::write_atomic(&p, text)?;
        Ok(p)
    };
    let mut files = vec![write("report.md", report(v))?];
    let json = serde_json::to_string_pretty(v)
        .map_err(|e| HarnessError::Invalid(format!("summary.json: {e}")))?;
    files.push(write("summary.json", json + "\n")?);
    for (name, fig) in [
        ("trajectories", trajectories_figure(v)),
        ("postures", postures_figure(v)),
    ] {
        for ext in ["png", "svg"] {
            let p = out.join(format!("{name}.{ext}"));
            fig.save(&p)?;
            files.push(p);
        }
    }
    Ok(files)
}
