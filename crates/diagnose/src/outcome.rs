//! The outcome of a diagnosis: verdict, located departures, candidates with their
//! fitted parameters and scores, and what could not be judged.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use serde::Serialize;

use crate::catalogue::Effect;
use crate::channels::{Channel, Series};
use crate::data::Data;
use crate::fit::{Smoothness, Term};
use crate::locate::Located;
use crate::options::Options;

/// The verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// A candidate beats the base scenario on held-out trials, consistently and
    /// materially.
    MissingPhysics,
    /// Nothing beats the base scenario beyond the recordings' own scatter.
    None,
    /// The base scenario departs from the recordings beyond their scatter, but no
    /// candidate of the catalogue explains it: the missing physics lies outside it, or
    /// (when a candidate's runs are not smooth: [`Diagnosis::smoothness`]) beyond what a
    /// fit to one nominal run can resolve.
    Unexplained,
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
    /// Its standard error: the jackknife's over trials, with an ensemble the
    /// ensemble's own noise added in quadrature, inflated by √max(1, L) with L the
    /// candidate's mean held-out loss (a misfit beyond the trials' scatter widens it).
    pub change_se: f64,
    /// The jackknife standard error over trials before the inflation.
    pub change_se_jackknife: f64,
    /// With an ensemble, the standard error the ensemble's own noise gives the refit:
    /// a jackknife over its member runs at the refit (`fit::Problem::ensemble_se`);
    /// 0 without one.
    pub change_se_ensemble: f64,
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
    /// True when p < alpha, improvement ≥ materiality, nothing rules it out and no
    /// parameter is flagged.
    pub significant: bool,
    /// RMS distance of the board centre from the trials' mean, base scenario, m.
    pub rmse_before: f64,
    /// The same after the refit, m.
    pub rmse_after: f64,
    /// For a significant candidate: the significant single effects that neither beat
    /// it nor are beaten by it on the held-out trials (paired tests, p > 0.05 both
    /// ways): the recordings cannot tell them apart from it. Empty for the others.
    pub confounded_with: Vec<Effect>,
    /// Per compared channel, the refit's RMS distance from the trials' mean in units of
    /// the band's half-width (`locate::band_rms`; above 1: outside the band).
    pub band_rms: BTreeMap<String, f64>,
    /// Why the candidate is not called the answer although it may score well: its fit
    /// leaves outside the band a channel none of its effects can move, or it advises a
    /// measurement correction while the physics channels (those the correction cannot
    /// move) still disagree. `None` when nothing contradicts it.
    pub ruled_out: Option<String>,
    /// Parameters whose fitted change is zero or at its bound within 2 standard
    /// errors, in words; such a candidate is flagged, not significant.
    pub flags: Vec<String>,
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
    /// When nothing explains a mismatch: whether each identifiable candidate's runs are
    /// smooth in its parameter at the fit's step ([`crate::fit::Problem::smoothness`]).
    /// Empty otherwise.
    pub smoothness: Vec<Smoothness>,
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
    /// Forward runs the diagnosis used (distinct settings), simulated now or taken from
    /// the run cache on disk.
    pub simulations: usize,
    /// Of those, the runs simulated now (the others came from the run cache). Not in
    /// report.json, which is the same whether the runs were cached or not.
    #[serde(skip)]
    pub simulated: usize,
    /// Candidate runs that failed (the fit treated them as infeasible), with why.
    pub failed_runs: Vec<String>,
    /// True when the verdict's candidate leaves a held-out loss above the options'
    /// `mismatch_loss`: it explains part of the gap, and more is missing.
    pub residual_mismatch: bool,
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
