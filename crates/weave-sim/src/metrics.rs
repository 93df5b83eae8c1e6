//! Run metrics: Edie's definitions over the weaving zone and the measured period.
//!
//! Over the region A = [0, L] x [0, T] (L the weaving-zone length, T the measured duration after
//! the warm-up, n lanes):
//!
//! | metric | definition | unit |
//! |---|---|---|
//! | space-mean speed | TTD / TTS over A (all vehicles, HVs and CAVs) | km/h |
//! | exit flow | passages of the centre of gravity over x = L during [0, T], / (T n) | veh/(lane h) |
//! | correct-exit flow | the passages of those on their destination lane (the exit flow less the misses), / (T n) | veh/(lane h) |
//! | misses | passages over x = L outside the destination lane | veh |
//! | weaving vehicles | passages over x = L of the two weaving movements (mainline to off-ramp, on-ramp to mainline): the vehicles that needed at least one change across the lane 0/1 border | veh |
//! | miss share | misses / weaving vehicles | - |
//! | total time spent, delay | over the whole road and the origin queues ([`crate::time_spent`]) | veh h |
//! | breakdown | whether the 5-minute averaged zone speed fell below 60 km/h, when, and for how many minutes ([`crate::capacity::breakdown`]) | - |
//! | surrogate safety | time-to-collision shares, hard braking, CAV jerk ([`crate::safety`]) | - |
//!
//! The exit flow counts every vehicle that leaves the weaving zone, whichever exit it takes
//! (the off-ramp continues lane 0, the mainline lanes 1 and 2), divided by the three lanes of the
//! zone. This is the paper's "exit flow of the weaving section" per lane, the quantity its reward
//! normalises by q_max = 1800 veh/(lane h). A controller can raise it by letting weaving vehicles
//! drive past their exits (a miss leaves the zone too and keeps the lanes flowing); the
//! correct-exit flow counts only the vehicles that leave on their destination, and is the flow a
//! comparison should rank by.

use serde::Serialize;

use crate::capacity::{breakdown, capacity_drop, CapacityDrop};
use crate::controller::Controller;
use crate::safety::SafetySummary;
use crate::sim::{CollisionEvent, Simulation};
use crate::time_spent::TimeSpentSummary;

/// Everything written to `metrics.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Metrics {
    pub scenario: String,
    pub controller: String,
    pub penetration: f64,
    pub seed: u64,
    pub duration_s: f64,
    pub warmup_s: f64,
    /// Edie space-mean speed over the weaving zone and the measured period [km/h].
    pub space_mean_speed_kmh: f64,
    /// Passages of the weaving-zone end per hour and lane over the measured period.
    pub exit_flow_veh_per_lane_h: f64,
    /// Passages of the weaving-zone end on the destination lane per hour and lane over the
    /// measured period (the exit flow less the misses).
    pub correct_exit_flow_veh_per_lane_h: f64,
    /// Total time spent, distance and delay over the road and the origin queues.
    #[serde(flatten)]
    pub time_spent: TimeSpentSummary,
    /// Misses in the measured period.
    pub misses: u64,
    /// Misses of HVs (human-driven and scripted) in the measured period.
    pub misses_hv: u64,
    /// Misses of CAVs in the measured period.
    pub misses_cav: u64,
    /// Weaving vehicles (needed a change across the lane 0/1 border) that passed the zone end in
    /// the measured period.
    pub weaving_vehicles: u64,
    /// Of those, CAVs.
    pub weaving_vehicles_cav: u64,
    /// misses / weaving_vehicles (0 without weaving vehicles) [-].
    pub miss_share: f64,
    /// Collisions over the whole run (warm-up included).
    pub collisions: u64,
    /// Cumulative since the start of the run (warm-up included).
    pub arrived: u64,
    pub entered: u64,
    pub departed: u64,
    pub in_network_end: u64,
    pub queued_end: u64,
    /// Vehicle state updates (vehicles x steps) over the run.
    pub vehicle_updates: u64,
    /// Wall-clock time of the run [s]; not written into `metrics.json` (it is in `timings.json`),
    /// so that metrics.json is the same bytes for the same seed.
    #[serde(skip)]
    pub wall_seconds: f64,
    /// Whether the 5-minute averaged zone speed fell below 60 km/h ([`crate::capacity::breakdown`]).
    pub breakdown: bool,
    /// Start of the first such minute [s since the end of the warm-up] (null without one).
    pub breakdown_time_s: Option<f64>,
    /// Minutes with the averaged zone speed below 60 km/h.
    pub congested_minutes: u64,
    /// Surrogate safety and comfort measures.
    #[serde(flatten)]
    pub safety: SafetySummary,
    /// Capacity drop, when the run broke down.
    pub capacity: Option<CapacityDrop>,
    /// Controller-specific counters, written as top-level keys.
    #[serde(flatten)]
    pub controller_stats: std::collections::BTreeMap<String, f64>,
    /// The first collision events (time [s], ids, x [m]).
    pub collision_events: Vec<CollisionEvent>,
}

