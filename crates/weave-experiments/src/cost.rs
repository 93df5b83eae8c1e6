//! What the unfinished runs of a reproduction will cost, estimated from the finished ones.
//!
//! A full reproduction spans several working sessions; `weave reproduce --status` says how much
//! run time is left so that a researcher can plan them. Each unfinished run is priced at the
//! median `wall_seconds` (from its `timings.json`) of the finished runs of its kind: the same
//! run key with any seed, that is the same scenario, benchmark, penetration rate and overrides
//! (duration, demand level, cells, settings). Where its kind has no finished run yet, the runs
//! of its rate stand in (same scenario, benchmark and rate, any overrides: for a capacity run,
//! the other demand levels); where that has none either, the run is counted as unestimated.
//!
//! The median, not the mean: a run made while the machine was paused or shared keeps its
//! inflated wall time, and one such run must not move the estimate. The sum is run time; with
//! `jobs` runs at once the wall time left is about the sum over `jobs`, as long as the jobs are
//! of similar length.

use std::collections::HashMap;

use crate::grid::RunSpec;
use crate::runner::Runner;

/// Run key without its seed: `SCENARIO/BENCHMARK/pP/s7-q5000` -> `SCENARIO/BENCHMARK/pP/-q5000`.
fn kind(key: &str) -> String {
    let (rate, last) = key.rsplit_once('/').unwrap_or(("", key));
    let rest = last.strip_prefix('s').unwrap_or(last).trim_start_matches(|c: char| c.is_ascii_digit());
    format!("{rate}/{rest}")
}

/// Run key without its seed and overrides: `SCENARIO/BENCHMARK/pP`.
fn rate(key: &str) -> &str {
    key.rsplit_once('/').map_or("", |(r, _)| r)
}

fn median(xs: &mut [f64]) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    if n % 2 == 1 {
        xs[n / 2]
    } else {
        0.5 * (xs[n / 2 - 1] + xs[n / 2])
    }
}

/// Median wall time of the finished runs, by kind and by rate.
#[derive(Clone, Debug, Default)]
pub struct RunCosts {
    by_kind: HashMap<String, f64>,
    by_rate: HashMap<String, f64>,
    /// Wall time of each finished run, by key.
    by_key: HashMap<String, f64>,
}

/// The estimate for a set of unfinished runs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Estimate {
    /// Summed run time of the runs that have an estimate [s].
    pub run_s: f64,
    /// Runs with no finished run of their kind or rate to price them.
    pub unestimated: usize,
}

impl RunCosts {
    /// Read the `timings.json` of every run among `runs` that has its metrics (a run without one,
    /// or with one that does not parse, is left out); only the finished ones count as spent.
    pub fn from_finished(runner: &Runner, runs: &[RunSpec]) -> Self {
        let mut kinds: HashMap<String, Vec<f64>> = HashMap::new();
        let mut rates: HashMap<String, Vec<f64>> = HashMap::new();
        let mut by_key = HashMap::new();
        let mut seen = std::collections::HashSet::new();
        for r in runs {
            let key = r.key();
            // A stale run (made by other settings, `Runner::is_finished`) still prices its kind.
            if !runner.has_metrics(r) || !seen.insert(key.clone()) {
                continue;
            }
            let Ok(text) = std::fs::read_to_string(runner.run_dir(r).join("timings.json")) else { continue };
            let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else { continue };
            let Some(wall) = v.get("wall_seconds").and_then(serde_json::Value::as_f64) else { continue };
            kinds.entry(kind(&key)).or_default().push(wall);
            rates.entry(rate(&key).to_string()).or_default().push(wall);
            if runner.is_finished(r) {
                by_key.insert(key, wall);
            }
        }
        let med = |m: HashMap<String, Vec<f64>>| m.into_iter().map(|(k, mut v)| (k, median(&mut v))).collect();
        RunCosts { by_kind: med(kinds), by_rate: med(rates), by_key }
    }

    /// Estimated run time of one run [s], if any finished run can price it.
    pub fn of(&self, r: &RunSpec) -> Option<f64> {
        let key = r.key();
        self.by_kind.get(&kind(&key)).or_else(|| self.by_rate.get(rate(&key))).copied()
    }

    /// The run time the finished runs among `runs` took, by their own `wall_seconds` (each key
    /// once) [s], and how many finished runs that is. It includes whatever slowed a run down
    /// (pauses, other work on the machine): what the reproduction cost, not what it needs.
    pub fn spent<'a>(&self, runs: impl IntoIterator<Item = &'a RunSpec>) -> (f64, usize) {
        let mut seen = std::collections::HashSet::new();
        runs.into_iter()
            .filter_map(|r| {
                let key = r.key();
                let wall = *self.by_key.get(&key)?;
                seen.insert(key).then_some(wall)
            })
            .fold((0.0, 0), |(s, n), w| (s + w, n + 1))
    }

    /// The estimate for `runs` (each distinct key counted once).
    pub fn estimate<'a>(&self, runs: impl IntoIterator<Item = &'a RunSpec>) -> Estimate {
        let mut seen = std::collections::HashSet::new();
        let mut e = Estimate::default();
        for r in runs {
            if !seen.insert(r.key()) {
                continue;
            }
            match self.of(r) {
                Some(s) => e.run_s += s,
                None => e.unestimated += 1,
            }
        }
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_kind_is_the_key_without_its_seed_and_a_rate_also_without_the_overrides() {
        assert_eq!(kind("basel-peak/mpc/p0.60/s12-q5000"), "basel-peak/mpc/p0.60/-q5000");
        assert_eq!(kind("basel-peak/mpc/p0.60/s3"), "basel-peak/mpc/p0.60/");
        assert_eq!(kind("basel/hdm/p0.00/s101-d30-w20"), kind("basel/hdm/p0.00/s7-d30-w20"));
        assert_ne!(kind("basel/hdm/p0.00/s1-q5000"), kind("basel/hdm/p0.00/s1-q6000"));
        assert_eq!(rate("basel-peak/mpc/p0.60/s12-q5000"), "basel-peak/mpc/p0.60");
    }

    #[test]
    fn the_median_ignores_one_inflated_run() {
        assert_eq!(median(&mut [60.0, 62.0, 5000.0]), 62.0);
        assert_eq!(median(&mut [60.0, 64.0]), 62.0);
    }
}
