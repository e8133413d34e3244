//! Scoring and ranking candidates: held-out scores, the information criterion and the
//! significance test of each refined candidate, the combinations worth refining, and
//! which candidates the recordings cannot tell apart (`docs/diagnosis.md`, "Score").

use std::collections::BTreeMap;

use carve_scenario::Scenario;

use crate::catalogue::{Effect, ModelKind};
use crate::channels::{Channel, Series};
use crate::data::Data;
use crate::fit::{paired_p, Problem, Refined};
use crate::locate::band_rms;
use crate::outcome::{Candidate, ParamValue};

/// What scoring a candidate needs: the problem and the baseline's scores.
pub(crate) struct Scorer<'a> {
    /// The residual problem.
    pub problem: &'a Problem<'a>,
    /// The base scenario.
    pub base: &'a Scenario,
    /// Held-out loss of the baseline per trial.
    pub base_losses: Vec<f64>,
    /// Their mean.
    pub base_mean: f64,
    /// Trials × channels.
    pub n_eff: f64,
    /// Board-centre RMSE of the baseline, m.
    pub baseline_rmse: f64,
    /// Significance level of the paired test.
    pub alpha: f64,
    /// Smallest share of the baseline's loss a significant candidate removes.
    pub materiality: f64,
    /// A baseline held-out loss at or below this is within the recordings' scatter.
    pub mismatch_loss: f64,
}

impl Scorer<'_> {
    /// Scores a refined candidate on the held-out trials.
    pub fn candidate(&self, r: Refined) -> Candidate {
        let ho = self.problem.held_out(&r);
        let se_jack = ho.jackknife_se();
        // An ensemble's mean carries its members' noise, which the trials' jackknife
        // does not see: added in quadrature.
        let se_ens = self.problem.ensemble_se(&r);
        let mean = ho.losses.iter().sum::<f64>() / self.base_losses.len() as f64;
        // The jackknife sees only the trials' scatter; a refit that leaves a held-out
        // loss L above the scatter's (about 1) misfits by a model-form error the
        // scatter does not cover: the standard errors are inflated by √max(1, L).
        let inflation = mean.max(1.0).sqrt();
        let se: Vec<f64> = se_jack
            .iter()
            .zip(&se_ens)
            .map(|(j, e)| (j * j + e * e).sqrt() * inflation)
            .collect();
        let k = r.effects.len() as f64;
        let p_value = paired_p(&self.base_losses, &ho.losses);
        let improvement = if self.base_mean > 0.0 {
            (self.base_mean - mean) / self.base_mean
        } else {
            0.0
        };
        let parameters: Vec<ParamValue> = r
            .effects
            .iter()
            .zip(&r.theta)
            .zip(se.iter().zip(se_jack.iter().zip(&se_ens)))
            .map(|((&e, &th), (&se, (&se_jack, &se_ens)))| {
                let p = e.param(ModelKind::of(self.base));
                let (field, value, field_unit) = e.physical(self.base, th);
                // H = 1/softness: s.e.(H) = s.e.(softness) H².
                let value_se = if e == Effect::Plastic && value.is_finite() {
                    se * value * value
                } else {
                    se * e.field_per_change(self.base)
                };
                ParamValue {
                    effect: e,
                    name: p.name,
                    change: th,
                    change_se: se,
                    change_se_jackknife: se_jack,
                    change_se_ensemble: se_ens,
                    unit: p.unit,
                    field,
                    value,
                    value_se,
                    field_unit,
                }
            })
            .collect();
        let data = self.problem.data;
        let band_rms: BTreeMap<String, f64> = data
            .active_channels()
            .into_iter()
            .map(|c| (c.key().to_string(), band_rms(data, &r.run, c)))
            .collect();
        let ruled_out = ruled_out(&r.effects, data, &r.run);
        let flags: Vec<String> = parameters
            .iter()
            .filter_map(|p| {
                let par = p.effect.param(ModelKind::of(self.base));
                let tol = (2.0 * p.change_se).max(1e-9 * par.scale);
                if p.change.abs() <= tol {
                    Some(format!(
                        "{}: the fitted change {} is zero within 2 s.e.",
                        p.effect.key(),
                        crate::report::plus_minus(p.change, p.change_se)
                    ))
                } else if p.change - par.lo <= tol || par.hi - p.change <= tol {
                    Some(format!(
                        "{}: the fitted change {} is at its bound [{}, {}] within 2 s.e.",
                        p.effect.key(),
                        crate::report::plus_minus(p.change, p.change_se),
                        par.lo,
                        par.hi
                    ))
                } else if self.base_mean <= self.mismatch_loss && p.change.abs() < 0.25 * par.scale
                {
                    // The base is already within about the scatter, and the change is
                    // below the catalogue's resolution for the effect (its sensitivity
                    // step): a model-form residue fitted, not a missing effect.
                    Some(format!(
                        "{}: the fitted change {} is below a quarter of its typical size \
                         ({} {}) while the base scenario is within the recordings' scatter \
                         (held-out loss {:.3} <= {})",
                        p.effect.key(),
                        crate::report::plus_minus(p.change, p.change_se),
                        par.scale,
                        par.unit,
                        self.base_mean,
                        self.mismatch_loss
                    ))
                } else {
                    None
                }
            })
            .collect();
        let significant = p_value < self.alpha
            && improvement >= self.materiality
            && ruled_out.is_none()
            && flags.is_empty();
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
            score: self.n_eff * mean + k * self.n_eff.ln(),
            heldout_loss: mean,
            heldout_losses: ho.losses,
            p_value,
            improvement,
            significant,
            band_rms,
            ruled_out,
            flags,
            rmse_before: self.baseline_rmse,
            rmse_after: self.problem.data.rmse_xy(&r.run),
            confounded_with: Vec::new(),
            iterations: r.iterations,
            converged: r.converged,
            run: r.run,
        }
    }
}

