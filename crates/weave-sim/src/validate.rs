//! Range checks of a parsed scenario; each failure names the field by its dotted path.

use crate::error::ScenarioError;
use crate::spec::{Dist, DriverSpec, ScenarioSpec};

type R = Result<(), ScenarioError>;

/// Bounds that keep every run finite in time and memory (docs/scenario.md, "Limits").
pub mod limits {
    /// Smallest step [s]: below it a run of any length has too many steps.
    pub const MIN_DT_S: f64 = 0.01;
    /// Largest step [s].
    pub const MAX_DT_S: f64 = 1.0;
    /// Longest measured period and longest warm-up [s] (one day each).
    pub const MAX_DURATION_S: f64 = 86_400.0;
    /// Largest demand of any bin and of the warm-up [veh/h] (about four times a four-lane
    /// motorway's capacity).
    pub const MAX_DEMAND_VEH_H: f64 = 40_000.0;
    /// Most demand bins.
    pub const MAX_BINS: usize = 100_000;
    /// Longest road segment (upstream, weaving zone, downstream) [m].
    pub const MAX_SEGMENT_M: f64 = 20_000.0;
    /// Most cells per lane.
    pub const MAX_CELLS_PER_LANE: u16 = 1_000;
    /// Most initial vehicles and most scripted vehicles.
    pub const MAX_PLACED_VEHICLES: usize = 10_000;
}

/// A number as a person reads it: 1e308 rather than 309 digits.
fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn finite(field: &str, v: f64) -> R {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ScenarioError::invalid(field, format!("must be a finite number, got {}", num(v))))
    }
}

fn positive(field: &str, v: f64) -> R {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::invalid(field, format!("must be positive, got {}", num(v))))
    }
}

fn non_negative(field: &str, v: f64) -> R {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::invalid(field, format!("must not be negative, got {}", num(v))))
    }
}

fn in_range(field: &str, v: f64, lo: f64, hi: f64) -> R {
    finite(field, v)?;
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(ScenarioError::invalid(field, format!("must lie in [{lo}, {hi}], got {}", num(v))))
    }
}

/// Checks a distribution whose every draw must be positive.
fn positive_dist(field: &str, d: &Dist) -> R {
    non_negative_dist(field, d)?;
    let lo = match *d {
        Dist::Fixed { value } => value,
        Dist::Uniform { min, .. } | Dist::Normal { min, .. } => min,
    };
    positive(&format!("{field}.{}", if matches!(d, Dist::Fixed { .. }) { "value" } else { "min" }), lo)
}

fn non_negative_dist(field: &str, d: &Dist) -> R {
    match *d {
        Dist::Fixed { value } => non_negative(&format!("{field}.value"), value),
        Dist::Uniform { min, max } => {
            non_negative(&format!("{field}.min"), min)?;
            non_negative(&format!("{field}.max"), max)?;
            if max < min {
                return Err(ScenarioError::invalid(
                    format!("{field}.max"),
                    format!("must be >= min ({min}), got {max}"),
                ));
            }
            Ok(())
        }
        Dist::Normal { mean, sd, min, max } => {
            non_negative(&format!("{field}.mean"), mean)?;
            non_negative(&format!("{field}.sd"), sd)?;
            non_negative(&format!("{field}.min"), min)?;
            non_negative(&format!("{field}.max"), max)?;
            if max < min {
                return Err(ScenarioError::invalid(
                    format!("{field}.max"),
                    format!("must be >= min ({min}), got {max}"),
                ));
            }
            if mean < min || mean > max {
                return Err(ScenarioError::invalid(
                    format!("{field}.mean"),
                    format!("must lie in [min, max] = [{min}, {max}], got {mean}"),
                ));
            }
            Ok(())
        }
    }
}

