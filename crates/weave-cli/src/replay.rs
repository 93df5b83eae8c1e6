//! `weave replay RUN_DIR`: the self-contained viewer page of a run.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use weave_replay::{Replay, ReplayConfig};

#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// Run folder of `weave simulate` with `replay.json` (from `--replay`), or with
    /// `trajectories.csv` and `scenario.toml` (from `--trajectories`).
    pub run_dir: PathBuf,
    /// Output page (default: RUN_DIR/replay.html).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Scenario of a run folder without `scenario.toml` (older runs).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Time between frames when rebuilding from trajectories.csv [s] (default: every step up to
    /// 12 minutes, about 3600 frames for longer runs).
    #[arg(long)]
    pub frame_s: Option<f64>,
}

/// Write `replay.json` and `replay.html` of a recorded run into `dir`; returns the page's path.
pub fn write_outputs(replay: &Replay, dir: &Path) -> Result<PathBuf> {
    replay.write(&dir.join("replay.json"))?;
    let page = dir.join("replay.html");
    weave_replay::write_html(replay, &page)?;
    Ok(page)
}

fn describe(page: &Path, replay: &Replay) -> String {
    let bytes = std::fs::metadata(page).map(|m| m.len()).unwrap_or(0);
    format!(
        "replay: {} ({:.1} MB, {} frames every {:.1} s)",
        page.display(),
        bytes as f64 / 1e6,
        replay.header.frames.len(),
        replay.header.frame_interval_s
    )
}

pub fn print_summary(page: &Path, replay: &Replay) {
    println!("{}", describe(page, replay));
}

pub fn replay(a: ReplayArgs) -> Result<()> {
    let dir = &a.run_dir;
    if !dir.is_dir() {
        bail!("{} is not a run folder", dir.display());
    }
    let json = dir.join("replay.json");
    let replay = if json.is_file() {
        if a.frame_s.is_some() {
            bail!("--frame-s only applies when rebuilding from trajectories.csv; {} exists", json.display());
        }
        Replay::read(&json)?
    } else {
        let csv = dir.join("trajectories.csv");
        if !csv.is_file() {
            bail!(
                "{} has neither replay.json nor trajectories.csv: run `weave simulate --replay` (or --trajectories)",
                dir.display()
            );
        }
        let spec_path = a.scenario.clone().unwrap_or_else(|| dir.join("scenario.toml"));
        let spec = weave_sim::ScenarioSpec::from_file(&spec_path).with_context(|| {
            format!("reading the scenario of {} (pass --scenario FILE for older runs)", dir.display())
        })?;
        let (controller, seed) = run_identity(dir)?;
        let config = a.frame_s.map(|f| ReplayConfig { frame_interval_s: f, live_window_s: 60.0 });
        weave_replay::sim::from_trajectories(&csv, &spec, &controller, seed, config)?
    };
    let page = a.out.unwrap_or_else(|| dir.join("replay.html"));
    weave_replay::write_html(&replay, &page)?;
    print_summary(&page, &replay);
    Ok(())
}

/// Controller name and seed from the run's metrics.json.
fn run_identity(dir: &Path) -> Result<(String, u64)> {
    let path = dir.join("metrics.json");
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let controller = v["controller"].as_str().with_context(|| format!("{}: no `controller`", path.display()))?;
    let seed = v["seed"].as_u64().with_context(|| format!("{}: no `seed`", path.display()))?;
    Ok((controller.to_string(), seed))
}
