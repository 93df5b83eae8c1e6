//! The actor and the critic (the paper's section V-B).
//!
//! Both read a grid of C = 3 feature channels over H rows (cells) and W = D columns (the past
//! upper-level steps) through two 3 x 3 convolutions (padding 1, leaky ReLU by default, the
//! paper's ReLU as a setting), flatten it, append E extra inputs (the penetration rate; for
//! Bi-Level-L the own cell's lane and position; for the critic the fraction of the episode still
//! to go) and pass it through three fully connected tanh layers, each pre-activation normalised
//! over the layer (LayerNorm, `nets.layer_norm`):
//!
//! | net | hidden widths | output |
//! |---|---|---|
//! | actor | 128, 512, 384 (8 before the tiled head: `nets.tiled_context`) | O Gaussian means (300 = 5 x 60 cells for Bi-Level-G, 5 for Bi-Level-L's one cell) and a learned log standard deviation per output |
//! | critic | 64, 128, 64 | the state value |
//!
//! Initialisation (`nets.orthogonal_init`, the default): orthogonal weights with the gain of the
//! activation that follows (sqrt 2 for the conv layers, 5/3 for tanh), 0.01 for the actor's
//! means (an untrained actor stays within about 0.01 of action 0, the conventional weights),
//! 1 for the value, zero biases (the recipe of CleanRL's PPO). Without it: burn's default
//! initialisation with zero output layers (an untrained actor's mean is exactly action 0).

use burn::module::Param;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Initializer, LayerNorm, LayerNormConfig, Linear, LinearConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::{leaky_relu, relu, tanh};
use rand_chacha::ChaCha8Rng;

use crate::config::{Activation, ActorHead, NetConfig};
use crate::init::orthogonal;
pub use crate::layout::{InputShape, CHANNELS};

/// Gain of orthogonal weights before a ReLU-like activation.
const RELU_GAIN: f64 = std::f64::consts::SQRT_2;
/// Gain before tanh.
const TANH_GAIN: f64 = 5.0 / 3.0;

#[derive(Module, Debug)]
pub struct ConvTrunk {
    c1: Conv2d,
    c2: Conv2d,
    #[module(skip)]
    activation: Activation,
}

fn zero_bias(n: usize, device: &Device) -> Option<Param<Tensor<1>>> {
    Some(Param::from_tensor(Tensor::zeros([n], device)))
}

fn param<const D: usize>(values: Vec<f32>, shape: [usize; D], device: &Device) -> Param<Tensor<D>> {
    Param::from_tensor(Tensor::from_data(TensorData::new(values, shape.to_vec()), device))
}

impl ConvTrunk {
    fn new(cfg: &NetConfig, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        let channels = cfg.conv_channels;
        let mut conv = |i: usize, o: usize| {
            let mut l =
                Conv2dConfig::new([i, o], [3, 3]).with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1)).init(device);
            if cfg.orthogonal_init {
                // Weights [out, in, 3, 3]: orthonormal rows of length 9 in.
                l.weight = param(orthogonal(o, 9 * i, RELU_GAIN, rng), [o, i, 3, 3], device);
                l.bias = zero_bias(o, device);
            }
            l
        };
        let c1 = conv(CHANNELS, channels);
        let c2 = conv(channels, channels);
        Self { c1, c2, activation: cfg.conv_activation }
    }

    fn act(&self, x: Tensor<4>) -> Tensor<4> {
        match self.activation {
            Activation::Relu => relu(x),
            Activation::LeakyRelu => leaky_relu(x, 0.01),
        }
    }

    /// grid [B, 3, H, W] -> features [B, channels, H, W].
    fn features(&self, grid: Tensor<4>) -> Tensor<4> {
        self.act(self.c2.forward(self.act(self.c1.forward(grid))))
    }

    /// grid [B, 3, H, W], extras [B, E] -> [B, channels H W + E].
    fn forward(&self, grid: Tensor<4>, extras: Tensor<2>) -> Tensor<2> {
        Self::flatten(self.features(grid), extras)
    }

    fn flatten(y: Tensor<4>, extras: Tensor<2>) -> Tensor<2> {
        let [b, c, h, w] = y.dims();
        Tensor::cat(vec![y.reshape([b, c * h * w]), extras], 1)
    }

    /// Share of the second conv layer's units that are positive on `grid` (a dead unit never is).
    pub fn active_share(&self, grid: Tensor<4>) -> f64 {
        let y = self.c2.forward(self.act(self.c1.forward(grid)));
        let n = y.dims().iter().product::<usize>().max(1);
        let pos = crate::agent::to_vec(y.greater_elem(0.0).float().sum());
        f64::from(pos[0]) / n as f64
    }
}

