//! carve-diagnose: when a simulation and its recordings differ, locate the mismatch,
//! name the physics the model left out, model it, refit, and show the fit improve
//! (`carve diagnose`, `docs/diagnosis.md`).
//!
//! 1. **Locate** ([`locate`]): per channel, when the run leaves the recordings' 95 %
//!    band, how large the gap gets and how it grows.
//! 2. **Attribute** ([`fit`]): the residual is regressed on the sensitivities of the
//!    channels to every candidate of the [`catalogue`] (sparse regression in the manner
//!    of SINDy), each candidate and small combinations are refined by forward
//!    simulation (Gauss–Newton), and ranked by an information criterion on held-out
//!    trials (leave one trial out).
//! 3. **Show** ([`report`]): report.json, report.md, the before/after figure, and the
//!    refitted scenario, which `carve run` reproduces.
//!
//! A verdict of missing physics needs the best candidate to beat the base scenario on
//! held-out trials consistently (paired t test) and materially; otherwise the verdict is
//! that nothing beats the baseline beyond the recordings' own scatter. What cannot be
//! judged (too few trials, too short, a channel missing) is said, never guessed.

pub mod catalogue;
pub mod channels;
pub mod data;
pub mod error;
pub mod fit;
pub mod locate;
pub mod report;
pub mod sim;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;
use serde::Serialize;

pub use catalogue::{Effect, ModelKind};
pub use channels::{Channel, ObserveOptions, Series};
pub use error::DiagnoseError;
pub use locate::Located;

use crate::data::Data;
use crate::fit::{paired_p, stlsq, Problem, Refined, Term};
use crate::sim::Simulator;

/// What to diagnose and how.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Options {
    /// The base scenario (what the user simulated).
    pub scenario: PathBuf,
    /// The recording set.
    pub recordings: PathBuf,
    /// The candidates to consider. Default: the whole catalogue.
    pub effects: Vec<Effect>,
    /// How trials and runs become channels.
    pub observe: ObserveOptions,
    /// Resolution floor of each channel's scatter (see [`Channel::default_floor`]).
    pub floors: [f64; channels::N_CHANNELS],
    /// Shortest recordings that can be judged, s. Default 0.2.
    pub min_duration_s: f64,
    /// Significance level of the paired held-out test. Default 0.01.
    pub alpha: f64,
    /// Smallest share of the baseline's held-out loss a candidate must remove to count.
    /// Default 0.2.
    pub materiality: f64,
    /// Threshold of the sparse regression (share of the residual norm). Default 0.1.
    pub stlsq_threshold: f64,
    /// An effect of its parameter's typical size that moves the channels by less than
    /// this (in units of the trials' scatter, weighted norm) is not identifiable.
    /// Default 0.05.
    pub identifiability: f64,
    /// A not-judged effect whose sensitivities correlate with the verdict's beyond this
    /// is named in a caution. Default 0.9.
    pub confound_correlation: f64,
    /// Gauss–Newton iterations per candidate. Default 6.
    pub max_iterations: usize,
    /// Pairs are formed from this many best single candidates. Default 3.
    pub pairs_from_top: usize,
}

impl Options {
    /// Defaults for a scenario and a recording set.
    pub fn new(scenario: &Path, recordings: &Path) -> Self {
        let mut floors = [0.0; channels::N_CHANNELS];
        for c in Channel::ALL {
            floors[c.index()] = c.default_floor();
        }
        Self {
            scenario: scenario.to_path_buf(),
            recordings: recordings.to_path_buf(),
            effects: Effect::ALL.to_vec(),
            observe: ObserveOptions::default(),
            floors,
            min_duration_s: 0.2,
            alpha: 0.01,
            materiality: 0.2,
            stlsq_threshold: 0.1,
            identifiability: 0.05,
            confound_correlation: 0.9,
            max_iterations: 6,
            pairs_from_top: 3,
        }
    }

