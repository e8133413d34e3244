//! Like with like (`docs/recordings.md`, "The check: like with like"): a model is run
//! as an ensemble, once with each trial's own draws when a synthetic set documents
//! them, else with seeded draws of the trial-to-trial scatter `carve synth` draws
//! (start offsets, heading, ballast angle, sensor biases); each run is observed through
//! the same noisy rig and read back exactly as the recorded trials are. The ensemble's
//! mean trajectory (aligned at release) and its mean posture maxima are compared with
//! the trials' by two-sample Student intervals, so that the scatter of both means and
//! the upward bias of a noisy maximum are on both sides of the comparison.

use std::path::Path;

use serde::Serialize;

use carve_scenario::{Scatter, Sensor};

use crate::error::HarnessError;
use crate::metrics::MARK_TIME_S;
use crate::recording::{Mounting, RecordingSet, TrialData};
use crate::runcache::Runs;
use crate::stats::{mean, sample_sd, t_quantile, Rng};
use crate::synth::{observe, Draw};
use crate::track::{trial_track, Track, TrackOptions};

/// The number of measures the check's family-wise level is shared among (Bonferroni):
/// X and Y of the mean trajectory, the mean maximum |edge| and the mean maximum
/// |attack|.
pub const MEASURES: usize = 4;

/// How the ensemble is drawn and judged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EnsembleOptions {
    /// Seeded runs per model when the set does not document its draws (a measured
    /// set), or when `recorded_draws` is off. Default 8; 0 switches the check off.
    pub runs: usize,
    /// When a synthetic set documents each trial's draws (`synthetic.draws`), run the
    /// model once with each of them (the trials' own scatter, fresh sensor noise)
    /// instead of seeded draws. Default true.
    pub recorded_draws: bool,
    /// Seed of the ensemble's draws and noise (one SplitMix64/Box–Muller stream, as
    /// `carve synth`'s). Default 0x5eed_e25e. When a synthetic set was made with the
    /// same seed the next one is taken, so the ensemble never repeats the set's draws.
    pub seed: u64,
    /// Family-wise confidence level of the check, shared equally by the
    /// [`MEASURES`] measures (each is tested at 1 − (1 − level)/4). Default 0.95.
    pub level: f64,
    /// Smallest fraction of the common times at which the mean trajectory must agree
    /// (X and Y both inside their two-sample intervals). Default 0.9.
    pub min_fraction: f64,
}

impl Default for EnsembleOptions {
    fn default() -> Self {
        Self {
            runs: 8,
            recorded_draws: true,
            seed: 0x5eed_e25e,
            level: 0.95,
            min_fraction: 0.9,
        }
    }
}

/// Where the ensemble's rig and scatter come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RigSource {
    /// The synthetic set's provenance (`metadata.json` `synthetic.sensor`,
    /// `synthetic.scatter`): the rig and scatter the set was made with.
    Provenance,
    /// A measured set: the defaults of a truth scenario's `sensor` and `scatter`
    /// sections (`docs/recordings.md`), this project's assumptions.
    Assumed,
}

/// Which draws the ensemble's runs take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DrawSource {
    /// The set's own, one run per trial (`metadata.json` `synthetic.draws`).
    Recorded,
    /// Drawn from the rig's scatter with the ensemble's seed.
    Seeded,
}

/// The rig and the scatter an ensemble is drawn with.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    /// The sensor model. Frame rates and the marker offset are always the set's
    /// (`metadata.json`); the camera clock offset is 0 (a clock offset is a flaw of a
    /// recording to find, not part of the scatter).
    pub sensor: Sensor,
    /// The trial-to-trial scatter.
    pub scatter: Scatter,
    /// Where they came from.
    pub source: RigSource,
    /// The set's own draws, one per trial, when it documents them.
    pub recorded: Option<Vec<Draw>>,
}

