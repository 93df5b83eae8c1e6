//! The MPC takes the step, the lane width and the vehicle circles from the scenario, never from
//! defaults that the scenario contradicts.

use weave_control::mpc::settings::covering_radius;
use weave_control::MpcController;
use weave_sim::{ScenarioSpec, Simulation};

#[test]
fn the_covering_radius_follows_the_vehicle_size() {
    // The default car: circles at the axles (1.4 m from the centre) reach the corners at
    // sqrt(1.1^2 + 1^2) = 1.487 m, rounded up to 1.5 m, the paper's setting.
    assert_eq!(covering_radius(5.0, 2.0, 1.4, 1.4), 1.5);
    // A 10 m x 2.5 m vehicle with axles 3 m out: corners at sqrt(2^2 + 1.25^2) = 2.36 m.
    assert_eq!(covering_radius(10.0, 2.5, 3.0, 3.0), 2.4);
    // Short axle offsets: the corners decide; long ones: the half-way points between circles.
    assert_eq!(covering_radius(4.0, 2.0, 0.2, 0.2), 2.1);
    assert_eq!(covering_radius(6.0, 1.0, 3.0, 3.0), 1.6);
    // Every corner of the rectangle lies inside one of the circles.
    for (l, w, lf, lr) in [(5.0, 2.0, 1.4, 1.4), (12.0, 2.55, 4.0, 5.0), (3.0, 1.5, 1.0, 0.5)] {
        let r = covering_radius(l, w, lf, lr);
        for (cx, cy) in [(0.5 * l, 0.5 * w), (-0.5 * l, 0.5 * w)] {
            let inside = [lf, 0.0, -lr].iter().any(|c: &f64| (cx - c).hypot(cy) <= r + 1e-12);
            assert!(inside, "corner ({cx}, {cy}) of {l} x {w} outside circles of radius {r}");
        }
    }
}

#[test]
fn a_scenario_with_a_finer_step_and_longer_vehicles_reaches_the_qps() {
    let mut spec = ScenarioSpec::basel();
    spec.dt_s = 0.1;
    spec.warmup_s = 20.0;
    spec.duration_s = 20.0;
    spec.fleet.penetration = 0.5;
    spec.fleet.length_m = 10.0;
    spec.fleet.width_m = 2.5;
    spec.fleet.lf_m = 3.0;
    spec.fleet.lr_m = 3.0;
    spec.road.lane_width_m = 4.0;
    let mut sim = Simulation::new(spec, 3).expect("valid scenario");
    let mut mpc = MpcController::default();
    assert_eq!(mpc.settings().config.dt, 0.2, "the default before the first step");
    sim.run(&mut mpc, |_| {});
    let c = mpc.settings().config;
    assert_eq!((c.dt, c.lane_width, c.circle_radius), (0.1, 4.0, 2.4));
    let (solves, _, _) = mpc.counts();
    assert!(solves > 100, "{solves} solves");
    assert_eq!(sim.counters().collisions, 0, "{:?}", sim.collision_events());
}
