//! The run measures beyond Edie's: correct-exit flow, total time spent and delay, surrogate
//! safety, the breakdown flag, and the common random numbers that paired comparisons rest on.

mod common;

use std::collections::BTreeMap;

use common::{Cruise, Hdm};
use weave_sim::capacity::breakdown;
use weave_sim::detectors::AggregateRow;
use weave_sim::safety::time_to_collision;
use weave_sim::time_spent::TimeSpent;
use weave_sim::{Controller, Simulation};

#[test]
fn correct_exit_flow_leaves_out_the_misses() {
    // Two drivers pass the zone end (x = 535) in the first seconds: a through driver on lane 2
    // (correct) and an off-ramp driver on lane 2 (a miss, too late to change).
    let mut s = common::empty_basel(60.0);
    s.vehicles = vec![common::vehicle(2, 520.0, 25.0, "mainline"), common::vehicle(2, 525.0, 25.0, "offramp")];
    let mut sim = Simulation::new(s, 1).unwrap();
    sim.run(&mut Hdm, |_| {});
    let m = sim.metrics(&Hdm, 0.0);
    assert_eq!(m.misses, 1);
    // 2 passages in 60 s over 3 lanes: 40 veh/(lane h); 1 correct: 20.
    assert!((m.exit_flow_veh_per_lane_h - 40.0).abs() < 1e-9, "{}", m.exit_flow_veh_per_lane_h);
    assert!((m.correct_exit_flow_veh_per_lane_h - 20.0).abs() < 1e-9, "{}", m.correct_exit_flow_veh_per_lane_h);
}

#[test]
fn total_time_spent_and_delay_follow_their_definitions() {
    // Two drivers on the road for the whole 20 s (none reaches the road end), one starting from
    // rest: TTS = 2 x 20 s; the delay is the sum of max(0, dt - dx / v_f) over their steps.
    let mut s = common::empty_basel(20.0);
    s.vehicles = vec![common::vehicle(1, -200.0, 0.0, "mainline"), common::vehicle(2, 0.0, 20.0, "mainline")];
    let v_free = s.road.speed_limit_kmh / 3.6;
    let mut sim = Simulation::new(s, 4).unwrap();
    let dt = sim.spec().dt_s;
    let mut last: Vec<f64> = sim.vehicles().iter().map(|v| v.state.x).collect();
    let mut delay = 0.0;
    sim.run(&mut Hdm, |sim| {
        for (v, x0) in sim.vehicles().iter().zip(last.iter_mut()) {
            delay += (dt - (v.state.x - *x0) / v_free).max(0.0);
            *x0 = v.state.x;
        }
    });
    assert_eq!(sim.vehicles().len(), 2);
    let t = sim.time_spent();
    assert!((t.road_s - 40.0).abs() < 1e-9, "{}", t.road_s);
    assert_eq!(t.queue_s, 0.0);
    assert!((t.delay_s - delay).abs() < 1e-9, "{} against {delay}", t.delay_s);
    assert!(delay > 5.0, "the driver starting from rest loses time: {delay}");
    let m = sim.metrics(&Hdm, 0.0);
    assert!((m.time_spent.total_time_spent_veh_h - 40.0 / 3600.0).abs() < 1e-12);
    // A queued vehicle-second is all delay.
    let mut q = TimeSpent::default();
    q.add_queue(3, 2.0);
    q.add_move(10.0, 1.0, 20.0);
    assert_eq!((q.queue_s, q.road_s, q.total_s()), (6.0, 1.0, 7.0));
    assert!((q.delay_s - 6.5).abs() < 1e-12, "{}", q.delay_s);
}

