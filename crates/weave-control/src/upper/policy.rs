//! The burn-free interface of an upper-level policy, and the policy that keeps the conventional
//! weights.

/// An upper-level policy: an observation (`crate::upper::CellHistory::observation`) in, an action
/// (5 numbers per cell, mapped by [`crate::upper::CellWeights::from_action`]) out. `weave-rl`
/// implements it for a trained PPO actor; at evaluation a policy returns its mean action.
pub trait WeightPolicy: Send {
    /// Name for reports.
    fn name(&self) -> &str;

    /// The action for `observation`.
    fn act(&mut self, observation: &[f32]) -> Vec<f32>;
}

/// The action 0 in every cell: the conventional weights, i.e. the MPC benchmark driven through
/// the upper level's machinery.
#[derive(Clone, Debug)]
pub struct FixedWeights {
    name: String,
    action: Vec<f32>,
}

impl FixedWeights {
    /// The conventional weights for `cells` cells.
    pub fn conventional(cells: usize) -> Self {
        Self { name: "conventional".into(), action: vec![0.0; cells * super::WEIGHTS_PER_CELL] }
    }

    /// The same components `per_cell` in each of `cells` cells (a constant action such as the
    /// tuned MPC's), reported as `name`.
    pub fn tiled(name: &str, cells: usize, per_cell: &[f32]) -> Self {
        Self { name: name.into(), action: per_cell.iter().copied().cycle().take(cells * per_cell.len()).collect() }
    }
}

impl WeightPolicy for FixedWeights {
    fn name(&self) -> &str {
        &self.name
    }

    fn act(&mut self, _observation: &[f32]) -> Vec<f32> {
        self.action.clone()
    }
}
