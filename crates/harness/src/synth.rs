//! Running scenarios, and synthetic recordings (`carve synth`): a truth scenario run N
//! times with trial-to-trial scatter, seen through a sensor model.

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use serde_json::json;

use carve_ride::{orientation_from_angles, RigidBody, RunResult};
use carve_scenario::{Prepared, Scatter, Scenario, Sensor};

use crate::error::HarnessError;
use crate::recording::{
    write_set, CameraFrame, ImuSample, Kind, Metadata, Mounting, Provenance, TrialEntry, FORMAT,
};
use crate::stats::Rng;

/// Runs a prepared scenario to the end (no progress output).
pub fn run_prepared(prepared: &mut Prepared) -> Result<RunResult, HarnessError> {
    prepared.run_quiet().map_err(|source| HarnessError::Run {
        path: prepared.scenario_path.clone(),
        source,
    })
}

/// What one trial drew.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Draw {
    /// Start offset of the board centre along X, m.
    pub dx_m: f64,
    /// Start offset along Y, m.
    pub dy_m: f64,
    /// Heading offset, degrees.
    pub dheading_deg: f64,
    /// Ballast angle, degrees (centre of gravity rotated about the board X axis).
    pub ballast_deg: f64,
    /// Orientation bias of the sensor, small rotation vector in the sensor frame, rad.
    pub angle_bias_rad: DVec3,
    /// Gyro bias, rad/s.
    pub gyro_bias: DVec3,
    /// Accelerometer bias, m/s².
    pub accel_bias: DVec3,
    /// The seed of the bed this trial rode, when the truth poured one per trial
    /// (`scatter.bed_per_trial`); `None`: the scenario's own bed. Not drawn: trial k takes
    /// the scenario's pour seed + k − 1.
    pub bed_seed: Option<u64>,
}

fn gauss3(rng: &mut Rng, sd: f64) -> DVec3 {
    DVec3::new(rng.gauss(sd), rng.gauss(sd), rng.gauss(sd))
}

impl Draw {
    /// Draws one trial's scatter and biases, in a fixed order.
    pub fn new(rng: &mut Rng, scatter: &Scatter, sensor: &Sensor) -> Self {
        Self {
            dx_m: rng.gauss(scatter.position_m),
            dy_m: rng.gauss(scatter.position_m),
            dheading_deg: rng.gauss(scatter.heading_deg),
            ballast_deg: rng.gauss(scatter.ballast_angle_deg),
            angle_bias_rad: gauss3(rng, sensor.imu_angle_bias_deg.to_radians()),
            gyro_bias: gauss3(rng, sensor.gyro_bias_rad_s),
            accel_bias: gauss3(rng, sensor.accel_bias_m_s2),
            bed_seed: None,
        }
    }

    /// Puts the trial's bed into `scenario`: its pour seed becomes the draw's
    /// `bed_seed`. A draw without one, or a scenario without a poured bed (the spring
    /// model, a DEM monolayer), is left as it is: such a snow has no pour to change.
    pub fn pour_into(&self, scenario: &mut Scenario) {
        if let Some(seed) = self.bed_seed {
            scenario.set_bed_seed(seed);
        }
    }

