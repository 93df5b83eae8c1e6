//! A value per weaving-zone cell, set by the upper level's action: the table shared by the MPC
//! weights of the bi-level controllers ([`super::CellWeights`]) and the HLC parameters of HLC-G
//! ([`super::CellHlcParams`]).
//!
//! Component j of cell n is the configured value times a power of ten,
//!
//!   theta_{n,j} = theta_j^base * 10^(r_j clip(a_{n,j}, -1, 1))
//!
//! with r_j the component's range in decades, so every value stays positive and the action 0 is
//! the configured controller.

use weave_sim::Road;

use super::action::{check_action, ActionError, ACTION_BOUND};

/// A set of N positive numbers that an action can scale, component by component.
pub trait CellValues<const N: usize>: Copy {
    /// Names of the components, in action order.
    const NAMES: [&'static str; N];
    /// Range of each component around the base value, in decades.
    const DECADES: [f64; N];
    fn components(&self) -> [f64; N];
    fn from_components(c: [f64; N]) -> Self;
}

/// The values of every weaving-zone cell, indexed as [`Road::cell_of`].
#[derive(Clone, Debug, PartialEq)]
pub struct CellTable<T, const N: usize> {
    cells: Vec<T>,
}

impl<T: CellValues<N>, const N: usize> CellTable<T, N> {
    /// `base` in every one of `cells` cells.
    pub fn uniform(cells: usize, base: T) -> Self {
        Self { cells: vec![base; cells] }
    }

    /// The values of `action` (N per cell) around `base` (module docs).
    pub fn from_action(action: &[f32], cells: usize, base: T) -> Result<Self, ActionError> {
        check_action(action, cells, &T::NAMES)?;
        let b = base.components();
        let cells = action
            .chunks_exact(N)
            .map(|a| {
                T::from_components(std::array::from_fn(|j| {
                    b[j] * 10f64.powf(T::DECADES[j] * f64::from(a[j]).clamp(-ACTION_BOUND, ACTION_BOUND))
                }))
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

    /// Values of cell `cell`.
    pub fn cell(&self, cell: usize) -> T {
        self.cells[cell]
    }

    /// Values of a CAV on `lane` at `x` [m]: its cell's, or None outside the weaving zone.
    pub fn at(&self, road: &Road, lane: u8, x: f64) -> Option<T> {
        road.cell_of(lane, x).and_then(|c| self.cells.get(c).copied())
    }

    /// Component-wise mean over the cells, in [`CellValues::NAMES`] order.
    pub fn mean(&self) -> [f64; N] {
        mean_of(self.cells.iter().map(|v| v.components()))
    }

    /// All values, cell after cell, in [`CellValues::NAMES`] order (for recording and the viewer).
    pub fn flat(&self) -> Vec<f64> {
        self.cells.iter().flat_map(|v| v.components()).collect()
    }
}

/// The component-wise mean of `rows` (0 for none), summed in order.
pub(crate) fn mean_of<const N: usize>(rows: impl ExactSizeIterator<Item = [f64; N]>) -> [f64; N] {
    let n = rows.len().max(1) as f64;
    let mut m = [0.0; N];
    for row in rows {
        for (s, c) in m.iter_mut().zip(row) {
            *s += c;
        }
    }
    m.map(|s| s / n)
}
