//! Building a replay step by step: thinning to frames, the live measures, misses.
//!
//! The builder sees every simulation step (so the live measures do not depend on the frame
//! interval) and keeps one frame every `frame_interval_s`.
//!
//! Live measures over the last `live_window_s` (W) of steps, each step of length dt:
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | v_i | speed of vehicle i with 0 <= x_i < L (in the weaving zone) | m/s |
//! | TTD | sum over steps and zone vehicles of v_i dt (distance travelled) | m |
//! | TTS | sum over steps and zone vehicles of dt (time spent) | s |
//! | N | passages of x = L in the window | veh |
//! | N_c | of those, on the destination lane | veh |
//!
//! speed = 3.6 TTD / TTS [km/h]; exit flow = N / (W / 3600) / lanes [veh/(lane h)] (the
//! correct-exit flow likewise of N_c), the
//! definitions of the run's `metrics.json` restricted to the window (the run's TTD clips each
//! step's path at the zone borders; here a step counts wholly when it starts in the zone).
//!
//! A vehicle misses when it is first seen at or beyond x = L outside its destination lane
//! (vehicles already past L in the first frame are not counted as passages).

use std::collections::{BTreeMap, VecDeque};

use crate::codec::encode_frame;
use crate::error::ReplayError;
use crate::format::{flags, FrameIndex, Replay, ReplayHeader, RoadGeometry, RunInfo, VehicleSample, FORMAT};

/// Settings of a replay recording.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayConfig {
    /// Time between frames [s]; rounded to a whole number of steps (at least one).
    pub frame_interval_s: f64,
    /// Window of the live speed and exit flow [s].
    pub live_window_s: f64,
}

impl ReplayConfig {
    /// Frames every step for runs up to 12 minutes; longer runs are thinned to about 3600
    /// frames, which keeps an hour's file near 10 MB (the viewer interpolates between frames).
    pub fn auto(duration_s: f64, dt_s: f64) -> Self {
        ReplayConfig { frame_interval_s: (duration_s / 3600.0).max(dt_s), live_window_s: 60.0 }
    }

    pub fn validate(&self, dt_s: f64) -> Result<(), ReplayError> {
        if !(self.frame_interval_s.is_finite() && self.frame_interval_s > 0.0 && self.frame_interval_s <= 3600.0) {
            return Err(ReplayError::field(
                "frame_interval_s",
                format!("{} is not in (0, 3600] s", self.frame_interval_s),
            ));
        }
        if !(self.live_window_s.is_finite() && self.live_window_s >= dt_s && self.live_window_s <= 3600.0) {
            return Err(ReplayError::field(
                "live_window_s",
                format!("{} is not in [dt = {dt_s}, 3600] s", self.live_window_s),
            ));
        }
        Ok(())
    }
}

#[derive(Clone, Copy, Default)]
struct StepMeasures {
    ttd: f64,
    tts: f64,
    passages: u32,
    correct: u32,
}

/// Turns the steps of a run into a [`Replay`].
pub struct ReplayBuilder {
    header: ReplayHeader,
    data: Vec<u8>,
    every_steps: u64,
    steps: u64,
    window: VecDeque<StepMeasures>,
    window_steps: usize,
    window_sum: StepMeasures,
    /// Vehicles that have passed x = L, with whether they missed.
    passed: BTreeMap<u32, bool>,
    misses: u64,
    scratch: Vec<VehicleSample>,
}

impl ReplayBuilder {
    pub fn new(run: RunInfo, road: RoadGeometry, config: &ReplayConfig) -> Result<Self, ReplayError> {
        if !(run.dt_s.is_finite() && run.dt_s > 0.0) {
            return Err(ReplayError::field("run.dt_s", format!("{} is not a positive step", run.dt_s)));
        }
        config.validate(run.dt_s)?;
        let span = road.x_end_m - road.x_start_m;
        if !(span.is_finite() && span > 0.0 && road.lane_width_m > 0.0 && road.lanes > 0) {
            return Err(ReplayError::field("road", "needs lanes, a positive lane width and x_end > x_start"));
        }
        let width = f64::from(road.lanes) * road.lane_width_m;
        // 2 m of margin beyond the road end: vehicles are removed one step after they pass it.
        let x_quantum_m = (span + 2.0) / f64::from(u16::MAX);
        let y_quantum_m = (width / 30_000.0).max(1e-3);
        let every_steps = ((config.frame_interval_s / run.dt_s).round() as u64).max(1);
        let window_steps = ((config.live_window_s / run.dt_s).round() as usize).max(1);
        let header = ReplayHeader {
            format: FORMAT.to_string(),
            frame_interval_s: every_steps as f64 * run.dt_s,
            live_window_s: window_steps as f64 * run.dt_s,
            run,
            road,
            x_quantum_m,
            y_quantum_m,
            cell_value_names: Vec::new(),
            frames: FrameIndex::default(),
        };
        Ok(ReplayBuilder {
            header,
            data: Vec::new(),
            every_steps,
            steps: 0,
            window: VecDeque::with_capacity(window_steps + 1),
            window_steps,
            window_sum: StepMeasures::default(),
            passed: BTreeMap::new(),
            misses: 0,
            scratch: Vec::new(),
        })
    }

