//! # weave-experiments: the paper's experiments from one command
//!
//! Experiment files (`experiments/*.toml`, [`spec`]) describe the tables and figures of the
//! paper's section V; [`grid`] turns each into simulation runs, [`runner`] makes them in
//! parallel and resumably, and the analysis modules turn the runs' `metrics.json`,
//! `cumulative.csv` and `aggregates.csv` into CSVs, markdown tables and figures ([`plot`]), which
//! [`report`] gathers into `README.md`; [`cost`] estimates the run time an interrupted
//! reproduction has left from its finished runs. [`setup`] holds the scenario, predictor and controller
//! construction that the CLI shares; [`shipped`] the shipped policies, compiled in.
//!
//! | module | experiment kind | output |
//! |---|---|---|
//! | [`benchmark_table`] | `benchmark-table` | speed, exit flow, misses per benchmark and penetration; improvement over HDM; the paper's numbers beside |
//! | [`diagrams`] | `diagrams` | queuing diagrams (cumulative departures against the virtual departure curve) and fundamental diagrams (flow against density per minute) |
//! | [`capacity`] | `capacity` | the largest exit flow over constant demand levels, and the discharge while a queue persists |
//! | [`sensitivity`] | `sensitivity` | one benchmark's capacity per cell count and per upper-level period, each with the policy trained for it |
//! | [`predictor_accuracy`] | `predictor-accuracy` | RMSE per predicted step of the shipped models and constant velocity on a fresh dataset |
//! | [`ablation`] | `predictor-ablation` | the MPC in closed loop with each HV predictor, paired over seeds |
//! | [`robustness`] | `robustness` | each benchmark's paired difference from the MPC under scaled demands and weaving shares |
//! | [`leverage`] | (`weave study leverage`, not part of the reproduction) | constant MPC weights against the conventional ones, paired over seeds, with the noise floor and a heat map |
//! | [`tuning`] | (`weave study tune-mpc`) | the best constant weights per CAV share by the cross-entropy method, confirmed on held-out seeds |
//!
//! [`tuned_mpc`] builds the `mpc-tuned` benchmark from the search's winners.
//!
//! Benchmarks that this build cannot run yet (those that need the upper-level PPO) appear in
//! every table as "not built" ([`benchmarks::Benchmark::not_built`]).

pub mod ablation;
pub mod behaviour;
pub mod benchmark_table;
pub mod benchmarks;
pub mod capacity;
pub mod comparison;
pub mod cost;
pub mod diagrams;
pub mod error;
pub mod grid;
pub mod heat_map;
pub mod leverage;
pub mod measures;
pub mod paper;
pub mod plot;
pub mod predictor_accuracy;
pub mod report;
pub mod reproduce;
pub mod robustness;
pub mod runner;
pub mod sensitivity;
pub mod setup;
pub mod shipped;
pub mod spec;
/// The paired statistics live in the simulator crate (the trainer's validation uses them too).
pub use weave_sim::stats;
pub mod timespace;
pub mod tuned_mpc;
pub mod tuning;

pub use benchmarks::Benchmark;
pub use error::{ExperimentError, Result};
pub use reproduce::{reproduce, ReproduceOptions, ReproduceSummary};
pub use spec::{ExperimentKind, ExperimentSpec};