#[test]
fn time_to_collision_is_gap_over_closing_speed() {
    // Follower at x = 100 m, 30 m/s; leader at 130 m, 10 m/s; 5 m long: gap 25 m, closing
    // 20 m/s, TTC 1.25 s. A slower follower has none.
    let mut s = common::empty_basel(0.2);
    s.vehicles = vec![common::vehicle(1, 100.0, 30.0, "mainline"), common::vehicle(1, 130.0, 10.0, "mainline")];
    let mut sim = Simulation::new(s, 2).unwrap();
    let (f, l) = (&sim.vehicles()[0], &sim.vehicles()[1]);
    assert!((time_to_collision(f, l).unwrap() - 1.25).abs() < 1e-12);
    assert_eq!(time_to_collision(l, f), None, "the leader is not behind the follower");
    // After one step (the follower brakes) the TTC is still below 1.5 s: one of the two
    // vehicle-steps counts below both thresholds; the leader has nobody ahead.
    sim.step(&mut Hdm);
    let m = sim.metrics(&Hdm, 0.0);
    assert_eq!(m.safety.ttc_below_1_5s_share_hv, 0.5);
    assert_eq!(m.safety.ttc_below_3s_share_hv, 0.5);
    assert!(m.safety.ttc_below_1_5s_share_cav.is_nan(), "no CAV, no CAV share");
    assert!(m.safety.cav_jerk_abs_p99_mps3.is_nan());
    assert_eq!(m.safety.hard_brakes_hv, 1, "the follower brakes hard: {}", sim.vehicles()[0].accel);
}

fn minute(m: usize, speed_kmh: f64) -> AggregateRow {
    // Edie over one minute with the same time spent in every minute: speed = flow / density.
    AggregateRow {
        t_start_s: 60.0 * m as f64,
        flow_veh_h_lane: speed_kmh,
        density_veh_km_lane: 1.0,
        speed_kmh,
        exit_flow_veh_h_lane: 1500.0,
        misses: 0,
    }
}

#[test]
fn the_breakdown_flag_follows_the_averaged_speed() {
    // 80 km/h for minutes 0-5, then 30 km/h: the 5-minute averages are 70 (minute 6), 60
    // (minute 7, not below) and 50 (minute 8): breakdown at minute 8, two congested minutes.
    let rows: Vec<AggregateRow> = (0..10).map(|m| minute(m, if m < 6 { 80.0 } else { 30.0 })).collect();
    let b = breakdown(&rows).unwrap();
    assert_eq!(b.time_s, 480.0);
    assert_eq!(b.congested_minutes, 2);
    let free: Vec<AggregateRow> = (0..10).map(|m| minute(m, 80.0)).collect();
    assert_eq!(breakdown(&free), None);
    // A run shorter than the window is judged over the whole run; no minutes, no flag.
    assert!(breakdown(&[minute(0, 20.0), minute(1, 20.0)]).is_some());
    assert_eq!(breakdown(&[]), None);
}

#[test]
fn two_controllers_at_one_rate_and_seed_get_the_same_arrivals_fleet_and_drivers() {
    // Common random numbers: every vehicle that entered, matched by its arrival (time, origin),
    // has the same destination, kind and driver under both controllers.
    let trips = |c: &mut dyn Controller| {
        let mut s = common::peak(3.0);
        s.fleet.penetration = 0.6;
        let mut sim = Simulation::new(s, 17).unwrap();
        let mut seen = BTreeMap::new();
        sim.run(c, |sim| {
            for v in sim.vehicles() {
                let key = (v.arrival_time.to_bits(), format!("{:?}", v.origin));
                seen.entry(key).or_insert_with(|| format!("{:?} {:?} {:?}", v.destination, v.kind, v.driver));
            }
        });
        (seen, sim.arrivals().to_vec())
    };
    let (a, arrivals_a) = trips(&mut Hdm);
    let (b, arrivals_b) = trips(&mut Cruise);
    assert_eq!(arrivals_a, arrivals_b, "the arrival lists differ");
    let common: Vec<_> = a.keys().filter(|k| b.contains_key(k)).collect();
    assert!(common.len() > 400, "only {} vehicles in both runs", common.len());
    for k in common {
        assert_eq!(a[k], b[k], "vehicle arriving at {k:?}");
    }
}
