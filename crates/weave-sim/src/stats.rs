//! Mean and spread over seeds, and paired comparisons of two controllers on the same seeds.
//!
//! The simulator draws the arrivals, the drivers and the fleet draw of every vehicle from streams
//! of the master seed that no controller touches ([`crate::demand`]), so two controllers run
//! at one seed see the same demand (common random numbers). Their difference on a seed is then
//! free of the demand's luck, and the paired difference is far tighter than the difference of
//! two means:
//!
//! | figure | definition |
//! |---|---|
//! | paired difference | d_s = a_s - b_s on every seed s both ran; its mean d̄ over the n seeds |
//! | standard error | sd(d) / sqrt(n) |
//! | 95 % interval | d̄ ± t_{0.975, n-1} sd(d) / sqrt(n) (Student's t) |
//! | unpaired | ā - b̄ with the Welch standard error sqrt(var(a)/n_a + var(b)/n_b), for comparison |
//! | share better | the share of seeds with d_s > 0 |
//!
//! A difference whose interval contains 0 is a tie ([`Verdict::Tie`]); with one seed there is no
//! spread and no interval ([`Verdict::OneSeed`]).

use std::fmt;

use statrs::distribution::{ContinuousCDF, StudentsT};

/// Mean and sample standard deviation (0 for one value) of the finite values of `xs`; `None`
/// when there are none.
pub fn mean_sd(xs: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    let v: Vec<f64> = xs.into_iter().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = if v.len() > 1 { (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() } else { 0.0 };
    Some((mean, sd))
}

/// Improvement of `x` over `base` in percent.
pub fn improvement_pct(x: f64, base: f64) -> f64 {
    100.0 * (x - base) / base
}

/// The 0.975 quantile of Student's t with `df` degrees of freedom (the half-width factor of a
/// 95 % interval); NaN for no degree of freedom.
pub fn t975(df: usize) -> f64 {
    if df == 0 {
        return f64::NAN;
    }
    StudentsT::new(0.0, 1.0, df as f64).map_or(f64::NAN, |t| t.inverse_cdf(0.975))
}

/// What a paired comparison says of a - b.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The 95 % interval lies above 0.
    Higher,
    /// The 95 % interval lies below 0.
    Lower,
    /// The 95 % interval contains 0.
    Tie,
    /// One seed: no spread, no interval.
    OneSeed,
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Verdict::Higher => "higher",
            Verdict::Lower => "lower",
            Verdict::Tie => "tie",
            Verdict::OneSeed => "one seed",
        })
    }
}

/// The paired comparison of a - b over the seeds both have (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Paired {
    /// Seeds in the comparison.
    pub n: usize,
    /// Mean paired difference.
    pub mean: f64,
    /// Its standard error (NaN for one seed).
    pub se: f64,
    /// The 95 % interval (NaN for one seed).
    pub low: f64,
    pub high: f64,
    /// ā - b̄ and the Welch 95 % half-width of the same seeds taken unpaired (NaN for one seed).
    pub unpaired_mean: f64,
    pub unpaired_half_width: f64,
    /// Share of the seeds with a_s > b_s.
    pub share_higher: f64,
}

impl Paired {
    /// Compare `a` and `b`, given as (seed, value); only seeds present in both with finite
    /// values count. None without a common seed.
    pub fn of(a: &[(u64, f64)], b: &[(u64, f64)]) -> Option<Paired> {
        let mut pairs: Vec<(u64, f64, f64)> = a
            .iter()
            .filter(|x| x.1.is_finite())
            .filter_map(|&(s, x)| b.iter().find(|y| y.0 == s && y.1.is_finite()).map(|&(_, y)| (s, x, y)))
            .collect();
        pairs.sort_by_key(|p| p.0);
        pairs.dedup_by_key(|p| p.0);
        let n = pairs.len();
        let (mean, sd) = mean_sd(pairs.iter().map(|p| p.1 - p.2))?;
        let (ma, sa) = mean_sd(pairs.iter().map(|p| p.1))?;
        let (mb, sb) = mean_sd(pairs.iter().map(|p| p.2))?;
        let share_higher = pairs.iter().filter(|p| p.1 > p.2).count() as f64 / n as f64;
        let nf = n as f64;
        let (se, half, unpaired_half_width) = if n > 1 {
            let se = sd / nf.sqrt();
            let welch = (sa * sa / nf + sb * sb / nf).sqrt();
            // Welch-Satterthwaite degrees of freedom for the unpaired interval.
            let df = if welch > 0.0 {
                welch.powi(4) / ((sa * sa / nf).powi(2) / (nf - 1.0) + (sb * sb / nf).powi(2) / (nf - 1.0))
            } else {
                nf - 1.0
            };
            let t_welch = StudentsT::new(0.0, 1.0, df.max(1.0)).map_or(f64::NAN, |t| t.inverse_cdf(0.975));
            (se, t975(n - 1) * se, t_welch * welch)
        } else {
            (f64::NAN, f64::NAN, f64::NAN)
        };
        Some(Paired {
            n,
            mean,
            se,
            low: mean - half,
            high: mean + half,
            unpaired_mean: ma - mb,
            unpaired_half_width,
            share_higher,
        })
    }

