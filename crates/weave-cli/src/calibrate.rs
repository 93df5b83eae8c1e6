//! `weave calibrate`: the human-driven baseline over many seeds beside the paper's 0 % row.
//!
//! Every seed runs the scenario with HVs only (penetration 0, the HDM controller) in parallel on
//! rayon's pool. The table lists per seed the space-mean speed, the exit flow, the misses and
//! their share of the weaving vehicles, and the breakdown with its capacity drop
//! (`weave_sim::capacity`); the summary gives mean and sample standard deviation, and checks the
//! calibration targets of `docs/scenario.md`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args;
use rayon::prelude::*;
use weave_sim::output::write_atomic;
use weave_sim::{Metrics, Simulation};

/// The paper's HDM row at 0 % penetration (Yan, Liang, Yang, arXiv 2403.16225, Table II).
pub const PAPER_SPEED_KMH: f64 = 55.45;
/// Exit flow of that row [veh/(lane h)].
pub const PAPER_EXIT_FLOW: f64 = 1663.0;
/// Largest relative deviation of the seed means from the paper's row.
pub const TOLERANCE: f64 = 0.05;
/// Band of the capacity drop that counts as a breakdown of the expected kind [-].
pub const DROP_BAND: (f64, f64) = (0.03, 0.20);
/// Largest share of the weaving vehicles that may miss their exit [-].
pub const MAX_MISS_SHARE: f64 = 0.10;

#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// Scenario TOML file (default: the built-in Basel scenario).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Seeds: a range `101-120`, a list `1,2,3`, or both `1-5,9`.
    #[arg(long, default_value = "101-120")]
    pub seeds: String,
    /// Measured duration after the warm-up [s] (overrides the scenario).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Also write calibration.csv and calibration.md into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Parse `101-120`, `1,2,3` or `1-5,9` into a sorted list without repeats.
pub fn parse_seeds(text: &str) -> Result<Vec<u64>> {
    let mut seeds = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let parse = |s: &str| s.trim().parse::<u64>().with_context(|| format!("--seeds: `{s}` is not a seed"));
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (parse(a)?, parse(b)?);
                if b < a || b - a > 10_000 {
                    bail!("--seeds: range `{part}` must go upward and hold at most 10001 seeds");
                }
                seeds.extend(a..=b);
            }
            None => seeds.push(parse(part)?),
        }
    }
    seeds.sort_unstable();
    seeds.dedup();
    if seeds.is_empty() {
        bail!("--seeds: no seed given");
    }
    Ok(seeds)
}

/// Mean and sample standard deviation (0 for one value).
fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = if x.len() > 1 { x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (m, var.sqrt())
}

fn drop_text(m: &Metrics) -> (String, String, String) {
    match &m.capacity {
        Some(c) => (
            format!("{:.0}", c.breakdown_time_s),
            format!("{:.0} / {:.0}", c.pre_breakdown_flow_veh_per_lane_h, c.discharge_flow_veh_per_lane_h),
            format!("{:.1}", 100.0 * c.capacity_drop),
        ),
        None => ("-".into(), "-".into(), "-".into()),
    }
}

