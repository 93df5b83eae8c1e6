//! Unit tests of exit planning on hand-built scenes.

use super::urgency::seek_dv;
use super::*;
use crate::mpc::settings::ExitConfig;
use weave_sim::spec::InitialVehicleSpec;
use weave_sim::{ScenarioSpec, Simulation};

/// The default road with only `vehicles` (lane, x, speed, kind, destination) at t = 0.
fn scene(vehicles: &[(u8, f64, f64, &str, &str)]) -> Simulation {
    let mut spec = ScenarioSpec::basel();
    spec.demand = None;
    spec.warmup_s = 0.0;
    spec.duration_s = 10.0;
    spec.vehicles = vehicles
        .iter()
        .map(|&(lane, x_m, speed_mps, kind, dest)| InitialVehicleSpec {
            lane,
            x_m,
            speed_mps,
            kind: kind.into(),
            destination: dest.into(),
        })
        .collect();
    Simulation::new(spec, 1).expect("valid scene")
}

/// The exit plan and the claim of the one CAV of `sim` under `exits`.
fn plan_of_the_cav(sim: &Simulation, exits: ExitConfig) -> (ExitPlan, Option<GapKey>) {
    let view = sim.view();
    let cavs: Vec<usize> = (0..view.vehicles.len()).filter(|&k| view.vehicles[k].kind == VehicleKind::Cav).collect();
    assert_eq!(cavs.len(), 1);
    let s = MpcSettings { exits, ..MpcSettings::default() };
    let o = plan_exits(&view, &cavs, &s, &BTreeMap::new(), |_| 1.0);
    let id = view.vehicles[cavs[0]].id;
    (o.plans[0], o.claims.get(&id).copied())
}

/// A CAV on the auxiliary lane beside a human driver F 14 m behind it and a human driver L
/// 20 m ahead on lane 1 (all at 25 m/s): the window between them is about a metre short of
/// the CAV's safe distances, and F would have to brake harder than `yield_decel` to follow
/// the CAV, so F never opens it. Behind F, 50 m of open gap to the driver F2.
fn beside_a_driver_who_will_not_yield() -> Simulation {
    scene(&[
        (1, 50.0, 25.0, "hv", "mainline"),
        (1, 100.0, 25.0, "hv", "mainline"),
        (1, 134.0, 25.0, "hv", "mainline"),
        (0, 114.0, 25.0, "cav", "mainline"),
    ])
}

/// Judged by the drivers' own yielding rule, the short window beside the CAV is out of reach
/// and the CAV claims the open gap behind F, lining up with the line-up cap that reaches it
/// before the zone ends. Rated as before, it claims the short window (which F never opens);
/// without the cap to the deadline, the gap behind is out of reach and it claims nothing.
#[test]
fn a_seeker_rates_a_human_follower_by_the_drivers_yielding_rule() {
    let sim = beside_a_driver_who_will_not_yield();
    let (f2, f, l) = (0, 1, 2);
    let cfg = ExitConfig::default();
    let (plan, claim) = plan_of_the_cav(&sim, cfg);
    assert_eq!(claim, Some((1, f2, f)), "{plan:?}");
    assert!(plan.seeking && plan.keep_speed.unwrap() < 25.0 - 1.0, "it drops back faster than dv_0: {plan:?}");
    let (_, claim) = plan_of_the_cav(&sim, ExitConfig { human_opens_by_yield_rule: false, ..cfg });
    assert_eq!(claim, Some((1, f, l)));
    let (plan, claim) = plan_of_the_cav(&sim, ExitConfig { seek_cap_to_deadline: false, ..cfg });
    assert_eq!(claim, None, "{plan:?}");
    assert!(!plan.seeking);
}

/// A CAV at 24 m/s behind the window of a gap on lane 1 whose follower F (a human driver 5 m
/// behind it) drives at 26 m/s and whose leader L at 24 m/s: the window's rear end moves at
/// F's speed, so the CAV lines up faster than F. (Tracking the leader's speed, it would ask
/// for 25 m/s and never get ahead of F.)
#[test]
fn a_seeker_tracks_the_end_of_the_window_it_lines_up_with() {
    let sim = scene(&[
        (1, 95.0, 26.0, "hv", "mainline"),
        (1, 160.0, 24.0, "hv", "mainline"),
        (0, 100.0, 24.0, "cav", "mainline"),
    ]);
    let (plan, claim) = plan_of_the_cav(&sim, ExitConfig::default());
    assert_eq!(claim, Some((1, 0, 1)), "{plan:?}");
    let v = plan.keep_speed.unwrap();
    assert!(v > 26.0, "line-up speed {v:.2} m/s, not above the follower's 26 m/s");
}

