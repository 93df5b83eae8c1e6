//! The actor's mean action without burn: the same net as [`crate::nets::Actor`] (conv trunk,
//! tanh hidden layers with their layer norms, the dense or the tiled head), its weights read
//! from the policy's burnpack file by module path (`trunk.c1.weight`, `hidden.0.bias`,
//! `hidden_norms.0.gamma`, `cell_layers.1.weight`, `mean.weight`, ...). Evaluation only needs
//! this forward pass, so a build without the `training` feature (the Python package, `weave
//! simulate`) compiles no burn; with it, the test `the_inference_actor_agrees_with_burn` holds
//! the two within 1e-5 on the shipped policies and on freshly drawn actors of every head.

mod layers;

use weave_pack::{Pack, PackError};

use crate::config::{Activation, ActorHead, NetConfig, Scope};
use crate::layout::{InputShape, ObsLayout, CHANNELS};
use layers::{activate, hidden, Conv3, Dense, Norm};

/// The tiled head of Bi-Level-G: one small net shared by the cells.
struct TiledHead {
    layers: Vec<Dense>,
    norms: Vec<Norm>,
}

/// A policy's actor, forward only.
pub struct PolicyNet {
    scope: Scope,
    layout: ObsLayout,
    input: InputShape,
    activation: Activation,
    c1: Conv3,
    c2: Conv3,
    hidden: Vec<Dense>,
    hidden_norms: Vec<Norm>,
    tiled: Option<TiledHead>,
    mean: Dense,
}

fn mlp(pack: &Pack, prefix: &str, widths: &[usize]) -> Result<Vec<Dense>, PackError> {
    widths.windows(2).enumerate().map(|(k, w)| Dense::read(pack, &format!("{prefix}.{k}"), w[0], w[1])).collect()
}

fn norms(pack: &Pack, prefix: &str, widths: &[usize], on: bool) -> Result<Vec<Norm>, PackError> {
    if !on {
        return Ok(Vec::new());
    }
    widths[1..].iter().enumerate().map(|(k, &w)| Norm::read(pack, &format!("{prefix}.{k}"), w)).collect()
}

impl PolicyNet {
    /// The actor of `scope` over `layout` with the architecture of `nets`, its weights from
    /// `pack`; an error names the first tensor that is missing or has another shape.
    pub fn from_pack(pack: &Pack, scope: Scope, layout: ObsLayout, nets: &NetConfig) -> Result<Self, PackError> {
        let (input, tiled) = match scope {
            Scope::Global => (layout.global_shape(), nets.actor_head == ActorHead::Tiled),
            Scope::Local { window } => (layout.local_shape(window), false),
        };
        let ch = nets.conv_channels;
        let flat = ch * input.rows * input.cols + input.extras;
        let widths = nets.actor_widths(flat, tiled);
        let outputs = match scope {
            Scope::Global => layout.action_len(),
            Scope::Local { .. } => layout.per_cell,
        };
        let (tiled, mean) = if tiled {
            let cell_in = ch * input.cols + nets.tiled_context + layout.lanes + 1;
            let cw = [cell_in, nets.tiled_hidden[0], nets.tiled_hidden[1]];
            let head = TiledHead {
                layers: mlp(pack, "cell_layers", &cw)?,
                norms: norms(pack, "cell_norms", &cw, nets.layer_norm)?,
            };
            (Some(head), Dense::read(pack, "mean", nets.tiled_hidden[1], layout.per_cell)?)
        } else {
            (None, Dense::read(pack, "mean", nets.actor_hidden[2], outputs)?)
        };
        Ok(Self {
            scope,
            layout,
            input,
            activation: nets.conv_activation,
            c1: Conv3::read(pack, "trunk.c1", CHANNELS, ch)?,
            c2: Conv3::read(pack, "trunk.c2", ch, ch)?,
            hidden: mlp(pack, "hidden", &widths)?,
            hidden_norms: norms(pack, "hidden_norms", &widths, nets.layer_norm)?,
            tiled,
            mean,
        })
    }

    /// The conv features [channels, rows, cols] of one grid [3, rows, cols].
    fn features(&self, grid: &[f32]) -> Vec<f32> {
        let (h, w) = (self.input.rows, self.input.cols);
        let mut y = self.c1.forward(grid, h, w);
        activate(self.activation, &mut y);
        let mut y = self.c2.forward(&y, h, w);
        activate(self.activation, &mut y);
        y
    }

    /// The means of one grid and its extras: the dense head's outputs, or per row its cell's.
    fn forward(&self, grid: &[f32], extras: &[f32]) -> Vec<f32> {
        let y = self.features(grid);
        let mut flat = y.clone();
        flat.extend_from_slice(extras);
        let x = hidden(&self.hidden, &self.hidden_norms, flat);
        let Some(head) = &self.tiled else { return self.mean.forward(&x) };
        // Per cell (row): its own features (channel-major over the columns), the context, its
        // one-hot lane and position i / (cells per lane - 1).
        let (h, w) = (self.input.rows, self.input.cols);
        let (lanes, cpl) = (self.layout.lanes, self.layout.cells_per_lane);
        let mut out = Vec::with_capacity(h * self.mean.d_out());
        for row in 0..h {
            let mut z = Vec::with_capacity(y.len() / h + x.len() + lanes + 1);
            for c in 0..y.len() / (h * w) {
                z.extend_from_slice(&y[(c * h + row) * w..(c * h + row + 1) * w]);
            }
            z.extend_from_slice(&x);
            let (lane, i) = (row / cpl, row % cpl);
            z.extend((0..lanes).map(|l| if l == lane { 1.0 } else { 0.0 }));
            z.push(if cpl > 1 { i as f32 / (cpl - 1) as f32 } else { 0.0 });
            out.extend(self.mean.forward(&hidden(&head.layers, &head.norms, z)));
        }
        out
    }

    /// The mean actions of a batch of observations, [B, action_len] row-major.
    pub fn mean_actions(&self, obs: &[&[f32]]) -> Vec<f32> {
        let cells = self.input.rows * self.input.cols * CHANNELS;
        let (grids, extras) = match self.scope {
            Scope::Global => self.layout.global(obs),
            Scope::Local { window } => self.layout.local(obs, window),
        };
        grids
            .chunks_exact(cells)
            .zip(extras.chunks_exact(self.input.extras))
            .flat_map(|(g, e)| self.forward(g, e))
            .collect()
    }
}
