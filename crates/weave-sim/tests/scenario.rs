use weave_sim::{ScenarioError, ScenarioSpec};

fn with(from: &str, to: &str) -> Result<ScenarioSpec, ScenarioError> {
    let text = weave_sim::spec::BASEL_TOML.replacen(from, to, 1);
    assert_ne!(text, weave_sim::spec::BASEL_TOML, "pattern {from:?} not found");
    ScenarioSpec::from_toml(&text)
}

#[test]
fn default_and_platoon_scenarios_are_valid() {
    ScenarioSpec::basel();
    let p = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/platoon.toml")).unwrap();
    ScenarioSpec::from_toml(&p).unwrap();
}

#[test]
fn missing_field_is_named() {
    let e = with("weaving_m = 535.0\n", "").unwrap_err();
    assert!(e.to_string().contains("weaving_m"), "{e}");
}

#[test]
fn negative_length_is_named() {
    let e = with("weaving_m = 535.0", "weaving_m = -5.0").unwrap_err();
    assert_eq!(e.field(), "road.weaving_m", "{e}");
}

#[test]
fn unknown_key_is_named() {
    let e = with("lane_width_m = 3.75", "lane_width_m = 3.75\nlane_widht = 3.0").unwrap_err();
    assert!(e.to_string().contains("lane_widht"), "{e}");
    assert!(e.field().starts_with("road"), "{e}");
}

#[test]
fn nan_is_named() {
    let e = with("speed_limit_kmh = 100.0", "speed_limit_kmh = nan").unwrap_err();
    assert_eq!(e.field(), "road.speed_limit_kmh", "{e}");
    let e = with("safe_decel = 4.0", "safe_decel = inf").unwrap_err();
    assert_eq!(e.field(), "drivers.safe_decel", "{e}");
}

#[test]
fn bad_distribution_and_shares_are_named() {
    let e = with("min = 0.6, max = 1.1", "min = 1.9, max = 1.1").unwrap_err();
    assert_eq!(e.field(), "drivers.time_gap_s.max", "{e}");
    let e = with("ff = 0.60", "ff = 0.70").unwrap_err();
    assert_eq!(e.field(), "demand.od", "{e}");
    let e = with("penetration = 0.0", "penetration = 1.5").unwrap_err();
    assert_eq!(e.field(), "fleet.penetration", "{e}");
    let e = with("main_lanes = 2", "main_lanes = 7").unwrap_err();
    assert_eq!(e.field(), "road.main_lanes", "{e}");
}

#[test]
fn wrong_type_and_garbage_do_not_panic() {
    let e = with("dt_s = 0.2", "dt_s = \"fast\"").unwrap_err();
    assert!(e.to_string().contains("dt_s"), "{e}");
    assert!(ScenarioSpec::from_toml("this is not toml = = =").is_err());
    assert!(ScenarioSpec::from_toml("").is_err());
}

#[test]
fn bad_weaving_cooperation_settings_are_named() {
    let e = with("yield_share = 1.0", "yield_share = 1.5").unwrap_err();
    assert_eq!(e.field(), "drivers.weaving.yield_share", "{e}");
    let e = with("yield_decel = 2.5", "yield_decel = 0.0").unwrap_err();
    assert_eq!(e.field(), "drivers.weaving.yield_decel", "{e}");
    // Urgent gap acceptance may only loosen the safe braking limit, never tighten it.
    let e = with("safe_decel_urgent = 8.0", "safe_decel_urgent = 3.0").unwrap_err();
    assert_eq!(e.field(), "drivers.weaving.safe_decel_urgent", "{e}");
    let e = with("yield_share = 1.0", "yield_sahre = 1.0").unwrap_err();
    assert!(e.to_string().contains("yield_sahre"), "{e}");
}

/// Generate the arrivals of `spec` on a thread; fail if it takes longer than 20 s (a hang).
fn arrivals_within_time_bound(spec: ScenarioSpec) -> usize {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(weave_sim::demand::generate(&spec, 5).len());
    });
    rx.recv_timeout(std::time::Duration::from_secs(20)).expect("arrival generation ended within 20 s")
}

#[test]
fn bins_that_are_not_whole_steps_do_not_stall_the_arrivals() {
    // Before: the bin border was recomputed from t, and rounding (0.7 * k / 0.7 < k) kept t at
    // the border forever.
    for (bin, n) in [(0.7, 10), (29.9, 4), (0.1, 30), (1e-3, 7)] {
        let mut spec = ScenarioSpec::basel();
        spec.warmup_s = 3.0;
        spec.duration_s = bin * n as f64 + 5.0;
        let d = spec.demand.as_mut().unwrap();
        d.bin_s = bin;
        d.total_veh_h = vec![3600.0; n];
        d.warmup_veh_h = Some(3600.0);
        spec.validate().unwrap();
        let count = arrivals_within_time_bound(spec.clone());
        // 3600 veh/h = 1 veh/s over warm-up + duration: a Poisson count near that.
        let expected = spec.warmup_s + spec.duration_s;
        assert!((count as f64 - expected).abs() < 6.0 * expected.sqrt() + 6.0, "bin {bin}: {count} vs {expected}");
    }
}

#[test]
fn limits_keep_a_run_finite_and_name_the_field() {
    let cases = [
        ("warmup_veh_h = 4240.0", "warmup_veh_h = 1e308", "demand.warmup_veh_h"),
        ("dt_s = 0.2", "dt_s = 1e-9", "dt_s"),
        ("duration_s = 3600.0", "duration_s = 1e12", "duration_s"),
        ("warmup_s = 600.0", "warmup_s = 1e300", "warmup_s"),
        ("upstream_m = 300.0", "upstream_m = 1e9", "road.upstream_m"),
        ("cells_per_lane = 20", "cells_per_lane = 60000", "road.cells_per_lane"),
        ("record_interval_s = 10.0", "record_interval_s = 1e-6", "record_interval_s"),
        ("lane_width_m = 3.75", "lane_width_m = 1e6", "road.lane_width_m"),
    ];
    for (from, to, field) in cases {
        let e = with(from, to).unwrap_err();
        assert_eq!(e.field(), field, "{to}: {e}");
    }
    let e = with("total_veh_h = [", "total_veh_h = [1e9, ").unwrap_err();
    assert_eq!(e.field(), "demand.total_veh_h[0]", "{e}");
}

#[test]
fn the_library_constructor_validates_its_spec() {
    let mut spec = ScenarioSpec::basel();
    spec.demand.as_mut().unwrap().total_veh_h.clear();
    let e = weave_sim::Simulation::new(spec, 1).err().expect("an empty demand is refused");
    assert_eq!(e.field(), "demand.total_veh_h", "{e}");
    let mut spec = ScenarioSpec::basel();
    spec.dt_s = 0.0;
    assert_eq!(weave_sim::Simulation::new(spec, 1).err().unwrap().field(), "dt_s");
}
