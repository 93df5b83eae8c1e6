//! The sample of one scene and the model inputs built from it.
//!
//! A [`Sample`] is one CAV (the ego) at one step `t` with up to [`K`] surrounding HVs (its
//! scene, `weave_control::surrounding_hvs`). Per HV node it holds the raw observations of steps
//! t-9..t, the true positions of steps t+1..t+16 (the target) and the constant-velocity
//! prediction made at t (the baseline, and the base the learned models correct).
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | T_in = [`T_IN`] | observed steps, t-9..t | - |
//! | T_out = [`T_OUT`] | predicted steps, t+1..t+16 | - |
//! | K = [`K`] | node slots of a scene | - |
//! | (p_x, p_y) | position of the centre of gravity | m |
//! | v, psi | speed, heading | m/s, rad |
//! | s | turn signal (-1 right, 0, +1 left) | - |
//!
//! Model input per node and observed step ([`NODE_FEATURES`] values, fixed scales so that every
//! input is of order one): (p_x - 500)/100, (p_y - 5)/3.75, (p_x - p_x^ego)/50,
//! (p_y - p_y^ego)/3.75, v/30, 10 psi, s, and a validity flag. A step before the vehicle was
//! observed (it had just entered the road, or the predictor missed steps) repeats the earliest
//! valid observation with the flag 0. Targets and predictions are positions relative to the last
//! observed position, in metres.

/// Observed steps per node.
pub const T_IN: usize = 10;
/// Predicted steps per node (the MPC horizon).
pub const T_OUT: usize = 16;
/// Node slots per scene (leader and follower on three lanes).
pub const K: usize = weave_control::predictor::MAX_SCENE_HVS;
/// Model input features per node and observed step.
pub const NODE_FEATURES: usize = 8;
/// Raw values per node and observed step: p_x, p_y, v, psi, s, valid.
pub const RAW: usize = 6;

/// One observation of a vehicle: p_x [m], p_y [m], v [m/s], psi [rad], turn signal [-].
pub type Observation = [f32; 5];

/// Length of one sample in f32 values (the on-disk record).
pub const SAMPLE_LEN: usize = 1 + 2 * T_IN + K * NODE_LEN + META_LEN;
/// Trailing identification of a sample: step t, ego id, node ids (exact in f32 below 2^24).
pub const META_LEN: usize = 2 + K;
/// Values per node: history, future (x, y, valid), constant-velocity prediction (x, y).
pub const NODE_LEN: usize = T_IN * RAW + T_OUT * 3 + T_OUT * 2;

/// One scene at one step, as a flat record of [`SAMPLE_LEN`] values:
/// `[n, ego (x, y) x T_in, node 0, ..., node K-1, t, ego id, node ids x K]`, each node
/// `[(x, y, v, psi, s, valid) x T_in, (x, y, valid) x T_out, (x, y) x T_out]`; nodes and ids
/// past `n` are zeros. Future positions are absolute (m), the constant-velocity prediction is absolute.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample<'a>(pub &'a [f32]);

/// Assemble a sample record. `ego` holds the ego positions of steps t-9..t (the ego is on the road
/// at all of them, or its earliest position repeats); each node gives its observations
/// (None where not observed, the last one present), future positions (None after it left)
/// and constant-velocity prediction.
pub fn build_sample(ego: &[[f32; 2]; T_IN], nodes: &[NodeData], meta: &Meta) -> Vec<f32> {
    assert!(nodes.len() <= K, "at most K nodes");
    let mut v = vec![0.0f32; SAMPLE_LEN];
    v[0] = nodes.len() as f32;
    for (i, p) in ego.iter().enumerate() {
        v[1 + 2 * i] = p[0];
        v[2 + 2 * i] = p[1];
    }
    for (k, n) in nodes.iter().enumerate() {
        let o = node_offset(k);
        let first = n.history.iter().flatten().next().copied().expect("a node is observed at step t");
        for (i, h) in n.history.iter().enumerate() {
            let (obs, valid) = match h {
                Some(h) => (*h, 1.0),
                None => (first, 0.0),
            };
            v[o + RAW * i..o + RAW * i + 5].copy_from_slice(&obs);
            v[o + RAW * i + 5] = valid;
        }
        let of = o + T_IN * RAW;
        for (i, f) in n.future.iter().enumerate() {
            if let Some(f) = f {
                v[of + 3 * i] = f[0];
                v[of + 3 * i + 1] = f[1];
                v[of + 3 * i + 2] = 1.0;
            }
        }
        let oc = of + T_OUT * 3;
        for (i, c) in n.cv.iter().enumerate() {
            v[oc + 2 * i] = c[0];
            v[oc + 2 * i + 1] = c[1];
        }
    }
    let om = SAMPLE_LEN - META_LEN;
    v[om] = meta.step as f32;
    v[om + 1] = meta.ego as f32;
    for (k, id) in meta.nodes.iter().enumerate() {
        v[om + 2 + k] = *id as f32;
    }
    v
}

