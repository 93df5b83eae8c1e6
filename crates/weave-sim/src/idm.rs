//! Intelligent Driver Model (Treiber, Hennecke, Helbing 2000), on the bumper-to-bumper gap.
//!
//! a = a_max [ 1 - (v / v_0)^delta - (s* / s)^2 ],   s* = s_0 + max(0, v T + v dv / (2 sqrt(a_max b)))
//!
//! | symbol | field | meaning | unit |
//! |---|---|---|---|
//! | v | | own speed | m/s |
//! | s | | gap, front bumper to the leader's rear bumper | m |
//! | dv | | approach rate v - v_leader | m/s |
//! | v_0 | `desired_speed` | desired speed | m/s |
//! | T | `time_gap` | desired time gap | s |
//! | s_0 | `min_gap` | jam distance | m |
//! | a_max | `max_accel` | maximum acceleration | m/s^2 |
//! | b | `comfort_decel` | comfortable deceleration | m/s^2 |
//! | delta | `delta` | acceleration exponent | - |
//!
//! Free road: a = a_max (1 - (v/v_0)^delta). Equilibrium gap at speed v (dv = 0, a = 0):
//! s_e(v) = (s_0 + v T) / sqrt(1 - (v/v_0)^delta).

/// Parameters of one IDM driver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdmParams {
    /// Desired speed v_0 [m/s].
    pub desired_speed: f64,
    /// Desired time gap T [s].
    pub time_gap: f64,
    /// Jam distance s_0 [m].
    pub min_gap: f64,
    /// Maximum acceleration a_max [m/s^2].
    pub max_accel: f64,
    /// Comfortable deceleration b [m/s^2].
    pub comfort_decel: f64,
    /// Acceleration exponent delta [-].
    pub delta: f64,
}

/// Gaps below this are treated as this [m]: avoids division by zero for touching vehicles.
const MIN_GAP_EPS: f64 = 0.01;

impl IdmParams {
    /// Acceleration on a free road [m/s^2].
    pub fn free_accel(&self, v: f64) -> f64 {
        self.max_accel * (1.0 - self.speed_ratio_pow(v))
    }

    /// (v / v_0)^delta, with a fast path for the usual delta = 4.
    fn speed_ratio_pow(&self, v: f64) -> f64 {
        let r = v / self.desired_speed;
        if self.delta == 4.0 {
            let r2 = r * r;
            r2 * r2
        } else {
            r.powf(self.delta)
        }
    }

    /// Desired dynamic gap s*(v, dv) [m].
    pub fn desired_gap(&self, v: f64, dv: f64) -> f64 {
        let dyn_part = v * self.time_gap + v * dv / (2.0 * (self.max_accel * self.comfort_decel).sqrt());
        self.min_gap + dyn_part.max(0.0)
    }

    /// Acceleration behind a leader at gap `gap` [m] driving at `v_lead` [m/s].
    pub fn accel(&self, v: f64, gap: f64, v_lead: f64) -> f64 {
        let s = gap.max(MIN_GAP_EPS);
        let r = self.desired_gap(v, v - v_lead) / s;
        self.free_accel(v) - self.max_accel * r * r
    }

    /// Acceleration with an optional leader `(gap, v_lead)`.
    pub fn accel_opt(&self, v: f64, leader: Option<(f64, f64)>) -> f64 {
        match leader {
            Some((gap, vl)) => self.accel(v, gap, vl),
            None => self.free_accel(v),
        }
    }

    /// Equilibrium gap at speed v < v_0 [m].
    pub fn equilibrium_gap(&self, v: f64) -> f64 {
        (self.min_gap + v * self.time_gap) / (1.0 - self.speed_ratio_pow(v)).sqrt()
    }

    /// The same driver with another desired speed.
    pub fn with_desired_speed(mut self, v0: f64) -> Self {
        self.desired_speed = v0;
        self
    }
}
