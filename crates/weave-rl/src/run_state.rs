//! What a training run keeps about itself: the rows of `train_log.csv`, the running
//! statistics of the returns, the state a run resumes from (`checkpoint/state.json`), what the
//! caller knows about the run for its card, and the outcome.

use serde::{Deserialize, Serialize};

use crate::card::PolicyCard;
use crate::config::TrainConfig;
use crate::layout::ObsLayout;
use crate::validation::ValidationRow;
use crate::value_norm::ValueNorm;

/// One row of `train_log.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeLog {
    pub episode: usize,
    pub sim_seed: u64,
    pub penetration: f64,
    pub steps: usize,
    /// Undiscounted return and the sums of its terms over the episode.
    pub episode_return: f64,
    pub speed_term: f64,
    pub flow_term: f64,
    pub miss_term: f64,
    pub actor_loss: f64,
    pub critic_loss: f64,
    pub entropy: f64,
    pub approx_kl: f64,
    pub clip_fraction: f64,
    /// Wall time of the episode (rollout and update) [s].
    pub wall_s: f64,
    /// 1 - Var(R - V) / Var(R) of the critic's values before the update on the rollout.
    #[serde(default)]
    pub explained_variance: f64,
    /// Actor learning rate of the update.
    #[serde(default)]
    pub learning_rate: f64,
    /// Epochs the update ran (fewer than `update_epochs` after a KL stop).
    #[serde(default)]
    pub epochs: usize,
    /// Mean global gradient norms before clipping.
    #[serde(default)]
    pub actor_grad_norm: f64,
    #[serde(default)]
    pub critic_grad_norm: f64,
    /// Share of the actor's second-conv units active on the rollout's observations.
    #[serde(default)]
    pub active_units: f64,
    /// Time split of the episode [s]: environment steps, of which HV prediction, policy forward
    /// passes and sampling, the update.
    #[serde(default)]
    pub env_s: f64,
    #[serde(default)]
    pub predictor_s: f64,
    #[serde(default)]
    pub policy_s: f64,
    #[serde(default)]
    pub update_s: f64,
    /// The update this episode's rollout went into (episodes of one update share its losses,
    /// KL, clip fraction and the other update columns).
    #[serde(default)]
    pub update: usize,
    /// Share of the update's advantages that the action-dependent baseline explained before the
    /// update (empty without one).
    #[serde(default)]
    pub baseline_ev: Option<f64>,
}

/// Running mean and variance (Welford) of the discounted return, for reward normalisation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunningStat {
    pub count: f64,
    pub mean: f64,
    pub m2: f64,
}

impl RunningStat {
    pub fn push(&mut self, x: f64) {
        self.count += 1.0;
        let d = x - self.mean;
        self.mean += d / self.count;
        self.m2 += d * (x - self.mean);
    }

    /// The standard deviation (1 before two values).
    pub fn std(&self) -> f64 {
        if self.count < 2.0 {
            1.0
        } else {
            (self.m2 / self.count).sqrt().max(1e-8)
        }
    }
}

/// Where a run stands (checkpoint/state.json).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    pub config: TrainConfig,
    pub layout: ObsLayout,
    pub episodes_done: usize,
    pub log: Vec<EpisodeLog>,
    /// The discounted return's running statistics (reward normalisation).
    #[serde(default)]
    pub return_stat: RunningStat,
    /// The validations so far, and action 0's scores on the validation cases.
    #[serde(default)]
    pub validation: Vec<ValidationRow>,
    #[serde(default)]
    pub zero_scores: Vec<f64>,
    /// The critic targets' running statistics (value normalisation).
    #[serde(default)]
    pub value_norm: ValueNorm,
}

/// What the caller knows about the run, for the card.
#[derive(Clone, Debug, Default)]
pub struct RunInfo {
    /// Controller name for the card (`bilevel-g`, `bilevel-l`, `hlc-g`; empty: the scope's).
    pub controller: String,
    pub scenario: String,
    pub predictor: String,
    pub command: String,
    pub env: serde_json::Value,
}

/// The outcome of [`train`].
#[derive(Clone, Debug)]
pub struct Trained {
    pub card: PolicyCard,
    pub log: Vec<EpisodeLog>,
    pub validation: Vec<ValidationRow>,
    pub resumed: bool,
}
