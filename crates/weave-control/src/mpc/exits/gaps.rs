//! The gaps a seeker can take: every gap on the target lane within the sensing range, rated by
//! the time until the change can start, and the side a seeker takes against a swap partner (the
//! module docs of `mpc::exits`).

use weave_sim::{Vehicle, VehicleKind, WorldView};

use super::humans::human_accepted_gap;
use super::limits::*;
use super::urgency::{seek_dv, time_gap_factor};
use crate::mpc::settings::MpcSettings;

/// Time to move a distance `d` relative to a gap with relative speed at most `cap` and relative
/// acceleration `a` (trapezoidal profile) [s].
pub(super) fn travel_time(d: f64, cap: f64, a: f64) -> f64 {
    if d <= cap * cap / a {
        2.0 * (d / a).sqrt()
    } else {
        d / cap + cap / a
    }
}

/// One candidate gap of a seeker.
#[derive(Clone, Copy, Debug)]
pub(super) struct Candidate {
    pub(super) key: GapKey,
    /// Target position x* [m].
    pub(super) x_target: f64,
    /// Speed at which x* moves: the follower's when x* is at the window's rear end, else the
    /// gap's speed v_g [m/s].
    pub(super) v_track: f64,
    /// Largest speed difference to the gap while seeking it [m/s].
    pub(super) dv: f64,
    /// Estimated time until the CAV can change into it [s] (infinite: unreachable).
    pub(super) cost: f64,
    /// Positions of its follower and leader [m] (infinite where absent).
    pub(super) x_follower: f64,
    pub(super) x_leader: f64,
}

/// Circle clearance d_0 = 2 r + margin of the QP [m].
pub(super) fn clearance(s: &MpcSettings) -> f64 {
    2.0 * s.config.circle_radius + s.config.margin
}

