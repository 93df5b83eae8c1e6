//! The replay file: a JSON header (run, road geometry, frame index) and the frames as one
//! gzip-compressed, base64-encoded block of little-endian columns.
//!
//! ## Frame layout
//!
//! Frame k holds `n = frames.vehicles[k]` vehicles, stored column by column (columns compress
//! better than records, because neighbouring values are alike):
//!
//! | column | type | unit / meaning |
//! |---|---|---|
//! | id | `u32` x n | vehicle id |
//! | x | `u16` x n | `x = road.x_start_m + x_quantum_m * value` [m] |
//! | y | `i16` x n | `y = y_quantum_m * value` [m] |
//! | heading | `i16` x n | `1e-4 * value` [rad] |
//! | speed | `u16` x n | `0.01 * value` [m/s] |
//! | flags | `u8` x n | [`flags`] bits |
//! | cell values | `f32` x (cells x components) | only when `frames.has_cell_values[k]` |
//!
//! 13 bytes per vehicle and frame before compression. Quantisation errors are at most half a
//! quantum: 1 cm in x for the default road, 0.5 mm in y, 5e-5 rad, 5 mm/s.

use serde::{Deserialize, Serialize};

/// Format tag written into every file; a reader refuses other tags.
pub const FORMAT: &str = "weave-replay/1";

/// Bits of the per-vehicle flags byte.
pub mod flags {
    /// Connected and automated vehicle (else human-driven).
    pub const CAV: u8 = 1;
    /// Scripted vehicle (a prescribed speed profile; tests and scenarios).
    pub const SCRIPTED: u8 = 2;
    /// Bound for the off-ramp (else for the mainline).
    pub const OFF_RAMP: u8 = 4;
    /// Turn signal left (towards higher lanes).
    pub const SIGNAL_LEFT: u8 = 8;
    /// Turn signal right (towards lane 0).
    pub const SIGNAL_RIGHT: u8 = 16;
    /// Passed the end of the weaving zone outside its destination lane.
    pub const MISSED: u8 = 32;
    /// Entered from the on-ramp (else from the mainline).
    pub const ON_RAMP: u8 = 64;
}

/// Which run the replay shows.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunInfo {
    pub scenario: String,
    pub controller: String,
    /// CAV share of arriving vehicles in [0, 1].
    pub penetration: f64,
    pub seed: u64,
    /// Simulation step [s].
    pub dt_s: f64,
}

/// The road to scale: lanes side by side on one longitudinal axis (as `weave_sim::Road`).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RoadGeometry {
    /// Number of lanes, auxiliary lane included.
    pub lanes: u8,
    /// Whether lane 0 is an auxiliary lane: on-ramp upstream of x = 0, off-ramp downstream of
    /// the weaving-zone end, both separated from lane 1.
    pub auxiliary: bool,
    /// Lane width [m]; lane i spans y in [i w, (i + 1) w].
    pub lane_width_m: f64,
    /// Start of the road [m] (negative: upstream of the weaving zone).
    pub x_start_m: f64,
    /// End of the weaving zone [m] (the zone starts at x = 0).
    pub weaving_end_m: f64,
    /// End of the road [m].
    pub x_end_m: f64,
    /// Cells per lane of the weaving zone (equal lengths).
    pub cells_per_lane: u32,
    /// Vehicle rectangle [m] (one size for the fleet).
    pub vehicle_length_m: f64,
    pub vehicle_width_m: f64,
}

impl RoadGeometry {
    /// Number of cells, all lanes.
    pub fn cell_count(&self) -> usize {
        self.lanes as usize * self.cells_per_lane as usize
    }

    /// Whether `lane` is a destination lane of a vehicle bound for the off-ramp (`off_ramp`) or
    /// the mainline, as `weave_sim::Road::is_destination_lane`.
    pub fn is_destination_lane(&self, lane: u8, off_ramp: bool) -> bool {
        if off_ramp {
            lane == 0
        } else {
            !self.auxiliary || lane >= 1
        }
    }
}

/// Per-frame index and live traffic measures, one entry per frame.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FrameIndex {
    /// Simulation time of the frame [s] (0 = end of the warm-up).
    pub time_s: Vec<f64>,
    /// Vehicles in the frame.
    pub vehicles: Vec<u32>,
    /// Whether the frame carries cell values.
    pub has_cell_values: Vec<bool>,
    /// Space-mean speed in the weaving zone over the last `live_window_s` [km/h].
    pub speed_kmh: Vec<f64>,
    /// Passages of the weaving-zone end over the last `live_window_s`, per lane [veh/(lane h)].
    pub exit_flow_veh_per_lane_h: Vec<f64>,
    /// Of those, the passages on the destination lane (the exit flow less the misses)
    /// [veh/(lane h)]; empty in files written before it existed.
    #[serde(default)]
    pub correct_exit_flow_veh_per_lane_h: Vec<f64>,
    /// Misses since the start of the replay.
    pub misses: Vec<u64>,
}

impl FrameIndex {
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }
}

/// Everything but the frame bytes.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ReplayHeader {
    /// [`FORMAT`].
    pub format: String,
    pub run: RunInfo,
    pub road: RoadGeometry,
    /// Time between frames [s] (a whole number of steps).
    pub frame_interval_s: f64,
    /// Window of the live speed and exit flow [s].
    pub live_window_s: f64,
    /// Resolution of x [m].
    pub x_quantum_m: f64,
    /// Resolution of y [m].
    pub y_quantum_m: f64,
    /// Names of the cell-value components (empty: the controller has no upper level).
    pub cell_value_names: Vec<String>,
    pub frames: FrameIndex,
}

impl ReplayHeader {
    /// Bytes of frame `k` in the data block.
    pub fn frame_bytes(&self, k: usize) -> usize {
        let n = self.frames.vehicles[k] as usize;
        let cells =
            if self.frames.has_cell_values[k] { self.road.cell_count() * self.cell_value_names.len() } else { 0 };
        13 * n + 4 * cells
    }
}

/// A replay in memory: the header and the uncompressed frame bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    pub header: ReplayHeader,
    pub data: Vec<u8>,
}

/// One vehicle of a frame, decoded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleSample {
    pub id: u32,
    /// Lane that holds the centre of gravity (used for misses; not stored in frames).
    pub lane: u8,
    pub x: f64,
    pub y: f64,
    pub heading: f64,
    pub speed: f64,
    /// [`flags`] bits.
    pub flags: u8,
}
