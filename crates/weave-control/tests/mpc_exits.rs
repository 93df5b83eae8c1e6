//! The exit behaviour of the `weave` variant: gap seeking, exclusive claims and gap opening.

use weave_control::predictor::{Scene, Trajectory, TrajectoryPredictor};
use weave_control::{ConstantVelocity, Courtesy, ExitConfig, MpcController, MpcSettings, MpcVariant};
use weave_sim::spec::ScriptedSpec;
use weave_sim::{ScenarioSpec, Simulation, VehicleKind, WorldView};

mod common;
use common::{empty, veh};

fn controller(variant: MpcVariant) -> MpcController {
    MpcController::new(MpcSettings { variant, ..Default::default() }, Box::new(ConstantVelocity))
}

/// Run `spec` to the end, calling `each` after every step.
fn run(
    spec: ScenarioSpec,
    seed: u64,
    mpc: &mut MpcController,
    mut each: impl FnMut(&Simulation, &MpcController),
) -> Simulation {
    let mut sim = Simulation::new(spec, seed).expect("valid scenario");
    while !sim.finished() {
        sim.step(mpc);
        each(&sim, mpc);
    }
    sim
}

/// Run `spec` and return the simulation and the lane on which vehicle `id` left the weaving zone.
fn lane_leaving_the_zone(spec: ScenarioSpec, seed: u64, mpc: &mut MpcController, id: u32) -> (Simulation, Option<u8>) {
    let mut lane_at_end = None;
    let sim = run(spec, seed, mpc, |sim, _| {
        if let Some(v) = sim.vehicles().iter().find(|v| v.id == id) {
            if v.left_weaving_zone && lane_at_end.is_none() {
                lane_at_end = Some(v.lane);
            }
        }
    });
    (sim, lane_at_end)
}

/// Run `spec`, in which vehicle 0 (on lane 1, bound for the off-ramp) and vehicle 1 (on the
/// auxiliary lane, bound for the mainline) must swap lanes: both must leave the weaving zone on
/// their destination lanes, without a miss or a collision.
fn assert_the_pair_swaps(spec: ScenarioSpec, seed: u64, mpc: &mut MpcController) {
    let mut lanes_at_end = [None, None];
    let sim = run(spec, seed, mpc, |sim, _| {
        for v in sim.vehicles() {
            let k = v.id as usize;
            if k < 2 && v.left_weaving_zone && lanes_at_end[k].is_none() {
                lanes_at_end[k] = Some(v.lane);
            }
        }
    });
    assert_eq!(lanes_at_end, [Some(0), Some(1)], "a vehicle of the pair missed its exit (or never got there)");
    assert_eq!(sim.counters().misses, 0);
    assert_eq!(sim.counters().collisions, 0, "{:?}", sim.collision_events());
}

/// A CAV on lane 1 bound for the off-ramp beside a dense platoon of human drivers on the
/// auxiliary lane who never yield (a car every 21 m at 22 m/s, bumper gaps too short for the
/// CAV's safe distances). It must drop back behind the platoon and change before the zone end.
fn platoon_scenario() -> ScenarioSpec {
    let mut s = empty(45.0);
    s.drivers.weaving.yield_share = 0.0;
    s.vehicles = (0..8).map(|k| veh(0, -60.0 + 21.0 * k as f64, 22.0, "hv", "offramp")).collect();
    s.vehicles.push(veh(1, 40.0, 22.0, "cav", "offramp"));
    s
}

#[test]
fn lone_cav_crosses_into_the_auxiliary_lane_behind_a_dense_platoon() {
    let mut mpc = controller(MpcVariant::Weave);
    let mut lane_at_end = None;
    let sim = run(platoon_scenario(), 1, &mut mpc, |sim, _| {
        if let Some(v) = sim.vehicles().iter().find(|v| v.kind == VehicleKind::Cav) {
            if v.left_weaving_zone && lane_at_end.is_none() {
                lane_at_end = Some(v.lane);
            }
        }
    });
    assert_eq!(lane_at_end, Some(0), "the CAV missed its exit");
    assert_eq!(sim.counters().collisions, 0, "{:?}", sim.collision_events());
    assert_eq!(sim.counters().misses, 0);
    assert!(mpc.statistics().seeking_steps > 0);
    // The paper's formulation holds the free-flow speed beside the platoon and misses.
    let mut paper = controller(MpcVariant::Paper);
    let sim = run(platoon_scenario(), 1, &mut paper, |_, _| {});
    assert_eq!(sim.counters().misses, 1, "the paper variant was expected to miss here");
}

