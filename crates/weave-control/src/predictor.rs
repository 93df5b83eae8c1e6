//! HV trajectory prediction for the MPC: the [`TrajectoryPredictor`] trait and the
//! constant-velocity baseline.
//!
//! A predictor returns, for each requested vehicle, its positions (p_x, p_y, psi) at the next
//! `horizon` steps of length `dt`. Requests are batched over all CAVs of a step so that a learned
//! predictor can run one forward pass.

use weave_sim::WorldView;

/// Predicted (p_x [m], p_y [m], psi [rad]) for steps 1..=horizon.
pub type Trajectory = Vec<[f64; 3]>;

/// Predicts the trajectories of surrounding vehicles.
pub trait TrajectoryPredictor: Send + Sync {
    fn name(&self) -> &str;

    /// Trajectories of the vehicles in `slots` of `view.vehicles`, in the same order.
    fn predict(&self, view: &WorldView<'_>, slots: &[usize], horizon: usize, dt: f64) -> Vec<Trajectory>;
}

/// Constant velocity: every vehicle keeps its speed and course (heading plus slip angle), except
/// that its lateral motion stops at the centre of the lane it is heading for (the signalled lane,
/// else its own): drivers end a lane change in the new lane, and a vehicle drifting back to its
/// lane centre does not cross it.
#[derive(Clone, Copy, Debug, Default)]
pub struct ConstantVelocity;

impl TrajectoryPredictor for ConstantVelocity {
    fn name(&self) -> &str {
        "cv"
    }

    fn predict(&self, view: &WorldView<'_>, slots: &[usize], horizon: usize, dt: f64) -> Vec<Trajectory> {
        slots
            .iter()
            .map(|&s| {
                let v = &view.vehicles[s];
                let course = v.state.heading + v.dims.bicycle.slip_angle(v.steer);
                let (sn, cs) = course.sin_cos();
                let y_goal = view.road.lane_centre(v.target_lane.unwrap_or(v.lane));
                (1..=horizon)
                    .map(|k| {
                        let d = v.state.speed * dt * k as f64;
                        let y = v.state.y + d * sn;
                        let y = if sn > 0.0 && v.state.y <= y_goal {
                            y.min(y_goal)
                        } else if sn < 0.0 && v.state.y >= y_goal {
                            y.max(y_goal)
                        } else {
                            y
                        };
                        [v.state.x + d * cs, y, v.state.heading]
                    })
                    .collect()
            })
            .collect()
    }
}
