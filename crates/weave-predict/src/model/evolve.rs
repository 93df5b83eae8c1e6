//! Graph convolutions over the observed steps: EvolveGCN-H (weights evolved by a GRU) and the
//! static GCN of the GCN-Pishgu baseline.
//!
//! On every observed step t the layer computes G_t = relu(A_hat H_t W_t), with H_t the node
//! features [K x F] of step t and A_hat the normalised adjacency with self-loops of the complete
//! graph over the present nodes (D^-1/2 (A + I) D^-1/2 = 1/n on every pair of present nodes).
//!
//! **EvolveGCN-H** (Pareja et al., 2020): W_t = GRU(Z_t, W_{t-1}), the GRU applied to every
//! column of W (hidden state of size F) with the summary Z_t of the nodes of step t as input.
//! We chose -H over -O because its input is the node set itself: the vehicles around a CAV
//! appear and disappear, and -O (a GRU on the weights alone) could not react to who is there.
//! The summary: the original takes the top-k nodes by a learned score, with k the number of
//! columns of W (32), more than our at most 6 nodes; we pool the present nodes with a masked
//! softmax of the same learned score, s = sum_i alpha_i h_i, and map s linearly to the shape of
//! W (Z_t = reshape(L s)), which keeps the idea (weights driven by the current nodes) for
//! graphs of any size 1..K.
//!
//! | symbol | shape | meaning |
//! |---|---|---|
//! | H_t | B x K x F | node features of step t |
//! | W_t | B x F x H | GCN weights of step t (per sample) |
//! | A_hat | B x K x K | normalised adjacency |
//! | G_t | B x K x H | output of step t |

use burn::module::Param;
use burn::nn::{Initializer, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::{relu, sigmoid, softmax, tanh};

/// GRU cell on the columns of a weight matrix (input and hidden size F).
#[derive(Module, Debug)]
pub struct MatrixGru {
    wr: Linear,
    ur: Linear,
    wu: Linear,
    uu: Linear,
    wc: Linear,
    uc: Linear,
}

impl MatrixGru {
    fn new(f: usize, device: &Device) -> Self {
        let l = |bias| LinearConfig::new(f, f).with_bias(bias).init(device);
        Self { wr: l(true), ur: l(false), wu: l(true), uu: l(false), wc: l(true), uc: l(false) }
    }

    /// x, w: [N x F] (one row per column of W); returns the new w.
    fn forward(&self, x: Tensor<2>, w: Tensor<2>) -> Tensor<2> {
        let r = sigmoid(self.wr.forward(x.clone()) + self.ur.forward(w.clone()));
        let u = sigmoid(self.wu.forward(x.clone()) + self.uu.forward(w.clone()));
        let c = tanh(self.wc.forward(x) + self.uc.forward(r * w.clone()));
        w.clone() + u * (c - w)
    }
}

/// The EvolveGCN-H layer.
#[derive(Module, Debug)]
pub struct EvolveGcn {
    w0: Param<Tensor<2>>,
    score: Linear,
    summary: Linear,
    gru: MatrixGru,
    f: usize,
    h: usize,
}

impl EvolveGcn {
    pub fn new(f: usize, h: usize, device: &Device) -> Self {
        Self {
            w0: Initializer::XavierUniform { gain: 1.0 }.init_with([f, h], Some(f), Some(h), device),
            score: LinearConfig::new(f, 1).with_bias(false).init(device),
            summary: LinearConfig::new(f, f * h).init(device),
            gru: MatrixGru::new(f, device),
            f,
            h,
        }
    }

    /// feats [B, K, T, F], mask [B, K], adj [B, K, K] -> [B, K, T, H].
    pub fn forward(&self, feats: Tensor<4>, mask: Tensor<2>, adj: Tensor<3>) -> Tensor<4> {
        let [b, k, t_in, f] = feats.dims();
        let (fh, hh) = (self.f, self.h);
        debug_assert_eq!(f, fh);
        let mut w: Tensor<3> = self.w0.val().unsqueeze_dim::<3>(0).repeat_dim(0, b);
        let neg = (mask.clone() - 1.0).unsqueeze_dim::<3>(2) * 1e4;
        let mut outs = Vec::with_capacity(t_in);
        for t in 0..t_in {
            let h: Tensor<3> = feats.clone().narrow(2, t, 1).reshape([b, k, f]);
            let alpha = softmax(self.score.forward(h.clone()) + neg.clone(), 1);
            let s: Tensor<2> = (alpha * h.clone()).sum_dim(1).reshape([b, f]);
            let z: Tensor<3> = self.summary.forward(s).reshape([b, fh, hh]);
            let x = z.swap_dims(1, 2).reshape([b * hh, fh]);
            let wc = w.swap_dims(1, 2).reshape([b * hh, fh]);
            w = self.gru.forward(x, wc).reshape([b, hh, fh]).swap_dims(1, 2);
            outs.push(relu(adj.clone().matmul(h.matmul(w.clone()))));
        }
        Tensor::stack(outs, 2)
    }
}

/// The static GCN of GCN-Pishgu: one weight matrix for all steps.
#[derive(Module, Debug)]
pub struct StaticGcn {
    w: Linear,
}

impl StaticGcn {
    pub fn new(f: usize, h: usize, device: &Device) -> Self {
        Self { w: LinearConfig::new(f, h).with_bias(false).init(device) }
    }

    /// feats [B, K, T, F], adj [B, K, K] -> [B, K, T, H].
    pub fn forward(&self, feats: Tensor<4>, adj: Tensor<3>) -> Tensor<4> {
        let [_, _, t_in, _] = feats.dims();
        let x = self.w.forward(feats.swap_dims(1, 2));
        let a: Tensor<4> = adj.unsqueeze_dim::<4>(1).repeat_dim(1, t_in);
        relu(a.matmul(x)).swap_dims(1, 2)
    }
}
