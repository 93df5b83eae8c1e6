//! What a CAV knows of a human driver's lane change: the gap its MOBIL accepts, the braking it
//! imposes at its urgency, and whether it runs out of room (courtesy, the module docs of
//! `mpc::exits`).

use weave_sim::driver::follow_accel;
use weave_sim::{Vehicle, WorldView};

use super::limits::FURTHER_CHANGE_M;
use crate::mpc::settings::ExitConfig;

/// The smallest bumper gap ahead of `f` that a human driver's lane-change model accepts for a
/// change in front of it at speed `v_r`: the IDM acceleration of `f` (its own parameters, as the
/// driver's MOBIL judges it) behind the driver no harder than -`b_safe` [m]. IDM's braking
/// falls as the gap grows, so the gap is found by bisection to 1 cm. (`b_safe` is the driver's
/// limit at its urgency: [`human_safe_decel`].)
pub(crate) fn human_accepted_gap(f: &Vehicle, v_r: f64, b_safe: f64) -> f64 {
    let ok = |g: f64| follow_accel(&f.driver.idm, f.state.speed, Some((g, v_r))) >= -b_safe;
    let (mut lo, mut hi) = (0.0, 1.0);
    while !ok(hi) && hi < 500.0 {
        (lo, hi) = (hi, 2.0 * hi);
    }
    while hi - lo > 0.01 {
        let mid = 0.5 * (lo + hi);
        if ok(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// The braking a human driver `r` accepts to impose on its new follower, at its urgency: the
/// population's b_safe, raised toward `safe_decel_urgent` as the driver's own law does
/// (`weave_sim::driver`). The CAV knows the population's law, not the driver's draw.
pub(crate) fn human_safe_decel(view: &WorldView<'_>, r: &Vehicle) -> f64 {
    let b = view.drivers.safe_decel;
    match view.drivers.weaving.safe_decel_urgent {
        Some(b_u) => b + weave_sim::driver::urgency(view, r) * (b_u - b),
        None => b,
    }
}

/// Whether a human driver `r` signalling a change is running out of room, for a CAV with
/// courtesy scale `scale`: its distance to the zone end (less `FURTHER_CHANGE_M` per further
/// change) is at most scale (d_c + T_c v).
pub(crate) fn out_of_room(view: &WorldView<'_>, r: &Vehicle, cfg: &ExitConfig, scale: f64) -> bool {
    let road = view.road;
    let n = road.lanes_to_go(r.lane, r.destination);
    if n == 0 || r.state.x >= road.weaving_end {
        return false;
    }
    let d = road.weaving_end - r.state.x - f64::from(n - 1) * FURTHER_CHANGE_M;
    d <= scale * (cfg.courtesy_distance_m + cfg.courtesy_time_s * r.state.speed)
}
