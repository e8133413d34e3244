//! The channels a diagnosis compares, sampled on one time grid, made the same way from a
//! recorded trial and from a simulated run (`docs/diagnosis.md`, "Channels").
//!
//! A run is turned into virtual camera frames and sensor samples and then goes through
//! the same pipeline as a trial (alignment, fitted velocity, smoothing), so that any
//! smoothing bias is shared and cancels in the residual.

use glam::{DQuat, DVec3};
use serde::Serialize;

use carve_harness::recording::{Metadata, TrialData};
use carve_harness::track::{fitted_velocity, interp, orientation_at};
use carve_ride::{Posture, RunResult};

/// One compared quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Channel {
    /// Board centre down the fall line, from its position at release, m (camera).
    X,
    /// Board centre across the slope, from its position at release, m (camera).
    Y,
    /// Board centre out of the snow, m (camera): its sinkage.
    Z,
    /// Speed of the board centre in the slope plane, m/s (camera, fitted velocity).
    Speed,
    /// Edge angle, degrees (sensor orientation).
    Edge,
    /// Attack angle, degrees (sensor orientation and camera velocity), where the board
    /// is faster than the attack threshold.
    Attack,
    /// Pitch, nose down positive, degrees (sensor orientation).
    Pitch,
    /// Specific force along the board's X axis, m/s² (accelerometer): the contact and
    /// air forces per unit mass, without gravity.
    AccX,
    /// Specific force along the board's Z axis, m/s² (accelerometer).
    AccZ,
}

/// Number of channels.
pub const N_CHANNELS: usize = 9;

impl Channel {
    /// Every channel, in report order.
    pub const ALL: [Channel; N_CHANNELS] = [
        Channel::X,
        Channel::Y,
        Channel::Z,
        Channel::Speed,
        Channel::Edge,
        Channel::Attack,
        Channel::Pitch,
        Channel::AccX,
        Channel::AccZ,
    ];

    /// Position in [`Channel::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The name in report.json.
    pub fn key(self) -> &'static str {
        match self {
            Channel::X => "x",
            Channel::Y => "y",
            Channel::Z => "z",
            Channel::Speed => "speed",
            Channel::Edge => "edge",
            Channel::Attack => "attack",
            Channel::Pitch => "pitch",
            Channel::AccX => "acc_x",
            Channel::AccZ => "acc_z",
        }
    }

    /// The name in words.
    pub fn label(self) -> &'static str {
        match self {
            Channel::X => "X",
            Channel::Y => "Y",
            Channel::Z => "sinkage Z",
            Channel::Speed => "speed",
            Channel::Edge => "edge angle",
            Channel::Attack => "attack angle",
            Channel::Pitch => "pitch",
            Channel::AccX => "specific force along the board",
            Channel::AccZ => "specific force normal to the board",
        }
    }

    /// SI unit of the values.
    pub fn unit(self) -> &'static str {
        match self {
            Channel::X | Channel::Y | Channel::Z => "m",
            Channel::Speed => "m/s",
            Channel::Edge | Channel::Attack | Channel::Pitch => "deg",
            Channel::AccX | Channel::AccZ => "m/s^2",
        }
    }

    /// Scale and unit for numbers in words and plots (millimetres for positions).
    pub fn display(self) -> (f64, &'static str) {
        match self {
            Channel::X | Channel::Y | Channel::Z => (1e3, "mm"),
            Channel::Speed => (1e3, "mm/s"),
            _ => (1.0, self.unit()),
        }
    }

    /// True for the channels that need the accelerometer columns.
    pub fn needs_accelerometer(self) -> bool {
        matches!(self, Channel::AccX | Channel::AccZ)
    }

    /// Default resolution floor of the trial-to-trial standard deviation, in the
    /// channel's unit: a residual smaller than this is never counted as a mismatch, even
    /// where the trials happen to agree closely (e.g. X and Y at release, which are
    /// aligned to zero). About the camera noise (0.3 mm) for positions, the sensor's
    /// orientation noise (0.02°) for angles, a few times the accelerometer's noise
    /// after smoothing.
    pub fn default_floor(self) -> f64 {
        match self {
            Channel::X | Channel::Y | Channel::Z => 3e-4,
            Channel::Speed => 3e-3,
            Channel::Edge | Channel::Pitch => 0.02,
            Channel::Attack => 0.05,
            Channel::AccX | Channel::AccZ => 0.02,
        }
    }
}

