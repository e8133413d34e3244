//! Several boards at once (`carve diagnose A.ron B.ron C.ron --recordings DA
//! --recordings DB --recordings DC`; `docs/diagnosis.md`, "Several boards"): one
//! diagnosis of every board's scenario against its own recording set, in which the
//! parameters of the snow and the air (friction, damping, drag, the slope, the friction
//! laws, plastic sinkage) are one value shared by every board, and a board's own
//! parameters (its centre of gravity along and across) are one value per board.
//!
//! The residual of every board is weighted as in a single diagnosis (in units of that
//! set's scatter, every channel alike) and the boards' residuals are stacked, so each
//! board weighs the same. Candidates are refined by forward simulation (Gauss–Newton on
//! the stacked residual) and scored two ways:
//!
//! - **held out by trial**: each trial of each board in turn, the parameters refitted
//!   (linearised about the optimum) with that trial left out of its board's mean; the
//!   information criterion and the paired test use these losses;
//! - **held out by board**: each board in turn, the shared parameters (and the other
//!   boards' own) refitted on the other boards alone and the board's own parameters at
//!   the base scenario's: fit on two boards, score on the third. A candidate with a
//!   shared parameter is significant only if this also beats the base scenario: a
//!   shared value must carry over to a board it was not fitted on.
//!
//! The search and the evidence are the single diagnosis's: forward selection on the
//! stacked residual with its backward step (`forward_selection`), and a candidate
//! whose fit leaves, on any board, a channel outside the band that none of the terms
//! acting on that board can move is ruled out (`rank::ruled_out` per board), never the
//! answer, and named with the reason.
//!
//! Measurement effects (time offset, marker height) belong to one set's rig and the
//! static-to-dynamic decay speed needs its partner: they are not judged here (diagnose
//! each set alone for them).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;
use serde::Serialize;

use crate::catalogue::{Effect, ModelKind, Param};
use crate::channels::{self, Channel, Series};
use crate::data::{dist2, norm, Data};
use crate::error::DiagnoseError;
use crate::fit::{
    damped_gauss_newton, forward_selection, lstsq, member_jackknife_se, paired_p, same_terms,
    HeldOut, Residual, Step,
};
use crate::locate::{self, Located};
use crate::options::Options;
use crate::outcome::Verdict;
use crate::rank::{self, Evidence};
use crate::sim::{Setting, Simulator};

/// One board's case: its base scenario and its recording set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoardCase {
    /// The base scenario file.
    pub scenario: PathBuf,
    /// The recording set of that board.
    pub recordings: PathBuf,
}

/// A fitted term: an effect, shared by every board (`board` `None`) or one board's own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub struct BoardTerm {
    /// The effect.
    pub effect: Effect,
    /// Index of the board (in the order given) whose own parameter this is; `None`
    /// for a parameter shared by every board.
    pub board: Option<usize>,
}

/// True for the effects that are a board's own (its centre of gravity): fitted one
/// value per board; every other judged effect is the snow's, the air's or the slope's,
/// one value for all boards.
pub fn is_per_board(e: Effect) -> bool {
    matches!(e, Effect::CogX | Effect::CogY)
}

/// A term's fitted value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TermValue {
    /// The effect.
    pub effect: Effect,
    /// The board whose own parameter it is (its name), or `None` when shared.
    pub board: Option<String>,
    /// The fitted change's name.
    pub name: &'static str,
    /// The fitted change θ from the base scenarios.
    pub change: f64,
    /// Its standard error: the jackknife's over every board's trials, with ensembles
    /// their own noise added in quadrature, inflated by √max(1, L) with L the mean
    /// held-out-by-trial loss.
    pub change_se: f64,
    /// With ensembles, the standard error their own noise gives the fit (each board's
    /// jackknife over its members, summed over the boards: `Stack::ensemble_se`); 0
    /// without.
    pub change_se_ensemble: f64,
    /// Unit of the change.
    pub unit: &'static str,
}

/// A candidate of a several-board diagnosis, refined and scored.
#[derive(Debug, Clone, Serialize)]
pub struct BoardsCandidate {
    /// Its name: the terms joined by `+`, a board's own term as `cog_y@R1000`.
    pub name: String,
    /// Its terms.
    pub terms: Vec<BoardTerm>,
    /// The fitted values.
    pub parameters: Vec<TermValue>,
    /// Information criterion on the trials held out (lower is better): N·L̄ + k ln N,
    /// N the trials × channels summed over the boards.
    pub score: f64,
    /// Mean held-out-by-trial loss over every board's trials.
    pub heldout_loss: f64,
    /// Held-out-by-trial loss per trial, boards in the order given.
    pub heldout_losses: Vec<f64>,
    /// One-sided paired p-value of the held-out-by-trial improvement.
    pub p_value: f64,
    /// Mean held-out-by-board loss (fit on the other boards, score this one's trials).
    pub heldout_loss_by_board: f64,
    /// Held-out-by-board loss per trial.
    pub heldout_losses_by_board: Vec<f64>,
    /// One-sided paired p-value of the held-out-by-board improvement.
    pub p_value_by_board: f64,
    /// Share of the base scenarios' held-out-by-trial loss removed.
    pub improvement: f64,
    /// p < alpha and improvement ≥ materiality held out by trial, no parameter flagged,
    /// nothing rules it out, and, for a candidate with a shared term, p < alpha held
    /// out by board.
    pub significant: bool,
    /// Why the evidence rules it out, if it does: on some board, its fit leaves a
    /// channel outside the band that none of the terms acting on that board can move
    /// (`rank::ruled_out` with that board's terms: the shared ones and its own; another
    /// board's own term acts on none of its channels). Never the answer then.
    pub ruled_out: Option<String>,
    /// Parameters zero or at a bound within 2 s.e., in words.
    pub flags: Vec<String>,
    /// Board-centre RMSE per board after the refit, m.
    pub rmse_after: Vec<f64>,
    /// Per board (in the order given), each compared channel's RMS distance of the
    /// refit from the trials' mean in units of the band's half-width
    /// (`locate::band_rms`): above 1 the refit lies outside that board's 95 % band on
    /// average. This is what says whether a shared term brings a board's path and
    /// posture into its band, which the pooled loss alone does not.
    pub band_rms: Vec<BTreeMap<String, f64>>,
}

