//! HLC: harmonious lane changing, the rule-based benchmark of the paper's comparison (Yan, Liang,
//! Yang, arXiv 2403.16225, section V, after Wang, Hu, Li and Li, "Harmonious lane changing via
//! deep reinforcement learning", IEEE T-ITS 23(5), 2022).
//!
//! A CAV under HLC follows its leaders by IDM (desired speed: the speed limit, lowered with
//! urgency as the human drivers' is), seeks a gap, signals and yields as the human drivers do
//! (`weave_sim::driver::drive`), and weighs each lane change by its own gain plus a harmony
//! weight times the predicted change of the mean speed of the traffic around it:
//!
//! - [`harmony`]: Delta v_bar by an IDM rollout of the local traffic with and without the change;
//! - [`decision`]: the incentive and MOBIL's safety criterion, urgency for mandatory changes;
//! - [`coordination`]: CAVs within range do not start conflicting changes at the same step;
//! - [`config`]: the settings and their defaults;
//! - [`controller`]: [`HlcController`], the `hlc-l` benchmark (fixed parameters).
//!
//! Wang et al. learn the harmonious policy by deep RL; the paper uses HLC as a benchmark without
//! giving its rules, so the rule-based form here is ours (docs/hlc.md): with harmony weight 0 and
//! no coordination it is MOBIL. HLC-G, whose upper level sets [`HlcParams`] per cell, needs the
//! upper-level PPO.

pub mod config;
pub mod controller;
pub mod coordination;
pub mod decision;
pub mod harmony;

pub use config::{CavIdmSpec, HlcConfig, HlcParams};
pub use controller::HlcController;
