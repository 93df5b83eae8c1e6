//! The tuned-MPC benchmark (`mpc-tuned`): the MPC with constant weights per CAV share, found by
//! the black-box search of [`crate::tuning`] (`weave study tune-mpc`) and applied inside the
//! weaving zone only, as an upper level applies its weights (a [`BiLevelController`] whose
//! policy is the constant action). It answers how much of a learned upper level's gain static
//! tuning already gives.
//!
//! A tuned set is a folder with the search's `tuned.toml` (the winners, one `[[rate]]` per
//! share) as `weights.toml`, and its settings `tune.toml` (the environment the weights acted
//! through: cell count, upper-level period, the MPC's settings). The shipped set
//! (`crates/weave-experiments/models/mpc-tuned/`) is compiled in; `--policy DIR` names another.
//! A scenario's CAV share picks the tuned share nearest to it (the lower one on a tie): shares
//! outside the searched ones take the nearest end's weights, which the card says.

use std::path::Path;

use serde::Deserialize;
use weave_control::upper::WEIGHTS_PER_CELL;
use weave_control::{BiLevelController, ControllerKind, FixedWeights, MpcController, TrajectoryPredictor};
use weave_sim::ScenarioSpec;

use crate::error::{ExperimentError, Result};
use crate::setup::serves;
use crate::tuning::TuneSpec;

/// The file of the winners in a tuned set's folder.
pub const WEIGHTS: &str = "weights.toml";
/// The file of the search's settings in a tuned set's folder.
pub const SETTINGS: &str = "tune.toml";

/// The winners of one CAV share, as `weave study tune-mpc` writes them.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TunedRate {
    pub penetration: f64,
    /// The action: the log10 multipliers of the conventional weights (effort, exit_x, exit_y,
    /// vel, acc).
    pub log10_multipliers: [f32; WEIGHTS_PER_CELL],
    pub effort: f64,
    pub exit_x: f64,
    pub exit_y: f64,
    pub vel: f64,
    pub acc: f64,
    /// The winner's paired correct-exit-flow gain over the conventional weights on the
    /// confirmation seeds, and its 95 % interval [veh/(lane h)].
    pub confirm_gain_veh_per_lane_h: f64,
    pub confirm_low: f64,
    pub confirm_high: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WeightsFile {
    rate: Vec<TunedRate>,
}

/// A tuned set: the winners per share and the settings they were found with.
#[derive(Clone, Debug)]
pub struct TunedMpc {
    pub rates: Vec<TunedRate>,
    pub search: TuneSpec,
}

/// The shipped set's two files, compiled in (`card.md` beside them says how they were made).
const SHIPPED: Option<(&str, &str)> =
    Some((include_str!("../models/mpc-tuned/weights.toml"), include_str!("../models/mpc-tuned/tune.toml")));

impl TunedMpc {
    /// Read a set from the texts of its two files (`origin` names them in errors); every share's
    /// multipliers must lie in [-1, 1] and the shares must be distinct shares in [0, 1].
    pub fn parse(weights: &str, settings: &str, origin: &Path) -> Result<Self> {
        let bad = |file: &str, why: String| ExperimentError::Parse { path: origin.join(file), why };
        let w: WeightsFile = toml::from_str(weights).map_err(|e| bad(WEIGHTS, e.to_string()))?;
        let search: TuneSpec = toml::from_str(settings).map_err(|e| bad(SETTINGS, e.to_string()))?;
        search.validate().map_err(|(f, why)| bad(SETTINGS, format!("{f}: {why}")))?;
        if w.rate.is_empty() {
            return Err(bad(WEIGHTS, "rate: no tuned share".into()));
        }
        for (i, r) in w.rate.iter().enumerate() {
            if !(0.0..=1.0).contains(&r.penetration) {
                return Err(bad(WEIGHTS, format!("rate[{i}].penetration: {} is not a share in [0, 1]", r.penetration)));
            }
            if let Some(a) = r.log10_multipliers.iter().find(|a| !(a.is_finite() && a.abs() <= 1.0)) {
                return Err(bad(WEIGHTS, format!("rate[{i}].log10_multipliers: {a} is outside [-1, 1]")));
            }
            if w.rate[..i].iter().any(|q| (q.penetration - r.penetration).abs() < 1e-9) {
                return Err(bad(WEIGHTS, format!("rate[{i}].penetration: {} is tuned twice", r.penetration)));
            }
        }
        Ok(Self { rates: w.rate, search })
    }

    /// The set in folder `dir`.
    pub fn from_dir(dir: &Path) -> Result<Self> {
        let read = |f: &str| {
            let p = dir.join(f);
            std::fs::read_to_string(&p).map_err(|e| ExperimentError::io(&p, e))
        };
        Self::parse(&read(WEIGHTS)?, &read(SETTINGS)?, dir)
    }

