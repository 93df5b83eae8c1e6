//! Settings of the MPC controller: the formulation variant, the lower-level MPC settings and the
//! exit behaviour of the `weave` variant, each with its documented default and `validate()`.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use weave_mpc::formulation::{MpcConfig, MpcWeights};
use weave_mpc::setting_error::check;
use weave_mpc::solvers::structured::StructuredSettings;
use weave_mpc::{SettingError, SolverKind};
use weave_sim::WorldView;

/// Which formulation the CAVs run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MpcVariant {
    /// The paper's plain formulation: fixed exit attraction, free-flow speed target, no V2V
    /// cooperation beyond sharing plans.
    Paper,
    /// The paper's formulation with our exit extensions (the default): urgency, gap seeking,
    /// gap opening on request and exclusive gap claims (`docs/mpc.md`).
    #[default]
    Weave,
}

impl MpcVariant {
    pub const ALL: [MpcVariant; 2] = [MpcVariant::Paper, MpcVariant::Weave];

    pub fn as_str(self) -> &'static str {
        match self {
            MpcVariant::Paper => "paper",
            MpcVariant::Weave => "weave",
        }
    }
}

impl fmt::Display for MpcVariant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for MpcVariant {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|v| v.as_str() == s)
            .ok_or_else(|| format!("unknown MPC variant `{s}`; known: paper, weave"))
    }
}

/// Which signalling human drivers CAVs open gaps for (`ExitConfig::courtesy`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Courtesy {
    /// None: CAVs open gaps for CAVs only.
    Off,
    /// Every signalling driver (the default). A driver signals only once its urgency is above
    /// zero, within `urgency_distance_m` per change of the zone end.
    #[default]
    All,
    /// A driver running out of room: within d_c + T_c v of the zone end (`courtesy_distance_m`,
    /// `courtesy_time_s`).
    OutOfRoom,
}

/// How the follower of a gap that another CAV claims opens it (`exits.claim_opening`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClaimOpening {
    /// The claimant becomes a virtual leader of the follower's keep QP (the default): the
    /// follower drops back at the headway relief's deceleration until the claimant's change
    /// has the room its follower row asks for.
    #[default]
    VirtualLeader,
    /// Only a lower target speed of the follower's keep plan (`open_gain`, `open_dv_mps`), as
    /// before 2026-12-24: the speed term alone often fails to open the gap.
    SpeedTarget,
}

