//! The structured solver against Clarabel on random problems of the MPC structure.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use weave_mpc::formulation::{build, constant_speed_reference, LaneProblem, MpcConfig, MpcWeights, Neighbour, Role};
use weave_mpc::solvers::structured::StructuredSettings;
use weave_mpc::{ClarabelSolver, QpSolver, QpStatus, StructuredSolver};

/// A random problem of the MPC structure; with `planned_speed_leaders`, the leaders of about half
/// of the problems (by start position) take the `weave` variant's row.
fn random_problem_with(rng: &mut ChaCha8Rng, planned_speed_leaders: bool) -> LaneProblem {
    let c = MpcConfig::default();
    let v0 = rng.random_range(2.0..27.0);
    let lane = rng.random_range(0..2) as f64;
    let y0 = (lane + 0.5) * 3.75 + rng.random_range(-0.4..0.4);
    let x0 = [rng.random_range(-100.0..400.0), y0, rng.random_range(-0.03..0.03), v0];
    let change = rng.random_bool(0.5);
    let target = if change { lane + 1.0 } else { lane };
    let (lo, hi) = (lane.min(target), lane.max(target));
    let weights = MpcWeights {
        effort: 0.05 * 10f64.powf(rng.random_range(-1.0..1.0)),
        exit_x: 0.25 * 10f64.powf(rng.random_range(-1.0..1.0)),
        exit_y: 0.5 * 10f64.powf(rng.random_range(-1.0..1.0)),
        vel: 0.5 * 10f64.powf(rng.random_range(-1.0..1.0)),
        acc: 0.05,
    };
    let mut neighbours = Vec::new();
    for j in 0..4 {
        let dx = rng.random_range(8.0..60.0) * if j % 2 == 0 { 1.0 } else { -1.0 };
        let ny = ((if j < 2 { lane } else { lane + 1.0 }) + 0.5) * 3.75;
        let vn = rng.random_range(0.0..28.0);
        // Leaders: the paper's row (time gap on the reference speed) or the `weave` variant's
        // (time gap on the planned speed, a v_t coefficient in the row), by the start position
        // so that the random sequence stays the same.
        let planned_speed = planned_speed_leaders && x0[0] > 150.0;
        let role = match (j % 2 == 0, j < 2 || change) {
            (true, true) if planned_speed => Role::LeaderPlannedSpeed,
            (true, true) => Role::Leader,
            (false, true) if j >= 2 => Role::Follower,
            _ => Role::Side,
        };
        let traj = (1..=c.horizon).map(|t| [x0[0] + dx + vn * c.dt * t as f64, ny, 0.0]).collect();
        neighbours.push(Neighbour { traj, speed: vn, role, lf: 1.4, lr: 1.4 });
    }
    // The `weave` variant's problems also bound the front end and the rear axle, not only the
    // centre of gravity.
    let ends: [f64; 2] = if planned_speed_leaders { [2.5, 1.4] } else { [0.0; 2] };
    let (a, b) = (y0 + ends[0] * x0[2], y0 - ends[1] * x0[2]);
    LaneProblem {
        x0,
        lf: 1.4,
        lr: 1.4,
        y_terminal: (target + 0.5) * 3.75,
        y_min: (lo * 3.75 + 1.0).min(a.min(b)),
        y_max: ((hi + 1.0) * 3.75 - 1.0).max(a.max(b)),
        body_ends: ends,
        v_max: 27.78f64.max(v0),
        u_min: [-9.0, -0.5],
        u_max: [3.0, 0.5],
        px_hat: x0[0] + 27.78 * 3.2,
        y_dest: (lane + 1.5) * 3.75,
        v_free: 27.78,
        v_target: 27.78,
        reference: constant_speed_reference(x0, c.horizon, c.dt),
        neighbours,
        weights,
        config: c,
    }
}

/// A solver with one change to the default settings.
fn solver_with(change: impl FnOnce(&mut StructuredSettings)) -> StructuredSolver {
    let mut s = StructuredSolver::default();
    change(&mut s.settings);
    s
}

