//! Saving and loading nets (burnpack bytes, written atomically), the policy card, and the
//! trained policy as a [`weave_control::WeightPolicy`].

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::prelude::*;
use burn::store::ModuleRecord;
use burn::tensor::Bytes;
use serde::{Deserialize, Serialize};

use crate::agent::{to_vec, Agent, ObsLayout};
use crate::config::{NetConfig, Scope, TrainConfig};
use crate::error::RlError;
use crate::nets::Actor;

/// The actor's weights in a policy folder.
pub const POLICY: &str = "policy.bpk";
/// The card of a policy folder.
pub const CARD: &str = "card.json";

/// The card format this build writes: 2 since the nets name their conv activation (cards without
/// a version are 1 and hold ReLU conv layers), 3 since they name their layer norms (cards of
/// version 2 and before have none).
pub const CARD_VERSION: u32 = 3;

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
    pub validation: Option<crate::validation::ValidationRow>,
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

/// The weights of a module as burnpack bytes.
pub fn module_bytes<M: Module>(m: &M, path: &Path) -> Result<Vec<u8>, RlError> {
    let bytes = m
        .clone()
        .into_record()
        .into_bytes()
        .map_err(|e| RlError::Format { path: path.into(), why: format!("{e:?}") })?;
    Ok(bytes.to_vec())
}

/// `m` with the weights of `bytes` (from `path`, for errors).
pub fn load_module<M: Module>(m: M, bytes: Vec<u8>, path: &Path) -> Result<M, RlError> {
    let fmt = |why: String| RlError::Format { path: path.into(), why };
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes)).map_err(|e| fmt(format!("{e:?}")))?;
    m.try_load_record(record).map_err(|e| fmt(format!("{e:?}")))
}

/// Read a file.
pub fn read(path: &Path) -> Result<Vec<u8>, RlError> {
    std::fs::read(path).map_err(io(path))
}

/// The actor of `agent` (inference copy) as a policy folder's weights.
pub fn actor_bytes(actor: &Actor, path: &Path) -> Result<Vec<u8>, RlError> {
    module_bytes(&actor.valid(), path)
}

/// A trained policy: the actor's mean action (deterministic), loaded from a folder.
pub struct PpoPolicy {
    card: PolicyCard,
    agent: Agent,
    device: Device,
}

impl PpoPolicy {
    /// Load `dir` (card.json + policy.bpk), checking the weights against the card's sha256.
    pub fn load(dir: &Path) -> Result<Self, RlError> {
        let cp = dir.join(CARD);
        let mut card: PolicyCard = serde_json::from_slice(&read(&cp)?)
            .map_err(|e| RlError::Format { path: cp.clone(), why: e.to_string() })?;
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
        let wp: PathBuf = dir.join(POLICY);
        let bytes = read(&wp)?;
        let found = sha256_hex(&bytes);
        if found != card.sha256 {
            return Err(RlError::Checksum { path: wp, expected: card.sha256.clone(), found });
        }
        let device = Device::flex();
        let mut agent = Agent::new(card.scope, card.layout, &card.nets, false, &device);
        agent.actor = load_module(agent.actor, bytes, &wp)?;
        Ok(Self { card, agent, device })
    }

    pub fn card(&self) -> &PolicyCard {
        &self.card
    }

    /// Mean actions of a batch of observations.
    pub fn mean_actions(&self, obs: &[&[f32]]) -> Vec<f32> {
        to_vec(self.agent.means(&self.agent.actor, obs, &self.device))
    }
}

impl weave_control::WeightPolicy for PpoPolicy {
    fn name(&self) -> &str {
        &self.card.controller
    }

    fn act(&mut self, observation: &[f32]) -> Vec<f32> {
        if observation.len() != self.card.layout.obs_len() {
            // A scenario with another cell count: no action (the controller keeps its weights).
            return Vec::new();
        }
        self.mean_actions(&[observation])
    }
}
