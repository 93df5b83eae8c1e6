//! A trained model as the MPC's [`TrajectoryPredictor`].
//!
//! Every call observes the world (the tracks keep the last T_in steps of every vehicle), builds
//! the samples of all scenes with HVs exactly as a dataset does, runs one batched forward pass
//! (on the [`crate::inference`] path, the same weights as the burn model; the batch cut in two
//! halves on the rayon pool's two threads, which gives the same bytes)
//! and turns the relative predictions into absolute positions. The heading of a predicted step
//! is the direction of its displacement where that is at least 0.5 m, else the current heading.
//! A request the model was not trained for (a horizon or step length other than T_out and the
//! dataset's dt) is answered by constant velocity. A road other than the one the model was
//! trained on is refused by `supports_road` (the features hold absolute positions: on a
//! one-lane road the shipped model, trained on the Basel road, sent a CAV behind a starting
//! driver into a full-lock swerve, and it then crawled at 1 m/s for a minute).

use std::path::Path;

use burn::prelude::*;
use weave_control::{ConstantVelocity, Scene, Trajectory, TrajectoryPredictor, WorldView};

use crate::error::PredictError;
use crate::features::{Sample, K, T_OUT};
use crate::inference::InferenceModel;
use crate::model::TrajectoryModel;
use crate::scene::scene_sample;
use crate::store::{load_model, model_from_card, ModelCard, CARD};
use crate::tracks::Tracks;
use weave_sim::spec::RoadSpec;

/// Step length the models are trained for [s].
pub const MODEL_DT: f64 = 0.2;

pub struct LearnedPredictor {
    name: String,
    model: InferenceModel,
    tracks: Tracks,
    /// The road of its training data.
    road: RoadSpec,
}

/// Folder of the shipped default model, relative to the repository root.
pub const SHIPPED_MODEL_DIR: &str = "models/evolve";
const SHIPPED_WEIGHTS: &[u8] = include_bytes!("../models/evolve/model.bpk");
const SHIPPED_CARD: &str = include_str!("../models/evolve/card.json");

impl LearnedPredictor {
    /// The predictor of a burn model; predictions run on the model's [`InferenceModel`].
    pub fn new(name: &str, model: TrajectoryModel) -> Self {
        // Every `TrajectoryModel` is built by `TrajectoryModel::new` (a record sets weights, not
        // layer shapes), so the inference path always accepts it.
        let model = InferenceModel::new(&model).expect("a TrajectoryModel has the inference path's architecture");
        Self { name: name.into(), model, tracks: Tracks::rolling(), road: crate::dataset::dataset_road() }
    }

    /// The same, for a model trained on `road` (a card's `road`).
    fn with_road(name: &str, model: TrajectoryModel, road: RoadSpec) -> Self {
        Self { road, ..Self::new(name, model) }
    }

    /// The model of a model folder (card + weights).
    pub fn from_dir(dir: &Path) -> Result<Self, PredictError> {
        let device = Device::flex();
        let (card, model) = load_model(dir, &device)?;
        Ok(Self::with_road(card.config.kind.name(), model, card.training_road()))
    }

    /// The shipped default model: `models/evolve` of the source tree, compiled into the binary
    /// (56 KB), so that it loads without any file or download; checked against its card's sha256.
    pub fn shipped() -> Result<Self, PredictError> {
        let (card, model) = shipped_model(&Device::flex())?;
        Ok(Self::with_road(card.config.kind.name(), model, card.training_road()))
    }

    /// The card of the shipped model.
    pub fn shipped_card() -> Result<ModelCard, PredictError> {
        serde_json::from_str(SHIPPED_CARD)
            .map_err(|e| PredictError::Format { path: Path::new(SHIPPED_MODEL_DIR).join(CARD), why: e.to_string() })
    }
}

impl TrajectoryPredictor for LearnedPredictor {
    fn name(&self) -> &str {
        &self.name
    }