/// A CAV R on the auxiliary lane alongside a CAV F on lane 1 whose leader L is 20 m ahead
/// (too short a window): R claims the gap, and F opens it with R as a virtual leader of its
/// keep QP (`claim_opening = virtual-leader`) or, as before, only with a lower target speed.
#[test]
fn the_follower_of_a_claimed_gap_takes_the_claimant_as_a_virtual_leader() {
    let sim = scene(&[
        (1, 100.0, 25.0, "cav", "mainline"),
        (1, 120.0, 25.0, "cav", "mainline"),
        (0, 101.0, 25.0, "cav", "mainline"),
    ]);
    let view = sim.view();
    let cavs = [0, 1, 2];
    for opening in [ClaimOpening::VirtualLeader, ClaimOpening::SpeedTarget] {
        let mut s = MpcSettings::default();
        s.exits.claim_opening = opening;
        let o = plan_exits(&view, &cavs, &s, &BTreeMap::new(), |_| 1.0);
        assert_eq!(o.claims.get(&2), Some(&(1, 0, 1)), "{opening:?}");
        let f = o.plans[0];
        assert!(f.yielding && f.keep_speed.is_some_and(|v| v < 25.0), "{opening:?}: {f:?}");
        let vl = f.virtual_leader.map(|vl| vl.slot);
        let want = (opening == ClaimOpening::VirtualLeader).then_some(2);
        assert_eq!(vl, want, "{opening:?}: {f:?}");
    }
}

/// A CAV on lane 2 bound for the off-ramp (two changes) seeks from 300 m before the zone,
/// 150 m farther upstream than a CAV with one change; with `seek_ahead_per_change_m = 0` it
/// does not seek there yet.
#[test]
fn a_cav_with_two_changes_to_make_seeks_farther_upstream() {
    let sim = scene(&[(2, -250.0, 25.0, "cav", "offramp")]);
    let cfg = ExitConfig::default();
    assert!(plan_of_the_cav(&sim, cfg).0.seeking);
    assert!(!plan_of_the_cav(&sim, ExitConfig { seek_ahead_per_change_m: 0.0, ..cfg }).0.seeking);
    let sim = scene(&[(1, -250.0, 25.0, "cav", "offramp")]);
    assert!(!plan_of_the_cav(&sim, cfg).0.seeking, "one change: from 150 m before the zone");
}

/// Upstream of the zone a queued CAV (5 m/s, below `seek_upstream_min_speed_mps`) does not
/// seek; at 25 m/s there, or at 5 m/s inside the zone, or with the threshold at 0, it does.
#[test]
fn a_cav_does_not_seek_upstream_in_a_standing_queue() {
    let cfg = ExitConfig::default();
    assert!(cfg.seek_upstream_min_speed_mps > 5.0);
    let seeks =
        |x: f64, v: f64, cfg: ExitConfig| plan_of_the_cav(&scene(&[(1, x, v, "cav", "offramp")]), cfg).0.seeking;
    assert!(!seeks(-100.0, 5.0, cfg), "queued upstream");
    assert!(seeks(-100.0, 5.0, ExitConfig { seek_upstream_min_speed_mps: 0.0, ..cfg }), "threshold 0");
    assert!(seeks(-100.0, 25.0, cfg), "flowing upstream");
    assert!(seeks(20.0, 5.0, cfg), "queued inside the zone");
}

/// The line-up speed cap: without the speed share, dv_0 at urgency 0 and dv_1 at urgency 1
/// whatever the gap's speed; with the speed share r, a slow gap caps the urgency-0 end at
/// r v_g, and the cap still reaches dv_1 at full urgency.
#[test]
fn the_seeking_speed_cap_follows_urgency_and_the_gaps_speed() {
    let mut cfg = ExitConfig { seek_dv_speed_share: 0.0, ..ExitConfig::default() };
    let [lo, hi] = cfg.seek_dv_mps;
    assert_eq!(seek_dv(&cfg, 0.0, 2.0), lo);
    assert_eq!(seek_dv(&cfg, 1.0, 2.0), hi);
    assert!((seek_dv(&cfg, 0.5, 25.0) - 0.5 * (lo + hi)).abs() < 1e-12);
    cfg.seek_dv_speed_share = 0.1;
    assert!((seek_dv(&cfg, 0.0, 3.0) - 0.3).abs() < 1e-12, "a queue at 3 m/s: 0.3 m/s");
    assert_eq!(seek_dv(&cfg, 0.0, 25.0), lo, "free flow: unchanged");
    assert_eq!(seek_dv(&cfg, 1.0, 3.0), hi, "full urgency: unchanged");
    assert!((seek_dv(&cfg, 0.5, 0.0) - 0.5 * hi).abs() < 1e-12, "a standing gap: from 0");
    // The default share, 0.05: below 20 m/s the urgency-0 end is capped.
    let cfg = ExitConfig::default();
    assert!((seek_dv(&cfg, 0.0, 10.0) - 0.5).abs() < 1e-12, "a queue at 10 m/s: 0.5 m/s");
    assert_eq!(seek_dv(&cfg, 0.0, 25.0), lo, "free flow: unchanged");
}
