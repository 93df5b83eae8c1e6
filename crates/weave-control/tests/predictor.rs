use weave_control::{ConstantVelocity, Hdm, Scene, TrajectoryPredictor};
use weave_sim::spec::InitialVehicleSpec;
use weave_sim::{ScenarioSpec, Simulation};

#[test]
fn constant_velocity_matches_a_straight_cruise() {
    let mut s = ScenarioSpec::basel();
    s.demand = None;
    s.warmup_s = 0.0;
    s.duration_s = 10.0;
    s.vehicles = vec![InitialVehicleSpec {
        lane: 1,
        x_m: 0.0,
        speed_mps: 20.0,
        kind: "hv".into(),
        destination: "mainline".into(),
    }];
    let sim = Simulation::new(s, 1).expect("valid scenario");
    let view = sim.view();
    let p = cv(&view);
    assert_eq!(p.len(), 1);
    assert_eq!(p[0].len(), 16);
    for (k, q) in p[0].iter().enumerate() {
        assert!((q[0] - 20.0 * 0.2 * (k + 1) as f64).abs() < 1e-9);
        assert!((q[1] - 5.625).abs() < 1e-12);
    }
    // A vehicle with a heading moves along its course.
    let mut sim = sim;
    sim.step(&mut Hdm);
    let mut vehicles = sim.vehicles().to_vec();
    vehicles[0].state.heading = 0.1;
    vehicles[0].steer = 0.0;
    vehicles[0].target_lane = Some(2);
    let view = weave_sim::WorldView { vehicles: &vehicles, ..sim.view() };
    let p = cv(&view);
    let v = vehicles[0].state.speed;
    assert!((p[0][3][0] - vehicles[0].state.x - 0.8 * v * 0.1f64.cos()).abs() < 1e-9);
    assert!((p[0][3][1] - vehicles[0].state.y - 0.8 * v * 0.1f64.sin()).abs() < 1e-9);
    // ... and stops at the centre of the signalled lane (9.375 m).
    assert!((p[0][15][1] - 9.375).abs() < 1e-12);
    // Without a signal it stays at its own lane centre.
    vehicles[0].target_lane = None;
    let view = weave_sim::WorldView { vehicles: &vehicles, ..sim.view() };
    let p = cv(&view);
    assert!((p[0][15][1] - vehicles[0].state.y).abs() < 1e-12);
}

fn cv(view: &weave_sim::WorldView<'_>) -> Vec<weave_control::Trajectory> {
    ConstantVelocity.predict(view, &[Scene { ego: 0, hvs: vec![0] }], 16, 0.2).remove(0)
}