/// Exit behaviour of the `weave` variant (`mpc::exits`), with its defaults.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExitConfig {
    /// Distance D per lane change still to make over which urgency rises from 0 to 1 [m] (400,
    /// as the default human drivers): u = clamp(1 - d / (n D), 0, 1).
    pub urgency_distance_m: f64,
    /// Gain k_y of the exit-y weight with urgency: alpha_y (1 + k_y u) [-] (8; 4 before the third
    /// tuning round, docs/mpc.md).
    pub exit_y_gain: f64,
    /// Share s by which the time gaps of a change shrink at full urgency: tau (1 - s u) [-] (0.5).
    pub time_gap_shrink: f64,
    /// A CAV that must cross the ramp border starts seeking a gap this far before the weaving
    /// zone [m] (150).
    pub seek_ahead_m: f64,
    /// A CAV with further lane changes to make after the next one starts seeking this much
    /// farther upstream per further change [m] (150, the road kept free per further change; 0:
    /// every CAV from `seek_ahead_m` on, as before 2026-12-24). A CAV on lane 2 bound for the
    /// off-ramp then makes its first change upstream of the zone, where nobody weaves yet.
    pub seek_ahead_per_change_m: f64,
    /// Upstream of the zone a CAV seeks only while it drives at least this fast [m/s] (10; 0:
    /// at any speed, as before 2026-12-24). Slower, it stands in a queue that reaches back past
    /// the zone's entry, where lining up (dropping back to a gap, crawling beside it) holds up
    /// everyone behind it on its lane and throttles the entry; it keeps its lane's pace, changes
    /// only into a gap that comes by, and seeks again once the queue flows or from the zone's
    /// start on (docs/mpc.md, "Seeking in mixed traffic").
    pub seek_upstream_min_speed_mps: f64,
    /// Urgency from which on a CAV seeks a gap [-] (0: from `seek_ahead_m` before the zone on).
    /// Below it the CAV drives at its own lane's pace and changes only into a gap that comes by.
    pub seek_min_urgency: f64,
    /// Proportional gain k_p of gap alignment: target speed v_gap + k_p (x* - x) [1/s] (0.4).
    pub seek_gain: f64,
    /// Largest speed difference to the gap while seeking, at urgency 0 and 1 [m/s] (1, 5).
    pub seek_dv_mps: [f64; 2],
    /// Share r of the gap's speed v_g that caps the urgency-0 end of `seek_dv_mps`: the cap rises
    /// from min(dv_0, r v_g) at urgency 0 to dv_1 at urgency 1 [-] (0.05; 0 turns it off, dv_0
    /// whatever the speed, as before the ninth tuning round).
    pub seek_dv_speed_share: f64,
    /// Relative acceleration assumed when estimating the time to reach a gap [m/s^2] (1.0).
    pub seek_accel: f64,
    /// Proportional gain k_o of gap opening: target speed v_req + k_o (s - s_need) [1/s] (0.5).
    pub open_gain: f64,
    /// Largest speed drop below the requester while opening a gap [m/s] (2).
    pub open_dv_mps: f64,
    /// Which signalling human drivers a CAV opens a gap for, as the helper right behind the
    /// driver on the lane it asks for, with the driver as a virtual leader (one helper per
    /// driver; the gap is reserved for the driver): `all` (the default), `out-of-room` (only a
    /// driver within d_c + T_c v of the zone end) or `off` (docs/mpc.md, "Courtesy"; on the
    /// 60 % calibration seeds `all` gave the highest correct-exit flow and a third of HDM's
    /// human miss share).
    pub courtesy: Courtesy,
    /// Deprecated (the key of policy cards written before `courtesy`): when present, true means
    /// `courtesy = all` and false `courtesy = off`, whatever `courtesy` says
    /// ([`ExitConfig::effective_courtesy`]). Omitted when absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub yield_to_hvs: Option<bool>,
    /// d_c of `out-of-room` courtesy [m] (see `courtesy`).
    pub courtesy_distance_m: f64,
    /// T_c of `out-of-room` courtesy [s] (see `courtesy`).
    pub courtesy_time_s: f64,
    /// A CAV opening a gap for a human driver opens it to what the driver's lane-change model
    /// accepts: a bumper gap at which the CAV, judged by its IDM parameters, would brake no
    /// harder than the driver's limit at its urgency (b_safe raised toward `safe_decel_urgent`)
    /// behind the driver (true). Without it the CAV opens only its own follower time gap, which
    /// human drivers often reject (docs/mpc.md, fifth round).
    pub open_to_human_acceptance: bool,
    /// The lane decision compares a keep plan whose target speed seeking or opening lowered with
    /// the change plan at the change's target speed, the free-flow speed (true). Without it a
    /// seeker standing in a queue beside an open gap keeps its lane: its keep plan pays nothing for
    /// standing still, its change plan pays for every m/s below v_f (docs/mpc.md, "Standing weave").
    pub decide_at_free_speed: bool,
    /// A seeker already inside an open window judges whether its change ends before the zone
    /// does at its own speed (at least 2 m/s), not at the gap's (true). The gap's speed is the
    /// speed limit on free road, so a slow CAV near the zone end saw the open road beside it as
    /// out of reach.
    pub change_at_own_speed: bool,
    /// Longest wait for a gap behind in a queue (a gap slower than 5 m/s): a seeker that would
    /// wait longer stands and blocks its own lane, so it counts the gap as out of reach [s] (10;
    /// infinite: no limit, as before).
    pub queue_wait_s: f64,
    /// How a CAV opens a gap that another CAV claims (`virtual-leader`, the default, or
    /// `speed-target`; docs/mpc.md, "Gap opening").
    pub claim_opening: ClaimOpening,
    /// A seeker rates a gap whose follower is a human driver by that driver's yielding rule: it
    /// opens only once the CAV is ahead of it by the gap at which following the CAV needs no
    /// braking harder than `yield_decel`, and not at all where its leader leaves no such room
    /// (true). Without it every human follower counts as opening at half a CAV's pace, and a
    /// seeker can wait beside a gap that never opens.
    pub human_opens_by_yield_rule: bool,
    /// A gap that the line-up speed cap of the seeker's urgency cannot reach before the zone's
    /// deadline is lined up with the least cap up to dv_1 that reaches it (true). Without it
    /// such a gap counts as out of reach, although the cap grows with urgency on the way.
    pub seek_cap_to_deadline: bool,
}