#[test]
fn a_cav_seeks_only_from_the_urgency_set_as_its_start() {
    // Urgency of the lone CAV (one change): u = 1 - (535 - x) / 400, so u >= 0.2 from x = 215 m.
    let mut settings = MpcSettings::default();
    settings.exits.seek_min_urgency = 0.2;
    let mut mpc = MpcController::new(settings, Box::new(ConstantVelocity));
    let (mut seeking_early, mut seeking_late, mut last) = (0, 0, 0);
    let mut changed_at = None;
    let sim = run(platoon_scenario(), 1, &mut mpc, |sim, mpc| {
        if let Some(cav) = sim.vehicles().iter().find(|v| v.kind == VehicleKind::Cav) {
            if cav.lane == 0 && changed_at.is_none() {
                changed_at = Some(cav.state.x);
            }
        }
        let now = mpc.statistics().seeking_steps;
        if now > last {
            let cav = sim.vehicles().iter().find(|v| v.kind == VehicleKind::Cav).expect("the CAV is on the road");
            // The step's decision was taken at the position before this step's move (< 6 m).
            if cav.state.x < 215.0 - 6.0 {
                seeking_early += 1;
            } else {
                seeking_late += 1;
            }
        }
        last = now;
    });
    assert_eq!(seeking_early, 0, "the CAV sought a gap before its urgency reached 0.2");
    assert!(seeking_late > 0, "nor after it");
    assert!(changed_at.is_some_and(|x| x > 215.0), "the CAV changed at {changed_at:?}");
    assert_eq!(sim.counters().misses, 0);
    assert_eq!(sim.counters().collisions, 0, "{:?}", sim.collision_events());
    // The default seeks from the start (the CAV is in the zone with u = 0) wherever a gap is
    // within reach: beside a CAV platoon, whose CAVs open on request. (Beside the human platoon
    // above, whose drivers never yield, nothing is within reach before x = 215 m.)
    let mut s = empty(40.0);
    s.vehicles = (0..8).map(|k| veh(1, -60.0 + 21.0 * k as f64, 22.0, "cav", "mainline")).collect();
    s.vehicles.push(veh(0, 15.0, 22.0, "cav", "mainline"));
    let mut mpc = controller(MpcVariant::Weave);
    let mut first = None;
    run(s, 3, &mut mpc, |sim, mpc| {
        if first.is_none() && mpc.statistics().seeking_steps > 0 {
            first = sim.vehicles().iter().find(|v| v.id == 8).map(|v| v.state.x);
        }
    });
    assert!(first.is_some_and(|x| x < 100.0), "the default started seeking at {first:?}");
}

