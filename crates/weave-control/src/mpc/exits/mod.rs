//! Exits: urgency, gap seeking, gap opening and exclusive gap claims (the `weave` variant).
//!
//! The paper's formulation attracts a CAV to its destination lane with a fixed weight and
//! otherwise drives it at the free-flow speed. In dense traffic where every CAV holds the same
//! speed, a CAV beside a platoon on its target lane keeps its relative position and never meets
//! a gap. This module decides, once per step for all CAVs, what each one does about its exit.
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | n | lane changes still to make toward the destination lane | - |
//! | d | distance to the end of the weaving zone | m |
//! | D | `urgency_distance_m` | m |
//! | u | urgency, clamp(1 - d / (n D), 0, 1) | - |
//! | F, L | follower and leader bounding a gap on the target lane t (either may be absent) | - |
//! | d_0 | circle clearance 2 r + margin of the QP | m |
//! | tau_l, tau_f | time gaps toward leader and follower of a change, times (1 - s u) | s |
//! | [x_lo, x_hi] | window of ego positions that satisfy the QP's gap to F and L | m |
//! | x* | the target position in the gap, v_g the gap's speed | m, m/s |
//! | dv_0, dv_1, r | line-up speed caps at urgency 0 and 1 (`seek_dv_mps`), share of v_g capping dv_0 (`seek_dv_speed_share`, 0: off) | m/s, - |
//!
//! **Urgency** (the paper only says that it grows toward the zone end) follows the human drivers'
//! law: u = clamp(1 - d / (n D), 0, 1). It multiplies the exit-y weight by (1 + k_y u) and shrinks
//! the time gaps of a change by (1 - s u): near the end a CAV accepts a shorter gap, as people do.
//!
//! **Gap seeking.** A CAV that must change lanes (from `seek_ahead_m` before the zone on, and
//! `seek_ahead_per_change_m` farther upstream per further change after the next; upstream of the
//! zone only while it drives at `seek_upstream_min_speed_mps` or faster) looks at every
//! gap on the target lane within the sensing range, not only the nearest pair. The window of a
//! gap is x_lo = x_F + l_f,F + l_r + d_0 + tau_f v_F and x_hi = x_L - l_r,L - l_f - d_0 - tau_l v_L
//! (the circle geometry of the QP's constraints). An open gap (x_lo <= x_hi) has its target x*
//! at the nearest point of the window; a closed one has x* = x_hi and must be opened by its
//! follower. A CAV follower opens on request once the CAV is alongside it. A human follower
//! opens only by its own yielding rule (`human_opens_by_yield_rule`): it follows a signalling
//! vehicle ahead of it on the next lane when that needs no braking harder than `yield_decel`,
//! so the CAV must first be the bumper gap g_y ahead of it at which that braking suffices; a
//! window whose leader leaves no such room never opens. The time to reach x* with a relative
//! speed of at most dv(u) (interpolated in `seek_dv_mps` from dv_0 at u = 0 to dv_1 at u = 1,
//! never above the speed limit; optionally dv_0 is capped at r v_g, `seek_dv_speed_share`) and
//! a relative acceleration `seek_accel` is T_a; the time to open a closed gap by `open_dv_mps`
//! is T_o (doubled when F is a human driver). A gap is reachable when the CAV's own leader
//! leaves room there and the change can end before the zone does (less 150 m per further
//! change); where dv(u) is too slow for that, the least cap up to dv_1 that makes it is used
//! (`seek_cap_to_deadline`: urgency raises the cap on the way anyway). The cheapest
//! max(T_a, T_o) wins. The keep plan then tracks the target speed
//! v_x + clamp(k_p (x* - x), -dv, dv), v_x the speed of the window end that x* is pinned to (the
//! follower's behind the window, the gap's v_g otherwise), and the CAV signals its request.
//!
//! **Claims.** Seekers choose in order of urgency (then position, then id); a gap, named by its
//! lane and the ids of F and L, goes to at most one CAV per step. A CAV whose change QP would
//! enter a gap that another CAV claims does not solve the change. A CAV keeps its previous claim
//! unless another gap is clearly cheaper (factor `CLAIM_HYSTERESIS`), so that it does not hop.
//! Nor does a CAV start a change whose target-lane leader it could not stop behind at the
//! stopping guard's deceleration (`guards::stopping_decel`).
//!
//! **Swap partners:** a seeker whose target lane holds a CAV that has already claimed a gap
//! bounded by the seeker takes the complementary side: behind the partner when the partner goes
//! ahead of it, ahead of the partner when the partner drops behind it (`SwapSide`).
//!
//! **Gap opening (V2V).** The follower F of a claimed gap, when it is a CAV keeping its lane and
//! the claimant is no more than a car length behind it, gets the claimant R as a virtual leader
//! of its keep QP (`claim_opening = virtual-leader`, [`VirtualLeader`]): its leader row asks for
//! the room R's change needs, and the room missing now is granted as after a cut-in, so F drops
//! back at no more than the headway relief's deceleration. It also lowers its target speed to
//! v_R + clamp(k_o (s - tau_f v_F), -`open_dv_mps`, 0), where s is the circle clearance from F to
//! R, while s < tau_f v_F + `OPEN_BUFFER_M` (with `speed-target`, as before 2026-12-24, that is
//! all it does, and the speed term is often too weak to open the gap). Its QP still keeps every
//! safety constraint.
//!
//! **Courtesy toward human drivers.** A human driver who signals a change gets one helper: the
//! vehicle right behind it on the lane it asks for, if that is a CAV that keeps its lane and is
//! not seeking. With `courtesy = all` (the default) every signalling driver is helped where the
//! helper's courtesy scale c (1, or per cell from an upper level) is above 0; with
//! `out-of-room` only a driver whose distance d to the zone end (less `FURTHER_CHANGE_M` per
//! further change) is at most c (d_c + T_c v), v its speed, d_c and T_c `courtesy_distance_m`
//! and `courtesy_time_s`. The driver's projection onto the helper's lane becomes a leader of the
//! helper's keep QP ([`VirtualLeader`], `mpc::problem`), placed so that the leader row asks for
//! the room the driver's own MOBIL accepts ([`human_accepted_gap`] at the driver's urgency-raised
//! b_safe, [`human_safe_decel`]); the room missing now is granted as after a cut-in, so the
//! helper drops back at no more than the headway relief's deceleration. One driver, one helper;
//! the gap is reserved for the driver, so no seeker claims it. After SUMO's LC2013 cooperative
//! speed adjustment (the blocked vehicle's follower on the target lane adapts to it as to a
//! leader) and the virtual-vehicle mapping of cooperative merging control (docs/mpc.md,
//! "Courtesy").

