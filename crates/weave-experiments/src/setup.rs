//! The setup the CLI, the experiments and the Python package share: scenarios by name or path
//! with overrides, the HV predictor by name, and [`build_controller`], the one factory of
//! controllers (by [`ControllerKind`]).

use std::path::Path;

use weave_control::{ControllerKind, ControllerSettings, TrajectoryPredictor};
use weave_sim::ScenarioSpec;

use crate::error::{ExperimentError, Result};

/// The built-in peak scenario (10 minutes at the peak demand after a 2-minute warm-up).
pub const BASEL_PEAK_TOML: &str = weave_sim::spec::BASEL_PEAK_TOML;

/// Built-in scenarios by name.
pub const BUILT_IN_SCENARIOS: &[&str] = &["basel", "basel-peak"];

/// The scenario called `name` (built in: `basel`, `basel-peak`) or read from the file `name`.
pub fn scenario(name: &str) -> Result<ScenarioSpec> {
    match name {
        "basel" => Ok(ScenarioSpec::basel()),
        "basel-peak" => Ok(ScenarioSpec::from_toml(BASEL_PEAK_TOML)?),
        path => Ok(ScenarioSpec::from_file(Path::new(path))?),
    }
}

/// Overrides applied to a scenario before a run, each checked by the scenario's validation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overrides {
    /// CAV penetration rate in [0, 1].
    pub penetration: Option<f64>,
    /// Measured duration after the warm-up [s].
    pub duration_s: Option<f64>,
    /// Warm-up before the measured period [s].
    pub warmup_s: Option<f64>,
    /// A constant total demand over the whole run, warm-up included [veh/h].
    pub demand_veh_h: Option<f64>,
    /// Cells per lane of the weaving zone.
    pub cells_per_lane: Option<u16>,
    /// The upper-level period [s] of a run with a trained upper level: with `cells_per_lane`
    /// it picks the policy trained for that setting ([`policy_for_setting`]). Not a scenario
    /// field; `None` is the shipped policy's period.
    pub upper_period_s: Option<f64>,
    /// A factor on every bin of the demand and on the warm-up's (after `demand_veh_h`).
    pub demand_scale: Option<f64>,
    /// A factor on the weaving share of the demand (the two weaving movements, mainline to
    /// off-ramp and on-ramp to mainline); the two others share the rest in their proportion.
    pub weaving_scale: Option<f64>,
}

/// `spec` with `o` applied and validated.
pub fn apply(mut spec: ScenarioSpec, o: &Overrides) -> Result<ScenarioSpec> {
    if let Some(p) = o.penetration {
        spec.fleet.penetration = p;
    }
    if let Some(d) = o.duration_s {
        spec.duration_s = d;
    }
    if let Some(w) = o.warmup_s {
        spec.warmup_s = w;
    }
    if let Some(q) = o.demand_veh_h {
        if let Some(d) = spec.demand.as_mut() {
            d.total_veh_h = vec![q];
            d.warmup_veh_h = Some(q);
        }
    }
    if let Some(c) = o.cells_per_lane {
        spec.road.cells_per_lane = c;
    }
    if let Some(s) = o.demand_scale {
        if let Some(d) = spec.demand.as_mut() {
            d.total_veh_h.iter_mut().for_each(|q| *q *= s);
            d.warmup_veh_h = d.warmup_veh_h.map(|q| q * s);
        }
    }
    if let Some(s) = o.weaving_scale {
        if let Some(d) = spec.demand.as_mut() {
            let od = &mut d.od;
            let (weaving, other) = (od.fr + od.rf, od.ff + od.rr);
            let rest = 1.0 - s * weaving;
            if !(s > 0.0 && rest >= 0.0 && other > 0.0) {
                return Err(ExperimentError::Invalid {
                    path: "overrides".into(),
                    field: "weaving_scale".into(),
                    why: format!("{s} times the weaving share {weaving} leaves no valid split"),
                });
            }
            od.fr *= s;
            od.rf *= s;
            od.ff *= rest / other;
            od.rr *= rest / other;
        }
    }
    spec.validate()?;
    Ok(spec)
}

