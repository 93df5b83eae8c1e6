//! The resumable parallel runner: every run writes its folder under `ROOT/runs/KEY` (made in a
//! temporary folder and renamed when complete, so an interrupted run leaves nothing that looks
//! finished); a finished run is read, not made again.
//!
//! A run is finished when its folder holds `metrics.json` and a `fingerprint.txt` equal to the
//! one this build computes for it ([`Runner::fingerprint`]): the run's key, the resolved
//! scenario, the settings of its controller with every default filled in, the HV predictor's
//! weights and, for a trained upper level, the policy's card (which names its weights by their
//! sha256 and holds the lower level it was trained on), and the behaviour digests of the
//! simulator and of the run's controller ([`crate::behaviour`]). So a changed default, a retrained
//! policy, another predictor or a code change that changes what the simulator or the controller
//! does makes the run again instead of reusing it. A run folder without a fingerprint (made before they existed)
//! counts as stale; [`Runner::adopt`] stamps such folders when they are known to match this build.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use serde_json::Value;
use weave_control::ControllerKind;
use weave_sim::Simulation;

use crate::behaviour::{DigestCache, Subject};
use crate::error::{ExperimentError, Result};
use crate::grid::RunSpec;
use crate::setup;

/// The file of a run folder that records what made the run ([`Runner::fingerprint`]).
pub const FINGERPRINT: &str = "fingerprint.txt";

/// A made run: its folder, its metrics as written, and whether this build would make it again.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub spec: RunSpec,
    pub dir: PathBuf,
    pub metrics: Value,
    /// Made by another build's behaviour, settings, predictor or policy than this one (its
    /// recorded fingerprint differs from [`Runner::fingerprint`], or it has none): a table
    /// drawn from it says so ([`crate::report::stale_note`]).
    pub stale: bool,
}

impl RunResult {
    /// Metric `key` of `metrics.json` as a number, a flag as 0 or 1 (NaN when absent, null or
    /// not a number: a run made before the metric existed).
    pub fn num(&self, key: &str) -> f64 {
        match self.metrics.get(key) {
            Some(Value::Bool(b)) => f64::from(u8::from(*b)),
            Some(v) => v.as_f64().unwrap_or(f64::NAN),
            None => f64::NAN,
        }
    }
}

/// How many distinct runs were made and how many were found finished.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunCounts {
    pub made: usize,
    pub found: usize,
}

/// Settings of the runner.
#[derive(Clone, Debug)]
pub struct Runner {
    /// Output root; runs go to `root/runs/KEY`.
    pub root: PathBuf,
    /// Runs at once (each MPC run also spreads its CAVs over the same threads).
    pub jobs: usize,
    pub progress: bool,
    /// HV predictor of the MPC runs: `evolve` (the shipped model) or `cv`.
    pub predictor: String,
    /// The behaviour digests computed so far (shared by clones).
    pub digests: DigestCache,
}

impl Runner {
    /// A runner writing under `root`, `jobs` runs at once, with the MPC runs' HV predictor
    /// `predictor` (`evolve` or `cv`).
    pub fn new(root: impl Into<PathBuf>, jobs: usize, progress: bool, predictor: &str) -> Self {
        Self { root: root.into(), jobs, progress, predictor: predictor.into(), digests: DigestCache::default() }
    }

    /// The HV predictor of run `r`: its own, else the runner's.
    pub fn predictor_of<'a>(&'a self, r: &'a RunSpec) -> &'a str {
        r.predictor.as_deref().unwrap_or(&self.predictor)
    }

    pub fn run_dir(&self, r: &RunSpec) -> PathBuf {
        self.root.join("runs").join(r.key())
    }

    /// Whether run `r` has been made by some build (its `metrics.json` exists), finished or stale.
    pub fn has_metrics(&self, r: &RunSpec) -> bool {
        self.run_dir(r).join("metrics.json").exists()
    }