/// Why a refitted candidate of `effects` (run `run`) cannot be the answer, if it cannot
/// (`docs/diagnosis.md`, "Evidence that rules a candidate out"): a channel outside the
/// band after the fit (band RMS above 1) that none of its effects can move; or, for a
/// measurement effect, one of the channels it cannot move (the physics channels) still
/// outside the band: a measurement correction is advised only when the physics agrees
/// without it.
pub(crate) fn ruled_out(effects: &[Effect], data: &Data, run: &Series) -> Option<String> {
    let out: Vec<(Channel, f64)> = data
        .active_channels()
        .into_iter()
        .map(|c| (c, band_rms(data, run, c)))
        .filter(|(_, b)| *b > 1.0)
        .collect();
    let names = |es: &[Effect]| es.iter().map(|e| e.key()).collect::<Vec<_>>().join(" + ");
    // The channels outside the band that `pred` selects, in words.
    let listed = |pred: &dyn Fn(&Channel) -> bool| -> Vec<String> {
        out.iter()
            .filter(|(c, _)| pred(c))
            .map(|(c, b)| format!("{} ({b:.1} band half-widths RMS)", c.label()))
            .collect()
    };
    let untouchable = listed(&|c| effects.iter().all(|e| e.cannot_move().contains(c)));
    if !untouchable.is_empty() {
        // No effect at all: a several-board candidate on a board that none of its terms
        // acts on (each is another board's own).
        let which = if effects.is_empty() {
            "which none of its terms acts on".to_string()
        } else {
            format!("which {} cannot move", names(effects))
        };
        return Some(format!(
            "its fit leaves {} outside the band, {which}",
            untouchable.join(", ")
        ));
    }
    let meas: Vec<Effect> = effects
        .iter()
        .copied()
        .filter(|e| e.is_measurement())
        .collect();
    let physics_out = listed(&|c| meas.iter().any(|e| e.cannot_move().contains(c)));
    if !physics_out.is_empty() {
        return Some(format!(
            "it advises a measurement correction ({}) while the physics channels disagree \
             after the fit: {} outside the band, which the correction cannot move",
            names(&meas),
            physics_out.join(", ")
        ));
    }
    None
}