    /// A draw as `carve synth` writes it into a set's metadata (`synthetic.draws[i]`);
    /// the error names the missing or malformed key.
    pub fn from_json(v: &serde_json::Value) -> Result<Self, String> {
        let num = |k: &str| {
            v.get(k)
                .and_then(serde_json::Value::as_f64)
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("key `{k}` missing or not a finite number"))
        };
        let vec3 = |k: &str, scale: f64| -> Result<DVec3, String> {
            let a = v
                .get(k)
                .and_then(serde_json::Value::as_array)
                .filter(|a| a.len() == 3)
                .ok_or_else(|| format!("key `{k}` missing or not three numbers"))?;
            let mut out = [0.0; 3];
            for (o, x) in out.iter_mut().zip(a) {
                *o = x
                    .as_f64()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| format!("key `{k}`: `{x}` is not a finite number"))?
                    * scale;
            }
            Ok(DVec3::from_array(out))
        };
        Ok(Self {
            dx_m: num("start_dx_m")?,
            dy_m: num("start_dy_m")?,
            dheading_deg: num("heading_offset_deg")?,
            ballast_deg: num("ballast_angle_deg")?,
            angle_bias_rad: vec3("imu_angle_bias_deg", std::f64::consts::PI / 180.0)?,
            gyro_bias: vec3("gyro_bias_rad_s", 1.0)?,
            accel_bias: vec3("accel_bias_m_s2", 1.0)?,
            bed_seed: match v.get("bed_seed") {
                None => None,
                Some(s) => Some(s.as_u64().ok_or_else(|| {
                    format!("key `bed_seed`: `{s}` is not a whole number from 0 to 2^64 − 1")
                })?),
            },
        })
    }

    /// The draw as written into a set's metadata (`synthetic.draws[i]`).
    pub fn to_json(self) -> serde_json::Value {
        let mut v = json!({
            "start_dx_m": self.dx_m,
            "start_dy_m": self.dy_m,
            "heading_offset_deg": self.dheading_deg,
            "ballast_angle_deg": self.ballast_deg,
            "imu_angle_bias_deg": (self.angle_bias_rad * 180.0 / std::f64::consts::PI).to_array(),
            "gyro_bias_rad_s": self.gyro_bias.to_array(),
            "accel_bias_m_s2": self.accel_bias.to_array(),
        });
        // Only sets made with a bed per trial carry the key: earlier sets keep their bytes.
        if let (Some(seed), Some(map)) = (self.bed_seed, v.as_object_mut()) {
            map.insert("bed_seed".into(), seed.into());
        }
        v
    }
}

/// Applies a trial's scatter to a prepared run: start position and heading, and the
/// centre of gravity rotated by the ballast angle about the board's X axis.
pub fn apply_draw(prepared: &mut Prepared, d: &Draw) -> Result<(), HarnessError> {
    let st = &prepared.scenario.start;
    prepared.start.pose.origin += DVec3::new(d.dx_m, d.dy_m, 0.0);
    prepared.start.pose.orientation =
        orientation_from_angles((st.heading_deg + d.dheading_deg).to_radians(), 0.0, 0.0);
    let b = &prepared.body;
    let cog = DQuat::from_rotation_x(d.ballast_deg.to_radians()) * b.cog;
    prepared.body = RigidBody::new(b.mass, cog, b.inertia).map_err(|e| {
        HarnessError::Invalid(format!(
            "{}: ballast angle {} deg: {e}",
            prepared.scenario_path.display(),
            d.ballast_deg
        ))
    })?;
    Ok(())
}

