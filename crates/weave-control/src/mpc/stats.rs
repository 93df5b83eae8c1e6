//! Counters of the MPC controller (reported in `metrics.json`) and its timings (`timings.json`).

use std::collections::BTreeMap;

use weave_mpc::decision::Decision;

use super::exits::ExitPlan;

/// What the controller counted and timed so far.
#[derive(Clone, Debug, Default)]
pub struct MpcStats {
    pub solves: u64,
    pub failures: u64,
    pub fallbacks: u64,
    /// CAV decisions (one per CAV and step).
    pub decisions: u64,
    /// Decisions whose chosen plan relaxes a safe distance by more than `SLACK_USED_M`.
    pub slack_decisions: u64,
    /// Largest safety slack of any chosen plan [m].
    pub max_slack: f64,
    /// Wall time of every QP solve [us].
    pub solve_us: Vec<f64>,
    /// Wall time of every CAV decision (all its QPs) [us].
    pub decision_us: Vec<f64>,
    /// Wall time of the batched prediction per step [us].
    pub predict_us: Vec<f64>,
    /// Wall time per phase of the control step, summed over the run [s]: scenes and
    /// prediction, exit planning (claims, gaps), lane options (neighbour selection and QP data),
    /// decisions (the QPs of all CAVs, in parallel), and the rest (commands, bookkeeping).
    pub phase_s: [f64; 5],
    /// Largest constraint violation of any returned QP solution.
    pub max_violation: f64,
    /// Failed solves by status.
    pub failed_by_status: BTreeMap<String, u64>,
    /// CAV steps spent seeking a gap, opening one, and with a change blocked by another's claim.
    pub seeking_steps: u64,
    pub yielding_steps: u64,
    pub blocked_changes: u64,
    /// Commands capped by the contact guard (`weave` variant).
    pub guarded: u64,
    /// Steps predicted at constant velocity because the predictor does not support the run's
    /// step or the MPC horizon ([`crate::TrajectoryPredictor::supports`]).
    pub predictor_unsupported_steps: u64,
}

/// A chosen plan whose largest safety slack exceeds this uses its slack [m] (the solvers'
/// tolerances leave slacks of about 1e-6 m where none is needed).
pub const SLACK_USED_M: f64 = 0.01;

/// Names of the phases of [`MpcStats::phase_s`] in `timings.json` (`control_<name>_s`).
pub const PHASES: [&str; 5] = ["predict", "exits", "options", "decisions", "commands"];

/// The q-quantile of `v` (0 when empty).
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * q).round() as usize]
}

impl MpcStats {
    /// Count one CAV decision taking `us` microseconds.
    pub(crate) fn add_decision(&mut self, d: &Decision, us: f64) {
        self.solves += u64::from(d.solves);
        self.failures += u64::from(d.failures);
        for st in &d.failed_statuses {
            *self.failed_by_status.entry(format!("{st:?}")).or_default() += 1;
        }
        self.solve_us.extend(&d.solve_us);
        self.decision_us.push(us);
        self.decisions += 1;
    }

    /// Count the safety slack of a chosen plan [m].
    pub(crate) fn add_slack(&mut self, max_slack: f64) {
        self.slack_decisions += u64::from(max_slack > SLACK_USED_M);
        self.max_slack = self.max_slack.max(max_slack);
    }

    /// Count one CAV's exit behaviour.
    pub(crate) fn add_exit(&mut self, p: &ExitPlan) {
        self.seeking_steps += u64::from(p.seeking);
        self.yielding_steps += u64::from(p.yielding);
        self.blocked_changes += u64::from(p.change_blocked);
    }

    /// Wall-clock (name, value) pairs for `timings.json` [us].
    pub fn timing_pairs(&self) -> Vec<(String, f64)> {
        vec![
            ("mpc_solve_us_median".into(), quantile(&self.solve_us, 0.5)),
            ("mpc_solve_us_p99".into(), quantile(&self.solve_us, 0.99)),
            ("mpc_decision_us_median".into(), quantile(&self.decision_us, 0.5)),
            ("mpc_decision_us_p99".into(), quantile(&self.decision_us, 0.99)),
            ("predictor_us_per_step_median".into(), quantile(&self.predict_us, 0.5)),
            ("predictor_us_per_step_p99".into(), quantile(&self.predict_us, 0.99)),
        ]
        .into_iter()
        .chain(PHASES.iter().zip(self.phase_s).map(|(name, v)| (format!("control_{name}_s"), v)))
        .collect()
    }

    /// Counter (name, value) pairs for `metrics.json` (deterministic for a seed).
    pub fn to_pairs(&self) -> Vec<(String, f64)> {
        let share = |n: u64, of: u64| if of > 0 { n as f64 / of as f64 } else { 0.0 };
        [
            ("mpc_solves".to_string(), self.solves as f64),
            ("mpc_failed_solves".into(), self.failures as f64),
            ("mpc_fallbacks".into(), self.fallbacks as f64),
            ("mpc_fallback_share".into(), share(self.fallbacks, self.decisions)),
            ("mpc_slack_decision_share".into(), share(self.slack_decisions, self.decisions)),
            ("mpc_max_slack_m".into(), self.max_slack),
            ("mpc_max_violation".into(), self.max_violation),
            ("mpc_seeking_steps".into(), self.seeking_steps as f64),
            ("mpc_yielding_steps".into(), self.yielding_steps as f64),
            ("mpc_blocked_changes".into(), self.blocked_changes as f64),
            ("mpc_guarded_commands".into(), self.guarded as f64),
            ("predictor_unsupported_steps".into(), self.predictor_unsupported_steps as f64),
        ]
        .into_iter()
        .chain(self.failed_by_status.iter().map(|(k, v)| (format!("mpc_failed_{k}"), *v as f64)))
        .collect()
    }
}