    pub fn header(&self) -> &ReplayHeader {
        &self.header
    }

    /// Add the state after one step at time `time_s`. `cell_values` are the controller's
    /// per-cell values (`names`, cell-major values) when it has an upper level; their names must
    /// stay the same for the whole run.
    pub fn push_step(
        &mut self,
        time_s: f64,
        vehicles: &[VehicleSample],
        cell_values: Option<(&[String], &[f64])>,
    ) -> Result<(), ReplayError> {
        let road = &self.header.road;
        let first = self.steps == 0;
        let mut m = StepMeasures::default();
        self.scratch.clear();
        for v in vehicles {
            let mut s = *v;
            s.flags &= !flags::MISSED;
            if v.x >= 0.0 && v.x < road.weaving_end_m {
                m.ttd += v.speed * self.header.run.dt_s;
                m.tts += self.header.run.dt_s;
            }
            if v.x >= road.weaving_end_m {
                let missed = *self.passed.entry(v.id).or_insert_with(|| {
                    let miss = !road.is_destination_lane(v.lane, v.flags & flags::OFF_RAMP != 0);
                    if !first {
                        m.passages += 1;
                        if miss {
                            self.misses += 1;
                        } else {
                            m.correct += 1;
                        }
                    }
                    miss
                });
                if missed {
                    s.flags |= flags::MISSED;
                }
            }
            self.scratch.push(s);
        }
        // Vehicles that left the road need no memory.
        if self.passed.len() > 4 * vehicles.len() + 64 {
            let alive: std::collections::BTreeSet<u32> = vehicles.iter().map(|v| v.id).collect();
            self.passed.retain(|id, _| alive.contains(id));
        }
        self.window.push_back(m);
        self.window_sum.ttd += m.ttd;
        self.window_sum.tts += m.tts;
        self.window_sum.passages += m.passages;
        self.window_sum.correct += m.correct;
        if self.window.len() > self.window_steps {
            let old = self.window.pop_front().expect("non-empty");
            self.window_sum.ttd -= old.ttd;
            self.window_sum.tts -= old.tts;
            self.window_sum.passages -= old.passages;
            self.window_sum.correct -= old.correct;
        }
        let emit = self.steps.is_multiple_of(self.every_steps);
        self.steps += 1;
        if !emit {
            return Ok(());
        }
        let cells = match cell_values {
            Some((names, values)) => {
                if self.header.cell_value_names.is_empty() {
                    if names.is_empty() {
                        return Err(ReplayError::field("cell_values.names", "is empty"));
                    }
                    self.header.cell_value_names = names.to_vec();
                } else if self.header.cell_value_names != names {
                    return Err(ReplayError::field("cell_values.names", "changed during the run"));
                }
                let want = road.cell_count() * names.len();
                if values.len() != want {
                    return Err(ReplayError::field(
                        "cell_values.values",
                        format!("{} values for {} cells x {} components", values.len(), road.cell_count(), names.len()),
                    ));
                }
                Some(values)
            }
            None => None,
        };
        let n = u32::try_from(self.scratch.len()).map_err(|_| ReplayError::field("vehicles", "more than 2^32"))?;
        encode_frame(&self.header, &self.scratch, cells, &mut self.data);
        let window_s = self.window.len() as f64 * self.header.run.dt_s;
        let f = &mut self.header.frames;
        f.time_s.push(time_s);
        f.vehicles.push(n);
        f.has_cell_values.push(cells.is_some());
        let s = self.window_sum;
        f.speed_kmh.push(if s.tts > 0.0 { 3.6 * s.ttd / s.tts } else { 0.0 });
        let per_lane_h = |n: u32| f64::from(n) / (window_s / 3600.0) / f64::from(road.lanes);
        f.exit_flow_veh_per_lane_h.push(per_lane_h(s.passages));
        f.correct_exit_flow_veh_per_lane_h.push(per_lane_h(s.correct));
        f.misses.push(self.misses);
        Ok(())
    }

    pub fn finish(self) -> Replay {
        Replay { header: self.header, data: self.data }
    }
}
