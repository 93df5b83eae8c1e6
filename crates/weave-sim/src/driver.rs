//! The human driver: IDM car-following, MOBIL lane changes with weaving urgency, and the lateral
//! steering controller. HVs always drive this way; the HDM controller drives CAVs the same way.
//!
//! Weaving urgency. A driver with n lane changes still to make and distance d to the end of the
//! weaving zone has urgency u = clamp(1 - d / (n D), 0, 1), with D = `urgency_distance_m`.
//! Urgency (i) adds a bias b_0 + b_u u toward the destination lane to the MOBIL incentive,
//! (ii) scales the politeness by (1 - u), and (iii) lowers the desired speed to
//! v_0 (1 - sigma u^2), so that drivers slow down near the end of the zone to find a gap
//! (sigma = `slowdown`). Changes away from the destination lane are never made; discretionary
//! changes are made only between lanes that both lead to the destination.
//!
//! A driver with urgency u > 0 who may change here adapts to the target lane: it follows the
//! nearest vehicle ahead on the target lane by IDM as well (braking at most b), and when that
//! vehicle is alongside it drops back by u b into the gap behind it.
//!
//! Signalling and yielding. A driver with urgency u > 0 who has not started its change signals
//! the lane it wants (`requested_lane`). A driver who yields (a share `yield_share` of the
//! population, drawn per driver) and sees such a request from the nearest vehicle ahead on an
//! adjacent lane follows that vehicle by IDM as well, when this needs no braking harder than
//! `yield_decel`, so the gap in front of it opens. With urgency the safe braking limit of a
//! mandatory change grows from b_safe to `safe_decel_urgent`: drivers accept shorter gaps near the
//! end of the zone, as real weaving drivers do.
//!
//! Car-following takes the most restrictive IDM acceleration over the leaders of every lane the
//! vehicle occupies (both lanes during a change). When the desired speed drops below the current
//! speed, the free-road term is limited to the comfortable deceleration b.

use crate::controller::{Command, WorldView};
use crate::idm::IdmParams;
use crate::index::LaneIndex;
use crate::mobil::LaneChangeAccels;
use crate::vehicle::Vehicle;

/// Urgency u in [0, 1] of vehicle `v` (0 when no change is needed or the zone is passed).
pub fn urgency(view: &WorldView<'_>, v: &Vehicle) -> f64 {
    urgency_over(view.road, v, view.drivers.weaving.urgency_distance_m)
}

/// Urgency u in [0, 1] of vehicle `v` with urgency distance `per_change` D [m] per lane change
/// still to make: u = clamp(1 - d / (n D), 0, 1).
pub fn urgency_over(road: &crate::road::Road, v: &Vehicle, per_change: f64) -> f64 {
    let n = road.lanes_to_go(v.lane, v.destination);
    if n == 0 || v.state.x >= road.weaving_end {
        return 0.0;
    }
    let d = road.weaving_end - v.state.x;
    (1.0 - d / (f64::from(n) * per_change)).clamp(0.0, 1.0)
}

/// IDM acceleration with the free-road deceleration limited to b (see module docs).
pub fn follow_accel(p: &IdmParams, v: f64, leader: Option<(f64, f64)>) -> f64 {
    let free = p.free_accel(v);
    p.accel_opt(v, leader) + (free.max(-p.comfort_decel) - free)
}

/// IDM acceleration of vehicle `slot` (parameters `p`) behind the nearest leader on `lane`.
fn lane_accel(view: &WorldView<'_>, slot: usize, p: &IdmParams, lane: u8) -> f64 {
    let v = view.vehicles[slot].state.speed;
    follow_accel(p, v, view.leader(slot, lane).map(|l| view.gap(slot, l)))
}

/// IDM acceleration of `follower` if `leader` were directly ahead of it.
fn accel_behind(view: &WorldView<'_>, follower: usize, leader: Option<usize>) -> f64 {
    let f = &view.vehicles[follower];
    follow_accel(&f.driver.idm, f.state.speed, leader.map(|l| view.gap(follower, l)))
}

