//! Scoring and ranking candidates: held-out scores, the information criterion and the
//! significance test of each refined candidate, the combinations worth refining, and
//! which candidates the recordings cannot tell apart (`docs/diagnosis.md`, "Score").

use carve_scenario::Scenario;

use crate::catalogue::{Effect, ModelKind};
use crate::fit::{paired_p, Problem, Refined};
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
}

impl Scorer<'_> {
    /// Scores a refined candidate on the held-out trials.
    pub fn candidate(&self, r: Refined) -> Candidate {
        let ho = self.problem.held_out(&r);
        let se = ho.jackknife_se();
        let mean = ho.losses.iter().sum::<f64>() / self.base_losses.len() as f64;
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
            .zip(&se)
            .map(|((&e, &th), &se)| {
                let p = e.param(ModelKind::of(self.base));
                let (field, value, field_unit) = e.physical(self.base, th);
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
            score: self.n_eff * mean + k * self.n_eff.ln(),
            heldout_loss: mean,
            heldout_losses: ho.losses,
            p_value,
            improvement,
            significant: p_value < self.alpha && improvement >= self.materiality,
            rmse_before: self.baseline_rmse,
            rmse_after: self.problem.data.rmse_xy(&r.run),
            confounded_with: Vec::new(),
            iterations: r.iterations,
            converged: r.converged,
            run: r.run,
        }
    }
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
    if (2..=4).contains(&kept.len()) && !combos.iter().any(|c| same_set(c, kept)) {
        combos.push(kept.to_vec());
    }
    combos
}

fn same_set(a: &[Effect], b: &[Effect]) -> bool {
    a.len() == b.len() && a.iter().all(|e| b.contains(e))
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
