//! `weave dataset predictor`, `weave train predictor`, `weave eval predictor`, and the
//! predictor choice of `weave simulate`.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use weave_predict::dataset::{generate, Dataset, DatasetConfig};
use weave_predict::eval::{cv_errors, model_errors, write_table};
use weave_predict::model::{ModelConfig, ModelKind};
use weave_predict::train::{train, TrainConfig};

fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

fn bar(total: u64, quiet: bool, template: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(total);
    pb.set_style(ProgressStyle::with_template(template).expect("valid template"));
    pb
}

#[derive(Args, Debug)]
pub struct DatasetArgs {
    /// Number of random scenarios.
    #[arg(long, default_value_t = 100)]
    pub scenarios: usize,
    /// Small dataset (6 short scenarios) for tests and trials.
    #[arg(long)]
    pub quick: bool,
    /// Master seed of the scenario draws (seeds 1-5 are kept for testing).
    #[arg(long, default_value_t = 100)]
    pub seed: u64,
    /// Controller of the CAVs while recording (hdm, mpc).
    #[arg(long, default_value = "hdm")]
    pub controller: String,
    /// Output folder (train.wpd, val.wpd, test.wpd).
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long)]
    pub quiet: bool,
}

pub fn dataset(a: DatasetArgs) -> Result<()> {
    let mut cfg =
        if a.quick { DatasetConfig::quick() } else { DatasetConfig { scenarios: a.scenarios, ..Default::default() } };
    cfg.seed = a.seed;
    cfg.controller = a.controller;
    let pb = bar(cfg.scenarios as u64, a.quiet, "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} scenarios");
    let done = AtomicUsize::new(0);
    let s = generate(&cfg, &command_line(), &a.out, || {
        pb.set_position(done.fetch_add(1, Ordering::Relaxed) as u64 + 1);
    })?;
    pb.finish_and_clear();
    for (split, path, n) in &s.files {
        println!("{split}: {n} samples in {}", path.display());
    }
    Ok(())
}

#[derive(Args, Debug)]
pub struct TrainArgs {
    /// Model: evolve (ours), pishgu, gcn-pishgu.
    #[arg(long, default_value = "evolve")]
    pub model: ModelKind,
    /// Dataset folder (from `weave dataset predictor`).
    #[arg(long)]
    pub data: PathBuf,
    /// Output folder (model.bpk, card.json, checkpoint/); an existing checkpoint is resumed.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value_t = 10)]
    pub epochs: usize,
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = 5e-4)]
    pub lr: f64,
    /// Use at most this many training samples per epoch.
    #[arg(long)]
    pub max_samples: Option<usize>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long)]
    pub quiet: bool,
}

fn read_split(dir: &Path, split: &str) -> Result<Dataset> {
    let p = dir.join(format!("{split}.wpd"));
    Dataset::read(&p).with_context(|| format!("reading the {split} split"))
}

pub fn train_cmd(a: TrainArgs) -> Result<()> {
    let tr = read_split(&a.data, "train")?;
    let va = read_split(&a.data, "val")?;
    let cfg = TrainConfig {
        learning_rate: a.lr,
        batch: a.batch,
        epochs: a.epochs,
        seed: a.seed,
        max_samples: a.max_samples,
        ..TrainConfig::new(ModelConfig::new(a.model))
    };
    let pb = bar(0, a.quiet, "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} batches {msg}");
    let t = std::time::Instant::now();
    let out = train(&cfg, &tr, &va, &a.data, &a.out, |p| {
        pb.set_length(p.batches as u64);
        pb.set_position(p.batch as u64);
        pb.set_message(format!("epoch {}/{} loss {:.4} m^2", p.epoch + 1, p.epochs, p.mean_loss));
    })?;
    pb.finish_and_clear();
    if out.resumed {
        println!("resumed from the checkpoint in {}", a.out.display());
    }
    for (e, loss, val) in &out.card.history {
        println!("epoch {}: train loss {:.4} m^2, validation RMSE {:.4} m", e + 1, loss, val);
    }
    println!(
        "best epoch {} (validation RMSE {:.4} m); {} train samples; {:.0} s; model in {}",
        out.card.best_epoch + 1,
        out.card.val_rmse_m,
        tr.len(),
        t.elapsed().as_secs_f64(),
        a.out.display()
    );
    Ok(())
}

#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Dataset folder.
    #[arg(long)]
    pub data: PathBuf,
    /// Model folders, comma-separated (constant velocity is always included).
    #[arg(long, value_delimiter = ',')]
    pub models: Vec<PathBuf>,
    /// Split to evaluate on.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// Folder for predictor_rmse.csv and predictor_rmse.md.
    #[arg(long, default_value = "runs/predictor_eval")]
    pub out: PathBuf,
}