/// A linear layer: orthogonal with `gain` and a zero bias, or burn's default (`zero`: all zeros).
fn linear(i: usize, o: usize, cfg: &NetConfig, gain: f64, zero: bool, rng: &mut ChaCha8Rng, device: &Device) -> Linear {
    let c = LinearConfig::new(i, o);
    if cfg.orthogonal_init {
        let mut l = c.init(device);
        // Weights [in, out] (burn's row layout).
        l.weight = param(orthogonal(i, o, gain, rng), [i, o], device);
        l.bias = zero_bias(o, device);
        l
    } else if zero {
        c.with_initializer(Initializer::Zeros).init(device)
    } else {
        c.init(device)
    }
}

fn mlp(widths: &[usize], cfg: &NetConfig, rng: &mut ChaCha8Rng, device: &Device) -> Vec<Linear> {
    widths.windows(2).map(|w| linear(w[0], w[1], cfg, TANH_GAIN, false, rng, device)).collect()
}

/// The layer norms of the hidden layers of `widths` (none without `nets.layer_norm`).
fn norms(widths: &[usize], cfg: &NetConfig, device: &Device) -> Vec<LayerNorm> {
    if !cfg.layer_norm {
        return Vec::new();
    }
    widths[1..].iter().map(|&w| LayerNormConfig::new(w).init(device)).collect()
}

/// tanh(LN(l(x))) through the layers (without the norm when there is none).
fn hidden_forward(layers: &[Linear], norms: &[LayerNorm], mut x: Tensor<2>) -> Tensor<2> {
    for (k, l) in layers.iter().enumerate() {
        let y = l.forward(x);
        x = tanh(match norms.get(k) {
            Some(n) => n.forward(y),
            None => y,
        });
    }
    x
}

/// Where the cells of a tiled head are: lanes x cells per lane rows of the grid, lane-major.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tiling {
    pub lanes: usize,
    pub cells_per_lane: usize,
    pub per_cell: usize,
}

impl Tiling {
    /// Per row of the grid: a one-hot of the lane and the index i / (cells per lane - 1).
    fn positions(&self, batch: usize, device: &Device) -> Tensor<2> {
        let (lanes, cpl) = (self.lanes, self.cells_per_lane);
        let width = lanes + 1;
        let mut v = vec![0.0f32; batch * lanes * cpl * width];
        for b in 0..batch {
            for l in 0..lanes {
                for i in 0..cpl {
                    let row = (b * lanes + l) * cpl + i;
                    v[row * width + l] = 1.0;
                    v[row * width + lanes] = if cpl > 1 { i as f32 / (cpl - 1) as f32 } else { 0.0 };
                }
            }
        }
        Tensor::from_data(TensorData::new(v, vec![batch * lanes * cpl, width]), device)
    }
}

/// The Gaussian policy.
#[derive(Module, Debug)]
pub struct Actor {
    pub(crate) trunk: ConvTrunk,
    hidden: Vec<Linear>,
    hidden_norms: Vec<LayerNorm>,
    /// The means: from the last hidden layer (dense) or from the tiled head's last layer.
    mean: Linear,
    /// The tiled head's hidden layers (empty for a dense head).
    cell_layers: Vec<Linear>,
    cell_norms: Vec<LayerNorm>,
    pub(crate) log_std: Param<Tensor<1>>,
    #[module(skip)]
    tiling: Option<Tiling>,
}

impl Actor {
    /// A new actor with a dense head of `outputs` means; `rng` draws the orthogonal weights
    /// (burn's generator the others).
    pub fn new(cfg: &NetConfig, input: InputShape, outputs: usize, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        let flat = cfg.conv_channels * input.rows * input.cols + input.extras;
        let widths = cfg.actor_widths(flat, false);
        Self {
            trunk: ConvTrunk::new(cfg, rng, device),
            hidden: mlp(&widths, cfg, rng, device),
            hidden_norms: norms(&widths, cfg, device),
            mean: linear(cfg.actor_hidden[2], outputs, cfg, 0.01, true, rng, device),
            cell_layers: Vec::new(),
            cell_norms: Vec::new(),
            log_std: Param::from_tensor(Tensor::full([outputs], cfg.init_log_std, device)),
            tiling: None,
        }
    }

