//! Scenario helpers shared by the closed-loop tests.

use weave_sim::spec::InitialVehicleSpec;
use weave_sim::ScenarioSpec;

/// The default road without demand or warm-up, run for `duration` seconds.
pub fn empty(duration: f64) -> ScenarioSpec {
    let mut s = ScenarioSpec::basel();
    s.demand = None;
    s.warmup_s = 0.0;
    s.duration_s = duration;
    s
}

/// An initial vehicle.
pub fn veh(lane: u8, x: f64, v: f64, kind: &str, dest: &str) -> InitialVehicleSpec {
    InitialVehicleSpec { lane, x_m: x, speed_mps: v, kind: kind.into(), destination: dest.into() }
}