/// One board of a several-board diagnosis.
#[derive(Debug, Clone, Serialize)]
pub struct BoardSummary {
    /// The board's name.
    pub name: String,
    /// Its case.
    pub case: BoardCase,
    /// Snow model name.
    pub model: String,
    /// Trial ids.
    pub trials: Vec<String>,
    /// Channels compared.
    pub channels: Vec<Channel>,
    /// Compared span, s.
    pub duration_s: f64,
    /// Mean held-out loss of the base scenario on this board's trials.
    pub baseline_loss: f64,
    /// Board-centre RMSE of the base scenario, m.
    pub baseline_rmse: f64,
    /// Each compared channel's band RMS of the base scenario (as
    /// [`BoardsCandidate::band_rms`]).
    pub baseline_band_rms: BTreeMap<String, f64>,
    /// Where and how the base scenario leaves this board's band, per channel, as in a
    /// single diagnosis (`locate`).
    pub located: Vec<Located>,
    /// The same in one paragraph.
    pub located_summary: String,
}

/// The outcome of a several-board diagnosis.
#[derive(Debug, Clone, Serialize)]
pub struct BoardsDiagnosis {
    /// The verdict.
    pub verdict: Verdict,
    /// The verdict in words.
    pub verdict_text: String,
    /// The boards, in the order given.
    pub boards: Vec<BoardSummary>,
    /// Mean held-out loss of the base scenarios over every board's trials.
    pub baseline_loss: f64,
    /// Per trial, boards in the order given.
    pub baseline_losses: Vec<f64>,
    /// Candidates, significant and best (lowest score) first.
    pub candidates: Vec<BoardsCandidate>,
    /// Effects not judged, with why.
    pub not_judged: Vec<(Effect, String)>,
    /// Whether the sinkage was measured from the board's height at rest
    /// (`ObserveOptions::align_z`).
    pub align_z: bool,
    /// True when the verdict's candidate leaves a held-out-by-trial loss above the
    /// options' `mismatch_loss`: it explains part of the gap, and more is missing (the
    /// verdict names the channels still outside the band).
    pub residual_mismatch: bool,
    /// Forward runs used (distinct settings per board), simulated or from the cache.
    pub simulations: usize,
    /// Of those, simulated now. Not in report.json.
    #[serde(skip)]
    pub simulated: usize,
    /// Each board's base scenario with the verdict's terms applied.
    #[serde(skip)]
    pub refitted: Vec<carve_scenario::Scenario>,
}

impl BoardsDiagnosis {
    /// The best candidate when the verdict is missing physics.
    pub fn found(&self) -> Option<&BoardsCandidate> {
        (self.verdict == Verdict::MissingPhysics)
            .then(|| self.candidates.first())
            .flatten()
    }
}

rank::impl_evidence!(BoardsCandidate, |c: &BoardsCandidate| c.name.clone());

struct Board {
    name: String,
    model: ModelKind,
    sim: Simulator,
    data: Data,
    baseline: Arc<Series>,
    f_mean: Vec<f64>,
    f_trials: Vec<Vec<f64>>,
    f_mean_without: Vec<Vec<f64>>,
    nch: f64,
    /// Offset of this board's block in the stacked vectors.
    offset: usize,
}

impl Board {
    fn flat(&self, s: &Series) -> Vec<f64> {
        self.data.flat(s, &self.baseline)
    }
    fn len(&self) -> usize {
        self.f_mean.len()
    }
    fn block<'v>(&self, v: &'v [f64]) -> &'v [f64] {
        &v[self.offset..self.offset + self.len()]
    }
}

/// Every board's run at one setting, and their flattened stack.
type Stacked = (Vec<Arc<Series>>, Vec<f64>);

struct Stack {
    boards: Vec<Board>,
    max_iterations: usize,
}

/// A refined candidate.
#[derive(Clone)]
struct Fit {
    terms: Vec<BoardTerm>,
    theta: Vec<f64>,
    runs: Vec<Arc<Series>>,
    flat: Vec<f64>,
    jac: Vec<Vec<f64>>,
}

impl Stack {
    fn f_mean(&self) -> Vec<f64> {
        self.boards.iter().flat_map(|b| b.f_mean.clone()).collect()
    }

    fn param(&self, e: Effect) -> Param {
        e.param(self.boards[0].model)
    }

    fn setting(terms: &[BoardTerm], theta: &[f64], board: usize) -> Setting {
        terms
            .iter()
            .zip(theta)
            .filter(|(t, _)| t.board.is_none_or(|b| b == board))
            .map(|(t, th)| (t.effect, *th))
            .collect()
    }

    /// Every board's run at θ, in parallel; `None` when any fails.
    fn eval(&self, terms: &[BoardTerm], theta: &[f64]) -> Result<Option<Stacked>, DiagnoseError> {
        let runs: Vec<Option<Arc<Series>>> = self
            .boards
            .par_iter()
            .enumerate()
            .map(|(i, b)| b.sim.try_eval(&Self::setting(terms, theta, i)))
            .collect::<Result<_, _>>()?;
        let Some(runs) = runs.into_iter().collect::<Option<Vec<_>>>() else {
            return Ok(None);
        };
        let flat = self
            .boards
            .iter()
            .zip(&runs)
            .flat_map(|(b, r)| b.flat(r))
            .collect();
        Ok(Some((runs, flat)))
    }

