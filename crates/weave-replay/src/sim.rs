//! Recording from a running [`weave_sim::Simulation`] and rebuilding a replay from a run's
//! `trajectories.csv` (feature `sim`).

use std::path::Path;

use weave_sim::{Controller, Simulation, Vehicle, VehicleKind};

use crate::builder::{ReplayBuilder, ReplayConfig};
use crate::error::ReplayError;
use crate::format::{flags, RoadGeometry, RunInfo, VehicleSample};

/// The geometry header of the simulation's road and fleet.
pub fn road_geometry(spec: &weave_sim::ScenarioSpec) -> RoadGeometry {
    let road = weave_sim::Road::from_spec(&spec.road);
    RoadGeometry {
        lanes: road.lanes,
        auxiliary: road.auxiliary,
        lane_width_m: road.lane_width,
        x_start_m: road.x_start,
        weaving_end_m: road.weaving_end,
        x_end_m: road.x_end,
        cells_per_lane: road.cells_per_lane as u32,
        vehicle_length_m: spec.fleet.length_m,
        vehicle_width_m: spec.fleet.width_m,
    }
}

fn run_info(spec: &weave_sim::ScenarioSpec, controller: &str, seed: u64) -> RunInfo {
    RunInfo {
        scenario: spec.name.clone(),
        controller: controller.to_string(),
        penetration: spec.fleet.penetration,
        seed,
        dt_s: spec.dt_s,
    }
}

fn sample(v: &Vehicle) -> VehicleSample {
    let mut f = 0;
    match v.kind {
        VehicleKind::Cav => f |= flags::CAV,
        VehicleKind::Scripted => f |= flags::SCRIPTED,
        VehicleKind::Hv => {}
    }
    if v.destination == weave_sim::Destination::OffRamp {
        f |= flags::OFF_RAMP;
    }
    if v.origin == weave_sim::Origin::OnRamp {
        f |= flags::ON_RAMP;
    }
    f |= signal_flags(v.turn_signal());
    VehicleSample {
        id: v.id,
        lane: v.lane,
        x: v.state.x,
        y: v.state.y,
        heading: v.state.heading,
        speed: v.state.speed,
        flags: f,
    }
}

fn signal_flags(signal: i8) -> u8 {
    match signal {
        s if s > 0 => flags::SIGNAL_LEFT,
        s if s < 0 => flags::SIGNAL_RIGHT,
        _ => 0,
    }
}

/// Records the measured period (t >= 0) of a simulation, one call per step.
pub struct SimRecorder {
    builder: ReplayBuilder,
    samples: Vec<VehicleSample>,
}

impl SimRecorder {
    /// A recorder for `sim` driven by `controller_name`, with [`ReplayConfig::auto`] unless
    /// `config` is given.
    pub fn new(sim: &Simulation, controller_name: &str, config: Option<ReplayConfig>) -> Result<Self, ReplayError> {
        let spec = sim.spec();
        let config = config.unwrap_or_else(|| ReplayConfig::auto(spec.duration_s, spec.dt_s));
        let builder = ReplayBuilder::new(run_info(spec, controller_name, sim.seed()), road_geometry(spec), &config)?;
        Ok(SimRecorder { builder, samples: Vec::new() })
    }

    /// Add the state after the latest step (ignored during the warm-up).
    pub fn record(&mut self, sim: &Simulation, controller: &dyn Controller) -> Result<(), ReplayError> {
        if sim.time() < -1e-9 {
            return Ok(());
        }
        self.samples.clear();
        self.samples.extend(sim.vehicles().iter().map(sample));
        let cells = controller.cell_values();
        let cells = cells.as_ref().map(|c| (c.names.as_slice(), c.values.as_slice()));
        self.builder.push_step(sim.time(), &self.samples, cells)
    }

    pub fn finish(self) -> crate::Replay {
        self.builder.finish()
    }
}

/// Rebuild a replay from a run's `trajectories.csv` and the scenario it ran (cell values are not
/// in that file, so the heat map stays empty).
pub fn from_trajectories(
    path: &Path,
    spec: &weave_sim::ScenarioSpec,
    controller: &str,
    seed: u64,
    config: Option<ReplayConfig>,
) -> Result<crate::Replay, ReplayError> {
    let err = |reason: String| ReplayError::Trajectories { path: path.to_path_buf(), reason };
    let config = config.unwrap_or_else(|| ReplayConfig::auto(spec.duration_s, spec.dt_s));
    let mut builder = ReplayBuilder::new(run_info(spec, controller, seed), road_geometry(spec), &config)?;
    let mut reader = csv::Reader::from_path(path).map_err(|e| err(e.to_string()))?;
    let headers = reader.headers().map_err(|e| err(e.to_string()))?.clone();
    let want = ["time", "id", "kind", "origin", "destination", "lane", "x", "y", "heading", "speed", "turn_signal"];
    let mut col = [0usize; 11];
    for (k, name) in want.iter().enumerate() {
        col[k] = headers.iter().position(|h| h == *name).ok_or_else(|| err(format!("no column `{name}`")))?;
    }
    let mut step: Vec<VehicleSample> = Vec::new();
    let mut step_time: Option<f64> = None;
    for (row, record) in reader.records().enumerate() {
        let line = row + 2;
        let r = record.map_err(|e| err(format!("line {line}: {e}")))?;
        let get = |k: usize| r.get(col[k]).unwrap_or("");
        let num = |k: usize| -> Result<f64, ReplayError> {
            let s = get(k);
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(format!("line {line}: column `{}`: `{s}` is not a finite number", want[k])))
        };
        let t = num(0)?;
        if let Some(prev) = step_time {
            if (t - prev).abs() > 1e-6 {
                if t < prev {
                    return Err(err(format!("line {line}: time {t} goes back from {prev}")));
                }
                if prev >= -1e-9 {
                    builder.push_step(prev, &step, None)?;
                }
                step.clear();
            }
        }
        step_time = Some(t);
        let mut f = 0;
        match get(2) {
            "hv" => {}
            "cav" => f |= flags::CAV,
            "scripted" => f |= flags::SCRIPTED,
            k => return Err(err(format!("line {line}: column `kind`: unknown kind `{k}`"))),
        }
        match get(3) {
            "mainline" => {}
            "onramp" => f |= flags::ON_RAMP,
            o => return Err(err(format!("line {line}: column `origin`: unknown origin `{o}`"))),
        }
        match get(4) {
            "mainline" => {}
            "offramp" => f |= flags::OFF_RAMP,
            d => return Err(err(format!("line {line}: column `destination`: unknown destination `{d}`"))),
        }
        let signal = num(10)?;
        f |= signal_flags(signal as i8);
        let id = get(1).parse::<u32>().map_err(|_| err(format!("line {line}: column `id`: `{}`", get(1))))?;
        let lane = get(5).parse::<u8>().map_err(|_| err(format!("line {line}: column `lane`: `{}`", get(5))))?;
        step.push(VehicleSample { id, lane, x: num(6)?, y: num(7)?, heading: num(8)?, speed: num(9)?, flags: f });
    }
    if let Some(prev) = step_time {
        if prev >= -1e-9 {
            builder.push_step(prev, &step, None)?;
        }
    }
    Ok(builder.finish())
}
