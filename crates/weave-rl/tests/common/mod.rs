//! A toy environment with the upper level's interface: every action component should be 0.5.
//! The observation carries a per-episode random pattern (so the nets see varying input); the
//! reward of a step is -mean((clip(a, -1, 1) - 0.5)^2).

#![allow(dead_code)]

use std::path::Path;

pub mod synthetic;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use weave_rl::{Environment, ObsLayout, RlError, Transition};

pub const TARGET: f32 = 0.5;

pub struct Toy {
    pub layout: ObsLayout,
    pub steps: usize,
    t: usize,
    rng: ChaCha8Rng,
    pen: f32,
    /// The episode's return so far (its validation score).
    ret: f64,
}

impl Toy {
    pub fn new(layout: ObsLayout, steps: usize) -> Self {
        Self { layout, steps, t: 0, rng: ChaCha8Rng::seed_from_u64(0), pen: 0.0, ret: 0.0 }
    }

    fn obs(&mut self) -> Vec<f32> {
        let n = self.layout.obs_len();
        let mut o: Vec<f32> = (0..n - 1).map(|_| self.rng.random_range(0.0..1.0)).collect();
        o.push(self.pen);
        o
    }
}

impl Environment for Toy {
    fn layout(&self) -> ObsLayout {
        self.layout
    }

    fn episode_steps(&self) -> usize {
        self.steps
    }

    fn reset(&mut self, seed: u64, penetration: f64) -> Result<Vec<f32>, RlError> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.t = 0;
        self.ret = 0.0;
        self.pen = penetration as f32;
        Ok(self.obs())
    }

    fn score(&self) -> Option<f64> {
        Some(self.ret)
    }

    fn step(&mut self, action: &[f32]) -> Result<Transition, RlError> {
        self.t += 1;
        let err: f32 = action.iter().map(|a| (a.clamp(-1.0, 1.0) - TARGET).powi(2)).sum::<f32>() / action.len() as f32;
        self.ret -= f64::from(err);
        Ok(Transition {
            observation: self.obs(),
            reward: -f64::from(err),
            terms: [-f64::from(err), 0.0, 0.0],
            done: self.t >= self.steps,
        })
    }
}

/// Small nets and a fast learning rate for toy runs.
pub fn toy_config(scope: weave_rl::Scope, episodes: usize, seed: u64) -> weave_rl::TrainConfig {
    let mut cfg = weave_rl::TrainConfig { scope, episodes, seed, ..Default::default() };
    cfg.nets.conv_channels = 4;
    cfg.nets.actor_hidden = [32, 32, 32];
    cfg.nets.critic_hidden = [32, 32, 32];
    cfg.ppo.actor_lr = 3e-3;
    cfg.ppo.critic_lr = 3e-3;
    cfg.ppo.minibatch = 32;
    cfg.ppo.minibatches = 0;
    // Each step's reward depends on its own action only (a contextual bandit): no discounting.
    cfg.ppo.gamma = 0.0;
    cfg.validation.every = 0;
    cfg
}

pub fn small_layout() -> ObsLayout {
    ObsLayout { lanes: 2, cells_per_lane: 3, depth: 2, per_cell: 5 }
}

/// The mean actions of the policy in `dir` on fixed probe observations: equal weights give
/// equal actions (the saved bytes also hold random parameter ids, so they are not compared).
pub fn probe_actions(dir: &Path) -> Vec<f32> {
    let p = weave_rl::PpoPolicy::load(dir).expect("policy loads");
    let n = small_layout().obs_len();
    let obs: Vec<Vec<f32>> =
        (0..4).map(|k| (0..n).map(|i| ((i * 7 + k * 13) as f32 * 0.173).fract()).collect()).collect();
    let refs: Vec<&[f32]> = obs.iter().map(|o| o.as_slice()).collect();
    p.mean_actions(&refs)
}