/// Two CAVs, one on the auxiliary lane bound for the mainline and one on lane 2 bound for the
/// off-ramp, beside the one usable gap of a human platoon on lane 1: at no step do two CAVs
/// claim the same gap, and they never change into it at the same time.
#[test]
fn two_cavs_requesting_the_same_gap_do_not_both_take_it() {
    let mut s = empty(40.0);
    s.drivers.weaving.yield_share = 0.0;
    // Lane 1: a car every 22 m, with one 60 m gap around x = 80.
    s.vehicles = (0..10)
        .map(|k| {
            let x = -120.0 + 22.0 * k as f64 + if k >= 5 { 40.0 } else { 0.0 };
            veh(1, x, 22.0, "hv", "mainline")
        })
        .collect();
    s.vehicles.push(veh(0, 2.0, 22.0, "cav", "mainline"));
    s.vehicles.push(veh(2, 2.0, 22.0, "cav", "offramp"));
    let mut mpc = controller(MpcVariant::Weave);
    let mut both_into_same_gap = 0;
    let mut checked = 0;
    let sim = run(s, 2, &mut mpc, |sim, mpc| {
        let claims: Vec<_> = mpc.claims().map(|(_, k)| k).collect();
        let mut unique = claims.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), claims.len(), "two CAVs claim one gap: {claims:?}");
        checked += claims.len();
        let cavs: Vec<_> = sim.vehicles().iter().filter(|v| v.kind == VehicleKind::Cav).collect();
        if cavs.len() == 2 && cavs.iter().all(|v| v.target_lane == Some(1) && v.lane != 1) {
            // Both moving into lane 1 at once: only acceptable far apart.
            if (cavs[0].state.x - cavs[1].state.x).abs() < 30.0 {
                both_into_same_gap += 1;
            }
        }
    });
    assert!(checked > 0, "no claims were made");
    assert_eq!(both_into_same_gap, 0);
    assert_eq!(sim.counters().collisions, 0, "{:?}", sim.collision_events());
}

/// A CAV on the auxiliary lane beside a tight CAV platoon on lane 1 (0.85 s headway, no gap
/// that fits): the platoon CAV behind it opens the gap and the requester takes it.
#[test]
fn a_cav_asked_to_yield_opens_the_gap_and_the_requester_takes_it() {
    let mut s = empty(40.0);
    s.vehicles = (0..8).map(|k| veh(1, -60.0 + 21.0 * k as f64, 22.0, "cav", "mainline")).collect();
    s.vehicles.push(veh(0, 15.0, 22.0, "cav", "mainline"));
    let requester = 8;
    let mut mpc = controller(MpcVariant::Weave);
    let (sim, lane_at_end) = lane_leaving_the_zone(s, 3, &mut mpc, requester);
    assert!(mpc.statistics().yielding_steps > 0, "nobody yielded");
    assert_eq!(lane_at_end, Some(1), "the requester missed its exit");
    assert_eq!(sim.counters().collisions, 0, "{:?}", sim.collision_events());
}

/// A predictor with a fixed belief about every human driver: speed `speed` (None: its current
/// speed), acceleration `accel` from now on, and `lateral` m/s sideways toward its destination
/// lane.
struct Believed {
    speed: Option<f64>,
    accel: f64,
    lateral: f64,
}

/// Like the learned predictor in a standing queue: every human driver starts, 1.25 m/s^2 forward
/// and 0.25 m/s toward its destination lane.
const EAGER_START: Believed = Believed { speed: None, accel: 1.25, lateral: 0.25 };

impl TrajectoryPredictor for Believed {
    fn name(&self) -> &str {
        "believed"
    }

    fn predict(&mut self, view: &WorldView<'_>, scenes: &[Scene], horizon: usize, dt: f64) -> Vec<Vec<Trajectory>> {
        let one = |s: usize| -> Trajectory {
            let v = &view.vehicles[s];
            let side = match view.road.destination_lane(v.lane, v.destination).cmp(&v.lane) {
                std::cmp::Ordering::Greater => 1.0,
                std::cmp::Ordering::Less => -1.0,
                std::cmp::Ordering::Equal => 0.0,
            };
            let speed = self.speed.unwrap_or(v.state.speed);
            (1..=horizon)
                .map(|k| {
                    let t = dt * k as f64;
                    [v.state.x + speed * t + 0.5 * self.accel * t * t, v.state.y + side * self.lateral * t, 0.0]
                })
                .collect()
        };
        scenes.iter().map(|sc| sc.hvs.iter().map(|&s| one(s)).collect()).collect()
    }
}

