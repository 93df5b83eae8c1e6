//! Settings of the upper-level environment, with their defaults, and its errors.

use serde::{Deserialize, Serialize};
use weave_control::{MpcSettings, UpperConfig};

/// Weights and scale of the reward (the paper's: 1, 1, -2 and 1,800 veh/(lane h)).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// beta_spd, weight of the normalised space-mean speed (1).
    pub speed_weight: f64,
    /// beta_flow, weight of the normalised exit flow (1).
    pub flow_weight: f64,
    /// beta_miss, weight of the misses of the step (-2).
    pub miss_weight: f64,
    /// q_max, the capacity without lane changes that normalises the exit flow [veh/(lane h)]
    /// (1,800).
    pub q_max_veh_per_lane_h: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self { speed_weight: 1.0, flow_weight: 1.0, miss_weight: -2.0, q_max_veh_per_lane_h: 1800.0 }
    }
}

/// Settings of [`crate::UpperEnv`], with their defaults.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// Cells per lane of the weaving zone (20, the paper's: 60 cells on three lanes); replaces the
    /// scenario's `road.cells_per_lane`.
    pub cells_per_lane: u16,
    /// The upper level's period and history depth D.
    pub upper: UpperConfig,
    pub reward: RewardConfig,
    /// The lower level (the `weave` variant with the conventional weights by default).
    pub mpc: MpcSettings,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            cells_per_lane: 20,
            upper: UpperConfig::default(),
            reward: RewardConfig::default(),
            mpc: MpcSettings::default(),
        }
    }
}

/// What went wrong in the environment, naming the field or the input.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    #[error("{field}: {why}")]
    Config { field: String, why: String },
    #[error(transparent)]
    Scenario(#[from] weave_sim::ScenarioError),
    #[error(transparent)]
    Action(#[from] weave_control::upper::ActionError),
    #[error("step called before reset (or after the episode ended)")]
    NotRunning,
}

impl EnvConfig {
    /// Check the settings, naming the field of the first bad one.
    pub fn validate(&self) -> Result<(), EnvError> {
        let bad = |field: &str, why: String| Err(EnvError::Config { field: field.into(), why });
        if self.cells_per_lane == 0 || self.cells_per_lane > 1000 {
            return bad("cells_per_lane", format!("{} must be in 1..=1000", self.cells_per_lane));
        }
        if let Err(e) = self.upper.validate() {
            return bad(&format!("upper.{}", e.field), e.why);
        }
        let r = &self.reward;
        for (field, v) in [
            ("reward.speed_weight", r.speed_weight),
            ("reward.flow_weight", r.flow_weight),
            ("reward.miss_weight", r.miss_weight),
        ] {
            if !v.is_finite() {
                return bad(field, format!("{v} must be a finite number"));
            }
        }
        if !(r.q_max_veh_per_lane_h.is_finite() && r.q_max_veh_per_lane_h > 0.0) {
            return bad("reward.q_max_veh_per_lane_h", format!("{} must be positive", r.q_max_veh_per_lane_h));
        }
        self.mpc.validate().map_err(|e| EnvError::Config { field: "mpc".into(), why: e.to_string() })
    }
}
