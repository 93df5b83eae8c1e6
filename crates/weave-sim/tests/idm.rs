use weave_sim::idm::IdmParams;

fn p() -> IdmParams {
    IdmParams { desired_speed: 30.0, time_gap: 1.5, min_gap: 2.0, max_accel: 1.0, comfort_decel: 2.0, delta: 4.0 }
}

#[test]
fn free_road_acceleration() {
    let p = p();
    assert!((p.free_accel(0.0) - 1.0).abs() < 1e-12);
    assert!((p.free_accel(15.0) - (1.0 - 0.0625)).abs() < 1e-12);
    assert!(p.free_accel(30.0).abs() < 1e-12);
    assert!(p.free_accel(35.0) < 0.0);
    // A leader far away is the free road.
    assert!((p.accel(15.0, 1e6, 15.0) - p.free_accel(15.0)).abs() < 1e-6);
}

#[test]
fn equilibrium_gap_gives_zero_acceleration() {
    let p = p();
    for v in [0.0, 5.0, 10.0, 20.0, 28.0] {
        let s = p.equilibrium_gap(v);
        assert!(p.accel(v, s, v).abs() < 1e-9, "v = {v}, s = {s}, a = {}", p.accel(v, s, v));
    }
    // Textbook value: at v = 0 the equilibrium gap is s0.
    assert!((p.equilibrium_gap(0.0) - 2.0).abs() < 1e-12);
    // At 20 m/s: (2 + 30) / sqrt(1 - (2/3)^4).
    let expect = 32.0 / (1.0 - (2.0f64 / 3.0).powi(4)).sqrt();
    assert!((p.equilibrium_gap(20.0) - expect).abs() < 1e-9);
}

#[test]
fn stops_s0_behind_a_standing_vehicle() {
    let p = p();
    let (mut x, mut v) = (0.0f64, 20.0f64);
    let obstacle = 300.0;
    let dt = 0.05;
    for _ in 0..20_000 {
        let a = p.accel(v, obstacle - x, 0.0);
        let v_new = (v + a * dt).max(0.0);
        x += 0.5 * (v + v_new) * dt;
        v = v_new;
        assert!(x < obstacle, "ran into the obstacle");
    }
    assert!(v < 1e-3);
    assert!((obstacle - x - p.min_gap).abs() < 0.05, "final gap {}", obstacle - x);
}
