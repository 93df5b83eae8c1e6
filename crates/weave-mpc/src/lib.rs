//! # weave-mpc: the lower-level MPC of every CAV (work in progress)
//!
//! Implements the lower level of Yan, Liang and Yang (arXiv 2403.16225, section IV-A). This crate
//! currently holds the linearised, discretised bicycle model, the solver-independent QP data
//! with the [`QpSolver`] trait, the Clarabel backend and the QP formulation of one lane decision
//! ([`formulation`]). The controller that runs it for every CAV, with the two-QP lane decision,
//! the predictor and the fallback, is not written yet.

pub mod clarabel_solver;
pub mod formulation;
pub mod model;
pub mod qp;

pub use clarabel_solver::ClarabelSolver;
pub use qp::{QpProblem, QpSolution, QpSolver, QpStatus};
