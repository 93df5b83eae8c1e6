//! Per-cell HLC parameters: the upper level of HLC-G mapped to the harmonious lane-change
//! decision's parameters (after the paper's HLC-G benchmark, which lets a global learner set the
//! rule-based controller's parameters).
//!
//! The action holds 3 numbers per cell, in the order of [`HLC_PARAM_NAMES`]; component j of cell
//! n becomes
//!
//!   theta_{n,j} = theta_j^conf * 10^(r_j clip(a_{n,j}, -1, 1))
//!
//! | symbol | meaning |
//! |---|---|
//! | theta_j^conf | the configured HLC-L value (`HlcConfig::params`: harmony weight 1, threshold 0.15 m/s^2, urgency distance 400 m) |
//! | r_j | the range in decades ([`HLC_PARAM_DECADES`]: 1, 1 and 0.5: the urgency distance stays within 126-1265 m) |
//!
//! so the action 0 is HLC-L. A CAV outside the weaving zone uses the configured values.

use super::cell_table::{CellTable, CellValues};
use crate::hlc::HlcParams;

/// Action components per cell.
pub const HLC_PARAMS_PER_CELL: usize = 3;

/// Names of the components, in action order.
pub const HLC_PARAM_NAMES: [&str; HLC_PARAMS_PER_CELL] = ["harmony_weight", "threshold", "urgency_distance_m"];

/// Range of each component around the configured value, in decades.
pub const HLC_PARAM_DECADES: [f64; HLC_PARAMS_PER_CELL] = [1.0, 1.0, 0.5];

impl CellValues<HLC_PARAMS_PER_CELL> for HlcParams {
    const NAMES: [&'static str; HLC_PARAMS_PER_CELL] = HLC_PARAM_NAMES;
    const DECADES: [f64; HLC_PARAMS_PER_CELL] = HLC_PARAM_DECADES;

    fn components(&self) -> [f64; HLC_PARAMS_PER_CELL] {
        [self.harmony_weight, self.threshold, self.urgency_distance_m]
    }

    fn from_components([harmony_weight, threshold, urgency_distance_m]: [f64; HLC_PARAMS_PER_CELL]) -> Self {
        HlcParams { harmony_weight, threshold, urgency_distance_m }
    }
}

/// The HLC parameters of every weaving-zone cell, indexed as [`weave_sim::Road::cell_of`]
/// (`CellHlcParams::from_action(action, cells, configured)`: module docs).
pub type CellHlcParams = CellTable<HlcParams, HLC_PARAMS_PER_CELL>;
