//! Total time spent and delay over the whole road, the entrance and ramp queues included.
//!
//! The Edie measures of [`crate::detectors`] cover the weaving zone only, so a controller that
//! holds vehicles upstream or in the vertical queues at the origins looks faster there. These
//! totals cover everything that has arrived and not yet left, over the measured period:
//!
//! | measure | definition | unit |
//! |---|---|---|
//! | total time spent (TTS) | vehicle-time on the road plus vehicle-time waiting in the origin queues | veh h |
//! | queue time spent | the part of TTS in the origin queues | veh h |
//! | distance travelled | vehicle-distance on the road | veh km |
//! | delay | the sum over vehicle-steps of max(0, dt - dx / v_f), with dx the step's distance and v_f the free-flow speed (the speed limit); a queued vehicle-step is all delay | veh h |
//!
//! The delay is taken per step and clamped at 0, so that a driver above the speed limit does
//! not earn back the delay of another: it is the time lost against driving at v_f.

use serde::Serialize;

/// Running totals of the measured period [s, m].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TimeSpent {
    /// Vehicle-seconds on the road.
    pub road_s: f64,
    /// Vehicle-seconds in the origin queues.
    pub queue_s: f64,
    /// Vehicle-metres travelled on the road.
    pub distance_m: f64,
    /// Vehicle-seconds lost against the free-flow speed.
    pub delay_s: f64,
}

impl TimeSpent {
    /// One vehicle moving `dx` [m] over `dt` [s] with free-flow speed `v_free` [m/s].
    pub fn add_move(&mut self, dx: f64, dt: f64, v_free: f64) {
        self.road_s += dt;
        self.distance_m += dx;
        self.delay_s += (dt - dx / v_free).max(0.0);
    }

    /// `queued` vehicles waiting at the origins over `dt` [s].
    pub fn add_queue(&mut self, queued: u64, dt: f64) {
        let s = queued as f64 * dt;
        self.queue_s += s;
        self.delay_s += s;
    }

    /// Vehicle-seconds on the road and in the queues.
    pub fn total_s(&self) -> f64 {
        self.road_s + self.queue_s
    }

    /// The totals in report units.
    pub fn summary(&self) -> TimeSpentSummary {
        TimeSpentSummary {
            total_time_spent_veh_h: self.total_s() / 3600.0,
            queue_time_spent_veh_h: self.queue_s / 3600.0,
            distance_travelled_veh_km: self.distance_m / 1000.0,
            total_delay_veh_h: self.delay_s / 3600.0,
        }
    }
}

/// [`TimeSpent`] in report units, written as top-level keys of `metrics.json`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct TimeSpentSummary {
    /// Vehicle-hours on the road and in the origin queues over the measured period.
    pub total_time_spent_veh_h: f64,
    /// Of those, in the origin queues.
    pub queue_time_spent_veh_h: f64,
    /// Vehicle-kilometres on the road over the measured period.
    pub distance_travelled_veh_km: f64,
    /// Vehicle-hours lost against the free-flow speed, queues included.
    pub total_delay_veh_h: f64,
}
