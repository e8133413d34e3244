//! Small statistics: mean, sample standard deviation, the Student t quantile and the
//! 95 % confidence interval of a mean; a deterministic Gaussian random stream.

/// Mean of the finite values of `v`; `None` if there are none.
pub fn mean(v: &[f64]) -> Option<f64> {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    (!f.is_empty()).then(|| f.iter().sum::<f64>() / f.len() as f64)
}

/// Sample standard deviation (n − 1 in the denominator) of the finite values of `v`;
/// `None` with fewer than two.
pub fn sample_sd(v: &[f64]) -> Option<f64> {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.len() < 2 {
        return None;
    }
    let m = f.iter().sum::<f64>() / f.len() as f64;
    let ss: f64 = f.iter().map(|x| (x - m) * (x - m)).sum();
    Some((ss / (f.len() - 1) as f64).sqrt())
}

/// A mean with its confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MeanCi {
    /// Number of (finite) values.
    pub n: usize,
    /// Their mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1).
    pub sd: f64,
    /// Half-width of the confidence interval: t(1 − α/2, n − 1) · sd / √n.
    pub half_width: f64,
}

impl MeanCi {
    /// Lower end, mean − half-width.
    pub fn lo(&self) -> f64 {
        self.mean - self.half_width
    }
    /// Upper end, mean + half-width.
    pub fn hi(&self) -> f64 {
        self.mean + self.half_width
    }
    /// True when `x` lies in [lo, hi].
    pub fn contains(&self, x: f64) -> bool {
        x >= self.lo() && x <= self.hi()
    }
}

/// The two-sided `level` (e.g. 0.95) confidence interval of the mean of the finite
/// values of `v`, Student t with n − 1 degrees of freedom; `None` with fewer than two
/// values or a level outside (0, 1).
pub fn mean_ci(v: &[f64], level: f64) -> Option<MeanCi> {
    if !(level > 0.0 && level < 1.0) {
        return None;
    }
    let n = v.iter().filter(|x| x.is_finite()).count();
    let m = mean(v)?;
    let sd = sample_sd(v)?;
    let t = t_quantile(0.5 + level / 2.0, (n - 1) as f64)?;
    Some(MeanCi {
        n,
        mean: m,
        sd,
        half_width: t * sd / (n as f64).sqrt(),
    })
}

/// The 95 % confidence interval of the mean ([`mean_ci`] at 0.95).
pub fn mean_ci95(v: &[f64]) -> Option<MeanCi> {
    mean_ci(v, 0.95)
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, 9 terms; relative error below 1e-14).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Continued fraction of the regularised incomplete beta function (modified Lentz).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=300 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// Regularised incomplete beta function I_x(a, b), 0 ≤ x ≤ 1, a, b > 0.
fn inc_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let front = ln_front.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, 1.0 - x) / b
    }
}

