//! Neighbour selection and neighbour trajectories of a CAV's QPs.
//!
//! Leader and follower on the own lane o and on the adjacent lane toward the destination, within
//! the sensing range, plus the nearest leader whose centre of gravity is on each of these lanes
//! when the nearest occupant ahead is another vehicle (one that overlaps the lane from the next
//! one, or signals a change into it, would otherwise hide the lane's real leader). Always
//! [`NEIGHBOUR_SLOTS`] slots (absent ones are placed far behind and never bind), so that every QP
//! has the same sparsity and the solver updates its data in place.
//!
//! HV trajectories come from the predictor; a CAV's from its plan of the previous step (V2V),
//! shifted by one step; a CAV without a plan yet is predicted like an HV.

use std::collections::BTreeMap;

use weave_mpc::formulation::{Neighbour, Role};
use weave_sim::{Vehicle, VehicleKind, WorldView};

use crate::predictor::{ConstantVelocity, Trajectory};

/// Neighbour slots of every QP: leader and follower on the own and the target lane, and the
/// in-lane leader of each where the nearest occupant is another vehicle.
pub const NEIGHBOUR_SLOTS: usize = 6;

/// A neighbour slot: the vehicle (if any), whether it is ahead, whether it is on the target lane.
pub(crate) type Slot = (Option<usize>, bool, bool);

/// Neighbour slots of `slot` on `lanes` (own lane first), within `range` [m].
pub(crate) fn neighbour_slots(view: &WorldView<'_>, slot: usize, lanes: &[u8], range: f64) -> Vec<Slot> {
    let me = &view.vehicles[slot];
    let near = |s: Option<usize>| s.filter(|&s| (view.vehicles[s].state.x - me.state.x).abs() <= range);
    let mut out = Vec::with_capacity(NEIGHBOUR_SLOTS);
    let mut extra = Vec::new();
    for (i, &l) in lanes.iter().enumerate() {
        let on_target = i > 0;
        let leader = near(view.leader(slot, l));
        out.push((leader, true, on_target));
        out.push((near(view.follower(slot, l)), false, on_target));
        let in_lane = view
            .index
            .lane(l)
            .iter()
            .map(|&s| s as usize)
            .filter(|&s| {
                let v = &view.vehicles[s];
                v.id != me.id && (v.state.x, v.id) > (me.state.x, me.id) && v.lane == l
            })
            .min_by(|&a, &b| view.vehicles[a].state.x.total_cmp(&view.vehicles[b].state.x));
        let in_lane = near(in_lane);
        if in_lane.is_some() && in_lane != leader {
            extra.push((in_lane, true, on_target));
        }
    }
    out.extend(extra);
    out
}

/// Below this speed an HV counts as standing (`weave` variant) [m/s].
pub const STANDING_SPEED_MPS: f64 = 0.5;

/// Predicted trajectory of vehicle `s`: a CAV's shifted plan (from `plan`), else the predictor's
/// (`hv`), else constant velocity. With `hold_standing` (the `weave` variant) a standing HV is
/// predicted where it stands: the learned predictor extrapolates a start from a standing queue
/// that the driver may never make, and a standing HV beside a standing CAV, predicted to start
/// and drift toward the CAV's lane, blocks the CAV's own start while the driver waits for the CAV
/// (the swap deadlock of docs/mpc.md).
pub(crate) fn trajectory(
    view: &WorldView<'_>,
    s: usize,
    hv: &BTreeMap<usize, Trajectory>,
    plan: Option<&[[f64; 4]]>,
    horizon: usize,
    hold_standing: bool,
) -> Trajectory {
    let v = &view.vehicles[s];
    if v.kind == VehicleKind::Cav {
        if let Some(plan) = plan {
            return shifted(plan, view.dt).iter().map(|x| [x[0], x[1], x[2]]).collect();
        }
    } else if hold_standing && v.state.speed < STANDING_SPEED_MPS {
        return ConstantVelocity::trajectory(view, s, horizon, view.dt);
    }
    hv.get(&s).cloned().unwrap_or_else(|| ConstantVelocity::trajectory(view, s, horizon, view.dt))
}

/// The QP role of a neighbour slot: time gaps toward leaders, and toward the target-lane
/// follower of a change (no cutting in); the own follower keeps its own distance.
pub(crate) fn role(on_target: bool, changing: bool, is_leader: bool) -> Role {
    match (on_target, changing, is_leader) {
        (true, false, _) => Role::Side,
        (_, _, true) => Role::Leader,
        (true, true, false) => Role::Follower,
        (false, _, false) => Role::Side,
    }
}

/// A plan shifted by one step, its last state extended at constant speed.
pub(crate) fn shifted(plan: &[[f64; 4]], dt: f64) -> Vec<[f64; 4]> {
    let mut s: Vec<[f64; 4]> = plan[1..].to_vec();
    let l = *plan.last().expect("plans are not empty");
    s.push([l[0] + l[3] * dt, l[1], l[2], l[3]]);
    s
}

/// A neighbour slot that never binds: far behind on the ego's lane.
pub(crate) fn absent(me: &Vehicle, horizon: usize) -> Neighbour {
    Neighbour {
        traj: vec![[me.state.x - 1000.0, me.state.y, 0.0]; horizon],
        speed: 0.0,
        role: Role::Side,
        lf: 1.4,
        lr: 1.4,
    }
}
