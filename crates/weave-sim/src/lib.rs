//! # weave-sim: microscopic simulation of highway weaving sections
//!
//! Human-driven vehicles (HVs) follow the Intelligent Driver Model and change lanes with MOBIL,
//! with mandatory weaving changes whose urgency grows toward the end of the weaving zone; every
//! vehicle moves on the nonlinear kinematic bicycle model, laterally steered by a two-loop
//! controller. Connected and automated vehicles (CAVs) are driven through the [`Controller`]
//! trait. The system follows Yan, Liang and Yang, "Bi-Level Control of Weaving Sections in Mixed
//! Traffic Environments with Connected and Automated Vehicles" (arXiv 2403.16225); the equations
//! of every model are in the docs of its module:
//!
//! | module | model |
//! |---|---|
//! | [`idm`] | IDM car-following on the bumper-to-bumper gap |
//! | [`mobil`] | MOBIL incentive and safety criterion |
//! | [`driver`] | the human driver: weaving urgency, lane choice, car-following over occupied lanes |
//! | [`bicycle`] | kinematic bicycle model, exact arc integration |
//! | [`lateral`] | steering controller toward a lane centre |
//! | [`road`] | lanes on one axis, permissions, destination lanes, cells |
//! | [`demand`] | piecewise-constant Poisson demand, OD split, fleet mix |
//! | [`index`] | per-lane sorted neighbour index |
//! | [`collision`] | rectangle overlap test |
//! | [`detectors`] | Edie aggregates, cumulative counts, cell state |
//! | [`metrics`] | run metrics (Edie), weaving vehicles and miss share |
//! | [`capacity`] | breakdown flag and capacity-drop estimate |
//! | [`time_spent`] | total time spent and delay over the road and the origin queues |
//! | [`safety`] | surrogate safety and comfort: time-to-collision, hard braking, jerk |
//! | [`stats`] | mean and spread over seeds, paired comparisons of two controllers on the same seeds |
//! | [`sim`] | the step pipeline and its phase order |
//! | `insertion` | initial vehicles and insertion of queue heads at the road start |
//! | [`scripted`] | vehicles on a prescribed speed profile |
//!
//! Units are SI inside (m, s, m/s, rad); km/h and veh/h appear only in reports and in the
//! scenario fields whose names say so.

pub mod bicycle;
pub mod capacity;
pub mod collision;
pub mod controller;
pub mod demand;
pub mod detectors;
pub mod driver;
pub mod error;
pub mod idm;
pub mod index;
mod insertion;
pub mod lateral;
pub mod metrics;
pub mod mobil;
pub mod output;
pub mod rng;
pub mod road;
pub mod safety;
pub mod scripted;
pub mod sim;
pub mod spec;
pub mod stats;
pub mod time_spent;
pub mod validate;
pub mod vehicle;

pub use controller::{CellValues, Command, Controller, WorldView};
pub use error::ScenarioError;
pub use metrics::Metrics;
pub use road::{Destination, Origin, Road};
pub use sim::Simulation;
pub use spec::ScenarioSpec;
pub use vehicle::{Vehicle, VehicleId, VehicleKind};
