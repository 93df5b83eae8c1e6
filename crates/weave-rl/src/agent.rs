//! The agent: actor and critic over the observation layout of `weave_control::upper`, for the
//! global or the local scope.
//!
//! Observation (flat, per env step): `obs[(f * N + n) * D + h]` for feature f < 3, cell
//! n = lane * cells_per_lane + i, past step h < D, then the penetration rate. Bi-Level-G reads it
//! as one grid [3, N, D] with the penetration as its extra input. Bi-Level-L cuts, for every
//! cell, the window of cells i - w ..= i + w on every lane (rows lane-major, zeros beyond the
//! zone), a grid [3, lanes (2w + 1), D], with the penetration, a one-hot of the own lane and the
//! own position i / (cells_per_lane - 1) as extras; its N outputs of 5 form the action. The
//! critic always reads the global grid (it only serves training), with the fraction of the
//! episode still to go as a second extra input when `ppo.critic_time_input` is on.

use burn::prelude::*;
use rand_chacha::ChaCha8Rng;

use crate::config::{NetConfig, Scope};
use crate::nets::{Actor, Critic, InputShape, Tiling, CHANNELS};

/// Where the numbers of an observation are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ObsLayout {
    pub lanes: usize,
    pub cells_per_lane: usize,
    /// Past upper-level steps D.
    pub depth: usize,
    /// Action components per cell (5 MPC weights; 3 HLC parameters for HLC-G).
    #[serde(default = "mpc_per_cell")]
    pub per_cell: usize,
}

fn mpc_per_cell() -> usize {
    weave_control::upper::WEIGHTS_PER_CELL
}

impl ObsLayout {
    pub fn cells(&self) -> usize {
        self.lanes * self.cells_per_lane
    }

    pub fn obs_len(&self) -> usize {
        CHANNELS * self.cells() * self.depth + 1
    }

    pub fn action_len(&self) -> usize {
        self.cells() * self.per_cell
    }

    fn global_shape(&self) -> InputShape {
        InputShape { rows: self.cells(), cols: self.depth, extras: 1 }
    }

    fn critic_shape(&self, time_input: bool) -> InputShape {
        InputShape { extras: 1 + usize::from(time_input), ..self.global_shape() }
    }

    fn local_shape(&self, w: usize) -> InputShape {
        InputShape { rows: self.lanes * (2 * w + 1), cols: self.depth, extras: 2 + self.lanes }
    }

    /// Global grids [B, 3, N, D] and extras [B, 1] of `obs`, flat.
    fn global(&self, obs: &[&[f32]]) -> (Vec<f32>, Vec<f32>) {
        let g = self.obs_len() - 1;
        let mut grid = Vec::with_capacity(obs.len() * g);
        let mut extras = Vec::with_capacity(obs.len());
        for o in obs {
            grid.extend_from_slice(&o[..g]);
            extras.push(o[g]);
        }
        (grid, extras)
    }

    /// Local windows of every cell of every observation: grids [B N, 3, lanes (2w+1), D] and
    /// extras [B N, 2 + lanes], flat (module docs).
    fn local(&self, obs: &[&[f32]], w: usize) -> (Vec<f32>, Vec<f32>) {
        let (n, d, cpl, lanes) = (self.cells(), self.depth, self.cells_per_lane, self.lanes);
        let span = 2 * w + 1;
        let rows = lanes * span;
        let mut grid = vec![0.0f32; obs.len() * n * CHANNELS * rows * d];
        let mut extras = vec![0.0f32; obs.len() * n * (2 + lanes)];
        let mut k = 0;
        for o in obs {
            for lane in 0..lanes {
                for i in 0..cpl {
                    let base = k * CHANNELS * rows * d;
                    for f in 0..CHANNELS {
                        for l2 in 0..lanes {
                            for j in 0..span {
                                let Some(i2) = (i + j).checked_sub(w).filter(|&i2| i2 < cpl) else { continue };
                                let src = (f * n + l2 * cpl + i2) * d;
                                let dst = base + (f * rows + l2 * span + j) * d;
                                grid[dst..dst + d].copy_from_slice(&o[src..src + d]);
                            }
                        }
                    }
                    let e = &mut extras[k * (2 + lanes)..(k + 1) * (2 + lanes)];
                    e[0] = o[CHANNELS * n * d];
                    e[1 + lane] = 1.0;
                    e[1 + lanes] = if cpl > 1 { i as f32 / (cpl - 1) as f32 } else { 0.0 };
                    k += 1;
                }
            }
        }
        (grid, extras)
    }
}

fn t4(v: Vec<f32>, s: [usize; 4], device: &Device) -> Tensor<4> {
    Tensor::from_data(TensorData::new(v, s.to_vec()), device)
}

fn t2(v: Vec<f32>, s: [usize; 2], device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(v, s.to_vec()), device)
}

/// Actor and critic of one scope.
#[derive(Clone, Debug)]
pub struct Agent {
    pub scope: Scope,
    pub layout: ObsLayout,
    pub actor: Actor,
    pub critic: Critic,
    /// Whether the critic reads the fraction of the episode still to go.
    pub critic_time: bool,
}

