//! Forward simulations of the base scenario with candidate effects switched on, seen
//! through the same observation pipeline as the recordings; memoised, and run in
//! parallel where several are needed at once.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use carve_scenario::Scenario;

use crate::catalogue::Effect;
use crate::channels::{observe_run, Measurement, ObserveOptions, Rig, Series};
use crate::error::DiagnoseError;

/// A set of effect changes θ, one per effect.
pub type Setting = Vec<(Effect, f64)>;

/// Runs by setting (nonzero changes, sorted, as bits); `None` for a failed run.
type RunCache = HashMap<Vec<(Effect, u64)>, Option<Arc<Series>>>;

/// Runs the base scenario with settings of the catalogue's parameters.
pub struct Simulator {
    base: Scenario,
    path: PathBuf,
    grid: Vec<f64>,
    opts: ObserveOptions,
    rig: Rig,
    cache: Mutex<RunCache>,
    failures: Mutex<Vec<String>>,
    runs: AtomicUsize,
}

impl Simulator {
    /// A simulator of `base` (loaded from `path`, against which its board path is
    /// resolved), observed by `rig` on `grid`.
    pub fn new(
        base: Scenario,
        path: &Path,
        grid: Vec<f64>,
        opts: ObserveOptions,
        rig: Rig,
    ) -> Self {
        Self {
            base,
            path: path.to_path_buf(),
            grid,
            opts,
            rig,
            cache: Mutex::new(HashMap::new()),
            failures: Mutex::new(Vec::new()),
            runs: AtomicUsize::new(0),
        }
    }

    /// The base scenario.
    pub fn base(&self) -> &Scenario {
        &self.base
    }

    /// The scenario file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Number of simulations run so far (memoised repeats not counted).
    pub fn runs(&self) -> usize {
        self.runs.load(Ordering::Relaxed)
    }

    /// The base scenario with the physical effects of `setting` applied.
    pub fn scenario(&self, setting: &[(Effect, f64)]) -> Scenario {
        let mut s = self.base.clone();
        for &(e, theta) in setting {
            if theta != 0.0 {
                e.apply(&mut s, theta);
            }
        }
        s
    }

    fn key(setting: &[(Effect, f64)]) -> Vec<(Effect, u64)> {
        let mut k: Vec<(Effect, u64)> = setting
            .iter()
            .filter(|(_, t)| *t != 0.0)
            .map(|(e, t)| (*e, t.to_bits()))
            .collect();
        k.sort();
        k
    }

    /// The observed channels of one setting. A failure of the base scenario itself is
    /// an error.
    pub fn eval(&self, setting: &[(Effect, f64)]) -> Result<Arc<Series>, DiagnoseError> {
        let key = Self::key(setting);
        if let Some(Some(s)) = self.cache.lock().map_err(poisoned)?.get(&key) {
            return Ok(s.clone());
        }
        let series = Arc::new(self.simulate(setting)?);
        self.cache
            .lock()
            .map_err(poisoned)?
            .insert(key, Some(series.clone()));
        Ok(series)
    }

    /// The observed channels of a candidate setting, or `None` when that run fails (a
    /// parameter that leaves the model without a resting pose, a run that diverges):
    /// the fit then treats the setting as infeasible. The failure is kept for the
    /// report.
    pub fn try_eval(
        &self,
        setting: &[(Effect, f64)],
    ) -> Result<Option<Arc<Series>>, DiagnoseError> {
        let key = Self::key(setting);
        if key.is_empty() {
            return self.eval(setting).map(Some);
        }
        if let Some(s) = self.cache.lock().map_err(poisoned)?.get(&key) {
            return Ok(s.clone());
        }
        let out = match self.simulate(setting) {
            Ok(s) => Some(Arc::new(s)),
            Err(e) => {
                let what: Vec<String> = setting
                    .iter()
                    .map(|(e, t)| format!("{} {:+.4e}", e.key(), t))
                    .collect();
                self.failures.lock().map_err(poisoned)?.push(format!(
                    "{}: {}",
                    what.join(", "),
                    fitter_words(&e)
                ));
                None
            }
        };
        self.cache
            .lock()
            .map_err(poisoned)?
            .insert(key, out.clone());
        Ok(out)
    }

    /// The candidate runs that failed, with why, sorted (parallel runs fail in any
    /// order; the report must not depend on it).
    pub fn failures(&self) -> Vec<String> {
        let mut f = self.failures.lock().map(|f| f.clone()).unwrap_or_default();
        f.sort();
        f
    }

    fn simulate(&self, setting: &[(Effect, f64)]) -> Result<Series, DiagnoseError> {
        let scenario = self.scenario(setting);
        let mut prepared = scenario.prepare(&self.path)?;
        let result = carve_harness::synth::run_prepared(&mut prepared)?;
        self.runs.fetch_add(1, Ordering::Relaxed);
        let mut meas = Measurement::default();
        for &(e, t) in setting {
            e.measure(&mut meas, t);
        }
        Ok(observe_run(
            &result,
            prepared.config.gravity,
            &meas,
            &self.rig,
            &self.grid,
            &self.opts,
        ))
    }

    /// [`Simulator::try_eval`] of several settings, simulated in parallel; results in
    /// the order given (each run is deterministic, so the order of completion is
    /// irrelevant).
    pub fn eval_many(
        &self,
        settings: &[Setting],
    ) -> Result<Vec<Option<Arc<Series>>>, DiagnoseError> {
        settings.par_iter().map(|s| self.try_eval(s)).collect()
    }
}

/// A candidate run's failure in words. A setting that lowers the model's stable step
/// below the scenario's `time_step_s` is the fitter's step, not a flaw of the user's
/// scenario file: it is said so, without the file's line.
pub fn fitter_words(e: &DiagnoseError) -> String {
    match e {
        DiagnoseError::Scenario(carve_scenario::ScenarioError::Invalid {
            field,
            value,
            reason,
            ..
        }) if field == "time_step_s" => format!(
            "the fitter's step took the model past its stable step: with this setting the \
             scenario's time_step_s = {value} s is {reason}; the setting is treated as \
             infeasible (the scenario file itself is fine)"
        ),
        other => other.to_string(),
    }
}

fn poisoned<T>(_: T) -> DiagnoseError {
    DiagnoseError::Internal("a simulation thread panicked while holding the run cache".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_past_the_stable_limit_is_the_fitters() {
        let e = DiagnoseError::Scenario(carve_scenario::ScenarioError::Invalid {
            path: PathBuf::from("/home/user/r600.ron"),
            line: Some(31),
            field: "time_step_s".into(),
            value: "0.0001".into(),
            reason: "above the stable limit 9.1e-5 s".into(),
        });
        let w = fitter_words(&e);
        assert!(w.contains("the fitter's step"), "{w}");
        assert!(w.contains("9.1e-5") && !w.contains("r600.ron"), "{w}");
        // Any other failure keeps its own words (file and line included).
        let e = DiagnoseError::Scenario(carve_scenario::ScenarioError::Invalid {
            path: PathBuf::from("/home/user/r600.ron"),
            line: Some(12),
            field: "snow.mu_b".into(),
            value: "-1".into(),
            reason: "negative".into(),
        });
        assert!(fitter_words(&e).contains("r600.ron"));
    }
}
