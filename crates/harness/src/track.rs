//! Board-centre trajectories and posture maxima, from a recorded trial or a simulated
//! run, in one form ([`Track`]) so that both are scored the same way.

use glam::{DQuat, DVec3};

use carve_ride::{Posture, RunResult};

use crate::recording::{Metadata, TrialData};

/// How recordings and runs are turned into tracks (`docs/recordings.md`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TrackOptions {
    /// Half-width of the window of the local straight-line fit that gives a recorded
    /// trial's velocity from its camera positions, s. Default 0.08 (±8 frames at
    /// 100 Hz: 0.3 mm camera noise then gives about 1 mm/s of velocity noise).
    pub velocity_half_window_s: f64,
    /// In-plane speed below which the attack angle is not evaluated, m/s, for recordings
    /// and runs alike. Default 0.3 (reached about 0.11 s after release on the 23°
    /// slope; below it the travel direction of a noisy camera track is unreliable).
    pub attack_min_speed_m_s: f64,
}

impl Default for TrackOptions {
    fn default() -> Self {
        Self {
            velocity_half_window_s: 0.08,
            attack_min_speed_m_s: 0.3,
        }
    }
}

/// A board-centre trajectory with its posture maxima.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// What it is (trial id, model name).
    pub label: String,
    /// Times of the positions, s, increasing.
    pub t: Vec<f64>,
    /// Board centre (board-frame origin), slope frame, m.
    pub centre: Vec<DVec3>,
    /// Largest |edge angle| over the track, degrees.
    pub max_abs_edge_deg: f64,
    /// Largest |attack angle| while faster than the threshold, degrees; `None` if the
    /// board never was.
    pub max_abs_attack_deg: Option<f64>,
}

impl Track {
    /// Last time, s.
    pub fn end(&self) -> f64 {
        self.t.last().copied().unwrap_or(0.0)
    }

    /// Board centre at `t` by linear interpolation; `None` outside the track's times.
    pub fn position_at(&self, t: f64) -> Option<DVec3> {
        interp(&self.t, &self.centre, t)
    }
}

/// Linear interpolation in a time series; `None` outside [t₀, t_end] (with 1e-9 s
/// slack).
pub fn interp(ts: &[f64], vs: &[DVec3], t: f64) -> Option<DVec3> {
    let n = ts.len().min(vs.len());
    if n == 0 || !t.is_finite() || t < ts[0] - 1e-9 || t > ts[n - 1] + 1e-9 {
        return None;
    }
    let i = ts[..n].partition_point(|&x| x <= t);
    if i == 0 {
        return Some(vs[0]);
    }
    if i >= n {
        return Some(vs[n - 1]);
    }
    let (t0, t1) = (ts[i - 1], ts[i]);
    let f = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    Some(vs[i - 1].lerp(vs[i], f))
}

/// Orientation at `t` between the bracketing samples (normalised linear interpolation,
/// shortest arc); the nearest sample outside their span.
pub fn orientation_at(ts: &[f64], qs: &[DQuat], t: f64) -> DQuat {
    let n = ts.len().min(qs.len());
    if n == 0 {
        return DQuat::IDENTITY;
    }
    let i = ts[..n].partition_point(|&x| x <= t);
    if i == 0 {
        return qs[0];
    }
    if i >= n {
        return qs[n - 1];
    }
    let (t0, t1) = (ts[i - 1], ts[i]);
    let f = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    let (a, mut b) = (qs[i - 1], qs[i]);
    if a.dot(b) < 0.0 {
        b = -b;
    }
    (a * (1.0 - f) + b * f).normalize()
}

/// Velocity at each sample by a least-squares straight line through the samples within
/// `half_window` s on both sides (exact for motion of constant acceleration); `None`
/// within `half_window` of either end, where the window would be one-sided (a short or
/// lopsided fit there is noisy or biased).
pub fn fitted_velocity(ts: &[f64], ps: &[DVec3], half_window: f64) -> Vec<Option<DVec3>> {
    let n = ts.len().min(ps.len());
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        if ts[i] - half_window < ts[0] - 1e-9 || ts[i] + half_window > ts[n - 1] + 1e-9 {
            out.push(None);
            continue;
        }
        let a = ts[..n].partition_point(|&x| x < ts[i] - half_window - 1e-9);
        let b = ts[..n].partition_point(|&x| x <= ts[i] + half_window + 1e-9);
        let (ts_w, ps_w) = (&ts[a..b], &ps[a..b]);
        let m = ts_w.len() as f64;
        if ts_w.len() < 2 {
            out.push(None);
            continue;
        }
        let tm = ts_w.iter().sum::<f64>() / m;
        let pm = ps_w.iter().copied().sum::<DVec3>() / m;
        let mut stt = 0.0;
        let mut stp = DVec3::ZERO;
        for (t, p) in ts_w.iter().zip(ps_w) {
            let dt = t - tm;
            stt += dt * dt;
            stp += dt * (*p - pm);
        }
        out.push((stt > 0.0).then(|| stp / stt));
    }
    out
}