mod gaps;
mod humans;
mod limits;
#[cfg(test)]
mod tests;
mod urgency;

use std::collections::BTreeMap;

use weave_sim::{Vehicle, VehicleKind, WorldView};

use gaps::{candidates, clearance, swap_side, Candidate};
pub(crate) use humans::{human_accepted_gap, human_safe_decel, out_of_room};
pub(crate) use limits::{GapKey, NO_ID};
pub use limits::{
    CHANGE_MIN_SPEED_MPS, CHANGE_TIME_S, CLAIM_HYSTERESIS, FURTHER_CHANGE_M, OPEN_BUFFER_M, OPEN_MARGIN_M,
    QUEUE_SPEED_MPS,
};
pub use urgency::urgency;
pub(crate) use urgency::{time_gap_factor, toward_destination};

use super::guards::{stopping_decel, STOPPING_GUARD_DECEL};
use super::settings::{ClaimOpening, Courtesy, MpcSettings};

/// What one CAV does about its exit this step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExitPlan {
    /// Urgency u in [0, 1].
    pub urgency: f64,
    /// Target speed of the keep plan [m/s] (None: the free-flow speed).
    pub keep_speed: Option<f64>,
    /// Lane the CAV signals it wants (a request to the vehicles there).
    pub request_lane: Option<u8>,
    /// The gap its change QP would enter is claimed by another CAV: no change this step.
    pub change_blocked: bool,
    /// It seeks a gap.
    pub seeking: bool,
    /// It opens a gap for a claimant or a signalling human driver.
    pub yielding: bool,
    /// The human driver it helps, as a virtual leader of its keep QP (courtesy).
    pub virtual_leader: Option<VirtualLeader>,
}

