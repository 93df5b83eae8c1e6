//! HLC: the incentive, the harmony term, the coordination rule, the reduction to MOBIL and
//! closed-loop safety.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use weave_control::hlc::coordination::{conflict, grant};
use weave_control::hlc::decision::{choose, Candidate, Incentive};
use weave_control::hlc::harmony::{mean_speed_change, HarmonyInputs};
use weave_control::{Controller, HlcConfig, HlcController, HlcParams};
use weave_sim::driver::lane_change_accels;
use weave_sim::mobil::MobilParams;
use weave_sim::spec::InitialVehicleSpec;
use weave_sim::{Command, ScenarioSpec, Simulation, VehicleKind};

mod common;
use common::{empty, veh};

fn world(vehicles: Vec<InitialVehicleSpec>) -> Simulation {
    let mut s = empty(20.0);
    s.vehicles = vehicles;
    Simulation::new(s, 7).expect("valid scenario")
}

/// Slot of the vehicle with id `id` (the initial vehicles get the ids of their list order).
fn slot_of(sim: &Simulation, id: u32) -> usize {
    sim.vehicles().iter().position(|v| v.id == id).expect("vehicle present")
}

/// The HLC decision of vehicle `id` under `cfg` (at urgency and parameters as the controller
/// computes them).
fn decide(sim: &Simulation, id: u32, cfg: &HlcConfig) -> Option<Candidate> {
    let view = sim.view();
    let slot = slot_of(sim, id);
    let (u, p) = cfg.driving(&cfg.params, view.road, &view.vehicles[slot]);
    choose(&view, slot, cfg, &cfg.params, &p, &cfg.idm.params(view.road.speed_limit), u)
}

fn mobil_only(politeness: f64) -> HlcConfig {
    HlcConfig {
        params: HlcParams { harmony_weight: 0.0, ..HlcParams::default() },
        coordination: false,
        politeness,
        ..HlcConfig::default()
    }
}

/// MOBIL's choice for vehicle `id` computed from its definition: the safe change with the
/// largest incentive above the threshold.
fn mobil_choice(sim: &Simulation, id: u32, cfg: &HlcConfig, targets: &[u8], mandatory: bool) -> Option<u8> {
    let view = sim.view();
    let slot = slot_of(sim, id);
    let (u, p) = cfg.driving(&cfg.params, view.road, &view.vehicles[slot]);
    let mut best: Option<(f64, u8)> = None;
    for &t in targets {
        let a = lane_change_accels(&view, slot, &p, t);
        let (bias, polite, safe) = if mandatory {
            (
                cfg.bias + cfg.bias_urgent * u,
                cfg.politeness * (1.0 - u),
                cfg.safe_decel + u * (cfg.safe_decel_urgent - cfg.safe_decel),
            )
        } else {
            (0.0, cfg.politeness, cfg.safe_decel)
        };
        let m = MobilParams { politeness: polite, threshold: cfg.params.threshold, safe_decel: safe };
        if m.wants_change(&a, bias) {
            let inc = m.incentive(&a, polite, bias);
            if best.is_none_or(|(b, _)| inc > b) {
                best = Some((inc, t));
            }
        }
    }
    best.map(|(_, t)| t)
}

