//! The recordings as channel series: trials, their mean, their scatter, the 95 % band,
//! and the weighted residual space in which fits and held-out losses are computed.
//!
//! Weighting (`docs/diagnosis.md`, "Scores"): a residual at grid point k of channel c is
//! divided by the trials' standard deviation there (floored at the channel's resolution)
//! and by √N_c, N_c the channel's number of compared points. A squared norm in this
//! space is then the channels' average of the time-averaged squared residual in units of
//! the trial-to-trial scatter, so every channel weighs the same however many points it
//! has, and a held-out trial of a correct model scores about 1.

use carve_harness::stats::{mean, sample_sd, t_quantile};

use crate::channels::{Channel, Series, N_CHANNELS};

/// The recordings prepared for comparison.
#[derive(Debug, Clone)]
pub struct Data {
    /// Grid times, s.
    pub grid: Vec<f64>,
    /// The channels compared.
    pub channels: Vec<Channel>,
    /// Trial ids.
    pub ids: Vec<String>,
    /// One series per trial.
    pub trials: Vec<Series>,
    /// The trials' mean.
    pub mean: Series,
    /// Trial-to-trial standard deviation, floored, per channel index and grid point.
    pub sd: Vec<Vec<f64>>,
    /// Points compared: every trial and the baseline run defined there.
    pub mask: Vec<Vec<bool>>,
    /// Student t quantile 0.975 with n − 1 degrees of freedom (NaN below 2 trials).
    pub t975: f64,
    /// Points compared per channel index.
    pub counts: Vec<usize>,
}

impl Data {
    /// Prepares trials and the baseline run: the mask keeps the points where all trials
    /// and the baseline are defined; `floors[c]` is channel c's resolution floor.
    pub fn new(
        ids: Vec<String>,
        trials: Vec<Series>,
        baseline: &Series,
        channels: Vec<Channel>,
        floors: &[f64; N_CHANNELS],
    ) -> Self {
        let grid = baseline.grid.clone();
        let n = grid.len();
        let mut mean_v = vec![vec![f64::NAN; n]; N_CHANNELS];
        let mut sd = vec![vec![f64::NAN; n]; N_CHANNELS];
        let mut mask = vec![vec![false; n]; N_CHANNELS];
        for &c in &channels {
            let ci = c.index();
            for k in 0..n {
                let v: Vec<f64> = trials.iter().map(|s| s.values[ci][k]).collect();
                if v.iter().all(|x| x.is_finite()) && baseline.values[ci][k].is_finite() {
                    mean_v[ci][k] = mean(&v).unwrap_or(f64::NAN);
                    sd[ci][k] = sample_sd(&v).unwrap_or(0.0).max(floors[ci]);
                    mask[ci][k] = !v.is_empty();
                }
            }
        }
        let counts = mask
            .iter()
            .map(|m| m.iter().filter(|b| **b).count())
            .collect();
        let nt = trials.len();
        let t975 = if nt >= 2 {
            t_quantile(0.975, (nt - 1) as f64).unwrap_or(f64::NAN)
        } else {
            f64::NAN
        };
        Self {
            grid: grid.clone(),
            channels,
            ids,
            trials,
            mean: Series {
                grid,
                values: mean_v,
            },
            sd,
            mask,
            t975,
            counts,
        }
    }

    /// Number of trials.
    pub fn n(&self) -> usize {
        self.trials.len()
    }

    /// Channels with at least one compared point.
    pub fn active_channels(&self) -> Vec<Channel> {
        self.channels
            .iter()
            .copied()
            .filter(|c| self.counts[c.index()] > 0)
            .collect()
    }

    /// Half-width of the 95 % confidence band of the trials' mean at a point.
    pub fn half_width(&self, c: Channel, k: usize) -> f64 {
        self.t975 * self.sd[c.index()][k] / (self.n() as f64).sqrt()
    }

    /// A series in the weighted residual space; undefined points of `s` take the
    /// baseline's place-holder `fill` (so they count as unchanged).
    pub fn flat(&self, s: &Series, fill: &Series) -> Vec<f64> {
        let mut out = Vec::new();
        for c in self.active_channels() {
            let ci = c.index();
            let w = 1.0 / (self.counts[ci] as f64).sqrt();
            for k in 0..self.grid.len() {
                if self.mask[ci][k] {
                    let mut v = s.values[ci][k];
                    if !v.is_finite() {
                        v = fill.values[ci][k];
                    }
                    out.push(v * w / self.sd[ci][k]);
                }
            }
        }
        out
    }