/// The six MOBIL accelerations of moving vehicle `slot` from its lane to `target`.
pub fn lane_change_accels(view: &WorldView<'_>, slot: usize, p: &IdmParams, target: u8) -> LaneChangeAccels {
    let me = &view.vehicles[slot];
    let lane = me.lane;
    let cur_leader = view.leader(slot, lane);
    let new_leader = view.leader(slot, target);
    let mut a = LaneChangeAccels {
        own_before: lane_accel(view, slot, p, lane),
        own_after: lane_accel(view, slot, p, target),
        ..Default::default()
    };
    if let Some(nf) = view.follower(slot, target) {
        a.new_follower_before = accel_behind(view, nf, new_leader);
        let f = &view.vehicles[nf];
        a.new_follower_after = follow_accel(&f.driver.idm, f.state.speed, Some((f.gap_to(me), me.state.speed)));
    }
    if let Some(of) = view.follower(slot, lane) {
        let f = &view.vehicles[of];
        a.old_follower_before = follow_accel(&f.driver.idm, f.state.speed, Some((f.gap_to(me), me.state.speed)));
        a.old_follower_after = accel_behind(view, of, cur_leader);
    }
    a
}

/// Whether vehicle `me` may start a change to the adjacent lane `target` now: `Some(true)` for
/// a mandatory change (toward the destination lane), `Some(false)` for a discretionary one
/// (between two lanes that both lead to the destination), `None` when it may not (the road
/// forbids it here, it leads away from the destination, or, across the ramp border, the centre of
/// gravity could not cross before the zone ends).
pub fn admissible_change(view: &WorldView<'_>, me: &Vehicle, target: u8) -> Option<bool> {
    let road = view.road;
    if !road.may_change(me.state.x, me.lane, target) {
        return None;
    }
    let n = road.lanes_to_go(me.lane, me.destination);
    let n_after = road.lanes_to_go(target, me.destination);
    let mandatory = n > 0;
    if (mandatory && n_after >= n) || (!mandatory && n_after > 0) {
        return None;
    }
    if road.auxiliary && me.lane.min(target) == 0 {
        // The centre of gravity must cross into the new lane before the zone ends.
        let t_cross = 0.5 * road.lane_width / view.drivers.lateral.max_lateral_speed + 1.0;
        if me.state.x + me.state.speed * t_cross >= road.weaving_end {
            return None;
        }
    }
    Some(mandatory)
}

/// The lane change (if any) the human driver of `slot` starts now.
fn choose_lane_change(view: &WorldView<'_>, slot: usize, p: &IdmParams, u: f64) -> Option<u8> {
    let me = &view.vehicles[slot];
    let w = &view.drivers.weaving;
    if !view.decides_lane_now(slot) || view.time - me.last_change_end < w.cooldown_s {
        return None;
    }
    let mut best: Option<(f64, u8)> = None;
    for target in [me.lane.wrapping_sub(1), me.lane + 1] {
        let Some(mandatory) = admissible_change(view, me, target) else { continue };
        let a = lane_change_accels(view, slot, p, target);
        let mut m = me.driver.mobil;
        let (bias, polite) =
            if mandatory { (w.bias + w.bias_urgent * u, m.politeness * (1.0 - u)) } else { (0.0, m.politeness) };
        if mandatory {
            if let Some(b_urgent) = w.safe_decel_urgent {
                m.safe_decel += u * (b_urgent - m.safe_decel);
            }
        }
        if !m.is_safe(&a) {
            continue;
        }
        let inc = m.incentive(&a, polite, bias);
        if inc > m.threshold && best.is_none_or(|(b, _)| inc > b) {
            best = Some((inc, target));
        }
    }
    best.map(|(_, t)| t)
}

/// Gap-seeking acceleration of a driver who must change lanes (infinite when none applies): it
/// synchronises with the nearest vehicle ahead on the target lane (IDM toward it, braking at most
/// b), and drops back by u b when that vehicle is alongside.
fn gap_seeking_accel(view: &WorldView<'_>, slot: usize, p: &IdmParams, u: f64) -> f64 {
    let me = &view.vehicles[slot];
    let Some(target) = toward_destination(view, me) else { return f64::INFINITY };
    if !view.road.may_change(me.state.x, me.lane, target) {
        return f64::INFINITY;
    }
    match view.leader(slot, target) {
        Some(l) => {
            let (gap, v_lead) = view.gap(slot, l);
            if gap < p.min_gap {
                -u * p.comfort_decel
            } else {
                follow_accel(p, me.state.speed, Some((gap, v_lead))).max(-p.comfort_decel)
            }
        }
        None => f64::INFINITY,
    }
}

