//! Forward simulations of the base scenario with candidate effects switched on, seen
//! through the same observation pipeline as the recordings; memoised, and run in
//! parallel where several are needed at once.
//!
//! A setting's model run is one nominal run, or, with an ensemble
//! ([`Simulator::with_ensemble`]), the mean of runs from the same seeded draws of the
//! release scatter for every setting: on a bed whose single runs are chaotic in a
//! parameter, the mean follows the parameter where one run does not
//! (`docs/diagnosis.md`, "Ensemble runs").

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use carve_scenario::Scenario;

use crate::catalogue::Effect;
use crate::channels::{observe_run, Measurement, ObserveOptions, Rig, Series};
use crate::error::DiagnoseError;
use crate::runcache::{Cached, RunCache};

/// A set of effect changes θ, one per effect.
pub type Setting = Vec<(Effect, f64)>;

/// Runs by setting (nonzero changes, sorted, as bits); `None` for a failed run.
type Memo = HashMap<Vec<(Effect, u64)>, Option<Arc<Series>>>;

/// Runs the base scenario with settings of the catalogue's parameters.
pub struct Simulator {
    base: Scenario,
    path: PathBuf,
    grid: Vec<f64>,
    opts: ObserveOptions,
    rig: Rig,
    cache: Mutex<Memo>,
    failures: Mutex<Vec<String>>,
    runs: AtomicUsize,
    disk: Option<RunCache>,
    /// The part of every run's disk-cache key that does not depend on the setting.
    disk_key: String,
    from_disk: AtomicUsize,
    /// The release draws of an ensemble, the same for every setting; empty: one nominal
    /// run per setting.
    draws: Vec<Draw>,
    /// An ensemble's member runs by (setting, draw), kept for the uncertainty
    /// ([`Simulator::members_of`]).
    member_memo: Mutex<MemberMemo>,
}

/// Member runs by (setting, draw index).
type MemberMemo = HashMap<(Vec<(Effect, u64)>, usize), Arc<Series>>;

