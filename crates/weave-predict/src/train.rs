//! `weave train predictor`: Adam on the L2 loss, validation after every epoch, the best
//! weights kept, checkpoints to resume an interrupted run where it stopped.
//!
//! Output folder: `model.bpk` + `card.json` (the best weights so far, after every epoch) and
//! `checkpoint/` (`model.bpk`, `optim.bpk`, `state.json`: the last weights, the Adam moments
//! and the position in the run, every `checkpoint_every` batches and at the end of every epoch).
//! Starting again with the same folder resumes from the checkpoint; the order of the samples of
//! an epoch depends only on the seed and the epoch, so a resumed run sees the same batches.

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::dataset::Dataset;
use crate::error::PredictError;
use crate::eval::rmse_overall;
use crate::model::{Batch, ModelConfig, TrajectoryModel};
use crate::store::{model_bytes, model_from_bytes, sha256_hex, write_atomic, ModelCard, CARD, WEIGHTS};

/// Training settings with the defaults of `weave train predictor`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    pub model: ModelConfig,
    /// Adam learning rate (5e-4, the paper's).
    pub learning_rate: f64,
    /// Scenes per batch (64).
    pub batch: usize,
    /// Epochs (10).
    pub epochs: usize,
    /// Seed of initialisation and shuffling (1).
    pub seed: u64,
    /// Use at most this many training samples per epoch (all).
    pub max_samples: Option<usize>,
    /// Batches between checkpoints (200).
    pub checkpoint_every: usize,
}

impl TrainConfig {
    pub fn new(model: ModelConfig) -> Self {
        Self { model, learning_rate: 5e-4, batch: 64, epochs: 10, seed: 1, max_samples: None, checkpoint_every: 200 }
    }

    pub fn validate(&self) -> Result<(), PredictError> {
        let bad = |field: &str, why: &str| Err(PredictError::Config { field: field.into(), why: why.into() });
        self.model.validate().map_err(|why| PredictError::Config { field: "model".into(), why })?;
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return bad("learning_rate", "must be positive");
        }
        if self.batch == 0 {
            return bad("batch", "must be at least 1");
        }
        if self.epochs == 0 {
            return bad("epochs", "must be at least 1");
        }
        if self.checkpoint_every == 0 {
            return bad("checkpoint_every", "must be at least 1");
        }
        Ok(())
    }
}

/// Where a run stands (checkpoint/state.json).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Epoch in progress (0-based).
    pub epoch: usize,
    /// Next batch of that epoch.
    pub batch: usize,
    /// Sum and count of the training losses of the epoch so far.
    pub loss_sum: f64,
    pub loss_count: usize,
    pub best_epoch: usize,
    /// Best validation RMSE so far [m] (None before the first validation).
    pub best_val_rmse: Option<f64>,
    pub history: Vec<(usize, f64, f64)>,
    pub config: Option<TrainConfig>,
}

/// Progress of a run, for a progress bar.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    pub epoch: usize,
    pub epochs: usize,
    pub batch: usize,
    pub batches: usize,
    pub mean_loss: f64,
}

/// The outcome of [`train`].
#[derive(Clone, Debug)]
pub struct Trained {
    pub card: ModelCard,
    /// True when the run started from a checkpoint.
    pub resumed: bool,
}

fn order(n: usize, seed: u64, epoch: usize, max: Option<usize>) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..n).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (0x9e37_79b9_7f4a_7c15u64.wrapping_mul(epoch as u64 + 1)));
    idx.shuffle(&mut rng);
    idx.truncate(max.unwrap_or(n).min(n));
    idx
}