/// What the verdict reads of a scored candidate, single or several-board, to set it
/// aside: the evidence against it, its flags and its test.
pub(crate) trait Evidence {
    /// Its name in the report.
    fn label(&self) -> String;
    /// Why the evidence rules it out ([`ruled_out`]), if it does.
    fn ruled_out(&self) -> Option<&str>;
    /// Its flagged parameters, in words.
    fn flags(&self) -> &[String];
    /// One-sided paired p-value of its held-out improvement.
    fn p_value(&self) -> f64;
    /// Share of the base scenario's held-out loss it removes.
    fn improvement(&self) -> f64;
    /// Never the answer: ruled out or flagged.
    fn set_aside(&self) -> bool {
        self.ruled_out().is_some() || !self.flags().is_empty()
    }
}

/// Implements [`Evidence`] for a candidate type with the fields `ruled_out`, `flags`,
/// `p_value` and `improvement`, its name given by `$label` (a function of the
/// candidate): the single and the several-board candidates read alike.
macro_rules! impl_evidence {
    ($t:ty, $label:expr) => {
        impl $crate::rank::Evidence for $t {
            fn label(&self) -> String {
                ($label)(self)
            }
            fn ruled_out(&self) -> Option<&str> {
                self.ruled_out.as_deref()
            }
            fn flags(&self) -> &[String] {
                &self.flags
            }
            fn p_value(&self) -> f64 {
                self.p_value
            }
            fn improvement(&self) -> f64 {
                self.improvement
            }
        }
    };
}
pub(crate) use impl_evidence;

impl_evidence!(Candidate, Candidate::name);

/// Of `ranked` (best score first), the candidates set aside that scored better than
/// the first eligible one and would have passed the test (p < `alpha`) and the
/// `materiality`, each with the reason, for the verdict's "Scored better but not the
/// answer".
pub(crate) fn better_set_aside<C: Evidence>(
    ranked: &[C],
    alpha: f64,
    materiality: f64,
) -> Vec<String> {
    ranked
        .iter()
        .take_while(|c| c.set_aside())
        .filter(|c| c.p_value() < alpha && c.improvement() >= materiality)
        .map(|c| match c.ruled_out() {
            Some(why) => format!("{} is ruled out: {why}", c.label()),
            None => format!("{} is flagged: {}", c.label(), c.flags().join("; ")),
        })
        .collect()
}

/// The combinations worth refining: every pair of the `top` best singles that beat the
/// baseline's score, and the sparse regression's kept set (2 to 4 effects) if it is not
/// one of them. `ranked` holds the scored singles, best first.
pub(crate) fn combinations(
    ranked: &[Candidate],
    base_score: f64,
    top: usize,
    kept: &[Effect],
) -> Vec<Vec<Effect>> {
    let best: Vec<Effect> = ranked
        .iter()
        .filter(|c| c.score < base_score)
        .take(top)
        .map(|c| c.effects[0])
        .collect();
    let mut combos: Vec<Vec<Effect>> = Vec::new();
    for a in 0..best.len() {
        for b in a + 1..best.len() {
            combos.push(vec![best[a], best[b]]);
        }
    }
    if (2..=4).contains(&kept.len()) && !combos.iter().any(|c| crate::fit::same_terms(c, kept)) {
        combos.push(kept.to_vec());
    }
    combos
}

/// Marks, for each significant candidate, the significant single effects that neither
/// beat it nor are beaten by it on the held-out trials (paired tests both ways,
/// p > 0.05): whatever the sensitivities' resemblance, the recordings cannot tell them
/// apart.
pub(crate) fn mark_confounded(candidates: &mut [Candidate]) {
    let singles: Vec<(Effect, Vec<f64>, bool)> = candidates
        .iter()
        .filter(|c| c.effects.len() == 1)
        .map(|c| (c.effects[0], c.heldout_losses.clone(), c.significant))
        .collect();
    for c in candidates.iter_mut().filter(|c| c.significant) {
        c.confounded_with = singles
            .iter()
            .filter(|(e, l, sig)| {
                *sig && !c.effects.contains(e)
                    && paired_p(l, &c.heldout_losses) > 0.05
                    && paired_p(&c.heldout_losses, l) > 0.05
            })
            .map(|(e, _, _)| *e)
            .collect();
    }
}