fn drivers(d: &DriverSpec) -> R {
    positive_dist("drivers.desired_speed_kmh", &d.desired_speed_kmh)?;
    positive_dist("drivers.time_gap_s", &d.time_gap_s)?;
    positive_dist("drivers.max_accel", &d.max_accel)?;
    positive_dist("drivers.comfort_decel", &d.comfort_decel)?;
    non_negative_dist("drivers.min_gap_m", &d.min_gap_m)?;
    positive("drivers.delta", d.delta)?;
    non_negative_dist("drivers.politeness", &d.politeness)?;
    non_negative_dist("drivers.threshold", &d.threshold)?;
    positive("drivers.safe_decel", d.safe_decel)?;
    let w = &d.weaving;
    positive("drivers.weaving.urgency_distance_m", w.urgency_distance_m)?;
    non_negative("drivers.weaving.bias", w.bias)?;
    non_negative("drivers.weaving.bias_urgent", w.bias_urgent)?;
    in_range("drivers.weaving.slowdown", w.slowdown, 0.0, 0.9)?;
    non_negative("drivers.weaving.cooldown_s", w.cooldown_s)?;
    positive("drivers.weaving.decision_interval_s", w.decision_interval_s)?;
    if let Some(b) = w.safe_decel_urgent {
        in_range("drivers.weaving.safe_decel_urgent", b, d.safe_decel, 9.0)?;
    }
    in_range("drivers.weaving.yield_share", w.yield_share, 0.0, 1.0)?;
    positive("drivers.weaving.yield_decel", w.yield_decel)?;
    let l = &d.lateral;
    positive("drivers.lateral.k_lateral", l.k_lateral)?;
    positive("drivers.lateral.max_lateral_speed", l.max_lateral_speed)?;
    positive("drivers.lateral.k_heading", l.k_heading)?;
    Ok(())
}