/// The HV trajectory predictor called `name`: `cv` (constant velocity) or `evolve` (the shipped
/// model, or the model folder `model_dir`).
pub fn predictor(name: &str, model_dir: Option<&Path>) -> Result<Box<dyn TrajectoryPredictor>> {
    match name {
        "cv" => Ok(Box::new(weave_control::ConstantVelocity)),
        "evolve" => {
            let p = match model_dir {
                Some(d) => weave_predict::learned::LearnedPredictor::from_dir(d)?,
                None => weave_predict::learned::LearnedPredictor::shipped()?,
            };
            Ok(Box::new(p))
        }
        other => Err(ExperimentError::UnknownPredictor(other.into())),
    }
}

/// Whether `predictor` serves an MPC of `horizon` steps on scenario `spec` (its step and its
/// road); the error says what to do instead.
pub fn serves(
    predictor: &dyn TrajectoryPredictor,
    horizon: usize,
    spec: &ScenarioSpec,
) -> std::result::Result<(), String> {
    predictor
        .serves(horizon, spec.dt_s, &spec.road)
        .map_err(|why| format!("{why}: use the constant-velocity predictor (`--predictor cv`) for this scenario"))
}

/// The controller `kind` (one without an upper level) for a run of `spec`, with `settings`; the
/// MPC gets `predictor`, which must serve the scenario's step and the MPC horizon.
pub fn controller(
    kind: ControllerKind,
    settings: &ControllerSettings,
    predictor: Box<dyn TrajectoryPredictor>,
    spec: &ScenarioSpec,
) -> Result<Box<dyn weave_control::Controller>> {
    let err = |why: String| ExperimentError::Controller { name: kind.name().into(), why };
    if kind == ControllerKind::Mpc {
        // A learned predictor knows one step, horizon and road; refuse a scenario it cannot
        // serve rather than predict at constant velocity (or nonsense) without saying so.
        serves(&*predictor, settings.mpc.config.horizon, spec).map_err(err)?;
    }
    weave_control::build_from(kind, settings, predictor).map_err(err)
}

/// What a controller is built from besides its kind and the scenario.
#[derive(Clone, Copy, Debug)]
pub struct ControllerSource<'a> {
    /// Settings of the controllers without an upper level (a trained one runs over the lower
    /// level's settings of its policy card).
    pub settings: &'a ControllerSettings,
    /// The MPC's HV predictor: `evolve` or `cv` ([`predictor`]), and the model folder of
    /// `evolve` (default the shipped one).
    pub predictor: &'a str,
    pub predictor_model: Option<&'a Path>,
    /// The policy folder of a controller with an upper level, or the tuned set's folder of
    /// `mpc-tuned` ([`crate::tuned_mpc`]); default the shipped one.
    pub policy: Option<&'a Path>,
    /// The QP solver of the MPC under a trained upper level (default the card's).
    pub solver: Option<weave_mpc::SolverKind>,
}

/// The one place that builds a controller for a run (the CLI, the Python package and the runner
/// call it): the HV predictor when the lower level is the MPC (constant velocity otherwise, where
/// nothing reads it), then the controller, with its trained policy when it has an upper level.
/// Returns the controller and `spec` (with the policy's cell count for a trained one).
pub fn build_controller(
    kind: ControllerKind,
    source: &ControllerSource<'_>,
    spec: ScenarioSpec,
) -> Result<(Box<dyn weave_control::Controller>, ScenarioSpec)> {
    let predictor: Box<dyn TrajectoryPredictor> = if kind.uses_mpc() {
        predictor(source.predictor, source.predictor_model)?
    } else {
        Box::new(weave_control::ConstantVelocity)
    };
    if kind == ControllerKind::MpcTuned {
        let tuned = match source.policy {
            Some(dir) => crate::tuned_mpc::TunedMpc::from_dir(dir)?,
            None => crate::tuned_mpc::TunedMpc::shipped()?,
        };
        tuned.controller(predictor, source.solver, spec)
    } else if kind.has_upper() {
        bilevel(kind, source.solver, predictor, spec, source.policy)
    } else {
        Ok((controller(kind, source.settings, predictor, &spec)?, spec))
    }
}

