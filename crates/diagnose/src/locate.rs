//! Locating the mismatch: for each channel, when the simulation leaves the recordings'
//! 95 % band, how large the gap gets and how it grows (`docs/diagnosis.md`, "Locate").

use serde::Serialize;

use crate::channels::{Channel, Series};
use crate::data::Data;

/// Consecutive grid points outside the band that count as leaving it (one point out
/// can be a noisy frame).
pub const PERSIST: usize = 3;

/// Where and how one channel departs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Located {
    /// The channel.
    pub channel: Channel,
    /// Its unit.
    pub unit: &'static str,
    /// First time the simulation is outside the band for [`PERSIST`] points in a row,
    /// s; `None` if it never is.
    pub first_exit_s: Option<f64>,
    /// Fraction of the compared points outside the band.
    pub fraction_outside: f64,
    /// Simulation minus the recordings' mean at the last compared point, channel unit.
    pub gap_end: f64,
    /// Largest |simulation − mean|, channel unit.
    pub gap_max: f64,
    /// Half-width of the band at the last compared point, channel unit.
    pub band_half_width_end: f64,
    /// Exponent p of |gap| ≈ a t^p over the points after the exit where the gap is
    /// clearly out of the noise; `None` when there are too few such points.
    pub growth_exponent: Option<f64>,
    /// Correlation of |gap| with the recordings' speed and with |edge angle| over the
    /// same points (what the gap grows with, besides time).
    pub corr_speed: Option<f64>,
    /// See `corr_speed`.
    pub corr_edge: Option<f64>,
    /// The finding in words.
    pub words: String,
}

