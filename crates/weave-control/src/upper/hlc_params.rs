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

use weave_sim::Road;

use super::weights::{check_action, ActionError};
use crate::hlc::HlcParams;

/// Action components per cell.
pub const HLC_PARAMS_PER_CELL: usize = 3;

/// Names of the components, in action order.
pub const HLC_PARAM_NAMES: [&str; HLC_PARAMS_PER_CELL] = ["harmony_weight", "threshold", "urgency_distance_m"];

/// Range of each component around the configured value, in decades.
pub const HLC_PARAM_DECADES: [f64; HLC_PARAMS_PER_CELL] = [1.0, 1.0, 0.5];

fn components(p: &HlcParams) -> [f64; HLC_PARAMS_PER_CELL] {
    [p.harmony_weight, p.threshold, p.urgency_distance_m]
}

/// The HLC parameters of every weaving-zone cell, indexed as [`Road::cell_of`].
#[derive(Clone, Debug, PartialEq)]
pub struct CellHlcParams {
    cells: Vec<HlcParams>,
}

impl CellHlcParams {
    /// The parameters of `action` (3 per cell) around `base` (module docs).
    pub fn from_action(action: &[f32], cells: usize, base: HlcParams) -> Result<Self, ActionError> {
        check_action(action, cells, &HLC_PARAM_NAMES)?;
        let b = components(&base);
        let scale = |a: f32, j: usize| b[j] * 10f64.powf(HLC_PARAM_DECADES[j] * f64::from(a).clamp(-1.0, 1.0));
        let cells = action
            .chunks_exact(HLC_PARAMS_PER_CELL)
            .map(|a| HlcParams {
                harmony_weight: scale(a[0], 0),
                threshold: scale(a[1], 1),
                urgency_distance_m: scale(a[2], 2),
            })
            .collect();
        Ok(Self { cells })
    }

    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Parameters of cell `cell`.
    pub fn cell(&self, cell: usize) -> HlcParams {
        self.cells[cell]
    }

    /// Parameters of a CAV on `lane` at `x` [m]: its cell's, or None outside the weaving zone.
    pub fn at(&self, road: &Road, lane: u8, x: f64) -> Option<HlcParams> {
        road.cell_of(lane, x).and_then(|c| self.cells.get(c).copied())
    }

    /// Component-wise mean over the cells, in [`HLC_PARAM_NAMES`] order.
    pub fn mean(&self) -> [f64; HLC_PARAMS_PER_CELL] {
        let mut m = [0.0; HLC_PARAMS_PER_CELL];
        for p in &self.cells {
            for (s, c) in m.iter_mut().zip(components(p)) {
                *s += c;
            }
        }
        m.map(|s| s / self.cells.len().max(1) as f64)
    }

    /// All parameters, cell after cell, in [`HLC_PARAM_NAMES`] order.
    pub fn flat(&self) -> Vec<f64> {
        self.cells.iter().flat_map(components).collect()
    }
}