impl Default for ExitConfig {
    fn default() -> Self {
        Self {
            urgency_distance_m: 400.0,
            exit_y_gain: 8.0,
            time_gap_shrink: 0.5,
            seek_ahead_m: 150.0,
            seek_ahead_per_change_m: 150.0,
            seek_upstream_min_speed_mps: 10.0,
            seek_min_urgency: 0.0,
            seek_gain: 0.4,
            seek_dv_mps: [1.0, 5.0],
            seek_dv_speed_share: 0.05,
            seek_accel: 1.0,
            open_gain: 0.5,
            open_dv_mps: 2.0,
            courtesy: Courtesy::All,
            yield_to_hvs: None,
            courtesy_distance_m: 60.0,
            courtesy_time_s: 5.0,
            open_to_human_acceptance: true,
            decide_at_free_speed: true,
            change_at_own_speed: true,
            queue_wait_s: 10.0,
            claim_opening: ClaimOpening::VirtualLeader,
            human_opens_by_yield_rule: true,
            seek_cap_to_deadline: true,
        }
    }
}

impl ExitConfig {
    /// The courtesy that runs: `courtesy`, unless the deprecated `yield_to_hvs` is present.
    pub fn effective_courtesy(&self) -> Courtesy {
        match self.yield_to_hvs {
            Some(true) => Courtesy::All,
            Some(false) => Courtesy::Off,
            None => self.courtesy,
        }
    }

    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SettingError> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        check(pos(self.urgency_distance_m), "exits.urgency_distance_m", "must be positive")?;
        check(nonneg(self.exit_y_gain), "exits.exit_y_gain", "must be non-negative")?;
        check((0.0..=1.0).contains(&self.time_gap_shrink), "exits.time_gap_shrink", "must be in [0, 1]")?;
        check(nonneg(self.seek_ahead_m), "exits.seek_ahead_m", "must be non-negative")?;
        check(nonneg(self.seek_ahead_per_change_m), "exits.seek_ahead_per_change_m", "must be non-negative")?;
        check(nonneg(self.seek_upstream_min_speed_mps), "exits.seek_upstream_min_speed_mps", "must be non-negative")?;
        check((0.0..1.0).contains(&self.seek_min_urgency), "exits.seek_min_urgency", "must be in [0, 1)")?;
        check(pos(self.seek_gain), "exits.seek_gain", "must be positive")?;
        let [lo, hi] = self.seek_dv_mps;
        check(pos(lo) && pos(hi) && lo <= hi, "exits.seek_dv_mps", "must be positive and ascending")?;
        check(nonneg(self.seek_dv_speed_share), "exits.seek_dv_speed_share", "must be non-negative")?;
        check(pos(self.seek_accel), "exits.seek_accel", "must be positive")?;
        check(pos(self.open_gain), "exits.open_gain", "must be positive")?;
        check(nonneg(self.open_dv_mps), "exits.open_dv_mps", "must be non-negative")?;
        check(nonneg(self.courtesy_distance_m), "exits.courtesy_distance_m", "must be non-negative")?;
        check(nonneg(self.courtesy_time_s), "exits.courtesy_time_s", "must be non-negative")?;
        check(self.queue_wait_s > 0.0, "exits.queue_wait_s", "must be positive (inf: no limit)")
    }
}

