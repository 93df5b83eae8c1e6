//! # weave-env: the upper level as a reinforcement-learning environment
//!
//! [`UpperEnv`] runs a [`weave_sim::Simulation`] whose CAVs drive with the lower-level MPC under a
//! [`weave_control::BiLevelController`] and exposes the upper level's decision problem (the
//! paper's section III) on plain vectors, for `weave-rl` (PPO in Rust) and the Python package:
//!
//! - `reset(seed, penetration)`: a new run of the scenario with that seed and CAV share, driven
//!   through its warm-up with the conventional weights; returns the first observation.
//! - `step(action)`: the weights of `action` (5 per cell, [`weave_control::CellWeights`]) for one
//!   upper-level period (default 1 s: 5 simulation steps of 0.2 s), then the next observation, the
//!   reward with its named terms ([`RewardTerms`]) and whether the episode is over (the end of
//!   the scenario's measured duration).
//!
//! | module | holds |
//! |---|---|
//! | [`config`] | [`EnvConfig`]: cells, upper-level clock, reward weights, the MPC settings |
//! | [`reward`] | the reward terms and their weighted sum |
//! | [`spaces`] | observation and action spaces as plain data |
//! | [`env`] | [`UpperEnv`] |
//!
//! The observation is built by `weave_control::upper::observation` (the bi-level controller builds
//! the same one at evaluation); its layout and scales are documented there. The HV predictor of
//! the MPC is passed in as a factory: a required choice, never a silent default.

pub mod config;
pub mod env;
pub mod reward;
pub mod spaces;

pub use config::{EnvConfig, EnvError, FlowCount, LowerKind, RewardConfig};
pub use env::{PredictorFactory, StepOutcome, UpperEnv};
pub use reward::{RewardTerms, RewardWindow};
pub use spaces::BoxSpace;