fn random_problem(rng: &mut ChaCha8Rng) -> LaneProblem {
    random_problem_with(rng, false)
}

#[test]
fn random_feasible_problems_have_the_same_optimum_as_clarabel() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let (mut st, mut cl) = (StructuredSolver::default(), ClarabelSolver::with_tolerance(1e-10));
    let mut solved = 0;
    for i in 0..60 {
        let p = random_problem_with(&mut rng, true);
        let (qp, lay) = build(&p);
        let a = cl.solve(&qp);
        let b = st.solve(&qp);
        assert_eq!(a.status.is_usable(), b.status.is_usable(), "problem {i}: {:?} vs {:?}", a.status, b.status);
        if !a.status.is_usable() {
            continue;
        }
        solved += 1;
        let rel = (a.objective - b.objective).abs() / (1.0 + a.objective.abs());
        assert!(rel <= 1e-6, "problem {i}: objectives {} vs {}", a.objective, b.objective);
        for k in 0..2 {
            let d = (a.x[lay.u(0, k)] - b.x[lay.u(0, k)]).abs();
            assert!(d <= 1e-4, "problem {i}: first input {k} differs by {d}");
        }
        assert!(qp.max_violation(&b.x) <= 1e-6, "problem {i}: violation {}", qp.max_violation(&b.x));
    }
    assert!(solved >= 50, "only {solved} of 60 random problems were feasible");
}

#[test]
fn random_infeasible_problems_are_reported_infeasible() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut st = StructuredSolver::default();
    let mut checked = 0;
    for i in 0..20 {
        let mut p = random_problem(&mut rng);
        // The terminal lane centre outside the lateral bounds, or a lane change at standstill.
        if i % 2 == 0 {
            p.y_max = p.y_terminal - 0.5;
            p.y_min = p.y_min.min(p.y_max - 1.0).min(p.x0[1]);
            p.y_max = p.y_max.max(p.x0[1]);
            if p.y_terminal <= p.y_max {
                continue;
            }
        } else {
            p.x0[3] = 0.0;
            p.reference = constant_speed_reference(p.x0, 16, 0.2);
            p.y_terminal = p.x0[1] + 3.75;
            p.y_max = p.y_terminal + 1.0;
        }
        let (qp, _) = build(&p);
        let a = ClarabelSolver::default().solve(&qp);
        let b = st.solve(&qp);
        assert!(!a.status.is_usable(), "problem {i}: clarabel solved it");
        assert_eq!(b.status, QpStatus::PrimalInfeasible, "problem {i}");
        checked += 1;
    }
    // Both constructions must have produced cases (the first can be skipped when the random
    // terminal lane lies inside the bounds anyway).
    assert!(checked >= 15, "only {checked} of 20 problems were infeasible by construction");
}

#[test]
fn pruning_and_slack_compaction_do_not_change_the_optimum() {
    // Keeping every safety and bound row, the defaults, and leaving every row out first (so that
    // all active rows come back through the re-add check) must give the same optimum.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let solver = |margin: f64, fraction: f64| {
        let mut s = StructuredSolver::default();
        s.settings.prune_margin = margin;
        s.settings.bound_prune_fraction = fraction;
        s
    };
    let (mut all, mut default, mut none) =
        (solver(f64::INFINITY, f64::INFINITY), StructuredSolver::default(), solver(f64::NEG_INFINITY, 0.0));
    let mut compared = 0;
    for i in 0..30 {
        let (qp, lay) = build(&random_problem(&mut rng));
        let a = all.solve(&qp);
        for (name, s) in [("default", &mut default), ("none kept", &mut none)] {
            let b = s.solve(&qp);
            assert_eq!(a.status.is_usable(), b.status.is_usable(), "problem {i} ({name})");
            if a.status.is_usable() {
                let rel = (a.objective - b.objective).abs() / (1.0 + a.objective.abs());
                assert!(rel <= 1e-8, "problem {i} ({name}): objectives {} vs {}", a.objective, b.objective);
                assert!(qp.max_violation(&b.x) <= 1e-6, "problem {i} ({name})");
                let d = (0..2).map(|k| (a.x[lay.u(0, k)] - b.x[lay.u(0, k)]).abs()).fold(0.0, f64::max);
                assert!(d <= 1e-5, "problem {i} ({name}): first input differs by {d}");
                compared += 1;
            }
        }
    }
    assert!(compared >= 40);
    assert!(none.resolves > 0, "the re-add path was not exercised");
}