    fn check(&self) -> Result<(), DiagnoseError> {
        let bad = |name, value: f64, valid: &str| {
            Err(DiagnoseError::Option {
                name,
                value: value.to_string(),
                valid: valid.into(),
            })
        };
        if !(self.observe.grid_step_s.is_finite() && self.observe.grid_step_s >= 1e-4) {
            return bad(
                "grid_step_s",
                self.observe.grid_step_s,
                "at least 1e-4 s, finite",
            );
        }
        if !(self.alpha > 0.0 && self.alpha < 0.5) {
            return bad("alpha", self.alpha, "in (0, 0.5)");
        }
        if !(0.0..1.0).contains(&self.materiality) {
            return bad("materiality", self.materiality, "in [0, 1)");
        }
        if self.effects.is_empty() {
            return Err(DiagnoseError::Option {
                name: "effects",
                value: "none".into(),
                valid: format!("one or more of: {}", catalogue::keys()),
            });
        }
        Ok(())
    }
}

/// The verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// A candidate beats the base scenario on held-out trials, consistently and
    /// materially.
    MissingPhysics,
    /// Nothing beats the base scenario beyond the recordings' own scatter.
    None,
    /// The recordings do not allow a verdict (see `not_judged`).
    NotJudged,
}

/// One fitted parameter of a candidate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamValue {
    /// The effect it belongs to.
    pub effect: Effect,
    /// The fitted change θ's name.
    pub name: &'static str,
    /// The fitted change θ from the base scenario.
    pub change: f64,
    /// Its jackknife standard error over trials.
    pub change_se: f64,
    /// Unit of the change.
    pub unit: &'static str,
    /// The scenario field the refit sets.
    pub field: &'static str,
    /// The field's value after the refit.
    pub value: f64,
    /// Standard error of the field's value (the change's, carried through the field's
    /// relation to the fitted parameter).
    pub value_se: f64,
    /// Unit of the field.
    pub field_unit: &'static str,
}

/// A candidate: one effect or a small combination, refined and scored.
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    /// Its name: the effects' keys joined by `+` (`drag`, `drag+cog_y`).
    pub effect: String,
    /// Its effects.
    pub effects: Vec<Effect>,
    /// The refitted scenario fields and their values (field → value, field units).
    pub params: BTreeMap<String, f64>,
    /// Jackknife standard error of each field's value (field → s.e., field units).
    pub uncertainty: BTreeMap<String, f64>,
    /// The fitted parameters in full: change, its s.e., the field written.
    pub parameters: Vec<ParamValue>,
    /// Information criterion on held-out trials (lower is better): N·L̄ + k ln N with
    /// L̄ the mean held-out loss, N = trials × channels, k parameters.
    pub score: f64,
    /// Mean held-out loss (1 ≈ within the trials' scatter).
    pub heldout_loss: f64,
    /// Held-out loss per trial.
    pub heldout_losses: Vec<f64>,
    /// One-sided paired t test p-value of its improvement over the baseline.
    pub p_value: f64,
    /// Share of the baseline's held-out loss it removes.
    pub improvement: f64,
    /// True when p < alpha and improvement ≥ materiality.
    pub significant: bool,
    /// RMS distance of the board centre from the trials' mean, base scenario, m.
    pub rmse_before: f64,
    /// The same after the refit, m.
    pub rmse_after: f64,
    /// For a significant candidate: the significant single effects that neither beat
    /// it nor are beaten by it on the held-out trials (paired tests, p > 0.05 both
    /// ways): the recordings cannot tell them apart from it. Empty for the others.
    pub confounded_with: Vec<Effect>,
    /// Gauss–Newton iterations.
    pub iterations: usize,
    /// Whether the refinement converged.
    pub converged: bool,
    /// The refitted run's channels.
    #[serde(skip)]
    pub run: Arc<Series>,
}

impl Candidate {
    /// The candidate's name: effect keys joined by `+`.
    pub fn name(&self) -> String {
        self.effect.clone()
    }
}

/// Something that could not be judged, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NotJudged {
    /// The effect concerned, or none when the whole verdict is concerned.
    pub effect: Option<Effect>,
    /// Why.
    pub reason: String,
}

/// How much a typical-size change of each candidate moves the channels.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sensitivity {
    /// The effect.
    pub effect: Effect,
    /// Weighted norm of the channels' change for a change of the parameter's typical
    /// size (in units of the trials' scatter).
    pub typical_change: f64,
    /// The typical size used.
    pub typical_size: f64,
}