    /// Forward-difference sensitivities of the terms at θ (runs of the columns in
    /// parallel), a quarter of each parameter's scale (the whole scale for an
    /// ensemble: `Simulator::step_fraction`), inward at a bound; a column whose step
    /// fails both ways is zero.
    fn jacobian(
        &self,
        terms: &[BoardTerm],
        theta: &[f64],
        f: &[f64],
    ) -> Result<Vec<Vec<f64>>, DiagnoseError> {
        (0..terms.len())
            .into_par_iter()
            .map(|i| {
                let p = self.param(terms[i].effect);
                let mut h = self.boards[0].sim.step_fraction() * p.scale;
                if theta[i] + h > p.hi {
                    h = -h;
                }
                for h in [h, -h] {
                    let mut th = theta.to_vec();
                    th[i] += h;
                    if let Some((_, fh)) = self.eval(terms, &th)? {
                        return Ok(fh.iter().zip(f).map(|(a, b)| (a - b) / h).collect());
                    }
                }
                Ok(vec![0.0; f.len()])
            })
            .collect()
    }

    fn clamp(&self, terms: &[BoardTerm], theta: &mut [f64]) {
        for (t, term) in theta.iter_mut().zip(terms) {
            let p = self.param(term.effect);
            *t = t.clamp(p.lo, p.hi);
        }
    }

    /// Levenberg–Marquardt damped Gauss–Newton on the stacked residual from `theta0`
    /// (`fit::damped_gauss_newton`, the single diagnosis's, on every board's runs).
    fn refine(&self, terms: &[BoardTerm], theta0: &[f64]) -> Result<Fit, DiagnoseError> {
        let f_mean = self.f_mean();
        let params: Vec<Param> = terms.iter().map(|t| self.param(t.effect)).collect();
        let g = damped_gauss_newton(
            &Residual {
                params: &params,
                target: &f_mean,
                eval: &|theta| self.eval(terms, theta),
                base: &|| {
                    self.eval(terms, &vec![0.0; terms.len()])?.ok_or_else(|| {
                        DiagnoseError::Internal("the base scenarios' runs failed".into())
                    })
                },
                jacobian: &|theta, f| self.jacobian(terms, theta, f),
            },
            theta0,
            self.max_iterations,
        )?;
        Ok(Fit {
            terms: terms.to_vec(),
            theta: g.theta,
            runs: g.run,
            flat: g.flat,
            jac: g.jac,
        })
    }

    /// The standard error the boards' ensembles' own noise gives a fit, zero without
    /// ensembles: for each board, a jackknife over its members at the fit (the mean of
    /// all but one member in that board's block, the fit refitted linearised as the
    /// held-out trials are), the boards' variances summed (their ensembles are drawn
    /// and run apart). A board whose members cannot be read back adds nothing.
    fn ensemble_se(&self, fit: &Fit) -> Vec<f64> {
        let cols: Vec<&[f64]> = fit.jac.iter().map(|c| c.as_slice()).collect();
        let mut var = vec![0.0; fit.theta.len()];
        for (bi, b) in self.boards.iter().enumerate() {
            let members = match b.sim.members_of(&Self::setting(&fit.terms, &fit.theta, bi)) {
                Ok(m) if m.len() >= 2 => m,
                _ => continue,
            };
            let se = member_jackknife_se(&members, &cols, |mean| {
                let mut res = vec![0.0; fit.flat.len()];
                for (i, v) in b.flat(mean).iter().enumerate() {
                    res[b.offset + i] = v - fit.flat[b.offset + i];
                }
                res
            });
            for (v, s) in var.iter_mut().zip(se) {
                *v += s * s;
            }
        }
        var.iter().map(|v| v.sqrt()).collect()
    }

    /// Held out by trial: (held-out θ per trial, loss per trial), boards in order.
    fn held_out_by_trial(&self, fit: &Fit) -> HeldOut {
        let cols: Vec<&[f64]> = fit.jac.iter().map(|c| c.as_slice()).collect();
        let f_mean = self.f_mean();
        let mut thetas = Vec::new();
        let mut losses = Vec::new();
        for b in &self.boards {
            for (j, without) in b.f_mean_without.iter().enumerate() {
                let mut target = f_mean.clone();
                target[b.offset..b.offset + b.len()].copy_from_slice(without);
                let res: Vec<f64> = target.iter().zip(&fit.flat).map(|(a, c)| a - c).collect();
                let delta = lstsq(&cols, &res, 1e-9).unwrap_or_else(|| vec![0.0; cols.len()]);
                let mut th: Vec<f64> = fit.theta.iter().zip(&delta).map(|(a, d)| a + d).collect();
                self.clamp(&fit.terms, &mut th);
                let pred = predict(b, fit, &th);
                losses.push(dist2(&b.f_trials[j], &pred) / b.nch);
                thetas.push(th);
            }
        }
        HeldOut { thetas, losses }
    }

    /// Held out by board: each board's trials scored against the prediction fitted on
    /// the other boards, the board's own terms at the base scenario's value.
    fn held_out_by_board(&self, fit: &Fit) -> Vec<f64> {
        let mut losses = Vec::new();
        for (bi, b) in self.boards.iter().enumerate() {
            let keep: Vec<usize> = (0..fit.terms.len())
                .filter(|&i| fit.terms[i].board != Some(bi))
                .collect();
            let rows = |v: &[f64]| -> Vec<f64> {
                self.boards
                    .iter()
                    .enumerate()
                    .filter(|(o, _)| *o != bi)
                    .flat_map(|(_, o)| o.block(v).to_vec())
                    .collect()
            };
            let f_mean = self.f_mean();
            let res: Vec<f64> = rows(&f_mean)
                .iter()
                .zip(rows(&fit.flat))
                .map(|(a, c)| a - c)
                .collect();
            let cols: Vec<Vec<f64>> = keep.iter().map(|&i| rows(&fit.jac[i])).collect();
            let refs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
            let delta = if refs.is_empty() {
                Vec::new()
            } else {
                lstsq(&refs, &res, 1e-9).unwrap_or_else(|| vec![0.0; refs.len()])
            };
            let mut th = fit.theta.clone();
            for (&i, d) in keep.iter().zip(&delta) {
                th[i] += d;
            }
            for (i, t) in fit.terms.iter().enumerate() {
                if t.board == Some(bi) {
                    th[i] = 0.0;
                }
            }
            self.clamp(&fit.terms, &mut th);
            let pred = predict(b, fit, &th);
            for t in &b.f_trials {
                losses.push(dist2(t, &pred) / b.nch);
            }
        }
        losses
    }
}