/// Everything written to `timings.json`: the wall-clock measures, which differ between identical
/// runs (every other output file is the same bytes for the same seed and scenario).
#[derive(Clone, Debug, Serialize)]
pub struct Timings {
    /// Wall-clock time of the run [s].
    pub wall_seconds: f64,
    /// Vehicle state updates per wall-clock second.
    pub vehicle_updates_per_s: f64,
    /// The controller's timings ([`Controller::timings`]), written as top-level keys.
    #[serde(flatten)]
    pub controller: std::collections::BTreeMap<String, f64>,
}

impl Simulation {
    /// The wall-clock measures of the run so far.
    pub fn timings(&self, controller: &dyn Controller, wall_seconds: f64) -> Timings {
        Timings {
            wall_seconds,
            vehicle_updates_per_s: if wall_seconds > 0.0 { self.vehicle_updates as f64 / wall_seconds } else { 0.0 },
            controller: controller.timings().into_iter().collect(),
        }
    }

    /// The metrics of the run so far (the measured period covers the full minutes recorded).
    pub fn metrics(&self, controller: &dyn Controller, wall_seconds: f64) -> Metrics {
        let mut tot = self.total.clone();
        tot.merge(&self.minute);
        let measured = self.time().max(0.0);
        let hours = measured / 3600.0;
        let per_lane_h = |n: u64| if hours > 0.0 { n as f64 / hours / f64::from(self.road.lanes) } else { 0.0 };
        let broke = breakdown(&self.aggregates);
        Metrics {
            scenario: self.spec.name.clone(),
            controller: controller.name().to_string(),
            penetration: self.spec.fleet.penetration,
            seed: self.seed,
            duration_s: measured,
            warmup_s: self.spec.warmup_s,
            space_mean_speed_kmh: if tot.tts > 0.0 { tot.ttd / tot.tts * 3.6 } else { 0.0 },
            exit_flow_veh_per_lane_h: per_lane_h(tot.exits),
            correct_exit_flow_veh_per_lane_h: per_lane_h(tot.exits - tot.misses),
            time_spent: self.time_spent.summary(),
            misses: tot.misses,
            misses_hv: tot.misses - tot.misses_cav,
            misses_cav: tot.misses_cav,
            weaving_vehicles: tot.weaving,
            weaving_vehicles_cav: tot.weaving_cav,
            miss_share: if tot.weaving > 0 { tot.misses as f64 / tot.weaving as f64 } else { 0.0 },
            collisions: self.counters.collisions,
            arrived: self.counters.arrived,
            entered: self.counters.entered,
            departed: self.counters.departed,
            in_network_end: self.vehicles.len() as u64,
            queued_end: self.queued(),
            vehicle_updates: self.vehicle_updates,
            wall_seconds,
            breakdown: broke.is_some(),
            breakdown_time_s: broke.map(|b| b.time_s),
            congested_minutes: broke.map_or(0, |b| b.congested_minutes as u64),
            safety: self.safety.summary(),
            capacity: capacity_drop(&self.aggregates),
            controller_stats: controller.stats().into_iter().collect(),
            collision_events: self.events.clone(),
        }
    }
}
