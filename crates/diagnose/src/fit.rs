//! Attribution and refits: sensitivities by finite differences, sparse regression of the
//! residual on them (SINDy's sequentially thresholded least squares), Gauss–Newton
//! refinement by forward simulation, and leave-one-trial-out scores
//! (`docs/diagnosis.md`, "Attribute").

use std::sync::Arc;

use serde::Serialize;

use carve_harness::stats::t_cdf;

use crate::catalogue::{Effect, ModelKind, Param};
use crate::channels::Series;
use crate::data::{dist2, norm, Data};
use crate::error::DiagnoseError;
use crate::sim::{Setting, Simulator};

/// Solves the regularised normal equations (JᵀJ + ridge·diag(JᵀJ) + tiny) x = Jᵀ r for
/// the columns `cols`; `None` when singular.
pub fn lstsq(cols: &[&[f64]], r: &[f64], ridge: f64) -> Option<Vec<f64>> {
    let k = cols.len();
    let mut a = vec![vec![0.0; k + 1]; k];
    for i in 0..k {
        for j in 0..k {
            a[i][j] = cols[i].iter().zip(cols[j]).map(|(x, y)| x * y).sum();
        }
        a[i][k] = cols[i].iter().zip(r).map(|(x, y)| x * y).sum();
    }
    for (i, row) in a.iter_mut().enumerate() {
        row[i] *= 1.0 + ridge;
        row[i] += 1e-12;
    }
    solve(a)
}

