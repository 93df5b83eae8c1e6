mod common;

use weave_sim::driver::lane_change_accels;
use weave_sim::mobil::{LaneChangeAccels, MobilParams};
use weave_sim::{Controller, Simulation};

fn m() -> MobilParams {
    MobilParams { politeness: 0.2, threshold: 0.1, safe_decel: 4.0 }
}

#[test]
fn symmetric_case_stays() {
    // Identical situations on both lanes: every before equals its after.
    let a = LaneChangeAccels {
        own_before: 0.3,
        own_after: 0.3,
        new_follower_before: -0.2,
        new_follower_after: -0.2,
        old_follower_before: 0.1,
        old_follower_after: 0.1,
    };
    assert_eq!(m().incentive(&a, 0.2, 0.0), 0.0);
    assert!(!m().wants_change(&a, 0.0));
}

#[test]
fn unsafe_target_gap_refuses_even_with_large_gain() {
    let a = LaneChangeAccels { own_before: -3.0, own_after: 1.0, new_follower_after: -5.0, ..Default::default() };
    assert!(!m().is_safe(&a));
    assert!(!m().wants_change(&a, 10.0));
}

#[test]
fn clear_gain_changes() {
    let a = LaneChangeAccels { own_before: -1.0, own_after: 0.5, ..Default::default() };
    assert!(m().wants_change(&a, 0.0));
}

#[test]
fn symmetric_traffic_on_the_road_does_not_trigger_a_change() {
    // Two main lanes (no auxiliary lane), the same leader distance on both: no change.
    let mut s = common::empty_basel(20.0);
    s.road.auxiliary_lane = false;
    s.vehicles = vec![
        common::vehicle(0, 0.0, 25.0, "mainline"),
        common::vehicle(0, 40.0, 25.0, "mainline"),
        common::vehicle(1, 40.0, 25.0, "mainline"),
    ];
    let mut sim = Simulation::new(s, 1).expect("valid scenario");
    let view = sim.view();
    let a = lane_change_accels(&view, 0, &view.vehicles[0].driver.idm, 1);
    assert!((a.own_after - a.own_before).abs() < 1e-12);
    let mut hdm = Hdm;
    while !sim.finished() {
        sim.step(&mut hdm);
        assert!(sim.vehicles().iter().all(|v| v.target_lane.is_none()));
    }
}

#[test]
fn mandatory_change_toward_the_destination() {
    // A vehicle on main lane 1 bound for the off-ramp moves to lane 0 inside the weaving zone.
    let mut s = common::empty_basel(60.0);
    s.vehicles = vec![common::vehicle(1, -50.0, 25.0, "offramp")];
    let mut sim = Simulation::new(s, 3).expect("valid scenario");
    let mut hdm = Hdm;
    let mut lane_at_end = None;
    while !sim.finished() && !sim.vehicles().is_empty() {
        sim.step(&mut hdm);
        let Some(v) = sim.vehicles().first() else { break };
        if v.target_lane.is_some() {
            assert!(v.state.x >= 0.0, "change started outside the weaving zone");
        }
        if v.left_weaving_zone && lane_at_end.is_none() {
            lane_at_end = Some(v.lane);
        }
    }
    assert_eq!(lane_at_end, Some(0));
    assert_eq!(sim.counters().misses, 0);
}

struct Hdm;
impl Controller for Hdm {
    fn name(&self) -> &str {
        "hdm"
    }
    fn control(&mut self, view: &weave_sim::WorldView<'_>, cavs: &[usize], out: &mut [weave_sim::Command]) {
        for (o, &s) in out.iter_mut().zip(cavs) {
            *o = weave_sim::driver::human_command(view, s);
        }
    }
}
