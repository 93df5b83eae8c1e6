//! `weave reproduce`: every experiment of a folder, its runs made in parallel (finished runs
//! are read, not made again), then every table, figure and the report.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{ExperimentError, Result};
use crate::grid::runs_of;
use crate::report::{cell, write_csv, write_readme, Section};
use crate::runner::{RunCounts, RunResult, Runner};
use crate::spec::{load_dir, ExperimentKind, ExperimentSpec};

/// What to reproduce and where.
#[derive(Clone, Debug)]
pub struct ReproduceOptions {
    /// Folder of the experiment files (`experiments/`).
    pub experiments: PathBuf,
    /// Output folder (runs below `runs/`, one folder per experiment, `README.md`).
    pub out: PathBuf,
    /// Short runs and fewer seeds (each file's `[quick]` table).
    pub quick: bool,
    /// Only the experiment of this name.
    pub only: Option<String>,
    /// Runs at once.
    pub jobs: usize,
    pub progress: bool,
    /// HV predictor of the MPC runs (`evolve`: the shipped model; `cv`).
    pub predictor: String,
}

/// What a reproduction did.
#[derive(Clone, Debug)]
pub struct ReproduceSummary {
    pub readme: PathBuf,
    pub counts: RunCounts,
    pub sections: Vec<Section>,
    pub wall_s: f64,
}

/// The columns of each experiment's `runs.csv`, one row per run.
pub const RUNS_HEADER: [&str; 14] = [
    "benchmark",
    "penetration",
    "seed",
    "scenario",
    "duration_s",
    "demand_veh_h",
    "cells_per_lane",
    "run",
    "space_mean_speed_kmh",
    "exit_flow_veh_per_lane_h",
    "misses",
    "misses_cav",
    "collisions",
    "queued_end",
];

fn write_runs_csv(path: &Path, results: &[RunResult]) -> Result<()> {
    let opt = |x: Option<f64>| x.map(cell).unwrap_or_default();
    let rows: Vec<Vec<String>> = results
        .iter()
        .map(|r| {
            let o = &r.spec.overrides;
            vec![
                r.spec.benchmark.name().into(),
                format!("{}", r.spec.penetration),
                r.spec.seed.to_string(),
                r.spec.scenario.clone(),
                opt(o.duration_s),
                opt(o.demand_veh_h),
                o.cells_per_lane.map(|c| c.to_string()).unwrap_or_default(),
                r.spec.key(),
                cell(r.num("space_mean_speed_kmh")),
                cell(r.num("exit_flow_veh_per_lane_h")),
                cell(r.num("misses")),
                cell(r.num("misses_cav")),
                cell(r.num("collisions")),
                cell(r.num("queued_end")),
            ]
        })
        .collect();
    write_csv(path, &RUNS_HEADER, &rows)
}

/// The experiments of `o.experiments` that `o` selects, as they will run.
pub fn selected(o: &ReproduceOptions) -> Result<Vec<ExperimentSpec>> {
    let mut specs = load_dir(&o.experiments)?;
    if let Some(only) = &o.only {
        let names: Vec<String> = specs.iter().map(|s| s.name.clone()).collect();
        specs.retain(|s| &s.name == only);
        if specs.is_empty() {
            return Err(ExperimentError::Invalid {
                path: o.experiments.clone(),
                field: "--only".into(),
                why: format!("no experiment `{only}`; known: {}", names.join(", ")),
            });
        }
    }
    Ok(if o.quick { specs.iter().map(ExperimentSpec::quick).collect() } else { specs })
}

pub fn reproduce(o: &ReproduceOptions) -> Result<ReproduceSummary> {
    let start = Instant::now();
    let chosen = selected(o)?;
    // The report covers every experiment of the folder: those not chosen by `--only` join it
    // when their runs are all finished, and are listed as not yet run otherwise.
    let every = selected(&ReproduceOptions { only: None, ..o.clone() })?;
    std::fs::create_dir_all(&o.out).map_err(|e| ExperimentError::io(&o.out, e))?;
    let runner = Runner { root: o.out.clone(), jobs: o.jobs, progress: o.progress, predictor: o.predictor.clone() };
    let all: Vec<_> = chosen.iter().flat_map(runs_of).collect();
    let (_, counts) = runner.run(&all)?;
    let mut sections = Vec::new();
    for e in &every {
        let runs = runs_of(e);
        let is_chosen = chosen.iter().any(|c| c.name == e.name);
        let ready = match e.kind {
            ExperimentKind::PredictorAccuracy => is_chosen || crate::predictor_accuracy::dataset_ready(e, &o.out),
            _ => is_chosen || runner.all_finished(&runs),
        };
        if !ready {
            sections.push(Section::new(
                e,
                format!("Not yet run: `weave reproduce{} --only {}`.\n", if o.quick { " --quick" } else { "" }, e.name),
                Vec::new(),
            ));
            continue;
        }
        let (results, _) = runner.run(&runs)?;
        let dir = o.out.join(&e.name);
        std::fs::create_dir_all(&dir).map_err(|x| ExperimentError::io(&dir, x))?;
        let mut section = match e.kind {
            ExperimentKind::BenchmarkTable => crate::benchmark_table::write(e, &results, &o.out)?,
            ExperimentKind::Diagrams => crate::diagrams::write(e, &results, &o.out)?,
            ExperimentKind::Capacity => crate::capacity::write(e, &results, &o.out)?,
            ExperimentKind::Sensitivity => crate::capacity::write_sensitivity(e, &results, &o.out)?,
            ExperimentKind::PredictorAccuracy => crate::predictor_accuracy::write(e, &o.out)?,
        };
        if !results.is_empty() {
            write_runs_csv(&dir.join("runs.csv"), &results)?;
            section.files.push(PathBuf::from(&e.name).join("runs.csv"));
        }
        sections.push(section);
    }
    let preamble = format!(
        "Made by `weave reproduce{}` from the experiment files in `{}`: Yan, Liang and Yang, \
         *Bi-Level Control of Weaving Sections in Mixed Traffic Environments with Connected and \
         Automated Vehicles* (arXiv 2403.16225), section V. Every table has its CSV beside it; every \
         figure is drawn from its CSV. The runs are in `runs/` (each with its `metrics.json`, \
         `cumulative.csv`, `aggregates.csv` and `scenario.toml`). {}",
        if o.quick { " --quick" } else { "" },
        o.experiments.display(),
        if o.quick {
            "This is the quick version: short runs and few seeds, for checking the pipeline; its numbers are not the reproduction's."
        } else {
            "Seeds 1-5 are the test seeds; nothing was tuned or trained on them."
        }
    );
    let readme = write_readme(&o.out, "Reproduction of the paper's experiments", &preamble, &sections)?;
    Ok(ReproduceSummary { readme, counts, sections, wall_s: start.elapsed().as_secs_f64() })
}