/// How trials and runs become channel series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ObserveOptions {
    /// Spacing of the common time grid, s. Default 0.01 (the camera's 100 Hz).
    pub grid_step_s: f64,
    /// X and Y are measured from the mean centre position over the first this many
    /// seconds (the board rests there before release), s. Default 0.03. This removes the
    /// release-position scatter, which no model explains.
    pub align_window_s: f64,
    /// Half-width of the straight-line fit giving the centre velocity, s. Default 0.05.
    pub velocity_half_window_s: f64,
    /// Half-width of the moving average of the accelerometer, s. Default 0.02.
    pub accel_half_window_s: f64,
    /// In-plane speed below which the attack angle is not evaluated, m/s. Default 0.3.
    pub attack_min_speed_m_s: f64,
    /// Z too is measured from its mean over the first `align_window_s` (the board's
    /// height at rest), as X and Y are. Default false: sinkage is physics, and with a
    /// common datum (the snow surface at the slope frame's z = 0, as the linear spring
    /// model puts it) the rest sinkage is compared too. Set it when the recordings'
    /// datum is not the base scenario's: a DEM bed's settled top lies some 25 mm above
    /// z = 0 (`docs/dem-bed.md`: only depths relative to the settled surface matter), a
    /// camera's origin need not be on the snow. Then only the change of sinkage after
    /// release is compared (the groove deepening), not its value at rest.
    pub align_z: bool,
}

impl Default for ObserveOptions {
    fn default() -> Self {
        Self {
            grid_step_s: 0.01,
            align_window_s: 0.03,
            velocity_half_window_s: 0.05,
            accel_half_window_s: 0.02,
            attack_min_speed_m_s: 0.3,
            align_z: false,
        }
    }
}

/// Channel values on a time grid; `NaN` where a channel is undefined (attack angle below
/// the speed threshold, velocity near the ends, no accelerometer).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Grid times, s.
    pub grid: Vec<f64>,
    /// `values[channel.index()][k]` at `grid[k]`, in the channel's unit.
    pub values: Vec<Vec<f64>>,
}

impl Series {
    /// The values of one channel.
    pub fn channel(&self, c: Channel) -> &[f64] {
        &self.values[c.index()]
    }
}

/// The grid k·step for k = 0, 1, … up to `t_end` (inclusive, 1e-9 s slack).
pub fn grid(step: f64, t_end: f64) -> Vec<f64> {
    let n = ((t_end / step) + 1e-9).floor().max(0.0) as usize;
    (0..=n).map(|k| k as f64 * step).collect()
}

/// What the rig saw, before it becomes channels: camera frames of the board centre and
/// sensor samples of the board's orientation and specific force (board frame).
struct Raw {
    cam_t: Vec<f64>,
    centre: Vec<DVec3>,
    imu_t: Vec<f64>,
    board_q: Vec<DQuat>,
    accel: Option<Vec<DVec3>>,
}

/// Last camera time and last sensor time of a trial, s.
pub fn trial_end(trial: &TrialData) -> f64 {
    let c = trial.camera.last().map(|c| c.t).unwrap_or(0.0);
    let i = trial.imu.last().map(|s| s.t).unwrap_or(0.0);
    c.min(i)
}

/// True when every sensor sample of the trial has the accelerometer columns.
pub fn trial_has_accelerometer(trial: &TrialData) -> bool {
    !trial.imu.is_empty() && trial.imu.iter().all(|s| s.accel.is_some())
}

/// The channels of a recorded trial on `grid`.
pub fn observe_trial(
    trial: &TrialData,
    meta: &Metadata,
    grid: &[f64],
    opts: &ObserveOptions,
) -> Series {
    let mount = meta.board_from_sensor();
    let mount_inv = mount.inverse();
    let imu_t: Vec<f64> = trial.imu.iter().map(|s| s.t).collect();
    let board_q: Vec<DQuat> = trial
        .imu
        .iter()
        .map(|s| (s.orientation * mount_inv).normalize())
        .collect();
    let offset = DVec3::from_array(meta.marker_offset_m);
    let cam_t: Vec<f64> = trial.camera.iter().map(|c| c.t).collect();
    let centre = trial
        .camera
        .iter()
        .map(|c| c.marker - orientation_at(&imu_t, &board_q, c.t) * offset)
        .collect();
    let accel = trial_has_accelerometer(trial).then(|| {
        trial
            .imu
            .iter()
            .map(|s| mount * s.accel.unwrap_or(DVec3::ZERO))
            .collect()
    });
    channels(
        &Raw {
            cam_t,
            centre,
            imu_t,
            board_q,
            accel,
        },
        grid,
        opts,
    )
}