/// The swap deadlock of docs/mpc.md, from standstill: a CAV on lane 1 bound for the off-ramp and
/// a human driver on the auxiliary lane bound for the mainline, stopped side by side near the
/// zone end with the CAV 4 m ahead and free road in front of both. The driver waits for the CAV to
/// move ahead (it cannot drop back from standstill); a CAV that believes the standing driver's
/// predicted start never starts itself. Both must reach their exits.
#[test]
fn a_standing_swap_pair_does_not_deadlock() {
    let mut s = empty(40.0);
    s.vehicles = vec![veh(1, 411.0, 0.0, "cav", "offramp"), veh(0, 407.0, 0.0, "hv", "mainline")];
    let mut mpc = MpcController::new(MpcSettings::default(), Box::new(EAGER_START));
    assert_the_pair_swaps(s, 4, &mut mpc);
}

/// A CAV on lane 1 starts 3 m (bumper to bumper) behind a vehicle driving at a steady 25 m/s, as
/// just after a cut-in. It restores its 0.6 s time gap without a hard brake (headway relief); the
/// paper's formulation brakes far harder to restore it at once.
#[test]
fn a_cav_restores_its_time_gap_after_a_cut_in_without_braking_hard() {
    let hardest = |variant: MpcVariant| {
        let mut s = empty(20.0);
        s.scripted = vec![ScriptedSpec { lane: 1, x_m: 108.0, profile: vec![[0.0, 25.0], [20.0, 25.0]] }];
        s.vehicles = vec![veh(1, 100.0, 25.0, "cav", "mainline")];
        let mut mpc = controller(variant);
        let (mut hardest, mut restored_at) = (0.0_f64, None);
        let sim = run(s, 6, &mut mpc, |sim, _| {
            let vs = sim.vehicles();
            let (Some(c), Some(l)) =
                (vs.iter().find(|v| v.kind == VehicleKind::Cav), vs.iter().find(|v| v.script.is_some()))
            else {
                return;
            };
            hardest = hardest.min(c.accel);
            if restored_at.is_none() && l.state.x - c.state.x - 5.0 >= 1.3 + 0.6 * c.state.speed - 0.5 {
                restored_at = Some(sim.time());
            }
        });
        assert_eq!(sim.counters().collisions, 0, "{:?}", sim.collision_events());
        (hardest, restored_at)
    };
    let (weave, restored) = hardest(MpcVariant::Weave);
    assert!(weave > -4.0, "the CAV braked at {weave:.2} m/s^2 after the cut-in");
    assert!(restored.is_some_and(|t| t < 10.0), "the time gap was not restored within 10 s: {restored:?}");
    let (paper, _) = hardest(MpcVariant::Paper);
    assert!(paper < weave - 2.0, "the paper variant was expected to brake harder ({paper:.2} against {weave:.2})");
}

/// A CAV at 6 m/s, 4 m (bumper to bumper) behind a human driver who brakes to a stop within
/// 0.6 s, while its predictor believes the driver drives on at 6 m/s: the stopping guard stops the
/// CAV behind it (the contact guard alone, acting below 1 m, comes too late).
#[test]
fn a_cav_stops_behind_a_leader_that_stops_unpredicted() {
    let mut s = empty(10.0);
    s.scripted = vec![ScriptedSpec { lane: 1, x_m: 200.0, profile: vec![[0.0, 6.0], [0.6, 0.0], [10.0, 0.0]] }];
    s.vehicles = vec![veh(1, 191.0, 6.0, "cav", "mainline")];
    let mut mpc =
        MpcController::new(MpcSettings::default(), Box::new(Believed { speed: Some(6.0), accel: 0.0, lateral: 0.0 }));
    let sim = run(s, 7, &mut mpc, |_, _| {});
    assert_eq!(sim.counters().collisions, 0, "{:?}", sim.collision_events());
    assert!(mpc.statistics().guarded > 0, "the guard never acted");
}

