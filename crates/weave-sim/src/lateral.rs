//! Lateral steering controller that moves a vehicle to a lane centre on the bicycle model.
//!
//! Two cascaded proportional loops: the lateral error gives a desired lateral speed,
//! v_y* = clamp(k_y (y_target - y), +-v_y,max), which gives a desired heading
//! psi* = asin(v_y* / v); the heading error gives a desired yaw rate r* = k_psi (psi* - psi),
//! which the inverse bicycle model turns into a steering angle. With k_y = 0.6 1/s and
//! v_y,max = 1 m/s a lane change of 3.75 m takes about 5 s, in the range observed on highways.
//!
//! | symbol | field | meaning | unit |
//! |---|---|---|---|
//! | k_y | `k_lateral` | lateral gain | 1/s |
//! | v_y,max | `max_lateral_speed` | largest lateral speed | m/s |
//! | k_psi | `k_heading` | heading gain | 1/s |

use crate::bicycle::BicycleParams;
use crate::spec::LateralSpec;

/// Largest heading the controller asks for [rad].
const MAX_HEADING: f64 = 0.25;

/// Steering angle [rad] that brings the vehicle toward lateral position `y_target`.
pub fn steer_to(
    gains: &LateralSpec,
    bike: &BicycleParams,
    y: f64,
    heading: f64,
    speed: f64,
    y_target: f64,
    max_steer: f64,
) -> f64 {
    if y == y_target && heading == 0.0 {
        return 0.0;
    }
    let v = speed.max(0.5);
    let vy = (gains.k_lateral * (y_target - y)).clamp(-gains.max_lateral_speed, gains.max_lateral_speed);
    let psi_star = (vy / v).clamp(-MAX_HEADING, MAX_HEADING).asin();
    // The course is heading + slip; aim the heading so that the steady course matches psi*.
    let r_star = gains.k_heading * (psi_star - heading);
    bike.steer_for_yaw_rate(speed, r_star).clamp(-max_steer, max_steer)
}