#[test]
fn with_harmony_weight_zero_and_no_coordination_the_decision_is_mobils() {
    let mut rng = ChaCha8Rng::seed_from_u64(100);
    let mut changes = [0usize; 2];
    for case in 0..300 {
        let mandatory = case % 2 == 1;
        // Discretionary: a through CAV upstream between the main lanes 1 and 2. Mandatory: an
        // off-ramp CAV on lane 2 inside the weaving zone, with lane 1 as its only choice.
        let (x0, lane, dest) =
            if mandatory { (250.0, 2, "offramp") } else { (-150.0, rng.random_range(1..=2u8), "mainline") };
        let other = 3 - lane;
        let mut vs = vec![veh(lane, x0, rng.random_range(15.0..28.0), "cav", dest)];
        let put = |l: u8, ahead: bool, vs: &mut Vec<InitialVehicleSpec>, rng: &mut ChaCha8Rng| {
            if rng.random_bool(0.8) {
                let d = rng.random_range(6.0..70.0);
                let x = if ahead { x0 + d } else { x0 - d };
                vs.push(veh(l, x, rng.random_range(8.0..30.0), "hv", "mainline"));
            }
        };
        for (l, ahead) in [(lane, true), (lane, false), (other, true), (other, false)] {
            put(l, ahead, &mut vs, &mut rng);
        }
        let sim = world(vs);
        let cfg = mobil_only(if case % 3 == 0 { 0.0 } else { 0.3 });
        let hlc = decide(&sim, 0, &cfg).map(|c| c.target);
        let mobil = mobil_choice(&sim, 0, &cfg, &[other], mandatory);
        assert_eq!(hlc, mobil, "case {case}");
        changes[usize::from(mandatory)] += usize::from(hlc.is_some());
    }
    // Both kinds of decision occur, with and without a change.
    assert!(changes[0] > 10 && changes[0] < 140, "{changes:?}");
    assert!(changes[1] > 10 && changes[1] < 150, "{changes:?}");
}

#[test]
fn mobil_textbook_cases_hold_for_hlc() {
    let cfg = HlcConfig::default();
    // Behind a slow leader with the other main lane free: change.
    let sim = world(vec![veh(2, -200.0, 25.0, "cav", "mainline"), veh(2, -180.0, 12.0, "hv", "mainline")]);
    assert_eq!(decide(&sim, 0, &cfg).map(|c| c.target), Some(1));
    // Symmetric lanes (the same leader at the same gap and speed on both, no followers): no
    // gain, no change.
    let sim = world(vec![
        veh(2, -200.0, 25.0, "cav", "mainline"),
        veh(2, -160.0, 20.0, "hv", "mainline"),
        veh(1, -160.0, 20.0, "hv", "mainline"),
    ]);
    assert_eq!(decide(&sim, 0, &cfg), None);
    // A change that would make the new follower brake harder than b_safe is never made, however
    // slow the own lane is.
    let sim = world(vec![
        veh(2, -200.0, 25.0, "cav", "mainline"),
        veh(2, -185.0, 5.0, "hv", "mainline"),
        veh(1, -207.0, 30.0, "hv", "mainline"),
    ]);
    assert_eq!(decide(&sim, 0, &cfg), None);
}

fn harmony(sim: &Simulation, id: u32, target: u8) -> f64 {
    let view = sim.view();
    let cfg = HlcConfig::default();
    let p = cfg.idm.params(view.road.speed_limit);
    let h = HarmonyInputs { subject: &p, cav: &p, range: cfg.sensing_range_m, horizon: cfg.anticipation_s };
    mean_speed_change(&view, slot_of(sim, id), target, &h)
}

#[test]
fn moving_out_of_the_way_of_a_faster_queue_raises_the_local_mean_speed() {
    // A CAV at 15 m/s with four faster human drivers close behind it, the other lane empty.
    let mut vs = vec![veh(2, -150.0, 15.0, "cav", "mainline")];
    vs.extend((1..=4).map(|k| veh(2, -150.0 - 18.0 * k as f64, 24.0, "hv", "mainline")));
    let sim = world(vs);
    let dv = harmony(&sim, 0, 1);
    assert!(dv > 0.3, "Delta v_bar = {dv}");
}