/// Gaussian elimination with partial pivoting on an augmented k × (k+1) matrix.
fn solve(mut a: Vec<Vec<f64>>) -> Option<Vec<f64>> {
    let k = a.len();
    for col in 0..k {
        let piv = (col..k).max_by(|&i, &j| {
            a[i][col]
                .abs()
                .partial_cmp(&a[j][col].abs())
                .unwrap_or(std::cmp::Ordering::Equal)
        })?;
        if a[piv][col].abs() < 1e-300 || !a[piv][col].is_finite() {
            return None;
        }
        a.swap(col, piv);
        let pivot = a[col].clone();
        for row in a.iter_mut().skip(col + 1) {
            let f = row[col] / pivot[col];
            for (x, p) in row.iter_mut().zip(&pivot).skip(col) {
                *x -= f * p;
            }
        }
    }
    let mut x = vec![0.0; k];
    for i in (0..k).rev() {
        let s: f64 = (i + 1..k).map(|j| a[i][j] * x[j]).sum();
        x[i] = (a[i][k] - s) / a[i][i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// The largest departure from its sensitivity's straight line at which an effect's
/// response still counts as smooth ([`Problem::smoothness`]): half its change. The
/// spring model's responses depart by 0.0000–0.0018 (drag, board friction, slope
/// angle: `tests/outside.rs`); a poured DEM bed's by about 2 (μ_t 2.10, the
/// board–particle friction 1.87: `tests/dem_friction.rs`).
pub const SMOOTH_DEPARTURE: f64 = 0.5;

/// Whether an effect's forward runs are smooth in its parameter at the fit's step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Smoothness {
    /// The effect.
    pub effect: Effect,
    /// The finite-difference step of its sensitivity (θ).
    pub step: f64,
    /// Where the second run was made (θ): the other side of the base, or twice the step.
    pub second: f64,
    /// The second run's distance from the sensitivity's straight line, as a share of
    /// the change the line predicts there.
    pub departure: f64,
    /// Whether `departure` is at most [`SMOOTH_DEPARTURE`].
    pub smooth: bool,
}

/// The residual problem: the recordings, the simulator and the baseline.
pub struct Problem<'a> {
    /// The recordings.
    pub data: &'a Data,
    /// The simulator of the base scenario.
    pub sim: &'a Simulator,
    /// The base scenario's run.
    pub baseline: Arc<Series>,
    /// The model kind (for parameter ranges).
    pub model: ModelKind,
    /// The trials' mean, flattened.
    pub f_mean: Vec<f64>,
    /// Each trial, flattened.
    pub f_trials: Vec<Vec<f64>>,
    /// The mean without each trial, flattened.
    pub f_mean_without: Vec<Vec<f64>>,
    /// Maximum Gauss–Newton iterations.
    pub max_iterations: usize,
}

impl<'a> Problem<'a> {
    /// Sets up the flattened recordings.
    pub fn new(
        data: &'a Data,
        sim: &'a Simulator,
        baseline: Arc<Series>,
        model: ModelKind,
        max_iterations: usize,
    ) -> Self {
        let f_mean = data.flat(&data.mean, &baseline);
        let f_trials = data
            .trials
            .iter()
            .map(|t| data.flat(t, &baseline))
            .collect();
        let f_mean_without = (0..data.n())
            .map(|j| data.flat(&data.mean_without(j), &baseline))
            .collect();
        Self {
            data,
            sim,
            baseline,
            model,
            f_mean,
            f_trials,
            f_mean_without,
            max_iterations,
        }
    }

    /// A run, flattened.
    pub fn flat(&self, s: &Series) -> Vec<f64> {
        self.data.flat(s, &self.baseline)
    }

    fn param(&self, e: Effect) -> Param {
        e.param(self.model)
    }

    /// Sensitivity columns of `effects` at `theta` (flattened run at θ given as `f0`):
    /// forward differences with a quarter of each parameter's scale (its whole scale
    /// for an ensemble: [`Simulator::step_fraction`]), stepping inward at the upper
    /// bound.
    pub fn jacobian(
        &self,
        effects: &[Effect],
        theta: &[f64],
        f0: &[f64],
    ) -> Result<Vec<Vec<f64>>, DiagnoseError> {
        let step = |i: usize, sign: f64| -> (Setting, f64) {
            let h = self.fd_step(effects[i], theta[i], sign);
            let mut s = Self::setting(effects, theta);
            s[i].1 += h;
            (s, h)
        };
        let (settings, steps): (Vec<Setting>, Vec<f64>) =
            (0..effects.len()).map(|i| step(i, 1.0)).unzip();
        let runs = self.sim.eval_many(&settings)?;
        let mut cols = Vec::with_capacity(effects.len());
        for (i, (run, h)) in runs.into_iter().zip(steps).enumerate() {
            // A failed step is tried the other way; failing both, the effect has no
            // usable sensitivity here.
            let (run, h) = match run {
                Some(r) => (Some(r), h),
                None => {
                    let (s, h2) = step(i, -h.signum());
                    (self.sim.try_eval(&s)?, h2)
                }
            };
            cols.push(match run {
                Some(r) => self
                    .flat(&r)
                    .iter()
                    .zip(f0)
                    .map(|(a, b)| (a - b) / h)
                    .collect(),
                None => vec![0.0; f0.len()],
            });
        }
        Ok(cols)
    }

    /// The finite-difference step of `e` at `theta`: a quarter of its scale (the whole
    /// scale for an ensemble), in the direction of `sign`, turned round where it would
    /// leave the bounds.
    fn fd_step(&self, e: Effect, theta: f64, sign: f64) -> f64 {
        let p = self.param(e);
        let h = sign * self.sim.step_fraction() * p.scale;
        if theta + h > p.hi || theta + h < p.lo {
            -h
        } else {
            h
        }
    }

    /// How smooth each effect's response is at the base (θ = 0), given its sensitivity
    /// column `cols[i]` of [`Problem::jacobian`] and the base run flattened, `f0`: one
    /// more run per effect, on the other side of the base from the column's step (or
    /// at twice the step where the other side is out of bounds), and its departure
    /// from the column's straight line, ‖f(θ₂) − f₀ − θ₂ j‖ / (|θ₂| ‖j‖). A response
    /// smooth at the step departs by about the step times its curvature, far below 1;
    /// a model whose runs are chaotic at this size (a board meeting particle after
    /// particle: any change sends it onto other ones) departs by about 1 or more,
    /// whichever way the parameter moves. An effect with no sensitivity, or whose
    /// second run fails, is left out.
    pub fn smoothness(
        &self,
        effects: &[Effect],
        cols: &[Vec<f64>],
        f0: &[f64],
    ) -> Result<Vec<Smoothness>, DiagnoseError> {
        let mut picked = Vec::new();
        for (&e, col) in effects.iter().zip(cols) {
            let p = self.param(e);
            let h = self.fd_step(e, 0.0, 1.0);
            let second = if (p.lo..=p.hi).contains(&-h) {
                -h
            } else {
                2.0 * h
            };
            let slope = norm(col);
            if slope > 0.0 && (p.lo..=p.hi).contains(&second) {
                picked.push((e, col, h, second, slope));
            }
        }
        let settings: Vec<Setting> = picked.iter().map(|&(e, _, _, t, _)| vec![(e, t)]).collect();
        let runs = self.sim.eval_many(&settings)?;
        Ok(picked
            .into_iter()
            .zip(runs)
            .filter_map(|((effect, col, step, second, slope), run)| {
                let f = self.flat(run?.as_ref());
                let off: f64 = f
                    .iter()
                    .zip(f0)
                    .zip(col)
                    .map(|((a, b), j)| (a - b - second * j).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let departure = off / (second.abs() * slope);
                Some(Smoothness {
                    effect,
                    step,
                    second,
                    departure,
                    smooth: departure <= SMOOTH_DEPARTURE,
                })
            })
            .collect())
    }

    fn clamp(&self, effects: &[Effect], theta: &mut [f64]) {
        for (t, e) in theta.iter_mut().zip(effects) {
            let p = self.param(*e);
            *t = t.clamp(p.lo, p.hi);
        }
    }

    fn setting(effects: &[Effect], theta: &[f64]) -> Setting {
        effects.iter().copied().zip(theta.iter().copied()).collect()
    }

    /// Gauss–Newton (Levenberg–Marquardt damped) refinement of the parameters of
    /// `effects` against the trials' mean by forward simulation, from `theta0`;
    /// `j0` are the sensitivities at θ = 0 when known (they serve the first step when
    /// `theta0` is 0).
    pub fn refine(
        &self,
        effects: &[Effect],
        theta0: &[f64],
        j0: Option<&[Vec<f64>]>,
    ) -> Result<Refined, DiagnoseError> {
        let params: Vec<Param> = effects.iter().map(|e| self.param(*e)).collect();
        let g = damped_gauss_newton(
            &Residual {
                params: &params,
                target: &self.f_mean,
                eval: &|theta| {
                    let run = self.sim.try_eval(&Self::setting(effects, theta))?;
                    Ok(run.map(|run| {
                        let f = self.flat(&run);
                        (run, f)
                    }))
                },
                // The linear estimate infeasible, the fit starts from the base
                // scenario's run.
                base: &|| Ok((self.baseline.clone(), self.flat(&self.baseline))),
                jacobian: &|theta, f| match j0 {
                    Some(j0) if theta.iter().all(|t| *t == 0.0) => Ok(j0.to_vec()),
                    _ => self.jacobian(effects, theta, f),
                },
            },
            theta0,
            self.max_iterations,
        )?;
        Ok(Refined {
            effects: effects.to_vec(),
            theta: g.theta,
            run: g.run,
            flat: g.flat,
            jac: g.jac,
            cost: g.cost,
            iterations: g.iterations,
            converged: g.converged,
        })
    }

    /// Leave-one-trial-out scores of a refined candidate: for each trial j, the
    /// parameters are refitted (linearised about the optimum) to the mean of the other
    /// trials, and the prediction is scored against trial j.
    pub fn held_out(&self, r: &Refined) -> HeldOut {
        let cols: Vec<&[f64]> = r.jac.iter().map(|c| c.as_slice()).collect();
        let n = self.data.n();
        let nch = self.data.n_channels().max(1) as f64;
        let mut thetas = Vec::with_capacity(n);
        let mut losses = Vec::with_capacity(n);
        for j in 0..n {
            let res: Vec<f64> = self.f_mean_without[j]
                .iter()
                .zip(&r.flat)
                .map(|(a, b)| a - b)
                .collect();
            let delta = lstsq(&cols, &res, 1e-9).unwrap_or_else(|| vec![0.0; cols.len()]);
            let mut th: Vec<f64> = r.theta.iter().zip(&delta).map(|(a, b)| a + b).collect();
            self.clamp(&r.effects, &mut th);
            let mut pred = r.flat.clone();
            for (i, c) in cols.iter().enumerate() {
                let d = th[i] - r.theta[i];
                for (p, x) in pred.iter_mut().zip(c.iter()) {
                    *p += d * x;
                }
            }
            losses.push(dist2(&self.f_trials[j], &pred) / nch);
            thetas.push(th);
        }
        HeldOut { thetas, losses }
    }

    /// The standard error the ensemble's own noise gives a refit's parameters, zero
    /// without an ensemble: a jackknife over the ensemble's member runs at the refit.
    /// For each member k the mean of the others is refitted, linearised about the
    /// optimum as the held-out trials are, and the spread of those refits is the
    /// jackknife's, √((N−1)/N Σ(θ₋ₖ − θ̄)²). (A member run that cannot be read back
    /// leaves it zero.)
    pub fn ensemble_se(&self, r: &Refined) -> Vec<f64> {
        let members = match self.sim.members_of(&Self::setting(&r.effects, &r.theta)) {
            Ok(m) if m.len() >= 2 => m,
            _ => return vec![0.0; r.theta.len()],
        };
        let cols: Vec<&[f64]> = r.jac.iter().map(|c| c.as_slice()).collect();
        member_jackknife_se(&members, &cols, |mean| {
            let f = self.flat(mean);
            f.iter().zip(&r.flat).map(|(a, b)| a - b).collect()
        })
    }

    /// Held-out losses of the baseline (nothing fitted).
    pub fn baseline_losses(&self) -> Vec<f64> {
        let f0 = self.flat(&self.baseline);
        let nch = self.data.n_channels().max(1) as f64;
        self.f_trials.iter().map(|t| dist2(t, &f0) / nch).collect()
    }
}

/// A weighted residual problem as [`damped_gauss_newton`] sees it: how the model's
/// flattened (weighted) prediction and its sensitivities are produced for a parameter
/// vector θ. A single diagnosis produces them from one simulator, a several-board one
/// from every board's, stacked (`boards.rs`); the damping, the step control and the
/// stopping rules are the same for both.
pub(crate) struct Residual<'a, R> {
    /// Each parameter's range (θ is clamped into it) and scale (what counts as a small
    /// step).
    pub params: &'a [Param],
    /// The flattened target: the trials' mean (stacked over boards).
    pub target: &'a [f64],
    /// The run at θ and its flattened prediction, or `None` when that run fails (the
    /// setting is infeasible).
    pub eval: &'a EvalFn<'a, R>,
    /// The run and prediction at θ = 0, where the fit starts when `theta0` is
    /// infeasible.
    pub base: &'a BaseFn<'a, R>,
    /// Sensitivity columns at θ, given the flattened prediction there.
    pub jacobian: &'a JacobianFn<'a>,
}

/// [`Residual::eval`]: θ to the run and its flattened prediction, `None` if infeasible.
pub(crate) type EvalFn<'a, R> = dyn Fn(&[f64]) -> Result<Option<(R, Vec<f64>)>, DiagnoseError> + 'a;
/// [`Residual::base`]: the run and its flattened prediction at θ = 0.
pub(crate) type BaseFn<'a, R> = dyn Fn() -> Result<(R, Vec<f64>), DiagnoseError> + 'a;
/// [`Residual::jacobian`]: θ and the prediction there to the sensitivity columns.
pub(crate) type JacobianFn<'a> =
    dyn Fn(&[f64], &[f64]) -> Result<Vec<Vec<f64>>, DiagnoseError> + 'a;

/// The outcome of [`damped_gauss_newton`].
pub(crate) struct Solution<R> {
    /// Fitted θ.
    pub theta: Vec<f64>,
    /// The run at θ.
    pub run: R,
    /// Its flattened prediction.
    pub flat: Vec<f64>,
    /// Sensitivities at (or near, within a tenth of each scale) θ.
    pub jac: Vec<Vec<f64>>,
    /// Squared residual against the target.
    pub cost: f64,
    /// Iterations used.
    pub iterations: usize,
    /// True when it stopped because no step improved or the steps became small.
    pub converged: bool,
}

/// Levenberg–Marquardt damped Gauss–Newton on `res` from `theta0` (clamped into the
/// ranges), at most `max_iterations` sensitivity evaluations: each iteration tries up
/// to four steps, raising the damping tenfold after a step that fails or does not
/// lower the cost, lowering it fourfold after one that does; it stops when no step
/// improves or every step is below a hundredth of its parameter's scale.
pub(crate) fn damped_gauss_newton<R: Clone>(
    res: &Residual<'_, R>,
    theta0: &[f64],
    max_iterations: usize,
) -> Result<Solution<R>, DiagnoseError> {
    let clamp = |theta: &mut [f64]| {
        for (t, p) in theta.iter_mut().zip(res.params) {
            *t = t.clamp(p.lo, p.hi);
        }
    };
    let mut theta = theta0.to_vec();
    clamp(&mut theta);
    let (mut run, mut f) = match (res.eval)(&theta)? {
        Some(x) => x,
        None => {
            theta.iter_mut().for_each(|t| *t = 0.0);
            (res.base)()?
        }
    };
    let mut cost = dist2(res.target, &f);
    let mut jac: Option<(Vec<f64>, Vec<Vec<f64>>)> = None;
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut converged = false;
    for _ in 0..max_iterations {
        iterations += 1;
        let j = match &jac {
            Some((at, j)) if *at == theta => j.clone(),
            _ => (res.jacobian)(&theta, &f)?,
        };
        jac = Some((theta.clone(), j.clone()));
        let r: Vec<f64> = res.target.iter().zip(&f).map(|(a, b)| a - b).collect();
        let cols: Vec<&[f64]> = j.iter().map(|c| c.as_slice()).collect();
        let mut accepted = false;
        let mut small = false;
        for _ in 0..4 {
            let Some(delta) = lstsq(&cols, &r, lambda) else {
                break;
            };
            let mut next: Vec<f64> = theta.iter().zip(&delta).map(|(a, b)| a + b).collect();
            clamp(&mut next);
            small = next
                .iter()
                .zip(&theta)
                .zip(res.params)
                .all(|((a, b), p)| (a - b).abs() < 0.01 * p.scale);
            if next == theta {
                break;
            }
            let Some((nrun, nf)) = (res.eval)(&next)? else {
                lambda *= 10.0;
                continue;
            };
            let ncost = dist2(res.target, &nf);
            if ncost < cost {
                (theta, run, f, cost) = (next, nrun, nf, ncost);
                lambda = (lambda / 4.0).max(1e-6);
                accepted = true;
                break;
            }
            lambda *= 10.0;
        }
        if !accepted || small {
            converged = true;
            break;
        }
    }
    // Sensitivities at the optimum for the held-out scores: reuse the last ones when
    // the final step was small against the scales, else recompute.
    let jac = match jac {
        Some((at, j))
            if at
                .iter()
                .zip(&theta)
                .zip(res.params)
                .all(|((a, b), p)| (a - b).abs() <= 0.1 * p.scale) =>
        {
            j
        }
        _ => (res.jacobian)(&theta, &f)?,
    };
    Ok(Solution {
        theta,
        run,
        flat: f,
        jac,
        cost,
        iterations,
        converged,
    })
}

/// The term forward selection adds: of `pool` (each term with its sensitivity column),
/// the one that, fitted jointly with the current terms' columns `own` (linearised,
/// ridge 1e-6), most lowers the squared residual `res` from `base_cost`: its gain, the
/// term and the larger set's starting θ (the current `theta` moved by the joint fit,
/// the added term's change last). `None` when no joint fit is solvable.
pub(crate) fn best_addition<'p, T: Copy + 'p>(
    theta: &[f64],
    own: &[Vec<f64>],
    pool: impl IntoIterator<Item = &'p (T, Vec<f64>)>,
    res: &[f64],
    base_cost: f64,
) -> Option<(f64, T, Vec<f64>)> {
    let own: Vec<&[f64]> = own.iter().map(|c| c.as_slice()).collect();
    let (gain, term, x) = pool
        .into_iter()
        .filter_map(|(t, col)| {
            let mut cols = own.clone();
            cols.push(col.as_slice());
            let x = lstsq(&cols, res, 1e-6)?;
            let mut pred = res.to_vec();
            for (c, xi) in cols.iter().zip(&x) {
                for (p, v) in pred.iter_mut().zip(c.iter()) {
                    *p -= xi * v;
                }
            }
            Some((base_cost - norm(&pred).powi(2), *t, x))
        })
        .max_by(|a, b| a.0.total_cmp(&b.0))?;
    let next = theta
        .iter()
        .zip(&x)
        .map(|(t, d)| t + d)
        .chain(std::iter::once(x[x.len() - 1]))
        .collect();
    Some((gain, term, next))
}

/// One refined and scored set of terms as [`forward_selection`] sees it.
#[derive(Debug, Clone)]
pub(crate) struct Step<T> {
    pub terms: Vec<T>,
    pub theta: Vec<f64>,
    /// The refit's flattened prediction.
    pub flat: Vec<f64>,
    /// Its sensitivities there.
    pub jac: Vec<Vec<f64>>,
    /// Its information criterion (lower is better).
    pub score: f64,
    /// Whether the search may move to this set when it scores better: no parameter
    /// flagged (zero or at a bound within 2 s.e.), and whatever else the caller
    /// requires (a single diagnosis: nothing rules it out).
    pub keep: bool,
    /// Per term: its fitted change is zero within 2 s.e.
    pub zero: Vec<bool>,
}

/// Whether two sets hold the same terms, in any order.
pub(crate) fn same_terms<T: PartialEq>(a: &[T], b: &[T]) -> bool {
    a.len() == b.len() && a.iter().all(|t| b.contains(t))
}

/// Forward selection on the residual with a backward step, the search of both the
/// single and the several-board diagnosis: from `start`, add the term not yet in the
/// set, of `pool` (each term with its sensitivity column) and of `extra` (the columns
/// that depend on the current set, such as a companion's at the set's refit), that best
/// explains what the current refit leaves of `target` (linearised, jointly with the
/// current terms' own sensitivities: [`best_addition`]), refine the larger set
/// (`refine`), and move to it while it may be kept and scores better, up to
/// `max_terms` terms. When it does not, the added term may have made one already
/// chosen redundant (its change zero within 2 s.e.): those are dropped and the rest
/// refined, moved to if it may be kept and scores better. No set is refined twice
/// on the way. Returns the selected set; every set refined went through `refine`.
pub(crate) fn forward_selection<T, P, F>(
    start: Step<T>,
    pool: &[(T, Vec<f64>)],
    extra: &mut P,
    target: &[f64],
    max_terms: usize,
    refine: &mut F,
) -> Result<Step<T>, DiagnoseError>
where
    T: Copy + PartialEq,
    P: FnMut(&Step<T>) -> Result<Vec<(T, Vec<f64>)>, DiagnoseError>,
    F: FnMut(&[T], &[f64]) -> Result<Step<T>, DiagnoseError>,
{
    let mut cur = start;
    let mut visited: Vec<Vec<T>> = vec![cur.terms.clone()];
    while cur.terms.len() < max_terms {
        let res: Vec<f64> = target.iter().zip(&cur.flat).map(|(a, b)| a - b).collect();
        let base_cost = dist2(target, &cur.flat);
        let extra = extra(&cur)?;
        let pick = best_addition(
            &cur.theta,
            &cur.jac,
            pool.iter()
                .chain(&extra)
                .filter(|(t, _)| !cur.terms.contains(t)),
            &res,
            base_cost,
        );
        let Some((gain, t, theta)) = pick else { break };
        if gain <= 0.0 {
            break;
        }
        let mut terms = cur.terms.clone();
        terms.push(t);
        if visited.iter().any(|v| same_terms(v, &terms)) {
            break;
        }
        visited.push(terms.clone());
        let next = refine(&terms, &theta)?;
        if next.keep && next.score < cur.score {
            cur = next;
            continue;
        }
        // The backward step.
        let (reduced, theta): (Vec<T>, Vec<f64>) = next
            .terms
            .iter()
            .zip(&next.theta)
            .zip(&next.zero)
            .filter(|(_, z)| !**z)
            .map(|((t, th), _)| (*t, *th))
            .unzip();
        if reduced.is_empty()
            || reduced.len() == next.terms.len()
            || visited.iter().any(|v| same_terms(v, &reduced))
        {
            break;
        }
        visited.push(reduced.clone());
        let back = refine(&reduced, &theta)?;
        if back.keep && back.score < cur.score {
            cur = back;
        } else {
            break;
        }
    }
    Ok(cur)
}

/// A candidate refined by forward simulation.
#[derive(Debug, Clone)]
pub struct Refined {
    /// Its effects.
    pub effects: Vec<Effect>,
    /// Fitted changes θ.
    pub theta: Vec<f64>,
    /// The run at θ.
    pub run: Arc<Series>,
    /// The run at θ, flattened.
    pub flat: Vec<f64>,
    /// Sensitivities at (or near) θ.
    pub jac: Vec<Vec<f64>>,
    /// Squared weighted residual against the trials' mean.
    pub cost: f64,
    /// Gauss–Newton iterations used.
    pub iterations: usize,
    /// True when the refinement stopped because no step improved or steps became small.
    pub converged: bool,
}

/// The jackknife standard error of a linearised fit over an ensemble's `members`: for
/// each member k, `residual` of the mean of the others (its change of the flattened
/// prediction, zero outside the rows it touches) is refitted on the sensitivity
/// columns `cols`, and the spread of those refits is the jackknife's,
/// √((N−1)/N Σ(θ₋ₖ − θ̄)²). What the ensemble's own noise does to the fitted values.
pub(crate) fn member_jackknife_se(
    members: &[Arc<Series>],
    cols: &[&[f64]],
    residual: impl Fn(&Series) -> Vec<f64>,
) -> Vec<f64> {
    let thetas: Vec<Vec<f64>> = (0..members.len())
        .map(|k| {
            let others: Vec<&Series> = members
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != k)
                .map(|(_, m)| m.as_ref())
                .collect();
            let res = residual(&crate::sim::mean_series(&others));
            lstsq(cols, &res, 1e-9).unwrap_or_else(|| vec![0.0; cols.len()])
        })
        .collect();
    HeldOut {
        thetas,
        losses: Vec::new(),
    }
    .jackknife_se()
}

