//! Observation and action spaces as plain data (a Gymnasium `Box` on the Python side).

use serde::Serialize;

/// A box of `shape` with the same bounds on every element.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoxSpace {
    pub low: f32,
    pub high: f32,
    pub shape: Vec<usize>,
}

impl BoxSpace {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether every element of `x` lies in the box and `x` has its size.
    pub fn contains(&self, x: &[f32]) -> bool {
        x.len() == self.len() && x.iter().all(|v| (self.low..=self.high).contains(v))
    }
}
