//! The policy card (what a policy folder says about its policy) and the folder's files: burn-free,
//! read by evaluation and written by training.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::{NetConfig, Scope, TrainConfig};
use crate::error::RlError;
use crate::layout::ObsLayout;

/// The actor's weights in a policy folder.
pub const POLICY: &str = "policy.bpk";
/// The card of a policy folder.
pub const CARD: &str = "card.json";

/// The card format this build writes: 2 since the nets name their conv activation (cards without
/// a version are 1 and hold ReLU conv layers), 3 since they name their layer norms (cards of
/// version 2 and before have none), 4 since they name the tiled head's context width (cards of
/// version 3 and before: the last hidden width, `actor_hidden[2]`).
pub const CARD_VERSION: u32 = 4;

fn card_v1() -> u32 {
    1
}

/// What a policy folder says about its policy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyCard {
    /// Card format ([`CARD_VERSION`]; 1 when absent).
    #[serde(default = "card_v1")]
    pub version: u32,
    /// `bilevel-g` or `bilevel-l`.
    pub controller: String,
    pub scope: Scope,
    pub layout: ObsLayout,
    pub nets: NetConfig,
    /// The training settings.
    pub training: TrainConfig,
    /// The environment settings (`weave_env::EnvConfig`).
    pub env: serde_json::Value,
    /// Scenario trained on (its name) and the HV predictor of its MPC.
    pub scenario: String,
    pub predictor: String,
    /// Command that trained it.
    pub command: String,
    /// Episodes trained.
    pub episodes: usize,
    /// Return of the last episode and mean return of the last five.
    pub final_return: f64,
    pub mean_return_last5: f64,
    /// Training wall time so far [s].
    pub wall_s: f64,
    /// sha256 of `policy.bpk`, hex.
    pub sha256: String,
    /// The validation of the shipped actor (the best of the training's validations; its
    /// `episodes` says when it was taken), None when none ran and the last actor ships.
    #[serde(default)]
    pub validation: Option<ValidationRow>,
}

/// sha256 of `bytes` as lower-case hex (weave-sim's, shared by every card).
pub use weave_sim::output::sha256_hex;

pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> RlError + '_ {
    move |e| RlError::Io { path: path.to_path_buf(), source: e }
}

/// Write `bytes` to `path` through a temporary file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RlError> {
    weave_sim::output::write_atomic(path, bytes).map_err(io(path))
}

/// Read a file.
pub fn read(path: &Path) -> Result<Vec<u8>, RlError> {
    std::fs::read(path).map_err(io(path))
}

impl PolicyCard {
    /// The card of policy folder `dir`, with the settings of the nets that cards before the
    /// current version did not name filled in as those trainings had them.
    pub fn read(dir: &Path) -> Result<Self, RlError> {
        let cp = dir.join(CARD);
        Self::from_json(&read(&cp)?, &cp)
    }

    /// The card of the JSON `bytes` (the contents of `path`, for errors), upgraded as
    /// [`PolicyCard::read`] does.
    pub fn from_json(bytes: &[u8], path: &Path) -> Result<Self, RlError> {
        let mut card: PolicyCard =
            serde_json::from_slice(bytes).map_err(|e| RlError::Format { path: path.into(), why: e.to_string() })?;
        if card.version < 2 {
            // Written before the nets had settings for their activation and initialisation: the
            // ReLU conv layers of those trainings (the initialisation does not matter here).
            card.nets.conv_activation = crate::config::Activation::Relu;
            card.nets.actor_head = crate::config::ActorHead::Dense;
        }
        if card.version < 3 {
            // Written before the hidden layers could be normalised: they were not.
            card.nets.layer_norm = false;
        }
        if card.version < 4 {
            // Written before the tiled head's context had a width of its own: it was the last
            // hidden layer's.
            card.nets.tiled_context = card.nets.actor_hidden[2];
        }
        Ok(card)
    }
}

/// One validation: the paired gain of the policy over action 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValidationRow {
    /// Episodes trained when the policy was validated.
    pub episodes: usize,
    /// Cases compared.
    pub cases: usize,
    /// Mean paired gain (policy - action 0) of the score and its 95 % interval (NaN for one case).
    pub gain: f64,
    pub low: f64,
    pub high: f64,
    /// Share of the cases where the policy scores higher.
    pub share_better: f64,
    /// Mean scores of the policy and of action 0.
    pub policy_score: f64,
    pub zero_score: f64,
    /// Wall time of the validation [s].
    pub wall_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn card(version: u32) -> PolicyCard {
        PolicyCard {
            version,
            controller: "bilevel-g".into(),
            scope: Scope::Global,
            layout: ObsLayout { lanes: 3, cells_per_lane: 20, depth: 5, per_cell: 5 },
            nets: NetConfig::default(),
            training: TrainConfig::default(),
            env: serde_json::json!({}),
            scenario: "basel-peak".into(),
            predictor: "evolve".into(),
            command: String::new(),
            episodes: 0,
            final_return: 0.0,
            mean_return_last5: 0.0,
            wall_s: 0.0,
            sha256: String::new(),
            validation: None,
        }
    }

    /// The card's JSON without the tiled head's context width, as cards before version 4 were.
    fn without_context(card: &PolicyCard) -> Vec<u8> {
        let mut v = serde_json::to_value(card).unwrap();
        v["nets"].as_object_mut().unwrap().remove("tiled_context");
        serde_json::to_vec(&v).unwrap()
    }

    #[test]
    fn a_card_before_version_4_reads_the_context_as_the_last_hidden_width() {
        let path = Path::new("card.json");
        let old = PolicyCard::from_json(&without_context(&card(3)), path).unwrap();
        assert_eq!(old.nets.tiled_context, 384);
        // A current card keeps its own width, and a missing one takes the default.
        let mut c = card(CARD_VERSION);
        c.nets.tiled_context = 16;
        let now = PolicyCard::from_json(&serde_json::to_vec(&c).unwrap(), path).unwrap();
        assert_eq!(now.nets.tiled_context, 16);
        let missing = PolicyCard::from_json(&without_context(&card(CARD_VERSION)), path).unwrap();
        assert_eq!(missing.nets.tiled_context, NetConfig::default().tiled_context);
    }
}
