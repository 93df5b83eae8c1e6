//! Closed-loop checks of the MPC controller on the simulator.

use weave_control::MpcController;
use weave_sim::spec::ScriptedSpec;
use weave_sim::{Controller, ScenarioSpec, Simulation, VehicleKind};

mod common;
use common::{empty, veh};

#[test]
fn lone_onramp_cav_completes_its_change_inside_the_zone_without_abandoning_it() {
    let mut s = empty(40.0);
    s.vehicles = vec![veh(0, -100.0, 25.0, "cav", "mainline")];
    let mut sim = Simulation::new(s, 1).expect("valid scenario");
    let mut mpc = MpcController::default();
    let (mut started, mut done_at) = (None, None);
    while !sim.finished() {
        sim.step(&mut mpc);
        let Some(v) = sim.vehicles().first() else { break };
        if v.target_lane.is_some() && started.is_none() {
            started = Some(v.state.x);
        }
        if started.is_some() && done_at.is_none() {
            if v.lane == 1 {
                done_at = Some(v.state.x);
            } else {
                assert_eq!(v.target_lane, Some(1), "change abandoned at x = {}", v.state.x);
            }
        }
    }
    let x = done_at.expect("change completed");
    assert!(started.unwrap() >= 0.0 && x < 535.0, "started {started:?}, done at {x}");
    assert_eq!(sim.counters().misses, 0);
    let (solves, _, fallbacks) = mpc.counts();
    assert!(solves > 0);
    assert_eq!(fallbacks, 0);
    assert!(mpc.max_violation() <= 1e-6);
}

#[test]
fn offramp_cav_finds_a_gap_in_dense_main_lane_traffic() {
    let mut s = empty(40.0);
    // A dense HV stream on lane 1 (a car every 35 m at 20 m/s: 2060 veh/h), the CAV on lane 2
    // bound for the off-ramp: it must cross lane 1 and reach lane 0 before x = 535 m.
    s.vehicles = (0..11).map(|k| veh(1, -290.0 + 35.0 * k as f64, 20.0, "hv", "mainline")).collect();
    s.vehicles.push(veh(2, -150.0, 20.0, "cav", "offramp"));
    let mut sim = Simulation::new(s, 2).expect("valid scenario");
    let mut mpc = MpcController::default();
    let mut lane_at_end = None;
    while !sim.finished() && lane_at_end.is_none() {
        sim.step(&mut mpc);
        if let Some(v) = sim.vehicles().iter().find(|v| v.kind == VehicleKind::Cav) {
            if v.left_weaving_zone {
                lane_at_end = Some(v.lane);
            }
        }
    }
    assert_eq!(lane_at_end, Some(0));
    assert_eq!(sim.counters().collisions, 0);
    assert_eq!(sim.counters().misses, 0);
}

/// One lane of 2 km; a scripted leader 40 m ahead brakes from 25 m/s to standstill at 6 m/s^2
/// (t = 5 to 9.2 s) and stands until `duration`; a CAV follows at 25 m/s.
fn behind_a_braking_leader(duration: f64) -> ScenarioSpec {
    let mut s = empty(duration);
    s.road.auxiliary_lane = false;
    s.road.main_lanes = 1;
    s.road.upstream_m = 0.0;
    s.road.weaving_m = 2000.0;
    s.road.downstream_m = 0.0;
    s.scripted = vec![ScriptedSpec {
        lane: 0,
        x_m: 100.0,
        profile: vec![[0.0, 25.0], [5.0, 25.0], [9.2, 0.0], [duration, 0.0]],
    }];
    s.vehicles = vec![veh(0, 60.0, 25.0, "cav", "mainline")];
    s
}

#[test]
fn cav_behind_a_hard_braking_leader_keeps_a_safe_gap() {
    let s = behind_a_braking_leader(30.0);
    let mut sim = Simulation::new(s, 3).expect("valid scenario");
    let mut mpc = MpcController::default();
    let mut min_gap = f64::INFINITY;
    while !sim.finished() {
        sim.step(&mut mpc);
        let v = sim.vehicles();
        min_gap = min_gap.min(v[1].gap_to(&v[0]));
    }
    let v = sim.vehicles();
    assert_eq!(sim.counters().collisions, 0);
    assert!(min_gap > 1.0, "min gap {min_gap}");
    // Stopped, up to the slow creep of the soft safety terms (docs/mpc.md).
    assert!(v[1].state.speed < 0.5, "still at {} m/s", v[1].state.speed);
}

fn short_peak(penetration: f64, seconds: f64) -> ScenarioSpec {
    let mut s = ScenarioSpec::basel();
    let d = s.demand.as_mut().unwrap();
    d.total_veh_h = vec![4800.0];
    d.warmup_veh_h = Some(4800.0);
    s.warmup_s = seconds;
    s.duration_s = seconds;
    s.fleet.penetration = penetration;
    s
}