    fn supports(&self, horizon: usize, dt: f64) -> Result<(), String> {
        if horizon != T_OUT || (dt - MODEL_DT).abs() > 1e-9 {
            return Err(format!(
                "the learned predictor `{}` was trained for {T_OUT} steps of {MODEL_DT} s; asked for {horizon} steps of \
                 {dt} s (scenario dt_s)",
                self.name
            ));
        }
        Ok(())
    }

    fn supports_road(&self, road: &RoadSpec) -> Result<(), String> {
        let (t, r) = (&self.road, road);
        let fields: [(&str, String, String); 7] = [
            ("main_lanes", t.main_lanes.to_string(), r.main_lanes.to_string()),
            ("auxiliary_lane", t.auxiliary_lane.to_string(), r.auxiliary_lane.to_string()),
            ("lane_width_m", t.lane_width_m.to_string(), r.lane_width_m.to_string()),
            ("speed_limit_kmh", t.speed_limit_kmh.to_string(), r.speed_limit_kmh.to_string()),
            ("upstream_m", t.upstream_m.to_string(), r.upstream_m.to_string()),
            ("weaving_m", t.weaving_m.to_string(), r.weaving_m.to_string()),
            ("downstream_m", t.downstream_m.to_string(), r.downstream_m.to_string()),
        ];
        // The cell count is the upper level's; the vehicles' motion does not depend on it.
        match fields.iter().find(|(_, a, b)| a != b) {
            None => Ok(()),
            Some((field, trained, asked)) => Err(format!(
                "the learned predictor `{}` was trained on another road: `road.{field}` is {asked} here, {trained} in \
                 its training data",
                self.name
            )),
        }
    }

    fn predict(&mut self, view: &WorldView<'_>, scenes: &[Scene], horizon: usize, dt: f64) -> Vec<Vec<Trajectory>> {
        self.tracks.observe(view);
        // A guard only: the MPC asks `supports` first and counts the steps it falls back.
        if self.supports(horizon, dt).is_err() {
            return ConstantVelocity.predict(view, scenes, horizon, dt);
        }
        // Every HV of every scene gets the model's prediction; scenes without HVs stay empty.
        let mut out: Vec<Vec<Trajectory>> = scenes.iter().map(|sc| vec![Vec::new(); sc.hvs.len()]).collect();
        let with_hvs: Vec<usize> = (0..scenes.len()).filter(|&i| !scenes[i].hvs.is_empty()).collect();
        if with_hvs.is_empty() {
            return out;
        }
        let records: Vec<Vec<f32>> = with_hvs.iter().map(|&i| scene_sample(view, &self.tracks, &scenes[i])).collect();
        let samples: Vec<Sample<'_>> = records.iter().map(|r| Sample(r)).collect();
        let rel = self.model.predict_relative_split(&samples);
        for (bi, &i) in with_hvs.iter().enumerate() {
            for (k, &slot) in scenes[i].hvs.iter().enumerate() {
                let v = &view.vehicles[slot];
                let (x0, y0) = (v.state.x, v.state.y);
                let mut prev = (x0, y0);
                out[i][k] = (0..T_OUT)
                    .map(|j| {
                        let o = ((bi * K + k) * T_OUT + j) * 2;
                        let p = (x0 + f64::from(rel[o]), y0 + f64::from(rel[o + 1]));
                        let (dx, dy) = (p.0 - prev.0, p.1 - prev.1);
                        let psi = if dx.hypot(dy) >= 0.5 { dy.atan2(dx) } else { v.state.heading };
                        prev = p;
                        [p.0, p.1, psi]
                    })
                    .collect();
            }
        }
        out
    }
}

/// The card and burn model of the shipped default model (for evaluation), checked against the
/// card's sha256.
pub fn shipped_model(device: &Device) -> Result<(ModelCard, TrajectoryModel), PredictError> {
    model_from_card(SHIPPED_CARD.as_bytes(), SHIPPED_WEIGHTS.to_vec(), Path::new(SHIPPED_MODEL_DIR), device)
}
