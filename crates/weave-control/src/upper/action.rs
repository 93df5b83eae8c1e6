//! A malformed action: the check every per-cell table runs before it reads an action, and its
//! error naming the index, the cell and the component, and the bound every component acts within.

/// Every action component acts clipped to [-ACTION_BOUND, ACTION_BOUND] (a weight's 10^(+-1),
/// a lever's full range): a value beyond it acts as the bound.
pub const ACTION_BOUND: f64 = 1.0;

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