/// Board `b`'s flattened run predicted at `th`, linearised about the fit.
fn predict(b: &Board, fit: &Fit, th: &[f64]) -> Vec<f64> {
    let mut pred = b.block(&fit.flat).to_vec();
    for (i, col) in fit.jac.iter().enumerate() {
        let d = th[i] - fit.theta[i];
        for (p, x) in pred.iter_mut().zip(b.block(col)) {
            *p += d * x;
        }
    }
    pred
}

/// Every compared channel's band RMS of the run `run` (`locate::band_rms`), by key.
fn band_rms_map(data: &Data, run: &Series) -> BTreeMap<String, f64> {
    data.active_channels()
        .into_iter()
        .map(|c| (c.key().to_string(), locate::band_rms(data, run, c)))
        .collect()
}

/// Why a fit of `terms` (every board's run `runs`) cannot be the answer, if it
/// cannot: the single diagnosis's rule (`rank::ruled_out`) on each board with the
/// terms that act on it (the shared ones and that board's own), the boards where it
/// fails named.
fn boards_ruled_out(terms: &[BoardTerm], boards: &[Board], runs: &[Arc<Series>]) -> Option<String> {
    let why: Vec<String> = boards
        .iter()
        .zip(runs)
        .enumerate()
        .filter_map(|(bi, (b, run))| {
            let acting: Vec<Effect> = terms
                .iter()
                .filter(|t| t.board.is_none_or(|o| o == bi))
                .map(|t| t.effect)
                .collect();
            rank::ruled_out(&acting, &b.data, run).map(|w| format!("on {}, {w}", b.name))
        })
        .collect();
    (!why.is_empty()).then(|| why.join("; "))
}

fn term_name(t: &BoardTerm, boards: &[Board]) -> String {
    match t.board {
        Some(b) => format!("{}@{}", t.effect.key(), boards[b].name),
        None => t.effect.key().to_string(),
    }
}

/// Reads every board's scenario and set, runs each base scenario once and locates its
/// departures; refuses fewer than 2 boards, a set of another board, a set under 3
/// trials or the minimum span, and scenarios on different snow models.
fn load_boards(
    cases: &[BoardCase],
    opts: &Options,
) -> Result<(Vec<Board>, Vec<BoardSummary>), DiagnoseError> {
    opts.check()?;
    if cases.len() < 2 {
        return Err(DiagnoseError::Option {
            name: "boards",
            value: cases.len().to_string(),
            valid: "at least 2 scenario/recordings pairs (one board: carve diagnose alone)".into(),
        });
    }
    let mut boards = Vec::new();
    let mut summaries = Vec::new();
    let mut offset = 0;
    for case in cases {
        let scenario = carve_scenario::load(&case.scenario)?;
        let set = carve_harness::read_set(&case.recordings)?;
        let board_path = if scenario.board.is_absolute() {
            scenario.board.clone()
        } else {
            case.scenario
                .parent()
                .unwrap_or(Path::new("."))
                .join(&scenario.board)
        };
        let name = crate::carve_board_name(&board_path, &case.scenario)?;
        if name != set.meta.board {
            return Err(DiagnoseError::BoardMismatch {
                recordings: case.recordings.clone(),
                scenario: case.scenario.clone(),
                recorded: set.meta.board.clone(),
                simulated: name,
            });
        }
        let t_end = set
            .trials
            .iter()
            .map(channels::trial_end)
            .fold(scenario.duration_s, f64::min);
        if t_end < opts.min_duration_s || set.trials.len() < 3 {
            return Err(DiagnoseError::Option {
                name: "boards",
                value: format!(
                    "{}: {} trials over {:.3} s",
                    case.recordings.display(),
                    set.trials.len(),
                    t_end.max(0.0)
                ),
                valid: format!(
                    "every set needs at least 3 trials covering {} s (diagnose the sets \
                     alone to see what can be judged)",
                    opts.min_duration_s
                ),
            });
        }
        let grid = channels::grid(opts.observe.grid_step_s, t_end);
        let with_accel = set.trials.iter().all(channels::trial_has_accelerometer);
        let chans: Vec<Channel> = Channel::ALL
            .into_iter()
            .filter(|c| with_accel || !c.needs_accelerometer())
            .collect();
        let trials: Vec<Series> = set
            .trials
            .iter()
            .map(|t| channels::observe_trial(t, &set.meta, &grid, &opts.observe))
            .collect();
        let model = ModelKind::of(&scenario);
        let sim = Simulator::for_set(
            scenario.clone(),
            &case.scenario,
            grid,
            opts.observe,
            &set.meta,
            with_accel,
            opts.run_cache.as_deref(),
        )
        .with_ensemble(crate::sim::ensemble_draws(
            &set,
            opts.ensemble_runs,
            opts.ensemble_seed,
        )?);
        let baseline = sim.eval(&[])?;
        let ids: Vec<String> = set.trials.iter().map(|t| t.id.clone()).collect();
        let data = Data::new(ids.clone(), trials, &baseline, chans, &opts.floors);
        let f_mean = data.flat(&data.mean, &baseline);
        let f_trials = data
            .trials
            .iter()
            .map(|t| data.flat(t, &baseline))
            .collect();
        let f_mean_without = (0..data.n())
            .map(|j| data.flat(&data.mean_without(j), &baseline))
            .collect();
        let nch = data.n_channels().max(1) as f64;
        let b = Board {
            name: name.clone(),
            model,
            sim,
            baseline,
            f_mean,
            f_trials,
            f_mean_without,
            nch,
            offset,
            data,
        };
        offset += b.len();
        let f0 = b.flat(&b.baseline);
        let losses: Vec<f64> = b.f_trials.iter().map(|t| dist2(t, &f0) / nch).collect();
        let located = locate::locate(&b.data, &b.baseline);
        summaries.push(BoardSummary {
            name,
            case: case.clone(),
            model: scenario.snow.name().to_string(),
            trials: ids,
            channels: b.data.active_channels(),
            duration_s: t_end,
            baseline_loss: losses.iter().sum::<f64>() / losses.len() as f64,
            baseline_rmse: b.data.rmse_xy(&b.baseline),
            baseline_band_rms: band_rms_map(&b.data, &b.baseline),
            located_summary: locate::summary(&located),
            located,
        });
        boards.push(b);
    }
    let model = boards[0].model;
    if boards.iter().any(|b| b.model != model) {
        return Err(DiagnoseError::Option {
            name: "boards",
            value: summaries
                .iter()
                .map(|s| format!("{} {}", s.name, s.model))
                .collect::<Vec<_>>()
                .join(", "),
            valid: "every board's scenario on the same snow model (their snow is shared)".into(),
        });
    }
    Ok((boards, summaries))
}

