//! MOBIL lane-change model (Kesting, Treiber, Helbing 2007).
//!
//! A change of the subject vehicle c from its lane to a target lane is considered with the
//! IDM accelerations before (a) and after (a~) the change of c itself, of the new follower n on
//! the target lane and of the old follower o on the current lane:
//!
//! incentive = (a~_c - a_c) + p [ (a~_n - a_n) + (a~_o - a_o) ] + bias
//!
//! The change is made when it is safe, a~_n >= -b_safe and a~_c >= -b_safe, and the incentive
//! exceeds the threshold Delta a_th. `bias` is zero for discretionary changes and positive toward
//! the destination lane for mandatory (weaving) changes.
//!
//! | symbol | field | meaning | unit |
//! |---|---|---|---|
//! | p | `politeness` | weight of the followers' gain | - |
//! | Delta a_th | `threshold` | switching threshold | m/s^2 |
//! | b_safe | `safe_decel` | largest braking imposed on the new follower | m/s^2 |

/// Parameters of one MOBIL driver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MobilParams {
    /// Politeness p [-].
    pub politeness: f64,
    /// Switching threshold Delta a_th [m/s^2].
    pub threshold: f64,
    /// Safe braking limit b_safe [m/s^2].
    pub safe_decel: f64,
}

/// The six IDM accelerations that describe one candidate change [m/s^2].
/// Followers that do not exist have zero before and after.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LaneChangeAccels {
    pub own_before: f64,
    pub own_after: f64,
    pub new_follower_before: f64,
    pub new_follower_after: f64,
    pub old_follower_before: f64,
    pub old_follower_after: f64,
}

impl MobilParams {
    /// Whether the change imposes no braking beyond b_safe on the new follower or on oneself.
    pub fn is_safe(&self, a: &LaneChangeAccels) -> bool {
        a.new_follower_after >= -self.safe_decel && a.own_after >= -self.safe_decel
    }

    /// Incentive of the change with politeness `p` and `bias` [m/s^2].
    pub fn incentive(&self, a: &LaneChangeAccels, politeness: f64, bias: f64) -> f64 {
        (a.own_after - a.own_before)
            + politeness
                * ((a.new_follower_after - a.new_follower_before) + (a.old_follower_after - a.old_follower_before))
            + bias
    }

    /// The MOBIL decision: safe and incentive above the threshold.
    pub fn wants_change(&self, a: &LaneChangeAccels, bias: f64) -> bool {
        self.is_safe(a) && self.incentive(a, self.politeness, bias) > self.threshold
    }
}
