//! The harmony term: the predicted change of the mean speed of the local traffic that a lane
//! change causes.
//!
//! The local traffic of a CAV c considering a change from lane o to lane t is every vehicle whose
//! centre of gravity is on o or t within the sensing range R of c (ahead or behind), c included:
//! the set S, N = |S|. Both lanes are rolled out by IDM over the anticipation horizon T_h, once as
//! they are (keep) and once with c moved onto t at its position (change); each lane's first
//! vehicle beyond the range ahead bounds the platoon and keeps its speed. Then
//!
//! Delta v_bar = (1 / N) sum_{i in S} [v_i^change(T_h) - v_i^keep(T_h)]
//!
//! Unlike MOBIL's three accelerations, the rollout carries a braking follower's effect down the
//! platoon behind it, and the relief of a faster queue behind c that the change frees. Vehicles
//! in the middle of a change count on the lane of their centre of gravity.
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | R | `sensing_range_m` | m |
//! | T_h | `anticipation_s` | s |
//! | v_i | speed of vehicle i in the rollout | m/s |

use weave_sim::driver::follow_accel;
use weave_sim::idm::IdmParams;
use weave_sim::{VehicleKind, WorldView};

/// One vehicle of a lane platoon in the rollout.
#[derive(Clone, Copy, Debug)]
struct Car {
    x: f64,
    v: f64,
    length: f64,
    idm: IdmParams,
    /// Part of S (false: the boundary leader beyond the range, which keeps its speed).
    member: bool,
    /// The CAV considering the change.
    subject: bool,
}

/// Inputs of one rollout.
#[derive(Clone, Copy, Debug)]
pub struct HarmonyInputs<'a> {
    /// IDM parameters of the changing CAV (its urgency-adapted desired speed included).
    pub subject: &'a IdmParams,
    /// IDM parameters of the other CAVs (HVs use their own drivers').
    pub cav: &'a IdmParams,
    /// Sensing range R [m].
    pub range: f64,
    /// Anticipation horizon T_h [s].
    pub horizon: f64,
}

/// Delta v_bar [m/s] of moving vehicle `slot` from its lane to `target` (module docs).
pub fn mean_speed_change(view: &WorldView<'_>, slot: usize, target: u8, h: &HarmonyInputs<'_>) -> f64 {
    let me = &view.vehicles[slot];
    let own = me.lane;
    let mut keep_own = platoon(view, slot, own, h, true);
    let mut keep_target = platoon(view, slot, target, h, false);
    let members = keep_own.iter().chain(&keep_target).filter(|c| c.member).count();
    let subject = subject_car(view, slot, h);
    let mut change_own: Vec<Car> = keep_own.iter().copied().filter(|c| !c.subject).collect();
    let mut change_target = keep_target.clone();
    let at = change_target.partition_point(|c| c.x < subject.x);
    change_target.insert(at, subject);
    let steps = (h.horizon / view.dt).ceil().max(1.0) as usize;
    let keep = [&mut keep_own, &mut keep_target]
        .into_iter()
        .map(|p| roll_out(p, view.dt, steps, view.fleet.max_brake))
        .sum::<f64>();
    let change = [&mut change_own, &mut change_target]
        .into_iter()
        .map(|p| roll_out(p, view.dt, steps, view.fleet.max_brake))
        .sum::<f64>();
    (change - keep) / members.max(1) as f64
}

fn subject_car(view: &WorldView<'_>, slot: usize, h: &HarmonyInputs<'_>) -> Car {
    let me = &view.vehicles[slot];
    Car { x: me.state.x, v: me.state.speed, length: me.dims.length, idm: *h.subject, member: true, subject: true }
}

/// The vehicles of `lane` within the range of `slot`, rear to front, plus the boundary leader;
/// the subject itself only when `with_subject`.
fn platoon(view: &WorldView<'_>, slot: usize, lane: u8, h: &HarmonyInputs<'_>, with_subject: bool) -> Vec<Car> {
    let me = &view.vehicles[slot];
    let (lo, hi) = (me.state.x - h.range, me.state.x + h.range);
    let mut out = Vec::new();
    for &s in view.index.lane(lane) {
        let s = s as usize;
        let v = &view.vehicles[s];
        if v.state.x < lo || v.lane != lane {
            continue;
        }
        if s == slot {
            if with_subject {
                out.push(subject_car(view, slot, h));
            }
            continue;
        }
        let idm = if v.kind == VehicleKind::Cav { *h.cav } else { v.driver.idm };
        let member = v.state.x <= hi;
        out.push(Car { x: v.state.x, v: v.state.speed, length: v.dims.length, idm, member, subject: false });
        if !member {
            break;
        }
    }
    out
}

/// Integrate the platoon (rear to front) by IDM for `steps` steps of `dt` as the simulator does
/// (braking at most `max_brake`, x += v dt + a dt^2 / 2, speeds never negative); the sum of the
/// members' final speeds.
fn roll_out(cars: &mut [Car], dt: f64, steps: usize, max_brake: f64) -> f64 {
    let mut acc = vec![0.0; cars.len()];
    for _ in 0..steps {
        for i in 0..cars.len() {
            let c = &cars[i];
            acc[i] = if !c.member {
                0.0
            } else {
                let leader = cars.get(i + 1).map(|l| (l.x - c.x - 0.5 * (l.length + c.length), l.v));
                follow_accel(&c.idm, c.v, leader)
            };
        }
        for (c, &a) in cars.iter_mut().zip(&acc) {
            let a = a.max(-max_brake).max(-c.v / dt);
            c.x += c.v * dt + 0.5 * a * dt * dt;
            c.v += a * dt;
        }
    }
    cars.iter().filter(|c| c.member).map(|c| c.v).sum()
}
