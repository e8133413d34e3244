//! What to diagnose and how: the options of a diagnosis, with their defaults.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::catalogue::{self, Effect};
use crate::channels::{self, Channel, ObserveOptions};
use crate::error::DiagnoseError;

/// What to diagnose and how.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Options {
    /// The base scenario (what the user simulated).
    pub scenario: PathBuf,
    /// The recording set.
    pub recordings: PathBuf,
    /// The candidates to consider. Default: the whole catalogue ([`Effect::ALL`]), which
    /// on a spring scenario leaves out the DEM bed's own parameters
    /// ([`Effect::is_bed`]: the spring model has no particles). Named explicitly on a
    /// spring scenario, they are listed as not judged.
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
    /// A base scenario whose mean held-out loss exceeds this, and which leaves the band
    /// somewhere, departs from the recordings beyond their scatter (a loss of 1 is the
    /// scatter; 2 is a bias as large as it): with no candidate significant, the verdict
    /// is then "unexplained" rather than "none". Default 2.
    pub mismatch_loss: f64,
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
    /// Largest number of effects forward selection combines. Default 3.
    pub max_effects: usize,
    /// The folder of the run cache on disk (`crate::runcache`): finished forward runs
    /// are reused from it and new ones stored. Default `None` (no cache) in the
    /// library; `carve diagnose` uses `.carve/runs` unless `--no-run-cache` is given.
    pub run_cache: Option<PathBuf>,
    /// Runs averaged per setting: each model run is the mean of this many runs from
    /// seeded draws of the trials' release scatter, the same draws for every setting
    /// (`docs/diagnosis.md`, "Ensemble runs"); the sensitivities then step each
    /// parameter by its whole typical size. For a bed whose single runs are chaotic in
    /// its parameters (a poured DEM bed). Default 0: one nominal run per setting, as for
    /// a smooth model. At most [`Options::MAX_ENSEMBLE`].
    pub ensemble_runs: usize,
    /// Seed of the ensemble's draws (one SplitMix64/Box–Muller stream, as `carve
    /// synth`'s; the next seed when a synthetic set was made with this one). Default
    /// 0x5eed_e25e, `carve validate`'s ensemble seed.
    pub ensemble_seed: u64,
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
            mismatch_loss: 2.0,
            stlsq_threshold: 0.1,
            identifiability: 0.05,
            confound_correlation: 0.9,
            max_iterations: 6,
            pairs_from_top: 3,
            max_effects: 3,
            run_cache: None,
            ensemble_runs: 0,
            ensemble_seed: carve_harness::ensemble::EnsembleOptions::default().seed,
        }
    }

    /// Largest ensemble accepted: runs per setting.
    pub const MAX_ENSEMBLE: usize = 256;

    pub(crate) fn check(&self) -> Result<(), DiagnoseError> {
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
        if !(self.mismatch_loss.is_finite() && self.mismatch_loss >= 1.0) {
            return bad("mismatch_loss", self.mismatch_loss, "at least 1, finite");
        }
        if self.ensemble_runs == 1 || self.ensemble_runs > Self::MAX_ENSEMBLE {
            return bad(
                "ensemble_runs",
                self.ensemble_runs as f64,
                &format!(
                    "0 (one nominal run per setting) or 2 to {} runs per setting",
                    Self::MAX_ENSEMBLE
                ),
            );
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