/// A human driver that a CAV helps, projected onto the CAV's lane as a leader of its keep QP.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VirtualLeader {
    /// Slot of the driver in the world view.
    pub slot: usize,
    /// Room the driver needs behind it: the clearance from the CAV's front circle to the
    /// driver's rear circle beyond d_0, as the driver's acceptance asks [m].
    pub room_m: f64,
}

/// The outcome of [`plan_exits`].
pub(crate) struct ExitOutcome {
    /// Per CAV, in the order of `cavs`.
    pub plans: Vec<ExitPlan>,
    /// Gap claimed by each claimant (CAV id).
    pub claims: BTreeMap<u32, GapKey>,
    /// (helper CAV id, human driver id) of every courtesy opening.
    pub helped: Vec<(u32, u32)>,
}

/// Decide the exit behaviour of every CAV of the step (module docs). `previous` holds the claims
/// of the last step.
pub(crate) fn plan_exits(
    view: &WorldView<'_>,
    cavs: &[usize],
    s: &MpcSettings,
    previous: &BTreeMap<u32, GapKey>,
    courtesy_scale: impl Fn(&Vehicle) -> f64,
) -> ExitOutcome {
    let road = view.road;
    let cfg = &s.exits;
    let mut plans: Vec<ExitPlan> = cavs
        .iter()
        .map(|&slot| ExitPlan { urgency: urgency(view, &view.vehicles[slot], cfg), ..Default::default() })
        .collect();

    // Seekers: CAVs that must change lanes, have not started, and are near enough to the zone.
    let mut seekers: Vec<(usize, u8)> = Vec::new();
    for (k, &slot) in cavs.iter().enumerate() {
        let me = &view.vehicles[slot];
        let changing = me.target_lane.is_some_and(|t| t != me.lane);
        let Some(t) = toward_destination(view, me) else { continue };
        // From `seek_ahead_m` before the zone on (for the ramp border too: lining up on the ramp
        // keeps the zone entry clear; docs/mpc.md has the trials).
        let further = f64::from(road.lanes_to_go(me.lane, me.destination).saturating_sub(1));
        let ahead = cfg.seek_ahead_m + further * cfg.seek_ahead_per_change_m;
        // Upstream of the zone only while the queue, if any, flows (`seek_upstream_min_speed_mps`):
        // lining up in a standing queue throttles the zone's entry.
        let flowing = me.state.x >= 0.0 || me.state.speed >= cfg.seek_upstream_min_speed_mps;
        let near = me.state.x >= -ahead && flowing && plans[k].urgency >= cfg.seek_min_urgency;
        if !changing && near && me.state.x < road.weaving_end && t < road.lanes {
            seekers.push((k, t));
        }
    }
    seekers.sort_by(|&(a, _), &(b, _)| {
        let (va, vb) = (&view.vehicles[cavs[a]], &view.vehicles[cavs[b]]);
        plans[b].urgency.total_cmp(&plans[a].urgency).then(vb.state.x.total_cmp(&va.state.x)).then(va.id.cmp(&vb.id))
    });

    let mut taken: BTreeMap<GapKey, u32> = BTreeMap::new();
    let position: BTreeMap<u32, usize> = cavs.iter().enumerate().map(|(k, &s)| (view.vehicles[s].id, k)).collect();

    // Courtesy (module docs): each signalling human driver whom the helper's courtesy admits gets
    // one helper, the CAV right behind it on the lane it asks for; the gap is reserved for the
    // driver, so no seeker claims it.
    let mut helped: Vec<(usize, usize)> = Vec::new();
    let courtesy = cfg.effective_courtesy();
    if courtesy != Courtesy::Off {
        let seeking: std::collections::BTreeSet<usize> = seekers.iter().map(|&(k, _)| k).collect();
        for (r_slot, r) in view.vehicles.iter().enumerate() {
            let Some(t) = r.requested_lane else { continue };
            if r.kind != VehicleKind::Hv || r.target_lane.is_some() {
                continue;
            }
            let Some(f_slot) = view.follower(r_slot, t) else { continue };
            let f = &view.vehicles[f_slot];
            let Some(&k) = position.get(&f.id) else { continue };
            if seeking.contains(&k) || f.target_lane.is_some() {
                continue;
            }
            let wanted = match courtesy {
                Courtesy::All => courtesy_scale(f) > 0.0,
                Courtesy::OutOfRoom => out_of_room(view, r, cfg, courtesy_scale(f)),
                Courtesy::Off => false,
            };
            if wanted {
                let key = (t, f.id, view.leader(r_slot, t).map_or(NO_ID, |l| view.vehicles[l].id));
                taken.insert(key, r.id);
                helped.push((k, r_slot));
            }
        }
    }
    let mut claims = BTreeMap::new();
    let mut claimant_of: Vec<(u32, usize, GapKey)> = Vec::new();
    for &(k, t) in &seekers {
        let slot = cavs[k];
        let me = &view.vehicles[slot];
        let u = plans[k].urgency;
        let prev = previous.get(&me.id);
        let rated = |c: &Candidate| if Some(&c.key) == prev { c.cost * CLAIM_HYSTERESIS } else { c.cost };
        let side = swap_side(view, me, t, &claimant_of);
        let best = candidates(view, slot, t, u, s)
            .into_iter()
            .filter(|c| !taken.contains_key(&c.key) && side.admits(c))
            .min_by(|a, b| {
                let (ra, rb) = (rated(a), rated(b));
                // Unreachable gaps only when nothing else is left: then the nearest.
                ra.total_cmp(&rb)
                    .then((a.x_target - me.state.x).abs().total_cmp(&(b.x_target - me.state.x).abs()))
                    .then(a.key.cmp(&b.key))
            });
        let Some(c) = best else { continue };
        let p = &mut plans[k];
        p.request_lane = Some(t).filter(|&t| road.may_change(me.state.x, me.lane, t));
        if !c.cost.is_finite() {
            // Nothing reachable: signal, but chase nothing and claim nothing.
            continue;
        }
        taken.insert(c.key, me.id);
        claims.insert(me.id, c.key);
        claimant_of.push((me.id, slot, c.key));
        let delta = c.x_target - me.state.x;
        let v = (c.v_track + (cfg.seek_gain * delta).clamp(-c.dv, c.dv)).clamp(0.0, road.speed_limit);
        let p = &mut plans[k];
        p.seeking = true;
        p.keep_speed = Some(v);
    }

    // A change into a gap that another CAV claims is not solved.
    for (k, &slot) in cavs.iter().enumerate() {
        let me = &view.vehicles[slot];
        if me.target_lane.is_some() {
            continue;
        }
        let Some(t) = toward_destination(view, me).filter(|&t| road.may_change(me.state.x, me.lane, t)) else {
            continue;
        };
        let id = |s: Option<usize>| s.map_or(NO_ID, |s| view.vehicles[s].id);
        let key = (t, id(view.follower(slot, t)), id(view.leader(slot, t)));
        // Nor is a change whose target-lane leader the CAV could not stop behind at the stopping
        // guard's deceleration: the guard would brake it hard in mid-change.
        let unstoppable = stopping_decel(view, slot, t).is_some_and(|b| b > STOPPING_GUARD_DECEL);
        if unstoppable || taken.get(&key).is_some_and(|&c| c != me.id) {
            plans[k].change_blocked = true;
        }
    }

    // Gap opening: the follower of a claimed gap, and the helper of a signalling human driver.
    let d0 = clearance(s);
    let open = |plans: &mut Vec<ExitPlan>, k: usize, requester: &Vehicle, u_req: f64| -> bool {
        let slot = cavs[k];
        let f = &view.vehicles[slot];
        // A CAV changing lanes, or ahead of the requester by more than a car length, does not
        // yield; without a leader there is room ahead already.
        if plans[k].seeking || f.target_lane.is_some() || requester.state.x < f.state.x - f.dims.length {
            return false;
        }
        let k_tau = time_gap_factor(cfg, u_req);
        // Room behind the requester: the clearance from F's front circle to its rear circle.
        let s_fr = (requester.state.x - requester.dims.bicycle.lr) - (f.state.x + f.dims.bicycle.lf) - d0;
        let need_fr = k_tau * s.config.time_gap_follower * f.state.speed;
        let mut v = f64::INFINITY;
        if s_fr < need_fr + OPEN_BUFFER_M {
            v = requester.state.speed + (cfg.open_gain * (s_fr - need_fr)).clamp(-cfg.open_dv_mps, 0.0);
        }
        // Room for the requester between F and its leader L.
        if let Some(l) = view.leader(slot, f.lane).map(|l| &view.vehicles[l]).filter(|l| l.state.x >= requester.state.x)
        {
            let s_fl = (l.state.x - l.dims.bicycle.lr) - (f.state.x + f.dims.bicycle.lf);
            let need = 2.0 * d0
                + need_fr
                + k_tau * s.config.time_gap_leader * l.state.speed
                + requester.dims.bicycle.lf
                + requester.dims.bicycle.lr
                + OPEN_MARGIN_M;
            if s_fl < need + OPEN_BUFFER_M {
                v = v.min(l.state.speed + (cfg.open_gain * (s_fl - need)).clamp(-cfg.open_dv_mps, 0.0));
            }
        }
        let v = v.max(0.0);
        if v < road.speed_limit {
            let p = &mut plans[k];
            p.keep_speed = Some(p.keep_speed.map_or(v, |w| w.min(v)));
            p.yielding = true;
        }
        true
    };
    for &(_, r_slot, (t, f_id, _)) in &claimant_of {
        let Some(&k) = position.get(&f_id) else { continue };
        let f = &view.vehicles[cavs[k]];
        if f.lane != t {
            continue;
        }
        let r = &view.vehicles[r_slot];
        let u_r = urgency(view, r, cfg);
        if open(&mut plans, k, r, u_r) && cfg.claim_opening == ClaimOpening::VirtualLeader {
            // The claimant as a virtual leader of the follower's keep QP, with the room its
            // change asks behind it: a lower target speed alone is too weak against the effort
            // and exit terms to open a gap (docs/mpc.md, "Gap opening").
            let room = time_gap_factor(cfg, u_r) * s.config.time_gap_follower * f.state.speed;
            let p = &mut plans[k];
            p.virtual_leader = Some(VirtualLeader { slot: r_slot, room_m: room });
            p.yielding = true;
        }
    }
    for &(k, r_slot) in &helped {
        // The room the driver's own acceptance asks for (`open_to_human_acceptance`), at least
        // the CAV's own follower time gap; the keep QP gets the driver as a virtual leader.
        let (f, r) = (&view.vehicles[cavs[k]], &view.vehicles[r_slot]);
        let mut room = s.config.time_gap_follower * f.state.speed;
        if cfg.open_to_human_acceptance {
            // The same room as a bumper gap: s_fr = g + (L_R / 2 - l_r,R) + (L_F / 2 - l_f,F) - d0.
            let to_clearance = 0.5 * r.dims.length - r.dims.bicycle.lr + 0.5 * f.dims.length - f.dims.bicycle.lf - d0;
            room = room.max(human_accepted_gap(f, r.state.speed, human_safe_decel(view, r)) + to_clearance);
        }
        let p = &mut plans[k];
        p.virtual_leader = Some(VirtualLeader { slot: r_slot, room_m: room });
        p.yielding = true;
    }
    let helped = helped.iter().map(|&(k, r)| (view.vehicles[cavs[k]].id, view.vehicles[r].id)).collect();
    ExitOutcome { plans, claims, helped }
}
