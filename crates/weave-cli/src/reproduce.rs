//! `weave reproduce`: the paper's tables and figures from the experiment files.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use weave_experiments::{reproduce, ReproduceOptions};

#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Short runs and fewer seeds (each experiment file's `[quick]` table).
    #[arg(long)]
    pub quick: bool,
    /// Only the experiment of this name.
    #[arg(long)]
    pub only: Option<String>,
    /// Runs at once (default: the available cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output folder (default runs/reproduce, or runs/reproduce-quick with --quick).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Folder of the experiment files.
    #[arg(long, default_value = "experiments")]
    pub experiments: PathBuf,
    /// HV predictor of the MPC runs: evolve (the shipped model) or cv.
    #[arg(long, default_value = "evolve")]
    pub predictor: String,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Print how many runs of each experiment are finished in the output folder and about how
    /// long the others will take (from the finished runs' wall times), and stop (makes and
    /// writes nothing).
    #[arg(long)]
    pub status: bool,
    /// Record this build's fingerprint in every run folder that has its metrics but no
    /// fingerprint (made before run fingerprints existed), vouching that this build would make
    /// them the same, and stop. Without it such folders count as stale and are made again.
    #[arg(long, conflicts_with = "status")]
    pub adopt: bool,
    /// Make no run: rewrite the report, tables and figures from the runs already in the output
    /// folder, marking each section and figure drawn from stale runs (made by another build's
    /// behaviour, settings, predictor or policy), and the experiments with runs missing as not
    /// yet run.
    #[arg(long, conflicts_with_all = ["status", "adopt"])]
    pub report_only: bool,
}

pub fn run(a: ReproduceArgs) -> Result<()> {
    let out = a.out.unwrap_or_else(|| PathBuf::from(if a.quick { "runs/reproduce-quick" } else { "runs/reproduce" }));
    let jobs = a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    let o = ReproduceOptions {
        experiments: a.experiments,
        out,
        quick: a.quick,
        only: a.only,
        jobs,
        progress: !a.quiet,
        predictor: a.predictor,
        report_only: a.report_only,
    };
    if a.adopt {
        let n = weave_experiments::reproduce::adopt(&o)?;
        println!("stamped {n} run folders in {} with this build's fingerprint", o.out.display());
        return Ok(());
    }
    if a.status {
        for e in &weave_experiments::reproduce::status(&o)? {
            println!(
                "{}: {} of {} runs finished ({} left, {} of them with an MPC{}{})",
                e.name,
                e.finished,
                e.runs,
                e.runs - e.finished,
                e.mpc_left,
                if e.stale > 0 { format!(", {} made by other settings (stale)", e.stale) } else { String::new() },
                priced(&e.left)
            );
        }
        let (spent, done) = weave_experiments::reproduce::time_spent(&o)?;
        if done > 0 {
            println!(
                "the {done} finished runs took {} of run time by their own wall time, about {} of wall time at {} jobs",
                hours(spent),
                hours(spent / o.jobs as f64),
                o.jobs
            );
        }
        let left = weave_experiments::reproduce::time_left(&o)?;
        println!(
            "in all, each shared run once: {} of run time left, about {} of wall time at {} jobs{} \
             (the median wall time of the finished runs of the same kind)",
            hours(left.run_s),
            hours(left.run_s / o.jobs as f64),
            o.jobs,
            if left.unestimated > 0 { format!(", {} runs not estimated", left.unestimated) } else { String::new() }
        );
        return Ok(());
    }
    let s = reproduce(&o)?;
    if o.report_only {
        println!(
            "{} experiments, no run made: the report is rewritten from the runs in {}",
            s.sections.len(),
            o.out.display()
        );
        println!("report: {}", s.readme.display());
        return Ok(());
    }
    println!(
        "{} experiments, {} runs made, {} found finished, {:.0} s wall",
        s.sections.len(),
        s.counts.made,
        s.counts.found,
        s.wall_s
    );
    for sec in &s.sections {
        println!("  {}: {} files", sec.name, sec.files.len());
    }
    println!("report: {}", s.readme.display());
    Ok(())
}

/// `; about 2.5 h of run time`, with the runs that could not be priced.
fn priced(e: &weave_experiments::cost::Estimate) -> String {
    match (e.run_s > 0.0, e.unestimated) {
        (false, 0) => String::new(),
        (true, 0) => format!("; about {} of run time", hours(e.run_s)),
        (true, n) => format!("; about {} of run time, {n} not estimated", hours(e.run_s)),
        (false, n) => format!("; {n} not estimated"),
    }
}

/// Seconds as minutes below an hour, else hours.
fn hours(s: f64) -> String {
    if s < 3600.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}
