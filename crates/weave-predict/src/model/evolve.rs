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

/// GRU cell on the columns of a weight matrix (input and hidden size F). The reset and update
/// gates share one input and one hidden projection (2F outputs each), which halves the number of
/// small matrix products per step without changing the cell.
#[derive(Module, Debug)]
pub struct MatrixGru {
    pub(crate) gates_x: Linear,
    pub(crate) gates_w: Linear,
    pub(crate) cand_x: Linear,
    pub(crate) cand_w: Linear,
    f: usize,
}

impl MatrixGru {
    fn new(f: usize, device: &Device) -> Self {
        Self {
            gates_x: LinearConfig::new(f, 2 * f).init(device),
            gates_w: LinearConfig::new(f, 2 * f).with_bias(false).init(device),
            cand_x: LinearConfig::new(f, f).init(device),
            cand_w: LinearConfig::new(f, f).with_bias(false).init(device),
            f,
        }
    }

    /// The input projections (W_x x + b, W_c x + b_c) of all steps at once; x: [..., F].
    fn project_inputs<const D: usize>(&self, x: Tensor<D>) -> (Tensor<D>, Tensor<D>) {
        (self.gates_x.forward(x.clone()), self.cand_x.forward(x))
    }

    /// One step from the projected input (gx [N x 2F], cx [N x F]) and w [N x F] (one row per
    /// column of W); returns the new w:
    /// r, u = sigmoid(W_x x + U_w w + b), c = tanh(W_c x + U_c (r * w) + b_c),
    /// w' = w + u * (c - w).
    fn step(&self, gx: Tensor<2>, cx: Tensor<2>, w: Tensor<2>) -> Tensor<2> {
        let g = sigmoid(gx + self.gates_w.forward(w.clone()));
        let r = g.clone().narrow(1, 0, self.f);
        let u = g.narrow(1, self.f, self.f);
        let c = tanh(cx + self.cand_w.forward(r * w.clone()));
        w.clone() + u * (c - w)
    }
}

/// The EvolveGCN-H layer.
#[derive(Module, Debug)]
pub struct EvolveGcn {
    pub(crate) w0: Param<Tensor<2>>,
    pub(crate) score: Linear,
    pub(crate) summary: Linear,
    pub(crate) gru: MatrixGru,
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
    ///
    /// Everything that does not depend on W_{t-1} (the summaries, the GRU's input projections,
    /// A_hat H_t and the final products) is computed for all steps at once; the loop over the
    /// steps only runs the GRU's recurrent part.
    pub fn forward(&self, feats: Tensor<4>, mask: Tensor<2>, adj: Tensor<3>) -> Tensor<4> {
        let [b, _, t_in, f] = feats.dims();
        let (fh, hh) = (self.f, self.h);
        debug_assert_eq!(f, fh);
        // Summaries: masked softmax over the nodes of a learned score, per step.
        let neg = (mask - 1.0).unsqueeze_dim::<3>(2).unsqueeze_dim::<4>(3) * 1e4;
        let alpha = softmax(self.score.forward(feats.clone()) + neg, 1);
        let s: Tensor<3> = (alpha * feats.clone()).sum_dim(1).reshape([b, t_in, f]);
        let z: Tensor<4> = self.summary.forward(s).reshape([b, t_in, fh, hh]);
        // GRU inputs, one row per column of W: [B, T, H_g, F], projected for all steps at once.
        let (gx_all, cx_all) = self.gru.project_inputs(z.swap_dims(2, 3));
        let mut w: Tensor<2> =
            self.w0.val().swap_dims(0, 1).unsqueeze_dim::<3>(0).repeat_dim(0, b).reshape([b * hh, fh]);
        let mut ws = Vec::with_capacity(t_in);
        for t in 0..t_in {
            let gx: Tensor<2> = gx_all.clone().narrow(1, t, 1).reshape([b * hh, 2 * fh]);
            let cx: Tensor<2> = cx_all.clone().narrow(1, t, 1).reshape([b * hh, fh]);
            w = self.gru.step(gx, cx, w);
            ws.push(w.clone().reshape([b, hh, fh]));
        }
        // All W_t stacked: [B, T, F, H_g]; G_t = relu((A_hat H_t) W_t) in one batched product.
        let w_all: Tensor<4> = Tensor::stack::<4>(ws, 1).swap_dims(2, 3);
        let a: Tensor<4> = adj.unsqueeze_dim::<4>(1).repeat_dim(1, t_in);
        let ah = a.matmul(feats.swap_dims(1, 2));
        relu(ah.matmul(w_all)).swap_dims(1, 2)
    }
}

/// The static GCN of GCN-Pishgu: one weight matrix for all steps.
#[derive(Module, Debug)]
pub struct StaticGcn {
    pub(crate) w: Linear,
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