#[test]
fn cutting_in_before_a_platoon_lowers_the_local_mean_speed_and_the_harmony_term_vetoes_it() {
    // The CAV gains a little (0.4 m/s^2) by leaving its slightly slower leader; on the target
    // lane a platoon at 28 m/s would have to brake behind it (safely: about 3 m/s^2).
    let mut vs = vec![veh(2, -100.0, 27.0, "cav", "mainline"), veh(2, -20.0, 25.0, "hv", "mainline")];
    vs.extend((0..5).map(|k| veh(1, -132.0 - 25.0 * k as f64, 28.0, "hv", "mainline")));
    let sim = world(vs);
    let dv = harmony(&sim, 0, 1);
    assert!(dv < -0.5, "Delta v_bar = {dv}");
    let selfish = decide(&sim, 0, &mobil_only(0.0));
    assert_eq!(selfish.map(|c| c.target), Some(1), "the selfish rule was expected to change here");
    // The default harmony weight keeps it in its lane.
    assert_eq!(decide(&sim, 0, &HlcConfig::default()), None);
    // The terms are reported by name and sum to the incentive.
    let c = selfish.unwrap();
    let i = c.incentive;
    assert_eq!(i.harmony, 0.0);
    assert!((i.total() - (i.own + i.followers + i.bias)).abs() < 1e-12);
}

fn candidate(id: u32, x: f64, target: u8, gap: (Option<u32>, Option<u32>), urgency: f64) -> Candidate {
    Candidate {
        slot: id as usize,
        id,
        x,
        target,
        urgency,
        incentive: Incentive { own: 0.5, ..Default::default() },
        gap,
    }
}

#[test]
fn the_coordination_grants_one_of_two_changes_into_the_same_gap() {
    let a = candidate(1, 100.0, 1, (Some(7), Some(8)), 0.2);
    let b = candidate(2, 104.0, 1, (Some(7), Some(8)), 0.6);
    assert!(conflict(&a, &b, 100.0));
    // The more urgent one goes.
    assert_eq!(grant(&[a, b], 100.0), vec![b]);
    // Different gaps, and the same gap out of range, do not conflict.
    let c = candidate(3, 104.0, 1, (Some(8), Some(9)), 0.6);
    assert!(!conflict(&a, &c, 100.0));
    assert_eq!(grant(&[a, c], 100.0), vec![a, c]);
    let far = candidate(4, 300.0, 1, (Some(7), Some(8)), 0.6);
    assert!(!conflict(&a, &far, 100.0));
    // Two CAVs that would swap lanes side by side: one bounds the other's gap.
    let up = candidate(5, 50.0, 2, (Some(6), None), 0.0);
    let down = candidate(6, 52.0, 1, (None, Some(5)), 0.0);
    assert!(conflict(&up, &down, 100.0));
    assert_eq!(grant(&[up, down], 100.0).len(), 1);
    // Ties go by id, whatever the input order.
    let t1 = candidate(10, 0.0, 1, (None, None), 0.3);
    let t2 = candidate(11, 1.0, 1, (None, None), 0.3);
    assert_eq!(grant(&[t2, t1], 100.0), vec![t1]);
}

/// A CAV on the auxiliary lane bound for the mainline and one on lane 2 bound for the off-ramp,
/// side by side with lane 1 empty between them: both want lane 1 at the same decision.
fn two_into_one() -> ScenarioSpec {
    let mut s = empty(40.0);
    s.vehicles = vec![veh(0, 50.0, 22.0, "cav", "mainline"), veh(2, 50.0, 22.0, "cav", "offramp")];
    s
}

fn first_commands(coordination: bool) -> (Vec<Command>, HlcController) {
    let sim = Simulation::new(two_into_one(), 1).expect("valid scenario");
    let mut hlc = HlcController::new(HlcConfig { coordination, ..HlcConfig::default() });
    let cavs: Vec<usize> = (0..sim.vehicles().len()).collect();
    let mut out = vec![Command::default(); cavs.len()];
    hlc.control(&sim.view(), &cavs, &mut out);
    (out, hlc)
}