impl ScenarioSpec {
    /// Check every value; the error names the first offending field.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if self.name.trim().is_empty() {
            return Err(ScenarioError::invalid("name", "must not be empty"));
        }
        in_range("dt_s", self.dt_s, limits::MIN_DT_S, limits::MAX_DT_S)?;
        positive("duration_s", self.duration_s)?;
        in_range("duration_s", self.duration_s, 0.0, limits::MAX_DURATION_S)?;
        in_range("warmup_s", self.warmup_s, 0.0, limits::MAX_DURATION_S)?;
        positive("record_interval_s", self.record_interval_s)?;
        if self.record_interval_s < self.dt_s {
            return Err(ScenarioError::invalid(
                "record_interval_s",
                format!("must be at least dt_s = {}, got {}", self.dt_s, self.record_interval_s),
            ));
        }
        for (name, n) in [("scripted", self.scripted.len()), ("vehicles", self.vehicles.len())] {
            if n > limits::MAX_PLACED_VEHICLES {
                return Err(ScenarioError::invalid(
                    name,
                    format!("at most {} entries, got {n}", limits::MAX_PLACED_VEHICLES),
                ));
            }
        }

        let r = &self.road;
        if !(1..=4).contains(&r.main_lanes) {
            return Err(ScenarioError::invalid("road.main_lanes", format!("must be 1 to 4, got {}", r.main_lanes)));
        }
        in_range("road.lane_width_m", r.lane_width_m, 1.0, 10.0)?;
        in_range("road.speed_limit_kmh", r.speed_limit_kmh, 1.0, 300.0)?;
        in_range("road.upstream_m", r.upstream_m, 0.0, limits::MAX_SEGMENT_M)?;
        positive("road.weaving_m", r.weaving_m)?;
        in_range("road.weaving_m", r.weaving_m, 0.0, limits::MAX_SEGMENT_M)?;
        in_range("road.downstream_m", r.downstream_m, 0.0, limits::MAX_SEGMENT_M)?;
        if r.cells_per_lane == 0 || r.cells_per_lane > limits::MAX_CELLS_PER_LANE {
            return Err(ScenarioError::invalid(
                "road.cells_per_lane",
                format!("must be 1 to {}, got {}", limits::MAX_CELLS_PER_LANE, r.cells_per_lane),
            ));
        }
        let lanes = r.main_lanes + u8::from(r.auxiliary_lane);

        if let Some(dm) = &self.demand {
            positive("demand.bin_s", dm.bin_s)?;
            if dm.total_veh_h.is_empty() || dm.total_veh_h.len() > limits::MAX_BINS {
                return Err(ScenarioError::invalid(
                    "demand.total_veh_h",
                    format!("must list 1 to {} bins, got {}", limits::MAX_BINS, dm.total_veh_h.len()),
                ));
            }
            for (i, &q) in dm.total_veh_h.iter().enumerate() {
                in_range(&format!("demand.total_veh_h[{i}]"), q, 0.0, limits::MAX_DEMAND_VEH_H)?;
            }
            if let Some(q) = dm.warmup_veh_h {
                in_range("demand.warmup_veh_h", q, 0.0, limits::MAX_DEMAND_VEH_H)?;
            }
            let od = dm.od;
            for (n, v) in [("ff", od.ff), ("fr", od.fr), ("rf", od.rf), ("rr", od.rr)] {
                in_range(&format!("demand.od.{n}"), v, 0.0, 1.0)?;
            }
            let sum = od.ff + od.fr + od.rf + od.rr;
            if (sum - 1.0).abs() > 1e-6 {
                return Err(ScenarioError::invalid("demand.od", format!("shares must sum to 1, got {sum}")));
            }
            if !r.auxiliary_lane && od.fr + od.rf + od.rr > 0.0 {
                return Err(ScenarioError::invalid("demand.od", "ramp movements need road.auxiliary_lane = true"));
            }
        }

        let f = &self.fleet;
        in_range("fleet.penetration", f.penetration, 0.0, 1.0)?;
        positive("fleet.length_m", f.length_m)?;
        positive("fleet.width_m", f.width_m)?;
        positive("fleet.lf_m", f.lf_m)?;
        positive("fleet.lr_m", f.lr_m)?;
        if f.width_m >= r.lane_width_m {
            return Err(ScenarioError::invalid("fleet.width_m", "must be narrower than road.lane_width_m"));
        }
        positive("fleet.max_accel", f.max_accel)?;
        positive("fleet.max_brake", f.max_brake)?;
        in_range("fleet.max_steer_rad", f.max_steer_rad, 1e-3, 1.2)?;

        drivers(&self.drivers)?;

        let x_lo = -r.upstream_m;
        let x_hi = r.weaving_m + r.downstream_m;
        for (i, s) in self.scripted.iter().enumerate() {
            let p = format!("scripted[{i}]");
            if s.lane >= lanes {
                return Err(ScenarioError::invalid(
                    format!("{p}.lane"),
                    format!("road has {lanes} lanes, got lane {}", s.lane),
                ));
            }
            in_range(&format!("{p}.x_m"), s.x_m, x_lo, x_hi)?;
            if s.profile.is_empty() {
                return Err(ScenarioError::invalid(
                    format!("{p}.profile"),
                    "must hold at least one (time, speed) point",
                ));
            }
            let mut last_t = f64::NEG_INFINITY;
            for (k, pt) in s.profile.iter().enumerate() {
                non_negative(&format!("{p}.profile[{k}].time"), pt[0])?;
                non_negative(&format!("{p}.profile[{k}].speed"), pt[1])?;
                if pt[0] <= last_t {
                    return Err(ScenarioError::invalid(format!("{p}.profile[{k}].time"), "times must increase"));
                }
                last_t = pt[0];
            }
        }
        for (i, v) in self.vehicles.iter().enumerate() {
            let p = format!("vehicles[{i}]");
            if v.lane >= lanes {
                return Err(ScenarioError::invalid(
                    format!("{p}.lane"),
                    format!("road has {lanes} lanes, got lane {}", v.lane),
                ));
            }
            in_range(&format!("{p}.x_m"), v.x_m, x_lo, x_hi)?;
            non_negative(&format!("{p}.speed_mps"), v.speed_mps)?;
            if !matches!(v.kind.as_str(), "hv" | "cav") {
                return Err(ScenarioError::invalid(
                    format!("{p}.kind"),
                    format!("must be \"hv\" or \"cav\", got {:?}", v.kind),
                ));
            }
            match v.destination.as_str() {
                "mainline" => {}
                "offramp" if r.auxiliary_lane => {}
                _ => {
                    return Err(ScenarioError::invalid(
                        format!("{p}.destination"),
                        format!(
                            "must be \"mainline\" or (with an auxiliary lane) \"offramp\", got {:?}",
                            v.destination
                        ),
                    ))
                }
            }
        }
        Ok(())
    }
}
