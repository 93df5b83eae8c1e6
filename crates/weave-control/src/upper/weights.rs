//! Per-cell MPC weights: the upper level's action mapped to positive weights.
//!
//! The action holds 5 numbers per weaving-zone cell, in the order of [`WEIGHT_NAMES`]. Component
//! j of cell n becomes the weight
//!
//!   alpha_{n,j} = alpha_j^conv * 10^clip(a_{n,j}, -1, 1)
//!
//! | symbol | meaning |
//! |---|---|
//! | a_{n,j} | action component (any real number; a Gaussian policy's sample) |
//! | alpha_j^conv | the conventional weight (the MPC settings' `[weights]`, by default the paper's 0.05, 0.25, 0.5, 0.5, 0.05) |
//! | alpha_{n,j} | the weight every CAV in cell n uses |
//!
//! so every weight stays positive and within a factor of ten of the conventional one, and the
//! action 0 is the MPC benchmark. The same mapping serves training and evaluation. A CAV whose
//! centre of gravity is outside the weaving zone (upstream, where it prepares its changes, or
//! downstream) is in no cell and uses the conventional weights.

use weave_mpc::formulation::MpcWeights;
use weave_sim::Road;

/// Action components per cell.
pub const WEIGHTS_PER_CELL: usize = 5;

/// Names of the components, in action order.
pub const WEIGHT_NAMES: [&str; WEIGHTS_PER_CELL] = ["effort", "exit_x", "exit_y", "vel", "acc"];

/// Largest factor (in decades) by which a cell's weight may differ from the conventional one.
pub const WEIGHT_RANGE_DECADES: f64 = 1.0;

/// A bad action: wrong length or a component that is not a number.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ActionError {
    #[error("action: {got} numbers, expected {expected} ({per_cell} per cell for {cells} cells)")]
    Length { got: usize, expected: usize, cells: usize, per_cell: usize },
    #[error("action[{index}] (cell {cell}, {name}): {value} is not a finite number")]
    NotFinite { index: usize, cell: usize, name: &'static str, value: f32 },
}

/// Check that `action` holds `names.len()` finite numbers per cell for `cells` cells.
pub fn check_action(action: &[f32], cells: usize, names: &[&'static str]) -> Result<(), ActionError> {
    let per_cell = names.len();
    let expected = cells * per_cell;
    if action.len() != expected {
        return Err(ActionError::Length { got: action.len(), expected, cells, per_cell });
    }
    if let Some((index, &value)) = action.iter().enumerate().find(|(_, a)| !a.is_finite()) {
        return Err(ActionError::NotFinite { index, cell: index / per_cell, name: names[index % per_cell], value });
    }
    Ok(())
}

/// The MPC weights of every weaving-zone cell, indexed as [`Road::cell_of`].
#[derive(Clone, Debug, PartialEq)]
pub struct CellWeights {
    cells: Vec<MpcWeights>,
}

fn components(w: &MpcWeights) -> [f64; WEIGHTS_PER_CELL] {
    [w.effort, w.exit_x, w.exit_y, w.vel, w.acc]
}

impl CellWeights {
    /// `base` in every one of `cells` cells.
    pub fn uniform(cells: usize, base: MpcWeights) -> Self {
        Self { cells: vec![base; cells] }
    }

    /// The weights of `action` (5 per cell) around `base` (module docs).
    pub fn from_action(action: &[f32], cells: usize, base: MpcWeights) -> Result<Self, ActionError> {
        check_action(action, cells, &WEIGHT_NAMES)?;
        let b = components(&base);
        let scale =
            |a: f32, j: usize| b[j] * 10f64.powf(f64::from(a).clamp(-WEIGHT_RANGE_DECADES, WEIGHT_RANGE_DECADES));
        let cells = action
            .chunks_exact(WEIGHTS_PER_CELL)
            .map(|a| MpcWeights {
                effort: scale(a[0], 0),
                exit_x: scale(a[1], 1),
                exit_y: scale(a[2], 2),
                vel: scale(a[3], 3),
                acc: scale(a[4], 4),
            })
            .collect();
        Ok(Self { cells })
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Weights of cell `cell`.
    pub fn cell(&self, cell: usize) -> MpcWeights {
        self.cells[cell]
    }

    /// Weights of a CAV on `lane` at `x` [m]: its cell's, or None outside the weaving zone.
    pub fn at(&self, road: &Road, lane: u8, x: f64) -> Option<MpcWeights> {
        road.cell_of(lane, x).and_then(|c| self.cells.get(c).copied())
    }

    /// Component-wise mean over the cells, in [`WEIGHT_NAMES`] order.
    pub fn mean(&self) -> [f64; WEIGHTS_PER_CELL] {
        let mut m = [0.0; WEIGHTS_PER_CELL];
        for w in &self.cells {
            for (s, c) in m.iter_mut().zip(components(w)) {
                *s += c;
            }
        }
        m.map(|s| s / self.cells.len().max(1) as f64)
    }

    /// All weights, cell after cell, in [`WEIGHT_NAMES`] order (for recording and the viewer).
    pub fn flat(&self) -> Vec<f64> {
        self.cells.iter().flat_map(components).collect()
    }
}
