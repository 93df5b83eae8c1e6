//! Detectors: cumulative counts, 1-minute Edie aggregates over the weaving zone, cell state.
//!
//! Edie's generalised definitions over a space-time region A = [0, L] x [t, t + T] with n lanes:
//! flow q = TTD / (|A| n), density k = TTS / (|A| n), space-mean speed v = TTD / TTS, where TTD is
//! the total distance travelled and TTS the total time spent by all vehicles inside A.

use serde::Serialize;

use crate::road::Road;
use crate::vehicle::Vehicle;

/// Counters since the start of the run (warm-up included), so that at every instant
/// arrived = queued + in network + departed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Counters {
    /// Vehicles that arrived at an origin (entered a vertical queue).
    pub arrived: u64,
    /// Vehicles inserted onto the road.
    pub entered: u64,
    /// Vehicles that left the road at its end.
    pub departed: u64,
    /// Vehicles whose centre of gravity passed the end of the weaving zone.
    pub passed_weaving_end: u64,
    /// Of those, vehicles outside their destination lane.
    pub misses: u64,
    /// Collision events (a new contact between two rectangles).
    pub collisions: u64,
}

/// One row of `cumulative.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CumulativeRow {
    /// Time since the end of the warm-up [s].
    pub time_s: f64,
    pub arrived: u64,
    pub entered: u64,
    pub queued: u64,
    pub in_network: u64,
    pub departed: u64,
    pub passed_weaving_end: u64,
    pub misses: u64,
}

/// One row of `aggregates.csv`: Edie aggregates of one minute over the weaving zone.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AggregateRow {
    /// Start of the minute, since the end of the warm-up [s].
    pub t_start_s: f64,
    /// Edie flow [veh/(h lane)].
    pub flow_veh_h_lane: f64,
    /// Edie density [veh/(km lane)].
    pub density_veh_km_lane: f64,
    /// Space-mean speed [km/h] (0 when the zone was empty).
    pub speed_kmh: f64,
    /// Vehicles passing the end of the weaving zone, as a rate [veh/(h lane)].
    pub exit_flow_veh_h_lane: f64,
    /// Misses in the minute.
    pub misses: u64,
}

/// State of one cell of the weaving zone for the upper level.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct CellState {
    /// Lane-change occupancy: share of the cell's vehicles not on their destination lane [-].
    pub lane_change_occupancy: f64,
    /// Number of vehicles whose centre of gravity is in the cell.
    pub count: u32,
    /// Mean speed of those vehicles [m/s] (0 when empty).
    pub mean_speed: f64,
}

/// Per-cell state of the weaving zone for `vehicles` on `road`, cells indexed as
/// [`Road::cell_of`] (lane-major: the cells of lane 0 first). A vehicle belongs to the cell of its
/// centre of gravity; it counts as changing lanes (occupancy) while it is off its destination lane.
pub fn cell_states(road: &Road, vehicles: &[Vehicle]) -> Vec<CellState> {
    let mut cells = vec![CellState::default(); road.cell_count()];
    let mut off = vec![0u32; cells.len()];
    for v in vehicles {
        if let Some(c) = road.cell_of(v.lane, v.state.x) {
            cells[c].count += 1;
            cells[c].mean_speed += v.state.speed;
            off[c] += u32::from(road.lanes_to_go(v.lane, v.destination) > 0);
        }
    }
    for (c, o) in cells.iter_mut().zip(off) {
        if c.count > 0 {
            c.mean_speed /= f64::from(c.count);
            c.lane_change_occupancy = f64::from(o) / f64::from(c.count);
        }
    }
    cells
}

/// Running Edie accumulators of the measured period.
#[derive(Clone, Debug, Default)]
pub struct EdieAccumulator {
    /// Total distance travelled in the zone [m].
    pub ttd: f64,
    /// Total time spent in the zone [s].
    pub tts: f64,
    /// Passages of the zone end.
    pub exits: u64,
    /// Misses.
    pub misses: u64,
    /// Misses of CAVs.
    pub misses_cav: u64,
    /// Passages of weaving vehicles (see [`crate::metrics`]).
    pub weaving: u64,
    /// Passages of weaving CAVs.
    pub weaving_cav: u64,
}

impl EdieAccumulator {
    /// Add the totals of `other`.
    pub fn merge(&mut self, other: &EdieAccumulator) {
        self.ttd += other.ttd;
        self.tts += other.tts;
        self.exits += other.exits;
        self.misses += other.misses;
        self.misses_cav += other.misses_cav;
        self.weaving += other.weaving;
        self.weaving_cav += other.weaving_cav;
    }

    /// Count one passage of the zone end.
    pub fn add_exit(&mut self, miss: bool, weaving: bool, cav: bool) {
        self.exits += 1;
        self.misses += u64::from(miss);
        self.misses_cav += u64::from(miss && cav);
        self.weaving += u64::from(weaving);
        self.weaving_cav += u64::from(weaving && cav);
    }

    /// Add the part of the move x0 -> x1 (over dt) that lies inside [0, L].
    pub fn add_move(&mut self, x0: f64, x1: f64, dt: f64, zone_len: f64) {
        let (a, b) = (x0.max(0.0), x1.min(zone_len));
        if x1 > x0 {
            if b > a {
                self.ttd += b - a;
                self.tts += dt * (b - a) / (x1 - x0);
            }
        } else if (0.0..zone_len).contains(&x0) {
            self.tts += dt;
        }
    }

    /// The aggregate row of this accumulator over `duration` [s].
    pub fn row(&self, t_start: f64, duration: f64, zone_len: f64, lanes: f64) -> AggregateRow {
        let area_h_km = (duration / 3600.0) * (zone_len / 1000.0) * lanes;
        AggregateRow {
            t_start_s: t_start,
            flow_veh_h_lane: self.ttd / 1000.0 / area_h_km,
            density_veh_km_lane: self.tts / 3600.0 / area_h_km,
            speed_kmh: if self.tts > 0.0 { self.ttd / self.tts * 3.6 } else { 0.0 },
            exit_flow_veh_h_lane: self.exits as f64 / (duration / 3600.0) / lanes,
            misses: self.misses,
        }
    }
}
