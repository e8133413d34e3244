//! The comparison's measures (`docs/recordings.md`, "Metrics"): the trials' mean
//! trajectory with its 95 % confidence band, the fraction of a simulated trajectory
//! inside it, the 0.8 s confidence rectangle, RMSE, and the posture maxima against the
//! trials' mean ± confidence interval.

use serde::Serialize;

use crate::error::HarnessError;
use crate::stats::{mean_ci95, MeanCi};
use crate::track::Track;

/// The time of Figure 9's marks and rectangles, s.
pub const MARK_TIME_S: f64 = 0.8;

/// The trials' mean and 95 % CI at one common time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandPoint {
    /// Time, s.
    pub t_s: f64,
    /// X of the board centre across trials, m.
    pub x: MeanCi,
    /// Y of the board centre across trials, m.
    pub y: MeanCi,
}

/// The trials' mean trajectory with its 95 % confidence band at common times.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Band {
    /// Number of trials.
    pub trials: usize,
    /// Spacing of the common times, s.
    pub step_s: f64,
    /// The band, from t = 0 to the earliest end of a trial.
    pub points: Vec<BandPoint>,
}

/// Builds the band of `trials` at times 0, step, 2 step, ... up to the earliest trial
/// end (each trial interpolated linearly). Needs at least two trials.
pub fn band(trials: &[Track], step_s: f64) -> Result<Band, HarnessError> {
    if trials.len() < 2 {
        return Err(HarnessError::Invalid(format!(
            "a confidence band needs at least two trials, got {}",
            trials.len()
        )));
    }
    if !(step_s.is_finite() && step_s > 0.0) {
        return Err(HarnessError::Invalid(format!(
            "band step must be positive, got {step_s}"
        )));
    }
    let start = trials
        .iter()
        .map(|t| t.t.first().copied().unwrap_or(f64::INFINITY))
        .fold(0.0, f64::max);
    let end = trials.iter().map(Track::end).fold(f64::INFINITY, f64::min);
    let k0 = (start / step_s - 1e-9).ceil().max(0.0) as usize;
    let k1 = (end / step_s + 1e-9).floor().max(0.0) as usize;
    let mut points = Vec::new();
    for k in k0..=k1 {
        let t = k as f64 * step_s;
        let ps: Vec<_> = trials.iter().filter_map(|tr| tr.position_at(t)).collect();
        if ps.len() < trials.len() {
            continue;
        }
        let xs: Vec<f64> = ps.iter().map(|p| p.x).collect();
        let ys: Vec<f64> = ps.iter().map(|p| p.y).collect();
        if let (Some(x), Some(y)) = (mean_ci95(&xs), mean_ci95(&ys)) {
            points.push(BandPoint { t_s: t, x, y });
        }
    }
    if points.len() < 2 {
        return Err(HarnessError::Invalid(
            "the trials share fewer than two common times".into(),
        ));
    }
    Ok(Band {
        trials: trials.len(),
        step_s,
        points,
    })
}

/// A simulated position against the trials' confidence rectangle at one time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RectScore {
    /// Time, s.
    pub t_s: f64,
    /// Trials' X: mean and CI, m.
    pub x: MeanCi,
    /// Trials' Y: mean and CI, m.
    pub y: MeanCi,
    /// Simulated X, m.
    pub sim_x_m: f64,
    /// Simulated Y, m.
    pub sim_y_m: f64,
    /// Simulated X inside the X interval.
    pub inside_x: bool,
    /// Simulated Y inside the Y interval.
    pub inside_y: bool,
    /// Distance from the mean in units of the half-widths, max(|Δx|/h_x, |Δy|/h_y):
    /// ≤ 1 inside the rectangle.
    pub distance_ci: f64,
}

/// A simulated posture maximum against the trials' mean ± CI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AngleScore {
    /// The trials' maxima: mean and CI, degrees.
    pub trials: MeanCi,
    /// The simulated maximum, degrees.
    pub sim_deg: f64,
    /// Simulated − trials' mean, degrees.
    pub diff_deg: f64,
    /// Inside the interval.
    pub inside: bool,
}

