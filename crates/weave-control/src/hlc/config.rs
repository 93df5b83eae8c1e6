//! Settings of the HLC controller with their documented defaults and `validate()`.
//!
//! The three parameters the upper level of HLC-G adapts per cell are in [`HlcParams`]; the rest
//! is [`HlcConfig`]. Both read from TOML (`[hlc]` tables of experiment files) with every default
//! in the `Default` impls below and unknown keys rejected.

use serde::{Deserialize, Serialize};
use weave_mpc::setting_error::check;
use weave_mpc::SettingError;
use weave_sim::idm::IdmParams;

/// The parameters of the harmonious lane-change decision that HLC-G's upper level sets per cell.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HlcParams {
    /// Harmony weight eta of the predicted change of the local mean speed [-] (1.0). 0 makes the
    /// decision MOBIL's.
    pub harmony_weight: f64,
    /// Incentive threshold Delta a_th a change must exceed [m/s^2] (0.15, the middle of the
    /// default human drivers' range).
    pub threshold: f64,
    /// Urgency distance D per lane change still to make [m] (400, as the default human drivers).
    pub urgency_distance_m: f64,
}

impl Default for HlcParams {
    fn default() -> Self {
        Self { harmony_weight: 1.0, threshold: 0.15, urgency_distance_m: 400.0 }
    }
}

/// IDM car-following parameters of the HLC CAVs; their desired speed is the road's speed limit,
/// as for the MPC CAVs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CavIdmSpec {
    /// Desired time gap T [s] (0.6, the leader time gap tau_l of the MPC CAVs).
    pub time_gap_s: f64,
    /// Minimum gap s_0 [m] (2).
    pub min_gap_m: f64,
    /// Maximum acceleration a [m/s^2] (2.5).
    pub max_accel: f64,
    /// Comfortable deceleration b [m/s^2] (2).
    pub comfort_decel: f64,
    /// Acceleration exponent delta [-] (4).
    pub delta: f64,
    /// For tests only: added to the desired speed [m/s] (0). It is left out of the settings'
    /// TOML, so a test can change the controller's behaviour the way a code change does, without
    /// changing its settings (the behaviour digest of the experiment runner must notice).
    #[serde(skip)]
    #[doc(hidden)]
    pub test_speed_offset_mps: f64,
}

impl Default for CavIdmSpec {
    fn default() -> Self {
        Self {
            time_gap_s: 0.6,
            min_gap_m: 2.0,
            max_accel: 2.5,
            comfort_decel: 2.0,
            delta: 4.0,
            test_speed_offset_mps: 0.0,
        }
    }
}

impl CavIdmSpec {
    /// The IDM parameters with desired speed `v0` [m/s].
    pub fn params(&self, v0: f64) -> IdmParams {
        IdmParams {
            desired_speed: v0 + self.test_speed_offset_mps,
            time_gap: self.time_gap_s,
            min_gap: self.min_gap_m,
            max_accel: self.max_accel,
            comfort_decel: self.comfort_decel,
            delta: self.delta,
        }
    }
}