/// The folder of the policies of `name` trained for other settings than the shipped one's
/// (`crates/weave-experiments/models/<name>/settings/<setting>/` of the source tree, for the
/// sensitivity experiment, which runs from a checkout).
pub fn settings_dir(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models").join(name).join(SETTINGS)
}

/// The setting the shipped policy of `name` was trained for: its cells per lane and its
/// upper-level period [s] (from its card), or None when none is shipped.
pub fn shipped_policy_setting(name: &str) -> Option<(u16, f64)> {
    card_setting(&crate::shipped::card(name)?, name)
}

/// The setting of the policy in `dir` (cells per lane, upper-level period [s]), when its card
/// is readable and is a policy of controller `name`.
fn policy_setting(dir: &Path, name: &str) -> Option<(u16, f64)> {
    card_setting(&weave_rl::PolicyCard::read(dir).ok()?, name)
}

fn card_setting(card: &weave_rl::PolicyCard, name: &str) -> Option<(u16, f64)> {
    if card.controller != name {
        return None;
    }
    let env: weave_env::EnvConfig = serde_json::from_value(card.env.clone()).ok()?;
    Some((env.cells_per_lane, env.upper.period_s))
}

/// The folder below a policy's that holds the policies trained for other settings.
const SETTINGS: &str = "settings";

/// Where the policy of a setting is.
#[derive(Clone, Debug, PartialEq)]
pub enum PolicyAt {
    /// The shipped one (compiled in).
    Shipped,
    /// A policy folder.
    Folder(std::path::PathBuf),
}

/// The policy of `name` trained for `cells` cells per lane and an upper-level period of
/// `period_s` [s]: the shipped policy when it has that setting, else the first folder (in name
/// order) below [`settings_dir`] whose card says so; None when none has.
pub fn policy_for_setting(name: &str, cells: u16, period_s: f64) -> Option<PolicyAt> {
    find_policy(shipped_policy_setting(name), &settings_dir(name), name, cells, period_s)
}

/// [`policy_for_setting`] with the shipped policy's setting `shipped` and the settings folders
/// below `settings`.
fn find_policy(
    shipped: Option<(u16, f64)>,
    settings: &Path,
    name: &str,
    cells: u16,
    period_s: f64,
) -> Option<PolicyAt> {
    let fits = |s: (u16, f64)| s.0 == cells && (s.1 - period_s).abs() < 1e-9;
    if shipped.is_some_and(fits) {
        return Some(PolicyAt::Shipped);
    }
    let mut dirs: Vec<std::path::PathBuf> =
        std::fs::read_dir(settings).ok()?.filter_map(|e| e.ok().map(|e| e.path())).filter(|d| d.is_dir()).collect();
    dirs.sort();
    dirs.into_iter().find(|d| policy_setting(d, name).is_some_and(fits)).map(PolicyAt::Folder)
}

