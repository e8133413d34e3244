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

pub mod boards;
pub mod catalogue;
pub mod channels;
pub mod data;
pub mod error;
pub mod fit;
pub mod locate;
mod options;
mod outcome;
mod rank;
pub mod report;
pub mod runcache;
pub mod sim;

use std::path::Path;

use rayon::prelude::*;

pub use boards::{diagnose_boards, locate_boards, BoardCase, BoardsDiagnosis};
pub use catalogue::{Effect, ModelKind};
pub use channels::{Channel, ObserveOptions, Series};
pub use error::DiagnoseError;
pub use locate::Located;
pub use options::Options;
pub use outcome::{Baseline, Candidate, Diagnosis, NotJudged, ParamValue, Sensitivity, Verdict};

use crate::data::{norm, Data};
use crate::fit::{same_terms, stlsq, Problem, Refined, Step};
use crate::rank::{Evidence, Scorer};
use crate::sim::Simulator;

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
        smoothness: Vec::new(),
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
        simulated: 0,
        failed_runs: Vec::new(),
        residual_mismatch: false,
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
    let sim = Simulator::for_set(
        scenario.clone(),
        &opts.scenario,
        grid,
        opts.observe,
        &set.meta,
        with_accel,
        opts.run_cache.as_deref(),
    )
    .with_ensemble(sim::ensemble_draws(
        &set,
        opts.ensemble_runs,
        opts.ensemble_seed,
    )?);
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
        diag.simulated = sim.simulated();
        diag.data = Some(data);
        return Ok(diag);
    }

    // The catalogue on this model and these channels.
    let mut fit_effects = Vec::new();
    let mut probe_effects = Vec::new();
    let mut companions = Vec::new();
    for e in judged_effects(opts, model) {
        if let Some(why) = e.unsupported(model) {
            diag.not_judged.push(NotJudged {
                effect: Some(e),
                reason: why.into(),
            });
            continue;
        }
        match e.companion_of() {
            Some(parent) if parent.base_value(&scenario) == 0.0 => {
                diag.not_judged.push(NotJudged {
                    effect: Some(e),
                    reason: format!(
                        "not judged alone: it means nothing while {} is 0 in the base \
                         scenario; forward selection fits it once {} is in a candidate",
                        parent.key(),
                        parent.key()
                    ),
                });
                if opts.effects.contains(&parent) {
                    companions.push(e);
                }
                continue;
            }
            _ => {}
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

    let scorer = Scorer {
        problem: &problem,
        base: sim.base(),
        base_losses: base_losses.clone(),
        base_mean,
        n_eff,
        baseline_rmse,
        alpha: opts.alpha,
        materiality: opts.materiality,
        mismatch_loss: opts.mismatch_loss,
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
    let mut refined_sets: Vec<Refined> = Vec::new();
    for r in singles {
        let r = r?;
        refined_sets.push(r.clone());
        candidates.push(scorer.candidate(r));
    }
    candidates.sort_by(|a, b| a.score.total_cmp(&b.score));

    let kept: Vec<Effect> = diag
        .attribution
        .iter()
        .filter(|t| t.kept)
        .map(|t| t.effect)
        .collect();
    let combos = rank::combinations(&candidates, n_eff * base_mean, opts.pairs_from_top, &kept);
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
        let r = r?;
        refined_sets.push(r.clone());
        candidates.push(scorer.candidate(r));
    }
    // Forward selection on the residual: from the best single that nothing rules out,
    // add the identifiable effect that best explains what its refit leaves (linearised
    // with the base sensitivities, jointly with the current set's own), refine the
    // larger set by forward simulation, and keep it while the score improves. This
    // finds effects that show in other channels than the best single's, which pairs
    // of the best singles miss (docs/diagnosis.md).
    // The search is the several-board diagnosis's too (`fit::forward_selection`); here
    // a set may be moved to only when nothing rules it out and no parameter is flagged.
    let step = |r: &Refined, c: &Candidate| Step {
        terms: r.effects.clone(),
        theta: r.theta.clone(),
        flat: r.flat.clone(),
        jac: r.jac.clone(),
        score: c.score,
        keep: c.ruled_out.is_none() && c.flags.is_empty(),
        zero: r
            .effects
            .iter()
            .map(|e| {
                c.parameters
                    .iter()
                    .find(|p| p.effect == *e)
                    .is_some_and(|p| p.change.abs() <= 2.0 * p.change_se)
            })
            .collect(),
    };
    let start = candidates
        .iter()
        .find(|c| c.ruled_out.is_none() && c.flags.is_empty() && c.score < n_eff * base_mean)
        .and_then(|c| {
            refined_sets
                .iter()
                .find(|r| same_terms(&r.effects, &c.effects))
                .map(|r| step(r, c))
        });
    if let Some(start) = start {
        progress(&format!(
            "diagnose: forward selection from {} ({} simulations so far)",
            start
                .terms
                .iter()
                .map(|e| e.key())
                .collect::<Vec<_>>()
                .join("+"),
            sim.runs()
        ));
        // The pool: every identifiable effect with its base column, and (`extra`) each
        // companion whose partner is in the set, with its column at the set's refit
        // (one more run each).
        let pool: Vec<(Effect, Vec<f64>)> = identifiable
            .iter()
            .map(|&i| (probe_effects[i], j0[i].clone()))
            .collect();
        let mut extra = |cur: &Step<Effect>| -> Result<Vec<(Effect, Vec<f64>)>, DiagnoseError> {
            let mut cols = Vec::new();
            for &c in &companions {
                if cur.terms.contains(&c)
                    || !c.companion_of().is_some_and(|p| cur.terms.contains(&p))
                {
                    continue;
                }
                let mut ext = cur.terms.clone();
                ext.push(c);
                let mut th = cur.theta.clone();
                th.push(0.0);
                if let Some(col) = problem.jacobian(&ext, &th, &cur.flat)?.pop() {
                    cols.push((c, col));
                }
            }
            Ok(cols)
        };
        let mut refine = |terms: &[Effect], theta: &[f64]| -> Result<Step<Effect>, DiagnoseError> {
            if let Some(r) = refined_sets.iter().find(|r| same_terms(&r.effects, terms)) {
                if let Some(c) = candidates.iter().find(|c| same_terms(&c.effects, terms)) {
                    return Ok(step(r, c));
                }
            }
            let r = problem.refine(terms, theta, None)?;
            let c = scorer.candidate(r.clone());
            let s = step(&r, &c);
            refined_sets.push(r);
            candidates.push(c);
            Ok(s)
        };
        fit::forward_selection(
            start,
            &pool,
            &mut extra,
            &problem.f_mean,
            opts.max_effects,
            &mut refine,
        )?;
    }
    candidates.sort_by(|a, b| a.score.total_cmp(&b.score));
    // Candidates the evidence contradicts, or whose parameters are flagged, are listed
    // after the others: they are never the answer (docs/diagnosis.md).
    // Those that scored better than the first eligible one and would have passed the
    // test and the materiality: the verdict names them with the reason.
    let better_set_aside = rank::better_set_aside(&candidates, opts.alpha, opts.materiality);
    candidates.sort_by(|a, b| {
        a.set_aside()
            .cmp(&b.set_aside())
            .then(a.score.total_cmp(&b.score))
    });
    rank::mark_confounded(&mut candidates);
    diag.candidates = candidates;
    // No answer while the base departs: before saying the missing physics lies
    // outside the catalogue, check that the fit could follow the candidates at all
    // (one more run each): a model whose runs are chaotic at the fit's step cannot be
    // fitted from one nominal run, whichever candidate is the truth.
    let departs = diag.located.iter().any(|l| l.first_exit_s.is_some());
    let mismatch = base_mean > opts.mismatch_loss && departs;
    // And when the answer leaves a residual beyond the scatter: a chaotic candidate's
    // refit to one nominal run can land anywhere (a poured bed's board friction, truth
    // +0.04, was fitted at +0.006 with a residual loss of 22), so the residual is then
    // not evidence of physics outside the catalogue, and the value is not to be trusted.
    // (With an ensemble the residual has its own words, and the check is not run.)
    let residual = sim.members() == 1
        && diag
            .candidates
            .first()
            .is_some_and(|c| c.significant && c.heldout_loss > opts.mismatch_loss);
    if (mismatch && !diag.candidates.first().is_some_and(|c| c.significant)) || residual {
        progress(if residual {
            "diagnose: the answer leaves a residual; checking that the candidates' runs are smooth"
        } else {
            "diagnose: nothing explains the gap; checking that the candidates' runs are smooth"
        });
        diag.smoothness = problem.smoothness(&id_effects, &id_cols, &f0)?;
    }
    diag.simulations = sim.runs();
    diag.simulated = sim.simulated();
    diag.failed_runs = sim.failures();

    // The verdict.
    match diag.candidates.first() {
        Some(best) if best.significant => {
            diag.verdict = Verdict::MissingPhysics;
            diag.verdict_text = found_words(best, base_mean, &diag.channels);
            let members = sim.members();
            if best.heldout_loss > opts.mismatch_loss {
                diag.residual_mismatch = true;
                let chaos = beyond_the_fit_words(&diag.smoothness, members);
                diag.verdict_text
                    .push_str(&residual_words(best.heldout_loss, members, chaos));
            }
            if members > 1 {
                diag.verdict_text.push_str(&format!(
                    " The uncertainty holds the trials' scatter and the ensemble's own \
                     noise (a jackknife over its {members} runs at the refit)."
                ));
            }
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
        best => {
            // Nothing explains the gap: is there a gap beyond the scatter at all?
            let best_words = best.map(|best| {
                format!(
                    "the best, {} ({}), changes the held-out loss from {:.3} to {:.3} \
                     ({:.0}% removed, p = {:.3}; a verdict needs p < {} and at least {:.0}% \
                     removed)",
                    best.name(),
                    best.effects
                        .iter()
                        .map(|e| e.label())
                        .collect::<Vec<_>>()
                        .join(" + "),
                    base_mean,
                    best.heldout_loss,
                    best.improvement * 100.0,
                    best.p_value,
                    opts.alpha,
                    opts.materiality * 100.0
                )
            });
            let best_words =
                best_words.unwrap_or_else(|| "no candidate is identifiable here".into());
            if mismatch {
                diag.verdict = Verdict::Unexplained;
                let where_words = beyond_the_fit_words(&diag.smoothness, sim.members())
                    .unwrap_or_else(|| "The missing physics lies outside the catalogue.".into());
                diag.verdict_text = format!(
                    "Unexplained mismatch: the base scenario departs from the recordings \
                     beyond their scatter (held-out loss {base_mean:.3}; about 1 is within \
                     it), but no effect of the catalogue explains it: {best_words}. \
                     {where_words} {}",
                    diag.located_summary
                );
            } else {
                diag.verdict = Verdict::None;
                diag.verdict_text = format!(
                    "No significant missing physics: no candidate beats the base scenario \
                     beyond the recordings' own scatter; {best_words}."
                );
            }
        }
    }
    if !better_set_aside.is_empty() {
        diag.verdict_text.push_str(&format!(
            " Scored better but not the answer: {}.",
            better_set_aside.join("; ")
        ));
    }
    if let Some(best) = diag.found() {
        let caveats: Vec<&str> = best
            .effects
            .iter()
            .filter(|e| {
                !(**e == Effect::StaticFriction && best.effects.contains(&Effect::StaticDecay))
            })
            .filter_map(|e| e.caveat())
            .collect();
        if !caveats.is_empty() {
            let text = format!(" Caveat: {}.", caveats.join("; "));
            diag.verdict_text.push_str(&text);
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

/// What an answer's residual means, in the verdict's words, when its refit leaves a
/// held-out loss `loss` above the mismatch threshold: with an ensemble of `members`
/// runs, maybe the ensemble's own noise; with one nominal run of a chaotic candidate
/// (`chaos`, the smoothness check's words), a fit that could not follow it; otherwise,
/// physics the catalogue lacks. One board's verdict and several boards' share it.
pub(crate) fn residual_words(loss: f64, members: usize, chaos: Option<String>) -> String {
    let left =
        format!("the held-out loss is still {loss:.3}, beyond the recordings' scatter (about 1)");
    if members > 1 {
        format!(
            " After the refit {left}, but with an ensemble that is not shown to be missing \
             physics: each setting's mean of {members} runs carries its members' chaos, and \
             the right model's held-out loss scatters with it (docs/diagnosis.md, \
             \"Ensemble runs\"); a larger ensemble tells."
        )
    } else if let Some(chaos) = chaos {
        format!(" After the refit {left}, and the fitted value is not to be trusted. {chaos}")
    } else {
        format!(
            " It explains only part of the gap: after the refit {left}; more physics is \
             missing, outside the catalogue."
        )
    }
}

/// The verdict's words for candidates whose runs are not smooth at the fit's step
/// ([`fit::Problem::smoothness`]), or `None` when every checked one is; `members` is
/// the number of runs averaged per setting (1: nominal runs).
fn beyond_the_fit_words(smoothness: &[fit::Smoothness], members: usize) -> Option<String> {
    let rough: Vec<&fit::Smoothness> = smoothness.iter().filter(|s| !s.smooth).collect();
    if rough.is_empty() {
        return None;
    }
    let join = |f: &dyn Fn(&fit::Smoothness) -> String| {
        rough.iter().map(|s| f(s)).collect::<Vec<_>>().join(", ")
    };
    let (which, pronoun) = if rough.len() == 1 {
        ("one candidate", "it")
    } else {
        ("these candidates", "them")
    };
    let (runs, remedy) = if members > 1 {
        (
            format!("the mean of {members} runs per setting"),
            "A larger ensemble (--ensemble) averages the chaos further; a response with a \
             threshold (a bed that holds, then gives way) is not followed by any ensemble.",
        )
    } else {
        (
            "one nominal run".to_string(),
            "A fit of such a model needs its runs averaged over the trials' release \
             scatter, as the trials are: diagnose with an ensemble (--ensemble N).",
        )
    };
    Some(format!(
        "The fit could not follow {which}: {} (a second setting on the other side of the \
         base departs from the sensitivity's straight line by {}), so the runs are chaotic \
         at the fit's step, and {runs} cannot resolve {pronoun}. The missing physics may \
         still be among them; it is not shown to lie outside the catalogue. {remedy}",
        join(&|s| s.effect.key().to_string()),
        join(&|s| format!("{:.2}", s.departure)),
    ))
}

/// The effects a diagnosis of a `model` scenario considers: the options' list, less the
/// DEM bed's own parameters on a spring scenario when the list is the default catalogue
/// (a spring scenario does not list them; named explicitly, they are listed as not
/// judged, with the reason, as plastic is on a DEM scenario).
pub(crate) fn judged_effects(opts: &Options, model: ModelKind) -> Vec<Effect> {
    if opts.effects == Effect::ALL {
        Effect::catalogue(&opts.effects, model)
    } else {
        opts.effects.clone()
    }
}

fn trials_words(n: usize) -> String {
    if n == 1 {
        "1 trial".into()
    } else {
        format!("{n} trials")
    }
}

fn found_words(best: &Candidate, base_loss: f64, channels: &[Channel]) -> String {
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
        "Missing physics: {}. Refitted, it lowers the held-out loss over all {} judged \
         channels ({}) from {:.3} to {:.3} (p = {:.2e}); beside it, the board-centre RMSE \
         goes from {:.2} mm to {:.2} mm.",
        params.join("; "),
        channels.len(),
        channels
            .iter()
            .map(|c| c.key())
            .collect::<Vec<_>>()
            .join(", "),
        base_loss,
        best.heldout_loss,
        best.p_value,
        best.rmse_before * 1e3,
        best.rmse_after * 1e3
    );
    if best.effects.contains(&Effect::TimeOffset) {
        s.push_str(
            " The camera-sensor time offset is an effect of the measurement, not of the \
             physics (the motion sensor's channels agree without it): correct the \
             recordings' camera times; the refitted scenario carries only the physical \
             effects.",
        );
    }
    if best.effects.contains(&Effect::MarkerZ) {
        s.push_str(
            " The marker height is an effect of the measurement, not of the physics (the \
             motion sensor's channels agree without it): correct the recordings' \
             metadata `marker_offset_m[2]` by the fitted change; the refitted scenario \
             carries only the physical effects.",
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
