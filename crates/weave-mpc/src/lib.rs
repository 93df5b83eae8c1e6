//! # weave-mpc: the lower-level MPC of every CAV
//!
//! Implements the lower level of Yan, Liang and Yang (arXiv 2403.16225, section IV-A):
//!
//! | module | holds |
//! |---|---|
//! | [`model`] | the bicycle model linearised at the current speed, discretised exactly |
//! | [`formulation`] | the QP of one lane decision: costs, dynamics, bounds, safety rows with slacks |
//! | [`decision`] | the binary lane decision: one QP per candidate, the cheaper wins |
//! | [`qp`] | solver-independent QP data, the [`QpSolver`] trait, solution statuses |
//! | [`solvers`] | the backends and their factory [`SolverKind`]: [`solvers::structured`] (the structured interior-point solver: Riccati recursion, slacks eliminated per stage) and [`solvers::clarabel`] (Clarabel, with in-place data updates) |
//! | [`record`] | the on-disk format of recorded QP sets |
//!
//! The controller that runs it for every CAV of a step (neighbour selection, prediction, V2V
//! plans, fallback, statistics) is `weave_control::mpc`.

pub mod decision;
pub mod formulation;
pub mod model;
pub mod qp;
pub mod record;
pub mod setting_error;
pub mod solvers;

pub use qp::{QpProblem, QpSolution, QpSolver, QpStatus};
pub use setting_error::SettingError;
pub use solvers::clarabel::ClarabelSolver;
pub use solvers::structured::StructuredSolver;
pub use solvers::SolverKind;
