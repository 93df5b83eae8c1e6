use weave_sim::bicycle::{BicycleParams, KinematicState};

const BIKE: BicycleParams = BicycleParams { lf: 1.4, lr: 1.4 };

#[test]
fn straight_line_without_steering() {
    let mut s = KinematicState { x: 0.0, y: 1.0, heading: 0.0, speed: 10.0 };
    for _ in 0..50 {
        s = BIKE.step(s, 1.0, 0.0, 0.2);
    }
    // 10 s at 1 m/s^2 from 10 m/s: x = 100 + 50, v = 20.
    assert!((s.x - 150.0).abs() < 1e-9);
    assert!((s.speed - 20.0).abs() < 1e-9);
    assert_eq!(s.y, 1.0);
    assert_eq!(s.heading, 0.0);
}

#[test]
fn constant_steer_turning_radius() {
    let steer = 0.1f64;
    let beta = (0.5 * steer.tan()).atan();
    let r = 1.4 / beta.sin();
    assert!((BIKE.turning_radius(steer) - r).abs() < 1e-12);
    // Drive a full circle and check every point is at distance R from the centre.
    let mut s = KinematicState { x: 0.0, y: 0.0, heading: 0.0, speed: 5.0 };
    // Centre: to the left of the initial course (heading + beta), at distance R.
    let (cx, cy) = (-r * beta.sin(), r * beta.cos());
    for _ in 0..400 {
        s = BIKE.step(s, 0.0, steer, 0.2);
        let d = ((s.x - cx).powi(2) + (s.y - cy).powi(2)).sqrt();
        assert!((d - r).abs() < 1e-6, "distance {d} vs radius {r}");
    }
    // Yaw rate v sin(beta) / l_r.
    assert!((BIKE.yaw_rate(5.0, steer) - 5.0 * beta.sin() / 1.4).abs() < 1e-12);
}

#[test]
fn speed_never_negative() {
    let s = BIKE.step(KinematicState { x: 0.0, y: 0.0, heading: 0.0, speed: 1.0 }, -9.0, 0.0, 0.2);
    assert_eq!(s.speed, 0.0);
    assert!((s.x - 1.0 / 18.0).abs() < 1e-12);
}

#[test]
fn inverse_steering_matches_yaw_rate() {
    for r in [-0.2, -0.01, 0.0, 0.05, 0.3] {
        let d = BIKE.steer_for_yaw_rate(20.0, r);
        assert!((BIKE.yaw_rate(20.0, d) - r).abs() < 1e-9);
    }
}
