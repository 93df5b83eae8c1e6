//! HV trajectory prediction for the MPC: the [`TrajectoryPredictor`] trait, the scene a CAV
//! predicts for, and the constant-velocity baseline.
//!
//! A **scene** is one CAV (the ego) and its surrounding HVs ([`surrounding_hvs`]): the leader
//! and the follower on its own lane and on each adjacent lane, within the sensing range, at
//! most [`MAX_SCENE_HVS`] vehicles. A predictor returns, for every scene of a step, the
//! positions (p_x, p_y, psi) of each of its HVs at the next `horizon` steps of length `dt`. All
//! scenes of a step come in one call, so that a learned predictor runs one batched forward pass;
//! the call takes `&mut self` so that a predictor may keep the history it needs (it sees every
//! step at which CAVs are on the road, and must cope with gaps).

use weave_sim::{VehicleKind, WorldView};

/// Predicted (p_x [m], p_y [m], psi [rad]) for steps 1..=horizon.
pub type Trajectory = Vec<[f64; 3]>;

/// Most HVs in one scene: leader and follower on three lanes.
pub const MAX_SCENE_HVS: usize = 6;

/// Longitudinal range within which an HV belongs to a CAV's scene [m] (the MPC's sensing range).
pub const SCENE_RANGE_M: f64 = 100.0;

/// One CAV and the HVs around it (slots of `view.vehicles`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Scene {
    pub ego: usize,
    pub hvs: Vec<usize>,
}

/// The HVs around the vehicle in `slot`: leader and follower on its lane and on the adjacent
/// lanes (right, own, left; leader before follower), HVs only (CAVs share their plans), within
/// [`SCENE_RANGE_M`], without repeats (a vehicle overlapping two lanes is seen once).
pub fn surrounding_hvs(view: &WorldView<'_>, slot: usize) -> Vec<usize> {
    let me = &view.vehicles[slot];
    let mut out = Vec::with_capacity(MAX_SCENE_HVS);
    for l in [me.lane.wrapping_sub(1), me.lane, me.lane + 1] {
        if l >= view.road.lanes {
            continue;
        }
        for s in [view.leader(slot, l), view.follower(slot, l)].into_iter().flatten() {
            let v = &view.vehicles[s];
            if v.kind != VehicleKind::Cav && (v.state.x - me.state.x).abs() <= SCENE_RANGE_M && !out.contains(&s) {
                out.push(s);
            }
        }
    }
    out
}

/// Slots of the CAVs in `view.vehicles`, in slot order (the order the simulator hands them to
/// a controller).
pub fn cav_slots(view: &WorldView<'_>) -> Vec<usize> {
    (0..view.vehicles.len()).filter(|&s| view.vehicles[s].kind == VehicleKind::Cav).collect()
}

/// The scenes of the given CAVs (in that order).
pub fn scenes(view: &WorldView<'_>, cavs: &[usize]) -> Vec<Scene> {
    cavs.iter().map(|&ego| Scene { ego, hvs: surrounding_hvs(view, ego) }).collect()
}

/// Predicts the trajectories of the HVs around each CAV.
pub trait TrajectoryPredictor: Send {
    fn name(&self) -> &str;

    /// For each scene, the trajectories of its HVs in the order of `scene.hvs`.
    fn predict(&mut self, view: &WorldView<'_>, scenes: &[Scene], horizon: usize, dt: f64) -> Vec<Vec<Trajectory>>;

    /// Whether the predictor can predict `horizon` steps of `dt` seconds (a learned model only
    /// knows the step and horizon it was trained for); the error says what it supports. The
    /// MPC predicts at constant velocity where this fails and counts those steps.
    fn supports(&self, _horizon: usize, _dt: f64) -> Result<(), String> {
        Ok(())
    }

    /// Whether the predictor can serve a scenario on `road`: a learned model knows only the road
    /// it was trained on (its features hold absolute positions), and off it its predictions are
    /// meaningless. The error names the first field that differs. Checked (through `serves`)
    /// where a controller or the upper-level env is built from a scenario, which is then refused.
    fn supports_road(&self, _road: &weave_sim::spec::RoadSpec) -> Result<(), String> {
        Ok(())
    }

    /// Both checks for an MPC of `horizon` steps on a scenario with step `dt` on `road`.
    fn serves(&self, horizon: usize, dt: f64, road: &weave_sim::spec::RoadSpec) -> Result<(), String> {
        self.supports(horizon, dt).and_then(|()| self.supports_road(road))
    }
}

/// Constant velocity: every vehicle keeps its speed and course (heading plus slip angle), except
/// that its lateral motion stops at the centre of the lane it is heading for (the signalled lane,
/// else its own): drivers end a lane change in the new lane, and a vehicle drifting back to its
/// lane centre does not cross it.
#[derive(Clone, Copy, Debug, Default)]
pub struct ConstantVelocity;

impl ConstantVelocity {
    /// The constant-velocity trajectory of the vehicle in `slot`.
    pub fn trajectory(view: &WorldView<'_>, slot: usize, horizon: usize, dt: f64) -> Trajectory {
        let v = &view.vehicles[slot];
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
    }
}

impl TrajectoryPredictor for ConstantVelocity {
    fn name(&self) -> &str {
        "cv"
    }

    fn predict(&mut self, view: &WorldView<'_>, scenes: &[Scene], horizon: usize, dt: f64) -> Vec<Vec<Trajectory>> {
        scenes.iter().map(|sc| sc.hvs.iter().map(|&s| Self::trajectory(view, s, horizon, dt)).collect()).collect()
    }
}