/// The baseline's scores.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Baseline {
    /// Information criterion on held-out trials (nothing fitted, k = 0).
    pub score: f64,
    /// Mean held-out loss.
    pub heldout_loss: f64,
    /// Held-out loss per trial.
    pub heldout_losses: Vec<f64>,
    /// RMS distance of the board centre from the trials' mean, m.
    pub rmse: f64,
}

/// The outcome of a diagnosis.
#[derive(Debug, Clone, Serialize)]
pub struct Diagnosis {
    /// The verdict.
    pub verdict: Verdict,
    /// The verdict in words.
    pub verdict_text: String,
    /// Per-channel departures of the base scenario.
    pub located: Vec<Located>,
    /// The departures in words.
    pub located_summary: String,
    /// The channel that departs first.
    pub first_departure: Option<Channel>,
    /// Candidates, best (lowest score) first.
    pub candidates: Vec<Candidate>,
    /// The sparse regression of the residual on every identifiable candidate.
    pub attribution: Vec<Term>,
    /// What could not be judged.
    pub not_judged: Vec<NotJudged>,
    /// Sensitivities of the candidates at the base scenario.
    pub sensitivities: Vec<Sensitivity>,
    /// The base scenario's scores.
    pub baseline: Option<Baseline>,
    /// The base scenario file.
    pub scenario: PathBuf,
    /// The recording set.
    pub recordings: PathBuf,
    /// The board.
    pub board: String,
    /// Snow model name.
    pub model: String,
    /// True when the recordings are synthetic.
    pub synthetic: bool,
    /// Trial ids.
    pub trials: Vec<String>,
    /// Channels compared.
    pub channels: Vec<Channel>,
    /// Compared span, s.
    pub duration_s: f64,
    /// Forward simulations run.
    pub simulations: usize,
    /// Candidate runs that failed (the fit treated them as infeasible), with why.
    pub failed_runs: Vec<String>,
    /// The options used.
    pub options: Options,
    /// The recordings as compared (for figures).
    #[serde(skip)]
    pub data: Option<Data>,
    /// The base scenario's run.
    #[serde(skip)]
    pub baseline_run: Option<Arc<Series>>,
    /// The base scenario with the verdict's effects applied (physical effects only).
    #[serde(skip)]
    pub refitted: Option<carve_scenario::Scenario>,
}

impl Diagnosis {
    /// The best candidate when the verdict is missing physics.
    pub fn found(&self) -> Option<&Candidate> {
        (self.verdict == Verdict::MissingPhysics)
            .then(|| self.candidates.first())
            .flatten()
    }
}

