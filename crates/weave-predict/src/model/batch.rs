//! Tensors of a batch of samples.

use burn::prelude::*;

use crate::features::{Sample, K, NODE_FEATURES, T_IN, T_OUT};

/// A batch of B scenes.
///
/// | field | shape | content |
/// |---|---|---|
/// | `feats` | B x K x T_in x F | node features (see [`crate::features`]) |
/// | `gin` | B x K x 2 T_in | normalised absolute positions, flattened |
/// | `mask` | B x K | 1 for present nodes |
/// | `adj` | B x K x K | normalised adjacency of the complete graph with self-loops (1/n) |
/// | `sum_adj` | B x K x K | 1 on every pair of present nodes |
/// | `cv` | B x K x T_out x 2 | constant-velocity prediction relative to the last position (m) |
/// | `target` | B x K x T_out x 2 | true positions relative to the last position (m) |
/// | `tmask` | B x K x T_out | 1 where the target exists |
/// | `present` | N | indices b K + k of the N present nodes (the per-node layers run on these only) |
#[derive(Clone, Debug)]
pub struct Batch {
    pub feats: Tensor<4>,
    pub gin: Tensor<3>,
    pub mask: Tensor<2>,
    pub adj: Tensor<3>,
    pub sum_adj: Tensor<3>,
    pub cv: Tensor<4>,
    pub target: Tensor<4>,
    pub tmask: Tensor<3>,
    pub present: Tensor<1, Int>,
}

impl Batch {
    pub fn new(samples: &[Sample<'_>], device: &Device) -> Self {
        let b = samples.len();
        let mut feats = Vec::with_capacity(b * K * T_IN * NODE_FEATURES);
        let mut gin = Vec::with_capacity(b * K * 2 * T_IN);
        let mut mask = Vec::with_capacity(b * K);
        let mut adj = Vec::with_capacity(b * K * K);
        let mut sum_adj = Vec::with_capacity(b * K * K);
        let mut cv = Vec::with_capacity(b * K * T_OUT * 2);
        let mut target = Vec::with_capacity(b * K * T_OUT * 2);
        let mut tmask = Vec::with_capacity(b * K * T_OUT);
        let mut present_idx: Vec<i64> = Vec::with_capacity(b * K);
        for (bi, s) in samples.iter().enumerate() {
            let n = s.nodes();
            for k in 0..K {
                let present = k < n;
                if present {
                    present_idx.push((bi * K + k) as i64);
                }
                for i in 0..T_IN {
                    if present {
                        let ft = s.features(k, i);
                        feats.extend_from_slice(&ft);
                        gin.extend_from_slice(&ft[..2]);
                    } else {
                        feats.extend_from_slice(&[0.0; NODE_FEATURES]);
                        gin.extend_from_slice(&[0.0; 2]);
                    }
                }
                mask.push(f32::from(u8::from(present)));
                for j in 0..K {
                    let pair = present && j < n;
                    adj.push(if pair { 1.0 / n as f32 } else { 0.0 });
                    sum_adj.push(f32::from(u8::from(pair)));
                }
                let last = if present { s.last(k) } else { [0.0; 2] };
                for j in 0..T_OUT {
                    let c = if present { s.cv(k, j) } else { last };
                    cv.extend_from_slice(&[c[0] - last[0], c[1] - last[1]]);
                    match s.future(k, j).filter(|_| present) {
                        Some(f) => {
                            target.extend_from_slice(&[f[0] - last[0], f[1] - last[1]]);
                            tmask.push(1.0);
                        }
                        None => {
                            target.extend_from_slice(&[0.0, 0.0]);
                            tmask.push(0.0);
                        }
                    }
                }
            }
        }
        let t = |v: Vec<f32>, shape: Vec<usize>| TensorData::new(v, shape);
        Self {
            feats: Tensor::from_data(t(feats, vec![b, K, T_IN, NODE_FEATURES]), device),
            gin: Tensor::from_data(t(gin, vec![b, K, 2 * T_IN]), device),
            mask: Tensor::from_data(t(mask, vec![b, K]), device),
            adj: Tensor::from_data(t(adj, vec![b, K, K]), device),
            sum_adj: Tensor::from_data(t(sum_adj, vec![b, K, K]), device),
            cv: Tensor::from_data(t(cv, vec![b, K, T_OUT, 2]), device),
            target: Tensor::from_data(t(target, vec![b, K, T_OUT, 2]), device),
            tmask: Tensor::from_data(t(tmask, vec![b, K, T_OUT]), device),
            present: {
                let n = present_idx.len();
                Tensor::from_data(TensorData::new(present_idx, vec![n]), device)
            },
        }
    }
}