/// Settings of the HLC lower level (HLC-L uses them as they are).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HlcConfig {
    /// The decision parameters used in every cell (HLC-G replaces them per cell).
    pub params: HlcParams,
    /// Period of the lane-change decisions [s] (1, staggered by vehicle id).
    pub decision_period_s: f64,
    /// Sensing range R: vehicles this far ahead or behind on the current and the target lane
    /// enter the local mean speed, and CAVs this close coordinate [m] (100).
    pub sensing_range_m: f64,
    /// Anticipation horizon T_h over which the local traffic is rolled out by IDM to predict the
    /// change of its mean speed [s] (3).
    pub anticipation_s: f64,
    /// Politeness p of the MOBIL part of the incentive [-] (0: the harmony term stands in for
    /// it).
    pub politeness: f64,
    /// Safe braking limit b_safe of the new follower and oneself [m/s^2] (4, as the humans).
    pub safe_decel: f64,
    /// b_safe at full urgency for a mandatory change [m/s^2] (8, as the humans).
    pub safe_decel_urgent: f64,
    /// Bias b_0 toward the destination lane of a mandatory change [m/s^2] (1, as the humans).
    pub bias: f64,
    /// Extra bias b_u at full urgency [m/s^2] (4, as the humans).
    pub bias_urgent: f64,
    /// Desired-speed reduction sigma with urgency, v_0 (1 - sigma u^2) [-] (0.5, as the humans).
    pub slowdown: f64,
    /// Time after the end of a change before the next may start [s] (3, as the humans).
    pub cooldown_s: f64,
    /// Local coordination: CAVs within R do not start conflicting changes at the same step
    /// (true). Off, with harmony weight 0, the decision is MOBIL's.
    pub coordination: bool,
    /// CAVs open gaps for vehicles that signal a change into their lane ahead of them (true).
    pub yields: bool,
    /// Car-following of the HLC CAVs.
    pub idm: CavIdmSpec,
}

impl Default for HlcConfig {
    fn default() -> Self {
        Self {
            params: HlcParams::default(),
            decision_period_s: 1.0,
            sensing_range_m: 100.0,
            anticipation_s: 3.0,
            politeness: 0.0,
            safe_decel: 4.0,
            safe_decel_urgent: 8.0,
            bias: 1.0,
            bias_urgent: 4.0,
            slowdown: 0.5,
            cooldown_s: 3.0,
            coordination: true,
            yields: true,
            idm: CavIdmSpec::default(),
        }
    }
}

fn pos(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

fn nonneg(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

impl HlcParams {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SettingError> {
        check(nonneg(self.harmony_weight), "params.harmony_weight", "must be non-negative")?;
        check(self.threshold.is_finite(), "params.threshold", "must be finite")?;
        check(pos(self.urgency_distance_m), "params.urgency_distance_m", "must be positive")
    }
}

impl HlcConfig {
    /// Urgency u of CAV `me` (with the urgency distance of `params`) and its IDM parameters, the
    /// desired speed the speed limit lowered to v_0 (1 - sigma u^2).
    pub fn driving(&self, params: &HlcParams, road: &weave_sim::Road, me: &weave_sim::Vehicle) -> (f64, IdmParams) {
        let u = weave_sim::driver::urgency_over(road, me, params.urgency_distance_m);
        (u, self.idm.params(road.speed_limit * (1.0 - self.slowdown * u * u)))
    }

    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SettingError> {
        self.params.validate()?;
        check(pos(self.decision_period_s), "decision_period_s", "must be positive")?;
        check(pos(self.sensing_range_m), "sensing_range_m", "must be positive")?;
        check(pos(self.anticipation_s), "anticipation_s", "must be positive")?;
        check(nonneg(self.politeness), "politeness", "must be non-negative")?;
        check(pos(self.safe_decel), "safe_decel", "must be positive")?;
        check(
            self.safe_decel_urgent.is_finite() && self.safe_decel_urgent >= self.safe_decel,
            "safe_decel_urgent",
            "must be at least safe_decel",
        )?;
        check(nonneg(self.bias), "bias", "must be non-negative")?;
        check(nonneg(self.bias_urgent), "bias_urgent", "must be non-negative")?;
        check((0.0..1.0).contains(&self.slowdown), "slowdown", "must be in [0, 1)")?;
        check(nonneg(self.cooldown_s), "cooldown_s", "must be non-negative")?;
        let i = &self.idm;
        check(pos(i.time_gap_s), "idm.time_gap_s", "must be positive")?;
        check(nonneg(i.min_gap_m), "idm.min_gap_m", "must be non-negative")?;
        check(pos(i.max_accel), "idm.max_accel", "must be positive")?;
        check(pos(i.comfort_decel), "idm.comfort_decel", "must be positive")?;
        check(pos(i.delta), "idm.delta", "must be positive")
    }
}