/// Settings of the MPC controller with their defaults (TOML: the `[mpc]` table of an experiment
/// file, with `[mpc.config]`, `[mpc.weights]`, `[mpc.structured]` and `[mpc.exits]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MpcSettings {
    pub config: MpcConfig,
    /// Weights used by every CAV (the upper level replaces them per cell).
    pub weights: MpcWeights,
    /// Neighbours farther than this (longitudinally) are ignored [m] (100).
    pub sensing_range_m: f64,
    /// Politeness p of the impact term [-] (0.2).
    pub politeness: f64,
    /// QP solver backend (structured).
    pub solver: SolverKind,
    /// Settings of the structured solver (its defaults; `weave_mpc` documents each).
    pub structured: StructuredSettings,
    /// Formulation variant (weave).
    pub variant: MpcVariant,
    /// Exit behaviour of the `weave` variant.
    pub exits: ExitConfig,
    /// `weave` variant: the lateral bounds keep the front end and the rear axle of the body's
    /// axis (at small heading) half the width plus this clearance inside the lane borders [m]
    /// (0.2). The `paper` variant bounds the centre of gravity at half the width: two
    /// neighbours of adjacent lanes may then both reach the lane line, and a turned body crosses
    /// it (docs/mpc.md, side collisions).
    pub body_clearance_m: f64,
}

impl Default for MpcSettings {
    fn default() -> Self {
        Self {
            config: MpcConfig::default(),
            weights: MpcWeights::CONVENTIONAL,
            sensing_range_m: 100.0,
            politeness: 0.2,
            solver: SolverKind::Structured,
            structured: StructuredSettings::default(),
            variant: MpcVariant::Weave,
            exits: ExitConfig::default(),
            body_clearance_m: 0.2,
        }
    }
}

impl MpcSettings {
    /// The paper's plain formulation with the other defaults.
    pub fn paper() -> Self {
        Self { variant: MpcVariant::Paper, ..Self::default() }
    }

    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SettingError> {
        let c = &self.config;
        check(c.horizon >= 1, "config.horizon", "must be at least 1")?;
        check(c.dt.is_finite() && c.dt > 0.0, "config.dt", "must be positive")?;
        check(c.chi.is_finite() && c.chi > 0.0 && c.chi <= 1.0, "config.chi", "must be in (0, 1]")?;
        check(c.circle_radius.is_finite() && c.circle_radius > 0.0, "config.circle_radius", "must be positive")?;
        check(c.margin.is_finite() && c.margin >= 0.0, "config.margin", "must be non-negative")?;
        check(
            c.time_gap_leader.is_finite() && c.time_gap_leader >= 0.0,
            "config.time_gap_leader",
            "must be non-negative",
        )?;
        check(
            c.time_gap_follower.is_finite() && c.time_gap_follower >= 0.0,
            "config.time_gap_follower",
            "must be non-negative",
        )?;
        // The model is linearised around zero heading; at pi/2 and beyond a car drives sideways.
        check(
            c.max_heading.is_finite() && c.max_heading > 0.0 && c.max_heading < std::f64::consts::FRAC_PI_2,
            "config.max_heading",
            "must be in (0, pi/2)",
        )?;
        check(c.lane_width.is_finite() && c.lane_width > 0.0, "config.lane_width", "must be positive")?;
        let w = &self.weights;
        for (v, f) in [(w.effort, "effort"), (w.exit_x, "exit_x"), (w.exit_y, "exit_y"), (w.vel, "vel"), (w.acc, "acc")]
        {
            check(v.is_finite() && v >= 0.0, &format!("weights.{f}"), "must be non-negative")?;
        }
        check(self.sensing_range_m.is_finite() && self.sensing_range_m > 0.0, "sensing_range_m", "must be positive")?;
        check(self.politeness.is_finite() && self.politeness >= 0.0, "politeness", "must be non-negative")?;
        check(
            self.body_clearance_m.is_finite() && (0.0..=1.0).contains(&self.body_clearance_m),
            "body_clearance_m",
            "must be in [0, 1]",
        )?;
        self.structured.validate().map_err(|e| e.within("structured"))?;
        self.exits.validate()
    }
}