/// Every gap on lane `t` within the sensing range of `slot`, rated.
pub(super) fn candidates(view: &WorldView<'_>, slot: usize, t: u8, u: f64, s: &MpcSettings) -> Vec<Candidate> {
    let me = &view.vehicles[slot];
    let road = view.road;
    let cfg = &s.exits;
    let (x, lf, lr) = (me.state.x, me.dims.bicycle.lf, me.dims.bicycle.lr);
    let d0 = clearance(s);
    let k = time_gap_factor(cfg, u);
    let (tau_l, tau_f) = (k * s.config.time_gap_leader, k * s.config.time_gap_follower);
    let n = road.lanes_to_go(me.lane, me.destination);
    let deadline = road.weaving_end - f64::from(n.saturating_sub(1)) * FURTHER_CHANGE_M;
    let own_leader = view.leader(slot, me.lane).map(|l| &view.vehicles[l]);
    let yielding = &view.drivers.weaving;

    // The occupants of lane t around the CAV, rear to front, one beyond the range at each end
    // (None at the end of the lane).
    let lane: Vec<usize> =
        view.index.lane(t).iter().map(|&s| s as usize).filter(|&s| view.vehicles[s].id != me.id).collect();
    let range = s.sensing_range_m;
    let first = lane.partition_point(|&j| view.vehicles[j].state.x < x - range);
    let last = lane.partition_point(|&j| view.vehicles[j].state.x <= x + range);
    let mut bounds: Vec<Option<usize>> = Vec::with_capacity(last - first + 2);
    bounds.push(first.checked_sub(1).map(|p| lane[p]));
    bounds.extend(lane[first..last].iter().map(|&j| Some(j)));
    bounds.push(lane.get(last).copied());

    let mut out = Vec::with_capacity(bounds.len());
    for pair in bounds.windows(2) {
        let (f, l) = (pair[0].map(|j| &view.vehicles[j]), pair[1].map(|j| &view.vehicles[j]));
        let x_lo = f.map_or(f64::NEG_INFINITY, |f| f.state.x + f.dims.bicycle.lf + lr + d0 + tau_f * f.state.speed);
        let x_hi = l.map_or(f64::INFINITY, |l| l.state.x - l.dims.bicycle.lr - lf - d0 - tau_l * l.state.speed);
        // A gap without a leader is free road: its speed is the speed limit.
        let v_gap = l.map_or(road.speed_limit, |v| v.state.speed);
        // A follower that the CAV is alongside of (or ahead of) can drop back and open the
        // window behind the CAV; one it is behind cannot. A CAV follower opens on request
        // (gap opening, below). A human driver opens only by its own yielding rule
        // (`weave_sim::driver`): it follows a signalling vehicle ahead on the next lane when that
        // needs no braking harder than `yield_decel`, so the CAV must first be ahead of it by the
        // bumper gap g_y at which that braking suffices ([`human_accepted_gap`]).
        let opens_from = f.and_then(|f| match f.kind {
            VehicleKind::Cav => Some(f.state.x - f.dims.length),
            VehicleKind::Hv | VehicleKind::Scripted if !cfg.human_opens_by_yield_rule => {
                Some(f.state.x - f.dims.length)
            }
            VehicleKind::Hv if yielding.yield_share > 0.0 => {
                let g_y = human_accepted_gap(f, v_gap, yielding.yield_decel);
                Some(f.state.x + 0.5 * (f.dims.length + me.dims.length) + g_y)
            }
            // A human driver who never yields, or a scripted vehicle, opens nothing.
            VehicleKind::Hv | VehicleKind::Scripted => None,
        });
        let human = f.is_some_and(|f| f.kind == VehicleKind::Hv);
        let x_lo_eff = match opens_from {
            Some(x_o) if x >= x_o => x_lo.min(x),
            Some(x_o) if cfg.human_opens_by_yield_rule && human => x_lo.min(x_o),
            _ => x_lo,
        };
        let (x_target, closed_by) = if x_lo_eff <= x_hi {
            // Inside the window the CAV stays where it is; outside, it aims a little inside.
            let m = (0.5 * (x_hi - x_lo_eff)).min(2.0);
            let x_t = if (x_lo_eff..=x_hi).contains(&x) { x } else { x.max(x_lo_eff + m).min(x_hi - m) };
            (x_t, (x_lo - x_t).max(0.0))
        } else {
            (x_hi, x_lo - x_hi)
        };
        // The target moves with the end of the window it is pinned to: behind the window, at
        // its follower's speed (a driver beside the CAV may drive faster than the gap's leader,
        // and a CAV lining up at the leader's pace then never gets ahead of it); otherwise at
        // the gap's speed.
        let v_track = match f {
            Some(f) if x < x_lo_eff && x_lo_eff <= x_hi => f.state.speed,
            _ => v_gap,
        };
        let delta = x_target - x;
        let t_open = if closed_by == 0.0 {
            0.0
        } else if cfg.open_dv_mps <= 0.0 || (cfg.human_opens_by_yield_rule && human && x_lo_eff > x_hi) {
            // A human driver does not yield where the CAV cannot be far enough ahead of it.
            f64::INFINITY
        } else {
            closed_by / cfg.open_dv_mps * if human { 2.0 } else { 1.0 }
        };
        // The time until the CAV can change into the gap when it lines up with a relative speed
        // of at most `dv`, infinite where the gap is out of reach.
        let rate = |dv: f64| {
            let cap = if delta > 0.0 { dv.min(road.speed_limit - v_track) } else { dv.min(v_track) };
            let t_align = if delta.abs() < 0.5 {
                0.0
            } else if cap <= 0.1 {
                f64::INFINITY
            } else {
                travel_time(delta.abs(), cap, cfg.seek_accel)
            };
            let cost = t_align.max(t_open);
            // In a queue a gap behind comes only as fast as its lane crawls up: a seeker waiting
            // for it stands still and blocks its own lane (a standing weave, docs/mpc.md). Beyond
            // `queue_wait_s` such a gap is out of reach; the seeker moves on with its lane and
            // takes what opens beside it.
            if delta < 0.0 && v_gap < QUEUE_SPEED_MPS && cost > cfg.queue_wait_s {
                return f64::INFINITY;
            }
            let x_then = x_target + v_track * cost;
            // A CAV already in an open window changes at about its own speed (the window's
            // leader may be driving away, or absent: free road), not at the gap's: at the gap's
            // speed a slow CAV near the zone end would count the open road beside it as
            // unreachable.
            let v_change = if cost == 0.0 && cfg.change_at_own_speed {
                v_gap.min(me.state.speed.max(CHANGE_MIN_SPEED_MPS))
            } else {
                v_gap
            };
            if x_then + v_change * CHANGE_TIME_S > deadline {
                return f64::INFINITY;
            }
            if let Some(ol) = own_leader {
                // Moving up to a gap ahead needs room behind the own leader when it gets there.
                let room = ol.state.x + ol.state.speed * cost - ol.dims.bicycle.lr - lf - d0 - tau_l * v_gap;
                if delta > 0.0 && x_then > room {
                    return f64::INFINITY;
                }
            }
            cost
        };
        // The line-up speed cap grows with urgency (`seek_dv_mps`). A gap that the cap of now
        // cannot reach before the deadline may still be reached with the cap that urgency will
        // bring: then the CAV lines up with the least cap up to dv_1 that makes it, found by
        // bisection (rather than counting the gap out and waiting beside one that never opens).
        let mut dv = seek_dv(cfg, u, v_gap);
        let mut cost = rate(dv);
        let dv_1 = seek_dv(cfg, 1.0, v_gap);
        if cfg.seek_cap_to_deadline && cost.is_infinite() && dv_1 > dv && rate(dv_1).is_finite() {
            let (mut lo, mut hi) = (dv, dv_1);
            while hi - lo > 0.05 {
                let mid = 0.5 * (lo + hi);
                if rate(mid).is_finite() {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            dv = hi;
            cost = rate(hi);
        }
        let id = |v: Option<&Vehicle>| v.map_or(NO_ID, |v| v.id);
        out.push(Candidate {
            key: (t, id(f), id(l)),
            x_target,
            v_track,
            dv,
            cost,
            x_follower: f.map_or(f64::NEG_INFINITY, |f| f.state.x),
            x_leader: l.map_or(f64::INFINITY, |l| l.state.x),
        });
    }
    out
}

/// Where a seeker may line up relative to a swap partner: a CAV on the seeker's target lane that
/// has already claimed a gap on the seeker's lane next to the seeker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum SwapSide {
    /// No partner: every gap.
    Any,
    /// The partner goes ahead of the seeker: only gaps behind the partner (at `x`).
    Behind(f64),
    /// The partner goes behind the seeker: only gaps ahead of the partner (at `x`).
    Ahead(f64),
}

impl SwapSide {
    pub(super) fn admits(self, c: &Candidate) -> bool {
        match self {
            SwapSide::Any => true,
            SwapSide::Behind(x) => c.x_leader <= x,
            SwapSide::Ahead(x) => c.x_follower >= x,
        }
    }
}

/// The side a seeker `me` bound for lane `t` must take relative to a partner that swaps lanes
/// with it. Without this, two CAVs side by side that each want the other's lane can both chase
/// the gap ahead (or both the one behind) and, each counting on the other to drop back, drive
/// alongside to the zone end: seekers do not yield. The partner chose first (higher urgency);
/// the seeker takes the complementary gap, and in lining up there it opens the partner's gap.
pub(super) fn swap_side(view: &WorldView<'_>, me: &Vehicle, t: u8, claimed: &[(u32, usize, GapKey)]) -> SwapSide {
    for &(_, slot, (lane, f, l)) in claimed {
        let partner = &view.vehicles[slot];
        if partner.lane != t || lane != me.lane {
            continue;
        }
        if f == me.id {
            return SwapSide::Behind(partner.state.x);
        }
        if l == me.id {
            return SwapSide::Ahead(partner.state.x);
        }
    }
    SwapSide::Any
}