/// Runs a diagnosis; `progress` gets one line per stage.
pub fn diagnose(
    opts: &Options,
    progress: &mut dyn FnMut(&str),
) -> Result<Diagnosis, DiagnoseError> {
    opts.check()?;
    let scenario = carve_scenario::load(&opts.scenario)?;
    let set = carve_harness::read_set(&opts.recordings)?;
    let board_path = if scenario.board.is_absolute() {
        scenario.board.clone()
    } else {
        opts.scenario
            .parent()
            .unwrap_or(Path::new("."))
            .join(&scenario.board)
    };
    let board_name = carve_board_name(&board_path, &opts.scenario)?;
    if board_name != set.meta.board {
        return Err(DiagnoseError::BoardMismatch {
            recordings: opts.recordings.clone(),
            scenario: opts.scenario.clone(),
            recorded: set.meta.board.clone(),
            simulated: board_name,
        });
    }
    let model = ModelKind::of(&scenario);
    let mut diag = Diagnosis {
        verdict: Verdict::NotJudged,
        verdict_text: String::new(),
        located: Vec::new(),
        located_summary: String::new(),
        first_departure: None,
        candidates: Vec::new(),
        attribution: Vec::new(),
        not_judged: Vec::new(),
        sensitivities: Vec::new(),
        baseline: None,
        scenario: opts.scenario.clone(),
        recordings: opts.recordings.clone(),
        board: board_name,
        model: scenario.snow.name().to_string(),
        synthetic: set.meta.kind == carve_harness::Kind::Synthetic,
        trials: set.trials.iter().map(|t| t.id.clone()).collect(),
        channels: Vec::new(),
        duration_s: 0.0,
        simulations: 0,
        failed_runs: Vec::new(),
        options: opts.clone(),
        data: None,
        baseline_run: None,
        refitted: None,
    };
    let whole = |reason: String| NotJudged {
        effect: None,
        reason,
    };

    // The compared span: every trial and the scenario cover it.
    let t_end = set
        .trials
        .iter()
        .map(channels::trial_end)
        .fold(scenario.duration_s, f64::min);
    diag.duration_s = t_end.max(0.0);
    if t_end < opts.min_duration_s {
        diag.not_judged.push(whole(format!(
            "the recordings cover {:.3} s (the shortest trial, or the scenario's duration); \
             a diagnosis needs at least {:.3} s to see a gap grow",
            t_end.max(0.0),
            opts.min_duration_s
        )));
        diag.verdict_text = "Not judged: the recordings are too short.".into();
        return Ok(diag);
    }
    let grid = channels::grid(opts.observe.grid_step_s, t_end);
    let with_accel = set.trials.iter().all(channels::trial_has_accelerometer);
    let channels: Vec<Channel> = Channel::ALL
        .into_iter()
        .filter(|c| with_accel || !c.needs_accelerometer())
        .collect();
    if !with_accel {
        diag.not_judged.push(whole(
            "the recordings have no accelerometer columns (acc_x_m_s2 ...) in every trial: \
             the specific-force channels are not compared"
                .into(),
        ));
    }
    let trials: Vec<Series> = set
        .trials
        .iter()
        .map(|t| channels::observe_trial(t, &set.meta, &grid, &opts.observe))
        .collect();

    progress(&format!(
        "diagnose: {} trials of {}, {:.2} s on a {} s grid; base scenario run",
        set.trials.len(),
        diag.board,
        t_end,
        opts.observe.grid_step_s
    ));
    let sim = Simulator::new(
        scenario.clone(),
        &opts.scenario,
        grid,
        opts.observe,
        channels::Rig {
            camera_rate_hz: set.meta.camera_rate_hz,
            imu_rate_hz: set.meta.imu_rate_hz,
            accelerometer: with_accel,
        },
    );
    let baseline = sim.eval(&[])?;
    let data = Data::new(
        diag.trials.clone(),
        trials,
        &baseline,
        channels,
        &opts.floors,
    );
    diag.channels = data.active_channels();
    diag.baseline_run = Some(baseline.clone());
    let n = data.n();
    if n >= 2 {
        diag.located = locate::locate(&data, &baseline);
        diag.located_summary = locate::summary(&diag.located);
        diag.first_departure = locate::first_departure(&diag.located).map(|l| l.channel);
    } else {
        diag.not_judged.push(whole(format!(
            "{n} trial: a 95% confidence interval of the mean needs at least 2 trials, so \
             nothing can be located"
        )));
    }
    if n < 3 {
        diag.not_judged.push(whole(format!(
            "{}: scoring a candidate on held-out trials needs at least 3 (fit on \
             the others, test on each in turn)",
            trials_words(n)
        )));
        diag.verdict_text = format!(
            "Not judged: {} are too few for a verdict (at least 3 are needed).",
            trials_words(n)
        );
        diag.simulations = sim.runs();
        diag.data = Some(data);
        return Ok(diag);
    }

    // The catalogue on this model and these channels.
    let mut fit_effects = Vec::new();
    let mut probe_effects = Vec::new();
    for &e in &opts.effects {
        if let Some(why) = e.unsupported(model) {
            diag.not_judged.push(NotJudged {
                effect: Some(e),
                reason: why.into(),
            });
            continue;
        }
        probe_effects.push(e);
        match e.needs() {
            Some((c, why)) if !data.active_channels().contains(&c) => {
                diag.not_judged.push(NotJudged {
                    effect: Some(e),
                    reason: format!("needs the {} channel ({}): {why}", c.key(), c.label()),
                });
            }
            _ => fit_effects.push(e),
        }
    }

    let problem = Problem::new(&data, &sim, baseline.clone(), model, opts.max_iterations);
    let f0 = problem.flat(&baseline);
    progress(&format!(
        "diagnose: sensitivities of {} candidate effects",
        probe_effects.len()
    ));
    let zeros = vec![0.0; probe_effects.len()];
    let j0 = problem.jacobian(&probe_effects, &zeros, &f0)?;
    let norm = |c: &[f64]| c.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut identifiable = Vec::new();
    for (i, &e) in probe_effects.iter().enumerate() {
        let p = e.param(model);
        let typical = norm(&j0[i]) * p.scale;
        diag.sensitivities.push(Sensitivity {
            effect: e,
            typical_change: typical,
            typical_size: p.scale,
        });
        if !fit_effects.contains(&e) {
            continue;
        }
        if typical < opts.identifiability {
            diag.not_judged.push(NotJudged {
                effect: Some(e),
                reason: format!(
                    "not identifiable from these recordings: a change of {} {} moves the \
                     compared channels by only {:.3} of the trials' scatter; its signature \
                     ({}) is absent",
                    p.scale,
                    p.unit,
                    typical,
                    e.signature()
                ),
            });
        } else {
            identifiable.push(i);
        }
    }
    let corr = |a: usize, b: usize| {
        let (x, y) = (&j0[a], &j0[b]);
        let d: f64 = x.iter().zip(y).map(|(p, q)| p * q).sum();
        d / (norm(x) * norm(y)).max(1e-300)
    };

    // Sparse regression of the baseline residual on every identifiable effect.
    let r0: Vec<f64> = problem.f_mean.iter().zip(&f0).map(|(a, b)| a - b).collect();
    let id_effects: Vec<Effect> = identifiable.iter().map(|&i| probe_effects[i]).collect();
    let id_cols: Vec<Vec<f64>> = identifiable.iter().map(|&i| j0[i].clone()).collect();
    diag.attribution = stlsq(&id_effects, &id_cols, &r0, opts.stlsq_threshold);

    let base_losses = problem.baseline_losses();
    let n_eff = (n * data.n_channels()) as f64;
    let base_mean = base_losses.iter().sum::<f64>() / n as f64;
    let baseline_rmse = data.rmse_xy(&baseline);
    diag.baseline = Some(Baseline {
        score: n_eff * base_mean,
        heldout_loss: base_mean,
        heldout_losses: base_losses.clone(),
        rmse: baseline_rmse,
    });

    let score = |r: Refined| -> Candidate {
        let ho = problem.held_out(&r);
        let se = ho.jackknife_se();
        let mean = ho.losses.iter().sum::<f64>() / n as f64;
        let k = r.effects.len() as f64;
        let p_value = paired_p(&base_losses, &ho.losses);
        let improvement = if base_mean > 0.0 {
            (base_mean - mean) / base_mean
        } else {
            0.0
        };
        let parameters: Vec<ParamValue> = r
            .effects
            .iter()
            .zip(&r.theta)
            .zip(&se)
            .map(|((&e, &th), &se)| {
                let p = e.param(model);
                let (field, value, field_unit) = e.physical(sim.base(), th);
                // H = 1/softness: s.e.(H) = s.e.(softness) H².
                let value_se = if e == Effect::Plastic && value.is_finite() {
                    se * value * value
                } else {
                    se
                };
                ParamValue {
                    effect: e,
                    name: p.name,
                    change: th,
                    change_se: se,
                    unit: p.unit,
                    field,
                    value,
                    value_se,
                    field_unit,
                }
            })
            .collect();
        Candidate {
            effect: r
                .effects
                .iter()
                .map(|e| e.key())
                .collect::<Vec<_>>()
                .join("+"),
            effects: r.effects.clone(),
            params: parameters
                .iter()
                .map(|p| (p.field.to_string(), p.value))
                .collect(),
            uncertainty: parameters
                .iter()
                .map(|p| (p.field.to_string(), p.value_se))
                .collect(),
            parameters,
            score: n_eff * mean + k * n_eff.ln(),
            heldout_loss: mean,
            heldout_losses: ho.losses,
            p_value,
            improvement,
            significant: p_value < opts.alpha && improvement >= opts.materiality,
            rmse_before: baseline_rmse,
            rmse_after: data.rmse_xy(&r.run),
            confounded_with: Vec::new(),
            iterations: r.iterations,
            converged: r.converged,
            run: r.run,
        }
    };

    progress(&format!(
        "diagnose: refining {} single candidates by forward simulation",
        identifiable.len()
    ));
    let singles: Vec<Result<Refined, DiagnoseError>> = identifiable
        .par_iter()
        .map(|&i| {
            let col = &j0[i];
            let th = fit::lstsq(&[col.as_slice()], &r0, 0.0)
                .map(|x| x[0])
                .unwrap_or(0.0);
            problem.refine(&[probe_effects[i]], &[th], Some(std::slice::from_ref(col)))
        })
        .collect();
    let mut candidates = Vec::new();
    for r in singles {
        candidates.push(score(r?));
    }
    candidates.sort_by(|a, b| a.score.total_cmp(&b.score));

    // Small combinations: pairs of the best singles that beat the baseline, and the
    // sparse regression's set.
    let base_score = n_eff * base_mean;
    let top: Vec<Effect> = candidates
        .iter()
        .filter(|c| c.score < base_score)
        .take(opts.pairs_from_top)
        .map(|c| c.effects[0])
        .collect();
    let mut combos: Vec<Vec<Effect>> = Vec::new();
    for a in 0..top.len() {
        for b in a + 1..top.len() {
            combos.push(vec![top[a], top[b]]);
        }
    }
    let kept: Vec<Effect> = diag
        .attribution
        .iter()
        .filter(|t| t.kept)
        .map(|t| t.effect)
        .collect();
    if (2..=4).contains(&kept.len()) && !combos.iter().any(|c| same_set(c, &kept)) {
        combos.push(kept);
    }
    if !combos.is_empty() {
        progress(&format!(
            "diagnose: refining {} combinations ({} simulations so far)",
            combos.len(),
            sim.runs()
        ));
    }
    let refined: Vec<Result<Refined, DiagnoseError>> = combos
        .par_iter()
        .map(|c| {
            let idx: Vec<usize> = c
                .iter()
                .map(|e| probe_effects.iter().position(|x| x == e).unwrap_or(0))
                .collect();
            let cols: Vec<&[f64]> = idx.iter().map(|&i| j0[i].as_slice()).collect();
            let th = fit::lstsq(&cols, &r0, 1e-6).unwrap_or_else(|| vec![0.0; c.len()]);
            problem.refine(c, &th, None)
        })
        .collect();
    for r in refined {
        candidates.push(score(r?));
    }
    candidates.sort_by(|a, b| a.score.total_cmp(&b.score));
    // Confounded: a single effect that the candidate does not beat significantly on the
    // held-out trials explains the recordings as well, whatever the sensitivities'
    // resemblance.
    let singles: Vec<(Effect, Vec<f64>)> = candidates
        .iter()
        .filter(|c| c.effects.len() == 1)
        .map(|c| (c.effects[0], c.heldout_losses.clone()))
        .collect();
    let significant: Vec<Effect> = candidates
        .iter()
        .filter(|c| c.effects.len() == 1 && c.significant)
        .map(|c| c.effects[0])
        .collect();
    for c in candidates.iter_mut().filter(|c| c.significant) {
        c.confounded_with = singles
            .iter()
            .filter(|(e, l)| {
                significant.contains(e)
                    && !c.effects.contains(e)
                    && paired_p(l, &c.heldout_losses) > 0.05
                    && paired_p(&c.heldout_losses, l) > 0.05
            })
            .map(|(e, _)| *e)
            .collect();
    }
    diag.candidates = candidates;
    diag.simulations = sim.runs();
    diag.failed_runs = sim.failures();

    // The verdict.
    match diag.candidates.first() {
        Some(best) if best.significant => {
            diag.verdict = Verdict::MissingPhysics;
            diag.verdict_text = found_words(best, base_mean);
            let mut s = sim.scenario(
                &best
                    .effects
                    .iter()
                    .copied()
                    .zip(best.parameters.iter().map(|p| p.change))
                    .collect::<Vec<_>>(),
            );
            s.board = std::fs::canonicalize(&board_path).unwrap_or(board_path.clone());
            absolute_material(&mut s, &opts.scenario);
            s.name = format!("{} (refitted by carve diagnose: {})", s.name, best.name());
            diag.refitted = Some(s);
        }
        Some(best) => {
            diag.verdict = Verdict::None;
            diag.verdict_text = format!(
                "No significant missing physics: no candidate beats the base scenario beyond \
                 the recordings' own scatter. The best, {} ({}), changes the held-out loss \
                 from {:.3} to {:.3} (p = {:.3}; a verdict needs p < {} and at least {:.0}% \
                 of the loss removed).",
                best.name(),
                best.effects
                    .iter()
                    .map(|e| e.label())
                    .collect::<Vec<_>>()
                    .join(" + "),
                base_mean,
                best.heldout_loss,
                best.p_value,
                opts.alpha,
                opts.materiality * 100.0
            );
        }
        None => {
            diag.verdict = Verdict::None;
            diag.verdict_text = "No significant missing physics: no candidate of the \
                                 catalogue is identifiable from these recordings."
                .into();
        }
    }
    for nj in &diag.not_judged {
        if let (Some(e), Some(best)) = (nj.effect, diag.found()) {
            let i = probe_effects.iter().position(|x| *x == e);
            let b = probe_effects.iter().position(|x| *x == best.effects[0]);
            if let (Some(i), Some(b)) = (i, b) {
                if corr(i, b).abs() > opts.confound_correlation {
                    diag.verdict_text.push_str(&format!(
                        " Caution: {} could not be judged and would look the same here ({}).",
                        e.label(),
                        nj.reason
                    ));
                }
            }
        }
    }
    diag.data = Some(data);
    progress(&format!(
        "diagnose: {} ({} simulations)",
        diag.verdict_text, diag.simulations
    ));
    Ok(diag)
}

