//! The benchmark table (the paper's table of section V-B): space-mean speed, exit flow and misses
//! per benchmark and penetration rate over the seeds, the improvement over HDM at 0 % in
//! parentheses, and the paper's numbers beside ours; then, per penetration rate, whether the
//! paper's ordering HDM < HLC-L < HLC-G < MPC < Bi-Level-L < Bi-Level-G holds among the
//! benchmarks that ran.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::benchmarks::Benchmark;
use crate::error::Result;
use crate::paper;
use crate::plot::{self, Chart, Mark, Series};
use crate::report::{cell, column, read_csv, text_column, write_csv, Section};
use crate::runner::RunResult;
use crate::spec::ExperimentSpec;
use crate::stats::{improvement_pct, mean_sd};

/// The CSV columns of `benchmark.csv`.
pub const HEADER: [&str; 20] = [
    "penetration",
    "benchmark",
    "status",
    "runs",
    "speed_kmh_mean",
    "speed_kmh_sd",
    "speed_improvement_pct",
    "exit_flow_mean",
    "exit_flow_sd",
    "exit_flow_improvement_pct",
    "misses_mean",
    "misses_sd",
    "misses_cav_mean",
    "miss_share_mean",
    "collisions_total",
    "queued_end_mean",
    "paper_speed_kmh",
    "paper_speed_improvement_pct",
    "paper_exit_flow",
    "paper_exit_flow_improvement_pct",
];

/// One row of the table.
#[derive(Clone, Debug)]
pub struct Row {
    pub penetration: f64,
    pub benchmark: Benchmark,
    /// Runs found; 0 and `not_built` set when the benchmark cannot run.
    pub runs: usize,
    pub not_built: Option<&'static str>,
    pub speed: Option<(f64, f64)>,
    pub exit_flow: Option<(f64, f64)>,
    pub misses: Option<(f64, f64)>,
    pub misses_cav: Option<f64>,
    pub miss_share: Option<f64>,
    pub collisions: f64,
    pub queued_end: Option<f64>,
}

fn of(results: &[RunResult], b: Benchmark, p: f64) -> Vec<&RunResult> {
    results.iter().filter(|r| r.spec.benchmark == b && (r.spec.penetration - p).abs() < 1e-9).collect()
}

/// The rows of the table from the runs of `e` (the baseline at 0 % first).
pub fn rows(e: &ExperimentSpec, results: &[RunResult]) -> Vec<Row> {
    let mut cells = vec![(0.0, Benchmark::parse(&e.grid.baseline).expect("validated"))];
    for &p in &e.grid.penetrations {
        for b in &e.grid.benchmarks {
            cells.push((p, Benchmark::parse(b).expect("validated")));
        }
    }
    cells
        .into_iter()
        .map(|(p, b)| {
            let rs = of(results, b, p);
            let m = |k: &str| mean_sd(rs.iter().map(|r| r.num(k)));
            Row {
                penetration: p,
                benchmark: b,
                runs: rs.len(),
                not_built: b.not_built(),
                speed: m("space_mean_speed_kmh"),
                exit_flow: m("exit_flow_veh_per_lane_h"),
                misses: m("misses"),
                misses_cav: m("misses_cav").map(|x| x.0),
                miss_share: m("miss_share").map(|x| x.0),
                collisions: rs.iter().map(|r| r.num("collisions")).sum(),
                queued_end: m("queued_end").map(|x| x.0),
            }
        })
        .collect()
}

/// Whether the paper's ordering holds at penetration `p` in the values `value(row)` of the
/// benchmarks that ran (HDM at 0 % as the reference); the pairs that break it.
pub fn ordering(rows: &[Row], p: f64, value: impl Fn(&Row) -> Option<f64>) -> (bool, Vec<String>) {
    let mut ran: Vec<&Row> = rows
        .iter()
        .filter(|r| ((r.penetration - p).abs() < 1e-9 || r.benchmark == Benchmark::Hdm) && value(r).is_some())
        .collect();
    ran.sort_by_key(|r| r.benchmark.rank());
    let mut broken = Vec::new();
    for w in ran.windows(2) {
        let (a, b) = (value(w[0]).unwrap(), value(w[1]).unwrap());
        if a >= b {
            broken.push(format!("{} {:.1} >= {} {:.1}", w[0].benchmark, a, w[1].benchmark, b));
        }
    }
    (broken.is_empty(), broken)
}

fn pct(x: f64) -> String {
    format!("{x:+.1} %")
}

