//! Urgency and what it scales: the lane toward the destination, the line-up speed cap and the
//! time-gap factor of a change (the module docs of `mpc::exits`).

use weave_sim::{Vehicle, WorldView};

use crate::mpc::settings::ExitConfig;

/// Urgency u of vehicle `v` (0 when no change is needed or the zone is passed).
pub fn urgency(view: &WorldView<'_>, v: &Vehicle, cfg: &ExitConfig) -> f64 {
    let road = view.road;
    let n = road.lanes_to_go(v.lane, v.destination);
    if n == 0 || v.state.x >= road.weaving_end {
        return 0.0;
    }
    let d = road.weaving_end - v.state.x;
    (1.0 - d / (f64::from(n) * cfg.urgency_distance_m)).clamp(0.0, 1.0)
}

/// The adjacent lane toward the destination lane, if a change is still needed.
pub(crate) fn toward_destination(view: &WorldView<'_>, v: &Vehicle) -> Option<u8> {
    let e = view.road.destination_lane(v.lane, v.destination);
    match e.cmp(&v.lane) {
        std::cmp::Ordering::Less => Some(v.lane - 1),
        std::cmp::Ordering::Greater => Some(v.lane + 1),
        std::cmp::Ordering::Equal => None,
    }
}

/// Largest speed difference to a gap of speed `v_gap` while seeking it, at urgency `u` [m/s]:
/// from dv_0 (capped at r v_g when `seek_dv_speed_share` r is set) at u = 0 to dv_1 at u = 1.
pub(crate) fn seek_dv(cfg: &ExitConfig, u: f64, v_gap: f64) -> f64 {
    let [lo, hi] = cfg.seek_dv_mps;
    let lo = if cfg.seek_dv_speed_share > 0.0 { lo.min(cfg.seek_dv_speed_share * v_gap) } else { lo };
    lo + (hi - lo) * u
}

/// Time-gap factor (1 - s u) of a CAV with urgency `u`.
pub(crate) fn time_gap_factor(cfg: &ExitConfig, u: f64) -> f64 {
    1.0 - cfg.time_gap_shrink * u
}