/// Leave-one-trial-out results.
#[derive(Debug, Clone)]
pub struct HeldOut {
    /// Parameters fitted without trial j.
    pub thetas: Vec<Vec<f64>>,
    /// Loss of the prediction on trial j.
    pub losses: Vec<f64>,
}

impl HeldOut {
    /// Jackknife standard error of each parameter.
    pub fn jackknife_se(&self) -> Vec<f64> {
        let n = self.thetas.len();
        if n < 2 {
            return vec![f64::NAN; self.thetas.first().map(|t| t.len()).unwrap_or(0)];
        }
        let k = self.thetas[0].len();
        (0..k)
            .map(|i| {
                let m = self.thetas.iter().map(|t| t[i]).sum::<f64>() / n as f64;
                let ss: f64 = self.thetas.iter().map(|t| (t[i] - m).powi(2)).sum();
                ((n - 1) as f64 / n as f64 * ss).sqrt()
            })
            .collect()
    }
}

/// Paired one-sided t test that `better` losses are lower than `base` losses: the
/// p-value of the mean improvement being zero or negative.
pub fn paired_p(base: &[f64], better: &[f64]) -> f64 {
    let d: Vec<f64> = base.iter().zip(better).map(|(a, b)| a - b).collect();
    let n = d.len();
    if n < 2 {
        return f64::NAN;
    }
    let m = d.iter().sum::<f64>() / n as f64;
    let sd = (d.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    if sd == 0.0 {
        return if m > 0.0 { 0.0 } else { 1.0 };
    }
    let t = m / (sd / (n as f64).sqrt());
    1.0 - t_cdf(t, (n - 1) as f64)
}

/// One effect's coefficient in the sparse regression.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Term {
    /// The effect.
    pub effect: Effect,
    /// Its linearised parameter change θ.
    pub coefficient: f64,
    /// Its unit-column coefficient over the residual's norm: for a kept term the final
    /// fit's (at or above the threshold), for a dropped one the value that dropped it
    /// (below the threshold).
    pub share: f64,
    /// True when it survived the thresholding.
    pub kept: bool,
}