/// Radius [m] of three equal circles at the front axle, the centre of gravity and the rear axle
/// (offsets +l_f, 0, -l_r) that cover a `length` x `width` rectangle centred on the centre of
/// gravity, rounded up to 0.1 m: the largest of the corner distances from the end circles,
/// sqrt((L/2 - l)^2 + (W/2)^2), and the half-way points between circles, sqrt((l/2)^2 + (W/2)^2).
/// 1.5 m for the default 5 m x 2 m car with l_f = l_r = 1.4 m.
pub fn covering_radius(length: f64, width: f64, lf: f64, lr: f64) -> f64 {
    let hw = 0.5 * width;
    let r = [(0.5 * length - lf).abs(), (0.5 * length - lr).abs(), 0.5 * lf, 0.5 * lr]
        .into_iter()
        .map(|d| d.hypot(hw))
        .fold(0.0, f64::max);
    (r * 10.0 - 1e-9).ceil() / 10.0
}

/// `config` with the quantities the scenario fixes taken from the world: the step dt, the lane
/// width and the circle radius of the fleet's vehicles ([`covering_radius`]). The horizon (in
/// steps) and the other settings stay as configured.
pub fn scenario_config(config: MpcConfig, view: &WorldView<'_>) -> MpcConfig {
    let f = view.fleet;
    MpcConfig {
        dt: view.dt,
        lane_width: view.road.lane_width,
        circle_radius: covering_radius(f.length_m, f.width_m, f.lf_m, f.lr_m),
        ..config
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every field of `[config]` is checked: a bad value of each gives an error naming it.
    #[test]
    fn every_config_field_is_validated() {
        type Spoil = fn(&mut MpcConfig);
        let bad: [(&str, Spoil); 9] = [
            ("config.horizon", |c| c.horizon = 0),
            ("config.dt", |c| c.dt = 0.0),
            ("config.chi", |c| c.chi = f64::NAN),
            ("config.circle_radius", |c| c.circle_radius = -1.0),
            ("config.margin", |c| c.margin = -0.1),
            ("config.time_gap_leader", |c| c.time_gap_leader = -0.6),
            ("config.time_gap_follower", |c| c.time_gap_follower = f64::INFINITY),
            ("config.max_heading", |c| c.max_heading = 2.0),
            ("config.lane_width", |c| c.lane_width = 0.0),
        ];
        assert!(MpcSettings::default().validate().is_ok());
        for (field, spoil) in bad {
            let mut s = MpcSettings::default();
            spoil(&mut s.config);
            let e = s.validate().expect_err(field).to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
    }

    /// Policy cards written before `courtesy` carry `yield_to_hvs`: they still load, true as
    /// `all` and false as `off`; a new file without it runs `courtesy`.
    #[test]
    fn the_deprecated_yield_to_hvs_key_still_loads() {
        let old: ExitConfig = toml::from_str("yield_to_hvs = false\nopen_to_human_acceptance = false").unwrap();
        assert_eq!(old.effective_courtesy(), Courtesy::Off);
        let old: ExitConfig = toml::from_str("yield_to_hvs = true").unwrap();
        assert_eq!(old.effective_courtesy(), Courtesy::All);
        let new: ExitConfig = toml::from_str("courtesy = \"out-of-room\"").unwrap();
        assert_eq!(new.effective_courtesy(), Courtesy::OutOfRoom);
        assert!(toml::to_string(&ExitConfig::default()).unwrap().find("yield_to_hvs").is_none());
        let e = toml::from_str::<ExitConfig>("courtesy = \"sometimes\"").unwrap_err().to_string();
        assert!(e.contains("courtesy"), "{e}");
    }
}