/// Write `benchmark.csv`, the figures and the markdown of experiment `e` into `dir`.
pub fn write(e: &ExperimentSpec, results: &[RunResult], root: &Path) -> Result<Section> {
    let dir = root.join(&e.name);
    std::fs::create_dir_all(&dir).map_err(|x| crate::ExperimentError::io(&dir, x))?;
    let rows = rows(e, results);
    let hdm = rows.iter().find(|r| r.benchmark == Benchmark::Hdm && r.penetration == 0.0).cloned();
    let base_speed = hdm.as_ref().and_then(|h| h.speed.map(|s| s.0));
    let base_flow = hdm.as_ref().and_then(|h| h.exit_flow.map(|s| s.0));
    let (paper_speed0, paper_flow0) = paper::benchmark(0.0, Benchmark::Hdm).expect("the paper's HDM row");
    let csv_rows: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let ms =
                |x: Option<(f64, f64)>, k: usize| cell(x.map(|v| if k == 0 { v.0 } else { v.1 }).unwrap_or(f64::NAN));
            let imp = |x: Option<(f64, f64)>, base: Option<f64>| {
                cell(match (x, base) {
                    (Some(v), Some(b)) => improvement_pct(v.0, b),
                    _ => f64::NAN,
                })
            };
            let pp = paper::benchmark(r.penetration, r.benchmark);
            vec![
                format!("{}", r.penetration),
                r.benchmark.name().to_string(),
                if r.not_built.is_some() { "not built".into() } else { "ran".into() },
                r.runs.to_string(),
                ms(r.speed, 0),
                ms(r.speed, 1),
                imp(r.speed, base_speed),
                ms(r.exit_flow, 0),
                ms(r.exit_flow, 1),
                imp(r.exit_flow, base_flow),
                ms(r.misses, 0),
                ms(r.misses, 1),
                cell(r.misses_cav.unwrap_or(f64::NAN)),
                cell(r.miss_share.unwrap_or(f64::NAN)),
                if r.runs > 0 { cell(r.collisions) } else { String::new() },
                cell(r.queued_end.unwrap_or(f64::NAN)),
                cell(pp.map(|x| x.0).unwrap_or(f64::NAN)),
                cell(pp.map(|x| improvement_pct(x.0, paper_speed0)).unwrap_or(f64::NAN)),
                cell(pp.map(|x| x.1).unwrap_or(f64::NAN)),
                cell(pp.map(|x| improvement_pct(x.1, paper_flow0)).unwrap_or(f64::NAN)),
            ]
        })
        .collect();
    let csv_path = dir.join("benchmark.csv");
    write_csv(&csv_path, &HEADER, &csv_rows)?;
    let mut files = vec![PathBuf::from(&e.name).join("benchmark.csv")];
    for (stem, what) in [("benchmark_speed", Metric::Speed), ("benchmark_exit_flow", Metric::ExitFlow)] {
        let chart = chart_from_csv(&csv_path, what)?;
        plot::draw(&chart, &dir.join(stem))?;
        files.push(PathBuf::from(&e.name).join(format!("{stem}.png")));
        files.push(PathBuf::from(&e.name).join(format!("{stem}.svg")));
    }
    let md = markdown(e, &rows, base_speed, base_flow);
    let md_path = dir.join("benchmark.md");
    weave_sim::output::write_atomic(&md_path, md.as_bytes()).map_err(|x| crate::ExperimentError::io(&md_path, x))?;
    files.push(PathBuf::from(&e.name).join("benchmark.md"));
    Ok(Section::new(e, md, files))
}

