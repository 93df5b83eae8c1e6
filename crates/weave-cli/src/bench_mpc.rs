//! `weave bench mpc`: record the MPC QPs of a short real run, save them, and time the solver on
//! the same set.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use weave_control::MpcController;
use weave_mpc::formulation::build;
use weave_mpc::record::{read_streams, write_streams};
use weave_mpc::{ClarabelSolver, QpSolver, SolverKind, StructuredSolver};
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
    /// Solver(s) to time on the set: structured, clarabel or both (side by side, with the ratio
    /// and the agreement of the optima). The run itself uses structured unless clarabel is named.
    #[arg(long, default_value = "both")]
    pub qp_solver: String,
    /// Relative tolerance of the structured solver on the set (its default 1e-11).
    #[arg(long, default_value_t = 1e-11)]
    pub structured_eps: f64,
    /// Pruning margin of the structured solver's safety rows on the set [m] (its default 1).
    #[arg(long, default_value_t = 1.0)]
    pub structured_prune_margin: f64,
    /// Box fraction from which the structured solver leaves bound rows out first (its default 0.3;
    /// 1 keeps every bound).
    #[arg(long, default_value_t = 0.3)]
    pub structured_bound_fraction: f64,
    /// Do not carry the active bounds from one solve of a stream to the next (for comparison).
    #[arg(long)]
    pub structured_no_carry: bool,
    /// How near an answer must stay to a safety row that had to be added back for the row to
    /// be kept in the next solve of the stream [m] (its default 2; 0 turns this off).
    #[arg(long, default_value_t = 2.0)]
    pub structured_sticky_margin: f64,
    /// Do not try the last answer's active set, shifted by a step, before the interior-point
    /// iteration (`active_set_guess`, on by default; docs/structured-solver.md).
    #[arg(long)]
    pub structured_no_guess: bool,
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
        read_streams(&mut std::fs::File::open(&path).with_context(|| format!("opening {}", path.display()))?)
            .with_context(|| format!("reading {}", path.display()))?;
    println!("QP set {} ({header}): {} problems", path.display(), problems.len());
    let which = a.qp_solver.as_str();
    if !matches!(which, "structured" | "clarabel" | "both") {
        anyhow::bail!("--qp-solver must be structured, clarabel or both, got {which}");
    }
    // One thread, both solvers on the same problem one after the other. The structured solver
    // keeps one object per stream (CAV and lane option), as the loop does, so that what it
    // carries from one solve to the next (the active bounds) is what it carries in the loop;
    // Clarabel keeps one object (its in-place updates only need the same pattern).
    let (mut cl, mut tight) = (ClarabelSolver::default(), ClarabelSolver::with_tolerance(1e-10));
    let mut st_settings = StructuredSolver::default().settings;
    st_settings.eps = a.structured_eps;
    st_settings.prune_margin = a.structured_prune_margin;
    st_settings.bound_prune_fraction = a.structured_bound_fraction;
    st_settings.carry_active_bounds = !a.structured_no_carry;
    st_settings.sticky_margin = a.structured_sticky_margin;
    st_settings.active_set_guess = !a.structured_no_guess;
    st_settings.validate().map_err(anyhow::Error::msg)?;
    let mut streams: std::collections::BTreeMap<u64, StructuredSolver> = std::collections::BTreeMap::new();
    let mut iters: Vec<f64> = Vec::new();
    // Time and iterations of the QPs answered by one solve, of those that needed a re-solve
    // (a left-out row violated by the first answer), and of the first solve of each stream.
    let mut by_kind: [(Vec<f64>, Vec<f64>); 3] = Default::default();
    let (mut tc, mut ts) = (Vec::new(), Vec::new());
    let mut worst_u_cl = 0.0f64;
    let (mut worst_obj, mut worst_u, mut worst_u_tight, mut verdicts, mut solved) =
        (0.0f64, 0.0f64, 0.0f64, 0usize, 0usize);
    for (stream, p) in &problems {
        let first = !streams.contains_key(stream);
        let st = streams.entry(*stream).or_insert_with(|| {
            let mut s = StructuredSolver::default();
            s.settings = st_settings;
            s
        });
        let (qp, lay) = build(p);
        let mut ra = None;
        if which != "structured" {
            let t = Instant::now();
            ra = Some(cl.solve(&qp));
            tc.push(t.elapsed().as_secs_f64() * 1e6);
        }
        let mut rb = None;
        if which != "clarabel" {
            let before = st.resolves;
            let t = Instant::now();
            let r = st.solve(&qp);
            let us = t.elapsed().as_secs_f64() * 1e6;
            ts.push(us);
            iters.push(f64::from(r.iterations));
            let kind = if first { 2 } else { usize::from(st.resolves > before) };
            by_kind[kind].0.push(us);
            by_kind[kind].1.push(f64::from(r.iterations));
            rb = Some(r);
        }
        if let (Some(ra), Some(rb)) = (ra, rb) {
            if ra.status.is_usable() != rb.status.is_usable() {
                verdicts += 1;
                println!(
                    "different verdicts: clarabel {:?}, structured {:?} ({} iterations)",
                    ra.status, rb.status, rb.iterations
                );
                continue;
            }
            if !ra.status.is_usable() {
                continue;
            }
            solved += 1;
            worst_obj = worst_obj.max((ra.objective - rb.objective).abs() / (1.0 + ra.objective.abs()));
            let du = |x: &[f64], y: &[f64]| (0..2).map(|k| (x[lay.u(0, k)] - y[lay.u(0, k)]).abs()).fold(0.0, f64::max);
            worst_u = worst_u.max(du(&ra.x, &rb.x));
            let rt = tight.solve(&qp);
            if rt.status.is_usable() {
                worst_u_tight = worst_u_tight.max(du(&rt.x, &rb.x));
                worst_u_cl = worst_u_cl.max(du(&rt.x, &ra.x));
            }
        }
    }
    let report = |name: &str, t: &mut Vec<f64>| {
        let (m, p) = (q(&mut t.clone(), 0.5), q(t, 0.99));
        println!("{name} on the set, one thread: median {m:.0} us, p99 {p:.0} us per QP");
        m
    };
    let mc = if tc.is_empty() { f64::NAN } else { report("clarabel", &mut tc) };
    let ms = if ts.is_empty() { f64::NAN } else { report("structured", &mut ts) };
    if !iters.is_empty() {
        let mean = iters.iter().sum::<f64>() / iters.len() as f64;
        println!(
            "structured iterations (tolerance {:.0e}): median {:.0}, p99 {:.0}, mean {mean:.1}; {} pruned-row re-solves",
            a.structured_eps,
            q(&mut iters.clone(), 0.5),
            q(&mut iters, 0.99),
            streams.values().map(|s| s.resolves).sum::<u64>()
        );
        let (tried, hits) = streams.values().fold((0u64, 0u64), |(t, h), s| (t + s.guesses, h + s.guess_hits));
        println!("active-set guesses: {hits} of {tried} answered the QP (the rest went on to the iteration)");
        let names = ["solved once", "re-solved", "first of a stream"];
        for ((t, it), name) in by_kind.iter_mut().zip(names) {
            if !t.is_empty() {
                println!(
                    "  {name}: {} QPs, median {:.0} / p99 {:.0} us, iterations median {:.0} / p99 {:.0}",
                    t.len(),
                    q(t, 0.5),
                    q(t, 0.99),
                    q(it, 0.5),
                    q(it, 0.99)
                );
            }
        }
    }
    if which == "both" {
        println!("ratio clarabel / structured (median): {:.1}x", mc / ms);
        println!(
            "agreement on {solved} solved QPs: worst relative objective difference {worst_obj:.2e}; worst first-input difference {worst_u:.2e} vs clarabel (1e-8), {worst_u_tight:.2e} vs clarabel at 1e-10; {verdicts} different feasibility verdicts"
        );
        println!("for scale: clarabel at 1e-8 vs clarabel at 1e-10, worst first-input difference {worst_u_cl:.2e}");
    }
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
    let mut sim = Simulation::new(spec, a.seed)?;
    let solver = if a.qp_solver == "clarabel" { SolverKind::Clarabel } else { SolverKind::Structured };
    let mut mpc = MpcController::new(
        weave_control::MpcSettings { solver, ..Default::default() },
        Box::new(weave_control::ConstantVelocity),
    );
    mpc.record_every(a.record_every);
    let t = Instant::now();
    sim.run(&mut mpc, |_| {});
    let wall = t.elapsed().as_secs_f64();
    let (solves, failed, fallbacks) = mpc.counts();
    let (su, du) = mpc.timings();
    let (mut su, mut du) = (su.to_vec(), du.to_vec());
    println!(
        "run ({}): {} s + {} s warm-up at penetration {}, seed {}: {:.1} s wall end to end on {} threads; {} QPs, {} failed, {} fallbacks",
        solver.name(),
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
    write_streams(&mut bytes, &header, mpc.recorded(), mpc.recorded_streams())?;
    weave_sim::output::write_atomic(&a.out, &bytes)?;
    Ok(a.out.clone())
}