/// Cumulative distribution of Student's t with `dof` > 0 degrees of freedom at `t`.
pub fn t_cdf(t: f64, dof: f64) -> f64 {
    if t.is_nan() || dof.is_nan() || dof <= 0.0 {
        return f64::NAN;
    }
    let x = dof / (dof + t * t);
    let tail = 0.5 * inc_beta(dof / 2.0, 0.5, x);
    if t >= 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

/// Quantile of Student's t: the t with `t_cdf(t, dof) = p`, for 0 < p < 1 and
/// `dof` > 0 (bisection on the CDF to 1e-12 relative; the test values agree with
/// printed tables to their six digits). `None` outside those ranges.
pub fn t_quantile(p: f64, dof: f64) -> Option<f64> {
    if !(p > 0.0 && p < 1.0 && dof > 0.0 && dof.is_finite()) {
        return None;
    }
    if p == 0.5 {
        return Some(0.0);
    }
    if p < 0.5 {
        return t_quantile(1.0 - p, dof).map(|t| -t);
    }
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    while t_cdf(hi, dof) < p {
        hi *= 2.0;
        if hi > 1e300 {
            return None;
        }
    }
    for _ in 0..400 {
        let mid = 0.5 * (lo + hi);
        if t_cdf(mid, dof) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-12 * hi {
            break;
        }
    }
    Some(0.5 * (lo + hi))
}

/// A deterministic stream of uniform and Gaussian numbers (SplitMix64 with the
/// Box–Muller transform): the same seed gives the same numbers on every platform and
/// in every version of carve, which a crate's generator would not promise.
#[derive(Debug, Clone)]
pub struct Rng {
    state: u64,
    spare: Option<f64>,
}

impl Rng {
    /// A stream from `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            state: seed,
            spare: None,
        }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        let th = std::f64::consts::TAU * u2;
        self.spare = Some(r * th.sin());
        r * th.cos()
    }

    /// Gaussian with standard deviation `sd` (0 gives exactly 0, drawing nothing).
    pub fn gauss(&mut self, sd: f64) -> f64 {
        if sd == 0.0 {
            0.0
        } else {
            sd * self.normal()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_tables() {
        // Two-sided 95 % (p = 0.975) from printed tables.
        for (dof, t) in [
            (1.0, 12.706_205),
            (2.0, 4.302_653),
            (3.0, 3.182_446),
            (4.0, 2.776_445),
            (9.0, 2.262_157),
            (30.0, 2.042_272),
            (1000.0, 1.962_339),
        ] {
            let q = t_quantile(0.975, dof).unwrap();
            assert!((q - t).abs() < 2e-6, "dof {dof}: {q} vs {t}");
        }
        assert!((t_quantile(0.95, 4.0).unwrap() - 2.131_847).abs() < 2e-6);
        assert!((t_quantile(0.025, 4.0).unwrap() + 2.776_445).abs() < 2e-6);
        assert_eq!(t_quantile(0.5, 3.0), Some(0.0));
        assert_eq!(t_quantile(1.0, 3.0), None);
        assert_eq!(t_quantile(0.9, 0.0), None);
        assert!((t_cdf(0.0, 5.0) - 0.5).abs() < 1e-15);
        // dof 1 is Cauchy: F(1) = 3/4.
        assert!((t_cdf(1.0, 1.0) - 0.75).abs() < 1e-12);
    }

    #[test]
    fn ci_hand_example() {
        // Five trials: 1, 2, 3, 4, 5. Mean 3; squares of deviations 4+1+0+1+4 = 10,
        // s² = 10/4 = 2.5, s = 1.581139; s/√5 = 0.707107; t(0.975, 4) = 2.776445;
        // half-width = 1.963243.
        let ci = mean_ci95(&[1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
        assert_eq!(ci.n, 5);
        assert!((ci.mean - 3.0).abs() < 1e-15);
        assert!((ci.sd - 1.581_138_8).abs() < 1e-7);
        assert!(
            (ci.half_width - 1.963_243).abs() < 2e-6,
            "{}",
            ci.half_width
        );
        assert!(ci.contains(1.05) && !ci.contains(1.0));
        // Three values 0.10, 0.12, 0.14 m: mean 0.12, s = 0.02, t(0.975, 2) = 4.302653,
        // half-width = 4.302653 · 0.02 / √3 = 0.049683.
        let ci = mean_ci95(&[0.10, 0.12, 0.14]).unwrap();
        assert!(
            (ci.half_width - 0.049_683).abs() < 1e-6,
            "{}",
            ci.half_width
        );
        // Non-finite values are left out; one value has no interval.
        let ci2 = mean_ci95(&[0.10, f64::NAN, 0.12, 0.14]).unwrap();
        assert_eq!(ci2.n, 3);
        assert!(mean_ci95(&[1.0]).is_none());
        assert!(mean_ci(&[1.0, 2.0], 1.5).is_none());
    }

    #[test]
    fn rng_is_deterministic_and_normal() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let xs: Vec<f64> = (0..20_000).map(|_| a.normal()).collect();
        let ys: Vec<f64> = (0..20_000).map(|_| b.normal()).collect();
        assert_eq!(xs, ys);
        let m = mean(&xs).unwrap();
        let s = sample_sd(&xs).unwrap();
        assert!(m.abs() < 0.03 && (s - 1.0).abs() < 0.03, "mean {m}, sd {s}");
        assert_eq!(Rng::new(1).gauss(0.0), 0.0);
    }
}
