//! The calibration search: the free parameters one after another, each by bisection on
//! the bracket its bounds give (docs/calibration.md says why not argmin).

use serde::Serialize;

use crate::config::{Calibration, FreeParam};
use crate::error::CalibrateError;
use crate::material::SnowMaterial;
use crate::runcache::Runs;
use crate::sim::{run_seeds_with, SeedSpread};

/// One evaluation: a material tried and the angle its test gave.
#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    /// 0-based index in the order made.
    pub index: usize,
    /// Which free parameter this evaluation varied (its name).
    pub varied: &'static str,
    /// The value of every free parameter, in `Calibration::free` order.
    pub values: Vec<f64>,
    /// The material tried.
    pub material: SnowMaterial,
    /// Mean angle over the seeds (degrees).
    pub mean_deg: f64,
    /// Sample standard deviation over the seeds (degrees).
    pub std_deg: f64,
    /// Each seed's angle (degrees).
    pub seed_angles_deg: Vec<f64>,
    /// Each seed's fit uncertainty (degrees).
    pub fit_uncertainty_deg: Vec<f64>,
    /// Wall-clock time of the evaluation (s).
    pub wall_s: f64,
}

/// What the search found.
#[derive(Clone, Debug, Serialize)]
pub struct CalibrationResult {
    /// The target angle (degrees).
    pub target_deg: f64,
    /// Whether the mean angle came within `tolerance_deg` of the target, or the bracket
    /// shrank below `bracket_fraction` of the bounds (false: `max_evaluations` ran out).
    pub converged: bool,
    /// Why the search stopped.
    pub stop_reason: String,
    /// Every evaluation, in order.
    pub evaluations: Vec<Evaluation>,
    /// Index of the evaluation closest to the target.
    pub best: usize,
    /// The calibrated material (the best evaluation's).
    pub material: SnowMaterial,
    /// The best evaluation's seed runs (final heaps, for the side view).
    #[serde(skip)]
    pub best_spread: Option<SeedSpread>,
}

/// Calibrates with simulated tests: each evaluation runs `cal.test` over all its seeds.
/// `progress` is called after each evaluation with it and the best so far.
pub fn calibrate(
    cal: &Calibration,
    target_deg: f64,
    progress: impl FnMut(&Evaluation, &Evaluation),
) -> Result<CalibrationResult, CalibrateError> {
    calibrate_with(cal, target_deg, &Runs::new(None), progress)
}

/// [`calibrate`] with every seed's run simulated or taken from `runs`' cache
/// ([`crate::runcache`]); `runs` counts both.
pub fn calibrate_with(
    cal: &Calibration,
    target_deg: f64,
    runs: &Runs,
    progress: impl FnMut(&Evaluation, &Evaluation),
) -> Result<CalibrationResult, CalibrateError> {
    let test = cal.test.clone();
    search(
        cal,
        target_deg,
        |m| run_seeds_with(&test, m, runs),
        progress,
    )
}