#[test]
fn settings_name_the_bad_field_and_variants_parse() {
    let mut s = MpcSettings::default();
    s.exits.seek_dv_mps = [3.0, 1.0];
    assert_eq!(s.validate().unwrap_err().field, "exits.seek_dv_mps");
    let mut s = MpcSettings::default();
    s.exits.seek_dv_speed_share = -0.1;
    assert_eq!(s.validate().unwrap_err().field, "exits.seek_dv_speed_share");
    let mut s = MpcSettings::default();
    s.exits.seek_min_urgency = 1.0;
    assert_eq!(s.validate().unwrap_err().field, "exits.seek_min_urgency");
    let mut s = MpcSettings::default();
    s.exits.seek_ahead_per_change_m = -1.0;
    assert_eq!(s.validate().unwrap_err().field, "exits.seek_ahead_per_change_m");
    let mut s = MpcSettings::default();
    s.weights.exit_y = f64::NAN;
    assert_eq!(s.validate().unwrap_err().field, "weights.exit_y");
    let e: MpcSettings = toml::from_str("[exits]\nclaim_opening = \"speed-target\"\n").unwrap();
    assert_eq!(e.exits.claim_opening, weave_control::ClaimOpening::SpeedTarget);
    let err = toml::from_str::<MpcSettings>("[exits]\nclaim_opening = \"shove\"\n").unwrap_err().to_string();
    assert!(err.contains("shove") && err.contains("virtual-leader"), "{err}");
    let mut s = MpcSettings::default();
    s.structured.eps = -1.0;
    assert_eq!(s.validate().unwrap_err().to_string(), "structured.eps: must be positive and finite");
    assert!(MpcSettings::default().validate().is_ok());
    // TOML: omitted keys keep their defaults, a typo is an error naming the key, and the
    // settings survive a round trip.
    let s: MpcSettings =
        toml::from_str("variant = \"paper\"\n[weights]\nexit_y = 2.0\n[structured]\nmax_iter = 30\n").unwrap();
    assert_eq!(s.variant, MpcVariant::Paper);
    assert_eq!(s.weights.exit_y, 2.0);
    assert_eq!(s.weights.vel, MpcSettings::default().weights.vel);
    assert_eq!(s.structured.max_iter, 30);
    assert_eq!(s.config, MpcSettings::default().config);
    let err = toml::from_str::<MpcSettings>("[weights]\nexit_why = 2.0\n").unwrap_err().to_string();
    assert!(err.contains("exit_why"), "{err}");
    let err = toml::from_str::<MpcSettings>("solver = \"osqp\"\n").unwrap_err().to_string();
    assert!(err.contains("osqp"), "{err}");
    let back: MpcSettings = toml::from_str(&toml::to_string(&s).unwrap()).unwrap();
    assert_eq!(back, s);
    assert_eq!("paper".parse::<MpcVariant>().unwrap(), MpcVariant::Paper);
    assert_eq!("weave".parse::<MpcVariant>().unwrap(), MpcVariant::Weave);
    assert!("plain".parse::<MpcVariant>().unwrap_err().contains("paper, weave"));
    assert_eq!(MpcSettings::default().variant, MpcVariant::Weave);
}

/// Two CAVs side by side near the speed limit, each bound for the other's lane: one on lane 1
/// for the off-ramp, one on the auxiliary lane for the mainline, with no other traffic. Each
/// alone would take the gap ahead of the other and count on the other to drop back; a seeker
/// does not yield, so they drove alongside to the zone end. The partner that chose first fixes
/// the order; the other lines up on the complementary side (`SwapSide` in `mpc::exits`).
#[test]
fn a_swap_pair_side_by_side_at_speed_both_reach_their_exits() {
    let mut s = empty(40.0);
    s.vehicles = vec![veh(1, -100.0, 27.0, "cav", "offramp"), veh(0, -100.5, 27.0, "cav", "mainline")];
    let mut mpc = controller(MpcVariant::Weave);
    assert_the_pair_swaps(s, 5, &mut mpc);
}