    /// Whether run `r` is finished: made, and by what this build would make it with (its recorded
    /// fingerprint equals [`Runner::fingerprint`]).
    pub fn is_finished(&self, r: &RunSpec) -> bool {
        self.has_metrics(r)
            && std::fs::read_to_string(self.run_dir(r).join(FINGERPRINT))
                .is_ok_and(|recorded| self.fingerprint(r).is_ok_and(|now| now == recorded))
    }

    /// What decides the outcome of run `r` besides the code, one `name = value` line each: the
    /// run's key, the sha256 of the resolved scenario's TOML, of the settings of its controller
    /// family (the MPC's for MPC and bi-level runs, HLC's for the HLC runs, none for HDM), the HV
    /// predictor (`evolve` with its weights' sha256, or `cv`), and for a trained upper level the
    /// sha256 of the policy's card.
    pub fn fingerprint(&self, r: &RunSpec) -> Result<String> {
        let sha = |bytes: &[u8]| weave_predict::store::sha256_hex(bytes);
        let spec = setup::apply(setup::scenario(&r.scenario)?, &r.overrides)?;
        let mut lines = vec![format!("run = {}", r.key()), format!("scenario = {}", toml_sha(&spec, r)?)];
        let name = r.benchmark.controller();
        if r.benchmark.uses_mpc() {
            lines.push(format!("mpc = {}", toml_sha(&r.settings.mpc, r)?));
            let predictor = match self.predictor_of(r) {
                "evolve" => format!("evolve {}", weave_predict::learned::LearnedPredictor::shipped_card()?.sha256),
                other => other.to_string(),
            };
            lines.push(format!("predictor = {predictor}"));
        } else if matches!(r.benchmark.kind(), ControllerKind::HlcL | ControllerKind::HlcG) {
            lines.push(format!("hlc = {}", toml_sha(&r.settings.hlc, r)?));
        }
        if r.benchmark.kind() == ControllerKind::MpcTuned {
            let (weights, settings) = crate::tuned_mpc::TunedMpc::shipped_texts()
                .ok_or_else(|| ExperimentError::Run { run: r.key(), why: "no tuned MPC weights are shipped".into() })?;
            lines.push(format!("tuned = {} {}", sha(weights.as_bytes()), sha(settings.as_bytes())));
        }
        let bilevel = r.benchmark.kind().has_upper();
        let policy = if bilevel { self.policy_dir(r)? } else { None };
        if bilevel {
            let card = match &policy {
                Some(dir) => {
                    let path = dir.join(weave_rl::card::CARD);
                    std::fs::read(&path).map_err(|e| ExperimentError::io(&path, e))?
                }
                None => crate::shipped::card_text(name)
                    .ok_or_else(|| ExperimentError::Run { run: r.key(), why: format!("no {name} policy is shipped") })?
                    .as_bytes()
                    .to_vec(),
            };
            lines.push(format!("policy = {}", sha(&card)));
        }
        let subject = |controller: ControllerKind| Subject {
            controller,
            settings: r.settings,
            predictor: self.predictor_of(r).to_string(),
            policy: policy.clone(),
        };
        lines.push(format!("behaviour.sim = {}", self.digests.digest(&subject(ControllerKind::Hdm))?));
        if r.benchmark.kind() != ControllerKind::Hdm {
            lines.push(format!("behaviour.{name} = {}", self.digests.digest(&subject(r.benchmark.kind()))?));
        }
        Ok(lines.join("\n") + "\n")
    }

    /// Record this build's fingerprint in every run of `runs` that has its metrics but no
    /// fingerprint (folders made before fingerprints existed), for a caller who knows that they
    /// were made with what this build would use; returns how many it stamped. A run whose
    /// recorded fingerprint differs is left as it is (stale).
    pub fn adopt(&self, runs: &[RunSpec]) -> Result<usize> {
        let mut stamped = 0;
        for r in runs {
            let path = self.run_dir(r).join(FINGERPRINT);
            if !self.has_metrics(r) || path.exists() {
                continue;
            }
            let text = self.fingerprint(r)?;
            weave_sim::output::write_atomic(&path, text.as_bytes()).map_err(|e| ExperimentError::io(&path, e))?;
            stamped += 1;
        }
        Ok(stamped)
    }