fn markdown(e: &ExperimentSpec, rows: &[Row], base_speed: Option<f64>, base_flow: Option<f64>) -> String {
    let seeds: Vec<String> = e.grid.seeds.iter().map(|s| s.to_string()).collect();
    let mut md = format!(
        "Scenario `{}`{}, seeds {}: mean ± standard deviation over the seeds; in parentheses the \
         improvement over HDM at 0 %. The paper's numbers (its table in section V-B) beside ours{}.\n\n",
        e.grid.scenario,
        e.grid.duration_s.map(|d| format!(" ({d} s measured)")).unwrap_or_default(),
        seeds.join(", "),
        if e.grid.scenario == "basel" && e.grid.duration_s.is_none() {
            ""
        } else {
            "; the paper's are for its hour of the Basel section (16:00-17:00), not for this scenario"
        }
    );
    md.push_str("| penetration | benchmark | speed km/h | paper speed km/h | exit flow veh/(lane h) | paper exit flow | misses | CAV misses | miss share | collisions |\n");
    md.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
    let (ps0, pf0) = paper::benchmark(0.0, Benchmark::Hdm).expect("the paper's HDM row");
    for r in rows {
        let pp = paper::benchmark(r.penetration, r.benchmark);
        // The paper's value, with its improvement over its HDM row except on that row.
        let paper_cell = |x: Option<f64>, base: f64, digits: usize| match x {
            Some(v) if r.benchmark == Benchmark::Hdm => format!("{v:.digits$}"),
            Some(v) => format!("{v:.digits$} ({})", pct(improvement_pct(v, base))),
            None => "-".into(),
        };
        let paper_speed = paper_cell(pp.map(|x| x.0), ps0, 2);
        let paper_flow = paper_cell(pp.map(|x| x.1), pf0, 0);
        let p = format!("{:.0} %", 100.0 * r.penetration);
        if let Some(why) = r.not_built {
            let _ = writeln!(
                md,
                "| {p} | {} | not built | {paper_speed} | not built | {paper_flow} | | | | |",
                r.benchmark
            );
            let _ = why;
            continue;
        }
        let with = |x: Option<(f64, f64)>, base: Option<f64>, digits: usize| match x {
            Some((m, s)) => {
                let imp = match base {
                    Some(b) if r.benchmark != Benchmark::Hdm => format!(" ({})", pct(improvement_pct(m, b))),
                    _ => String::new(),
                };
                format!("{m:.digits$} ± {s:.digits$}{imp}")
            }
            None => "-".into(),
        };
        let _ = writeln!(
            md,
            "| {p} | {} | {} | {paper_speed} | {} | {paper_flow} | {} | {} | {} | {} |",
            r.benchmark,
            with(r.speed, base_speed, 1),
            with(r.exit_flow, base_flow, 0),
            r.misses.map(|x| format!("{:.1}", x.0)).unwrap_or_default(),
            r.misses_cav.map(|x| format!("{x:.1}")).unwrap_or_default(),
            r.miss_share.map(|x| format!("{:.1} %", 100.0 * x)).unwrap_or_default(),
            r.collisions
        );
    }
    let not_built: Vec<&str> = Benchmark::ALL
        .into_iter()
        .filter(|b| rows.iter().any(|r| r.benchmark == *b && r.not_built.is_some()))
        .map(|b| b.label())
        .collect();
    if !not_built.is_empty() {
        let _ = writeln!(
            md,
            "\nNot built: {} (they need a shipped policy in models/: `weave train upper`).",
            not_built.join(", ")
        );
    }
    md.push_str("\nThe paper's ordering (HDM < HLC-L < HLC-G < MPC < Bi-Level-L < Bi-Level-G), among the benchmarks that ran:\n\n");
    md.push_str("| penetration | speed | exit flow |\n|---|---|---|\n");
    for &p in &e.grid.penetrations {
        let verdict = |(ok, broken): (bool, Vec<String>)| {
            if ok {
                "holds".to_string()
            } else {
                format!("does not hold: {}", broken.join("; "))
            }
        };
        let s = verdict(ordering(rows, p, |r| r.speed.map(|x| x.0)));
        let f = verdict(ordering(rows, p, |r| r.exit_flow.map(|x| x.0)));
        let _ = writeln!(md, "| {:.0} % | {s} | {f} |", 100.0 * p);
    }
    md
}

#[derive(Clone, Copy)]
enum Metric {
    Speed,
    ExitFlow,
}

/// The figure of ours against the paper's numbers by penetration rate, read from
/// `benchmark.csv`.
fn chart_from_csv(path: &Path, what: Metric) -> Result<Chart> {
    let (h, rows) = read_csv(path)?;
    let pen = column(&h, &rows, "penetration");
    let names = text_column(&h, &rows, "benchmark");
    let (ours, theirs, title, unit) = match what {
        Metric::Speed => ("speed_kmh_mean", "paper_speed_kmh", "Space-mean speed", "km/h"),
        Metric::ExitFlow => ("exit_flow_mean", "paper_exit_flow", "Exit flow", "veh/(lane h)"),
    };
    let ours = column(&h, &rows, ours);
    let theirs = column(&h, &rows, theirs);
    let mut series = Vec::new();
    for b in Benchmark::ALL {
        let idx: Vec<usize> = (0..rows.len()).filter(|&i| names[i] == b.name()).collect();
        if idx.is_empty() {
            continue;
        }
        let mut pts: Vec<(f64, f64)> =
            idx.iter().map(|&i| (100.0 * pen[i], ours[i])).filter(|p| p.1.is_finite()).collect();
        let mut paper_pts: Vec<(f64, f64)> =
            idx.iter().map(|&i| (100.0 * pen[i], theirs[i])).filter(|p| p.1.is_finite()).collect();
        if b == Benchmark::Hdm {
            // The 0 % baseline as a level across the penetration axis.
            pts = pts.first().map(|p| vec![(0.0, p.1), (100.0, p.1)]).unwrap_or_default();
            paper_pts = paper_pts.first().map(|p| vec![(0.0, p.1), (100.0, p.1)]).unwrap_or_default();
        }
        let colour = b.rank();
        if !pts.is_empty() {
            let mark = if b == Benchmark::Hdm { Mark::Line } else { Mark::LinePoints };
            series.push(Series { label: format!("{} (ours)", b.label()), points: pts, mark, colour });
        }
        if !paper_pts.is_empty() {
            series.push(Series {
                label: format!("{} (paper)", b.label()),
                points: paper_pts,
                mark: Mark::Dashed,
                colour,
            });
        }
    }
    Ok(Chart {
        title: format!("{title}: ours (solid) and the paper's (dashed)"),
        x_label: "CAV penetration rate [%]".into(),
        y_label: format!("{title} [{unit}]"),
        series,
        from_origin: false,
    })
}
