//! Scripted vehicles: a prescribed (time, speed) profile on a fixed lane, for calibration and tests.

use crate::controller::{Command, WorldView};

/// Command of a scripted vehicle: reach the profile's speed at the end of the step, keep the lane.
pub(crate) fn scripted_command(view: &WorldView<'_>, slot: usize, profile: &[[f64; 2]]) -> Command {
    let v = &view.vehicles[slot];
    let t_next = view.time + view.dt - v.arrival_time;
    let target = speed_at(profile, t_next);
    let steer = view.steer_to_lane(slot, v.lane);
    Command { accel: (target - v.state.speed) / view.dt, steer, target_lane: None, request_lane: None }
}

/// Linear interpolation of a (time, speed) profile, held constant outside its range.
pub fn speed_at(profile: &[[f64; 2]], t: f64) -> f64 {
    let k = profile.partition_point(|p| p[0] <= t);
    if k == 0 {
        return profile[0][1];
    }
    if k == profile.len() {
        return profile[k - 1][1];
    }
    let (a, b) = (profile[k - 1], profile[k]);
    a[1] + (b[1] - a[1]) * (t - a[0]) / (b[0] - a[0])
}
