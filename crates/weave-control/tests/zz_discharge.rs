//! Exploratory (not shipped): queue discharge of a standing platoon, CAVs against HVs.
use weave_control::{ConstantVelocity, MpcController, MpcSettings};
use weave_sim::spec::ScriptedSpec;
use weave_sim::Simulation;
mod common;
use common::{empty, veh};

fn discharge(kind: &str, gap: f64) {
    let mut s = empty(60.0);
    let x0 = -150.0;
    s.scripted =
        vec![ScriptedSpec { lane: 2, x_m: x0, profile: vec![[0.0, 0.0], [2.0, 0.0], [14.5, 25.0], [60.0, 25.0]] }];
    let n = 14;
    s.vehicles = (1..=n).map(|k| veh(2, x0 - (5.0 + gap) * k as f64, 0.0, kind, "mainline")).collect();
    let mut mpc = MpcController::new(MpcSettings::default(), Box::new(ConstantVelocity));
    let mut sim = Simulation::new(s, 3).unwrap();
    let line = x0 + 30.0;
    let mut cross: Vec<Option<f64>> = vec![None; 64];
    let mut start: Vec<Option<f64>> = vec![None; 64];
    let mut prev: Vec<f64> = vec![f64::NEG_INFINITY; 64];
    while !sim.finished() {
        sim.step(&mut mpc);
        for v in sim.vehicles() {
            let k = v.id as usize;
            if start[k].is_none() && v.state.speed > 2.0 {
                start[k] = Some(sim.time());
            }
            if cross[k].is_none() && prev[k] < line && v.state.x >= line {
                cross[k] = Some(sim.time());
            }
            prev[k] = v.state.x;
        }
    }
    let c: Vec<f64> = cross.iter().flatten().copied().collect();
    let st: Vec<String> = start.iter().flatten().map(|t| format!("{t:.1}")).collect();
    let h: Vec<String> = c.windows(2).map(|w| format!("{:.2}", w[1] - w[0])).collect();
    let mean = if c.len() > 5 { (c[c.len() - 1] - c[3]) / (c.len() - 4) as f64 } else { f64::NAN };
    println!("{kind} gap {gap}: crossings {} headways {:?} mean (after 3rd) {mean:.2} s = {:.0} veh/h; starts {:?}; collisions {}", c.len(), h, 3600.0 / mean, st, sim.counters().collisions);
}

#[test]
#[ignore]
fn queue_discharge() {
    for kind in ["hv", "cav"] {
        for gap in [2.0, 3.0] {
            discharge(kind, gap);
        }
    }
}
