//! The HLC controller: every CAV follows by IDM, decides on lane changes every decision period
//! (all CAVs at the same instants), and the candidates are coordinated before they start.

use weave_sim::driver::{continuing_change, drive};
use weave_sim::idm::IdmParams;
use weave_sim::{Command, Controller, WorldView};

use super::config::HlcConfig;
use super::coordination::grant;
use super::decision::{choose, Candidate};
use crate::upper::CellHlcParams;

/// Harmonious lane changing with fixed parameters and local information (HLC-L).
#[derive(Clone, Debug)]
pub struct HlcController {
    config: HlcConfig,
    /// Per CAV of the current step: its target lane (None: keep), urgency and IDM parameters.
    drives: Vec<(Option<u8>, f64, IdmParams)>,
    candidates: Vec<Candidate>,
    decisions: u64,
    started: u64,
    deferred: u64,
    /// Per-cell decision parameters set by an upper level (HLC-G); None: `config.params`.
    cell_params: Option<CellHlcParams>,
}

impl HlcController {
    /// An HLC-L controller; `config` must pass [`HlcConfig::validate`].
    pub fn new(config: HlcConfig) -> Self {
        Self {
            config,
            drives: Vec::new(),
            candidates: Vec::new(),
            decisions: 0,
            started: 0,
            deferred: 0,
            cell_params: None,
        }
    }

    /// Decision parameters per weaving-zone cell from an upper level (HLC-G): a CAV in a cell
    /// decides with its cell's, a CAV outside the zone with `config.params`.
    pub fn set_cell_params(&mut self, params: Option<CellHlcParams>) {
        self.cell_params = params;
    }

    pub fn config(&self) -> &HlcConfig {
        &self.config
    }

    /// Whether the CAVs decide at this step: every decision period, all at once.
    fn decision_step(&self, view: &WorldView<'_>) -> bool {
        let every = (self.config.decision_period_s / view.dt).round().max(1.0) as u64;
        view.step.is_multiple_of(every)
    }
}

impl Controller for HlcController {
    fn name(&self) -> &str {
        "hlc-l"
    }

    fn control(&mut self, view: &WorldView<'_>, cavs: &[usize], out: &mut [Command]) {
        let cfg = self.config;
        let cav_idm = cfg.idm.params(view.road.speed_limit);
        let deciding = self.decision_step(view);
        self.drives.clear();
        self.candidates.clear();
        for &slot in cavs {
            let me = &view.vehicles[slot];
            let params =
                self.cell_params.as_ref().and_then(|c| c.at(view.road, me.lane, me.state.x)).unwrap_or(cfg.params);
            let (u, p) = cfg.driving(&params, view.road, me);
            let target = if me.target_lane.is_some() {
                continuing_change(view, me)
            } else {
                if deciding && view.time - me.last_change_end >= cfg.cooldown_s {
                    self.decisions += 1;
                    if let Some(c) = choose(view, slot, &cfg, &params, &p, &cav_idm, u) {
                        self.candidates.push(c);
                    }
                }
                None
            };
            self.drives.push((target, u, p));
        }
        let granted =
            if cfg.coordination { grant(&self.candidates, cfg.sensing_range_m) } else { self.candidates.clone() };
        self.deferred += (self.candidates.len() - granted.len()) as u64;
        self.started += granted.len() as u64;
        let mut g = granted.iter().peekable();
        for ((&slot, o), &(mut target, u, p)) in cavs.iter().zip(out.iter_mut()).zip(&self.drives) {
            // Candidates are pushed in the order of `cavs`, and `grant` keeps that order.
            if let Some(c) = g.next_if(|c| c.slot == slot) {
                target = Some(c.target);
            }
            *o = drive(view, slot, &p, u, target, cfg.yields);
        }
    }

    fn stats(&self) -> Vec<(String, f64)> {
        vec![
            ("hlc_decisions".into(), self.decisions as f64),
            ("hlc_changes_started".into(), self.started as f64),
            ("hlc_changes_deferred".into(), self.deferred as f64),
        ]
    }
}