/// The sensor's view of one run: camera frames of the marker and sensor samples
/// (sensor mounted at the board centre with the board's axes). The camera frame stamped
/// t shows the board at t − `sensor.camera_time_offset_s`, clamped to the run's start
/// and end; the motion sensor's samples are at their own stamps.
pub fn observe(
    result: &RunResult,
    sensor: &Sensor,
    d: &Draw,
    gravity: DVec3,
    rng: &mut Rng,
) -> (Vec<CameraFrame>, Vec<ImuSample>) {
    let s = &result.samples;
    let ts: Vec<f64> = s.iter().map(|s| s.t).collect();
    let ps: Vec<DVec3> = s.iter().map(|s| s.state.origin).collect();
    let vs: Vec<DVec3> = s.iter().map(|s| s.centre_velocity).collect();
    let ws: Vec<DVec3> = s.iter().map(|s| s.state.angular_velocity).collect();
    let qs: Vec<DQuat> = s.iter().map(|s| s.state.orientation).collect();
    let t_end = result.t_end.min(ts.last().copied().unwrap_or(0.0));
    let q_at = |t: f64| {
        let i = ts
            .partition_point(|&x| x <= t)
            .clamp(1, ts.len().max(2) - 1);
        let (t0, t1) = (ts[i - 1], ts[i]);
        let f = if t1 > t0 {
            ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (a, mut b) = (qs[i - 1], qs[i]);
        if a.dot(b) < 0.0 {
            b = -b;
        }
        (a * (1.0 - f) + b * f).normalize()
    };
    let offset = DVec3::from_array(sensor.marker_offset_m);
    let mut camera = Vec::new();
    if ts.len() >= 2 {
        let dt = 1.0 / sensor.camera_rate_hz;
        let mut k = 0u64;
        loop {
            let t = k as f64 * dt;
            if t > t_end + 1e-12 {
                break;
            }
            // The camera's clock runs ahead of the board's by the offset.
            let seen = (t - sensor.camera_time_offset_s).clamp(0.0, t_end);
            let p = crate::track::interp(&ts, &ps, seen).unwrap_or(DVec3::ZERO);
            let marker = p + q_at(seen) * offset + gauss3(rng, sensor.camera_noise_m);
            camera.push(CameraFrame { t, marker, line: 0 });
            k += 1;
        }
    }
    let mut imu = Vec::new();
    if ts.len() >= 2 {
        let dt = 1.0 / sensor.imu_rate_hz;
        let bias = DQuat::from_scaled_axis(d.angle_bias_rad);
        let mut k = 0u64;
        loop {
            let t = k as f64 * dt;
            if t > t_end + 1e-12 {
                break;
            }
            let q = q_at(t);
            let noise =
                DQuat::from_scaled_axis(gauss3(rng, sensor.imu_angle_noise_deg.to_radians()));
            let orientation = (q * bias * noise).normalize();
            let w = crate::track::interp(&ts, &ws, t).unwrap_or(DVec3::ZERO);
            let gyro = q.inverse() * w + d.gyro_bias + gauss3(rng, sensor.gyro_noise_rad_s);
            // Acceleration of the centre by a central difference of its velocity.
            let h = 2e-3;
            let a = match (
                crate::track::interp(&ts, &vs, (t - h).max(0.0)),
                crate::track::interp(&ts, &vs, (t + h).min(t_end)),
            ) {
                (Some(v0), Some(v1)) => {
                    let span = (t + h).min(t_end) - (t - h).max(0.0);
                    if span > 0.0 {
                        (v1 - v0) / span
                    } else {
                        DVec3::ZERO
                    }
                }
                _ => DVec3::ZERO,
            };
            let accel =
                q.inverse() * (a - gravity) + d.accel_bias + gauss3(rng, sensor.accel_noise_m_s2);
            imu.push(ImuSample {
                t,
                orientation,
                gyro: Some(gyro),
                accel: Some(accel),
            });
            k += 1;
        }
    }
    (camera, imu)
}

/// What the rig saw of one run: camera frames and sensor samples.
pub type Seen = (Vec<CameraFrame>, Vec<ImuSample>);

/// One trial as `carve synth` makes it: draws the trial's scatter and biases from
/// `rng`, runs `scenario` from the drawn start with the drawn ballast (on the bed of
/// seed `bed_seed` when given, else the scenario's), and observes the run through
/// `sensor` (noise from the same stream, after the draws; the accelerometer with the
/// scenario's own gravity). Returns the draw, the run and what the rig saw (camera
/// frames, sensor samples).
pub fn simulate_trial(
    scenario: &Path,
    scatter: &Scatter,
    sensor: &Sensor,
    bed_seed: Option<u64>,
    rng: &mut Rng,
) -> Result<(Draw, RunResult, Seen), HarnessError> {
    let mut d = Draw::new(rng, scatter, sensor);
    d.bed_seed = bed_seed;
    let (result, seen) = simulate_draw(scenario, &d, sensor, rng)?;
    Ok((d, result, seen))
}

/// Runs `scenario` with the given draw `d` and observes it through `sensor` (noise
/// from `rng`): [`simulate_trial`] without the drawing.
pub fn simulate_draw(
    scenario: &Path,
    d: &Draw,
    sensor: &Sensor,
    rng: &mut Rng,
) -> Result<(RunResult, Seen), HarnessError> {
    let mut prepared = prepare_for_draw(scenario, Some(d))?;
    let result = run_prepared(&mut prepared)?;
    let seen = observe(&result, sensor, d, prepared.config.gravity, rng);
    Ok((result, seen))
}

/// Prepares the scenario file `path` for a run with draw `d`: on the draw's bed
/// ([`Draw::pour_into`]), from its start and with its ballast ([`apply_draw`]); without
/// a draw, the scenario as it is.
pub fn prepare_for_draw(path: &Path, d: Option<&Draw>) -> Result<Prepared, HarnessError> {
    prepare_with_draw(carve_scenario::load(path)?, path, d)
}

/// [`prepare_for_draw`] of a scenario already loaded (and perhaps changed) from the file
/// `path`, which board paths and error lines are taken from.
pub fn prepare_with_draw(
    mut scenario: Scenario,
    path: &Path,
    d: Option<&Draw>,
) -> Result<Prepared, HarnessError> {
    if let Some(d) = d {
        d.pour_into(&mut scenario);
    }
    let mut prepared = scenario.prepare(path)?;
    if let Some(d) = d {
        apply_draw(&mut prepared, d)?;
    }
    Ok(prepared)
}

/// A synthesised set, as written.
#[derive(Debug, Clone)]
pub struct SynthSummary {
    /// The metadata written.
    pub meta: Metadata,
    /// Per trial: where its board centre was at the end, slope frame, m.
    pub end_positions: Vec<DVec3>,
}

/// Runs the truth scenario `truth` `trials` times with its scatter, observes each run
/// through its sensor model, and writes the set (marked synthetic) into `out`, which
/// must exist. Deterministic from `seed`.
pub fn synthesise(
    truth: &Path,
    trials: usize,
    seed: u64,
    out: &Path,
) -> Result<SynthSummary, HarnessError> {
    synthesise_with(truth, trials, seed, out, &mut |_| {})
}

/// [`synthesise`], telling `progress` a line as each trial ends (its number, wall time,
/// bed and end position): a DEM trial takes a minute or more.
pub fn synthesise_with(
    truth: &Path,
    trials: usize,
    seed: u64,
    out: &Path,
    progress: &mut dyn FnMut(&str),
) -> Result<SynthSummary, HarnessError> {
    if trials == 0 {
        return Err(HarnessError::Invalid("--trials must be at least 1".into()));
    }
    let first = carve_scenario::prepare_file(truth)?;
    let sensor = first
        .scenario
        .sensor
        .clone()
        .ok_or_else(|| HarnessError::NotTruth(truth.to_path_buf()))?;
    let scatter = first.scenario.scatter.clone().unwrap_or_default();
    // Validation refuses `bed_per_trial` on a scenario without a pour seed.
    let first_bed = first.scenario.bed_seed().filter(|_| scatter.bed_per_trial);
    let slope_angle = first.scenario.slope.angle_deg;
    let board = first.board.name.clone();
    let model = first.snow.name().to_string();
    drop(first);
    let mut rng = Rng::new(seed);
    let mut data = Vec::with_capacity(trials);
    let mut draws = Vec::with_capacity(trials);
    let mut entries = Vec::with_capacity(trials);
    let mut end_positions = Vec::with_capacity(trials);
    for k in 0..trials {
        let bed = first_bed.map(|s| s.wrapping_add(k as u64));
        let started = std::time::Instant::now();
        let (d, result, seen) = simulate_trial(truth, &scatter, &sensor, bed, &mut rng)?;
        let end = result
            .samples
            .last()
            .map_or(DVec3::ZERO, |s| s.state.origin);
        let on_bed = bed.map_or(String::new(), |s| format!(" on the bed of seed {s}"));
        progress(&format!(
            "trial {}/{trials}{on_bed}: {:.1} s, ends at ({:.3} m, {:.1} mm)",
            k + 1,
            started.elapsed().as_secs_f64(),
            end.x,
            end.y * 1e3
        ));
        end_positions.push(end);
        data.push(seen);
        draws.push(d.to_json());
        entries.push(TrialEntry {
            id: format!("{}", k + 1),
            file: PathBuf::from(format!("trial-{}.csv", k + 1)),
        });
    }
    let meta = Metadata {
        format: FORMAT.to_string(),
        kind: Kind::Synthetic,
        board: board.clone(),
        description: format!(
            "SYNTHETIC, not measured: {trials} trials of board {board} made by `carve synth` \
             from the truth scenario {} ({model} snow model), seed {seed}. A comparison \
             against a set made from a model favours that model.",
            truth.display()
        ),
        trials: entries,
        marker_offset_m: sensor.marker_offset_m,
        sensor_mounting: Mounting::default(),
        camera_rate_hz: sensor.camera_rate_hz,
        imu_rate_hz: sensor.imu_rate_hz,
        max_gap_s: None,
        slope_angle_deg: Some(slope_angle),
        synthetic: Some(Provenance {
            tool: format!("carve synth {}", env!("CARGO_PKG_VERSION")),
            truth_scenario: truth.display().to_string(),
            model,
            seed,
            sensor: serde_json::to_value(&sensor).unwrap_or_default(),
            scatter: serde_json::to_value(&scatter).unwrap_or_default(),
            draws,
        }),
    };
    write_set(out, &meta, &data, true)?;
    Ok(SynthSummary {
        meta,
        end_positions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn a_draw() -> Draw {
        Draw::new(&mut Rng::new(5), &Scatter::default(), &Sensor::default())
    }

    /// The draw read back from its JSON: equal to `d`, the angle bias to the round-off
    /// of its conversion to degrees and back.
    fn assert_reads_back(v: &serde_json::Value, d: Draw) {
        let back = Draw::from_json(v).unwrap();
        assert!(
            back.angle_bias_rad.abs_diff_eq(d.angle_bias_rad, 1e-18),
            "{back:?}"
        );
        assert_eq!(
            Draw {
                angle_bias_rad: d.angle_bias_rad,
                ..back
            },
            d
        );
    }

    #[test]
    fn a_draw_without_a_bed_of_its_own_writes_no_bed_key() {
        // Sets made before beds were poured per trial must keep their bytes and read back.
        let d = a_draw();
        assert_eq!(d.bed_seed, None);
        let v = d.to_json();
        assert!(v.get("bed_seed").is_none(), "{v}");
        assert_reads_back(&v, d);
    }

    #[test]
    fn a_trials_bed_seed_reads_back_and_a_bad_one_is_named() {
        let mut d = a_draw();
        d.bed_seed = Some(7);
        let mut v = d.to_json();
        assert_eq!(v["bed_seed"], 7);
        assert_reads_back(&v, d);
        v["bed_seed"] = serde_json::json!(-1.5);
        let e = Draw::from_json(&v).unwrap_err();
        assert!(e.contains("bed_seed") && e.contains("-1.5"), "{e}");
    }

    #[test]
    fn a_bed_seed_changes_a_poured_bed_and_nothing_else() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let dem = carve_scenario::load(&root.join("scenarios/paper/r600-dem-quick.ron")).unwrap();
        let seed = dem.bed_seed().expect("the shipped quick bed is poured");
        let mut d = a_draw();
        d.bed_seed = Some(seed + 3);
        let mut moved = dem.clone();
        d.pour_into(&mut moved);
        assert_eq!(moved.bed_seed(), Some(seed + 3));
        moved.set_bed_seed(seed);
        assert_eq!(moved, dem, "only the pour seed changed");
        // The spring snow has no pour: the draw leaves it as it is.
        let spring = carve_scenario::load(&root.join("scenarios/paper/r600-spring.ron")).unwrap();
        let mut same = spring.clone();
        d.pour_into(&mut same);
        assert_eq!(same, spring);
        assert_eq!(spring.bed_seed(), None);
    }
}