/// Which step and vehicles a sample is about.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Meta {
    pub step: u64,
    pub ego: u32,
    pub nodes: Vec<u32>,
}

impl Sample<'_> {
    /// Step, ego id and node ids.
    pub fn meta(&self) -> Meta {
        let om = SAMPLE_LEN - META_LEN;
        Meta {
            step: self.0[om] as u64,
            ego: self.0[om + 1] as u32,
            nodes: (0..self.nodes()).map(|k| self.0[om + 2 + k] as u32).collect(),
        }
    }

    pub fn nodes(&self) -> usize {
        self.0[0] as usize
    }

    /// Raw observation (x, y, v, psi, s, valid) of node `k` at observed step `i` (0 = t-9).
    pub fn raw(&self, k: usize, i: usize) -> &[f32] {
        let o = node_offset(k) + RAW * i;
        &self.0[o..o + RAW]
    }

    /// Ego position at observed step `i`.
    pub fn ego(&self, i: usize) -> [f32; 2] {
        [self.0[1 + 2 * i], self.0[2 + 2 * i]]
    }

    /// True position of node `k` at step t+1+j, if it was still on the road.
    pub fn future(&self, k: usize, j: usize) -> Option<[f32; 2]> {
        let o = node_offset(k) + T_IN * RAW + 3 * j;
        (self.0[o + 2] > 0.5).then(|| [self.0[o], self.0[o + 1]])
    }

    /// Constant-velocity prediction of node `k` for step t+1+j.
    pub fn cv(&self, k: usize, j: usize) -> [f32; 2] {
        let o = node_offset(k) + T_IN * RAW + 3 * T_OUT + 2 * j;
        [self.0[o], self.0[o + 1]]
    }

    /// Last observed position of node `k`.
    pub fn last(&self, k: usize) -> [f32; 2] {
        let r = self.raw(k, T_IN - 1);
        [r[0], r[1]]
    }

    /// Model features of node `k` at observed step `i` (see the module docs).
    pub fn features(&self, k: usize, i: usize) -> [f32; NODE_FEATURES] {
        let r = self.raw(k, i);
        let e = self.ego(i);
        [
            (r[0] - 500.0) / 100.0,
            (r[1] - 5.0) / 3.75,
            (r[0] - e[0]) / 50.0,
            (r[1] - e[1]) / 3.75,
            r[2] / 30.0,
            10.0 * r[3],
            r[4],
            r[5],
        ]
    }
}

/// Write the true future positions of node `k` into a sample record.
pub fn set_future(record: &mut [f32], k: usize, future: &[Option<[f32; 2]>; T_OUT]) {
    let of = node_offset(k) + T_IN * RAW;
    for (i, f) in future.iter().enumerate() {
        let (x, y, valid) = match f {
            Some(f) => (f[0], f[1], 1.0),
            None => (0.0, 0.0, 0.0),
        };
        record[of + 3 * i..of + 3 * i + 3].copy_from_slice(&[x, y, valid]);
    }
}

fn node_offset(k: usize) -> usize {
    1 + 2 * T_IN + k * NODE_LEN
}

/// The data of one node for [`Sample::build`].
#[derive(Clone, Debug)]
pub struct NodeData {
    pub history: [Option<Observation>; T_IN],
    pub future: [Option<[f32; 2]>; T_OUT],
    pub cv: [[f32; 2]; T_OUT],
}