/// Every measure of one simulated run against one recording set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Score {
    /// Common times compared (the band's points within the run).
    pub points: usize,
    /// Fraction of them with the simulated X inside the X band.
    pub fraction_x: f64,
    /// Fraction with Y inside the Y band.
    pub fraction_y: f64,
    /// Fraction with both inside (the trajectory inside the band at the same time).
    pub fraction_xy: f64,
    /// Fraction of the simulated path whose Y lies inside the band's Y interval at the
    /// point of the mean path with the same X (Figure 9's reading: the path inside the
    /// shaded area, whatever the speed along it); over the simulated points whose X lies
    /// within the mean path's X range.
    pub fraction_path: f64,
    /// RMSE of X against the trials' mean over the common times, m.
    pub rmse_x_m: f64,
    /// RMSE of Y, m.
    pub rmse_y_m: f64,
    /// At 0.8 s (if both the run and the band reach it).
    pub at_0_8: Option<RectScore>,
    /// Maximum |edge angle|.
    pub max_edge: Option<AngleScore>,
    /// Maximum |attack angle|.
    pub max_attack: Option<AngleScore>,
}

fn angle_score(trial_values: &[f64], sim: Option<f64>) -> Option<AngleScore> {
    let ci = mean_ci95(trial_values)?;
    let sim = sim?;
    Some(AngleScore {
        trials: ci,
        sim_deg: sim,
        diff_deg: sim - ci.mean,
        inside: ci.contains(sim),
    })
}

/// Scores the simulated track `sim` against the band and the trials it came from.
pub fn score(band: &Band, trials: &[Track], sim: &Track) -> Result<Score, HarnessError> {
    let mut n = 0usize;
    let (mut in_x, mut in_y, mut in_xy) = (0usize, 0usize, 0usize);
    let (mut se_x, mut se_y) = (0.0, 0.0);
    for p in &band.points {
        let Some(s) = sim.position_at(p.t_s) else {
            continue;
        };
        n += 1;
        let ix = p.x.contains(s.x);
        let iy = p.y.contains(s.y);
        in_x += usize::from(ix);
        in_y += usize::from(iy);
        in_xy += usize::from(ix && iy);
        se_x += (s.x - p.x.mean).powi(2);
        se_y += (s.y - p.y.mean).powi(2);
    }
    if n == 0 {
        return Err(HarnessError::Invalid(format!(
            "the run `{}` shares no time with the recordings",
            sim.label
        )));
    }
    // Path reading: for each simulated point, the band at the mean path's same X.
    let (mut path_n, mut path_in) = (0usize, 0usize);
    for p in &band.points {
        let Some(s) = sim.position_at(p.t_s) else {
            continue;
        };
        if let Some((ym, hw)) = band_y_at_x(band, s.x) {
            path_n += 1;
            path_in += usize::from((s.y - ym).abs() <= hw);
        }
    }
    let at_0_8 = rect_at(band, trials, sim, MARK_TIME_S);
    let edges: Vec<f64> = trials.iter().map(|t| t.max_abs_edge_deg).collect();
    let attacks: Vec<f64> = trials
        .iter()
        .map(|t| t.max_abs_attack_deg.unwrap_or(f64::NAN))
        .collect();
    let nf = n as f64;
    Ok(Score {
        points: n,
        fraction_x: in_x as f64 / nf,
        fraction_y: in_y as f64 / nf,
        fraction_xy: in_xy as f64 / nf,
        fraction_path: if path_n > 0 {
            path_in as f64 / path_n as f64
        } else {
            0.0
        },
        rmse_x_m: (se_x / nf).sqrt(),
        rmse_y_m: (se_y / nf).sqrt(),
        at_0_8,
        max_edge: angle_score(&edges, Some(sim.max_abs_edge_deg)),
        max_attack: angle_score(&attacks, sim.max_abs_attack_deg),
    })
}

