//! The nets' architecture settings (burn-free: a policy card holds them and the inference path
//! builds its actor from them).

use serde::{Deserialize, Serialize};

/// Activation of the two conv layers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// max(0, x): the paper's; a unit whose input stays negative has no gradient and dies.
    Relu,
    /// max(0.01 x, x) (the default): never a zero gradient, so no unit dies.
    #[default]
    LeakyRelu,
}

/// How Bi-Level-G's actor turns its hidden state into the 300 means.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActorHead {
    /// One linear layer from the last hidden layer to every cell's components (the paper's):
    /// 300 outputs with weights of their own. On the synthetic env it drifts away from action 0
    /// instead of learning: each output gets one scalar reward's signal against 299 others' noise.
    Dense,
    /// One small net shared by the cells (the default): each cell's components from its own conv
    /// features, the global hidden state as context and its position (lane, index), with the
    /// log-std shared by the cells: the gradient of every sample pools all 60 cells.
    #[default]
    Tiled,
}

/// Network sizes (the paper's: two conv layers, actor 128-512-384, critic 64-128-64).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NetConfig {
    /// Channels of each of the two 3 x 3 conv layers over the cell x time grid (16).
    pub conv_channels: usize,
    /// Hidden widths of the actor (128, 512, 384).
    pub actor_hidden: [usize; 3],
    /// Hidden widths of the critic (64, 128, 64).
    pub critic_hidden: [usize; 3],
    /// Initial log standard deviation of the Gaussian policy (-1: std 0.37, a weight spread of
    /// about 10^0.37 = 2.3 around the mean).
    pub init_log_std: f64,
    /// Activation of the conv layers (`leaky_relu`; the paper's `relu`).
    pub conv_activation: Activation,
    /// Orthogonal initial weights with gains fitted to each layer (sqrt 2 before the conv
    /// activations, 5/3 before tanh, 0.01 for the actor's means, 1 for the value) and zero biases
    /// (true); false: burn's default initialisation with zero output layers (the paper's runs).
    pub orthogonal_init: bool,
    /// Bi-Level-G's action head (`tiled`: shared by the cells; `dense`, the paper's). Bi-Level-L
    /// is tiled by construction.
    pub actor_head: ActorHead,
    /// Hidden widths of the tiled head (64, 64).
    pub tiled_hidden: [usize; 2],
    /// Width of the global hidden layers' last layer under the tiled head: the context that each
    /// cell's head reads beside its own conv features (16 channels x 5 steps) and its position
    /// (8; the dense head keeps `actor_hidden[2]`). A context of the paper's 384 outnumbers a
    /// cell's own 80 features almost five to one, and the head then learns the cell's own state
    /// slowly: on the synthetic env (200 episodes) 8 closed 0.900 / 0.882 / 0.897 of the gap on
    /// training seeds 1-3 against 384's 0.872 / 0.852 / 0.871, the neighbour term appearing
    /// (docs/notes/2026-12-24-trainer-noise-and-context.md).
    pub tiled_context: usize,
    /// Normalise every hidden layer's pre-activations over the layer (LayerNorm) before its tanh
    /// (true). The first hidden layer reads 4,800 conv features: Adam moves each of its weights
    /// by about the learning rate per step, so the pre-activations grow by hundreds of steps'
    /// worth at once and the tanh saturates (the critic's output then no longer depends on its
    /// input); the norm keeps them at unit scale. False: plain tanh layers (the paper's).
    pub layer_norm: bool,
}

impl Default for NetConfig {
    fn default() -> Self {
        Self {
            conv_channels: 16,
            actor_hidden: [128, 512, 384],
            critic_hidden: [64, 128, 64],
            init_log_std: -1.0,
            conv_activation: Activation::LeakyRelu,
            orthogonal_init: true,
            actor_head: ActorHead::Tiled,
            tiled_hidden: [64, 64],
            tiled_context: 8,
            layer_norm: true,
        }
    }
}

impl NetConfig {
    /// The widths of the actor's input and its three global hidden layers for `flat` inputs: the
    /// last is the tiled head's context (`tiled_context`) when `tiled`, else `actor_hidden[2]`.
    pub fn actor_widths(&self, flat: usize, tiled: bool) -> [usize; 4] {
        let last = if tiled { self.tiled_context } else { self.actor_hidden[2] };
        [flat, self.actor_hidden[0], self.actor_hidden[1], last]
    }

    /// The nets of the policies trained before the trainer's remedies (ReLU conv layers, burn's
    /// default initialisation): what a policy card without a version holds.
    pub fn legacy() -> Self {
        Self {
            conv_activation: Activation::Relu,
            orthogonal_init: false,
            actor_head: ActorHead::Dense,
            layer_norm: false,
            ..Self::default()
        }
    }
}
