//! # weave-control: controllers for the weave simulator
//!
//! The [`Controller`] interface lives in `weave-sim` (the simulator calls it); this crate holds
//! the implementations and a registry that builds one by kind ([`ControllerKind`], one name each):
//!
//! | name | controller |
//! |---|---|
//! | `hdm` | [`Hdm`]: CAVs drive like human drivers (IDM + MOBIL) |
//! | `hlc-l` | [`HlcController`]: CAVs follow by IDM and change lanes by harmonious lane changing with fixed parameters |
//! | `mpc` | [`MpcController`]: every CAV runs the lower-level MPC with the conventional weights, in the paper's formulation or ours ([`MpcVariant`]) |
//! | `bilevel-g`, `bilevel-l`, `hlc-g` | [`BiLevelController`]: the MPC (HLC for `hlc-g`) with per-cell parameters from a [`WeightPolicy`] ([`upper`]; built by `weave_experiments::setup::build_controller` with a trained policy) |
//!
//! It also holds the [`TrajectoryPredictor`] interface of the MPC with its burn-free
//! constant-velocity implementation, and the upper level's burn-free parts ([`upper`]): the
//! observation, the action -> weights mapping [`CellWeights`] and the [`WeightPolicy`] trait.

pub mod hdm;
pub mod hlc;
pub mod kind;
pub mod mpc;
pub mod predictor;
pub mod upper;

pub use hdm::Hdm;
pub use hlc::{HlcConfig, HlcController, HlcParams};
pub use kind::ControllerKind;
pub use mpc::{ClaimOpening, Courtesy, ExitConfig, MpcController, MpcSettings, MpcVariant};
pub use predictor::{cav_slots, scenes, surrounding_hvs, ConstantVelocity, Scene, Trajectory, TrajectoryPredictor};
pub use upper::{BiLevelController, CellWeights, FixedWeights, UpperConfig, WeightPolicy};
pub use weave_sim::{Command, Controller, WorldView};

/// Build the controller called `name` (the MPC with `mpc` and the constant-velocity predictor).
pub fn build(name: &str, mpc: MpcSettings) -> Result<Box<dyn Controller>, String> {
    build_with_predictor(name, mpc, Box::new(ConstantVelocity))
}

/// Build the controller called `name`; the MPC runs with `mpc` (checked) and uses `predictor`
/// for the HVs.
pub fn build_with_predictor(
    name: &str,
    mpc: MpcSettings,
    predictor: Box<dyn TrajectoryPredictor>,
) -> Result<Box<dyn Controller>, String> {
    build_from(name.parse()?, &ControllerSettings { mpc, ..Default::default() }, predictor)
}

/// The settings of every controller [`build_from`] can build, each with its defaults.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerSettings {
    pub mpc: MpcSettings,
    pub hlc: HlcConfig,
}

/// Build the controller `kind` with `settings` (checked); the MPC uses `predictor` for the HVs.
/// A controller with an upper level needs its trained policy: `weave_experiments::setup` builds
/// those.
pub fn build_from(
    kind: ControllerKind,
    settings: &ControllerSettings,
    predictor: Box<dyn TrajectoryPredictor>,
) -> Result<Box<dyn Controller>, String> {
    match kind {
        ControllerKind::Hdm => Ok(Box::new(Hdm)),
        ControllerKind::HlcL => {
            settings.hlc.validate().map_err(|e| e.to_string())?;
            Ok(Box::new(HlcController::new(settings.hlc)))
        }
        ControllerKind::Mpc => {
            settings.mpc.validate().map_err(|e| e.to_string())?;
            Ok(Box::new(MpcController::new(settings.mpc, predictor)))
        }
        ControllerKind::HlcG | ControllerKind::BiLevelL | ControllerKind::BiLevelG => Err(format!(
            "controller `{kind}` needs a trained policy: build it with `weave_experiments::setup::build_controller` \
             (`weave simulate --controller {kind} --policy DIR`)"
        )),
        ControllerKind::MpcTuned => Err(format!(
            "controller `{kind}` needs its tuned weights: build it with `weave_experiments::setup::build_controller` \
             (`weave simulate --controller {kind}`)"
        )),
    }
}
