//! Scenario builders shared by the integration tests.
#![allow(dead_code)]

use weave_sim::spec::InitialVehicleSpec;
use weave_sim::{Command, Controller, ScenarioSpec, WorldView};

/// The default scenario without demand, for placing single vehicles.
pub fn empty_basel(duration: f64) -> ScenarioSpec {
    let mut s = ScenarioSpec::basel();
    s.demand = None;
    s.warmup_s = 0.0;
    s.duration_s = duration;
    s
}

pub fn vehicle(lane: u8, x: f64, v: f64, dest: &str) -> InitialVehicleSpec {
    InitialVehicleSpec { lane, x_m: x, speed_mps: v, kind: "hv".into(), destination: dest.into() }
}

/// Ten minutes at the peak demand of the default scenario, after a 5-minute warm-up.
pub fn peak(minutes: f64) -> ScenarioSpec {
    let mut s = ScenarioSpec::basel();
    let d = s.demand.as_mut().unwrap();
    let peak = d.total_veh_h.iter().cloned().fold(0.0, f64::max);
    d.total_veh_h = vec![peak];
    d.warmup_veh_h = Some(peak);
    s.warmup_s = 300.0;
    s.duration_s = minutes * 60.0;
    s
}

/// CAVs driven like HVs (the HDM controller lives in weave-control; the sim tests stay local).
pub struct Hdm;
impl Controller for Hdm {
    fn name(&self) -> &str {
        "hdm"
    }
    fn control(&mut self, view: &WorldView<'_>, cavs: &[usize], out: &mut [Command]) {
        for (o, &s) in out.iter_mut().zip(cavs) {
            *o = weave_sim::driver::human_command(view, s);
        }
    }
}

/// CAVs that keep their lane and speed: a different controller for the arrival-process test.
pub struct Cruise;
impl Controller for Cruise {
    fn name(&self) -> &str {
        "cruise"
    }
    fn control(&mut self, view: &WorldView<'_>, cavs: &[usize], out: &mut [Command]) {
        for (o, &s) in out.iter_mut().zip(cavs) {
            let mut c = weave_sim::driver::human_command(view, s);
            c.target_lane = None;
            c.steer = 0.0;
            *o = c;
        }
    }
}
