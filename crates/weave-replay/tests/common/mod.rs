//! Shared by the replay tests: a short mixed-traffic run recorded with synthetic cell values.

#![allow(dead_code)]

use weave_control::Hdm;
use weave_replay::sim::SimRecorder;
use weave_replay::{Replay, ReplayConfig};
use weave_sim::{CellValues, Command, Controller, ScenarioSpec, Simulation, WorldView};

/// HDM driving plus per-cell values that vary in space and time, standing in for an upper level.
pub struct WithCells {
    pub inner: Hdm,
    pub cells: usize,
    pub time: f64,
}

impl Controller for WithCells {
    fn name(&self) -> &str {
        "hdm-with-cells"
    }

    fn control(&mut self, view: &WorldView<'_>, cavs: &[usize], out: &mut [Command]) {
        self.time = view.time;
        self.inner.control(view, cavs, out);
    }

    fn cell_values(&self) -> Option<CellValues> {
        let mut values = Vec::with_capacity(2 * self.cells);
        for c in 0..self.cells {
            values.push(c as f64 + self.time / 10.0);
            values.push(-(c as f64));
        }
        Some(CellValues { names: vec!["w_speed".into(), "w_exit".into()], values })
    }
}

/// The Basel scenario at 50 % CAVs for `duration_s` after a 120 s warm-up, recorded.
pub fn recorded_run(duration_s: f64, with_cells: bool, config: Option<ReplayConfig>) -> (Simulation, Replay) {
    let mut spec = ScenarioSpec::basel();
    spec.fleet.penetration = 0.5;
    spec.duration_s = duration_s;
    spec.warmup_s = 120.0;
    let mut sim = Simulation::new(spec, 7).expect("valid scenario");
    let cells = sim.road().cell_count();
    let mut hdm = Hdm;
    let mut wc = WithCells { inner: Hdm, cells, time: 0.0 };
    let controller: &mut dyn Controller = if with_cells { &mut wc } else { &mut hdm };
    let mut rec = SimRecorder::new(&sim, controller.name(), config).expect("valid recorder");
    while !sim.finished() {
        sim.step(controller);
        rec.record(&sim, controller).expect("recorded");
    }
    (sim, rec.finish())
}