#[test]
fn a_reused_solver_answers_like_a_fresh_one() {
    // The solver keeps its buffers and the structure of the last sparsity pattern between
    // solves; neither may change an answer.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    // Without the carry (what the last answer says about the next pruning) a reused object
    // must answer byte for byte like a fresh one; the carry is tested below.
    let no_carry = || solver_with(|s| s.carry_active_bounds = false);
    let mut reused = no_carry();
    for i in 0..20 {
        let (qp, _) = build(&random_problem(&mut rng));
        let a = reused.solve(&qp);
        let b = no_carry().solve(&qp);
        assert_eq!((a.status, &a.x, a.iterations), (b.status, &b.x, b.iterations), "problem {i}");
        assert_eq!(a.objective.to_bits(), b.objective.to_bits(), "problem {i}");
    }
    // A QP of the same pattern whose structural coefficient changed (the new state's 1 in a
    // dynamics row) does not have the MPC structure any more and is refused, cached or not.
    let (mut qp, _) = build(&random_problem(&mut rng));
    let e = qp.a.iter().position(|&(i, _, v)| i == 0 && v == 1.0).expect("a new-state entry");
    qp.a[e].2 = 2.0;
    assert_eq!(reused.solve(&qp).status, QpStatus::Failed);
    assert_eq!(StructuredSolver::default().solve(&qp).status, QpStatus::Failed);
}

/// The problem of the next step: the vehicle and its neighbours moved on by one step.
fn next_step(p: &LaneProblem, rng: &mut ChaCha8Rng) -> LaneProblem {
    let mut n = p.clone();
    let dt = p.config.dt;
    n.x0[0] += p.x0[3] * dt;
    n.x0[3] = (p.x0[3] + rng.random_range(-0.3..0.3)).max(0.0);
    n.x0[1] += rng.random_range(-0.05..0.05);
    n.px_hat += p.v_free * dt;
    n.reference = constant_speed_reference(n.x0, p.config.horizon, dt);
    for nb in &mut n.neighbours {
        let last = *nb.traj.last().expect("a horizon");
        nb.traj.rotate_left(1);
        *nb.traj.last_mut().expect("a horizon") = [last[0] + nb.speed * dt, last[1], last[2]];
    }
    n
}

