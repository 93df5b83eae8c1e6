//! # weave-predict: HV trajectory prediction for the weave MPC
//!
//! The predictor of the bi-level weaving controller of Yan, Liang and Yang (arXiv 2403.16225,
//! section IV-B), written from the paper's description, and its baselines.
//!
//! | module | holds |
//! |---|---|
//! | [`features`] | the sample of one scene (ego CAV + up to K HVs) and the model inputs |
//! | [`tracks`] | observed tracks by vehicle and step (history in the loop, targets in datasets) |
//! | [`scene`] | scene in the simulation -> sample (one path for datasets and the loop) |
//! | [`inference`] | the models' forward pass on plain matrices, for the closed loop |
//! | [`dataset`] | `weave dataset predictor`: random scenarios, extraction, split, file format |

pub mod dataset;
pub mod error;
pub mod eval;
pub mod features;
pub mod inference;
pub mod learned;
pub mod model;
pub mod scene;
pub mod store;
pub mod tracks;
pub mod train;

pub use burn::tensor::Device;
pub use error::PredictError;
