//! The study's tables, heat map and report, from the records this build made.
//!
//! Per CAV share and lever, each measure's paired difference from action 0 over the seeds both
//! have ([`weave_sim::stats::Paired`]: mean and 95 % Student interval), the per-seed differences
//! of the correct-exit flow beside it, and the breakdown shares of the lever and of action 0.
//! `leverage.csv` holds every number, `cases.csv` every case, `heat_map.{png,svg}` the mean
//! correct-exit-flow difference per lever and share, and `README.md` the tables.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use weave_sim::stats::{Paired, Verdict};

use super::case::{self, Case, CaseRecord};
use super::lever::Lever;
use super::spec::LeverageSpec;
use crate::error::Result;
use crate::heat_map::{self, HeatMap};
use crate::report::write_csv;

/// A measure of a case, by name.
type Measure = (&'static str, &'static str, fn(&CaseRecord) -> f64);

/// The measures the study compares, with their units.
pub const MEASURES: [Measure; 7] = [
    ("correct_exit_flow", "veh/(lane h)", |r| r.correct_exit_flow),
    ("exit_flow", "veh/(lane h)", |r| r.exit_flow),
    ("speed_kmh", "km/h", |r| r.speed_kmh),
    ("total_time_spent_veh_h", "veh h", |r| r.total_time_spent_veh_h),
    ("misses_hv", "vehicles", |r| r.misses_hv as f64),
    ("misses_cav", "vehicles", |r| r.misses_cav as f64),
    ("episode_return", "", |r| r.episode_return),
];

/// Paired seeds a lever needs before it can clear the noise floor.
pub const MIN_SEEDS_TO_CLEAR: usize = 3;

/// One lever at one share against action 0.
#[derive(Clone, Debug)]
pub struct LeverRow {
    pub penetration: f64,
    pub lever: Lever,
    /// Paired difference lever - action 0 of each of [`MEASURES`] (None without a common seed).
    pub diffs: Vec<Option<Paired>>,
    /// Per-seed correct-exit-flow differences, by seed.
    pub per_seed: Vec<(u64, f64)>,
    /// Shares of the paired seeds on which the lever and action 0 broke down.
    pub breakdown_share: f64,
    pub breakdown_share_zero: f64,
    /// The interval excludes 0 and the mean lies outside the noise patterns' range.
    pub clears: bool,
}

/// The rows of the study from `records` (this build's, by case key).
pub fn rows(spec: &LeverageSpec, records: &BTreeMap<String, CaseRecord>) -> Vec<LeverRow> {
    let levers = Lever::all(spec);
    let mut out = Vec::new();
    for &p in &spec.penetrations {
        let of = |lever: Lever| -> Vec<&CaseRecord> {
            spec.seeds.iter().filter_map(|&seed| records.get(&Case { lever, penetration: p, seed }.key())).collect()
        };
        let zero = of(Lever::Zero);
        let mut at_share: Vec<LeverRow> = Vec::new();
        for &lever in levers.iter().filter(|l| **l != Lever::Zero) {
            let mine = of(lever);
            let keyed =
                |rs: &[&CaseRecord], f: fn(&CaseRecord) -> f64| rs.iter().map(|r| (r.seed, f(r))).collect::<Vec<_>>();
            let diffs = MEASURES.iter().map(|m| Paired::of(&keyed(&mine, m.2), &keyed(&zero, m.2))).collect();
            let paired: Vec<(&CaseRecord, &CaseRecord)> =
                mine.iter().filter_map(|a| zero.iter().find(|b| b.seed == a.seed).map(|b| (*a, *b))).collect();
            let share = |f: fn(&(&CaseRecord, &CaseRecord)) -> bool| {
                paired.iter().filter(|x| f(x)).count() as f64 / paired.len().max(1) as f64
            };
            at_share.push(LeverRow {
                penetration: p,
                lever,
                diffs,
                per_seed: paired.iter().map(|(a, b)| (a.seed, a.correct_exit_flow - b.correct_exit_flow)).collect(),
                breakdown_share: share(|x| x.0.breakdown),
                breakdown_share_zero: share(|x| x.1.breakdown),
                clears: false,
            });
        }
        // The noise floor of this share: the range of the noise patterns' mean differences.
        let noise: Vec<f64> =
            at_share.iter().filter(|r| r.lever.is_noise()).filter_map(|r| r.diffs[0].map(|d| d.mean)).collect();
        let (lo, hi) = noise.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        // At least three seeds: the flows come in steps of a few veh/(lane h), and two seeds
        // with the same difference give an interval of zero width.
        for r in at_share.iter_mut().filter(|r| !r.lever.is_noise()) {
            r.clears = r.diffs[0].is_some_and(|d| {
                d.n >= MIN_SEEDS_TO_CLEAR
                    && matches!(d.verdict(), Verdict::Higher | Verdict::Lower)
                    && (noise.is_empty() || d.mean < lo || d.mean > hi)
            });
        }
        out.extend(at_share);
    }
    out
}