/// Burn's random generator is one per process: seeding it and drawing the initial weights must not
/// interleave with another thread's draws (a second training, or a test, beside this one), so
/// both happen under this lock.
static INIT: std::sync::Mutex<()> = std::sync::Mutex::new(());

impl Agent {
    /// A new agent with weights drawn on `device` from burn's generator seeded with `seed`: the
    /// same seed, the same initial weights, whatever other threads do.
    ///
    /// Burn draws a parameter's initial values lazily, at its first use. All of them are drawn
    /// here, under the lock, in the order of a first training episode (the log-std, the actor's
    /// forward pass, then the critic's), which is the order in which trainings drew them before
    /// the lock existed: a seed keeps the policy it gave then (models/hlc-g was trained so).
    pub fn seeded(
        seed: u64,
        scope: Scope,
        layout: ObsLayout,
        nets: &NetConfig,
        critic_time: bool,
        device: &Device,
    ) -> Self {
        let _guard = INIT.lock().unwrap_or_else(|e| e.into_inner());
        device.seed(seed);
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
        let agent = Self::draw(scope, layout, nets, critic_time, &mut rng, device);
        let zeros = vec![0.0f32; layout.obs_len()];
        let _ = agent.log_std(&agent.actor);
        let _ = agent.means(&agent.actor, &[&zeros], device);
        let _ = agent.values(&agent.critic, &[&zeros], &[1.0], device);
        agent
    }

    /// A new agent with weights drawn on `device` from burn's generator as it stands, for weights
    /// that are loaded over it (so no orthogonal draw, whatever `nets` says).
    pub fn new(scope: Scope, layout: ObsLayout, nets: &NetConfig, critic_time: bool, device: &Device) -> Self {
        let _guard = INIT.lock().unwrap_or_else(|e| e.into_inner());
        let nets = NetConfig { orthogonal_init: false, ..nets.clone() };
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        Self::draw(scope, layout, &nets, critic_time, &mut rng, device)
    }

    fn draw(
        scope: Scope,
        layout: ObsLayout,
        nets: &NetConfig,
        critic_time: bool,
        rng: &mut ChaCha8Rng,
        device: &Device,
    ) -> Self {
        let actor = match scope {
            Scope::Global => {
                let tiling =
                    Tiling { lanes: layout.lanes, cells_per_lane: layout.cells_per_lane, per_cell: layout.per_cell };
                Actor::global(nets, layout.global_shape(), tiling, rng, device)
            }
            Scope::Local { window } => Actor::new(nets, layout.local_shape(window), layout.per_cell, rng, device),
        };
        let critic = Critic::new(nets, layout.critic_shape(critic_time), rng, device);
        Self { scope, layout, actor, critic, critic_time }
    }

    /// Action means [B, A] of `obs`, as a tensor on `device`.
    pub fn means(&self, actor: &Actor, obs: &[&[f32]], device: &Device) -> Tensor<2> {
        let b = obs.len();
        match self.scope {
            Scope::Global => {
                let s = self.layout.global_shape();
                let (g, e) = self.layout.global(obs);
                actor.forward(t4(g, [b, CHANNELS, s.rows, s.cols], device), t2(e, [b, s.extras], device))
            }
            Scope::Local { window } => {
                let s = self.layout.local_shape(window);
                let n = self.layout.cells();
                let (g, e) = self.layout.local(obs, window);
                let m =
                    actor.forward(t4(g, [b * n, CHANNELS, s.rows, s.cols], device), t2(e, [b * n, s.extras], device));
                m.reshape([b, n * self.layout.per_cell])
            }
        }
    }

    /// Log standard deviations per action component [A].
    pub fn log_std(&self, actor: &Actor) -> Tensor<1> {
        match self.scope {
            Scope::Global if !actor.is_tiled() => actor.log_std(),
            _ => actor.log_std().repeat_dim(0, self.layout.cells()),
        }
    }

    /// State values [B] of `obs`, whose fractions of the episode still to go are `to_go` (read
    /// only when the critic has the time input).
    pub fn values(&self, critic: &Critic, obs: &[&[f32]], to_go: &[f32], device: &Device) -> Tensor<1> {
        let b = obs.len();
        let s = self.layout.critic_shape(self.critic_time);
        let (g, mut e) = self.layout.global(obs);
        if self.critic_time {
            e = e.iter().zip(to_go).flat_map(|(&p, &t)| [p, t]).collect();
        }
        critic.forward(t4(g, [b, CHANNELS, s.rows, s.cols], device), t2(e, [b, s.extras], device))
    }

    /// Share of the actor's second-conv units that are positive over `obs` (a diagnostic of
    /// dying units; for Bi-Level-L over the local windows).
    pub fn active_share(&self, obs: &[&[f32]], device: &Device) -> f64 {
        let b = obs.len();
        let (grid, rows, n) = match self.scope {
            Scope::Global => (self.layout.global(obs).0, self.layout.cells(), b),
            Scope::Local { window } => {
                (self.layout.local(obs, window).0, self.layout.local_shape(window).rows, b * self.layout.cells())
            }
        };
        self.actor.trunk.active_share(t4(grid, [n, CHANNELS, rows, self.layout.depth], device))
    }
}

/// The numbers of a tensor.
pub fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_into_vec::<f32>().expect("f32 tensor")
}