/// The release scatter of one ensemble member: start offsets, heading and ballast
/// angle, as `carve synth` draws them for a trial (`carve_harness::synth::Draw`; the
/// sensor biases of a draw are not used: the diagnosis observes its runs without
/// noise).
pub type Draw = carve_harness::synth::Draw;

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
            base: fold_material(base, path),
            path: path.to_path_buf(),
            grid,
            opts,
            rig,
            cache: Mutex::new(HashMap::new()),
            failures: Mutex::new(Vec::new()),
            runs: AtomicUsize::new(0),
            disk: None,
            disk_key: String::new(),
            from_disk: AtomicUsize::new(0),
            draws: Vec::new(),
            member_memo: Mutex::new(HashMap::new()),
        }
    }

    /// Makes every setting's model run the mean of one run per draw of `draws` (the
    /// same draws for every setting, so that settings differ by their parameters, not
    /// by their releases; [`ensemble_draws`] draws them for a set). Each member is a run
    /// of its own in the run cache, keyed with its draw. An empty list keeps one nominal
    /// run per setting.
    pub fn with_ensemble(mut self, draws: Vec<Draw>) -> Self {
        self.draws = draws;
        self
    }

    /// The ensemble's size: runs averaged per setting (1 without an ensemble).
    pub fn members(&self) -> usize {
        self.draws.len().max(1)
    }

    /// The fraction of each parameter's typical size by which the fit steps it for a
    /// sensitivity: a quarter for nominal runs (smooth models, where a smaller step
    /// only cuts the curvature's error); the whole size for an ensemble, whose mean
    /// still carries the members' noise divided by √N, and a forward difference's
    /// noise error falls as the step grows.
    pub fn step_fraction(&self) -> f64 {
        if self.draws.is_empty() {
            0.25
        } else {
            1.0
        }
    }

    /// A simulator of `base` for a recording set whose metadata is `meta`: observed by
    /// the set's rig (its camera and motion-sensor rates; `accelerometer` when the set has
    /// those columns) on `grid`, with finished runs kept under `run_cache` when given.
    pub fn for_set(
        base: Scenario,
        path: &Path,
        grid: Vec<f64>,
        opts: ObserveOptions,
        meta: &carve_harness::recording::Metadata,
        accelerometer: bool,
        run_cache: Option<&Path>,
    ) -> Self {
        let rig = Rig {
            camera_rate_hz: meta.camera_rate_hz,
            imu_rate_hz: meta.imu_rate_hz,
            accelerometer,
        };
        let sim = Self::new(base, path, grid, opts, rig);
        match run_cache {
            Some(dir) => sim.with_run_cache(dir),
            None => sim,
        }
    }

    /// Reuses finished runs from, and stores new ones in, the run cache in `dir`
    /// ([`crate::runcache`]).
    pub fn with_run_cache(mut self, dir: &Path) -> Self {
        let folder = self.path.parent().unwrap_or(Path::new(".")).to_path_buf();
        let resolve = |p: &Path| {
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                folder.join(p)
            }
        };
        let text =
            |p: &Path| std::fs::read_to_string(p).unwrap_or_else(|e| format!("<unreadable: {e}>"));
        let board = text(&resolve(&self.base.board));
        let material = match &self.base.snow {
            carve_scenario::SnowModel::Dem {
                material: Some(m), ..
            } => text(&resolve(m)),
            _ => String::new(),
        };
        self.disk_key = format!(
            "{}|build {}|board {board:?}|material {material:?}|rig {:?}|observe {:?}|grid {:?}",
            crate::runcache::FORMAT,
            crate::runcache::build_id(),
            self.rig,
            self.opts,
            self.grid
        );
        self.disk = Some(RunCache::new(dir));
        self
    }

    /// Runs taken from the run cache on disk instead of being simulated.
    pub fn runs_from_disk(&self) -> usize {
        self.from_disk.load(Ordering::Relaxed)
    }

    /// The disk-cache key of a setting: the resolved scenario (its board and material
    /// paths stand for their files' text, in `disk_key`; the bed cache's folder does
    /// not change a run) and the measurement flaws.
    fn disk_key(&self, setting: &[(Effect, f64)]) -> String {
        let mut s = self.scenario(setting);
        s.board = PathBuf::new();
        if let carve_scenario::SnowModel::Dem { bed, material, .. } = &mut s.snow {
            bed.cache_dir = String::new();
            *material = None;
        }
        format!(
            "{}|scenario {s:?}|measurement {:?}",
            self.disk_key,
            Self::measurement(setting)
        )
    }

    fn measurement(setting: &[(Effect, f64)]) -> Measurement {
        let mut meas = Measurement::default();
        for &(e, t) in setting {
            e.measure(&mut meas, t);
        }
        meas
    }

    /// One setting's model run: its nominal run, or the mean of its ensemble's members.
    fn run_setting(&self, setting: &[(Effect, f64)]) -> Result<Series, RunFailure> {
        if self.draws.is_empty() {
            return self.run_cached(setting, None);
        }
        let members = self.member_runs(setting)?;
        let members: Vec<&Series> = members.iter().map(|m| m.as_ref()).collect();
        Ok(mean_series(&members))
    }

    /// The ensemble's member runs of a setting, in draw order whatever the threads (run
    /// in parallel; memoised).
    fn member_runs(&self, setting: &[(Effect, f64)]) -> Result<Vec<Arc<Series>>, RunFailure> {
        let key = Self::key(setting);
        (0..self.draws.len())
            .into_par_iter()
            .map(|k| {
                let mk = (key.clone(), k);
                let known = self
                    .member_memo
                    .lock()
                    .ok()
                    .and_then(|m| m.get(&mk).cloned());
                if let Some(m) = known {
                    return Ok(m);
                }
                let m = Arc::new(self.run_cached(setting, Some(k))?);
                if let Ok(mut memo) = self.member_memo.lock() {
                    memo.insert(mk, m.clone());
                }
                Ok(m)
            })
            .collect()
    }

    /// The member runs of a setting's ensemble, in draw order (empty without an
    /// ensemble): what the uncertainty of a refit reads to see the ensemble's own
    /// noise. Members already run are not run again.
    pub fn members_of(&self, setting: &[(Effect, f64)]) -> Result<Vec<Arc<Series>>, DiagnoseError> {
        if self.draws.is_empty() {
            return Ok(Vec::new());
        }
        self.member_runs(setting).map_err(|f| match f {
            RunFailure::Now(e) => e,
            RunFailure::Cached(why) => DiagnoseError::Internal(why),
        })
    }

    /// One run (the nominal one, or the ensemble's member `member`): from the disk
    /// cache when it holds it, else simulated (and stored). `Err` carries the
    /// failure's words for a failed run.
    fn run_cached(
        &self,
        setting: &[(Effect, f64)],
        member: Option<usize>,
    ) -> Result<Series, RunFailure> {
        let draw = member.map(|k| &self.draws[k]);
        let Some(disk) = &self.disk else {
            return self.simulate(setting, draw).map_err(RunFailure::Now);
        };
        let mut key = self.disk_key(setting);
        if let Some(d) = draw {
            // Written only for an ensemble's member, so that nominal runs keep their keys.
            key.push_str(&format!("|draw {d:?}"));
        }
        match disk.load(&key) {
            Some(Cached::Run(s)) => {
                self.from_disk.fetch_add(1, Ordering::Relaxed);
                return Ok(s);
            }
            // A failed run is not counted as a run (as when it fails now), so the
            // report is the same whether the failure was cached or not.
            Some(Cached::Failed(why)) if !setting.iter().all(|(_, t)| *t == 0.0) => {
                return Err(RunFailure::Cached(why));
            }
            _ => {}
        }
        let out = self.simulate(setting, draw);
        // Not being able to write the cache costs a re-run later, nothing else.
        let _ = match &out {
            Ok(s) => disk.store(&key, &Cached::Run(s.clone())),
            Err(e) => disk.store(&key, &Cached::Failed(fitter_words(e))),
        };
        out.map_err(RunFailure::Now)
    }

    /// The base scenario.
    pub fn base(&self) -> &Scenario {
        &self.base
    }

    /// The scenario file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Number of distinct runs used so far: simulated now or taken from the run cache
    /// on disk (memoised repeats not counted), so a diagnosis reports the same number
    /// whether its runs were cached or not. An ensemble's member is a run.
    pub fn runs(&self) -> usize {
        self.runs.load(Ordering::Relaxed) + self.from_disk.load(Ordering::Relaxed)
    }

    /// Number of runs simulated so far (none taken from the run cache on disk).
    pub fn simulated(&self) -> usize {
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
        let series = match self.run_setting(setting) {
            Ok(s) => Arc::new(s),
            Err(RunFailure::Now(e)) => return Err(e),
            Err(RunFailure::Cached(why)) => return Err(DiagnoseError::Internal(why)),
        };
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
        let out = match self.run_setting(setting) {
            Ok(s) => Some(Arc::new(s)),
            Err(failure) => {
                let what: Vec<String> = setting
                    .iter()
                    .map(|(e, t)| format!("{} {:+.4e}", e.key(), t))
                    .collect();
                let why = match failure {
                    RunFailure::Now(e) => fitter_words(&e),
                    RunFailure::Cached(why) => why,
                };
                self.failures
                    .lock()
                    .map_err(poisoned)?
                    .push(format!("{}: {why}", what.join(", ")));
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

    /// One run of a setting, with a member's release draw or at the nominal start.
    fn simulate(
        &self,
        setting: &[(Effect, f64)],
        draw: Option<&Draw>,
    ) -> Result<Series, DiagnoseError> {
        let mut prepared =
            carve_harness::synth::prepare_with_draw(self.scenario(setting), &self.path, draw)?;
        let result = carve_harness::synth::run_prepared(&mut prepared)?;
        self.runs.fetch_add(1, Ordering::Relaxed);
        Ok(observe_run(
            &result,
            prepared.config.gravity,
            &Self::measurement(setting),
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

/// `runs` seeded draws of the release scatter of `set`'s trials, for an ensemble
/// ([`Simulator::with_ensemble`]): the scatter `carve synth` documents in a synthetic
/// set's provenance, else the defaults of a truth scenario's `scatter` section (the
/// assumptions `carve validate`'s ensemble makes for a measured set,
/// `carve_harness::ensemble::rig_for`). The stream is seeded with `seed`, or the next
/// seed when a synthetic set was made with it, so that the model never repeats the
/// trials' own releases. When the set's trials each rode a bed of their own (their
/// draws record a `bed_seed`), member k rides the bed of trial k modulo the trials, so
/// that the ensemble samples the same pours as the trials do (on a snow without a pour
/// the seed changes nothing). Empty for `runs` = 0.
pub fn ensemble_draws(
    set: &carve_harness::RecordingSet,
    runs: usize,
    seed: u64,
) -> Result<Vec<Draw>, DiagnoseError> {
    if runs == 0 {
        return Ok(Vec::new());
    }
    let rig = carve_harness::ensemble::rig_for(set)?;
    let opts = carve_harness::ensemble::EnsembleOptions {
        seed,
        ..Default::default()
    };
    let mut rng =
        carve_harness::stats::Rng::new(carve_harness::ensemble::ensemble_seed(set, &opts));
    let beds: Vec<Option<u64>> = rig
        .recorded
        .as_deref()
        .unwrap_or_default()
        .iter()
        .map(|d| d.bed_seed)
        .collect();
    Ok((0..runs)
        .map(|k| {
            let mut d = Draw::new(&mut rng, &rig.scatter, &rig.sensor);
            if !beds.is_empty() {
                d.bed_seed = beds[k % beds.len()];
            }
            d
        })
        .collect())
}

/// The point-by-point mean of runs on one grid (summed in the runs' order; `runs` holds
/// at least one). A point where any run has no value (NaN: a channel not yet defined)
/// has none in the mean.
pub fn mean_series(runs: &[&Series]) -> Series {
    let first = &runs[0];
    let n = runs.len() as f64;
    let values = (0..first.values.len())
        .map(|c| {
            (0..first.grid.len())
                .map(|k| runs.iter().map(|r| r.values[c][k]).sum::<f64>() / n)
                .collect()
        })
        .collect();
    Series {
        grid: first.grid.clone(),
        values,
    }
}

/// The scenario with a DEM material file folded into its bed: the material's radius,
/// mass, contact and law written into `snow.bed`, the file reference dropped. Preparing
/// the scenario would replace the bed's particle fields with the file's, undoing a
/// change of the bed's own parameters ([`Effect::is_bed`]); folded, every run sees the
/// change, and the bed (whose key is the same: preparing folds it the same way) and
/// runs are the ones the file made. A file that cannot be read is left in place, so the
/// base run reports it.
fn fold_material(mut s: Scenario, path: &Path) -> Scenario {
    if let carve_scenario::SnowModel::Dem {
        bed,
        material: material @ Some(_),
        ..
    } = &mut s.snow
    {
        let m = material.clone().unwrap_or_default();
        let file = if m.is_absolute() {
            m
        } else {
            path.parent().unwrap_or(Path::new(".")).join(m)
        };
        if carve_scenario::apply_material(bed, &file).is_ok() {
            *material = None;
        }
    }
    s
}

/// Why a run gave no channels: it failed now, or it failed when it was cached (its
/// words kept).
enum RunFailure {
    Now(DiagnoseError),
    Cached(String),
}

/// A candidate run's failure in words. A setting that lowers the model's stable step
/// below the scenario's `time_step_s` is the fitter's step, not a flaw of the user's
/// scenario file: it is said so, without the file's line.
pub fn fitter_words(e: &DiagnoseError) -> String {
    // A run is prepared through the harness (`prepare_with_draw`), so the scenario's
    // refusal may come wrapped in its error.
    let scenario = match e {
        DiagnoseError::Scenario(s)
        | DiagnoseError::Harness(carve_harness::HarnessError::Scenario(s)) => Some(s),
        _ => None,
    };
    match scenario {
        Some(carve_scenario::ScenarioError::Invalid {
            field,
            value,
            reason,
            ..
        }) if field == "time_step_s" => format!(
            "the fitter's step took the model past its stable step: with this setting the \
             scenario's time_step_s = {value} s is {reason}; the setting is treated as \
             infeasible (the scenario file itself is fine)"
        ),
        _ => e.to_string(),
    }
}

fn poisoned<T>(_: T) -> DiagnoseError {
    DiagnoseError::Internal("a simulation thread panicked while holding the run cache".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mean is taken point by point in the runs' order, and a point that one run
    /// lacks (NaN) is missing from the mean.
    #[test]
    fn the_ensemble_mean_is_point_by_point() {
        let series = |a: f64, b: f64| Series {
            grid: vec![0.0, 0.1],
            values: vec![vec![a, b], vec![2.0 * a, f64::NAN]],
        };
        let m = mean_series(&[&series(1.0, 3.0), &series(2.0, 5.0), &series(6.0, 1.0)]);
        assert_eq!(m.grid, vec![0.0, 0.1]);
        assert_eq!(m.values[0], vec![3.0, 3.0]);
        assert_eq!(m.values[1][0], 6.0);
        assert!(m.values[1][1].is_nan());
    }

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