/// Write `leverage.csv`, `cases.csv`, the heat map and `README.md` under `root` from the records
/// of `all` whose fingerprint is the one this build computes (`fingerprints`, in the order of
/// `all`); the README's path.
pub fn write(spec: &LeverageSpec, root: &Path, all: &[Case], fingerprints: &[String]) -> Result<PathBuf> {
    let mut records = BTreeMap::new();
    let mut stale = 0;
    for (c, fp) in all.iter().zip(fingerprints) {
        match case::read(root, c)? {
            Some(r) if &r.fingerprint == fp => {
                records.insert(c.key(), r);
            }
            Some(_) => stale += 1,
            None => {}
        }
    }
    let rows = rows(spec, &records);
    write_cases(root, &records)?;
    write_table(root, &rows)?;
    let map = heat(spec, &rows);
    let figure = if rows.iter().any(|r| r.diffs[0].is_some()) {
        heat_map::draw(&map, &root.join("heat_map"))?;
        true
    } else {
        false
    };
    let readme = root.join("README.md");
    let text = markdown(spec, &rows, records.len(), all.len(), stale, figure);
    weave_sim::output::write_atomic(&readme, text.as_bytes()).map_err(|e| crate::ExperimentError::io(&readme, e))?;
    Ok(readme)
}

fn write_cases(root: &Path, records: &BTreeMap<String, CaseRecord>) -> Result<()> {
    let header = [
        "lever",
        "penetration",
        "seed",
        "correct_exit_flow",
        "exit_flow",
        "speed_kmh",
        "total_time_spent_veh_h",
        "misses_hv",
        "misses_cav",
        "breakdown",
        "episode_return",
        "collisions",
        "wall_s",
    ];
    let rows: Vec<Vec<String>> = records
        .values()
        .map(|r| {
            vec![
                r.lever.clone(),
                r.penetration.to_string(),
                r.seed.to_string(),
                format!("{:.2}", r.correct_exit_flow),
                format!("{:.2}", r.exit_flow),
                format!("{:.3}", r.speed_kmh),
                format!("{:.3}", r.total_time_spent_veh_h),
                r.misses_hv.to_string(),
                r.misses_cav.to_string(),
                r.breakdown.to_string(),
                format!("{:.3}", r.episode_return),
                r.collisions.to_string(),
                format!("{:.1}", r.wall_s),
            ]
        })
        .collect();
    write_csv(&root.join("cases.csv"), &header, &rows)
}

fn write_table(root: &Path, rows: &[LeverRow]) -> Result<()> {
    let mut header: Vec<String> = vec!["penetration".into(), "lever".into(), "seeds".into()];
    for m in MEASURES {
        header.extend([format!("{}_diff", m.0), format!("{}_low", m.0), format!("{}_high", m.0)]);
    }
    header.extend(["breakdown_share".into(), "breakdown_share_zero".into(), "clears_noise_floor".into()]);
    let num = |x: f64| if x.is_finite() { format!("{x:.3}") } else { String::new() };
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let mut v = vec![r.penetration.to_string(), r.lever.name(), r.diffs[0].map_or(0, |d| d.n).to_string()];
            for d in &r.diffs {
                match d {
                    Some(d) => v.extend([num(d.mean), num(d.low), num(d.high)]),
                    None => v.extend([String::new(), String::new(), String::new()]),
                }
            }
            v.extend([num(r.breakdown_share), num(r.breakdown_share_zero), r.clears.to_string()]);
            v
        })
        .collect();
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    write_csv(&root.join("leverage.csv"), &header, &body)
}

