//! Paired comparisons of benchmarks on the same seeds ([`crate::stats::Paired`]): each
//! benchmark's paired difference from a reference (the MPC at the same rate, HDM at 0 %), the
//! markdown tables of those differences, and the paper's ordering checked with intervals.

use std::fmt::Write as _;

use crate::benchmarks::Benchmark;
use crate::measures::{Measure, COMPARED};
use crate::runner::RunResult;
use crate::stats::{Paired, Verdict};

/// (seed, value of `key`) of the runs of `b` at rate `p` in `results`.
pub fn per_seed(results: &[RunResult], b: Benchmark, p: f64, key: &str) -> Vec<(u64, f64)> {
    results
        .iter()
        .filter(|r| r.spec.benchmark == b && (r.spec.penetration - p).abs() < 1e-9)
        .map(|r| (r.spec.seed, r.num(key)))
        .collect()
}

/// The paired difference of `key` between `(b, p)` and `reference` (a benchmark and its rate).
pub fn paired(results: &[RunResult], b: Benchmark, p: f64, reference: (Benchmark, f64), key: &str) -> Option<Paired> {
    Paired::of(&per_seed(results, b, p, key), &per_seed(results, reference.0, reference.1, key))
}

/// A markdown table of the paired differences of every measure of [`COMPARED`] between each
/// (benchmark, rate) of `cells` and `reference(rate)` (cells without a reference, or the
/// reference itself, are left out); empty when no cell has one.
pub fn paired_table(
    results: &[RunResult],
    cells: &[(f64, Benchmark)],
    reference_label: &str,
    reference: impl Fn(f64) -> Option<(Benchmark, f64)>,
) -> String {
    let mut body = String::new();
    for &(p, b) in cells {
        let Some(r) = reference(p) else { continue };
        if r == (b, p) || b.not_built().is_some() {
            continue;
        }
        let diffs: Vec<Option<Paired>> = COMPARED.iter().map(|m| paired(results, b, p, r, m.key)).collect();
        let Some(n) = diffs.iter().flatten().map(|d| d.n).max() else { continue };
        let _ = write!(body, "| {:.0} % | {b} | {n} |", 100.0 * p);
        for (m, d) in COMPARED.iter().zip(&diffs) {
            let _ = write!(body, " {} |", d.map(|d| cell_text(&d, m)).unwrap_or_else(|| "-".into()));
        }
        body.push('\n');
    }
    if body.is_empty() {
        return body;
    }
    let mut md = format!(
        "Paired difference from {reference_label} on the same seeds (benchmark minus reference): mean \
         [95 % interval]; a **tie** where the interval contains 0.\n\n| penetration | benchmark | seeds |"
    );
    for m in COMPARED {
        let _ = write!(md, " {} |", m.label);
    }
    md.push_str("\n|---|---|---|");
    md.push_str(&"---|".repeat(COMPARED.len()));
    md.push('\n');
    md + &body
}

/// The text of one paired difference: the mean, its interval, and "tie" where it holds 0.
pub fn cell_text(d: &Paired, m: &Measure) -> String {
    let s = d.display(m.digits);
    if d.verdict() == Verdict::Tie {
        format!("{s} tie")
    } else {
        s
    }
}

/// The paper's ordering (HDM < HLC-L < HLC-G < MPC < Bi-Level-L < Bi-Level-G) at rate `p` in the
/// measure `key`, among the benchmarks with runs (HDM at 0 % as the reference), checked pair by
/// pair of neighbours in that order with the paired difference on the seeds both ran: each pair
/// reads `A < B` (B's interval above A's), `A ~ B` (a tie), `A > B` (the ordering broken) or,
/// with one seed, the two values. Returns whether no pair breaks it and the pairs' texts.
pub fn ordering(results: &[RunResult], p: f64, key: &str, digits: usize) -> (bool, Vec<String>) {
    let mut ran: Vec<(Benchmark, f64)> = Benchmark::PAPER
        .into_iter()
        .map(|b| (b, if b == Benchmark::Hdm { 0.0 } else { p }))
        .filter(|&(b, q)| per_seed(results, b, q, key).iter().any(|x| x.1.is_finite()))
        .collect();
    ran.sort_by_key(|x| x.0.rank());
    let mut holds = true;
    let mut pairs = Vec::new();
    for w in ran.windows(2) {
        let ((a, pa), (b, pb)) = (w[0], w[1]);
        let Some(d) = paired(results, b, pb, (a, pa), key) else { continue };
        let text = match d.verdict() {
            Verdict::Higher => format!("{a} < {b} ({})", d.display(digits)),
            Verdict::Tie => format!("{a} ~ {b} (tie: {})", d.display(digits)),
            Verdict::Lower => {
                holds = false;
                format!("{a} > {b} ({})", d.display(digits))
            }
            Verdict::OneSeed => {
                let ok = d.mean > 0.0;
                holds &= ok;
                format!("{a} {} {b} ({}, no interval)", if ok { "<" } else { ">=" }, d.display(digits))
            }
        };
        pairs.push(text);
    }
    (holds, pairs)
}
