//! The upper level of the bi-level controller (the paper's section III): per-cell MPC weights set
//! by a policy that watches the cell states of the weaving zone.
//!
//! - [`observation`]: the observation (cell states over the past D upper-level steps, normalised)
//!   and the upper level's clock settings ([`UpperConfig`]).
//! - [`weights`]: the action -> per-cell MPC weights mapping ([`CellWeights`]), one for training
//!   and evaluation.
//! - [`policy`]: the burn-free [`WeightPolicy`] trait (a trained PPO actor implements it in
//!   `weave-rl`) and [`FixedWeights`] (the conventional weights).
//! - [`cell_table`]: the per-cell table both mappings fill ([`CellTable`]).
//! - [`hlc_params`]: the action -> per-cell HLC parameters mapping of HLC-G ([`CellHlcParams`]).
//! - [`traffic`]: the extended action's three traffic levers per cell (courtesy, target speed,
//!   time gap: [`CellTraffic`]) beside the weights, behind [`UpperConfig::action`].
//! - [`bilevel`]: [`BiLevelController`], a lower level (the MPC, or HLC for HLC-G) with the upper
//!   level on top.
//!
//! The observation lives here rather than in `weave-env` because the bi-level controller builds it
//! at evaluation as the env does in training; `weave-env` adds the reward, the spaces and
//! `reset`/`step`.

pub mod action;
pub mod bilevel;
pub mod cell_table;
pub mod hlc_params;
pub mod observation;
pub mod policy;
pub mod traffic;
pub mod weights;

pub use action::ACTION_BOUND;
pub use bilevel::{BiLevelController, LowerLevel};
pub use cell_table::{CellTable, CellValues};
pub use hlc_params::{CellHlcParams, HLC_PARAMS_PER_CELL, HLC_PARAM_DECADES, HLC_PARAM_NAMES};
pub use observation::{CellHistory, UpperConfig, UpperConfigError, CELL_FEATURES, JAM_SPACING_M};
pub use policy::{FixedWeights, WeightPolicy};
pub use traffic::{
    ActionKind, CellTraffic, TrafficLevers, EXTENDED_NAMES, EXTENDED_PER_CELL, TRAFFIC_LEVERS_PER_CELL,
    TRAFFIC_LEVER_NAMES,
};
pub use weights::{check_action, ActionError, CellWeights, WEIGHTS_PER_CELL, WEIGHT_NAMES, WEIGHT_RANGE_DECADES};