#[test]
fn short_peak_runs_have_no_collisions_at_20_60_100_percent() {
    for (pen, seed) in [(0.2, 1), (0.6, 2), (1.0, 3)] {
        let mut sim = Simulation::new(short_peak(pen, 20.0), seed).expect("valid scenario");
        let mut mpc = MpcController::default();
        sim.run(&mut mpc, |_| {});
        let c = sim.counters();
        assert_eq!(c.collisions, 0, "penetration {pen}: {:?}", sim.collision_events());
        for r in sim.cumulative() {
            assert_eq!(r.arrived, r.queued + r.in_network + r.departed);
        }
        let (solves, _, fallbacks) = mpc.counts();
        assert!(solves > 100, "penetration {pen}: {solves} solves");
        assert!(fallbacks * 100 <= solves, "penetration {pen}: {fallbacks} fallbacks of {solves} solves");
        // The structured solver stops at a relative tolerance of 1e-8 (`eps_settled`) on rows
        // whose terms are positions of up to ~500 m: absolute violations up to 8.1e-6 m on the
        // 10-minute peak at 20-80 % (calibration seeds 101-120, 2026-12-24).
        assert!(mpc.max_violation() <= 1e-5, "violation {}", mpc.max_violation());
        let stats: std::collections::BTreeMap<String, f64> = mpc.stats().into_iter().collect();
        for k in ["mpc_solves", "mpc_fallbacks"] {
            assert!(stats.contains_key(k));
        }
        let timings: std::collections::BTreeMap<String, f64> =
            weave_sim::Controller::timings(&mpc).into_iter().collect();
        for k in ["mpc_solve_us_median", "mpc_solve_us_p99"] {
            assert!(timings.contains_key(k) && !stats.contains_key(k), "{k} is a timing, not a metric");
        }
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut sim = Simulation::new(short_peak(0.5, 10.0), 5).expect("valid scenario");
            let mut mpc = MpcController::default();
            sim.run(&mut mpc, |_| {});
            sim.vehicles().iter().map(|v| (v.id, v.state.x.to_bits(), v.state.y.to_bits())).collect::<Vec<_>>()
        })
    };
    assert_eq!(run(1), run(2));
}

/// The full safety check of the issue: 10-minute peak runs at 20, 60 and 100 % penetration.
/// About 4 minutes in release on 2 cores, so not in the default run:
/// `cargo test --release -p weave-control --test mpc -- --ignored`.
#[test]
#[ignore = "10-minute closed-loop runs; run with --release -- --ignored"]
fn ten_minute_peak_runs_have_no_collisions() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/basel_peak.toml")).unwrap();
    // Calibration seeds, never test seeds: passing these after a change is no tuning on 1-20.
    for (pen, seed) in [(0.2, 101), (0.6, 102), (1.0, 103), (0.2, 104), (0.6, 105), (1.0, 106)] {
        let mut spec = ScenarioSpec::from_toml(&text).unwrap();
        spec.fleet.penetration = pen;
        let mut sim = Simulation::new(spec, seed).expect("valid scenario");
        let mut mpc = MpcController::default();
        sim.run(&mut mpc, |_| {});
        assert_eq!(sim.counters().collisions, 0, "penetration {pen}, seed {seed}: {:?}", sim.collision_events());
        let (solves, _, fallbacks) = mpc.counts();
        assert!(fallbacks * 1000 <= solves, "penetration {pen}, seed {seed}: {fallbacks} fallbacks");
    }
}

#[test]
fn the_creep_behind_a_stopped_leader_stops() {
    // The soft safety terms let a stopped CAV creep towards a standing leader; the creep must
    // end with a gap above the contact guard's 1 m, not go on until contact.
    let s = behind_a_braking_leader(90.0);
    let mut sim = Simulation::new(s, 3).expect("valid scenario");
    let mut mpc = MpcController::default();
    let (mut x_at_60, mut min_gap) = (None, f64::INFINITY);
    while !sim.finished() {
        sim.step(&mut mpc);
        let v = sim.vehicles();
        min_gap = min_gap.min(v[1].gap_to(&v[0]));
        if x_at_60.is_none() && sim.time() >= 60.0 {
            x_at_60 = Some(v[1].state.x);
        }
    }
    let v = sim.vehicles();
    let crept = v[1].state.x - x_at_60.unwrap();
    eprintln!("gap at the end {:.3} m, min {min_gap:.3} m, crept {crept:.4} m over the last 30 s", v[1].gap_to(&v[0]));
    assert_eq!(sim.counters().collisions, 0);
    assert!(min_gap > 1.0, "min gap {min_gap}");
    assert!(crept < 0.05, "crept {crept} m in the last 30 s");
    assert!(v[1].state.speed < 0.01, "still at {} m/s", v[1].state.speed);
}
