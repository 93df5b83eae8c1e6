//! Replays of weave runs and their viewer.
//!
//! A replay is a road geometry header plus thinned frames of every vehicle (position, heading,
//! speed, kind, trip, turn signal, miss) and, when the controller has an upper level, its
//! per-cell values (the MPC weights). [`render`] turns it into one self-contained HTML page that
//! plays the run on a canvas, to scale, with play / pause / speed / scrub, the live space-mean
//! speed and exit flow, and the cell values as a heat map.
//!
//! | module | concept |
//! |---|---|
//! | [`format`] | the file: header, frame index, column layout, flag bits |
//! | [`codec`] | frames to bytes and back, the JSON envelope (gzip + base64) |
//! | [`builder`] | steps to frames: thinning, live measures, misses |
//! | [`html`] | the viewer page (`src/viewer/`) |
//! | `sim` (feature `sim`) | recording a `weave_sim::Simulation`, reading `trajectories.csv` |

pub mod builder;
pub mod codec;
pub mod error;
pub mod format;
pub mod html;
#[cfg(feature = "sim")]
pub mod sim;

pub use builder::{ReplayBuilder, ReplayConfig};
pub use codec::Frame;
pub use error::ReplayError;
pub use format::{flags, FrameIndex, Replay, ReplayHeader, RoadGeometry, RunInfo, VehicleSample, FORMAT};
pub use html::{render, write_html};
