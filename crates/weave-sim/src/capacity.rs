//! The capacity-drop estimate from the 1-minute aggregates.
//!
//! The speeds are smoothed by 5-minute moving averages of the 1-minute aggregates (Edie over the
//! window), which smooth out the stop-and-go waves of a congested weave. Breakdown is the first
//! minute at which the averaged space-mean speed falls below `BREAKDOWN_SPEED_KMH` that starts a
//! congested period long enough for an estimate (`TRANSITION_MINUTES` + `MIN_DISCHARGE_MINUTES`;
//! shorter dips are skipped); recovery the first later minute from which the averaged speed stays
//! above the threshold for `RECOVERY_MINUTES`.
//!
//! | quantity | definition |
//! |---|---|
//! | pre-breakdown flow q_pre | the highest 5-minute mean exit flow among the windows that end within the `PRE_MINUTES` minutes before the breakdown minute |
//! | discharge flow q_dis | the mean exit flow from `TRANSITION_MINUTES` after the breakdown until recovery (or the end of the run) |
//! | capacity drop | 1 - q_dis / q_pre |
//!
//! The pre-breakdown flow is the highest sustained flow before the queue forms (the pre-queue
//! flow of the empirical capacity-drop literature) rather than a plain mean over the minutes
//! before: when the demand rises shortly before the breakdown, a plain mean would mix in
//! demand-limited minutes and understate the capacity that broke down.

use serde::Serialize;

use crate::detectors::AggregateRow;

/// Averaged speed below which the zone counts as congested [km/h].
pub const BREAKDOWN_SPEED_KMH: f64 = 60.0;
/// Width of the moving average [min].
pub const SMOOTH_MINUTES: usize = 5;
/// Minutes before the breakdown searched for the pre-breakdown flow.
pub const PRE_MINUTES: usize = 10;
/// Width of the windows whose mean exit flow gives the pre-breakdown flow [min].
pub const PRE_WINDOW_MINUTES: usize = 5;
/// Minutes after the breakdown left out of the discharge flow.
pub const TRANSITION_MINUTES: usize = 3;
/// Minutes the averaged speed must stay above the threshold to end a breakdown.
pub const RECOVERY_MINUTES: usize = 5;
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

/// Whether and when a run broke down (the per-run flag of the benchmark tables).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Breakdown {
    /// Start of the first minute whose averaged speed is below the threshold [s since the end of
    /// the warm-up].
    pub time_s: f64,
    /// Minutes whose averaged speed is below the threshold.
    pub congested_minutes: usize,
}

/// Trailing moving average of the speed over `SMOOTH_MINUTES` minutes (fewer at the start),
/// weighted by the time spent (Edie over the window) [km/h]; infinite for an empty zone.
pub fn smoothed_speed(rows: &[AggregateRow]) -> Vec<f64> {
    (0..rows.len())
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
        .collect()
}

/// The breakdown flag of a run: the first minute at which the averaged zone speed
/// ([`smoothed_speed`]) falls below `BREAKDOWN_SPEED_KMH`, looking from the first full window
/// (minute `SMOOTH_MINUTES - 1`; the last minute of a shorter run, over the whole run), and how
/// many minutes from there are below it. Unlike [`capacity_drop`] it needs no minutes before the
/// breakdown and counts a short congested period too, so it also flags a 10-minute run.
pub fn breakdown(rows: &[AggregateRow]) -> Option<Breakdown> {
    let first = (SMOOTH_MINUTES - 1).min(rows.len().checked_sub(1)?);
    let smooth = smoothed_speed(rows);
    let slow: Vec<usize> = (first..rows.len()).filter(|&m| smooth[m] < BREAKDOWN_SPEED_KMH).collect();
    let &b = slow.first()?;
    Some(Breakdown { time_s: rows[b].t_start_s, congested_minutes: slow.len() })
}

/// Find the breakdown and the capacity drop, if the run broke down.
pub fn capacity_drop(rows: &[AggregateRow]) -> Option<CapacityDrop> {
    if rows.len() < SMOOTH_MINUTES {
        return None;
    }
    let smooth = smoothed_speed(rows);
    let fast = |m: usize| smooth[m] >= BREAKDOWN_SPEED_KMH;
    // Recovery: the first minute from which the averaged speed stays above the threshold for
    // `RECOVERY_MINUTES` (or to the end of the run), so that a short lull inside a congested
    // period does not end it.
    let recovery_after = |b: usize| {
        (b..rows.len()).find(|&m| (m..(m + RECOVERY_MINUTES).min(rows.len())).all(fast)).unwrap_or(rows.len())
    };
    // The first breakdown whose congested period is long enough for a discharge estimate;
    // shorter episodes are skipped.
    let mut from = PRE_MINUTES;
    let (b, recovery) = loop {
        let b = (from..rows.len()).find(|&m| !fast(m))?;
        let r = recovery_after(b);
        if r >= b + TRANSITION_MINUTES + MIN_DISCHARGE_MINUTES {
            break (b, r);
        }
        from = r;
    };
    let start = b + TRANSITION_MINUTES;
    let mean = |v: &[AggregateRow]| v.iter().map(|r| r.exit_flow_veh_h_lane).sum::<f64>() / v.len() as f64;
    let q_pre = (b - PRE_MINUTES + PRE_WINDOW_MINUTES..=b)
        .map(|end| mean(&rows[end - PRE_WINDOW_MINUTES..end]))
        .fold(f64::NEG_INFINITY, f64::max);
    let q_dis = mean(&rows[start..recovery]);
    Some(CapacityDrop {
        breakdown_time_s: rows[b].t_start_s,
        pre_breakdown_flow_veh_per_lane_h: q_pre,
        discharge_flow_veh_per_lane_h: q_dis,
        capacity_drop: 1.0 - q_dis / q_pre,
        congested_minutes: recovery - start,
    })
}
