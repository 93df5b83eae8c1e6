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
