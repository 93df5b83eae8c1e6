//! The extended action's traffic levers: beside the paper's five MPC weights, three numbers per
//! weaving-zone cell that act on the traffic directly (`UpperConfig::action = "extended"`).
//!
//! | component | action a (clipped to [-1, 1]) becomes | at a = 0 | what a CAV in the cell does |
//! |---|---|---|---|
//! | `courtesy` | c = 1 + a, in [0, 2] | 1 | opens gaps for signalling human drivers with courtesy scale c (`MpcController::set_cell_courtesy`): with the default `courtesy = all` it helps none at c = 0 (a = -1) and every one above; with `out-of-room` c scales the room d_c + T_c v within which it helps |
//! | `speed` | m_v = 10^(0.15 a), in [0.71, 1.41] | 1 | aims at m_v times its target speed (a variable speed limit for CAVs); its speed bound stays the road's limit, so m_v > 1 only pulls harder toward the limit |
//! | `time_gap` | m_tau = 10^(0.3 a), in [0.5, 2] | 1 | keeps m_tau times the MPC's time gaps to its leader and follower |
//!
//! So the extended action 0 is the MPC with the conventional weights, bit for bit (the factors
//! are exactly 1). A CAV outside the weaving zone uses 1 for all three. The ranges are narrow
//! where the lever is strong: a speed target 30 % lower already holds a lane at two thirds of
//! the limit, and a doubled time gap halves the flow a lane can carry in following.

use serde::{Deserialize, Serialize};

use super::action::{check_action, ActionError, ACTION_BOUND};
use super::weights::{WEIGHTS_PER_CELL, WEIGHT_NAMES};

/// What the upper level's action sets per cell (`UpperConfig::action`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActionKind {
    /// The paper's: the five MPC weights (or HLC's three parameters).
    #[default]
    Paper,
    /// The five weights and the three traffic levers (module docs); the MPC lower level only.
    Extended,
}

impl ActionKind {
    pub fn is_paper(&self) -> bool {
        *self == ActionKind::Paper
    }
}

/// Traffic levers per cell.
pub const TRAFFIC_LEVERS_PER_CELL: usize = 3;

/// Names of the levers, in action order (after the five weights).
pub const TRAFFIC_LEVER_NAMES: [&str; TRAFFIC_LEVERS_PER_CELL] = ["courtesy", "speed", "time_gap"];

/// Components per cell of the extended action: the weights, then the levers.
pub const EXTENDED_PER_CELL: usize = WEIGHTS_PER_CELL + TRAFFIC_LEVERS_PER_CELL;

/// Names of the extended action's components per cell.
pub const EXTENDED_NAMES: [&str; EXTENDED_PER_CELL] = [
    WEIGHT_NAMES[0],
    WEIGHT_NAMES[1],
    WEIGHT_NAMES[2],
    WEIGHT_NAMES[3],
    WEIGHT_NAMES[4],
    "courtesy",
    "speed",
    "time_gap",
];

/// Range of the speed factor in decades.
pub const SPEED_DECADES: f64 = 0.15;

/// Range of the time-gap factor in decades.
pub const TIME_GAP_DECADES: f64 = 0.3;

/// The levers in force in one cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrafficLevers {
    /// Courtesy scale c toward signalling human drivers.
    pub courtesy: f64,
    /// Factor on the target speed.
    pub speed: f64,
    /// Factor on the time gaps.
    pub time_gap: f64,
}

impl TrafficLevers {
    /// The levers of the MPC without an upper level: all 1.
    pub const NEUTRAL: TrafficLevers = TrafficLevers { courtesy: 1.0, speed: 1.0, time_gap: 1.0 };

    /// The levers of one cell's three action components (module docs).
    pub fn from_components(a: [f32; TRAFFIC_LEVERS_PER_CELL]) -> Self {
        let c = |x: f32| f64::from(x).clamp(-ACTION_BOUND, ACTION_BOUND);
        TrafficLevers {
            courtesy: 1.0 + c(a[0]),
            speed: 10f64.powf(SPEED_DECADES * c(a[1])),
            time_gap: 10f64.powf(TIME_GAP_DECADES * c(a[2])),
        }
    }

    pub fn components(&self) -> [f64; TRAFFIC_LEVERS_PER_CELL] {
        [self.courtesy, self.speed, self.time_gap]
    }
}

/// The levers of every weaving-zone cell, indexed as [`weave_sim::Road::cell_of`].
#[derive(Clone, Debug, PartialEq)]
pub struct CellTraffic {
    cells: Vec<TrafficLevers>,
}

impl CellTraffic {
    /// The levers of the last three components of each cell's `EXTENDED_PER_CELL` numbers.
    pub fn from_extended_action(action: &[f32], cells: usize) -> Result<Self, ActionError> {
        check_action(action, cells, &EXTENDED_NAMES)?;
        let cells = action
            .chunks_exact(EXTENDED_PER_CELL)
            .map(|a| TrafficLevers::from_components([a[5], a[6], a[7]]))
            .collect();
        Ok(Self { cells })
    }

    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// The levers of cell `cell` (neutral past the end).
    pub fn cell(&self, cell: usize) -> TrafficLevers {
        self.cells.get(cell).copied().unwrap_or(TrafficLevers::NEUTRAL)
    }

    /// The courtesy scale of every cell.
    pub fn courtesy(&self) -> Vec<f64> {
        self.cells.iter().map(|l| l.courtesy).collect()
    }

    /// Component-wise mean over the cells, in [`TRAFFIC_LEVER_NAMES`] order.
    pub fn mean(&self) -> [f64; TRAFFIC_LEVERS_PER_CELL] {
        super::cell_table::mean_of(self.cells.iter().map(TrafficLevers::components))
    }

    /// All values, cell after cell, in [`TRAFFIC_LEVER_NAMES`] order.
    pub fn flat(&self) -> Vec<f64> {
        self.cells.iter().flat_map(|v| v.components()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn action_0_is_neutral_and_the_ends_are_the_documented_ranges() {
        assert_eq!(TrafficLevers::from_components([0.0; 3]), TrafficLevers::NEUTRAL);
        let lo = TrafficLevers::from_components([-1.0; 3]);
        let hi = TrafficLevers::from_components([5.0; 3]);
        assert_eq!(lo.courtesy, 0.0);
        assert!((lo.speed - 0.707_946).abs() < 1e-6 && (lo.time_gap - 0.501_187).abs() < 1e-6, "{lo:?}");
        assert_eq!(hi.courtesy, 2.0);
        assert!((hi.speed - 1.412_538).abs() < 1e-6 && (hi.time_gap - 1.995_262).abs() < 1e-6, "{hi:?}");
    }

    #[test]
    fn the_table_reads_the_last_three_components_of_each_cell() {
        let mut a = vec![0.0f32; 2 * EXTENDED_PER_CELL];
        a[EXTENDED_PER_CELL + 5] = -1.0; // cell 1: no courtesy
        a[3] = 0.9; // a weight: not a lever
        let t = CellTraffic::from_extended_action(&a, 2).unwrap();
        assert_eq!(t.cell(0), TrafficLevers::NEUTRAL);
        assert_eq!(t.cell(1).courtesy, 0.0);
        assert_eq!(t.courtesy(), vec![1.0, 0.0]);
        let e = CellTraffic::from_extended_action(&a[1..], 2).unwrap_err();
        assert!(e.to_string().contains("8 per cell"), "{e}");
    }
}