/// The first stage of [`diagnose_boards`] alone: every board's base scenario run once
/// and located against its own set (where and how it leaves the band, its held-out
/// loss and band RMS per channel), with nothing fitted. One run per board: the cheap
/// check of a shipped case's located mismatch (`crates/diagnose/tests/dem_made.rs`).
pub fn locate_boards(
    cases: &[BoardCase],
    opts: &Options,
) -> Result<Vec<BoardSummary>, DiagnoseError> {
    load_boards(cases, opts).map(|(_, summaries)| summaries)
}

/// Runs a diagnosis of several boards at once; `opts` gives every option but the
/// scenario and the recordings (which `cases` give, one per board; they are ignored
/// in `opts`). `progress` gets one line per stage.
pub fn diagnose_boards(
    cases: &[BoardCase],
    opts: &Options,
    progress: &mut dyn FnMut(&str),
) -> Result<BoardsDiagnosis, DiagnoseError> {
    let (boards, summaries) = load_boards(cases, opts)?;
    let model = boards[0].model;
    progress(&format!(
        "diagnose: {} boards ({}), {} trials in all; base scenarios run",
        boards.len(),
        summaries
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        summaries.iter().map(|s| s.trials.len()).sum::<usize>()
    ));
    let stack = Stack {
        boards,
        max_iterations: opts.max_iterations,
    };
    let runs = |s: &Stack| s.boards.iter().map(|b| b.sim.runs()).sum::<usize>();

    // The terms judged.
    let mut not_judged = Vec::new();
    let mut singles: Vec<BoardTerm> = Vec::new();
    for e in crate::judged_effects(opts, model) {
        if let Some(why) = e.unsupported(model) {
            not_judged.push((e, why.to_string()));
        } else if e.is_measurement() {
            not_judged.push((
                e,
                "a measurement effect of one set's rig: not judged across boards (diagnose \
                 each set alone)"
                    .into(),
            ));
        } else if e.companion_of().is_some() {
            not_judged.push((
                e,
                "fitted only with its partner effect: not judged across boards".into(),
            ));
        } else if is_per_board(e) {
            singles.extend((0..stack.boards.len()).map(|b| BoardTerm {
                effect: e,
                board: Some(b),
            }));
        } else {
            singles.push(BoardTerm {
                effect: e,
                board: None,
            });
        }
    }
    let zeros = vec![0.0; singles.len()];
    let f0: Vec<f64> = stack
        .boards
        .iter()
        .flat_map(|b| b.flat(&b.baseline))
        .collect();
    progress(&format!(
        "diagnose: sensitivities of {} terms",
        singles.len()
    ));
    let j0 = stack.jacobian(&singles, &zeros, &f0)?;
    let mut pool = Vec::new();
    for (i, t) in singles.iter().enumerate() {
        let typical = norm(&j0[i]) * stack.param(t.effect).scale;
        if typical < opts.identifiability {
            not_judged.push((
                t.effect,
                format!(
                    "{}: not identifiable from these recordings (a typical change moves the \
                     channels by {typical:.3} of the scatter)",
                    term_name(t, &stack.boards)
                ),
            ));
        } else {
            pool.push((*t, j0[i].clone()));
        }
    }

    let f_mean = stack.f_mean();
    let base_losses: Vec<f64> = stack
        .boards
        .iter()
        .flat_map(|b| {
            let f0 = b.flat(&b.baseline);
            b.f_trials
                .iter()
                .map(move |t| dist2(t, &f0) / b.nch)
                .collect::<Vec<_>>()
        })
        .collect();
    let base_mean = base_losses.iter().sum::<f64>() / base_losses.len() as f64;
    let n_eff: f64 = stack.boards.iter().map(|b| b.data.n() as f64 * b.nch).sum();
    let r0: Vec<f64> = f_mean.iter().zip(&f0).map(|(a, b)| a - b).collect();

    let score = |fit: &Fit| -> BoardsCandidate {
        let ho = stack.held_out_by_trial(fit);
        let by_board = stack.held_out_by_board(fit);
        let mean = ho.losses.iter().sum::<f64>() / ho.losses.len() as f64;
        let mean_b = by_board.iter().sum::<f64>() / by_board.len() as f64;
        let inflation = mean.max(1.0).sqrt();
        let se_ens = stack.ensemble_se(fit);
        let se: Vec<f64> = ho
            .jackknife_se()
            .iter()
            .zip(&se_ens)
            .map(|(j, e)| (j * j + e * e).sqrt() * inflation)
            .collect();
        let parameters: Vec<TermValue> = fit
            .terms
            .iter()
            .zip(&fit.theta)
            .zip(se.iter().zip(&se_ens))
            .map(|((t, &th), (&se, &se_ens))| {
                let p = stack.param(t.effect);
                TermValue {
                    effect: t.effect,
                    board: t.board.map(|b| stack.boards[b].name.clone()),
                    name: p.name,
                    change: th,
                    change_se: se,
                    change_se_ensemble: se_ens,
                    unit: p.unit,
                }
            })
            .collect();
        let flags: Vec<String> = fit
            .terms
            .iter()
            .zip(&parameters)
            .filter_map(|(t, v)| {
                let p = stack.param(t.effect);
                let tol = (2.0 * v.change_se).max(1e-9 * p.scale);
                let name = term_name(t, &stack.boards);
                if v.change.abs() <= tol {
                    Some(format!("{name}: the fitted change is zero within 2 s.e."))
                } else if v.change - p.lo <= tol || p.hi - v.change <= tol {
                    Some(format!(
                        "{name}: the fitted change is at its bound within 2 s.e."
                    ))
                } else {
                    None
                }
            })
            .collect();
        let p_value = paired_p(&base_losses, &ho.losses);
        let p_value_by_board = paired_p(&base_losses, &by_board);
        let improvement = if base_mean > 0.0 {
            (base_mean - mean) / base_mean
        } else {
            0.0
        };
        let shared = fit.terms.iter().any(|t| t.board.is_none());
        let ruled_out = boards_ruled_out(&fit.terms, &stack.boards, &fit.runs);
        let significant = p_value < opts.alpha
            && improvement >= opts.materiality
            && flags.is_empty()
            && ruled_out.is_none()
            && (!shared || p_value_by_board < opts.alpha);
        BoardsCandidate {
            name: fit
                .terms
                .iter()
                .map(|t| term_name(t, &stack.boards))
                .collect::<Vec<_>>()
                .join("+"),
            terms: fit.terms.clone(),
            parameters,
            score: n_eff * mean + fit.terms.len() as f64 * n_eff.ln(),
            heldout_loss: mean,
            heldout_losses: ho.losses,
            p_value,
            heldout_loss_by_board: mean_b,
            heldout_losses_by_board: by_board,
            p_value_by_board,
            improvement,
            significant,
            ruled_out,
            flags,
            rmse_after: stack
                .boards
                .iter()
                .zip(&fit.runs)
                .map(|(b, r)| b.data.rmse_xy(r))
                .collect(),
            band_rms: stack
                .boards
                .iter()
                .zip(&fit.runs)
                .map(|(b, r)| band_rms_map(&b.data, r))
                .collect(),
        }
    };

    progress(&format!(
        "diagnose: refining {} single terms by forward simulation",
        pool.len()
    ));
    let fits: Vec<Fit> = pool
        .par_iter()
        .map(|(t, col)| {
            let th = lstsq(&[col.as_slice()], &r0, 0.0)
                .map(|x| x[0])
                .unwrap_or(0.0);
            stack.refine(&[*t], &[th])
        })
        .collect::<Result<_, _>>()?;
    let mut scored: Vec<(Fit, BoardsCandidate)> = fits
        .into_iter()
        .map(|f| {
            let c = score(&f);
            (f, c)
        })
        .collect();
    scored.sort_by(|a, b| a.1.score.total_cmp(&b.1.score));

    // Forward selection on the residual with the backward step, as in a single
    // diagnosis. It starts from the best unflagged single that beats the base,
    // preferring one that nothing rules out; a set that the evidence rules out may
    // still be a step on the way (it says another board needs a term of its own, which
    // the next step can add), it is only never the answer.
    let base_score = n_eff * base_mean;
    let step = |fit: &Fit, c: &BoardsCandidate| Step {
        terms: fit.terms.clone(),
        theta: fit.theta.clone(),
        flat: fit.flat.clone(),
        jac: fit.jac.clone(),
        score: c.score,
        // A set the evidence rules out may still be a step on the way (above).
        keep: c.flags.is_empty(),
        zero: c
            .parameters
            .iter()
            .map(|p| p.change.abs() <= 2.0 * p.change_se)
            .collect(),
    };
    let eligible: Vec<&(Fit, BoardsCandidate)> = scored
        .iter()
        .filter(|(_, c)| c.flags.is_empty() && c.score < base_score)
        .collect();
    let start = eligible
        .iter()
        .find(|(_, c)| c.ruled_out.is_none())
        .or(eligible.first())
        .map(|(f, c)| step(f, c));
    if let Some(start) = start {
        progress(&format!(
            "diagnose: forward selection from {} ({} simulations so far)",
            start
                .terms
                .iter()
                .map(|t| term_name(t, &stack.boards))
                .collect::<Vec<_>>()
                .join("+"),
            runs(&stack)
        ));
        let mut refine = |terms: &[BoardTerm], theta: &[f64]| {
            if let Some((f, c)) = scored.iter().find(|(f, _)| same_terms(&f.terms, terms)) {
                return Ok(step(f, c));
            }
            let fit = stack.refine(terms, theta)?;
            let c = score(&fit);
            let s = step(&fit, &c);
            scored.push((fit, c));
            Ok(s)
        };
        let mut none = |_: &Step<BoardTerm>| Ok(Vec::new());
        forward_selection(
            start,
            &pool,
            &mut none,
            &f_mean,
            opts.max_effects,
            &mut refine,
        )?;
    }

    let mut candidates: Vec<BoardsCandidate> = scored.iter().map(|(_, c)| c.clone()).collect();
    candidates.sort_by(|a, b| a.score.total_cmp(&b.score));
    let better_set_aside = rank::better_set_aside(&candidates, opts.alpha, opts.materiality);
    // Significant first, then those nothing sets aside, each by score: a candidate the
    // evidence rules out or whose parameters are flagged is listed last.
    candidates.sort_by(|a, b| {
        b.significant
            .cmp(&a.significant)
            .then(a.set_aside().cmp(&b.set_aside()))
            .then(a.score.total_cmp(&b.score))
    });
    let mut diag = BoardsDiagnosis {
        verdict: Verdict::None,
        verdict_text: String::new(),
        boards: summaries,
        baseline_loss: base_mean,
        baseline_losses: base_losses,
        candidates,
        not_judged,
        align_z: opts.observe.align_z,
        residual_mismatch: false,
        simulations: runs(&stack),
        simulated: stack.boards.iter().map(|b| b.sim.simulated()).sum(),
        refitted: Vec::new(),
    };
    match diag.candidates.first().filter(|c| c.significant) {
        Some(best) => {
            diag.verdict = Verdict::MissingPhysics;
            let params: Vec<String> = best
                .parameters
                .iter()
                .map(|p| {
                    format!(
                        "{} ({}): change {} {}",
                        p.effect.label(),
                        p.board.as_deref().unwrap_or("shared by every board"),
                        crate::report::plus_minus(p.change, p.change_se),
                        p.unit
                    )
                })
                .collect();
            diag.verdict_text = format!(
                "Missing physics: {}. Refitted, it lowers the held-out-by-trial loss over \
                 every board's trials from {:.3} to {:.3} (p = {:.2e}); fitted on the other \
                 boards and scored on each in turn, {:.3} (p = {:.2e}).",
                params.join("; "),
                base_mean,
                best.heldout_loss,
                best.p_value,
                best.heldout_loss_by_board,
                best.p_value_by_board
            );
            if best.heldout_loss > opts.mismatch_loss {
                diag.residual_mismatch = true;
                let members = stack.boards.iter().map(|b| b.sim.members()).max();
                diag.verdict_text.push_str(&residual_words(
                    best,
                    &stack.boards,
                    members.unwrap_or(1),
                ));
            }
            let i = scored
                .iter()
                .position(|(f, _)| f.terms == best.terms)
                .unwrap_or(0);
            let fit = &scored[i].0;
            diag.refitted = stack
                .boards
                .iter()
                .enumerate()
                .map(|(bi, b)| {
                    let mut s = b.sim.scenario(&Stack::setting(&fit.terms, &fit.theta, bi));
                    if s.board.is_relative() {
                        let p = b
                            .sim
                            .path()
                            .parent()
                            .unwrap_or(Path::new("."))
                            .join(&s.board);
                        s.board = std::fs::canonicalize(&p).unwrap_or(p);
                    }
                    s.name = format!("{} (refitted by carve diagnose: {})", s.name, best.name);
                    s
                })
                .collect();
        }
        None => {
            let best = diag.candidates.first().map(|c| {
                format!(
                    "the best, {}, changes the held-out loss from {:.3} to {:.3} (p = {:.3}; \
                     held out by board {:.3}, p = {:.3})",
                    c.name,
                    base_mean,
                    c.heldout_loss,
                    c.p_value,
                    c.heldout_loss_by_board,
                    c.p_value_by_board
                )
            });
            let best = best.unwrap_or_else(|| "no term is identifiable here".into());
            if base_mean > opts.mismatch_loss {
                diag.verdict = Verdict::Unexplained;
                diag.verdict_text = format!(
                    "Unexplained mismatch: the base scenarios depart from the recordings \
                     beyond their scatter (held-out loss {base_mean:.3}), but no term of the \
                     catalogue explains it across the boards: {best}."
                );
            } else {
                diag.verdict_text =
                    format!("No significant missing physics across the boards: {best}.");
            }
        }
    }
    if !better_set_aside.is_empty() {
        diag.verdict_text.push_str(&format!(
            " Scored better but not the answer: {}.",
            better_set_aside.join("; ")
        ));
    }
    progress(&format!(
        "diagnose: {} ({} simulations, {} simulated now)",
        diag.verdict_text, diag.simulations, diag.simulated
    ));
    Ok(diag)
}