/// RMS over the channel's compared points of (run − trials' mean) / band half-width:
/// above 1, the run lies outside the 95 % band of the mean on average (a correct model
/// scores about 1/t(0.975, n − 1), 0.36 with five trials). NaN without compared points.
pub fn band_rms(data: &Data, sim: &Series, c: Channel) -> f64 {
    let ci = c.index();
    let (mut sum, mut n) = (0.0, 0usize);
    for k in 0..data.grid.len() {
        if !data.mask[ci][k] {
            continue;
        }
        let g = sim.values[ci][k] - data.mean.values[ci][k];
        let h = data.half_width(c, k);
        if g.is_finite() && h > 0.0 {
            sum += (g / h).powi(2);
            n += 1;
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        (sum / n as f64).sqrt()
    }
}

/// Locates every compared channel's departure from the band, for the run `sim`.
pub fn locate(data: &Data, sim: &Series) -> Vec<Located> {
    data.active_channels()
        .into_iter()
        .map(|c| locate_channel(data, sim, c))
        .collect()
}

fn locate_channel(data: &Data, sim: &Series, c: Channel) -> Located {
    let ci = c.index();
    let ks: Vec<usize> = (0..data.grid.len()).filter(|&k| data.mask[ci][k]).collect();
    let gap: Vec<f64> = ks
        .iter()
        .map(|&k| sim.values[ci][k] - data.mean.values[ci][k])
        .collect();
    let half: Vec<f64> = ks.iter().map(|&k| data.half_width(c, k)).collect();
    let out: Vec<bool> = gap
        .iter()
        .zip(&half)
        .map(|(g, h)| g.is_finite() && g.abs() > *h)
        .collect();
    let mut first = None;
    for i in 0..out.len() {
        if i + PERSIST <= out.len() && out[i..i + PERSIST].iter().all(|b| *b) {
            first = Some(i);
            break;
        }
    }
    let fraction = out.iter().filter(|b| **b).count() as f64 / out.len().max(1) as f64;
    let gap_end = gap.last().copied().unwrap_or(f64::NAN);
    let gap_max = gap.iter().map(|g| g.abs()).fold(0.0, f64::max);
    let half_end = half.last().copied().unwrap_or(f64::NAN);
    // Growth over the points after the exit where the gap is twice the band.
    let (mut lt, mut lg, mut sp, mut ed, mut ag) = (vec![], vec![], vec![], vec![], vec![]);
    if let Some(i0) = first {
        for i in i0..ks.len() {
            let t = data.grid[ks[i]];
            if t > 0.0 && gap[i].abs() > 2.0 * half[i] {
                lt.push(t.ln());
                lg.push(gap[i].abs().ln());
                ag.push(gap[i].abs());
                sp.push(data.mean.values[Channel::Speed.index()][ks[i]]);
                ed.push(data.mean.values[Channel::Edge.index()][ks[i]].abs());
            }
        }
    }
    let growth = (lt.len() >= 5).then(|| slope(&lt, &lg)).flatten();
    let corr_speed = (ag.len() >= 5).then(|| corr(&ag, &sp)).flatten();
    let corr_edge = (ag.len() >= 5).then(|| corr(&ag, &ed)).flatten();
    let first_exit_s = first.map(|i| data.grid[ks[i]]);
    let words = words(
        c,
        first_exit_s,
        gap_end,
        gap_max,
        growth,
        corr_speed,
        corr_edge,
    );
    Located {
        channel: c,
        unit: c.unit(),
        first_exit_s,
        fraction_outside: fraction,
        gap_end,
        gap_max,
        band_half_width_end: half_end,
        growth_exponent: growth,
        corr_speed,
        corr_edge,
        words,
    }
}

/// Least-squares slope of y on x; `None` when x does not vary.
fn slope(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mx) * (v - mx)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Pearson correlation; `None` when either does not vary or has undefined values.
fn corr(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.iter().chain(y).any(|v| !v.is_finite()) {
        return None;
    }
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mx) * (v - mx)).sum();
    let syy: f64 = y.iter().map(|v| (v - my) * (v - my)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

/// What a time exponent of a gap means, for the channel kinds.
fn growth_words(c: Channel, p: f64) -> String {
    // Positions integrate the force twice, speed once; angles and forces not at all.
    let order = match c {
        Channel::X | Channel::Y | Channel::Z => 2.0,
        Channel::Speed => 1.0,
        Channel::AccX | Channel::AccZ => 0.0,
        // Angles answer to moments through the board's dynamics: no simple reading.
        _ => f64::NAN,
    };
    let force_power = p - order;
    let meaning = if order.is_nan() {
        String::new()
    } else if force_power < -0.5 {
        ", as an offset in time or position would make".into()
    } else if force_power < 0.5 {
        ", as a missing constant force would make".into()
    } else if force_power < 1.5 {
        ", as a missing force growing with speed would make (speed grows linearly in time \
         on the slope)"
            .into()
    } else {
        ", as a missing force growing with speed squared would make".into()
    };
    format!("the gap grows as t^{p:.1}{meaning}")
}

fn words(
    c: Channel,
    first: Option<f64>,
    gap_end: f64,
    gap_max: f64,
    growth: Option<f64>,
    corr_speed: Option<f64>,
    corr_edge: Option<f64>,
) -> String {
    let (scale, unit) = c.display();
    let Some(t0) = first else {
        return format!(
            "{} agrees: the simulation stays inside the recordings' 95% band (largest gap {:.3} {unit})",
            c.label(),
            gap_max * scale
        );
    };
    let how = match (c, gap_end < 0.0) {
        (Channel::X, true) => "the simulation falls behind",
        (Channel::X, false) => "the simulation runs ahead",
        (Channel::Speed, true) => "the simulation is slower",
        (Channel::Speed, false) => "the simulation is faster",
        (Channel::Y, true) => "the simulation drifts to -Y of the recordings",
        (Channel::Y, false) => "the simulation drifts to +Y of the recordings",
        (Channel::Z, true) => "the simulated board sits deeper",
        (Channel::Z, false) => "the simulated board sits higher",
        (_, true) => "the simulation is below the recordings",
        (_, false) => "the simulation is above the recordings",
    };
    let mut s = format!(
        "{}: {how} from {t0:.2} s; gap {:+.3} {unit} at the end",
        c.label(),
        gap_end * scale
    );
    if let Some(p) = growth {
        s.push_str("; ");
        s.push_str(&growth_words(c, p));
    }
    if let (Some(a), Some(b)) = (corr_speed, corr_edge) {
        if b.abs() > 0.9 && b.abs() > a.abs() {
            s.push_str(&format!(
                "; it follows the edge angle (correlation {b:.2}) more than the speed ({a:.2})"
            ));
        }
    }
    s
}

/// The channel that departs first, if any.
pub fn first_departure(located: &[Located]) -> Option<&Located> {
    located
        .iter()
        .filter(|l| l.first_exit_s.is_some())
        .min_by(|a, b| {
            a.first_exit_s
                .partial_cmp(&b.first_exit_s)
                .unwrap_or(std::cmp::Ordering::Equal)
        })
}

/// The located findings in one paragraph: departures in the order they happen, then the
/// channels that agree.
pub fn summary(located: &[Located]) -> String {
    let mut dep: Vec<&Located> = located
        .iter()
        .filter(|l| l.first_exit_s.is_some())
        .collect();
    dep.sort_by(|a, b| {
        a.first_exit_s
            .partial_cmp(&b.first_exit_s)
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let agree: Vec<&str> = located
        .iter()
        .filter(|l| l.first_exit_s.is_none())
        .map(|l| l.channel.label())
        .collect();
    let mut s = String::new();
    if dep.is_empty() {
        s.push_str("Every channel stays inside the recordings' 95% band.");
        return s;
    }
    s.push_str(&format!(
        "{} departs first. ",
        capitalise(dep[0].channel.label())
    ));
    for l in &dep {
        s.push_str(&l.words);
        s.push_str(". ");
    }
    if !agree.is_empty() {
        s.push_str(&format!("{} agree.", agree.join(", ")));
    }
    s.trim_end().to_string()
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn growth_exponent_of_a_power_law() {
        let t: Vec<f64> = (1..40).map(|k| (k as f64 * 0.03).ln()).collect();
        let g: Vec<f64> = t.iter().map(|lt| (0.02 * (4.0 * lt).exp()).ln()).collect();
        assert!((slope(&t, &g).unwrap() - 4.0).abs() < 1e-12);
        assert!(growth_words(Channel::X, 4.0).contains("speed squared"));
        assert!(growth_words(Channel::X, 2.0).contains("constant force"));
        assert!(growth_words(Channel::Speed, 2.0).contains("growing with speed"));
        assert!(growth_words(Channel::X, 1.0).contains("offset"));
        assert!(growth_words(Channel::AccX, 2.0).contains("speed squared"));
        assert!(!growth_words(Channel::Edge, 2.0).contains("force"));
    }
}
