//! The controller interface: a read-only view of the world in, (a_x, delta_f) per CAV out.
//!
//! The simulator owns the physics: it clamps the commands to the fleet limits and integrates the
//! nonlinear bicycle model. A controller sees the state at the start of the step (every vehicle
//! decides on the same snapshot) and may keep its own memory between steps (plans, predictions).

use crate::index::LaneIndex;
use crate::road::Road;
use crate::spec::{DriverSpec, FleetSpec};
use crate::vehicle::Vehicle;

/// One vehicle's control for the next step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Command {
    /// Longitudinal acceleration a_x [m/s^2].
    pub accel: f64,
    /// Front-wheel steering angle delta_f [rad].
    pub steer: f64,
    /// Lane change under way, shown to others as the turn signal (None: lane keeping).
    pub target_lane: Option<u8>,
    /// Lane the vehicle asks to move into without having started (a turn signal before the
    /// change); ignored while `target_lane` is set.
    pub request_lane: Option<u8>,
}

/// Read-only snapshot handed to controllers.
#[derive(Clone, Copy)]
pub struct WorldView<'a> {
    pub road: &'a Road,
    pub vehicles: &'a [Vehicle],
    pub index: &'a LaneIndex,
    pub fleet: &'a FleetSpec,
    pub drivers: &'a DriverSpec,
    /// Simulation time at the start of the step [s] (negative during the warm-up).
    pub time: f64,
    /// Step length [s].
    pub dt: f64,
    /// Step counter since the start of the run.
    pub step: u64,
    /// Steps between a driver's lane-change decisions.
    pub decision_every: u64,
}

impl<'a> WorldView<'a> {
    /// Per-cell state of the weaving zone ([`crate::detectors::cell_states`]).
    pub fn cell_states(&self) -> Vec<crate::detectors::CellState> {
        crate::detectors::cell_states(self.road, self.vehicles)
    }

    /// Slot of the nearest vehicle ahead of vehicle `slot` on `lane`.
    pub fn leader(&self, slot: usize, lane: u8) -> Option<usize> {
        self.index.leader_of(self.vehicles, slot, lane)
    }

    /// Slot of the nearest vehicle behind vehicle `slot` on `lane`.
    pub fn follower(&self, slot: usize, lane: u8) -> Option<usize> {
        self.index.follower_of(self.vehicles, slot, lane)
    }

    /// Whether the driver of `slot` takes a lane-change decision at this step (every
    /// `decision_interval_s`, staggered by vehicle id).
    pub fn decides_lane_now(&self, slot: usize) -> bool {
        let every = self.decision_every;
        (self.step + u64::from(self.vehicles[slot].id)).is_multiple_of(every)
    }

    /// Steering angle [rad] of the lateral controller that brings vehicle `slot` to the centre of
    /// `lane`, with the driver population's gains and the fleet's steering limit.
    pub fn steer_to_lane(&self, slot: usize, lane: u8) -> f64 {
        let v = &self.vehicles[slot];
        crate::lateral::steer_to(
            &self.drivers.lateral,
            &v.dims.bicycle,
            v.state.y,
            v.state.heading,
            v.state.speed,
            self.road.lane_centre(lane),
            self.fleet.max_steer_rad,
        )
    }

    /// (gap [m], leader speed [m/s]) from `follower` to `leader`.
    pub fn gap(&self, follower: usize, leader: usize) -> (f64, f64) {
        let f = &self.vehicles[follower];
        let l = &self.vehicles[leader];
        (f.gap_to(l), l.state.speed)
    }
}

/// A controller of all CAVs of a run.
/// `Send` so that a simulation with its controller can move to another thread (an environment
/// inside a vectorised or Python runner).
pub trait Controller: Send {
    /// Name written into the metrics.
    fn name(&self) -> &str;

    /// Write into `out[k]` the command of the CAV in slot `cavs[k]` of `view.vehicles`.
    fn control(&mut self, view: &WorldView<'_>, cavs: &[usize], out: &mut [Command]);

    /// Controller-specific counters for `metrics.json` (name, value), e.g. solver statistics.
    /// They must depend on the seed and the scenario only, never on the clock.
    fn stats(&self) -> Vec<(String, f64)> {
        Vec::new()
    }

    /// Controller-specific wall-clock measures for `timings.json` (name, value), e.g. solve times.
    fn timings(&self) -> Vec<(String, f64)> {
        Vec::new()
    }

    /// Values the controller holds per weaving-zone cell (the upper level's MPC weights), for
    /// recording and the replay viewer; `None` for controllers without an upper level.
    fn cell_values(&self) -> Option<CellValues> {
        None
    }
}

/// Per-cell values of a controller at one instant: `values[c * names.len() + j]` is component
/// `j` (named `names[j]`) of cell `c`, with cells indexed as [`Road::cell_of`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CellValues {
    pub names: Vec<String>,
    pub values: Vec<f64>,
}
