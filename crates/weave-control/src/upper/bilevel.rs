//! The bi-level controller: an upper level that sets the MPC weights cell by cell every period,
//! over the lower-level MPC of every CAV.
//!
//! Clock: the upper level starts at the end of the warm-up (t = 0; before it every CAV uses the
//! conventional weights) and acts at the first step with t >= 0 and then every
//! `UpperConfig::period_s`. At each of these instants it adds the current cell states to its
//! history ([`CellHistory`]), forms the observation and maps the action to [`CellWeights`], which
//! hold until the next instant. The action comes either from a [`WeightPolicy`] (evaluation,
//! `weave simulate --controller bilevel-g`) or from outside through
//! [`BiLevelController::observe`] and [`BiLevelController::set_action`] (the training env of
//! `weave-env`): both see the same frames at the same instants.

use weave_mpc::formulation::MpcWeights;
use weave_sim::{CellValues, Command, Controller, WorldView};

use super::observation::{CellHistory, UpperConfig, UpperConfigError};
use super::policy::WeightPolicy;
use super::weights::{ActionError, CellWeights, WEIGHTS_PER_CELL, WEIGHT_NAMES};
use crate::mpc::MpcController;

/// The MPC under an upper level.
pub struct BiLevelController {
    name: String,
    mpc: MpcController,
    config: UpperConfig,
    policy: Option<Box<dyn WeightPolicy>>,
    history: Option<CellHistory>,
    weights: Option<CellWeights>,
    /// Step of the next upper-level instant (None: not started).
    next_instant: Option<u64>,
    upper_steps: u64,
    weight_sums: [f64; WEIGHTS_PER_CELL],
}

impl BiLevelController {
    /// The bi-level controller `name` over `mpc`; with `policy` it acts by itself, without one
    /// it waits for [`Self::set_action`].
    pub fn new(
        name: impl Into<String>,
        mpc: MpcController,
        config: UpperConfig,
        policy: Option<Box<dyn WeightPolicy>>,
    ) -> Result<Self, UpperConfigError> {
        config.validate()?;
        Ok(Self {
            name: name.into(),
            mpc,
            config,
            policy,
            history: None,
            weights: None,
            next_instant: None,
            upper_steps: 0,
            weight_sums: [0.0; WEIGHTS_PER_CELL],
        })
    }

    /// The lower level.
    pub fn mpc(&self) -> &MpcController {
        &self.mpc
    }

    /// The weights in force (None before the first action).
    pub fn weights(&self) -> Option<&CellWeights> {
        self.weights.as_ref()
    }

    /// Upper-level steps taken (actions applied).
    pub fn upper_steps(&self) -> u64 {
        self.upper_steps
    }

    /// Whether the step of `view` is an upper-level instant (and, if so, book the next one).
    fn instant(&mut self, view: &WorldView<'_>) -> Result<bool, UpperConfigError> {
        if view.time < -1e-9 {
            return Ok(false);
        }
        let every = self.config.steps_per_period(view.dt)?;
        match self.next_instant {
            Some(k) if view.step < k => Ok(false),
            _ => {
                self.next_instant = Some(view.step + every);
                Ok(true)
            }
        }
    }

    /// Add the cell states of `view` to the history and return the observation
    /// ([`CellHistory::observation`]) with the fleet's penetration rate.
    pub fn observe(&mut self, view: &WorldView<'_>) -> Vec<f32> {
        let depth = self.config.history;
        let h = self.history.get_or_insert_with(|| CellHistory::new(view.road, depth));
        h.push(&view.cell_states());
        h.observation(view.fleet.penetration)
    }

    /// Apply `action` (5 per cell) until the next upper-level instant.
    pub fn set_action(&mut self, action: &[f32], cells: usize) -> Result<(), ActionError> {
        let w = CellWeights::from_action(action, cells, self.base_weights())?;
        for (s, m) in self.weight_sums.iter_mut().zip(w.mean()) {
            *s += m;
        }
        self.upper_steps += 1;
        self.mpc.set_cell_weights(Some(w.clone()));
        self.weights = Some(w);
        Ok(())
    }

    fn base_weights(&self) -> MpcWeights {
        self.mpc.settings().weights
    }
}

impl Controller for BiLevelController {
    fn name(&self) -> &str {
        &self.name
    }

    fn control(&mut self, view: &WorldView<'_>, cavs: &[usize], out: &mut [Command]) {
        if self.policy.is_some() {
            // A period that does not divide the step was rejected when the run was set up
            // (`steps_per_period` in `weave_experiments::setup`); here it only stops the clock.
            if self.instant(view).unwrap_or(false) {
                let obs = self.observe(view);
                let action = self.policy.as_mut().map(|p| p.act(&obs)).unwrap_or_default();
                let cells = view.road.cell_count();
                // A policy that returns a malformed action keeps the weights in force.
                let _ = self.set_action(&action, cells);
            }
        }
        self.mpc.control(view, cavs, out);
    }

    fn stats(&self) -> Vec<(String, f64)> {
        let mut s = Controller::stats(&self.mpc);
        s.push(("upper_steps".into(), self.upper_steps as f64));
        let n = self.upper_steps.max(1) as f64;
        for (name, sum) in WEIGHT_NAMES.iter().zip(self.weight_sums) {
            s.push((format!("upper_mean_weight_{name}"), if self.upper_steps > 0 { sum / n } else { f64::NAN }));
        }
        s
    }

    fn timings(&self) -> Vec<(String, f64)> {
        Controller::timings(&self.mpc)
    }

    fn cell_values(&self) -> Option<CellValues> {
        let w = self.weights.as_ref()?;
        Some(CellValues { names: WEIGHT_NAMES.iter().map(|s| s.to_string()).collect(), values: w.flat() })
    }
}
