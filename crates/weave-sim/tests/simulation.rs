mod common;

use common::{Cruise, Hdm};
use weave_sim::output::{write_run, TrajectoryWriter};
use weave_sim::{Simulation, VehicleKind};

#[test]
fn lone_onramp_vehicle_completes_its_change_inside_the_zone() {
    let mut s = common::empty_basel(60.0);
    s.vehicles = vec![common::vehicle(0, -100.0, 25.0, "mainline")];
    let mut sim = Simulation::new(s, 1).expect("valid scenario");
    let mut done_at = None;
    while !sim.finished() && !sim.vehicles().is_empty() {
        sim.step(&mut Hdm);
        let Some(v) = sim.vehicles().first() else { break };
        if done_at.is_none() && v.lane == 1 && v.target_lane.is_none() {
            done_at = Some(v.state.x);
        }
    }
    let x = done_at.expect("the change completed");
    assert!((0.0..535.0).contains(&x), "completed at x = {x}");
    assert_eq!(sim.counters().misses, 0);
    assert_eq!(sim.counters().departed, 1);
}

fn assert_conservation(sim: &Simulation) {
    for r in sim.cumulative() {
        assert_eq!(r.arrived, r.queued + r.in_network + r.departed, "at t = {}", r.time_s);
        assert_eq!(r.entered, r.in_network + r.departed, "at t = {}", r.time_s);
    }
}

#[test]
fn peak_runs_have_no_collisions_and_conserve_vehicles() {
    for seed in [1, 2, 3] {
        let mut sim = Simulation::new(common::peak(10.0), seed).expect("valid scenario");
        sim.run(&mut Hdm, |_| {});
        let c = sim.counters();
        assert_eq!(c.collisions, 0, "seed {seed}: {:?}", sim.collision_events());
        assert!(c.arrived > 1000, "seed {seed}: only {} arrivals", c.arrived);
        assert_conservation(&sim);
        assert!(sim.cumulative().len() > 80);
        assert!(sim.cumulative().iter().all(|r| r.time_s.fract() == 0.0 || r.time_s == 600.0));
    }
}

#[test]
fn mixed_fleet_with_hdm_has_no_collisions() {
    let mut s = common::peak(10.0);
    s.fleet.penetration = 0.5;
    let mut sim = Simulation::new(s, 4).expect("valid scenario");
    sim.run(&mut Hdm, |_| {});
    assert_eq!(sim.counters().collisions, 0);
    assert!(sim.vehicles().iter().any(|v| v.kind == VehicleKind::Cav));
    assert_conservation(&sim);
}

fn run_bytes(seed: u64, penetration: f64, dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut s = common::peak(3.0);
    s.fleet.penetration = penetration;
    let mut sim = Simulation::new(s, seed).expect("valid scenario");
    let mut w = TrajectoryWriter::create(&dir.join("trajectories.csv")).unwrap();
    sim.run(&mut Hdm, |s| w.write_step(s).unwrap());
    w.finish().unwrap();
    let m = sim.metrics(&Hdm, 0.0);
    write_run(dir, &sim, &m, &sim.timings(&Hdm, 0.0)).unwrap();
    ["metrics.json", "cumulative.csv", "aggregates.csv", "trajectories.csv"]
        .iter()
        .map(|f| (f.to_string(), std::fs::read(dir.join(f)).unwrap()))
        .collect()
}

#[test]
fn same_seed_gives_byte_identical_outputs() {
    let base = std::env::temp_dir().join(format!("weave-det-{}", std::process::id()));
    let a = run_bytes(7, 0.3, &base.join("a"));
    let b = run_bytes(7, 0.3, &base.join("b"));
    for ((fa, ba), (_, bb)) in a.iter().zip(&b) {
        assert!(ba == bb, "{fa} differs between identical runs");
    }
    let c = run_bytes(8, 0.3, &base.join("c"));
    assert!(a[1].1 != c[1].1, "a different seed should give a different run");
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn controller_and_penetration_do_not_change_the_arrival_process() {
    let arrivals = |pen: f64, cruise: bool| {
        let mut s = common::peak(3.0);
        s.fleet.penetration = pen;
        let mut sim = Simulation::new(s, 11).expect("valid scenario");
        if cruise {
            sim.run(&mut Cruise, |_| {});
        } else {
            sim.run(&mut Hdm, |_| {});
        }
        sim.cumulative().iter().map(|r| (r.time_s, r.arrived)).collect::<Vec<_>>()
    };
    let base = arrivals(0.0, false);
    assert_eq!(base, arrivals(0.6, false));
    assert_eq!(base, arrivals(0.6, true));
    assert_eq!(base, arrivals(1.0, true));
    // And the arrival list itself, vehicle by vehicle, is independent of the run length.
    let mut short = common::peak(2.0);
    let long = common::peak(10.0);
    short.fleet.penetration = 0.9;
    let a = weave_sim::demand::generate(&short, 5);
    let b = weave_sim::demand::generate(&long, 5);
    assert_eq!(a[..], b[..a.len()]);
}

#[test]
fn cell_state_counts_vehicles_in_the_zone() {
    let mut sim = Simulation::new(common::peak(1.0), 2).expect("valid scenario");
    sim.run(&mut Hdm, |_| {});
    let cells = sim.cell_states();
    assert_eq!(cells.len(), 60);
    let in_zone = sim.vehicles().iter().filter(|v| (0.0..535.0).contains(&v.state.x)).count() as u32;
    assert_eq!(cells.iter().map(|c| c.count).sum::<u32>(), in_zone);
    for c in &cells {
        assert!((0.0..=1.0).contains(&c.lane_change_occupancy));
        assert!(c.mean_speed >= 0.0);
    }
}

#[test]
fn platoon_follows_the_scripted_leader_without_collision() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/platoon.toml")).unwrap();
    let spec = weave_sim::ScenarioSpec::from_toml(&text).unwrap();
    let mut sim = Simulation::new(spec, 1).expect("valid scenario");
    let mut min_gap = f64::INFINITY;
    while !sim.finished() {
        sim.step(&mut Hdm);
        let vs = sim.vehicles();
        // The leader follows its profile exactly.
        assert!(
            (vs[0].state.speed - weave_sim::scripted::speed_at(&sim.spec().scripted[0].profile, sim.time())).abs()
                < 1e-9
        );
        for w in vs.windows(2) {
            min_gap = min_gap.min(w[1].gap_to(&w[0]));
        }
    }
    assert_eq!(sim.counters().collisions, 0);
    assert!(min_gap > 2.0, "min gap {min_gap}");
}