/// The band's mean Y and Y half-width where the mean path first reaches X = `x`
/// (linear between common times); `None` outside the mean path's X range.
fn band_y_at_x(band: &Band, x: f64) -> Option<(f64, f64)> {
    band.points.windows(2).find_map(|w| {
        let (a, b) = (&w[0], &w[1]);
        let (xa, xb) = (a.x.mean, b.x.mean);
        let (lo, hi) = if xa <= xb { (xa, xb) } else { (xb, xa) };
        if x < lo || x > hi {
            return None;
        }
        let f = if xb != xa { (x - xa) / (xb - xa) } else { 0.0 };
        Some((
            a.y.mean + f * (b.y.mean - a.y.mean),
            a.y.half_width + f * (b.y.half_width - a.y.half_width),
        ))
    })
}

/// The confidence rectangle of the trials at `t` and the simulated position there.
pub fn rect_at(band: &Band, trials: &[Track], sim: &Track, t: f64) -> Option<RectScore> {
    let _ = band;
    let s = sim.position_at(t)?;
    let ps: Vec<_> = trials.iter().filter_map(|tr| tr.position_at(t)).collect();
    if ps.len() < trials.len() {
        return None;
    }
    let x = mean_ci95(&ps.iter().map(|p| p.x).collect::<Vec<_>>())?;
    let y = mean_ci95(&ps.iter().map(|p| p.y).collect::<Vec<_>>())?;
    let d = |v: f64, ci: &MeanCi| {
        let dv = (v - ci.mean).abs();
        if ci.half_width > 0.0 {
            dv / ci.half_width
        } else if dv == 0.0 {
            0.0
        } else {
            f64::INFINITY
        }
    };
    Some(RectScore {
        t_s: t,
        x,
        y,
        sim_x_m: s.x,
        sim_y_m: s.y,
        inside_x: x.contains(s.x),
        inside_y: y.contains(s.y),
        distance_ci: d(s.x, &x).max(d(s.y, &y)),
    })
}

/// Which of two runs is closer to the recordings on one measure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// The measure.
    pub measure: &'static str,
    /// The closer model's name, or `tie`, or `n/a` when a value is missing.
    pub closer: String,
}

/// Per measure, which of the named scores is closer to the recordings: the larger
/// band fractions; the smaller rectangle distance, RMSE (√(RMSE_x² + RMSE_y²)) and
/// |difference| of the posture maxima.
pub fn compare(a: (&str, &Score), b: (&str, &Score)) -> Vec<Verdict> {
    type Key = fn(&Score) -> Option<f64>;
    let measures: [(&'static str, Key, bool); 6] = [
        (
            "band fraction (X and Y at the same time)",
            |s| Some(s.fraction_xy),
            true,
        ),
        ("band fraction (path)", |s| Some(s.fraction_path), true),
        (
            "0.8 s rectangle distance",
            |s| s.at_0_8.map(|r| r.distance_ci),
            false,
        ),
        (
            "trajectory RMSE",
            |s| Some(s.rmse_x_m.hypot(s.rmse_y_m)),
            false,
        ),
        (
            "max edge angle",
            |s| s.max_edge.map(|e| e.diff_deg.abs()),
            false,
        ),
        (
            "max attack angle",
            |s| s.max_attack.map(|e| e.diff_deg.abs()),
            false,
        ),
    ];
    measures
        .iter()
        .map(|(name, key, larger_better)| {
            let closer = match (key(a.1), key(b.1)) {
                (Some(x), Some(y)) if x.is_finite() && y.is_finite() => {
                    if x == y {
                        "tie".to_string()
                    } else if (x > y) == *larger_better {
                        a.0.to_string()
                    } else {
                        b.0.to_string()
                    }
                }
                _ => "n/a".to_string(),
            };
            Verdict {
                measure: name,
                closer,
            }
        })
        .collect()
}
