//! The actor and the critic (the paper's section V-B).
//!
//! Both read a grid of C = 3 feature channels over H rows (cells) and W = D columns (the past
//! upper-level steps) through two 3 x 3 convolutions (padding 1, ReLU), flatten it, append E extra
//! inputs (the penetration rate, and for Bi-Level-L the own cell's lane and position) and pass it
//! through three fully connected tanh layers:
//!
//! | net | hidden widths | output |
//! |---|---|---|
//! | actor | 128, 512, 384 | O Gaussian means (300 = 5 x 60 cells for Bi-Level-G, 5 for Bi-Level-L's one cell) and a learned log standard deviation per output |
//! | critic | 64, 128, 64 | the state value |
//!
//! The output layers start at zero weights, so that an untrained actor's mean is the conventional
//! weights (the MPC benchmark) and an untrained critic says 0.

use burn::module::Param;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Initializer, Linear, LinearConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::{relu, tanh};

use crate::config::NetConfig;

/// Input geometry of a net: the grid (rows x columns, 3 channels) and the extra inputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InputShape {
    pub rows: usize,
    pub cols: usize,
    pub extras: usize,
}

/// Channels of the input grid.
pub const CHANNELS: usize = 3;

#[derive(Module, Debug)]
pub struct ConvTrunk {
    c1: Conv2d,
    c2: Conv2d,
}

impl ConvTrunk {
    fn new(channels: usize, device: &Device) -> Self {
        let conv = |i: usize, o: usize| {
            Conv2dConfig::new([i, o], [3, 3]).with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1)).init(device)
        };
        Self { c1: conv(CHANNELS, channels), c2: conv(channels, channels) }
    }

    /// grid [B, 3, H, W], extras [B, E] -> [B, channels H W + E].
    fn forward(&self, grid: Tensor<4>, extras: Tensor<2>) -> Tensor<2> {
        let [b, _, _, _] = grid.dims();
        let y = relu(self.c2.forward(relu(self.c1.forward(grid))));
        let [_, c, h, w] = y.dims();
        Tensor::cat(vec![y.reshape([b, c * h * w]), extras], 1)
    }
}

fn mlp(widths: &[usize], device: &Device) -> Vec<Linear> {
    widths.windows(2).map(|w| LinearConfig::new(w[0], w[1]).init(device)).collect()
}

fn zero_layer(i: usize, o: usize, device: &Device) -> Linear {
    LinearConfig::new(i, o).with_initializer(Initializer::Zeros).init(device)
}

/// The Gaussian policy.
#[derive(Module, Debug)]
pub struct Actor {
    trunk: ConvTrunk,
    hidden: Vec<Linear>,
    mean: Linear,
    pub(crate) log_std: Param<Tensor<1>>,
}

impl Actor {
    pub fn new(cfg: &NetConfig, input: InputShape, outputs: usize, device: &Device) -> Self {
        let flat = cfg.conv_channels * input.rows * input.cols + input.extras;
        let widths = [flat, cfg.actor_hidden[0], cfg.actor_hidden[1], cfg.actor_hidden[2]];
        Self {
            trunk: ConvTrunk::new(cfg.conv_channels, device),
            hidden: mlp(&widths, device),
            mean: zero_layer(cfg.actor_hidden[2], outputs, device),
            log_std: Param::from_tensor(Tensor::full([outputs], cfg.init_log_std, device)),
        }
    }

    /// The means [B, O].
    pub fn forward(&self, grid: Tensor<4>, extras: Tensor<2>) -> Tensor<2> {
        let mut x = self.trunk.forward(grid, extras);
        for l in &self.hidden {
            x = tanh(l.forward(x));
        }
        self.mean.forward(x)
    }

    /// The log standard deviations [O].
    pub fn log_std(&self) -> Tensor<1> {
        self.log_std.val()
    }
}

/// The state-value net.
#[derive(Module, Debug)]
pub struct Critic {
    trunk: ConvTrunk,
    hidden: Vec<Linear>,
    value: Linear,
}

impl Critic {
    pub fn new(cfg: &NetConfig, input: InputShape, device: &Device) -> Self {
        let flat = cfg.conv_channels * input.rows * input.cols + input.extras;
        let widths = [flat, cfg.critic_hidden[0], cfg.critic_hidden[1], cfg.critic_hidden[2]];
        Self {
            trunk: ConvTrunk::new(cfg.conv_channels, device),
            hidden: mlp(&widths, device),
            value: zero_layer(cfg.critic_hidden[2], 1, device),
        }
    }

    /// The values [B].
    pub fn forward(&self, grid: Tensor<4>, extras: Tensor<2>) -> Tensor<1> {
        let mut x = self.trunk.forward(grid, extras);
        for l in &self.hidden {
            x = tanh(l.forward(x));
        }
        let [b, _] = x.dims();
        self.value.forward(x).reshape([b])
    }
}