/// Train `cfg` on `train`, validating on `val`, into `out` (resuming from its checkpoint).
pub fn train(
    cfg: &TrainConfig,
    train: &Dataset,
    val: &Dataset,
    data_dir: &Path,
    out: &Path,
    mut progress: impl FnMut(Progress),
) -> Result<Trained, PredictError> {
    cfg.validate()?;
    if train.is_empty() || val.is_empty() {
        return Err(PredictError::Config {
            field: "data".into(),
            why: "train and validation splits must not be empty".into(),
        });
    }
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |e: std::io::Error| PredictError::Io { path: p.clone(), source: e }
    };
    let ck = out.join("checkpoint");
    std::fs::create_dir_all(&ck).map_err(io(&ck))?;
    let device = Device::flex().autodiff();
    device.seed(cfg.seed);
    let mut model = TrajectoryModel::new(&cfg.model, &device);
    let mut optim = AdamConfig::new().init();
    let state_path = ck.join("state.json");
    let mut st = TrainState::default();
    let resumed = state_path.exists();
    if resumed {
        let text = std::fs::read(&state_path).map_err(io(&state_path))?;
        st = serde_json::from_slice(&text)
            .map_err(|e| PredictError::Format { path: state_path.clone(), why: e.to_string() })?;
        if st.config.as_ref() != Some(cfg) {
            return Err(PredictError::Config {
                field: "out".into(),
                why: format!("{} holds a checkpoint of other settings; use another folder", out.display()),
            });
        }
        let mp = ck.join(WEIGHTS);
        let bytes = std::fs::read(&mp).map_err(io(&mp))?;
        model = model_from_bytes(&cfg.model, bytes, &mp, &device)?;
        let op = ck.join("optim.bpk");
        optim = optim.load(&op).map_err(|e| PredictError::Record { path: op.clone(), why: format!("{e:?}") })?;
    }
    st.config = Some(cfg.clone());
    let lr = cfg.learning_rate;
    let data_command = train.header.command.clone();
    while st.epoch < cfg.epochs {
        let idx = order(train.len(), cfg.seed, st.epoch, cfg.max_samples);
        let batches = idx.len().div_ceil(cfg.batch);
        while st.batch < batches {
            let chunk = &idx[st.batch * cfg.batch..((st.batch + 1) * cfg.batch).min(idx.len())];
            let samples: Vec<_> = chunk.iter().map(|&i| train.sample(i)).collect();
            let b = Batch::new(&samples, &device);
            let loss = model.loss(&b);
            let value = f64::from(loss.clone().into_scalar::<f32>());
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(lr, model, grads);
            st.batch += 1;
            if value.is_finite() {
                st.loss_sum += value;
                st.loss_count += 1;
            }
            progress(Progress {
                epoch: st.epoch,
                epochs: cfg.epochs,
                batch: st.batch,
                batches,
                mean_loss: st.loss_sum / st.loss_count.max(1) as f64,
            });
            if st.batch.is_multiple_of(cfg.checkpoint_every) && st.batch < batches {
                checkpoint(&ck, &model, &optim, &st)?;
            }
        }
        let valid = model.valid();
        let val_rmse = rmse_overall(&valid, val, 256);
        let mean_loss = st.loss_sum / st.loss_count.max(1) as f64;
        st.history.push((st.epoch, mean_loss, val_rmse));
        if st.best_val_rmse.is_none_or(|b| val_rmse < b) {
            st.best_val_rmse = Some(val_rmse);
            st.best_epoch = st.epoch;
            let bytes = model_bytes(&valid, &out.join(WEIGHTS))?;
            write_atomic(&out.join(WEIGHTS), &bytes)?;
        }
        st.epoch += 1;
        st.batch = 0;
        st.loss_sum = 0.0;
        st.loss_count = 0;
        write_card(out, cfg, &st, &data_command, data_dir)?;
        checkpoint(&ck, &model, &optim, &st)?;
    }
    let card = write_card(out, cfg, &st, &data_command, data_dir)?;
    Ok(Trained { card, resumed })
}

fn checkpoint(
    ck: &Path,
    model: &TrajectoryModel,
    optim: &burn::optim::ModuleOptimizer,
    st: &TrainState,
) -> Result<(), PredictError> {
    let mp = ck.join(WEIGHTS);
    write_atomic(&mp, &model_bytes(model, &mp)?)?;
    let op: PathBuf = ck.join("optim.bpk");
    let bytes = optim.into_bytes().map_err(|e| PredictError::Record { path: op.clone(), why: format!("{e:?}") })?;
    write_atomic(&op, &bytes)?;
    write_atomic(&ck.join("state.json"), &serde_json::to_vec_pretty(st).expect("state serialises"))
}

fn write_card(
    out: &Path,
    cfg: &TrainConfig,
    st: &TrainState,
    data_command: &str,
    data_dir: &Path,
) -> Result<ModelCard, PredictError> {
    let wp = out.join(WEIGHTS);
    let sha = std::fs::read(&wp).map(|b| sha256_hex(&b)).unwrap_or_default();
    let card = ModelCard {
        config: cfg.model,
        training: serde_json::to_value(cfg).expect("config serialises"),
        data_command: data_command.into(),
        data: data_dir.display().to_string(),
        best_epoch: st.best_epoch,
        val_rmse_m: st.best_val_rmse.unwrap_or(f64::NAN),
        history: st.history.clone(),
        sha256: sha,
        road: Some(crate::dataset::dataset_road()),
    };
    write_atomic(&out.join(CARD), &serde_json::to_vec_pretty(&card).expect("card serialises"))?;
    Ok(card)
}