/// The heat map: levers down, shares across, the mean correct-exit-flow difference.
fn heat(spec: &LeverageSpec, rows: &[LeverRow]) -> HeatMap {
    let levers: Vec<Lever> = Lever::all(spec).into_iter().filter(|l| *l != Lever::Zero).collect();
    let cell = |l: &Lever, p: f64| rows.iter().find(|r| r.lever == *l && r.penetration == p);
    HeatMap {
        title: "Correct-exit flow, lever - action 0 [veh/(lane h)]".into(),
        x_label: "CAV share".into(),
        columns: spec.penetrations.iter().map(|p| format!("{:.0} %", p * 100.0)).collect(),
        rows: levers.iter().map(Lever::name).collect(),
        values: levers
            .iter()
            .map(|l| {
                spec.penetrations
                    .iter()
                    .map(|&p| cell(l, p).and_then(|r| r.diffs[0]).map_or(f64::NAN, |d| d.mean))
                    .collect()
            })
            .collect(),
        marked: levers
            .iter()
            .map(|l| spec.penetrations.iter().map(|&p| cell(l, p).is_some_and(|r| r.clears)).collect())
            .collect(),
        note: "* clears the noise floor (3+ seeds, interval excludes 0, mean outside the noise patterns' range)".into(),
    }
}

fn markdown(spec: &LeverageSpec, rows: &[LeverRow], have: usize, total: usize, stale: usize, figure: bool) -> String {
    // The paper's action holds the five weights; the extended one adds three traffic levers,
    // which act by their action value (the lever's name gives the factor it makes).
    let extended = spec.env.upper.action == weave_control::upper::ActionKind::Extended;
    let (title, levers) = if extended {
        (
            "constant actions of the extended action against action 0",
            "each of the components named in `leverage.toml` alone at the action values",
        )
    } else {
        (
            "constant MPC weights against the conventional ones",
            "each weight alone at 10^d times its conventional value for d in",
        )
    };
    let mut s = format!("# Leverage study: {title}\n\n");
    let _ = writeln!(
        s,
        "Scenario `{}`; CAV shares {}; seeds {}; {levers} {}; \
         {} noise patterns of +-{} per cell and component. Every lever is paired with action 0 on the same seeds; \
         intervals are 95 % (Student). A lever clears the noise floor (**yes**) where, on at least three seeds, \
         the interval of its correct-exit-flow difference excludes 0 and its mean lies outside the noise \
         patterns' range. Settings: \
         `leverage.toml`; every number: `leverage.csv`; every case: `cases.csv`.\n",
        spec.scenario,
        crate::report::listed(&spec.penetrations),
        crate::report::listed(&spec.seeds),
        crate::report::listed(&spec.decades),
        spec.noise_patterns,
        spec.noise_amplitude,
    );
    let _ = writeln!(s, "Cases made by this build: {have} of {total}.");
    if stale > 0 {
        let _ = writeln!(
            s,
            "\n**{stale} records were made by another build and are left out** (rerun the study to remake them)."
        );
    }
    if figure {
        s.push_str("\n![heat map](heat_map.png)\n");
    }
    let fmt = |d: &Option<Paired>, digits: usize| d.map_or("-".to_string(), |d| d.display(digits));
    for &p in &spec.penetrations {
        let _ = writeln!(s, "\n## {:.0} % CAVs\n", p * 100.0);
        let zero_breakdowns = rows.iter().find(|r| r.penetration == p).map_or(f64::NAN, |r| r.breakdown_share_zero);
        let _ = writeln!(s, "Action 0 broke down on {:.0} % of the seeds.\n", 100.0 * zero_breakdowns);
        s.push_str(
            "| lever | correct-exit flow | per seed | exit flow | speed [km/h] | TTS [veh h] | misses HV | misses CAV | \
             return | breakdowns | clears |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        for r in rows.iter().filter(|r| r.penetration == p) {
            let per_seed: Vec<String> = r.per_seed.iter().map(|(_, d)| format!("{d:+.0}")).collect();
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0} % | {} |",
                r.lever.name(),
                fmt(&r.diffs[0], 1),
                per_seed.join(" "),
                fmt(&r.diffs[1], 1),
                fmt(&r.diffs[2], 2),
                fmt(&r.diffs[3], 2),
                fmt(&r.diffs[4], 1),
                fmt(&r.diffs[5], 1),
                fmt(&r.diffs[6], 1),
                100.0 * r.breakdown_share,
                if r.lever.is_noise() {
                    "(noise)"
                } else if r.clears {
                    "**yes**"
                } else {
                    "no"
                },
            );
        }
    }
    s
}
