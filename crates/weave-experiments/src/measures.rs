//! The measures the tables report, by their key in `metrics.json` ([`weave_sim::Metrics`]).

/// One measure of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measure {
    /// Key in `metrics.json`.
    pub key: &'static str,
    /// Column label of the markdown tables.
    pub label: &'static str,
    /// Decimals shown.
    pub digits: usize,
    /// Whether a higher value is better (for the reading of a paired difference).
    pub higher_is_better: bool,
}

pub const SPEED: Measure =
    Measure { key: "space_mean_speed_kmh", label: "speed km/h", digits: 1, higher_is_better: true };
pub const EXIT_FLOW: Measure =
    Measure { key: "exit_flow_veh_per_lane_h", label: "exit flow veh/(lane h)", digits: 0, higher_is_better: true };
pub const CORRECT_EXIT_FLOW: Measure = Measure {
    key: "correct_exit_flow_veh_per_lane_h",
    label: "correct-exit flow veh/(lane h)",
    digits: 0,
    higher_is_better: true,
};
pub const TIME_SPENT: Measure =
    Measure { key: "total_time_spent_veh_h", label: "total time spent veh h", digits: 1, higher_is_better: false };
pub const DELAY: Measure =
    Measure { key: "total_delay_veh_h", label: "delay veh h", digits: 1, higher_is_better: false };
pub const MISSES: Measure = Measure { key: "misses", label: "misses", digits: 1, higher_is_better: false };
pub const MISSES_HV: Measure = Measure { key: "misses_hv", label: "HV misses", digits: 1, higher_is_better: false };
pub const MISSES_CAV: Measure = Measure { key: "misses_cav", label: "CAV misses", digits: 1, higher_is_better: false };
pub const BREAKDOWN: Measure = Measure { key: "breakdown", label: "breakdown", digits: 2, higher_is_better: false };

/// The measures of the paired comparisons, in the order of the tables.
pub const COMPARED: [Measure; 5] = [CORRECT_EXIT_FLOW, EXIT_FLOW, SPEED, TIME_SPENT, MISSES];

/// The surrogate safety and comfort measures (`weave_sim::safety`) and the MPC's slack use and
/// fallbacks, as (key, label, decimals, scale): the shares are shown in percent.
pub const SAFETY: [(&str, &str, usize, f64); 9] = [
    ("ttc_below_1_5s_share_cav", "CAV TTC < 1.5 s %", 2, 100.0),
    ("ttc_below_1_5s_share_hv", "HV TTC < 1.5 s %", 2, 100.0),
    ("ttc_below_3s_share_cav", "CAV TTC < 3 s %", 2, 100.0),
    ("ttc_below_3s_share_hv", "HV TTC < 3 s %", 2, 100.0),
    ("hard_brakes_cav", "CAV hard brakes", 1, 1.0),
    ("hard_brakes_hv", "HV hard brakes", 1, 1.0),
    ("cav_jerk_abs_p99_mps3", "CAV abs jerk p99 m/s^3", 2, 1.0),
    ("mpc_slack_decision_share", "MPC slack used %", 2, 100.0),
    ("mpc_fallbacks", "MPC fallbacks", 1, 1.0),
];

/// The metrics of each run in `runs.csv`, after the columns that name the run.
pub const RUN_COLUMNS: [&str; 26] = [
    "space_mean_speed_kmh",
    "exit_flow_veh_per_lane_h",
    "correct_exit_flow_veh_per_lane_h",
    "misses",
    "misses_hv",
    "misses_cav",
    "weaving_vehicles",
    "collisions",
    "queued_end",
    "total_time_spent_veh_h",
    "queue_time_spent_veh_h",
    "total_delay_veh_h",
    "breakdown",
    "breakdown_time_s",
    "congested_minutes",
    "ttc_below_1_5s_share_cav",
    "ttc_below_1_5s_share_hv",
    "ttc_below_3s_share_cav",
    "ttc_below_3s_share_hv",
    "hard_brakes_cav",
    "hard_brakes_hv",
    "cav_jerk_abs_p99_mps3",
    "mpc_slack_decision_share",
    "mpc_max_slack_m",
    "mpc_fallbacks",
    "mpc_fallback_share",
];
