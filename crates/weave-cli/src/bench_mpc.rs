//! `weave bench mpc`: record the MPC QPs of a short real run, save them, and time the solver on
//! the same set.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use weave_control::MpcController;
use weave_mpc::formulation::build;
use weave_mpc::record::{read_set, write_set};
use weave_mpc::{ClarabelSolver, QpSolver};
use weave_sim::Simulation;

use crate::simulate::load_scenario;

#[derive(Args, Debug)]
pub struct BenchMpcArgs {
    /// Scenario file (default: the built-in scenario at its peak demand, held constant).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// CAV penetration rate.
    #[arg(long, default_value_t = 1.0)]
    pub penetration: f64,
    /// Measured duration [s].
    #[arg(long, default_value_t = 60.0)]
    pub duration: f64,
    /// Warm-up [s].
    #[arg(long, default_value_t = 30.0)]
    pub warmup: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Record the QPs of every N-th step.
    #[arg(long, default_value_t = 5)]
    pub record_every: u64,
    /// Where the recorded QP set goes.
    #[arg(long, default_value = "runs/bench_mpc/qps.bin")]
    pub out: PathBuf,
    /// Time an existing QP set instead of running the simulation.
    #[arg(long)]
    pub set: Option<PathBuf>,
}

fn q(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

pub fn bench_mpc(a: BenchMpcArgs) -> Result<()> {
    let path = match &a.set {
        Some(p) => p.clone(),
        None => record(&a)?,
    };
    let (header, problems) =
        read_set(&mut std::fs::File::open(&path).with_context(|| format!("opening {}", path.display()))?)
            .with_context(|| format!("reading {}", path.display()))?;
    println!("QP set {} ({header}): {} problems", path.display(), problems.len());
    // Offline, one thread, a fresh solver per problem sequence of the set (in-place updates
    // between consecutive problems, as in the loop).
    let mut solver = ClarabelSolver::default();
    let mut times = Vec::with_capacity(problems.len());
    let mut failed = 0;
    for p in &problems {
        let (qp, _) = build(p);
        let t = Instant::now();
        let s = solver.solve(&qp);
        times.push(t.elapsed().as_secs_f64() * 1e6);
        failed += usize::from(!s.status.is_usable());
    }
    println!(
        "clarabel on the set, one thread: median {:.0} us, p99 {:.0} us per QP; {} not solved",
        q(&mut times.clone(), 0.5),
        q(&mut times, 0.99),
        failed
    );
    Ok(())
}

fn record(a: &BenchMpcArgs) -> Result<PathBuf> {
    let mut spec = load_scenario(a.scenario.as_ref(), Some(a.penetration), Some(a.duration))?;
    if a.scenario.is_none() {
        if let Some(d) = spec.demand.as_mut() {
            let peak = d.total_veh_h.iter().cloned().fold(0.0, f64::max);
            d.total_veh_h = vec![peak];
            d.warmup_veh_h = Some(peak);
        }
    }
    spec.warmup_s = a.warmup;
    spec.validate()?;
    let mut sim = Simulation::new(spec, a.seed);
    let mut mpc = MpcController::default();
    mpc.record_every(a.record_every);
    let t = Instant::now();
    sim.run(&mut mpc, |_| {});
    let wall = t.elapsed().as_secs_f64();
    let (solves, failed, fallbacks) = mpc.counts();
    let (su, du) = mpc.timings();
    let (mut su, mut du) = (su.to_vec(), du.to_vec());
    println!(
        "run: {} s + {} s warm-up at penetration {}, seed {}: {:.1} s wall end to end on {} threads; {} QPs, {} failed, {} fallbacks",
        a.duration,
        a.warmup,
        a.penetration,
        a.seed,
        wall,
        rayon::current_num_threads(),
        solves,
        failed,
        fallbacks
    );
    println!(
        "in the loop: median {:.0} us, p99 {:.0} us per QP; median {:.0} us, p99 {:.0} us per CAV decision",
        q(&mut su, 0.5),
        q(&mut su, 0.99),
        q(&mut du, 0.5),
        q(&mut du, 0.99)
    );
    if let Some(d) = a.out.parent() {
        std::fs::create_dir_all(d)?;
    }
    let header = format!(
        "weave bench mpc --penetration {} --duration {} --warmup {} --seed {} --record-every {}{}",
        a.penetration,
        a.duration,
        a.warmup,
        a.seed,
        a.record_every,
        a.scenario.as_ref().map(|s| format!(" --scenario {}", s.display())).unwrap_or_default()
    );
    let mut bytes = Vec::new();
    write_set(&mut bytes, &header, mpc.recorded())?;
    weave_sim::output::write_atomic(&a.out, &bytes)?;
    Ok(a.out.clone())
}
