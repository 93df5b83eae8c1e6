//! Declarative scenario files (`*Spec` types): road, demand, fleet, drivers, scripted vehicles.
//!
//! A scenario is a TOML file. Every table rejects unknown keys, so a typo is an error naming the
//! key instead of a silently ignored setting. Physical validity (positive lengths, finite
//! numbers, shares summing to one) is checked by [`ScenarioSpec::validate`], which names the
//! offending field with its full dotted path.

use serde::{Deserialize, Serialize};

use crate::error::ScenarioError;

/// The built-in default scenario (Basel-inspired weaving section), compiled into the library.
pub const BASEL_TOML: &str = include_str!("../scenarios/basel.toml");

/// The built-in 10-minute peak (`basel-peak`): the default scenario at its highest demand, the
/// episode of the upper level's training. Like `BASEL_TOML` it lives in this crate's folder (and
/// `scenarios/` at the repository root links to it) so that a packaged crate carries it.
pub const BASEL_PEAK_TOML: &str = include_str!("../scenarios/basel_peak.toml");

/// A complete scenario: simulation clock, road, demand, fleet and driver population.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Short name, written into the metrics.
    pub name: String,
    /// Free text for humans.
    #[serde(default)]
    pub description: String,
    /// Simulation time step [s].
    pub dt_s: f64,
    /// Measured duration after the warm-up [s].
    pub duration_s: f64,
    /// Warm-up before the measured period [s]; excluded from all metrics.
    #[serde(default)]
    pub warmup_s: f64,
    /// Interval of the cumulative-count recording [s].
    #[serde(default = "default_record_interval")]
    pub record_interval_s: f64,
    pub road: RoadSpec,
    #[serde(default)]
    pub demand: Option<DemandSpec>,
    pub fleet: FleetSpec,
    pub drivers: DriverSpec,
    /// Vehicles that follow a prescribed speed profile (calibration, tests).
    #[serde(default)]
    pub scripted: Vec<ScriptedSpec>,
    /// Vehicles present at the start of the run.
    #[serde(default)]
    pub vehicles: Vec<InitialVehicleSpec>,
}

fn default_record_interval() -> f64 {
    10.0
}

/// Road geometry on one longitudinal axis x [m]; lanes are numbered from the right, 0 first.
///
/// With `auxiliary_lane = true`, lane 0 is the on-ramp on `[-upstream_m, 0)`, the auxiliary lane
/// of the weaving zone on `[0, weaving_m)` and the off-ramp on `[weaving_m, weaving_m +
/// downstream_m]`; changes between lane 0 and lane 1 are allowed only inside the weaving zone.
/// Changes between main lanes are allowed everywhere.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RoadSpec {
    /// Number of main lanes (1 to 4; 1 with no auxiliary lane is a single-lane road).
    pub main_lanes: u8,
    /// Whether an auxiliary lane (on-ramp / weaving / off-ramp) lies right of the main lanes.
    pub auxiliary_lane: bool,
    /// Lane width [m].
    pub lane_width_m: f64,
    /// Speed limit and free-flow speed v_f [km/h].
    pub speed_limit_kmh: f64,
    /// Length upstream of the weaving zone (separated on-ramp) [m].
    pub upstream_m: f64,
    /// Length of the weaving zone [m].
    pub weaving_m: f64,
    /// Length downstream of the weaving zone (separated off-ramp) [m].
    pub downstream_m: f64,
    /// Cells per lane of the weaving zone for the upper-level state.
    #[serde(default = "default_cells")]
    pub cells_per_lane: u16,
}

fn default_cells() -> u16 {
    20
}

/// Time-varying demand: piecewise-constant total flow per bin, Poisson arrivals per origin.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DemandSpec {
    /// Length of a demand bin [s] (5 minutes in the default).
    pub bin_s: f64,
    /// Total demand of all origins per bin [veh/h]; the last bin holds beyond the profile.
    pub total_veh_h: Vec<f64>,
    /// Total demand during the warm-up [veh/h]; defaults to the first bin.
    #[serde(default)]
    pub warmup_veh_h: Option<f64>,
    /// Origin-destination shares of the total demand.
    pub od: OdSplit,
}

/// Shares of the four movements (F = freeway/mainline, R = ramp); they must sum to 1.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OdSplit {
    /// Mainline to mainline.
    pub ff: f64,
    /// Mainline to off-ramp (weaving).
    pub fr: f64,
    /// On-ramp to mainline (weaving).
    pub rf: f64,
    /// On-ramp to off-ramp.
    pub rr: f64,
}

/// Fleet composition and vehicle dimensions.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FleetSpec {
    /// Share of CAVs among arriving vehicles, in [0, 1].
    #[serde(default)]
    pub penetration: f64,
    /// Vehicle length [m].
    pub length_m: f64,
    /// Vehicle width [m].
    pub width_m: f64,
    /// Distance from the centre of gravity to the front axle, l_f [m].
    pub lf_m: f64,
    /// Distance from the centre of gravity to the rear axle, l_r [m].
    pub lr_m: f64,
    /// Largest acceleration any controller may command [m/s^2].
    #[serde(default = "default_max_accel")]
    pub max_accel: f64,
    /// Largest braking any controller may command, positive [m/s^2].
    #[serde(default = "default_max_brake")]
    pub max_brake: f64,
    /// Largest front-wheel steering angle [rad].
    #[serde(default = "default_max_steer")]
    pub max_steer_rad: f64,
}

fn default_max_accel() -> f64 {
    3.0
}
fn default_max_brake() -> f64 {
    9.0
}
fn default_max_steer() -> f64 {
    0.5
}