fn trials_words(n: usize) -> String {
    if n == 1 {
        "1 trial".into()
    } else {
        format!("{n} trials")
    }
}

fn same_set(a: &[Effect], b: &[Effect]) -> bool {
    a.len() == b.len() && a.iter().all(|e| b.contains(e))
}

fn found_words(best: &Candidate, base_loss: f64) -> String {
    let params: Vec<String> = best
        .parameters
        .iter()
        .map(|p| {
            format!(
                "{}: {} = {} {} (change {} {})",
                p.effect.label(),
                p.field,
                report::plus_minus(p.value, p.value_se),
                p.field_unit,
                report::plus_minus(p.change, p.change_se),
                p.unit
            )
        })
        .collect();
    let mut s = format!(
        "Missing physics: {}. Refitted, it lowers the held-out loss from {:.3} to {:.3} \
         (p = {:.2e}) and the board-centre RMSE from {:.2} mm to {:.2} mm.",
        params.join("; "),
        base_loss,
        best.heldout_loss,
        best.p_value,
        best.rmse_before * 1e3,
        best.rmse_after * 1e3
    );
    if best.effects.iter().any(|e| e.is_measurement()) {
        s.push_str(
            " The camera-sensor time offset is an effect of the measurement, not of the \
             physics: correct the recordings' camera times; the refitted scenario carries \
             only the physical effects.",
        );
    }
    if !best.confounded_with.is_empty() {
        s.push_str(&format!(
            " Its signature cannot be told apart here from: {}.",
            best.confounded_with
                .iter()
                .map(|e| e.label())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    s
}

/// Name of the board a scenario rides, from its board file (parsed, not built).
fn carve_board_name(board: &Path, scenario: &Path) -> Result<String, DiagnoseError> {
    let text = std::fs::read_to_string(board).map_err(|e| DiagnoseError::Board {
        scenario: scenario.to_path_buf(),
        message: format!("{}: {e}", board.display()),
    })?;
    carve_board::parse_spec(&text, board)
        .map(|spec| spec.name)
        .map_err(|e| DiagnoseError::Board {
            scenario: scenario.to_path_buf(),
            message: e.to_string(),
        })
}

/// Makes a DEM scenario's material path absolute (the refitted scenario is written
/// elsewhere).
fn absolute_material(s: &mut carve_scenario::Scenario, scenario_path: &Path) {
    if let carve_scenario::SnowModel::Dem {
        material: Some(m), ..
    } = &mut s.snow
    {
        if m.is_relative() {
            let p = scenario_path.parent().unwrap_or(Path::new(".")).join(&*m);
            *m = std::fs::canonicalize(&p).unwrap_or(p);
        }
    }
}