/// A CAV on lane 2 bound for the off-ramp (two changes to go, urgent) beside a slowing human
/// platoon on lane 1, with a human driver close behind it on lane 1: the follower row pushes it
/// forward, the leader row holds it back. It must not start a change into the short gap it
/// cannot stop in (the stopping guard's target-lane check): no collision, and while it changes
/// it always keeps room to stop behind its target-lane leader.
#[test]
fn a_cav_does_not_change_into_a_gap_it_cannot_stop_in() {
    let mut s = empty(30.0);
    s.drivers.weaving.yield_share = 0.0;
    s.vehicles = vec![
        veh(1, 150.0, 12.0, "hv", "mainline"),
        veh(1, 128.0, 18.0, "hv", "mainline"),
        veh(2, 116.0, 24.0, "cav", "offramp"),
        veh(1, 108.0, 21.0, "hv", "mainline"),
    ];
    let mut mpc = controller(MpcVariant::Weave);
    let mut closest = f64::INFINITY;
    let sim = run(s, 6, &mut mpc, |sim, _| {
        let vs = sim.vehicles();
        let Some(cav) = vs.iter().find(|v| v.kind == VehicleKind::Cav) else { return };
        if let Some(t) = cav.target_lane.filter(|&t| t != cav.lane) {
            for o in vs.iter().filter(|o| o.lane == t && o.state.x > cav.state.x) {
                closest = closest.min(o.state.x - cav.state.x - 0.5 * (o.dims.length + cav.dims.length));
            }
        }
    });
    assert_eq!(sim.counters().collisions, 0, "{:?}", sim.collision_events());
    assert!(closest > 1.0, "the CAV came within {closest:.2} m of its target-lane leader in mid-change");
}

/// A human driver on the auxiliary lane, bound for the mainline, beside a platoon of CAVs on
/// lane 1 (a car every 21 m at 22 m/s) that would never leave it a gap its MOBIL accepts.
/// Returns the driver's lane when it leaves the weaving zone, the steps in which a CAV helped
/// it, and the first x at which one did.
fn human_merging_into_a_cav_platoon(exits: ExitConfig, driver_x: f64) -> (Option<u8>, u64, Option<f64>) {
    let mut s = empty(40.0);
    s.vehicles = (0..8).map(|k| veh(1, -60.0 + 21.0 * k as f64, 22.0, "cav", "mainline")).collect();
    s.vehicles.push(veh(0, driver_x, 22.0, "hv", "mainline"));
    let driver = 8;
    let settings = MpcSettings { exits, ..Default::default() };
    let mut mpc = MpcController::new(settings, Box::new(ConstantVelocity));
    let (mut helped, mut first_x) = (0, None);
    let mut lane_at_end = None;
    let sim = run(s, 3, &mut mpc, |sim, mpc| {
        let me = sim.vehicles().iter().find(|v| v.id == driver);
        if let Some(v) = me {
            if v.left_weaving_zone && lane_at_end.is_none() {
                lane_at_end = Some(v.lane);
            }
        }
        let helpers: Vec<_> = mpc.helpers().iter().filter(|h| h.1 == driver).collect();
        assert!(helpers.len() <= 1, "two CAVs opened for the same driver: {helpers:?}");
        if !helpers.is_empty() {
            helped += 1;
            first_x = first_x.or(me.map(|v| v.state.x));
        }
    });
    assert_eq!(sim.counters().collisions, 0, "{:?}", sim.collision_events());
    (lane_at_end, helped, first_x)
}

/// Courtesy: a signalling driver beside a CAV platoon gets one helper and merges; without the
/// opening it misses. With `out-of-room` courtesy the help begins only once the driver
/// is within d_c + T_c v of the zone end (60 m + 5 s x 22 m/s = 170 m).
#[test]
fn a_signalling_driver_merges_into_a_cav_platoon_that_opens_for_it() {
    let cfg = ExitConfig::default();
    assert_eq!(cfg.courtesy, Courtesy::All);
    let (lane, helped, _) = human_merging_into_a_cav_platoon(cfg, 15.0);
    assert!(helped > 0, "nobody helped");
    assert_eq!(lane, Some(1), "the driver missed its exit");
    let (lane, helped, _) = human_merging_into_a_cav_platoon(ExitConfig { courtesy: Courtesy::Off, ..cfg }, 15.0);
    assert_eq!(helped, 0, "a CAV helped with courtesy off");
    assert_eq!(lane, Some(0), "the driver merged without help");
    // At 22 m/s the last 170 m are too short to drop back by the driver's acceptance at the
    // headway relief's 1.5 m/s^2 and merge: the late help is why `all` is the default.
    let (_, helped, first_x) =
        human_merging_into_a_cav_platoon(ExitConfig { courtesy: Courtesy::OutOfRoom, ..cfg }, 15.0);
    assert!(helped > 0, "nobody helped");
    let x = first_x.unwrap();
    assert!(x > 535.0 - 60.0 - 5.0 * 23.0, "out-of-room help began at x = {x:.1} m, with room to spare");
}

