//! Observed tracks of the vehicles, by id and step: the memory a predictor needs for the
//! T_in-step history of its nodes, and, kept whole, the source of dataset targets.

use std::collections::BTreeMap;

use weave_sim::{Vehicle, WorldView};

use crate::features::{Observation, T_IN, T_OUT};

/// The observation of a vehicle now.
pub fn observe_vehicle(v: &Vehicle) -> Observation {
    [v.state.x as f32, v.state.y as f32, v.state.speed as f32, v.state.heading as f32, f32::from(v.turn_signal())]
}

/// Observations by vehicle id, each a list of (step, observation) in increasing step order.
#[derive(Clone, Debug, Default)]
pub struct Tracks {
    tracks: BTreeMap<u32, Vec<(u64, Observation)>>,
    /// Keep only the last this many steps (None: everything, for datasets).
    window: Option<u64>,
}

impl Tracks {
    /// Tracks that remember the last T_in steps (for prediction in the loop).
    pub fn rolling() -> Self {
        Self { tracks: BTreeMap::new(), window: Some(T_IN as u64) }
    }

    /// Tracks that keep every observation (for dataset extraction).
    pub fn complete() -> Self {
        Self { tracks: BTreeMap::new(), window: None }
    }

    /// Record every vehicle of `view` at `view.step` (once per step).
    pub fn observe(&mut self, view: &WorldView<'_>) {
        let step = view.step;
        for v in view.vehicles {
            let t = self.tracks.entry(v.id).or_default();
            if t.last().is_some_and(|&(s, _)| s >= step) {
                continue;
            }
            t.push((step, observe_vehicle(v)));
        }
        if let Some(w) = self.window {
            let oldest = step.saturating_sub(w - 1);
            self.tracks.retain(|_, t| {
                t.retain(|&(s, _)| s >= oldest);
                !t.is_empty()
            });
        }
    }

    fn at(&self, id: u32, step: u64) -> Option<Observation> {
        let t = self.tracks.get(&id)?;
        t.binary_search_by_key(&step, |&(s, _)| s).ok().map(|i| t[i].1)
    }

    /// Observations of `id` at steps t-T_in+1..=t (None where not observed).
    pub fn history(&self, id: u32, t: u64) -> [Option<Observation>; T_IN] {
        std::array::from_fn(|i| {
            let back = (T_IN - 1 - i) as u64;
            t.checked_sub(back).and_then(|s| self.at(id, s))
        })
    }

    /// Positions of `id` at steps t+1..=t+T_out (None where it was no longer on the road).
    pub fn future(&self, id: u32, t: u64) -> [Option<[f32; 2]>; T_OUT] {
        std::array::from_fn(|j| self.at(id, t + 1 + j as u64).map(|o| [o[0], o[1]]))
    }

    /// Ego positions at steps t-T_in+1..=t, the earliest observed one repeated before it.
    pub fn ego_positions(&self, id: u32, t: u64) -> [[f32; 2]; T_IN] {
        let h = self.history(id, t);
        let first = h.iter().flatten().next().map(|o| [o[0], o[1]]).unwrap_or([0.0, 0.0]);
        std::array::from_fn(|i| h[i].map(|o| [o[0], o[1]]).unwrap_or(first))
    }

    /// Number of vehicles tracked.
    pub fn len(&self) -> usize {
        self.tracks.len()
    }

    pub fn is_empty(&self) -> bool {
        self.tracks.is_empty()
    }
}
