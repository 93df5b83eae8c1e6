//! The agent: actor and critic over the observation layout of `weave_control::upper`, for the
//! global or the local scope.
//!
//! The observation layout is [`crate::layout`]'s.

use burn::prelude::*;
use rand_chacha::ChaCha8Rng;

use crate::config::{NetConfig, Scope};
pub use crate::layout::ObsLayout;
use crate::layout::CHANNELS;
use crate::nets::{Actor, Critic, Tiling};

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
    /// the lock existed: a seed keeps the policy it gave then (crates/weave-experiments/models/hlc-g was trained so).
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
        let actor = Self::draw_actor(scope, layout, nets, rng, device);
        let critic = Critic::new(nets, layout.critic_shape(critic_time), rng, device);
        Self { scope, layout, actor, critic, critic_time }
    }

    fn draw_actor(scope: Scope, layout: ObsLayout, nets: &NetConfig, rng: &mut ChaCha8Rng, device: &Device) -> Actor {
        match scope {
            Scope::Global => {
                let tiling =
                    Tiling { lanes: layout.lanes, cells_per_lane: layout.cells_per_lane, per_cell: layout.per_cell };
                Actor::global(nets, layout.global_shape(), tiling, rng, device)
            }
            Scope::Local { window } => Actor::new(nets, layout.local_shape(window), layout.per_cell, rng, device),
        }
    }

    /// A net of the actor's shape with weights drawn from `seed` (the action-dependent
    /// baseline's, [`crate::action_baseline`]): drawn on its own, after the agent's nets, so that
    /// the actor and critic of a training seed are the same with or without it.
    pub fn seeded_actor_shape(&self, seed: u64, nets: &NetConfig, device: &Device) -> Actor {
        let _guard = INIT.lock().unwrap_or_else(|e| e.into_inner());
        device.seed(seed);
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
        let net = Self::draw_actor(self.scope, self.layout, nets, &mut rng, device);
        let zeros = vec![0.0f32; self.layout.obs_len()];
        let _ = net.log_std();
        let _ = self.means(&net, &[&zeros], device);
        net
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
