//! `weave simulate` and `weave bench sim`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use weave_sim::output::{write_run, TrajectoryWriter};
use weave_sim::{ScenarioSpec, Simulation};

#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// Scenario TOML file (default: the built-in Basel scenario).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Controller of the CAVs (hdm, hlc-l, hlc-g, mpc, bilevel-g, bilevel-l, mpc-tuned).
    #[arg(long, default_value = "hdm")]
    pub controller: weave_control::ControllerKind,
    /// Policy folder of `--controller bilevel-g|bilevel-l|hlc-g` (from `weave train upper`), or
    /// the tuned weights' folder of `mpc-tuned` (`weights.toml` and `tune.toml` of `weave study
    /// tune-mpc`); default the shipped one, compiled in from crates/weave-experiments/models/<controller>.
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// HV trajectory predictor of the MPC: evolve (the shipped model), cv (constant velocity).
    #[arg(long, default_value = "evolve")]
    pub predictor: String,
    /// Model folder for `--predictor evolve` (default: the shipped one, compiled in).
    #[arg(long)]
    pub predictor_model: Option<PathBuf>,
    /// QP solver of the MPC (structured, clarabel; default structured, or the `--mpc-config`
    /// file's).
    #[arg(long)]
    pub qp_solver: Option<weave_mpc::SolverKind>,
    /// MPC formulation: weave (ours: urgency, gap seeking, V2V gap opening) or paper (the
    /// paper's plain formulation); default weave, or the `--mpc-config` file's.
    #[arg(long)]
    pub mpc_variant: Option<weave_control::MpcVariant>,
    /// TOML file of MPC settings (the keys of `weave_control::MpcSettings`: `variant`, `solver`,
    /// `[weights]`, `[config]`, `[structured]`, `[exits]`; omitted keys keep their defaults).
    #[arg(long)]
    pub mpc_config: Option<PathBuf>,
    /// TOML file of HLC settings for `--controller hlc-l` (the keys of `weave_control::HlcConfig`;
    /// omitted keys keep their defaults).
    #[arg(long)]
    pub hlc_config: Option<PathBuf>,
    /// CAV penetration rate in [0, 1] (overrides the scenario).
    #[arg(long)]
    pub penetration: Option<f64>,
    /// Master seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Measured duration after the warm-up [s] (overrides the scenario).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Output folder.
    #[arg(long, default_value = "runs/latest")]
    pub out: PathBuf,
    /// Also write trajectories.csv (one row per vehicle and step).
    #[arg(long)]
    pub trajectories: bool,
    /// Also write replay.json and the self-contained viewer page replay.html.
    #[arg(long)]
    pub replay: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Load the scenario (a file, or the built-in default) and apply the command-line overrides.
pub fn load_scenario(path: Option<&PathBuf>, penetration: Option<f64>, duration: Option<f64>) -> Result<ScenarioSpec> {
    let spec = match path {
        Some(p) => ScenarioSpec::from_file(p)?,
        None => ScenarioSpec::basel(),
    };
    let o = weave_experiments::setup::Overrides { penetration, duration_s: duration, ..Default::default() };
    weave_experiments::setup::apply(spec, &o).context("after applying the command-line overrides")
}

/// Read settings from a TOML file; unknown keys are errors naming the key (the CLI's one
/// reader: `weave train upper` uses it too).
pub(crate) fn read_toml<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> Result<T> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    toml::from_str(&text).with_context(|| format!("in {}", path.display()))
}

/// Read HLC settings from a TOML file; unknown keys and bad values are errors naming the field.
pub fn load_hlc_config(path: &std::path::Path) -> Result<weave_control::HlcConfig> {
    let cfg: weave_control::HlcConfig = read_toml(path)?;
    cfg.validate().with_context(|| format!("in {}", path.display()))?;
    Ok(cfg)
}

/// Read MPC settings from a TOML file; unknown keys and bad values are errors naming the field.
pub fn load_mpc_config(path: &std::path::Path) -> Result<weave_control::MpcSettings> {
    let cfg: weave_control::MpcSettings = read_toml(path)?;
    cfg.validate().with_context(|| format!("in {}", path.display()))?;
    Ok(cfg)
}

fn progress_bar(total: u64, quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(total);
    pb.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} steps {msg}")
            .expect("valid template"),
    );
    pb
}

