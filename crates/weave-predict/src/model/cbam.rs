//! Convolutional block attention (Woo et al., 2018) on per-node sequences [N, C, T].
//!
//! One block: y = relu(conv3(x)); channel attention y <- y * sigmoid(MLP(avg_T y) + MLP(max_T y))
//! (one MLP, C -> C/4 -> C, shared by both poolings); spatial (here: temporal) attention
//! y <- y * sigmoid(conv3([avg_C y; max_C y])); output x + y (residual, so that three blocks
//! train as easily as one).

use burn::nn::conv::{Conv1d, Conv1dConfig};
use burn::nn::{Linear, LinearConfig, PaddingConfig1d};
use burn::prelude::*;
use burn::tensor::activation::{relu, sigmoid};

#[derive(Module, Debug)]
pub struct Cbam {
    pub(crate) conv: Conv1d,
    pub(crate) mlp1: Linear,
    pub(crate) mlp2: Linear,
    pub(crate) spatial: Conv1d,
}

pub fn conv3(c_in: usize, c_out: usize, device: &Device) -> Conv1d {
    Conv1dConfig::new(c_in, c_out, 3).with_padding(PaddingConfig1d::Explicit(1, 1)).init(device)
}

impl Cbam {
    pub fn new(c: usize, device: &Device) -> Self {
        let r = (c / 4).max(1);
        Self {
            conv: conv3(c, c, device),
            mlp1: LinearConfig::new(c, r).init(device),
            mlp2: LinearConfig::new(r, c).init(device),
            spatial: conv3(2, 1, device),
        }
    }

    fn mlp(&self, x: Tensor<2>) -> Tensor<2> {
        self.mlp2.forward(relu(self.mlp1.forward(x)))
    }

    /// [N, C, T] -> [N, C, T].
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let [n, c, _] = x.dims();
        let y = relu(self.conv.forward(x.clone()));
        let avg: Tensor<2> = y.clone().mean_dim(2).reshape([n, c]);
        let max: Tensor<2> = y.clone().max_dim(2).reshape([n, c]);
        let ca = sigmoid(self.mlp(avg) + self.mlp(max)).unsqueeze_dim::<3>(2);
        let y = y * ca;
        let pooled = Tensor::cat(vec![y.clone().mean_dim(1), y.clone().max_dim(1)], 1);
        let sa = sigmoid(self.spatial.forward(pooled));
        x + y * sa
    }
}