    /// The mean of every trial but `skip`, as a series.
    pub fn mean_without(&self, skip: usize) -> Series {
        let n = self.grid.len();
        let mut values = vec![vec![f64::NAN; n]; N_CHANNELS];
        for c in self.active_channels() {
            let ci = c.index();
            for (k, out) in values[ci].iter_mut().enumerate() {
                if self.mask[ci][k] {
                    let v: Vec<f64> = self
                        .trials
                        .iter()
                        .enumerate()
                        .filter(|(j, _)| *j != skip)
                        .map(|(_, s)| s.values[ci][k])
                        .collect();
                    *out = mean(&v).unwrap_or(f64::NAN);
                }
            }
        }
        Series {
            grid: self.grid.clone(),
            values,
        }
    }

    /// Number of active channels.
    pub fn n_channels(&self) -> usize {
        self.active_channels().len()
    }

    /// RMS distance of a run's board centre (X, Y) from the trials' mean, m.
    pub fn rmse_xy(&self, s: &Series) -> f64 {
        let (xi, yi) = (Channel::X.index(), Channel::Y.index());
        let mut sum = 0.0;
        let mut n = 0usize;
        for k in 0..self.grid.len() {
            if self.mask[xi][k] && self.mask[yi][k] {
                let dx = s.values[xi][k] - self.mean.values[xi][k];
                let dy = s.values[yi][k] - self.mean.values[yi][k];
                if dx.is_finite() && dy.is_finite() {
                    sum += dx * dx + dy * dy;
                    n += 1;
                }
            }
        }
        if n == 0 {
            f64::NAN
        } else {
            (sum / n as f64).sqrt()
        }
    }
}

/// Euclidean norm of a.
pub fn norm(a: &[f64]) -> f64 {
    a.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Squared Euclidean norm of a − b.
pub fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(grid: &[f64], f: impl Fn(usize, f64) -> f64) -> Series {
        let mut values = vec![vec![f64::NAN; grid.len()]; N_CHANNELS];
        for (k, &t) in grid.iter().enumerate() {
            values[Channel::X.index()][k] = f(0, t);
            values[Channel::Y.index()][k] = f(1, t);
        }
        Series {
            grid: grid.to_vec(),
            values,
        }
    }

    /// A held-out trial scores about 1 against the mean its own scatter surrounds, in
    /// the weighted space, and each channel weighs the same.
    #[test]
    fn weighted_space_is_in_units_of_the_scatter() {
        let grid: Vec<f64> = (0..50).map(|k| k as f64 * 0.01).collect();
        let offsets = [-2.0, -1.0, 0.0, 1.0, 2.0];
        let trials: Vec<Series> = offsets
            .iter()
            .map(|o| series(&grid, |c, t| t + o * if c == 0 { 1e-3 } else { 5e-3 }))
            .collect();
        let base = series(&grid, |_, t| t);
        let floors = [1e-9; N_CHANNELS];
        let d = Data::new(
            (1..=5).map(|i| i.to_string()).collect(),
            trials,
            &base,
            vec![Channel::X, Channel::Y],
            &floors,
        );
        let sd = (10.0f64 / 4.0).sqrt();
        assert!((d.sd[0][10] - sd * 1e-3).abs() < 1e-15);
        assert!((d.sd[1][10] - sd * 5e-3).abs() < 1e-14);
        let fb = d.flat(&base, &base);
        let per_trial: Vec<f64> = (0..5)
            .map(|j| dist2(&d.flat(&d.trials[j], &base), &fb) / 2.0)
            .collect();
        let m = per_trial.iter().sum::<f64>() / 5.0;
        // Σ o² / (5 sd²) = 10 / (5 · 2.5) = 0.8 for either channel.
        assert!((m - 0.8).abs() < 1e-9, "{m}");
        assert!((d.half_width(Channel::X, 3) - 2.776445 * sd * 1e-3 / 5f64.sqrt()).abs() < 1e-8);
        assert!(d.rmse_xy(&base) < 1e-12);
    }
}