#[test]
fn carrying_the_last_answer_keeps_the_optimum_and_saves_re_solves() {
    // Sequences of consecutive steps of one CAV, solved by one object with the carry (as in
    // the loop) and by one without: the same optima, deterministic, and fewer re-solves.
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let with_carry = || solver_with(|s| s.carry_active_bounds = true);
    let (mut carry, mut plain) = (with_carry(), StructuredSolver::default());
    plain.settings.carry_active_bounds = false;
    let mut compared = 0;
    let (mut worst, mut worst_plain) = (0.0f64, 0.0f64);
    let mut tight = ClarabelSolver::with_tolerance(1e-10);
    let mut runs: Vec<Vec<u64>> = Vec::new();
    for seq in 0..12 {
        let mut p = random_problem(&mut rng);
        let mut again = with_carry();
        let mut bits = Vec::new();
        for step in 0..12 {
            let (qp, lay) = build(&p);
            let (a, b) = (carry.solve(&qp), plain.solve(&qp));
            let c = again.solve(&qp);
            assert_eq!(a.status.is_usable(), b.status.is_usable(), "sequence {seq} step {step}");
            if a.status.is_usable() {
                let rel = (a.objective - b.objective).abs() / (1.0 + b.objective.abs());
                assert!(rel <= 1e-8, "sequence {seq} step {step}: objectives {} vs {}", a.objective, b.objective);
                assert!(qp.max_violation(&a.x) <= 1e-6, "sequence {seq} step {step}");
                // The first input against Clarabel at 1e-10, with the carry and without: within
                // 1e-3, how far Clarabel's own default lands (on these random sequences both
                // reach 2e-4 at worst; the recorded sets stay under 1e-4, docs).
                let r = tight.solve(&qp);
                assert!(r.status.is_usable(), "sequence {seq} step {step}: clarabel {:?}", r.status);
                let du = |x: &[f64]| (0..2).map(|k| (x[lay.u(0, k)] - r.x[lay.u(0, k)]).abs()).fold(0.0, f64::max);
                let (da, db) = (du(&a.x), du(&b.x));
                worst = worst.max(da);
                worst_plain = worst_plain.max(db);
                assert!(db <= 1e-3, "sequence {seq} step {step}: first input {db} from clarabel's without the carry");
                assert!(
                    da <= 1e-3,
                    "sequence {seq} step {step}: first input {da} from clarabel's (without the carry {db})"
                );
                compared += 1;
            }
            bits.extend(c.x.iter().map(|v| v.to_bits()));
            p = next_step(&p, &mut rng);
        }
        runs.push(bits);
    }
    eprintln!(
        "{compared} solved; first input vs clarabel 1e-10: {worst:.2e} with the carry, {worst_plain:.2e} without; re-solves {} / {}",
        carry.resolves, plain.resolves
    );
    assert!(compared >= 100, "{compared} solved");
    assert!(
        carry.resolves < plain.resolves,
        "re-solves: {} with the carry, {} without",
        carry.resolves,
        plain.resolves
    );
    // Fresh objects fed the same sequences give the same bytes (the carry is part of the state).
    assert_same_bytes(17, &runs, StructuredSolver::default);
}

/// Fresh solver objects from `solver`, one per sequence, fed the random sequences of 12 steps
/// drawn from `seed`, answer with the bytes of `runs`.
fn assert_same_bytes(seed: u64, runs: &[Vec<u64>], solver: impl Fn() -> StructuredSolver) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for (seq, bits) in runs.iter().enumerate() {
        let mut p = random_problem(&mut rng);
        let mut again = solver();
        let mut b2 = Vec::new();
        for _ in 0..12 {
            let (qp, _) = build(&p);
            b2.extend(again.solve(&qp).x.iter().map(|v| v.to_bits()));
            p = next_step(&p, &mut rng);
        }
        assert_eq!(&b2, bits, "sequence {seq} is not deterministic");
    }
}

#[test]
fn keeping_the_rows_that_came_back_keeps_the_optimum_and_saves_re_solves() {
    // The random sequences of consecutive steps, solved by objects with the carry, with and
    // without keeping the safety rows that had to be added back: the same optima, fewer
    // re-solves with it.
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let mut plain = StructuredSolver::default();
    plain.settings.sticky_margin = 0.0;
    let mut sticky = StructuredSolver::default();
    assert!(sticky.settings.sticky_margin > 0.0, "on by default");
    let mut compared = 0;
    for seq in 0..16 {
        let mut p = random_problem(&mut rng);
        for step in 0..12 {
            let (qp, _) = build(&p);
            let (a, b) = (sticky.solve(&qp), plain.solve(&qp));
            assert_eq!(a.status.is_usable(), b.status.is_usable(), "sequence {seq} step {step}");
            if a.status.is_usable() {
                let rel = (a.objective - b.objective).abs() / (1.0 + b.objective.abs());
                assert!(rel <= 1e-8, "sequence {seq} step {step}: objectives {} vs {}", a.objective, b.objective);
                assert!(qp.max_violation(&a.x) <= 1e-6, "sequence {seq} step {step}");
                compared += 1;
            }
            p = next_step(&p, &mut rng);
        }
    }
    eprintln!("{compared} solved; re-solves: {} keeping the rows, {} without", sticky.resolves, plain.resolves);
    assert!(compared >= 150, "{compared} solved");
    assert!(
        sticky.resolves < plain.resolves,
        "re-solves: {} keeping the rows, {} without",
        sticky.resolves,
        plain.resolves
    );
}

