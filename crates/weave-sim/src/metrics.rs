//! Run metrics (Edie's definitions over the weaving zone) and the capacity-drop estimate.
//!
//! The capacity drop is estimated on 5-minute moving averages of the 1-minute aggregates, which
//! smooth out the stop-and-go waves of a congested weave. Breakdown is the first minute at which
//! the averaged space-mean speed falls below `BREAKDOWN_SPEED_KMH`; recovery the first later minute
//! at which it is back above. The pre-breakdown flow is the mean exit flow of the `PRE_MINUTES`
//! minutes before breakdown; the discharge flow the mean exit flow from `TRANSITION_MINUTES` after
//! breakdown until recovery (or the end of the run). The capacity drop is
//! 1 - discharge / pre-breakdown.

use serde::Serialize;

use crate::detectors::AggregateRow;

/// Averaged speed below which the zone counts as congested [km/h].
pub const BREAKDOWN_SPEED_KMH: f64 = 60.0;
/// Width of the moving average [min].
pub const SMOOTH_MINUTES: usize = 5;
/// Minutes before the breakdown averaged for the pre-breakdown flow.
pub const PRE_MINUTES: usize = 10;
/// Minutes after the breakdown left out of the discharge flow.
pub const TRANSITION_MINUTES: usize = 3;
/// Fewest minutes of discharge for an estimate.
pub const MIN_DISCHARGE_MINUTES: usize = 5;

/// Capacity drop estimated from the 1-minute aggregates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CapacityDrop {
    /// Start of the breakdown minute [s since the end of the warm-up].
    pub breakdown_time_s: f64,
    /// Mean exit flow before the breakdown [veh/(h lane)].
    pub pre_breakdown_flow_veh_per_lane_h: f64,
    /// Mean exit flow while congested [veh/(h lane)].
    pub discharge_flow_veh_per_lane_h: f64,
    /// Relative drop [-].
    pub capacity_drop: f64,
    /// Congested minutes averaged in the discharge flow.
    pub congested_minutes: usize,
}

/// Find the breakdown and the capacity drop, if the run broke down.
pub fn capacity_drop(rows: &[AggregateRow]) -> Option<CapacityDrop> {
    if rows.len() < SMOOTH_MINUTES {
        return None;
    }
    // Trailing moving average of the speed, weighted by the time spent (Edie over 5 minutes).
    let smooth: Vec<f64> = (0..rows.len())
        .map(|m| {
            let w = &rows[m.saturating_sub(SMOOTH_MINUTES - 1)..=m];
            let tts: f64 = w.iter().map(|r| r.density_veh_km_lane).sum();
            let ttd: f64 = w.iter().map(|r| r.flow_veh_h_lane).sum();
            if tts > 0.0 {
                ttd / tts
            } else {
                f64::INFINITY
            }
        })
        .collect();
    let b = (PRE_MINUTES..rows.len()).find(|&m| smooth[m] < BREAKDOWN_SPEED_KMH)?;
    let recovery = (b..rows.len()).find(|&m| smooth[m] >= BREAKDOWN_SPEED_KMH).unwrap_or(rows.len());
    let start = b + TRANSITION_MINUTES;
    if recovery < start + MIN_DISCHARGE_MINUTES {
        return None;
    }
    let mean = |v: &[AggregateRow]| v.iter().map(|r| r.exit_flow_veh_h_lane).sum::<f64>() / v.len() as f64;
    let (q_pre, q_dis) = (mean(&rows[b - PRE_MINUTES..b]), mean(&rows[start..recovery]));
    Some(CapacityDrop {
        breakdown_time_s: rows[b].t_start_s,
        pre_breakdown_flow_veh_per_lane_h: q_pre,
        discharge_flow_veh_per_lane_h: q_dis,
        capacity_drop: 1.0 - q_dis / q_pre,
        congested_minutes: recovery - start,
    })
}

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
    /// Misses in the measured period.
    pub misses: u64,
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
    /// Wall-clock time of the run [s] (the only field that differs between identical runs).
    pub wall_seconds: f64,
    /// Capacity drop, when the run broke down.
    pub capacity: Option<CapacityDrop>,
    /// Controller-specific counters, written as top-level keys.
    #[serde(flatten)]
    pub controller_stats: std::collections::BTreeMap<String, f64>,
    /// The first collision events (time [s], ids, x [m]).
    pub collision_events: Vec<crate::sim::CollisionEvent>,
}