/// Yielding acceleration of a driver who lets in the nearest vehicle ahead on an adjacent lane
/// that requests a change into its lane (infinite when there is none, or when opening the gap
/// would need braking harder than `yield_decel`).
fn yield_accel(view: &WorldView<'_>, slot: usize, p: &IdmParams) -> f64 {
    let me = &view.vehicles[slot];
    let mut accel = f64::INFINITY;
    for adj in [me.lane.wrapping_sub(1), me.lane + 1] {
        if adj >= view.road.lanes {
            continue;
        }
        let Some(l) = view.leader(slot, adj) else { continue };
        if view.vehicles[l].requested_lane != Some(me.lane) {
            continue;
        }
        let a = follow_accel(p, me.state.speed, Some(view.gap(slot, l)));
        if a >= -view.drivers.weaving.yield_decel {
            accel = accel.min(a);
        }
    }
    accel
}

/// The adjacent lane toward the destination lane, if a change is still needed.
fn toward_destination(view: &WorldView<'_>, me: &Vehicle) -> Option<u8> {
    let e = view.road.destination_lane(me.lane, me.destination);
    match e.cmp(&me.lane) {
        std::cmp::Ordering::Less => Some(me.lane - 1),
        std::cmp::Ordering::Greater => Some(me.lane + 1),
        std::cmp::Ordering::Equal => None,
    }
}

/// The lane change under way of vehicle `me`, if it goes on: a change across the ramp border
/// that has not crossed by the end of the zone is undone.
pub fn continuing_change(view: &WorldView<'_>, me: &Vehicle) -> Option<u8> {
    let t = me.target_lane?;
    let road = view.road;
    if road.auxiliary && t.min(me.lane) == 0 && t != me.lane && me.state.x >= road.weaving_end {
        None
    } else {
        Some(t)
    }
}

/// The human driver's command for vehicle `slot`.
pub fn human_command(view: &WorldView<'_>, slot: usize) -> Command {
    let me = &view.vehicles[slot];
    let u = urgency(view, me);
    let p =
        me.driver.idm.with_desired_speed(me.driver.idm.desired_speed * (1.0 - view.drivers.weaving.slowdown * u * u));
    let target =
        if me.target_lane.is_some() { continuing_change(view, me) } else { choose_lane_change(view, slot, &p, u) };
    drive(view, slot, &p, u, target, me.driver.yields)
}

/// The command of vehicle `slot` that drives by IDM with parameters `p` (desired speed already
/// lowered for urgency `u`) toward the lane change `target` (None: keep the lane): it seeks a gap
/// and signals when it has urgency but no change under way, opens gaps for requesters ahead when
/// `yields`, follows the leaders of every lane it occupies and steers by the lateral controller.
pub fn drive(view: &WorldView<'_>, slot: usize, p: &IdmParams, u: f64, target: Option<u8>, yields: bool) -> Command {
    let me = &view.vehicles[slot];
    let road = view.road;
    let (lo, hi) = LaneIndex::occupied_lanes(road, me);
    let mut accel = f64::INFINITY;
    let mut request = None;
    if target.is_none() && u > 0.0 {
        accel = gap_seeking_accel(view, slot, p, u);
        request = toward_destination(view, me).filter(|&t| road.may_change(me.state.x, me.lane, t));
    }
    if yields {
        accel = accel.min(yield_accel(view, slot, p));
    }
    let (lo, hi) = (lo.min(target.unwrap_or(lo)), hi.max(target.unwrap_or(hi)));
    for lane in lo..=hi {
        accel = accel.min(lane_accel(view, slot, p, lane));
    }
    let fleet = view.fleet;
    let steer = view.steer_to_lane(slot, target.unwrap_or(me.lane));
    Command { accel: accel.clamp(-fleet.max_brake, fleet.max_accel), steer, target_lane: target, request_lane: request }
}