pub fn eval_cmd(a: EvalArgs) -> Result<()> {
    if !["train", "val", "test"].contains(&a.split.as_str()) {
        bail!("--split must be train, val or test, not `{}`", a.split);
    }
    let ds = read_split(&a.data, &a.split)?;
    let device = weave_predict::Device::flex();
    let mut rows = vec![("cv".to_string(), cv_errors(&ds).rmse())];
    for dir in &a.models {
        let (card, model) =
            weave_predict::store::load_model(dir, &device).with_context(|| format!("loading {}", dir.display()))?;
        rows.push((card.config.kind.name().to_string(), model_errors(&model, &ds, 256).rmse()));
    }
    let md = write_table(&a.out, &rows, ds.header.dt_s)?;
    println!("{} split: {} samples\n{md}outputs in {}", a.split, ds.len(), a.out.display());
    Ok(())
}

#[derive(Args, Debug)]
pub struct BenchPredictorArgs {
    /// Scenes (CAVs) per batched call.
    #[arg(long, default_value_t = 60)]
    pub cavs: usize,
    /// Penetration of the run the scenes are taken from (HVs are needed around the CAVs).
    #[arg(long, default_value_t = 0.5)]
    pub penetration: f64,
    /// Timed calls.
    #[arg(long, default_value_t = 200)]
    pub repeat: usize,
    /// Model folder (default: the shipped models/evolve).
    #[arg(long)]
    pub model: Option<PathBuf>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Time an untrained model of this kind and hidden width instead (speed does not depend on
    /// the weights), e.g. `--untrained evolve:16:8` (kind:hidden:graph_hidden).
    #[arg(long)]
    pub untrained: Option<String>,
}

/// Time one batched prediction for `cavs` scenes taken from a peak run (HDM), scenes repeated
/// when the run has fewer CAVs with HVs around them. Run with RAYON_NUM_THREADS=1 for one core.
pub fn bench_predictor(a: BenchPredictorArgs) -> Result<()> {
    use weave_control::TrajectoryPredictor;
    let mut spec = weave_sim::ScenarioSpec::from_toml(weave_sim::spec::BASEL_PEAK_TOML)?;
    spec.fleet.penetration = a.penetration;
    spec.duration_s = 60.0;
    spec.validate()?;
    let mut p = match (&a.untrained, &a.model) {
        (Some(u), _) => {
            let parts: Vec<&str> = u.split(':').collect();
            let [kind, hidden, graph_hidden] = parts[..] else {
                bail!("--untrained KIND:HIDDEN:GRAPH_HIDDEN, not `{u}`");
            };
            let cfg = weave_predict::model::ModelConfig {
                kind: kind.parse().map_err(anyhow::Error::msg)?,
                hidden: hidden.parse().context("--untrained: hidden")?,
                graph_hidden: graph_hidden.parse().context("--untrained: graph_hidden")?,
            };
            cfg.validate().map_err(|why| anyhow::anyhow!("--untrained: {why}"))?;
            let m = weave_predict::model::TrajectoryModel::new(&cfg, &weave_predict::Device::flex());
            weave_predict::learned::LearnedPredictor::new(kind, m)
        }
        (None, Some(d)) => weave_predict::learned::LearnedPredictor::from_dir(d)?,
        (None, None) => weave_predict::learned::LearnedPredictor::shipped()?,
    };
    let mut sim = weave_sim::Simulation::new(spec, a.seed)?;
    let horizon = weave_predict::features::T_OUT;
    let mut scenes = Vec::new();
    let mut times = Vec::new();
    while !sim.finished() {
        sim.step(&mut weave_control::Hdm);
        let view = sim.view();
        let cavs = weave_control::cav_slots(&view);
        let mut sc: Vec<_> = weave_control::scenes(&view, &cavs).into_iter().filter(|s| !s.hvs.is_empty()).collect();
        if sc.is_empty() {
            continue;
        }
        let base = sc.clone();
        while sc.len() < a.cavs {
            sc.extend(base.iter().take(a.cavs - sc.len()).cloned());
        }
        sc.truncate(a.cavs);
        let t = std::time::Instant::now();
        let out = p.predict(&view, &sc, horizon, view.dt);
        let us = t.elapsed().as_secs_f64() * 1e6;
        if view.time >= 0.0 {
            times.push(us);
        }
        std::hint::black_box(out);
        scenes = sc;
        if times.len() >= a.repeat {
            break;
        }
    }
    times.sort_by(f64::total_cmp);
    if times.is_empty() {
        bail!("no step with CAVs and HVs");
    }
    let q = |f: f64| times[((times.len() - 1) as f64 * f).round() as usize];
    let nodes: usize = scenes.iter().map(|s| s.hvs.len()).sum();
    println!(
        "bench predictor ({}, {} scenes, {} HV nodes in the last call, {} rayon threads): median {:.0} us, p99 {:.0} us per batched call over {} steps",
        p.name(),
        scenes.len(),
        nodes,
        rayon::current_num_threads(),
        q(0.5),
        q(0.99),
        times.len()
    );
    Ok(())
}