#[test]
fn hdm_cavs_reproduce_the_hv_only_run() {
    let run = |pen: f64| {
        let mut s = common::peak(3.0);
        s.fleet.penetration = pen;
        let mut sim = Simulation::new(s, 9).expect("valid scenario");
        sim.run(&mut Hdm, |_| {});
        (sim.aggregates().to_vec(), sim.cumulative().to_vec())
    };
    assert_eq!(run(0.0), run(0.7));
}

#[test]
fn insertion_behind_a_leader_faster_than_the_limit_is_not_blocked() {
    // Regression: the candidate insertion speed v_max * 10 / 10 could round below v_max, so a
    // leader at or above the speed limit blocked its lane's entry for good.
    let mut s = common::peak(1.0);
    s.warmup_s = 0.0;
    // Short enough that the fast leaders are still on the road at the end.
    s.duration_s = 20.0;
    s.demand.as_mut().unwrap().total_veh_h = vec![3000.0];
    s.vehicles = vec![common::vehicle(1, -250.0, 30.0, "mainline"), common::vehicle(2, -250.0, 30.0, "mainline")];
    // 94 km/h is a speed whose float value v satisfies v * 10 / 10 < v.
    s.drivers.desired_speed_kmh = weave_sim::spec::Dist::Fixed { value: 94.0 };
    s.road.speed_limit_kmh = 120.0;
    let mut sim = Simulation::new(s, 12).expect("valid scenario");
    sim.run(&mut Hdm, |_| {});
    assert!(sim.vehicles().iter().any(|v| v.id < 2), "a fast leader left the road");
    assert!(sim.counters().arrived > 8);
    assert!(sim.queued() <= 1, "{} vehicles still queued", sim.queued());
}

#[test]
fn cell_states_match_a_hand_computed_case() {
    use weave_sim::spec::InitialVehicleSpec;
    let veh = |lane: u8, x: f64, v: f64, dest: &str| InitialVehicleSpec {
        lane,
        x_m: x,
        speed_mps: v,
        kind: "hv".into(),
        destination: dest.into(),
    };
    let mut s = weave_sim::ScenarioSpec::basel();
    s.demand = None;
    s.warmup_s = 0.0;
    s.duration_s = 1.0;
    // 20 cells of 26.75 m per lane. Lane 1, cell 0 (x in [0, 26.75)): two mainline cars at 20
    // and 30 m/s and one off-ramp car at 10 m/s -> count 3, mean 20 m/s, occupancy 1/3.
    // Lane 0, cell 19 (x in [508.25, 535)): one mainline car -> occupancy 1. Lane 2 at x = 600
    // is outside the zone; lane 0 at x = -50 (on-ramp) too.
    s.vehicles = vec![
        veh(1, 2.0, 20.0, "mainline"),
        veh(1, 12.0, 30.0, "mainline"),
        veh(1, 24.0, 10.0, "offramp"),
        veh(0, 520.0, 15.0, "mainline"),
        veh(2, 600.0, 25.0, "mainline"),
        veh(0, -50.0, 25.0, "mainline"),
    ];
    let sim = Simulation::new(s, 1).expect("valid scenario");
    let cells = sim.cell_states();
    assert_eq!(cells.len(), 60);
    let a = &cells[20];
    assert_eq!(a.count, 3);
    assert!((a.mean_speed - 20.0).abs() < 1e-12 && (a.lane_change_occupancy - 1.0 / 3.0).abs() < 1e-12, "{a:?}");
    let b = &cells[19];
    assert_eq!((b.count, b.mean_speed, b.lane_change_occupancy), (1, 15.0, 1.0));
    let others: u32 = cells.iter().enumerate().filter(|(i, _)| *i != 19 && *i != 20).map(|(_, c)| c.count).sum();
    assert_eq!(others, 0, "every other cell is empty");
}