#[test]
fn guessing_the_active_set_keeps_the_optimum_and_answers_most_steps() {
    // Sequences of consecutive steps, solved by objects with and without the active-set guess
    // (the last answer's active rows, one stage on): the same optima within the solver's
    // tolerance, first inputs as close to Clarabel's at 1e-10 as without the guess, many steps
    // answered by the guess alone, and the same bytes from a second object fed the same steps.
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    let guessing = StructuredSolver::default;
    let mut guess = guessing();
    assert!(guess.settings.active_set_guess, "on by default");
    assert!(guess.settings.carry_active_bounds, "the guess needs the carry");
    let mut plain = solver_with(|s| s.active_set_guess = false);
    let mut tight = ClarabelSolver::with_tolerance(1e-10);
    let (mut compared, mut worst, mut worst_plain) = (0, 0.0f64, 0.0f64);
    let mut runs: Vec<Vec<u64>> = Vec::new();
    for seq in 0..12 {
        let mut p = random_problem(&mut rng);
        let mut again = guessing();
        let mut bits = Vec::new();
        for step in 0..12 {
            let (qp, lay) = build(&p);
            let (a, b) = (guess.solve(&qp), plain.solve(&qp));
            bits.extend(again.solve(&qp).x.iter().map(|v| v.to_bits()));
            assert_eq!(a.status.is_usable(), b.status.is_usable(), "sequence {seq} step {step}");
            if a.status.is_usable() {
                let rel = (a.objective - b.objective).abs() / (1.0 + b.objective.abs());
                assert!(rel <= 1e-8, "sequence {seq} step {step}: objectives {} vs {}", a.objective, b.objective);
                assert!(qp.max_violation(&a.x) <= 1e-6, "sequence {seq} step {step}");
                let r = tight.solve(&qp);
                assert!(r.status.is_usable(), "sequence {seq} step {step}: clarabel {:?}", r.status);
                let du = |x: &[f64]| (0..2).map(|k| (x[lay.u(0, k)] - r.x[lay.u(0, k)]).abs()).fold(0.0, f64::max);
                worst = worst.max(du(&a.x));
                worst_plain = worst_plain.max(du(&b.x));
                compared += 1;
            }
            p = next_step(&p, &mut rng);
        }
        runs.push(bits);
    }
    eprintln!(
        "{compared} solved; {} of {} guesses answered; first input vs clarabel 1e-10: {worst:.2e} with the guess, {worst_plain:.2e} without",
        guess.guess_hits, guess.guesses
    );
    assert!(compared >= 100, "{compared} solved");
    assert_eq!(plain.guesses, 0, "the guess is off");
    // These random sequences jump more from step to step than traffic does (the recorded sets
    // of docs/structured-solver.md: 96-98 % answered); a fifth is the floor here.
    assert!(5 * guess.guess_hits >= guess.guesses && guess.guesses >= 100, "{} of {}", guess.guess_hits, guess.guesses);
    assert!(worst <= worst_plain.max(1e-4), "first input {worst} from clarabel's, {worst_plain} without the guess");
    assert_same_bytes(29, &runs, guessing);
}

#[test]
fn bad_settings_name_the_field() {
    assert!(StructuredSettings::default().validate().is_ok());
    let bad = StructuredSettings { eps: 0.0, ..Default::default() };
    assert!(bad.validate().unwrap_err().field == "eps");
    let bad = StructuredSettings { sticky_margin: -1.0, ..Default::default() };
    assert!(bad.validate().unwrap_err().field == "sticky_margin");
    let bad = StructuredSettings { bound_prune_fraction: f64::NAN, ..Default::default() };
    assert!(bad.validate().unwrap_err().field == "bound_prune_fraction");
    let bad = StructuredSettings { max_iter: 0, ..Default::default() };
    assert!(bad.validate().unwrap_err().field == "max_iter");
}
