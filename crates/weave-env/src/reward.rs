//! The reward of one upper-level step k (the paper's section III):
//!
//!   r_k = beta_spd r_spd + beta_flow r_flow + beta_miss r_miss + beta_tts r_tts
//!
//! | term | value |
//! |---|---|
//! | r_spd | (1 / N_k) sum_i v_{i,k} / v_f: the mean speed of the N_k vehicles (HVs and CAVs) whose centre of gravity is in the weaving zone at the end of the step, over the free-flow speed v_f (the speed limit); 1 when the zone is empty |
//! | r_flow | q_{D,k} / q_max: the exit flow over the past D upper-level steps (passages of the zone end per lane and hour; fewer steps at the start of an episode) over q_max; by default only the passages on the destination lane count (`flow = "correct_exits"`), the paper's term counts every passage (`flow = "exits"`) |
//! | r_miss | b_k^miss: the vehicles that passed the zone end off their destination lane during the step |
//! | r_tts | the total time spent during the step on the road and in the origin queues ([`weave_sim::time_spent`]) over the step's length, per 100 vehicles: the mean number of vehicles in the system / 100 |
//!
//! with the weights of [`crate::RewardConfig`] (1, 1, -2, 0 and q_max = 1,800 veh/(lane h)).
//!
//! Why the flow term counts correct exits by default: with every passage counted, a miss earns
//! its passage (about 0.67 spread over the D-step window at the default scale) against the -2 of
//! the miss, so letting about ten weaving vehicles drive past their exits pays once it keeps a
//! hundred more flowing. Why r_tts exists: r_spd and r_flow see the weaving zone only, so holding
//! a queue upstream or at the on-ramp raises both; r_tts sees the queue.

use std::collections::VecDeque;

use serde::Serialize;
use weave_sim::{Road, Vehicle};

use crate::config::RewardConfig;

/// The named terms of one step's reward, before weighting.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct RewardTerms {
    /// r_spd [-].
    pub speed: f64,
    /// r_flow [-].
    pub flow: f64,
    /// r_miss: misses in the step [veh].
    pub miss: f64,
    /// r_tts: mean vehicles in the system over the step / 100 [-].
    pub time_spent: f64,
}

impl RewardTerms {
    /// The weighted sum.
    pub fn total(&self, cfg: &RewardConfig) -> f64 {
        cfg.speed_weight * self.speed
            + cfg.flow_weight * self.flow
            + cfg.miss_weight * self.miss
            + cfg.time_spent_weight * self.time_spent
    }
}

/// r_spd of `vehicles` on `road` (module docs).
pub fn speed_term(road: &Road, vehicles: &[Vehicle]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in vehicles.iter().filter(|v| road.in_weaving_zone(v.state.x)) {
        sum += v.state.speed / road.speed_limit;
        n += 1;
    }
    if n == 0 {
        1.0
    } else {
        sum / n as f64
    }
}

/// Vehicles in the system (road and origin queues) per which r_tts is one.
pub const TIME_SPENT_SCALE_VEH: f64 = 100.0;

/// r_tts of `vehicle_seconds` spent over a step of `period_s` [s].
pub fn time_spent_term(vehicle_seconds: f64, period_s: f64) -> f64 {
    if period_s > 0.0 {
        vehicle_seconds / period_s / TIME_SPENT_SCALE_VEH
    } else {
        0.0
    }
}

/// The passages of the zone end in the past D upper-level steps, for r_flow.
#[derive(Clone, Debug)]
pub struct RewardWindow {
    depth: usize,
    period_s: f64,
    lanes: f64,
    exits: VecDeque<u64>,
}

impl RewardWindow {
    /// A window of `depth` steps of `period_s` [s] over a zone end of `lanes` lanes.
    pub fn new(depth: usize, period_s: f64, lanes: u8) -> Self {
        Self { depth: depth.max(1), period_s, lanes: f64::from(lanes.max(1)), exits: VecDeque::new() }
    }

    /// Add the passages of the step just ended and return r_flow for q_max [veh/(lane h)].
    pub fn push(&mut self, exits: u64, q_max: f64) -> f64 {
        self.exits.push_front(exits);
        self.exits.truncate(self.depth);
        let hours = self.exits.len() as f64 * self.period_s / 3600.0;
        let q = self.exits.iter().sum::<u64>() as f64 / hours / self.lanes;
        q / q_max
    }
}