/// Flaws of the measurement a run is observed with (all zero: a faithful rig).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Measurement {
    /// The camera's clock runs ahead of the board's by this much, s: a frame stamped t
    /// shows the board at t − offset, as `carve synth` models it.
    pub camera_time_offset_s: f64,
    /// Where the marker really sits minus where the recordings' metadata
    /// (`marker_offset_m`) says it sits, board frame, m: the recordings' board centre
    /// (marker minus the stated offset) is then the true centre plus this vector,
    /// rotated with the board.
    pub marker_shift_m: DVec3,
}

/// The channels of a simulated run on `grid`, seen by a noise-free `rig` with the
/// flaws `meas`. `gravity` is the slope-frame gravity of the run (the accelerometer
/// measures acceleration minus gravity).
pub fn observe_run(
    result: &RunResult,
    gravity: DVec3,
    meas: &Measurement,
    rig: &Rig,
    grid: &[f64],
    opts: &ObserveOptions,
) -> Series {
    let s = &result.samples;
    let ts: Vec<f64> = s.iter().map(|s| s.t).collect();
    let ps: Vec<DVec3> = s.iter().map(|s| s.state.origin).collect();
    let vs: Vec<DVec3> = s.iter().map(|s| s.centre_velocity).collect();
    let qs: Vec<DQuat> = s.iter().map(|s| s.state.orientation).collect();
    let t_last = ts.last().copied().unwrap_or(0.0);
    // Virtual frames and samples at the rig's own rates, so that velocity fits and
    // moving averages see the same number of samples as on the recordings.
    let ticks = |rate: f64| -> Vec<f64> {
        let n = ((t_last * rate) + 1e-9).floor().max(0.0) as usize;
        (0..=n).map(|k| k as f64 / rate).collect()
    };
    let cam_t = ticks(rig.camera_rate_hz);
    let centre = cam_t
        .iter()
        .map(|&t| {
            let tc = (t - meas.camera_time_offset_s).clamp(0.0, t_last);
            let p = interp(&ts, &ps, tc).unwrap_or(DVec3::ZERO);
            if meas.marker_shift_m == DVec3::ZERO {
                p
            } else {
                p + orientation_at(&ts, &qs, tc) * meas.marker_shift_m
            }
        })
        .collect();
    let imu_t = ticks(rig.imu_rate_hz);
    let board_q: Vec<DQuat> = imu_t.iter().map(|&t| orientation_at(&ts, &qs, t)).collect();
    // The accelerometer as `carve synth` models it: a central difference of the centre
    // velocity over ±2 ms, minus gravity, in the board frame.
    let accel = rig.accelerometer.then(|| {
        let h = 2e-3;
        imu_t
            .iter()
            .zip(&board_q)
            .map(|(&t, q)| {
                let (t0, t1) = ((t - h).max(0.0), (t + h).min(t_last));
                let a = match (interp(&ts, &vs, t0), interp(&ts, &vs, t1)) {
                    (Some(v0), Some(v1)) if t1 > t0 => (v1 - v0) / (t1 - t0),
                    _ => DVec3::ZERO,
                };
                q.inverse() * (a - gravity)
            })
            .collect()
    });
    channels(
        &Raw {
            cam_t,
            centre,
            imu_t,
            board_q,
            accel,
        },
        grid,
        opts,
    )
}

/// The recording rig a run is observed with: the recordings' own rates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rig {
    /// Camera frame rate, Hz.
    pub camera_rate_hz: f64,
    /// Motion-sensor output rate, Hz.
    pub imu_rate_hz: f64,
    /// Whether the recordings have the accelerometer columns.
    pub accelerometer: bool,
}