/// The controller `name` with a trained upper level (`bilevel-g`, `bilevel-l` over the MPC,
/// `hlc-g` over HLC) and the policy in `policy_dir` (default: the shipped one), over the lower
/// level's settings it was trained with (the MPC's solver replaced by `solver` when given; the MPC
/// predicts HVs with `predictor`). Returns the controller and `spec` with
/// the policy's cell count.
pub fn bilevel(
    kind: ControllerKind,
    solver: Option<weave_mpc::SolverKind>,
    predictor: Box<dyn TrajectoryPredictor>,
    mut spec: ScenarioSpec,
    policy_dir: Option<&Path>,
) -> Result<(Box<dyn weave_control::Controller>, ScenarioSpec)> {
    let name = kind.name();
    let err = |why: String| ExperimentError::Controller { name: name.into(), why };
    if !kind.has_upper() {
        return Err(err("has no upper level (no policy to load)".into()));
    }
    let (policy, dir) = match policy_dir {
        Some(dir) => {
            if !dir.join(weave_rl::card::CARD).exists() {
                return Err(err(format!(
                    "no policy in {}: train one with `weave train upper --controller {name} --out DIR` and pass `--policy DIR`",
                    dir.display()
                )));
            }
            (weave_rl::PpoPolicy::load(dir)?, dir.to_path_buf())
        }
        None => (crate::shipped::policy(name)?, crate::shipped::source_dir(name)),
    };
    let card = policy.card().clone();
    if card.controller != name {
        return Err(err(format!("{} holds a `{}` policy", dir.display(), card.controller)));
    }
    let env: weave_env::EnvConfig = serde_json::from_value(card.env.clone())
        .map_err(|e| err(format!("{}: env: {e}", dir.join(weave_rl::card::CARD).display())))?;
    spec.road.cells_per_lane = env.cells_per_lane;
    spec.validate()?;
    let road = weave_sim::Road::from_spec(&spec.road);
    if road.cell_count() != card.layout.cells() {
        return Err(err(format!(
            "the policy knows {} cells, the scenario's road has {}",
            card.layout.cells(),
            road.cell_count()
        )));
    }
    env.upper.steps_per_period(spec.dt_s).map_err(|e| err(format!("upper.{}: {}", e.field, e.why)))?;
    let lower: weave_control::upper::LowerLevel = match env.lower {
        weave_env::LowerKind::Mpc => {
            let mut mpc = env.mpc;
            if let Some(s) = solver {
                mpc.solver = s;
            }
            serves(&*predictor, mpc.config.horizon, &spec).map_err(err)?;
            weave_control::MpcController::new(mpc, predictor).into()
        }
        weave_env::LowerKind::Hlc => weave_control::HlcController::new(env.hlc).into(),
    };
    let c = weave_control::BiLevelController::new(name, lower, env.upper, Some(Box::new(policy)))
        .map_err(|e| err(format!("upper.{}: {}", e.field, e.why)))?;
    Ok((Box::new(c), spec))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A copy of the shipped Bi-Level-G card in `dir` with another controller name, cell count
    /// and period (only the card is read to find a policy).
    fn card(dir: &Path, controller: &str, cells: u16, period_s: f64) {
        let mut v: serde_json::Value = serde_json::from_str(crate::shipped::card_text("bilevel-g").unwrap()).unwrap();
        v["controller"] = controller.into();
        v["env"]["cells_per_lane"] = cells.into();
        v["env"]["upper"]["period_s"] = period_s.into();
        std::fs::create_dir_all(dir).unwrap();
        std::fs::write(dir.join(weave_rl::card::CARD), serde_json::to_vec(&v).unwrap()).unwrap();
    }

    #[test]
    fn the_policy_of_a_setting_is_the_shipped_one_or_the_settings_folder_that_fits() {
        let root = std::env::temp_dir().join(format!("weave-setup-policies-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        card(&root.join("c5-t1"), "bilevel-g", 5, 1.0);
        card(&root.join("c20-t0.2"), "bilevel-g", 20, 0.2);
        // A card of another controller is never taken, even with the setting asked for.
        card(&root.join("a-other"), "bilevel-l", 40, 1.0);
        let find = |c, t| find_policy(Some((20, 1.0)), &root, "bilevel-g", c, t);
        assert_eq!(find(20, 1.0), Some(PolicyAt::Shipped));
        assert_eq!(find(5, 1.0), Some(PolicyAt::Folder(root.join("c5-t1"))));
        assert_eq!(find(20, 0.2), Some(PolicyAt::Folder(root.join("c20-t0.2"))));
        assert_eq!(find(40, 1.0), None);
        assert_eq!(find(5, 2.0), None);
        // Without a shipped policy only the folders count.
        assert_eq!(find_policy(None, &root, "bilevel-g", 20, 1.0), None);
        let _ = std::fs::remove_dir_all(&root);
    }
}