#[test]
fn two_cavs_do_not_start_changes_into_the_same_gap_at_the_same_step() {
    let (out, hlc) = first_commands(true);
    let targets: Vec<_> = out.iter().map(|c| c.target_lane).collect();
    // The off-ramp CAV needs two changes and is the more urgent.
    assert_eq!(targets, vec![None, Some(1)]);
    let stats = hlc.stats();
    let get = |k: &str| stats.iter().find(|(n, _)| n == k).map(|(_, v)| *v);
    assert_eq!(get("hlc_changes_deferred"), Some(1.0));
    // Without the coordination both start.
    let (out, _) = first_commands(false);
    assert!(out.iter().all(|c| c.target_lane == Some(1)));
    // In closed loop both reach their exits without a collision.
    let mut sim = Simulation::new(two_into_one(), 1).expect("valid scenario");
    let mut hlc = HlcController::new(HlcConfig::default());
    while !sim.finished() {
        sim.step(&mut hlc);
    }
    let c = sim.counters();
    assert_eq!((c.collisions, c.misses), (0, 0), "{:?}", sim.collision_events());
}

fn peak(penetration: f64) -> ScenarioSpec {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/basel_peak.toml")).unwrap();
    let mut s = ScenarioSpec::from_toml(&text).expect("valid peak scenario");
    s.fleet.penetration = penetration;
    s
}

/// The safety check of the benchmark: 10-minute peaks at 20, 60 and 100 %, no collision, every
/// vehicle accounted for, and the same seed gives the same run.
#[test]
fn ten_minute_peaks_have_no_collisions_and_conserve_vehicles() {
    for pen in [0.2, 0.6, 1.0] {
        let run = || {
            let mut sim = Simulation::new(peak(pen), 103).expect("valid scenario");
            let mut hlc = HlcController::new(HlcConfig::default());
            sim.run(&mut hlc, |_| {});
            let m = sim.metrics(&hlc, 0.0);
            (m, sim.vehicles().iter().map(|v| (v.id, v.state.x.to_bits(), v.state.y.to_bits())).collect::<Vec<_>>())
        };
        let (m, end) = run();
        assert_eq!(m.collisions, 0, "penetration {pen}: {:?}", m.collision_events);
        assert_eq!(m.arrived, m.entered + m.queued_end, "penetration {pen}");
        assert_eq!(m.entered, m.departed + m.in_network_end, "penetration {pen}");
        assert!(m.departed > 500, "penetration {pen}: {} departed", m.departed);
        let (m2, end2) = run();
        assert_eq!((m.misses, m.departed), (m2.misses, m2.departed));
        assert_eq!(end, end2, "penetration {pen}: not deterministic");
    }
}

#[test]
fn hlc_settings_name_the_bad_field() {
    let err = toml::from_str::<HlcConfig>("[params]\nharmony_wieght = 1.0\n").unwrap_err().to_string();
    assert!(err.contains("harmony_wieght"), "{err}");
    let cfg: HlcConfig = toml::from_str("anticipation_s = 2.0\n[params]\nthreshold = 0.3\n").unwrap();
    assert_eq!(cfg.anticipation_s, 2.0);
    assert_eq!(cfg.params.threshold, 0.3);
    assert_eq!(cfg.params.harmony_weight, HlcParams::default().harmony_weight);
    let mut bad = HlcConfig::default();
    bad.params.harmony_weight = -1.0;
    assert_eq!(bad.validate().unwrap_err().field, "params.harmony_weight");
    bad = HlcConfig::default();
    bad.idm.time_gap_s = f64::NAN;
    assert_eq!(bad.validate().unwrap_err().field, "idm.time_gap_s");
    bad = HlcConfig::default();
    bad.safe_decel_urgent = 1.0;
    assert_eq!(bad.validate().unwrap_err().field, "safe_decel_urgent");
    assert!(weave_control::build("hlc-g", Default::default()).err().unwrap().contains("needs a trained policy"));
    assert!(VehicleKind::Cav != VehicleKind::Hv);
}