    /// Make every run of `runs` that is not finished, `jobs` at a time; all results in the order
    /// of `runs` (duplicates by key are made once).
    pub fn run(&self, runs: &[RunSpec]) -> Result<(Vec<RunResult>, RunCounts)> {
        let mut todo: Vec<&RunSpec> = Vec::new();
        for r in runs {
            if !self.is_finished(r) && !todo.iter().any(|t| t.key() == r.key()) {
                todo.push(r);
            }
        }
        // The slowest first (an MPC at high penetration), so that the pool ends evenly.
        todo.sort_by_key(|r| std::cmp::Reverse((r.benchmark.uses_mpc(), (r.penetration * 100.0).round() as i64)));
        let pb = if self.progress && !todo.is_empty() {
            let pb = ProgressBar::new(todo.len() as u64);
            pb.set_style(
                ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} runs {msg}")
                    .expect("valid template"),
            );
            pb
        } else {
            ProgressBar::hidden()
        };
        // Each worker takes the next run of the list: the runs start in the order above (a
        // parallel iterator would split the list and start one worker in its middle).
        let next = AtomicUsize::new(0);
        let done = AtomicUsize::new(0);
        let failures = Mutex::new(Vec::new());
        // The runs' own parallel work (the CAVs of a step) shares the same `jobs` threads.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(self.jobs.max(1))
            .build()
            .map_err(|e| ExperimentError::Run { run: "pool".into(), why: e.to_string() })?;
        pool.scope(|scope| {
            for _ in 0..self.jobs.max(1) {
                scope.spawn(|_| loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(r) = todo.get(i) else { break };
                    pb.set_message(r.key());
                    if let Err(e) = self.make(r) {
                        failures.lock().unwrap_or_else(|p| p.into_inner()).push((i, e));
                    }
                    pb.set_position(done.fetch_add(1, Ordering::Relaxed) as u64 + 1);
                });
            }
        });
        pb.finish_and_clear();
        let mut failures = failures.into_inner().unwrap_or_else(|p| p.into_inner());
        failures.sort_by_key(|(i, _)| *i);
        if let Some((_, e)) = failures.into_iter().next() {
            return Err(e);
        }
        // Every run is finished now (made here, or found finished above): none is stale.
        let results = self.load(runs, |_| false)?;
        let mut keys: Vec<String> = runs.iter().map(RunSpec::key).collect();
        keys.sort();
        keys.dedup();
        Ok((results, RunCounts { made: todo.len(), found: keys.len() - todo.len() }))
    }

    /// Read every run of `runs` as made, finished or stale, without making any (an error names
    /// the first that has no metrics).
    pub fn read(&self, runs: &[RunSpec]) -> Result<Vec<RunResult>> {
        self.load(runs, |r| !self.is_finished(r))
    }

    /// The metrics of every run of `runs`, each marked stale by `stale`.
    fn load(&self, runs: &[RunSpec], stale: impl Fn(&RunSpec) -> bool) -> Result<Vec<RunResult>> {
        let mut results = Vec::with_capacity(runs.len());
        for r in runs {
            let dir = self.run_dir(r);
            let path = dir.join("metrics.json");
            let text = std::fs::read_to_string(&path).map_err(|e| ExperimentError::io(&path, e))?;
            let metrics =
                serde_json::from_str(&text).map_err(|e| ExperimentError::Parse { path, why: e.to_string() })?;
            results.push(RunResult { spec: r.clone(), dir, metrics, stale: stale(r) });
        }
        Ok(results)
    }

    /// Whether every run of `runs` has been made (finished or stale).
    pub fn all_made(&self, runs: &[RunSpec]) -> bool {
        runs.iter().all(|r| self.has_metrics(r))
    }

    /// Make `r` unless it is finished (for a caller that spreads runs over other workers, such
    /// as the Python package's Ray sweep); true when it was made.
    pub fn ensure(&self, r: &RunSpec) -> Result<bool> {
        if self.is_finished(r) {
            return Ok(false);
        }
        self.make(r).map(|_| true)
    }

    /// The policy folder of a bi-level run trained for the run's setting: None for the shipped
    /// policy (a run that overrides neither the cell count nor the upper-level period).
    fn policy_dir(&self, r: &RunSpec) -> Result<Option<PathBuf>> {
        let name = r.benchmark.controller();
        match (r.overrides.cells_per_lane, r.overrides.upper_period_s) {
            (None, None) => Ok(None),
            (c, t) => {
                let shipped = setup::shipped_policy_setting(name);
                let cells = match c.or(shipped.map(|s| s.0)) {
                    Some(c) => c,
                    None => setup::apply(setup::scenario(&r.scenario)?, &r.overrides)?.road.cells_per_lane,
                };
                let t = t.or(shipped.map(|s| s.1)).unwrap_or(1.0);
                match setup::policy_for_setting(name, cells, t) {
                    Some(setup::PolicyAt::Shipped) => Ok(None),
                    Some(setup::PolicyAt::Folder(dir)) => Ok(Some(dir)),
                    None => Err(ExperimentError::Run {
                        run: r.key(),
                        why: format!("no policy of {name} was trained for {cells} cells per lane and a {t} s period"),
                    }),
                }
            }
        }
    }

    /// Make one run into a temporary folder and move it into place.
    fn make(&self, r: &RunSpec) -> Result<()> {
        let fail = |why: String| ExperimentError::Run { run: r.key(), why };
        let spec = setup::apply(setup::scenario(&r.scenario)?, &r.overrides)?;
        let fingerprint = self.fingerprint(r)?;
        // A trained upper level: the policy trained for the run's setting, with the lower level
        // it was trained on.
        let policy = if r.benchmark.kind().has_upper() { self.policy_dir(r)? } else { None };
        let source = setup::ControllerSource {
            settings: &r.settings,
            predictor: self.predictor_of(r),
            predictor_model: None,
            policy: policy.as_deref(),
            solver: Some(r.settings.mpc.solver),
        };
        let (mut controller, spec) = setup::build_controller(r.benchmark.kind(), &source, spec)?;
        let dir = self.run_dir(r);
        let tmp = partial_dir(&dir);
        let _ = std::fs::remove_dir_all(&tmp);
        let mut sim = Simulation::new(spec, r.seed)?;
        let start = Instant::now();
        sim.run(controller.as_mut(), |_| {});
        let wall = start.elapsed().as_secs_f64();
        let m = sim.metrics(controller.as_ref(), wall);
        let t = sim.timings(controller.as_ref(), wall);
        weave_sim::output::write_run(&tmp, &sim, &m, &t).map_err(|e| ExperimentError::io(&tmp, e))?;
        let scenario = toml::to_string(sim.spec()).map_err(|e| fail(e.to_string()))?;
        weave_sim::output::write_atomic(&tmp.join("scenario.toml"), scenario.as_bytes())
            .map_err(|e| ExperimentError::io(&tmp, e))?;
        weave_sim::output::write_atomic(&tmp.join(FINGERPRINT), fingerprint.as_bytes())
            .map_err(|e| ExperimentError::io(&tmp, e))?;
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(|e| ExperimentError::io(&dir, e))?;
        }
        std::fs::rename(&tmp, &dir).map_err(|e| ExperimentError::io(&dir, e))
    }
}

/// The sha256 of `v`'s TOML (every field, defaults included), hex.
fn toml_sha<T: serde::Serialize>(v: &T, r: &RunSpec) -> Result<String> {
    let text = toml::to_string(v).map_err(|e| ExperimentError::Run { run: r.key(), why: e.to_string() })?;
    Ok(weave_predict::store::sha256_hex(text.as_bytes()))
}

fn partial_dir(dir: &Path) -> PathBuf {
    let name = dir.file_name().and_then(|n| n.to_str()).unwrap_or("run");
    dir.with_file_name(format!("{name}.partial"))
}