/// Ridge of the sparse regression on unit columns (STRidge, Rudy et al. 2017): nearly
/// collinear sensitivities (drag and speed friction on a uniformly accelerating board)
/// would otherwise take large coefficients of opposite sign that cancel.
pub const STLSQ_RIDGE: f64 = 0.05;

/// Sequentially thresholded least squares (Brunton et al.'s SINDy) of the residual `r`
/// on the sensitivity columns: solve with every column, drop the terms whose
/// unit-column coefficient is below `threshold` × |r|, solve again, until nothing
/// changes.
pub fn stlsq(effects: &[Effect], cols: &[Vec<f64>], r: &[f64], threshold: f64) -> Vec<Term> {
    let rn = norm(r).max(1e-300);
    let norms: Vec<f64> = cols.iter().map(|c| norm(c)).collect();
    let unit: Vec<Vec<f64>> = cols
        .iter()
        .zip(&norms)
        .map(|(c, n)| c.iter().map(|x| x / n.max(1e-300)).collect())
        .collect();
    let mut active: Vec<usize> = (0..cols.len()).filter(|&i| norms[i] > 0.0).collect();
    let mut xi = vec![0.0; cols.len()];
    // Each term's share when it was last in the regression: a dropped term keeps the
    // share that had it dropped (below the threshold), so the table applies the
    // threshold it prints.
    let mut share = vec![0.0; cols.len()];
    let solve = |active: &[usize], ridge: f64| -> Vec<f64> {
        let c: Vec<&[f64]> = active.iter().map(|&i| unit[i].as_slice()).collect();
        let sol = lstsq(&c, r, ridge).unwrap_or_else(|| vec![0.0; c.len()]);
        let mut x = vec![0.0; cols.len()];
        for (a, v) in active.iter().zip(&sol) {
            x[*a] = *v;
        }
        x
    };
    for _ in 0..10 {
        xi = solve(&active, STLSQ_RIDGE);
        for &i in &active {
            share[i] = xi[i].abs() / rn;
        }
        let next: Vec<usize> = active
            .iter()
            .copied()
            .filter(|&i| xi[i].abs() >= threshold * rn)
            .collect();
        if next == active {
            break;
        }
        active = next;
    }
    // The ridge chose the terms; the kept terms' coefficients are refitted without it
    // (it shrinks them by 1/(1 + ridge) on orthogonal columns). A term that the refit
    // leaves below the threshold is dropped too, and the rest refitted, until every
    // kept term is at or above it.
    loop {
        xi = solve(&active, 1e-9);
        for &i in &active {
            share[i] = xi[i].abs() / rn;
        }
        let next: Vec<usize> = active
            .iter()
            .copied()
            .filter(|&i| share[i] >= threshold)
            .collect();
        if next == active {
            break;
        }
        active = next;
    }
    effects
        .iter()
        .enumerate()
        .map(|(i, &e)| Term {
            effect: e,
            coefficient: if norms[i] > 0.0 {
                xi[i] / norms[i]
            } else {
                0.0
            },
            share: share[i],
            kept: active.contains(&i),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damped_gauss_newton_fits_a_nonlinear_model_within_its_bounds() {
        // y = exp(−k t) on 40 points, the truth k = 1.5; a k below 0 is an infeasible
        // run. From k = 0.2 the fit reaches the truth; with the upper bound at 1.0 it
        // ends on the bound; from an infeasible start it starts at θ = 0 (the base) and
        // still reaches the truth.
        let t: Vec<f64> = (0..40).map(|i| i as f64 * 0.05).collect();
        let model = |k: f64| -> Vec<f64> { t.iter().map(|t| (-k * t).exp()).collect() };
        let target = model(1.5);
        let eval = |th: &[f64]| Ok((th[0] >= 0.0).then(|| ((), model(th[0]))));
        let base = || Ok(((), model(0.0)));
        let jacobian = |th: &[f64], f: &[f64]| {
            let h = 1e-7;
            let fh = model(th[0] + h);
            Ok(vec![fh.iter().zip(f).map(|(a, b)| (a - b) / h).collect()])
        };
        let fit = |hi: f64, theta0: f64| {
            let params = [Param {
                name: "k",
                unit: "1/s",
                scale: 0.5,
                lo: -1.0,
                hi,
            }];
            let res = Residual {
                params: &params,
                target: &target,
                eval: &eval,
                base: &base,
                jacobian: &jacobian,
            };
            damped_gauss_newton(&res, &[theta0], 20).unwrap()
        };
        let free = fit(3.0, 0.2);
        assert!(
            (free.theta[0] - 1.5).abs() < 1e-4 && free.converged && free.cost < 1e-8,
            "k {} cost {} after {} iterations",
            free.theta[0],
            free.cost,
            free.iterations
        );
        assert_eq!(fit(1.0, 0.2).theta[0], 1.0);
        let infeasible = fit(3.0, -0.5);
        assert!(
            (infeasible.theta[0] - 1.5).abs() < 1e-4,
            "{}",
            infeasible.theta[0]
        );
    }

    #[test]
    fn lstsq_recovers_a_linear_combination() {
        let a: Vec<f64> = (0..20).map(|i| i as f64).collect();
        let b: Vec<f64> = (0..20).map(|i| ((i * i) % 7) as f64).collect();
        let r: Vec<f64> = a.iter().zip(&b).map(|(x, y)| 2.0 * x - 0.5 * y).collect();
        let x = lstsq(&[&a, &b], &r, 0.0).unwrap();
        assert!(
            (x[0] - 2.0).abs() < 1e-9 && (x[1] + 0.5).abs() < 1e-9,
            "{x:?}"
        );
        // Two equal columns: the regularisation splits the coefficient between them.
        let x = lstsq(&[&a, &a], &a, 1e-9).unwrap();
        assert!(
            (x[0] + x[1] - 1.0).abs() < 1e-6 && (x[0] - x[1]).abs() < 1e-6,
            "{x:?}"
        );
    }

    #[test]
    fn stlsq_drops_the_terms_that_are_not_there() {
        let n = 200;
        let c1: Vec<f64> = (0..n).map(|i| (i as f64 * 0.1).sin()).collect();
        let c2: Vec<f64> = (0..n).map(|i| (i as f64 * 0.01).powi(2)).collect();
        let c3: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).cos()).collect();
        let noise: Vec<f64> = (0..n).map(|i| 1e-3 * ((i * 7919) % 13) as f64).collect();
        let r: Vec<f64> = (0..n).map(|i| 3.0 * c2[i] + noise[i]).collect();
        let terms = stlsq(
            &[Effect::Drag, Effect::Friction, Effect::CogY],
            &[c1, c2, c3],
            &r,
            0.1,
        );
        assert!(
            !terms[0].kept && terms[1].kept && !terms[2].kept,
            "{terms:?}"
        );
        assert!((terms[1].coefficient - 3.0).abs() < 0.05);
    }

    #[test]
    fn stlsq_table_applies_its_threshold() {
        // A residual of three columns with shares 0.7, 0.25 and 0.12: at a threshold of
        // 0.2 the third must go, and every kept term's printed share is at or above it.
        let n = 300;
        let c: Vec<Vec<f64>> = (0..3)
            .map(|j| {
                (0..n)
                    .map(|i| ((i * (j + 2)) as f64 * 0.05).sin())
                    .collect()
            })
            .collect();
        let r: Vec<f64> = (0..n)
            .map(|i| 1.0 * c[0][i] + 0.35 * c[1][i] + 0.17 * c[2][i])
            .collect();
        let e = [Effect::Drag, Effect::Friction, Effect::CogY];
        for th in [0.05, 0.2, 0.5] {
            let terms = stlsq(&e, &c, &r, th);
            for t in &terms {
                assert_eq!(t.kept, t.share >= th, "threshold {th}: {terms:?}");
            }
        }
        assert!(stlsq(&e, &c, &r, 0.2).iter().filter(|t| t.kept).count() < 3);
    }

    #[test]
    fn paired_test_sees_consistent_improvement_only() {
        let base = [5.0, 6.0, 5.5, 7.0, 6.5];
        assert!(paired_p(&base, &[1.0, 1.2, 0.9, 1.1, 1.0]) < 1e-4);
        assert!(paired_p(&base, &[5.2, 5.8, 5.6, 7.1, 6.3]) > 0.2);
        assert!(paired_p(&base, &[6.0, 7.0, 6.5, 8.0, 7.5]) > 0.99);
    }
}
