//! From a CAV's scene in the simulation to a [`Sample`](crate::features::Sample) record: the
//! one path used both for datasets and for prediction in the loop, so that the model sees the
//! same inputs in training and in closed loop.

use weave_control::{ConstantVelocity, Scene};
use weave_sim::WorldView;

use crate::features::{build_sample, Meta, NodeData, T_OUT};
use crate::tracks::Tracks;

/// The sample of `scene` at `view.step`, without targets (a dataset fills them in with
/// [`set_future`](crate::features::set_future) once the run is over). `tracks` must have
/// observed `view`.
pub fn scene_sample(view: &WorldView<'_>, tracks: &Tracks, scene: &Scene) -> Vec<f32> {
    let t = view.step;
    let ego = tracks.ego_positions(view.vehicles[scene.ego].id, t);
    let nodes: Vec<NodeData> = scene
        .hvs
        .iter()
        .map(|&s| {
            let id = view.vehicles[s].id;
            let cv = ConstantVelocity::trajectory(view, s, T_OUT, view.dt);
            NodeData {
                history: tracks.history(id, t),
                future: [None; T_OUT],
                cv: std::array::from_fn(|j| [cv[j][0] as f32, cv[j][1] as f32]),
            }
        })
        .collect();
    let meta = Meta {
        step: t,
        ego: view.vehicles[scene.ego].id,
        nodes: scene.hvs.iter().map(|&s| view.vehicles[s].id).collect(),
    };
    build_sample(&ego, &nodes, &meta)
}