pub fn simulate(a: SimulateArgs) -> Result<()> {
    let spec = load_scenario(a.scenario.as_ref(), a.penetration, a.duration)?;
    let mut mpc = match &a.mpc_config {
        Some(p) => load_mpc_config(p)?,
        None => weave_control::MpcSettings::default(),
    };
    if let Some(s) = a.qp_solver {
        mpc.solver = s;
    }
    if let Some(v) = a.mpc_variant {
        mpc.variant = v;
    }
    let hlc = match &a.hlc_config {
        Some(p) => load_hlc_config(p)?,
        None => weave_control::HlcConfig::default(),
    };
    let settings = weave_control::ControllerSettings { mpc, hlc };
    // Under a trained upper level the lower level runs with the settings the policy was trained
    // with (`--qp-solver` may replace its solver).
    let source = weave_experiments::setup::ControllerSource {
        settings: &settings,
        predictor: &a.predictor,
        predictor_model: a.predictor_model.as_deref(),
        policy: a.policy.as_deref(),
        solver: a.qp_solver,
    };
    let (mut controller, spec) = weave_experiments::setup::build_controller(a.controller, &source, spec)?;
    let mut sim = Simulation::new(spec, a.seed)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let mut traj = if a.trajectories { Some(TrajectoryWriter::create(&a.out.join("trajectories.csv"))?) } else { None };
    let mut recorder =
        if a.replay { Some(weave_replay::sim::SimRecorder::new(&sim, controller.name(), None)?) } else { None };
    let mut replay_err = None;
    let pb = progress_bar(sim.progress().1, a.quiet);
    let start = Instant::now();
    let mut io_err = None;
    while !sim.finished() {
        sim.step(controller.as_mut());
        if let Some(w) = traj.as_mut() {
            if let Err(e) = w.write_step(&sim) {
                io_err.get_or_insert(e);
            }
        }
        // Stepped here rather than through `Simulation::run`: the recorder also asks the
        // controller for its cell values.
        if let Some(r) = recorder.as_mut() {
            if let Err(e) = r.record(&sim, controller.as_ref()) {
                replay_err.get_or_insert(e);
            }
        }
        let (k, _) = sim.progress();
        if k % 50 == 0 {
            pb.set_position(k);
            pb.set_message(format!("t = {:.0} s, {} vehicles", sim.time(), sim.vehicles().len()));
        }
    }
    pb.finish_and_clear();
    if let Some(e) = replay_err {
        return Err(e).context("recording the replay");
    }
    if let Some(e) = io_err {
        return Err(e).context("writing trajectories.csv");
    }
    let wall = start.elapsed().as_secs_f64();
    if let Some(w) = traj {
        w.finish().context("writing trajectories.csv")?;
    }
    let m = sim.metrics(controller.as_ref(), wall);
    let timings = sim.timings(controller.as_ref(), wall);
    write_run(&a.out, &sim, &m, &timings).with_context(|| format!("writing outputs into {}", a.out.display()))?;
    write_scenario(&a.out, sim.spec())?;
    let replay_page = match recorder {
        Some(r) => {
            let replay = r.finish();
            let page = crate::replay::write_outputs(&replay, &a.out)?;
            Some((page, replay))
        }
        None => None,
    };
    println!(
        "{} / {} / penetration {:.2} / seed {}: speed {:.1} km/h, exit flow {:.0} veh/(lane h), misses {}, collisions {}",
        m.scenario, m.controller, m.penetration, m.seed, m.space_mean_speed_kmh, m.exit_flow_veh_per_lane_h, m.misses, m.collisions
    );
    println!(
        "correct-exit flow {:.0} veh/(lane h), total time spent {:.1} veh h (delay {:.1}), {}",
        m.correct_exit_flow_veh_per_lane_h,
        m.time_spent.total_time_spent_veh_h,
        m.time_spent.total_delay_veh_h,
        match m.breakdown_time_s {
            Some(t) => format!("broke down at t = {t:.0} s ({} congested minutes)", m.congested_minutes),
            None => "no breakdown".into(),
        }
    );
    if let Some(c) = &m.capacity {
        println!(
            "breakdown at t = {:.0} s: pre-breakdown {:.0}, discharge {:.0} veh/(lane h), capacity drop {:.1} %",
            c.breakdown_time_s,
            c.pre_breakdown_flow_veh_per_lane_h,
            c.discharge_flow_veh_per_lane_h,
            100.0 * c.capacity_drop
        );
    }
    println!(
        "arrived {}, entered {}, departed {}, in network {}, queued {}; {:.2} s wall, {:.1} M vehicle-updates/s",
        m.arrived,
        m.entered,
        m.departed,
        m.in_network_end,
        m.queued_end,
        wall,
        m.vehicle_updates as f64 / wall / 1e6
    );
    if let Some((page, replay)) = &replay_page {
        crate::replay::print_summary(page, replay);
    }
    println!("outputs in {}", a.out.display());
    Ok(())
}

/// The scenario as run (command-line overrides applied), so that the folder is self-describing
/// and `weave replay` can rebuild a viewer from trajectories.csv.
fn write_scenario(dir: &std::path::Path, spec: &ScenarioSpec) -> Result<()> {
    let text = toml::to_string(spec).context("serialising the scenario")?;
    weave_sim::output::write_atomic(&dir.join("scenario.toml"), text.as_bytes())
        .with_context(|| format!("writing {}", dir.join("scenario.toml").display()))
}

#[derive(Args, Debug)]
pub struct BenchSimArgs {
    /// Scenario TOML file (default: the built-in Basel scenario).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Repetitions; the best is reported.
    #[arg(long, default_value_t = 3)]
    pub repeat: u32,
}

pub fn bench_sim(a: BenchSimArgs) -> Result<()> {
    let spec = load_scenario(a.scenario.as_ref(), Some(0.0), None)?;
    let mut best = f64::INFINITY;
    let mut updates = 0;
    for r in 0..a.repeat {
        let mut sim = Simulation::new(spec.clone(), a.seed)?;
        let mut c = weave_control::Hdm;
        let t = Instant::now();
        sim.run(&mut c, |_| {});
        let w = t.elapsed().as_secs_f64();
        updates = sim.vehicle_updates();
        println!("run {}: {:.3} s wall, {} vehicle-updates", r + 1, w, updates);
        best = best.min(w);
    }
    let simulated = spec.total_s();
    println!(
        "bench sim ({}, HVs only, one thread, {:.0} s simulated incl. warm-up): {:.2} M vehicle-updates/s, real-time factor {:.0}x (best of {})",
        spec.name,
        simulated,
        updates as f64 / best / 1e6,
        simulated / best,
        a.repeat
    );
    Ok(())
}