    /// A new actor over the global grid with the tiled head of `cfg` (or the dense one when
    /// `cfg.actor_head` is dense): each cell's `per_cell` means from its conv features (channels x
    /// D), the last hidden layer as context and its position.
    pub fn global(cfg: &NetConfig, input: InputShape, tiling: Tiling, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        if cfg.actor_head == ActorHead::Dense {
            return Self::new(cfg, input, tiling.lanes * tiling.cells_per_lane * tiling.per_cell, rng, device);
        }
        let flat = cfg.conv_channels * input.rows * input.cols + input.extras;
        let widths = cfg.actor_widths(flat, true);
        let cell_in = cfg.conv_channels * input.cols + cfg.tiled_context + tiling.lanes + 1;
        let cell_widths = [cell_in, cfg.tiled_hidden[0], cfg.tiled_hidden[1]];
        Self {
            trunk: ConvTrunk::new(cfg, rng, device),
            hidden: mlp(&widths, cfg, rng, device),
            hidden_norms: norms(&widths, cfg, device),
            cell_layers: mlp(&cell_widths, cfg, rng, device),
            cell_norms: norms(&cell_widths, cfg, device),
            mean: linear(cfg.tiled_hidden[1], tiling.per_cell, cfg, 0.01, true, rng, device),
            log_std: Param::from_tensor(Tensor::full([tiling.per_cell], cfg.init_log_std, device)),
            tiling: Some(tiling),
        }
    }

    /// Whether the head is shared by the cells (its log-std then has one entry per component).
    pub fn is_tiled(&self) -> bool {
        self.tiling.is_some()
    }

    /// The means [B, O].
    pub fn forward(&self, grid: Tensor<4>, extras: Tensor<2>) -> Tensor<2> {
        let y = self.trunk.features(grid);
        let [b, c, h, w] = y.dims();
        let x = hidden_forward(&self.hidden, &self.hidden_norms, ConvTrunk::flatten(y.clone(), extras));
        let Some(tiling) = self.tiling else { return self.mean.forward(x) };
        // Per cell: its own features [B H, C W], the context repeated, its position.
        let [_, k] = x.dims();
        let own = y.swap_dims(1, 2).reshape([b * h, c * w]);
        let context = x.unsqueeze_dim::<3>(1).repeat_dim(1, h).reshape([b * h, k]);
        let device = own.device();
        let z = Tensor::cat(vec![own, context, tiling.positions(b, &device)], 1);
        let z = hidden_forward(&self.cell_layers, &self.cell_norms, z);
        self.mean.forward(z).reshape([b, h * tiling.per_cell])
    }

    /// The log standard deviations [O] (of one cell for a tiled head).
    pub fn log_std(&self) -> Tensor<1> {
        self.log_std.val()
    }
}

/// The state-value net.
#[derive(Module, Debug)]
pub struct Critic {
    trunk: ConvTrunk,
    hidden: Vec<Linear>,
    norms: Vec<LayerNorm>,
    value: Linear,
}

impl Critic {
    /// A new critic; `rng` draws the orthogonal weights (burn's generator the others).
    pub fn new(cfg: &NetConfig, input: InputShape, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        let flat = cfg.conv_channels * input.rows * input.cols + input.extras;
        let widths = [flat, cfg.critic_hidden[0], cfg.critic_hidden[1], cfg.critic_hidden[2]];
        Self {
            trunk: ConvTrunk::new(cfg, rng, device),
            hidden: mlp(&widths, cfg, rng, device),
            norms: norms(&widths, cfg, device),
            value: linear(cfg.critic_hidden[2], 1, cfg, 1.0, true, rng, device),
        }
    }

    /// The values [B].
    pub fn forward(&self, grid: Tensor<4>, extras: Tensor<2>) -> Tensor<1> {
        let x = hidden_forward(&self.hidden, &self.norms, self.trunk.forward(grid, extras));
        let [b, _] = x.dims();
        self.value.forward(x).reshape([b])
    }
}
