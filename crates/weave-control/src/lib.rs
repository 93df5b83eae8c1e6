//! # weave-control: controllers for the weave simulator
//!
//! The [`Controller`] interface lives in `weave-sim` (the simulator calls it); this crate holds
//! the implementations and a registry that builds one by name:
//!
//! | name | controller |
//! |---|---|
//! | `hdm` | [`Hdm`]: CAVs drive like human drivers (IDM + MOBIL) |
//!
//! It also holds the [`TrajectoryPredictor`] interface of the MPC with its burn-free
//! constant-velocity implementation.

pub mod hdm;
pub mod predictor;

pub use hdm::Hdm;
pub use predictor::{ConstantVelocity, Trajectory, TrajectoryPredictor};
pub use weave_sim::{Command, Controller, WorldView};

/// Names accepted by [`build`].
pub const CONTROLLERS: &[&str] = &["hdm"];

/// Build the controller called `name`.
pub fn build(name: &str) -> Result<Box<dyn Controller>, String> {
    match name {
        "hdm" => Ok(Box::new(Hdm)),
        other => Err(format!("unknown controller `{other}`; known: {}", CONTROLLERS.join(", "))),
    }
}
