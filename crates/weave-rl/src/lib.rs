//! # weave-rl: the upper-level PPO of the bi-level controller
//!
//! The paper's upper level (section III): a roadside agent that sets the MPC weights cell by cell,
//! trained with PPO on [`weave_env::UpperEnv`].
//!
//! Always built (burn-free, what evaluation needs):
//!
//! | module | holds |
//! |---|---|
//! | [`config`] | [`TrainConfig`], [`PpoConfig`], [`NetConfig`], [`Scope`] (Bi-Level-G / Bi-Level-L): every hyper-parameter with its default |
//! | [`net_config`] | [`NetConfig`]: the actor's and critic's architecture |
//! | [`scope`] | [`Scope`]: Bi-Level-G's whole corridor or Bi-Level-L's window per cell |
//! | [`layout`] | [`ObsLayout`]: where the numbers of an observation are, the global grid and Bi-Level-L's local windows |
//! | [`card`] | [`PolicyCard`], a policy folder's files, [`ValidationRow`] |
//! | [`inference`] | [`inference::PolicyNet`]: the actor's forward pass on plain buffers, its weights read from the burnpack file |
//! | [`policy`] | [`PpoPolicy`], a trained actor as a [`weave_control::WeightPolicy`] |
//! | [`environment`] | what PPO needs of an environment, and its implementation for the upper-level env |
//!
//! With the `training` feature (burn):
//!
//! | module | holds |
//! |---|---|
//! | [`nets`] | actor (two conv layers, 128-512-384, Gaussian means, learned log-std) and critic (two conv layers, 64-128-64-1) |
//! | [`agent`] | actor and critic together over the observation layout, global or local |
//! | [`action_baseline`] | the action-dependent baseline: each cell's advantage without the other cells' predicted share |
//! | [`gae`] | generalised advantage estimation |
//! | [`grad_norm`] | global gradient-norm clipping |
//! | [`init`] | orthogonal initial weights from a seeded generator |
//! | [`policy_average`] | the running average of the actor's parameters that validation scores and the folder ships |
//! | [`ppo`] | action sampling, the rollout, the clipped-surrogate update |
//! | [`rollout`] | episodes of the current policy, on several environments at once |
//! | [`train`] | the training loop with a checkpoint per update and exact resume |
//! | [`run_state`] | a run's log rows, return statistics, resumable state and outcome |
//! | [`checkpoint`] | a training folder's files: the checkpoint, the shipped policy, its card and log |
//! | [`value_norm`] | running statistics of the critic's targets, the critic learns them normalised |
//! | [`validation`] | the mean action against action 0 on held-out cases, every few episodes; the best ships |
//! | [`store`] | burn nets as burnpack bytes |

pub mod card;
pub mod config;
pub mod environment;
pub mod error;
pub mod inference;
pub mod layout;
pub mod net_config;
pub mod policy;
mod schedule;
pub mod scope;

#[cfg(feature = "training")]
pub mod action_baseline;
#[cfg(feature = "training")]
pub mod agent;
#[cfg(feature = "training")]
pub mod checkpoint;
#[cfg(feature = "training")]
pub mod gae;
#[cfg(feature = "training")]
pub mod grad_norm;
#[cfg(feature = "training")]
pub mod init;
#[cfg(feature = "training")]
pub mod nets;
#[cfg(feature = "training")]
pub mod policy_average;
#[cfg(feature = "training")]
pub mod ppo;
#[cfg(feature = "training")]
pub mod rollout;
#[cfg(feature = "training")]
pub mod run_state;
#[cfg(feature = "training")]
pub mod store;
#[cfg(feature = "training")]
pub mod train;
#[cfg(feature = "training")]
pub mod validation;
#[cfg(feature = "training")]
pub mod value_norm;

#[cfg(feature = "training")]
pub use agent::Agent;
pub use card::{PolicyCard, ValidationRow};
pub use config::{episode_seed, NetConfig, PpoConfig, Scope, TrainConfig, ValidationConfig, DEFAULT_WINDOW};
pub use environment::{Environment, Progress, Transition};
pub use error::RlError;
pub use layout::ObsLayout;
pub use policy::PpoPolicy;
#[cfg(feature = "training")]
pub use train::{explained_variance, train, EpisodeLog, RunInfo, RunningStat, Trained};