fn channels(raw: &Raw, grid: &[f64], opts: &ObserveOptions) -> Series {
    let n = grid.len();
    let mut values = vec![vec![f64::NAN; n]; N_CHANNELS];
    let t_cam_end = raw.cam_t.last().copied().unwrap_or(f64::NEG_INFINITY);
    let t_imu_end = raw.imu_t.last().copied().unwrap_or(f64::NEG_INFINITY);
    let start: Vec<DVec3> = raw
        .cam_t
        .iter()
        .zip(&raw.centre)
        .filter(|(t, _)| **t <= opts.align_window_s + 1e-9)
        .map(|(_, p)| *p)
        .collect();
    let origin = if start.is_empty() {
        raw.centre.first().copied().unwrap_or(DVec3::ZERO)
    } else {
        start.iter().copied().sum::<DVec3>() / start.len() as f64
    };
    let vel = fitted_velocity(&raw.cam_t, &raw.centre, opts.velocity_half_window_s);
    let (vt, vv): (Vec<f64>, Vec<DVec3>) = raw
        .cam_t
        .iter()
        .zip(&vel)
        .filter_map(|(t, v)| v.map(|v| (*t, v)))
        .unzip();
    for (k, &t) in grid.iter().enumerate() {
        if t <= t_cam_end + 1e-9 {
            if let Some(p) = interp(&raw.cam_t, &raw.centre, t) {
                values[Channel::X.index()][k] = p.x - origin.x;
                values[Channel::Y.index()][k] = p.y - origin.y;
                values[Channel::Z.index()][k] = if opts.align_z { p.z - origin.z } else { p.z };
            }
        }
        let v = interp(&vt, &vv, t);
        if let Some(v) = v {
            values[Channel::Speed.index()][k] = (v.x * v.x + v.y * v.y).sqrt();
        }
        if t <= t_imu_end + 1e-9 && !raw.imu_t.is_empty() {
            let q = orientation_at(&raw.imu_t, &raw.board_q, t);
            let p = Posture::new(q, v.unwrap_or(DVec3::ZERO), opts.attack_min_speed_m_s);
            values[Channel::Edge.index()][k] = p.edge.to_degrees();
            values[Channel::Pitch.index()][k] = p.pitch.to_degrees();
            if v.is_some() {
                if let Some(a) = p.attack {
                    values[Channel::Attack.index()][k] = a.to_degrees();
                }
            }
            if let Some(acc) = &raw.accel {
                let a = window_mean(&raw.imu_t, acc, t, opts.accel_half_window_s);
                if let Some(a) = a {
                    values[Channel::AccX.index()][k] = a.x;
                    values[Channel::AccZ.index()][k] = a.z;
                }
            }
        }
    }
    Series {
        grid: grid.to_vec(),
        values,
    }
}

/// Mean of the samples within ±`half` of `t`; `None` when the window would stick out
/// of the samples' span (a one-sided mean is biased where the signal changes).
fn window_mean(ts: &[f64], vs: &[DVec3], t: f64, half: f64) -> Option<DVec3> {
    let (first, last) = (*ts.first()?, *ts.last()?);
    if t - half < first - 1e-9 || t + half > last + 1e-9 {
        return None;
    }
    let a = ts.partition_point(|&x| x < t - half - 1e-9);
    let b = ts.partition_point(|&x| x <= t + half + 1e-9);
    (b > a).then(|| vs[a..b].iter().copied().sum::<DVec3>() / (b - a) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_includes_the_end() {
        let g = grid(0.01, 1.2);
        assert_eq!(g.len(), 121);
        assert!((g[120] - 1.2).abs() < 1e-12);
        assert_eq!(grid(0.01, 0.0), vec![0.0]);
    }

    #[test]
    fn window_mean_is_exact_for_a_linear_signal_and_refuses_the_ends() {
        let ts: Vec<f64> = (0..=100).map(|i| i as f64 * 0.005).collect();
        let vs: Vec<DVec3> = ts.iter().map(|&t| DVec3::new(2.0 * t, 0.0, -1.0)).collect();
        let m = window_mean(&ts, &vs, 0.25, 0.02).unwrap();
        assert!((m.x - 0.5).abs() < 1e-12 && (m.z + 1.0).abs() < 1e-12);
        assert!(window_mean(&ts, &vs, 0.01, 0.02).is_none());
        assert!(window_mean(&ts, &vs, 0.49, 0.02).is_none());
    }
}