/// The rig of `set`: its provenance's sensor and scatter when it is synthetic, the
/// truth-scenario defaults otherwise; rates and marker offset from its metadata.
pub fn rig_for(set: &RecordingSet) -> Result<Rig, HarnessError> {
    let meta_path = set.dir.join(crate::recording::METADATA_FILE);
    let (mut sensor, scatter, source, recorded) = match &set.meta.synthetic {
        Some(p) => {
            let sensor: Sensor = serde_json::from_value(p.sensor.clone()).map_err(|e| {
                HarnessError::Invalid(format!(
                    "{}: field `synthetic.sensor`: {e}",
                    meta_path.display()
                ))
            })?;
            let scatter: Scatter = serde_json::from_value(p.scatter.clone()).map_err(|e| {
                HarnessError::Invalid(format!(
                    "{}: field `synthetic.scatter`: {e}",
                    meta_path.display()
                ))
            })?;
            let recorded = p
                .draws
                .iter()
                .enumerate()
                .map(|(i, d)| {
                    Draw::from_json(d).map_err(|e| {
                        HarnessError::Invalid(format!(
                            "{}: field `synthetic.draws[{i}]`: {e}",
                            meta_path.display()
                        ))
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
            let recorded = (recorded.len() == set.trials.len()).then_some(recorded);
            (sensor, scatter, RigSource::Provenance, recorded)
        }
        None => (
            Sensor::default(),
            Scatter::default(),
            RigSource::Assumed,
            None,
        ),
    };
    sensor.camera_rate_hz = set.meta.camera_rate_hz;
    sensor.imu_rate_hz = set.meta.imu_rate_hz;
    sensor.marker_offset_m = set.meta.marker_offset_m;
    sensor.camera_time_offset_s = 0.0;
    Ok(Rig {
        sensor,
        scatter,
        source,
        recorded,
    })
}

/// The seed the ensemble of `set` actually uses: `opts.seed`, or the next one when the
/// set is synthetic and was made with that seed.
pub fn ensemble_seed(set: &RecordingSet, opts: &EnsembleOptions) -> u64 {
    match &set.meta.synthetic {
        Some(p) if p.seed == opts.seed => opts.seed.wrapping_add(1),
        _ => opts.seed,
    }
}

/// Which draws an ensemble of `set` takes under `opts`.
pub fn draw_source(rig: &Rig, opts: &EnsembleOptions) -> DrawSource {
    if opts.recorded_draws && rig.recorded.is_some() {
        DrawSource::Recorded
    } else {
        DrawSource::Seeded
    }
}

/// Runs `scenario` once per recorded draw, or `opts.runs` times with seeded draws of
/// the rig's scatter ([`draw_source`]), and reads each run back through the rig exactly
/// as a recorded trial (`trial_track`). Refuses a scenario of another board than the
/// set's.
pub fn run_ensemble(
    set: &RecordingSet,
    scenario: &Path,
    rig: &Rig,
    opts: &EnsembleOptions,
    track: &TrackOptions,
) -> Result<Vec<Track>, HarnessError> {
    Ok(run_ensemble_with(set, scenario, rig, opts, track, &Runs::new(None))?.0)
}

/// [`run_ensemble`] with each run simulated or taken from `runs`' cache (keyed by the
/// scenario and the run's draw; the rig's noise is drawn anew from the same stream, so
/// the tracks are the same either way), and the sum of the runs' wall times when they
/// were simulated, s. The board is checked on the first run.
pub fn run_ensemble_with(
    set: &RecordingSet,
    scenario: &Path,
    rig: &Rig,
    opts: &EnsembleOptions,
    track: &TrackOptions,
    runs: &Runs,
) -> Result<(Vec<Track>, f64), HarnessError> {
    // The simulated sensor sits on the board's axes: read it with an identity mounting.
    let mut meta = set.meta.clone();
    meta.sensor_mounting = Mounting::default();
    let mut rng = Rng::new(ensemble_seed(set, opts));
    let recorded = match draw_source(rig, opts) {
        DrawSource::Recorded => rig.recorded.as_deref(),
        DrawSource::Seeded => None,
    };
    let n = recorded.map_or(opts.runs, <[Draw]>::len);
    let mut wall_s = 0.0;
    let mut tracks = Vec::with_capacity(n);
    for k in 0..n {
        // The order of the stream is carve synth's: the draw, then the rig's noise.
        let d = match recorded {
            Some(d) => d[k],
            None => Draw::new(&mut rng, &rig.scatter, &rig.sensor),
        };
        let f = runs.run(scenario, Some(&d))?;
        if f.board != set.meta.board {
            return Err(HarnessError::BoardMismatch {
                set: set.dir.clone(),
                recorded: set.meta.board.clone(),
                scenario: scenario.to_path_buf(),
                simulated: f.board,
            });
        }
        wall_s += f.wall_s;
        let (camera, imu) = observe(&f.result, &rig.sensor, &d, f.gravity, &mut rng);
        let trial = TrialData {
            id: format!("ensemble {}", k + 1),
            path: scenario.to_path_buf(),
            camera,
            imu,
        };
        tracks.push(trial_track(&trial, &meta, track));
    }
    Ok((tracks, wall_s))
}

/// Two samples' means compared: the ensemble's minus the trials', with the two-sample
/// Student interval of that difference (pooled variance, [`two_sample`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Difference {
    /// The trials' mean (unit of the measure: m or degrees).
    pub trials_mean: f64,
    /// The trials' sample standard deviation.
    pub trials_sd: f64,
    /// The ensemble's mean.
    pub ensemble_mean: f64,
    /// The ensemble's sample standard deviation.
    pub ensemble_sd: f64,
    /// Ensemble mean − trials' mean.
    pub diff: f64,
    /// Half-width of the difference's interval at the measure's level.
    pub half_width: f64,
    /// |diff| ≤ half-width.
    pub inside: bool,
}

/// The two-sample Student interval of mean(`ensemble`) − mean(`trials`) at two-sided
/// `level`, with the pooled variance s² = ((n_a − 1) s_a² + (n_b − 1) s_b²)/(n_a + n_b − 2)
/// and n_a + n_b − 2 degrees of freedom. Pooled, not Welch: under the hypothesis tested
/// (this model, with this scatter, made the recordings) both samples share one
/// variance, and the ensemble's larger sample estimates it better than five trials do
/// (a set whose five draws happen to cluster has a small sample s.d., which would make
/// a Welch interval too narrow). `None` with fewer than two finite values on either
/// side.
pub fn two_sample(trials: &[f64], ensemble: &[f64], level: f64) -> Option<Difference> {
    let na = trials.iter().filter(|x| x.is_finite()).count() as f64;
    let nb = ensemble.iter().filter(|x| x.is_finite()).count() as f64;
    let (ma, sa) = (mean(trials)?, sample_sd(trials)?);
    let (mb, sb) = (mean(ensemble)?, sample_sd(ensemble)?);
    let dof = na + nb - 2.0;
    let pooled = (((na - 1.0) * sa * sa + (nb - 1.0) * sb * sb) / dof).sqrt();
    let se = pooled * (1.0 / na + 1.0 / nb).sqrt();
    let diff = mb - ma;
    let half_width = if se > 0.0 {
        t_quantile(0.5 + level / 2.0, dof)? * se
    } else {
        0.0
    };
    Some(Difference {
        trials_mean: ma,
        trials_sd: sa,
        ensemble_mean: mb,
        ensemble_sd: sb,
        diff,
        half_width,
        inside: diff.abs() <= half_width,
    })
}

/// The ensemble check of one model against one set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnsembleCheck {
    /// Runs in the ensemble.
    pub runs: usize,
    /// Whose draws they took.
    pub draws: DrawSource,
    /// The seed used.
    pub seed: u64,
    /// Where the rig and scatter came from.
    pub rig: RigSource,
    /// Two-sided level of each measure's interval, 1 − (1 − family level)/4.
    pub level_per_measure: f64,
    /// Common times compared (the trials' common times within every run), spaced by
    /// the band step.
    pub points: usize,
    /// Fraction of them with the mean X inside its interval.
    pub fraction_x: f64,
    /// Fraction with the mean Y inside its interval.
    pub fraction_y: f64,
    /// Fraction with both inside.
    pub fraction_xy: f64,
    /// The required fraction.
    pub min_fraction: f64,
    /// The common times at which the mean trajectory is outside (X or Y), s.
    pub outside_s: Vec<f64>,
    /// Board-centre X at 0.8 s from its release position (m), if every track reaches
    /// it.
    pub x_at_0_8: Option<Difference>,
    /// Board-centre Y at 0.8 s from its release position (m).
    pub y_at_0_8: Option<Difference>,
    /// Mean maximum |edge angle|, degrees.
    pub max_edge: Option<Difference>,
    /// Mean maximum |attack angle|, degrees.
    pub max_attack: Option<Difference>,
    /// The model agrees with the recordings on every measure.
    pub passes: bool,
    /// Why not, one line per failed measure (empty when it passes).
    pub failures: Vec<String>,
    /// Wall-clock seconds of the ensemble's runs.
    pub wall_s: f64,
}

/// Span at the start over which a track's mean position is its release position, s.
pub const RELEASE_SPAN_S: f64 = 0.03;

/// `t` with its mean position over the first [`RELEASE_SPAN_S`] (the board rests there)
/// subtracted: the release-position scatter is an offset no model explains, and five
/// trials' mean of it moves the whole band by its luck.
pub fn aligned(t: &Track) -> Track {
    let t0 = t.t.first().copied().unwrap_or(0.0);
    let first: Vec<glam::DVec3> =
        t.t.iter()
            .zip(&t.centre)
            .take_while(|(s, _)| **s <= t0 + RELEASE_SPAN_S + 1e-9)
            .map(|(_, p)| *p)
            .collect();
    let origin = first.iter().copied().sum::<glam::DVec3>() / first.len().max(1) as f64;
    Track {
        centre: t.centre.iter().map(|p| *p - origin).collect(),
        ..t.clone()
    }
}

/// Compares the ensemble's tracks with the trials' at the times `0, step, 2 step, …`
/// that every track covers (each aligned at release, [`aligned`]), and their maxima.
pub fn check(
    trials: &[Track],
    ensemble: &[Track],
    step_s: f64,
    opts: &EnsembleOptions,
    rig: RigSource,
    draws: DrawSource,
    seed: u64,
) -> Result<EnsembleCheck, HarnessError> {
    if trials.len() < 2 || ensemble.len() < 2 {
        return Err(HarnessError::Invalid(format!(
            "the ensemble check needs at least two trials and two runs, got {} and {}",
            trials.len(),
            ensemble.len()
        )));
    }
    if !(opts.level > 0.0 && opts.level < 1.0) {
        return Err(HarnessError::Invalid(format!(
            "ensemble level must lie in (0, 1), got {}",
            opts.level
        )));
    }
    let level = 1.0 - (1.0 - opts.level) / MEASURES as f64;
    let trials: Vec<Track> = trials.iter().map(aligned).collect();
    let ensemble: Vec<Track> = ensemble.iter().map(aligned).collect();
    let (trials, ensemble) = (trials.as_slice(), ensemble.as_slice());
    let all: Vec<&Track> = trials.iter().chain(ensemble).collect();
    let start = all
        .iter()
        .map(|t| t.t.first().copied().unwrap_or(f64::INFINITY))
        .fold(0.0, f64::max);
    let end = all.iter().map(|t| t.end()).fold(f64::INFINITY, f64::min);
    let at = |tracks: &[Track], t: f64, pick: fn(glam::DVec3) -> f64| -> Option<Vec<f64>> {
        tracks
            .iter()
            .map(|tr| tr.position_at(t).map(pick))
            .collect()
    };
    let diff_at = |t: f64, pick: fn(glam::DVec3) -> f64| -> Option<Difference> {
        two_sample(&at(trials, t, pick)?, &at(ensemble, t, pick)?, level)
    };
    let (mut n, mut in_x, mut in_y, mut in_xy) = (0usize, 0usize, 0usize, 0usize);
    let mut outside = Vec::new();
    let k0 = (start / step_s - 1e-9).ceil().max(0.0) as usize;
    let k1 = (end / step_s + 1e-9).floor().max(0.0) as usize;
    for k in k0..=k1 {
        let t = k as f64 * step_s;
        let (Some(dx), Some(dy)) = (diff_at(t, |p| p.x), diff_at(t, |p| p.y)) else {
            continue;
        };
        n += 1;
        if !(dx.inside && dy.inside) {
            outside.push(t);
        }
        in_x += usize::from(dx.inside);
        in_y += usize::from(dy.inside);
        in_xy += usize::from(dx.inside && dy.inside);
    }
    if n == 0 {
        return Err(HarnessError::Invalid(
            "the ensemble and the trials share no common time".into(),
        ));
    }
    let nf = n as f64;
    let maxima = |tracks: &[Track], edge: bool| -> Vec<f64> {
        tracks
            .iter()
            .map(|t| {
                if edge {
                    t.max_abs_edge_deg
                } else {
                    t.max_abs_attack_deg.unwrap_or(f64::NAN)
                }
            })
            .collect()
    };
    let max_edge = two_sample(&maxima(trials, true), &maxima(ensemble, true), level);
    let max_attack = two_sample(&maxima(trials, false), &maxima(ensemble, false), level);
    let fraction_xy = in_xy as f64 / nf;
    let mut failures = Vec::new();
    if fraction_xy < opts.min_fraction {
        failures.push(format!(
            "mean trajectory inside its two-sample interval at {:.0} % of the times \
             (X {:.0} %, Y {:.0} %), fewer than the required {:.0} %",
            100.0 * fraction_xy,
            100.0 * in_x as f64 / nf,
            100.0 * in_y as f64 / nf,
            100.0 * opts.min_fraction
        ));
    }
    for (name, d) in [("max |edge|", max_edge), ("max |attack|", max_attack)] {
        if let Some(d) = d.filter(|d| !d.inside) {
            failures.push(format!(
                "{name}: ensemble {:.3}° against trials {:.3}°, difference {:+.3}° outside ±{:.3}°",
                d.ensemble_mean, d.trials_mean, d.diff, d.half_width
            ));
        }
    }
    Ok(EnsembleCheck {
        runs: ensemble.len(),
        draws,
        seed,
        rig,
        level_per_measure: level,
        points: n,
        fraction_x: in_x as f64 / nf,
        fraction_y: in_y as f64 / nf,
        fraction_xy,
        min_fraction: opts.min_fraction,
        outside_s: outside,
        x_at_0_8: diff_at(MARK_TIME_S, |p| p.x),
        y_at_0_8: diff_at(MARK_TIME_S, |p| p.y),
        max_edge,
        max_attack,
        passes: failures.is_empty(),
        failures,
        wall_s: 0.0,
    })
}

/// Draws the ensemble of `scenario` for `set` and checks it against `trials` (the
/// set's tracks): [`rig_for`], [`run_ensemble`], [`check`].
pub fn check_scenario(
    set: &RecordingSet,
    trials: &[Track],
    scenario: &Path,
    opts: &EnsembleOptions,
    track: &TrackOptions,
    step_s: f64,
) -> Result<EnsembleCheck, HarnessError> {
    check_scenario_with(set, trials, scenario, opts, track, step_s, &Runs::new(None))
}

/// [`check_scenario`] with the ensemble's runs simulated or taken from `runs`' cache;
/// the check's wall time is the sum of its runs' when they were simulated.
pub fn check_scenario_with(
    set: &RecordingSet,
    trials: &[Track],
    scenario: &Path,
    opts: &EnsembleOptions,
    track: &TrackOptions,
    step_s: f64,
    runs: &Runs,
) -> Result<EnsembleCheck, HarnessError> {
    let rig = rig_for(set)?;
    let (tracks, wall_s) = run_ensemble_with(set, scenario, &rig, opts, track, runs)?;
    let mut c = check(
        trials,
        &tracks,
        step_s,
        opts,
        rig.source,
        draw_source(&rig, opts),
        ensemble_seed(set, opts),
    )?;
    c.wall_s = wall_s;
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_sample_interval_matches_a_hand_computed_case() {
        // a: mean 3, var 2.5 (n 5); b: mean 5, var 14/3 (n 4). Pooled variance
        // (4 × 2.5 + 3 × 14/3)/7 = 24/7; se = √(24/7 × (1/5 + 1/4)) = 1.2421; t(0.975, 7)
        // = 2.364624 (tables): half-width 2.9371, so a difference of 2 is inside.
        let d = two_sample(&[1.0, 2.0, 3.0, 4.0, 5.0], &[3.0, 4.0, 5.0, 8.0], 0.95).unwrap();
        assert!((d.diff - 2.0).abs() < 1e-12);
        let se = (24.0f64 / 7.0 * 0.45).sqrt();
        assert!((d.half_width - 2.364624 * se).abs() < 1e-5, "{d:?}");
        assert!(d.inside);
        // Shifted by 3 more, it is not.
        let d = two_sample(&[1.0, 2.0, 3.0, 4.0, 5.0], &[6.0, 7.0, 8.0, 11.0], 0.95).unwrap();
        assert!(!d.inside && (d.diff - 5.0).abs() < 1e-12);
        assert!(two_sample(&[1.0], &[1.0, 2.0], 0.95).is_none());
    }
}