    /// Whether the interval separates a from b.
    pub fn verdict(&self) -> Verdict {
        if self.n < 2 || !self.low.is_finite() {
            Verdict::OneSeed
        } else if self.low > 0.0 {
            Verdict::Higher
        } else if self.high < 0.0 {
            Verdict::Lower
        } else {
            Verdict::Tie
        }
    }

    /// "+12.3 [+4.1, +20.5]" (one seed: "+12.3, one seed"), with `digits` decimals.
    pub fn display(&self, digits: usize) -> String {
        if self.verdict() == Verdict::OneSeed {
            format!("{:+.digits$} (one seed)", self.mean)
        } else {
            format!("{:+.digits$} [{:+.digits$}, {:+.digits$}]", self.mean, self.low, self.high)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paired_interval_matches_a_hand_computed_case() {
        // a - b on seeds 1..4: 2, 4, 3, 5 -> mean 3.5, sd sqrt(5/3) = 1.290994, se 0.645497,
        // t_{0.975, 3} = 3.182446: interval 3.5 ± 2.054260.
        let a = [(1, 12.0), (2, 14.0), (3, 13.0), (4, 15.0)];
        let b = [(4, 10.0), (3, 10.0), (2, 10.0), (1, 10.0), (9, 99.0)];
        let p = Paired::of(&a, &b).unwrap();
        assert_eq!(p.n, 4);
        assert!((p.mean - 3.5).abs() < 1e-12);
        assert!((p.se - 0.645_497_224).abs() < 1e-8, "{}", p.se);
        assert!((t975(3) - 3.182_446_305).abs() < 1e-6, "{}", t975(3));
        assert!((p.low - (3.5 - 2.054_260)).abs() < 1e-5 && (p.high - (3.5 + 2.054_260)).abs() < 1e-5);
        assert_eq!(p.verdict(), Verdict::Higher);
        assert_eq!(p.share_higher, 1.0);
        // Unpaired: b has no spread, so Welch's se is sd(a) / 2 with 3 degrees of freedom.
        assert!((p.unpaired_mean - 3.5).abs() < 1e-12);
        assert!((p.unpaired_half_width - 2.054_260).abs() < 1e-5, "{}", p.unpaired_half_width);
        // Textbook quantiles: t_{0.975, 1} = 12.706, t_{0.975, 19} = 2.093, large df -> 1.960.
        assert!((t975(1) - 12.706_2).abs() < 1e-3);
        assert!((t975(19) - 2.093_0).abs() < 1e-3);
        assert!((t975(100_000) - 1.960).abs() < 1e-3);
    }

    #[test]
    fn an_interval_containing_zero_is_a_tie() {
        // Differences 1, -1, 2, -2: mean 0.
        let a = [(1, 1.0), (2, -1.0), (3, 2.0), (4, -2.0)];
        let b = [(1, 0.0), (2, 0.0), (3, 0.0), (4, 0.0)];
        let p = Paired::of(&a, &b).unwrap();
        assert_eq!(p.verdict(), Verdict::Tie);
        assert!(p.low < 0.0 && p.high > 0.0);
        assert_eq!(p.share_higher, 0.5);
        // Equal values on every seed: no spread, a tie rather than a violation.
        let same = Paired::of(&[(1, 2069.0), (2, 2069.0)], &[(1, 2069.0), (2, 2069.0)]).unwrap();
        assert_eq!(same.verdict(), Verdict::Tie);
        // One seed: no interval.
        let one = Paired::of(&[(7, 3.0)], &[(7, 1.0)]).unwrap();
        assert_eq!(one.verdict(), Verdict::OneSeed);
        assert_eq!(one.display(1), "+2.0 (one seed)");
        assert!(Paired::of(&[(1, 1.0)], &[(2, 1.0)]).is_none(), "no common seed");
    }
}