/// What a several-board answer leaves when its held-out loss stays beyond the scatter:
/// one board's residual words (`crate::residual_words`), then each channel still outside
/// a board's band after the refit (band RMS above 1), so that a term which brings X and
/// speed in is not read as the whole story while Y and the posture stay out.
fn residual_words(best: &BoardsCandidate, boards: &[Board], members: usize) -> String {
    let mut outside: Vec<String> = Vec::new();
    for c in Channel::ALL {
        let on: Vec<String> = boards
            .iter()
            .zip(&best.band_rms)
            .filter_map(|(b, m)| {
                let v = *m.get(c.key())?;
                (v > 1.0).then(|| format!("{} {v:.2}", b.name))
            })
            .collect();
        if !on.is_empty() {
            outside.push(format!("{} ({})", c.label(), on.join(", ")));
        }
    }
    let mut words = crate::residual_words(best.heldout_loss, members, None);
    if !outside.is_empty() {
        words.push_str(&format!(
            " Outside the band after the refit (band RMS in half-widths): {}.",
            outside.join("; ")
        ));
    }
    words
}

/// Writes report.json and report.md of a several-board diagnosis into `dir` (created),
/// and `refitted-<board>.ron` per board when missing physics was found; returns the
/// files written.
pub fn write_boards_outputs(
    d: &BoardsDiagnosis,
    dir: &Path,
) -> Result<Vec<PathBuf>, DiagnoseError> {
    let werr = |path: &Path, e: &dyn std::fmt::Display| DiagnoseError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(|e| werr(dir, &e))?;
    let mut files = Vec::new();
    let json = serde_json::to_string_pretty(d).map_err(|e| werr(dir, &e))?;
    let p = dir.join("report.json");
    carve_io::write_atomic(&p, json).map_err(|e| werr(&p, &e))?;
    files.push(p);
    let mut md = format!(
        "# carve diagnose: {} boards at once\n\n**Verdict:** {}\n\n",
        d.boards.len(),
        d.verdict_text
    );
    if d.align_z {
        md.push_str(crate::report::ALIGN_Z_WORDS);
        md.push_str("\n\n");
    }
    md.push_str(
        "| board | scenario | recordings | trials | base held-out loss | base RMSE (mm) |\n",
    );
    md.push_str("| --- | --- | --- | --- | --- | --- |\n");
    for b in &d.boards {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {:.3} | {:.2} |\n",
            b.name,
            b.case.scenario.display(),
            b.case.recordings.display(),
            b.trials.len(),
            b.baseline_loss,
            b.baseline_rmse * 1e3
        ));
    }
    md.push_str(
        "\nShared terms are one value for every board (snow, air, slope); `effect@board` is \
         that board's own value. Held out by trial: each trial left out of its board's \
         mean in turn; held out by board: fitted on the other boards, scored on this \
         one's trials.\n\n",
    );
    md.push_str(
        "| candidate | parameters | held-out loss by trial (p) | by board (p) | significant |\n",
    );
    md.push_str("| --- | --- | --- | --- | --- |\n");
    for c in &d.candidates {
        let params: Vec<String> = c
            .parameters
            .iter()
            .map(|p| {
                format!(
                    "{} {} {}",
                    p.name,
                    crate::report::plus_minus(p.change, p.change_se),
                    p.unit
                )
            })
            .collect();
        md.push_str(&format!(
            "| {} | {} | {:.3} ({:.1e}) | {:.3} ({:.1e}) | {} |\n",
            c.name,
            params.join("; "),
            c.heldout_loss,
            c.p_value,
            c.heldout_loss_by_board,
            c.p_value_by_board,
            if c.significant { "yes" } else { "no" }
        ));
    }
    for c in d.candidates.iter().filter(|c| c.ruled_out.is_some()) {
        md.push_str(&format!(
            "\nRuled out: {}: {}.\n",
            c.name,
            c.ruled_out.as_deref().unwrap_or_default()
        ));
    }
    md.push_str(&boards_band_md(d));
    for (e, why) in &d.not_judged {
        md.push_str(&format!("\nNot judged: {}: {why}\n", e.key()));
    }
    md.push_str(&format!(
        "\n{} forward simulations (per board and setting).\n",
        d.simulations
    ));
    let p = dir.join("report.md");
    carve_io::write_atomic(&p, md).map_err(|e| werr(&p, &e))?;
    files.push(p);
    for (b, s) in d.boards.iter().zip(&d.refitted) {
        let text = ron::ser::to_string_pretty(s, ron::ser::PrettyConfig::default())
            .map_err(|e| werr(dir, &e))?;
        let p = dir.join(format!("refitted-{}.ron", b.name));
        carve_io::write_atomic(&p, text).map_err(|e| werr(&p, &e))?;
        files.push(p);
    }
    Ok(files)
}

