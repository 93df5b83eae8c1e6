//! The tuned-MPC benchmark built from a tuned set's folder: the share nearest the scenario's
//! picks the weights, which act in the zone as the upper level's (the controller's mean-weight
//! counters), and a set of zeros drives exactly like the MPC.

use std::path::{Path, PathBuf};

use weave_control::{ControllerKind, ControllerSettings};
use weave_experiments::setup::{build_controller, ControllerSource};
use weave_experiments::tuning::TuneSpec;
use weave_sim::{ScenarioSpec, Simulation};

fn short_run(penetration: f64) -> ScenarioSpec {
    let mut s = ScenarioSpec::from_toml(include_str!("../../../scenarios/basel_peak.toml")).unwrap();
    s.warmup_s = 10.0;
    s.duration_s = 12.0;
    s.fleet.penetration = penetration;
    s
}

/// A tuned set in a fresh folder: `rates` as (share, vel's log10 multiplier).
fn tuned_set(name: &str, rates: &[(f64, f32)]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("weave-tuned-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut w = String::new();
    for (p, vel) in rates {
        w += &format!(
            "[[rate]]\npenetration = {p}\nlog10_multipliers = [0.0, 0.0, 0.0, {vel}, 0.0]\neffort = 1.0\nexit_x = 1.0\n\
             exit_y = 1.0\nvel = 1.0\nacc = 1.0\nconfirm_gain_veh_per_lane_h = 0.0\nconfirm_low = nan\nconfirm_high = nan\n"
        );
    }
    std::fs::write(dir.join("weights.toml"), w).unwrap();
    std::fs::write(dir.join("tune.toml"), toml::to_string(&TuneSpec::default()).unwrap()).unwrap();
    dir
}

/// A digest of every vehicle's position and speed at every step, and the controller's counters,
/// of `kind` on `spec`.
fn run(kind: ControllerKind, spec: ScenarioSpec, set: Option<&Path>) -> (u64, Vec<(String, f64)>) {
    let settings = ControllerSettings::default();
    let source =
        ControllerSource { settings: &settings, predictor: "cv", predictor_model: None, policy: set, solver: None };
    let (mut c, spec) = build_controller(kind, &source, spec).unwrap();
    let mut sim = Simulation::new(spec, 7).unwrap();
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    while !sim.finished() {
        sim.step(c.as_mut());
        for v in sim.vehicles() {
            for b in [v.state.x, v.state.y, v.state.speed].iter().flat_map(|x| x.to_bits().to_le_bytes()) {
                h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    (h, c.stats())
}

#[test]
fn the_nearest_share_sets_the_weights_in_the_zone_and_zeros_drive_like_the_mpc() {
    let set = tuned_set("shares", &[(0.4, 1.0), (0.8, -1.0)]);
    let get = |stats: &[(String, f64)], k: &str| stats.iter().find(|(n, _)| n == k).map(|(_, v)| *v).unwrap();
    // 60 % lies as near 40 % as 80 %: the lower share's vel x10 (conventional 0.5).
    let (_, stats) = run(ControllerKind::MpcTuned, short_run(0.6), Some(&set));
    assert!((get(&stats, "upper_mean_weight_vel") - 5.0).abs() < 1e-9, "{stats:?}");
    assert!((get(&stats, "upper_mean_weight_exit_y") - 0.5).abs() < 1e-12);
    let (_, stats) = run(ControllerKind::MpcTuned, short_run(0.7), Some(&set));
    assert!((get(&stats, "upper_mean_weight_vel") - 0.05).abs() < 1e-9, "{stats:?}");

    let zeros = tuned_set("zeros", &[(0.6, 0.0)]);
    let (plain, _) = run(ControllerKind::Mpc, short_run(0.6), None);
    let (tuned, _) = run(ControllerKind::MpcTuned, short_run(0.6), Some(&zeros));
    assert_eq!(plain, tuned, "a tuned set of zeros must leave the MPC as it is");
    let (moved, _) = run(ControllerKind::MpcTuned, short_run(0.6), Some(&set));
    assert_ne!(plain, moved, "ten times the speed weight in the zone changes the plans");
}

#[test]
fn a_missing_or_bad_set_names_the_file_and_field() {
    let settings = ControllerSettings::default();
    let missing = std::env::temp_dir().join(format!("weave-tuned-none-{}", std::process::id()));
    let source = ControllerSource {
        settings: &settings,
        predictor: "cv",
        predictor_model: None,
        policy: Some(&missing),
        solver: None,
    };
    let err = build_controller(ControllerKind::MpcTuned, &source, short_run(0.6)).err().unwrap().to_string();
    assert!(err.contains("weights.toml"), "{err}");
    let bad = tuned_set("bad", &[(0.6, 2.0)]);
    let source = ControllerSource { policy: Some(&bad), ..source };
    let err = build_controller(ControllerKind::MpcTuned, &source, short_run(0.6)).err().unwrap().to_string();
    assert!(err.contains("rate[0].log10_multipliers") && err.contains("weights.toml"), "{err}");
}

#[test]
fn the_shipped_set_loads_with_a_winner_per_searched_share() {
    let t = weave_experiments::tuned_mpc::TunedMpc::shipped().unwrap();
    let shares: Vec<f64> = t.rates.iter().map(|r| r.penetration).collect();
    assert_eq!(shares, t.search.penetrations);
    assert_eq!(t.pick(0.2).penetration, 0.4);
    assert_eq!(t.pick(1.0).penetration, 0.8);
}