/// A random distribution of one driver parameter.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "dist", rename_all = "lowercase", deny_unknown_fields)]
pub enum Dist {
    /// Always `value`.
    Fixed { value: f64 },
    /// Uniform on [min, max].
    Uniform { min: f64, max: f64 },
    /// Normal(mean, sd) truncated to [min, max] by redrawing.
    Normal { mean: f64, sd: f64, min: f64, max: f64 },
}

/// The human-driver population: IDM, MOBIL and weaving behaviour, drawn per driver.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DriverSpec {
    /// IDM desired speed v_0 [km/h].
    pub desired_speed_kmh: Dist,
    /// IDM desired time gap T [s].
    pub time_gap_s: Dist,
    /// IDM maximum acceleration a [m/s^2].
    pub max_accel: Dist,
    /// IDM comfortable deceleration b [m/s^2].
    pub comfort_decel: Dist,
    /// IDM jam distance s_0 [m].
    pub min_gap_m: Dist,
    /// IDM acceleration exponent delta [-].
    #[serde(default = "default_delta")]
    pub delta: f64,
    /// MOBIL politeness p [-].
    pub politeness: Dist,
    /// MOBIL switching threshold Delta a_th [m/s^2].
    pub threshold: Dist,
    /// MOBIL safe braking limit b_safe [m/s^2].
    pub safe_decel: f64,
    /// Mandatory (weaving) lane-change behaviour.
    pub weaving: WeavingSpec,
    /// Lateral steering controller.
    #[serde(default)]
    pub lateral: LateralSpec,
}

fn default_delta() -> f64 {
    4.0
}

/// How drivers that are not yet on their destination lane behave.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WeavingSpec {
    /// Distance per lane still to change over which urgency grows from 0 to 1 [m].
    pub urgency_distance_m: f64,
    /// MOBIL bias toward the destination lane at zero urgency [m/s^2].
    pub bias: f64,
    /// Extra bias at full urgency [m/s^2].
    pub bias_urgent: f64,
    /// Fraction by which the desired speed falls at full urgency [-].
    pub slowdown: f64,
    /// Cool-down after a completed lane change before the next may start [s].
    pub cooldown_s: f64,
    /// Interval between a driver's lane-change decisions [s]; drivers are staggered by id so that
    /// an equal share decides at every step. Car-following is updated every step.
    #[serde(default = "default_decision_interval")]
    pub decision_interval_s: f64,
    /// MOBIL safe braking limit at full urgency [m/s^2]: b_safe grows linearly with the urgency
    /// from `drivers.safe_decel` to this value (default: no growth).
    #[serde(default)]
    pub safe_decel_urgent: Option<f64>,
    /// Share of drivers who yield to a vehicle that signals a change into their lane ahead of
    /// them [-] (default 0: nobody yields).
    #[serde(default)]
    pub yield_share: f64,
    /// Largest deceleration a yielding driver accepts to open the gap [m/s^2].
    #[serde(default = "default_yield_decel")]
    pub yield_decel: f64,
}

fn default_yield_decel() -> f64 {
    2.0
}

fn default_decision_interval() -> f64 {
    1.0
}

/// Gains of the steering controller that moves a vehicle to a lane centre.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LateralSpec {
    /// Gain from lateral error to desired lateral speed [1/s].
    pub k_lateral: f64,
    /// Largest lateral speed of a lane change [m/s].
    pub max_lateral_speed: f64,
    /// Gain from heading error to yaw rate [1/s].
    pub k_heading: f64,
}

impl Default for LateralSpec {
    fn default() -> Self {
        Self { k_lateral: 0.6, max_lateral_speed: 1.0, k_heading: 2.0 }
    }
}

/// A vehicle that follows a speed profile on a fixed lane.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScriptedSpec {
    /// Lane index.
    pub lane: u8,
    /// Initial position of the centre of gravity [m].
    pub x_m: f64,
    /// Breakpoints (time since the start of the run [s], speed [m/s]), linearly interpolated.
    pub profile: Vec<[f64; 2]>,
}

/// A vehicle present at the start of the run.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InitialVehicleSpec {
    pub lane: u8,
    /// Position of the centre of gravity [m].
    pub x_m: f64,
    /// Initial speed [m/s].
    pub speed_mps: f64,
    /// "hv" or "cav".
    #[serde(default = "default_kind")]
    pub kind: String,
    /// "mainline" or "offramp".
    #[serde(default = "default_dest")]
    pub destination: String,
}

fn default_kind() -> String {
    "hv".into()
}
fn default_dest() -> String {
    "mainline".into()
}

impl ScenarioSpec {
    /// Parse a scenario from TOML text and validate it.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let de = toml::Deserializer::new(text);
        let spec: ScenarioSpec = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let inner = e.into_inner();
            let line = inner.span().map(|s| text[..s.start.min(text.len())].lines().count().max(1));
            ScenarioError::Parse { field, line, message: inner.message().to_string() }
        })?;
        spec.validate()?;
        Ok(spec)
    }

    /// Read and validate a scenario file.
    pub fn from_file(path: &std::path::Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ScenarioError::Io { path: path.display().to_string(), message: e.to_string() })?;
        Self::from_toml(&text)
    }

    /// The built-in default scenario.
    pub fn basel() -> Self {
        Self::from_toml(BASEL_TOML).expect("the built-in scenario is valid")
    }

    /// Total simulated time, warm-up included [s].
    pub fn total_s(&self) -> f64 {
        self.warmup_s + self.duration_s
    }
}
