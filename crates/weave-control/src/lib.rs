//! # weave-control: controllers for the weave simulator
//!
//! The [`Controller`] interface lives in `weave-sim` (the simulator calls it); this crate holds
//! the implementations and a registry that builds one by name:
//!
//! | name | controller |
//! |---|---|
//! | `hdm` | [`Hdm`]: CAVs drive like human drivers (IDM + MOBIL) |
//! | `mpc` | [`MpcController`]: every CAV runs the lower-level MPC with the conventional weights |
//!
//! It also holds the [`TrajectoryPredictor`] interface of the MPC with its burn-free
//! constant-velocity implementation.

pub mod hdm;
pub mod mpc;
pub mod predictor;

pub use hdm::Hdm;
pub use mpc::{MpcController, MpcSettings};
pub use predictor::{cav_slots, scenes, surrounding_hvs, ConstantVelocity, Scene, Trajectory, TrajectoryPredictor};
pub use weave_sim::{Command, Controller, WorldView};

/// Names accepted by [`build`].
pub const CONTROLLERS: &[&str] = &["hdm", "mpc"];

/// Build the controller called `name` (the MPC with the given QP solver backend and the
/// constant-velocity predictor).
pub fn build(name: &str, qp_solver: weave_mpc::SolverKind) -> Result<Box<dyn Controller>, String> {
    build_with_predictor(name, qp_solver, Box::new(ConstantVelocity))
}

/// Build the controller called `name`; the MPC uses `predictor` for the HVs.
pub fn build_with_predictor(
    name: &str,
    qp_solver: weave_mpc::SolverKind,
    predictor: Box<dyn TrajectoryPredictor>,
) -> Result<Box<dyn Controller>, String> {
    match name {
        "hdm" => Ok(Box::new(Hdm)),
        "mpc" => {
            let settings = MpcSettings { solver: qp_solver, ..Default::default() };
            Ok(Box::new(MpcController::new(settings, predictor)))
        }
        other => Err(format!("unknown controller `{other}`; known: {}", CONTROLLERS.join(", "))),
    }
}