/// A driver with room to spare (520 m before the zone end, 10 s of the run) gets no opening with
/// `out-of-room` courtesy; with courtesy for every signalling driver (`all`) the same driver is
/// helped at once, and a CAV whose cell courtesy is 0 helps nobody.
#[test]
fn a_driver_with_room_to_spare_gets_no_opening() {
    let cfg = ExitConfig::default();
    let mut s = empty(10.0);
    s.vehicles = (0..8).map(|k| veh(1, -60.0 + 21.0 * k as f64, 22.0, "cav", "mainline")).collect();
    s.vehicles.push(veh(0, 15.0, 22.0, "hv", "mainline"));
    for (courtesy, cells, wanted) in
        [(Courtesy::OutOfRoom, None, false), (Courtesy::All, None, true), (Courtesy::All, Some(0.0), false)]
    {
        let settings = MpcSettings { exits: ExitConfig { courtesy, ..cfg }, ..Default::default() };
        let mut mpc = MpcController::new(settings, Box::new(ConstantVelocity));
        let road = weave_sim::Road::from_spec(&s.road);
        mpc.set_cell_courtesy(cells.map(|c| vec![c; road.cell_count()])).unwrap();
        let mut helped = 0;
        run(s.clone(), 3, &mut mpc, |_, mpc| helped += mpc.helpers().len());
        assert_eq!(helped > 0, wanted, "{courtesy:?}, cells {cells:?}: {helped} helper-steps");
    }
    let mut mpc = MpcController::default();
    let e = mpc.set_cell_courtesy(Some(vec![1.0, f64::NAN])).unwrap_err();
    assert!(e.contains("cell 1"), "{e}");
}

/// Two signalling drivers side by side with a CAV platoon on the lane they both ask for (one on
/// the auxiliary lane bound for the mainline, one on lane 2 bound for the off-ramp), both out of
/// room: at every step a driver has at most one helper and a CAV helps at most one driver, and
/// both drivers get one.
#[test]
fn two_cavs_never_open_for_the_same_driver() {
    let mut s = empty(25.0);
    s.vehicles = (0..8).map(|k| veh(1, 250.0 + 21.0 * k as f64, 20.0, "cav", "mainline")).collect();
    s.vehicles.push(veh(0, 330.0, 20.0, "hv", "mainline"));
    s.vehicles.push(veh(2, 335.0, 20.0, "hv", "offramp"));
    let mut mpc = MpcController::new(MpcSettings::default(), Box::new(ConstantVelocity));
    let mut seen = std::collections::BTreeSet::new();
    let sim = run(s, 5, &mut mpc, |_, mpc| {
        let h = mpc.helpers();
        let drivers: std::collections::BTreeSet<u32> = h.iter().map(|p| p.1).collect();
        let helpers: std::collections::BTreeSet<u32> = h.iter().map(|p| p.0).collect();
        assert_eq!(drivers.len(), h.len(), "a driver with two helpers: {h:?}");
        assert_eq!(helpers.len(), h.len(), "a CAV helping two drivers: {h:?}");
        seen.extend(drivers);
    });
    assert_eq!(seen.into_iter().collect::<Vec<_>>(), vec![8, 9], "not both drivers were helped");
    assert_eq!(sim.counters().collisions, 0, "{:?}", sim.collision_events());
}