    /// The shipped set.
    pub fn shipped() -> Result<Self> {
        let (w, s) = SHIPPED.ok_or_else(|| ExperimentError::Controller {
            name: ControllerKind::MpcTuned.name().into(),
            why: "no tuned weights are shipped: run `weave study tune-mpc` and pass its output folder with `--policy DIR`"
                .into(),
        })?;
        Self::parse(w, s, &crate::shipped::source_dir(ControllerKind::MpcTuned.name()))
    }

    /// Whether a set is shipped.
    pub fn is_shipped() -> bool {
        SHIPPED.is_some()
    }

    /// The texts that decide the set's behaviour (for a run's fingerprint).
    pub fn shipped_texts() -> Option<(&'static str, &'static str)> {
        SHIPPED
    }

    /// The tuned share nearest to `penetration` (the lower one on a tie).
    pub fn pick(&self, penetration: f64) -> &TunedRate {
        let mut best = &self.rates[0];
        for r in &self.rates[1..] {
            let (d, db) = ((r.penetration - penetration).abs(), (best.penetration - penetration).abs());
            if d < db - 1e-12 || ((d - db).abs() <= 1e-12 && r.penetration < best.penetration) {
                best = r;
            }
        }
        best
    }

    /// The tuned MPC for a run of `spec`: the MPC of the search's settings (its solver replaced
    /// by `solver` when given) under a constant upper level with the weights of the share nearest
    /// the scenario's, on the search's cell count. Returns the controller and `spec` with that
    /// cell count.
    pub fn controller(
        &self,
        predictor: Box<dyn TrajectoryPredictor>,
        solver: Option<weave_mpc::SolverKind>,
        mut spec: ScenarioSpec,
    ) -> Result<(Box<dyn weave_control::Controller>, ScenarioSpec)> {
        let name = ControllerKind::MpcTuned.name();
        let err = |why: String| ExperimentError::Controller { name: name.into(), why };
        let env = self.search.env;
        spec.road.cells_per_lane = env.cells_per_lane;
        spec.validate()?;
        let cells = weave_sim::Road::from_spec(&spec.road).cell_count();
        let rate = self.pick(spec.fleet.penetration);
        let mut mpc = env.mpc;
        if let Some(s) = solver {
            mpc.solver = s;
        }
        serves(&*predictor, mpc.config.horizon, &spec).map_err(err)?;
        let lower: weave_control::upper::LowerLevel = MpcController::new(mpc, predictor).into();
        let policy = FixedWeights::tiled(name, cells, &rate.log10_multipliers);
        let c = BiLevelController::new(name, lower, env.upper, Some(Box::new(policy)))
            .map_err(|e| err(format!("upper.{}: {}", e.field, e.why)))?;
        Ok((Box::new(c), spec))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rate(p: f64, a: f32) -> String {
        format!(
            "[[rate]]\npenetration = {p}\nlog10_multipliers = [{a}, 0.0, 0.0, 0.0, 0.0]\neffort = 1.0\nexit_x = 1.0\n\
             exit_y = 1.0\nvel = 1.0\nacc = 1.0\nconfirm_gain_veh_per_lane_h = 1.0\nconfirm_low = nan\nconfirm_high = nan\n"
        )
    }

    fn settings() -> String {
        toml::to_string(&TuneSpec::default()).unwrap()
    }

    #[test]
    fn the_nearest_tuned_share_is_picked_and_a_tie_takes_the_lower() {
        let w = [rate(0.4, 0.1), rate(0.6, 0.2), rate(0.8, 0.3)].concat();
        let t = TunedMpc::parse(&w, &settings(), Path::new("x")).unwrap();
        let pick = |p: f64| t.pick(p).penetration;
        assert_eq!(pick(0.2), 0.4);
        assert_eq!(pick(0.45), 0.4);
        assert_eq!(pick(0.5), 0.4);
        assert_eq!(pick(0.6), 0.6);
        assert_eq!(pick(1.0), 0.8);
    }

    #[test]
    fn a_bad_set_is_refused_naming_the_field() {
        let err = |w: &str| TunedMpc::parse(w, &settings(), Path::new("x")).unwrap_err().to_string();
        assert!(err(&rate(0.4, 1.5)).contains("rate[0].log10_multipliers"), "{}", err(&rate(0.4, 1.5)));
        assert!(err(&rate(1.4, 0.0)).contains("rate[0].penetration"));
        assert!(err(&[rate(0.4, 0.0), rate(0.4, 0.1)].concat()).contains("rate[1].penetration: 0.4 is tuned twice"));
        assert!(err("").contains("no tuned share") || err("").contains("rate"));
        assert!(err(&rate(0.4, 0.0).replace("acc = 1.0", "acc = 1.0\nextra = 2")).contains("extra"));
    }
}