/// The markdown report: one row per seed, the summary, the paper's row and the target checks.
pub fn report(runs: &[Metrics]) -> String {
    let mut s = String::new();
    s.push_str("| seed | speed km/h | exit flow veh/(lane h) | misses | weaving vehicles | miss share % | breakdown t s | pre / discharge flow | capacity drop % | collisions |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
    for m in runs {
        let (t, flows, drop) = drop_text(m);
        s.push_str(&format!(
            "| {} | {:.2} | {:.0} | {} | {} | {:.1} | {} | {} | {} | {} |\n",
            m.seed,
            m.space_mean_speed_kmh,
            m.exit_flow_veh_per_lane_h,
            m.misses,
            m.weaving_vehicles,
            100.0 * m.miss_share,
            t,
            flows,
            drop,
            m.collisions
        ));
    }
    let col = |f: fn(&Metrics) -> f64| mean_sd(&runs.iter().map(f).collect::<Vec<_>>());
    let speed = col(|m| m.space_mean_speed_kmh);
    let flow = col(|m| m.exit_flow_veh_per_lane_h);
    let misses = col(|m| m.misses as f64);
    let share = col(|m| m.miss_share);
    let drops: Vec<f64> = runs.iter().filter_map(|m| m.capacity.map(|c| c.capacity_drop)).collect();
    let in_band = drops.iter().filter(|&&d| (DROP_BAND.0..=DROP_BAND.1).contains(&d)).count();
    let drop = if drops.is_empty() { (f64::NAN, f64::NAN) } else { mean_sd(&drops) };
    let collisions: u64 = runs.iter().map(|m| m.collisions).sum();
    s.push_str(&format!(
        "| mean +- sd | {:.2} +- {:.2} | {:.0} +- {:.0} | {:.0} +- {:.0} | | {:.1} +- {:.1} | {} of {} broke down | | {:.1} +- {:.1} | {} |\n",
        speed.0,
        speed.1,
        flow.0,
        flow.1,
        misses.0,
        misses.1,
        100.0 * share.0,
        100.0 * share.1,
        drops.len(),
        runs.len(),
        100.0 * drop.0,
        100.0 * drop.1,
        collisions
    ));
    s.push_str(&format!("| paper (HDM, 0 %) | {PAPER_SPEED_KMH:.2} | {PAPER_EXIT_FLOW:.0} | | | | | | | |\n\n"));
    let dev = |ours: f64, paper: f64| (ours - paper) / paper;
    let verdict = |ok: bool| if ok { "met" } else { "NOT met" };
    let (ds, df) = (dev(speed.0, PAPER_SPEED_KMH), dev(flow.0, PAPER_EXIT_FLOW));
    s.push_str(&format!(
        "- speed {:+.1} % from the paper (target within {:.0} %): {}\n",
        100.0 * ds,
        100.0 * TOLERANCE,
        verdict(ds.abs() <= TOLERANCE)
    ));
    s.push_str(&format!(
        "- exit flow {:+.1} % from the paper (target within {:.0} %): {}\n",
        100.0 * df,
        100.0 * TOLERANCE,
        verdict(df.abs() <= TOLERANCE)
    ));
    let need = runs.len().saturating_sub(runs.len() / 5).max(1);
    s.push_str(&format!(
        "- capacity drop in {:.0}-{:.0} % in {} of {} seeds (target at least {}): {}\n",
        100.0 * DROP_BAND.0,
        100.0 * DROP_BAND.1,
        in_band,
        runs.len(),
        need,
        verdict(in_band >= need)
    ));
    let worst_share = runs.iter().map(|m| m.miss_share).fold(0.0, f64::max);
    s.push_str(&format!(
        "- miss share mean {:.1} %, worst seed {:.1} % (target at most {:.0} %): {}\n",
        100.0 * share.0,
        100.0 * worst_share,
        100.0 * MAX_MISS_SHARE,
        verdict(share.0 <= MAX_MISS_SHARE)
    ));
    let conserved = runs.iter().all(|m| m.arrived == m.departed + m.in_network_end + m.queued_end);
    s.push_str(&format!(
        "- collisions {collisions}, vehicles conserved in every run: {}\n",
        verdict(collisions == 0 && conserved)
    ));
    s
}

fn csv_text(runs: &[Metrics]) -> String {
    let mut s = String::from(
        "seed,space_mean_speed_kmh,exit_flow_veh_per_lane_h,misses,weaving_vehicles,miss_share,breakdown_time_s,pre_breakdown_flow,discharge_flow,capacity_drop,collisions,queued_end\n",
    );
    for m in runs {
        let c = m.capacity;
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.6}"));
        s.push_str(&format!(
            "{},{:.6},{:.6},{},{},{:.6},{},{},{},{},{},{}\n",
            m.seed,
            m.space_mean_speed_kmh,
            m.exit_flow_veh_per_lane_h,
            m.misses,
            m.weaving_vehicles,
            m.miss_share,
            opt(c.map(|c| c.breakdown_time_s)),
            opt(c.map(|c| c.pre_breakdown_flow_veh_per_lane_h)),
            opt(c.map(|c| c.discharge_flow_veh_per_lane_h)),
            opt(c.map(|c| c.capacity_drop)),
            m.collisions,
            m.queued_end
        ));
    }
    s
}

pub fn calibrate(a: CalibrateArgs) -> Result<()> {
    let spec = crate::simulate::load_scenario(a.scenario.as_ref(), Some(0.0), a.duration)?;
    let seeds = parse_seeds(&a.seeds)?;
    let start = Instant::now();
    let runs: Vec<Metrics> = seeds
        .par_iter()
        .map(|&seed| {
            let mut sim = Simulation::new(spec.clone(), seed).expect("validated by load_scenario");
            let mut hdm = weave_control::Hdm;
            let t = Instant::now();
            sim.run(&mut hdm, |_| {});
            sim.metrics(&hdm, t.elapsed().as_secs_f64())
        })
        .collect();
    let text = report(&runs);
    println!("calibration of `{}` over seeds {} (HVs only)\n", spec.name, a.seeds);
    print!("{text}");
    println!("\n{} runs in {:.1} s wall", runs.len(), start.elapsed().as_secs_f64());
    if let Some(dir) = a.out {
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        write_atomic(&dir.join("calibration.csv"), csv_text(&runs).as_bytes())?;
        write_atomic(&dir.join("calibration.md"), text.as_bytes())?;
        println!("calibration.csv and calibration.md in {}", dir.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::parse_seeds;

    #[test]
    fn seeds_parse_as_ranges_and_lists() {
        assert_eq!(parse_seeds("101-105").unwrap(), vec![101, 102, 103, 104, 105]);
        assert_eq!(parse_seeds("1-3,9,2").unwrap(), vec![1, 2, 3, 9]);
        for bad in ["", "a", "5-1", "1-x"] {
            assert!(parse_seeds(bad).unwrap_err().to_string().contains("--seeds"), "{bad}");
        }
    }
}