/// The search itself, with any evaluator of a material (a simulated test in
/// [`calibrate`]; a formula in unit tests).
///
/// For each free parameter in turn, the others held at their current values: evaluate
/// both bounds. If the target lies between the two angles, bisect that bracket (keep
/// the half whose ends straddle the target) until an evaluation is within
/// `tolerance_deg`, the bracket is narrower than `bracket_fraction` of the bounds, or
/// `max_evaluations` are spent. Otherwise hold the parameter at the bound whose angle
/// came closer and go on to the next one. When no parameter brackets the target, the
/// error states the range of angles found.
pub fn search(
    cal: &Calibration,
    target_deg: f64,
    mut eval: impl FnMut(&SnowMaterial) -> Result<SeedSpread, CalibrateError>,
    mut progress: impl FnMut(&Evaluation, &Evaluation),
) -> Result<CalibrationResult, CalibrateError> {
    cal.validate()?;
    if !(target_deg.is_finite() && target_deg > 0.0 && target_deg < 90.0) {
        return Err(CalibrateError::Invalid {
            path: None,
            line: None,
            field: "--target-angle".into(),
            value: format!("{target_deg}"),
            reason: "valid range: (0, 90) degrees".into(),
        });
    }
    let start = cal.start;
    let mut st = State {
        cal,
        target: target_deg,
        evals: Vec::new(),
        best: 0,
        best_spread: None,
    };
    let mut current = start;
    for (k, fp) in cal.free.iter().enumerate() {
        let lo = st.eval(k, fp, &current, fp.lo, &mut eval, &mut progress)?;
        if st.hit(lo) {
            return Ok(st.finish(true, "the lower bound is within tolerance"));
        }
        if st.evals.len() >= cal.max_evaluations {
            break;
        }
        let hi = st.eval(k, fp, &current, fp.hi, &mut eval, &mut progress)?;
        if st.hit(hi) {
            return Ok(st.finish(true, "the upper bound is within tolerance"));
        }
        let (f_lo, f_hi) = (
            st.evals[lo].mean_deg - target_deg,
            st.evals[hi].mean_deg - target_deg,
        );
        if f_lo * f_hi < 0.0 {
            let (mut a, mut b) = ((fp.lo, f_lo), (fp.hi, f_hi));
            loop {
                if (b.0 - a.0).abs() < cal.bracket_fraction * (fp.hi - fp.lo) {
                    let reason = format!(
                        "the bracket on {} is [{:.5}, {:.5}], narrower than {} of its bounds",
                        fp.param.name(),
                        a.0.min(b.0),
                        a.0.max(b.0),
                        cal.bracket_fraction
                    );
                    return Ok(st.finish(true, &reason));
                }
                if st.evals.len() >= cal.max_evaluations {
                    return Ok(st.finish(false, "max_evaluations spent"));
                }
                let x = 0.5 * (a.0 + b.0);
                let m = st.eval(k, fp, &current, x, &mut eval, &mut progress)?;
                if st.hit(m) {
                    return Ok(st.finish(true, "within tolerance"));
                }
                let f = st.evals[m].mean_deg - target_deg;
                if f * a.1 < 0.0 {
                    b = (x, f);
                } else {
                    a = (x, f);
                }
            }
        }
        // Not bracketed: keep the closer bound and try the next parameter.
        let keep = if f_lo.abs() <= f_hi.abs() {
            fp.lo
        } else {
            fp.hi
        };
        current = fp.param.set(&current, &start, keep);
        if st.evals.len() >= cal.max_evaluations {
            break;
        }
    }
    let (lo, hi) = st
        .evals
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, e| {
            (a.0.min(e.mean_deg), a.1.max(e.mean_deg))
        });
    Err(CalibrateError::OutOfReach {
        target_deg,
        lo_deg: lo,
        hi_deg: hi,
        free: cal
            .free
            .iter()
            .map(|f| format!("{} in [{}, {}]", f.param.name(), f.lo, f.hi))
            .collect::<Vec<_>>()
            .join(", "),
        evaluations: st.evals.len(),
    })
}

struct State<'a> {
    cal: &'a Calibration,
    target: f64,
    evals: Vec<Evaluation>,
    best: usize,
    best_spread: Option<SeedSpread>,
}

impl State<'_> {
    fn eval(
        &mut self,
        k: usize,
        fp: &FreeParam,
        current: &SnowMaterial,
        x: f64,
        eval: &mut impl FnMut(&SnowMaterial) -> Result<SeedSpread, CalibrateError>,
        progress: &mut impl FnMut(&Evaluation, &Evaluation),
    ) -> Result<usize, CalibrateError> {
        let start = &self.cal.start;
        let m = fp.param.set(current, start, x);
        let clock = std::time::Instant::now();
        let s = eval(&m)?;
        let e = Evaluation {
            index: self.evals.len(),
            varied: self.cal.free[k].param.name(),
            values: self
                .cal
                .free
                .iter()
                .map(|f| f.param.get(&m, start))
                .collect(),
            material: m,
            mean_deg: s.mean_deg,
            std_deg: s.std_deg,
            seed_angles_deg: s.runs.iter().map(|r| r.fit.angle_deg).collect(),
            fit_uncertainty_deg: s.runs.iter().map(|r| r.fit.uncertainty_deg).collect(),
            wall_s: clock.elapsed().as_secs_f64(),
        };
        let i = e.index;
        let better = self.evals.is_empty()
            || (e.mean_deg - self.target).abs()
                < (self.evals[self.best].mean_deg - self.target).abs();
        self.evals.push(e);
        if better {
            self.best = i;
            self.best_spread = Some(s);
        }
        progress(&self.evals[i], &self.evals[self.best]);
        Ok(i)
    }

    fn hit(&self, i: usize) -> bool {
        (self.evals[i].mean_deg - self.target).abs() <= self.cal.tolerance_deg
    }

    fn finish(self, converged: bool, reason: &str) -> CalibrationResult {
        CalibrationResult {
            target_deg: self.target,
            converged,
            stop_reason: reason.to_string(),
            material: self.evals[self.best].material,
            best: self.best,
            evaluations: self.evals,
            best_spread: self.best_spread,
        }
    }
}