/// The board-centre track of a recorded trial: the board orientation is the sensor's
/// times the inverse of its mounting, interpolated to each camera time; the centre is
/// the marker minus the rotated marker offset; edge angles come from every sensor
/// sample, attack angles from the camera frames with the fitted velocity.
pub fn trial_track(trial: &TrialData, meta: &Metadata, opts: &TrackOptions) -> Track {
    let mount_inv = meta.board_from_sensor().inverse();
    let it: Vec<f64> = trial.imu.iter().map(|s| s.t).collect();
    let iq: Vec<DQuat> = trial
        .imu
        .iter()
        .map(|s| (s.orientation * mount_inv).normalize())
        .collect();
    let offset = DVec3::from_array(meta.marker_offset_m);
    let t: Vec<f64> = trial.camera.iter().map(|c| c.t).collect();
    let qb: Vec<DQuat> = t.iter().map(|&t| orientation_at(&it, &iq, t)).collect();
    let centre: Vec<DVec3> = trial
        .camera
        .iter()
        .zip(&qb)
        .map(|(c, q)| c.marker - *q * offset)
        .collect();
    let max_abs_edge = iq
        .iter()
        .map(|q| Posture::new(*q, DVec3::ZERO, f64::INFINITY).edge.abs())
        .fold(0.0, f64::max);
    let v = fitted_velocity(&t, &centre, opts.velocity_half_window_s);
    let max_abs_attack = qb
        .iter()
        .zip(&v)
        .filter_map(|(q, v)| Posture::new(*q, (*v)?, opts.attack_min_speed_m_s).attack)
        .map(f64::abs)
        .reduce(f64::max);
    Track {
        label: trial.id.clone(),
        t,
        centre,
        max_abs_edge_deg: max_abs_edge.to_degrees(),
        max_abs_attack_deg: max_abs_attack.map(f64::to_degrees),
    }
}

/// The track of a simulated run: every recorded sample (the scenario's output
/// interval); edge from each sample, attack with the harness's threshold.
pub fn run_track(label: &str, result: &RunResult, opts: &TrackOptions) -> Track {
    let t = result.samples.iter().map(|s| s.t).collect();
    let centre = result.samples.iter().map(|s| s.state.origin).collect();
    let max_abs_edge = result
        .samples
        .iter()
        .map(|s| s.posture.edge.abs())
        .fold(0.0, f64::max);
    let max_abs_attack = result
        .samples
        .iter()
        .filter_map(|s| {
            Posture::new(
                s.state.orientation,
                s.centre_velocity,
                opts.attack_min_speed_m_s,
            )
            .attack
        })
        .map(f64::abs)
        .reduce(f64::max);
    Track {
        label: label.to_string(),
        t,
        centre,
        max_abs_edge_deg: max_abs_edge.to_degrees(),
        max_abs_attack_deg: max_abs_attack.map(f64::to_degrees),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fitted_velocity_is_exact_for_constant_acceleration() {
        let ts: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
        let ps: Vec<DVec3> = ts
            .iter()
            .map(|t| DVec3::new(1.3 * t * t, 0.2 * t, 0.0))
            .collect();
        let v = fitted_velocity(&ts, &ps, 0.08);
        for (i, t) in ts.iter().enumerate() {
            if !(0.08 - 1e-9..=0.91 + 1e-9).contains(t) {
                assert!(v[i].is_none(), "{i}");
                continue;
            }
            let v = v[i].unwrap();
            assert!((v.x - 2.6 * t).abs() < 1e-9, "{i}: {}", v.x);
            assert!((v.y - 0.2).abs() < 1e-9);
        }
        assert!((interp(&ts, &ps, 0.505).unwrap().y - 0.2 * 0.505).abs() < 1e-12);
        assert!(interp(&ts, &ps, 1.5).is_none());
    }
}