/// report.md's section per board: where the base scenario leaves the band, and each
/// channel's band RMS before and after the first-ranked candidate (the verdict's when
/// missing physics was found), so a reader sees which channels the refit brings in.
fn boards_band_md(d: &BoardsDiagnosis) -> String {
    let best = d.candidates.first();
    let mut md = String::from(
        "\n## Per board: where the base scenarios leave the band\n\nBand RMS: a \
         channel's RMS distance from the trials' mean in units of the 95 % band's \
         half-width (above 1: outside the band on average; a correct model scores about \
         0.36 with five trials).\n",
    );
    for (bi, b) in d.boards.iter().enumerate() {
        md.push_str(&format!("\n### {}\n\n{}\n\n", b.name, b.located_summary));
        match best {
            Some(c) => md.push_str(&format!(
                "| channel | base band RMS | after {} |\n| --- | --- | --- |\n",
                c.name
            )),
            None => md.push_str("| channel | base band RMS |\n| --- | --- |\n"),
        }
        for (key, v) in &b.baseline_band_rms {
            md.push_str(&format!("| {key} | {v:.2} |"));
            if let Some(after) = best.and_then(|c| c.band_rms.get(bi)) {
                let a = after.get(key).copied().unwrap_or(f64::NAN);
                md.push_str(&format!(" {a:.2} |"));
            }
            md.push('\n');
        }
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear model for the selection: a set's refit is the exact least squares of
    /// the target on its columns, its score the residual's square (weighted far above
    /// the 1-per-term penalty), a change zero within 2 s.e. when below 1e-6.
    fn linear_step(cols: &[(char, Vec<f64>)], target: &[f64], terms: &[char]) -> Step<char> {
        let own: Vec<&[f64]> = terms
            .iter()
            .map(|t| cols.iter().find(|(c, _)| c == t).unwrap().1.as_slice())
            .collect();
        let theta = lstsq(&own, target, 0.0).unwrap();
        let mut flat = vec![0.0; target.len()];
        for (c, th) in own.iter().zip(&theta) {
            for (f, x) in flat.iter_mut().zip(c.iter()) {
                *f += th * x;
            }
        }
        let zero: Vec<bool> = theta.iter().map(|t| t.abs() <= 2.0 * 5e-7).collect();
        Step {
            terms: terms.to_vec(),
            score: 1e3 * dist2(target, &flat) + terms.len() as f64,
            keep: zero.iter().all(|z| !z),
            zero,
            flat,
            jac: own.iter().map(|c| c.to_vec()).collect(),
            theta,
        }
    }

    #[test]
    fn the_backward_step_drops_a_term_the_added_one_made_redundant() {
        // Three orthogonal directions a, b, e; the target is a + b; c = a + b/2 + e/2
        // explains the most alone (residual 0.5 against 1 for a or b alone). From c,
        // forward selection adds b (c + b leaves 0.2), then a: c + b + a fits exactly
        // with c's change zero, flagged. Only the backward step reaches a + b, which
        // fits exactly with one term fewer than the triple.
        let unit =
            |k: usize| -> Vec<f64> { (0..30).map(|i| f64::from(u8::from(i / 10 == k))).collect() };
        let (a, b, e) = (unit(0), unit(1), unit(2));
        let c: Vec<f64> = (0..30).map(|i| a[i] + 0.5 * b[i] + 0.5 * e[i]).collect();
        let target: Vec<f64> = (0..30).map(|i| a[i] + b[i]).collect();
        let pool = vec![('a', a), ('b', b), ('c', c)];
        let singles: Vec<Step<char>> = ['a', 'b', 'c']
            .iter()
            .map(|t| linear_step(&pool, &target, &[*t]))
            .collect();
        let start = singles
            .iter()
            .min_by(|x, y| x.score.total_cmp(&y.score))
            .unwrap()
            .clone();
        assert_eq!(start.terms, vec!['c']);
        let mut refined: Vec<Vec<char>> = Vec::new();
        let mut refine = |terms: &[char], _theta: &[f64]| {
            refined.push(terms.to_vec());
            Ok(linear_step(&pool, &target, terms))
        };
        let mut none = |_: &Step<char>| Ok(Vec::new());
        let got = forward_selection(start, &pool, &mut none, &target, 3, &mut refine).unwrap();
        let mut terms = got.terms.clone();
        terms.sort();
        assert_eq!(terms, vec!['a', 'b'], "refined on the way: {refined:?}");
        assert!(got.score < 2.5, "{got:?}");
    }
}
