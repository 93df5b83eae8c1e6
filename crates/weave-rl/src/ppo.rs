//! PPO: Gaussian action sampling, the rollout of an episode, and the update.
//!
//! Update, over `update_epochs` passes of shuffled minibatches of the rollout (advantages
//! normalised per minibatch):
//!
//!   rho = exp(log pi(a | s) - log pi_old(a | s))
//!   L_actor  = -mean(min(rho A, clip(rho, 1 - kappa, 1 + kappa) A)) - c_H H
//!   L_critic = mean(|V(s) - R|)     (absolute error)
//!
//! with H the entropy of the Gaussian, sum_j (log sigma_j + (1 + ln 2 pi) / 2). Actor and critic
//! have their own Adam optimiser (learning rates 3e-4) with gradient-norm clipping.

use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use rand::seq::SliceRandom;
use rand::Rng;
use rand_distr::StandardNormal;

use crate::agent::{to_vec, Agent};
use crate::config::PpoConfig;

const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// One episode's transitions.
#[derive(Clone, Debug, Default)]
pub struct Rollout {
    pub obs: Vec<Vec<f32>>,
    pub actions: Vec<Vec<f32>>,
    pub log_probs: Vec<f64>,
    pub rewards: Vec<f64>,
    pub dones: Vec<bool>,
    /// Reward terms (speed, flow, miss) per step.
    pub terms: Vec<[f64; 3]>,
}

/// A sample of N(mean, exp(log_std)^2) and its log density.
pub fn sample(mean: &[f32], log_std: &[f32], rng: &mut impl Rng) -> (Vec<f32>, f64) {
    let mut a = Vec::with_capacity(mean.len());
    let mut logp = 0.0;
    for (&m, &ls) in mean.iter().zip(log_std) {
        let z: f64 = rng.sample(StandardNormal);
        a.push((f64::from(m) + f64::from(ls).exp() * z) as f32);
        logp += -0.5 * z * z - f64::from(ls) - 0.5 * LN_2PI;
    }
    (a, logp)
}

/// Log density of `action` under N(mean, exp(log_std)^2).
pub fn log_prob(mean: &[f32], log_std: &[f32], action: &[f32]) -> f64 {
    mean.iter()
        .zip(log_std)
        .zip(action)
        .map(|((&m, &ls), &a)| {
            let z = (f64::from(a) - f64::from(m)) / f64::from(ls).exp();
            -0.5 * z * z - f64::from(ls) - 0.5 * LN_2PI
        })
        .sum()
}

/// Means of one update.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UpdateStats {
    pub actor_loss: f64,
    pub critic_loss: f64,
    pub entropy: f64,
    /// Mean of log pi_old - log pi over the minibatches (an estimate of the KL divergence).
    pub approx_kl: f64,
    /// Share of samples whose ratio was clipped.
    pub clip_fraction: f64,
}

fn t1(v: Vec<f32>, device: &Device) -> Tensor<1> {
    let n = v.len();
    Tensor::from_data(TensorData::new(v, vec![n]), device)
}

/// Critic values of every observation of `obs` (in chunks of 256), without gradients.
pub fn values(agent: &Agent, obs: &[Vec<f32>], device: &Device) -> Vec<f64> {
    let critic = agent.critic.clone();
    obs.chunks(256)
        .flat_map(|c| {
            let refs: Vec<&[f32]> = c.iter().map(|o| o.as_slice()).collect();
            to_vec(agent.values(&critic, &refs, device)).into_iter().map(f64::from)
        })
        .collect()
}

/// The PPO update of `agent` (on the autodiff `device`) from `rollout` with advantages `adv`
/// and returns `ret`; `rng` orders the minibatches.
#[allow(clippy::too_many_arguments)]
pub fn update(
    agent: &mut Agent,
    optim_actor: &mut ModuleOptimizer,
    optim_critic: &mut ModuleOptimizer,
    rollout: &Rollout,
    adv: &[f64],
    ret: &[f64],
    cfg: &PpoConfig,
    rng: &mut impl Rng,
    device: &Device,
) -> UpdateStats {
    let n = rollout.obs.len();
    let a_len = rollout.actions.first().map_or(0, Vec::len);
    let mut idx: Vec<usize> = (0..n).collect();
    let mut sums = UpdateStats::default();
    let mut batches = 0usize;
    for _ in 0..cfg.update_epochs {
        idx.shuffle(rng);
        for mb in idx.chunks(cfg.minibatch) {
            let m = mb.len();
            let obs: Vec<&[f32]> = mb.iter().map(|&i| rollout.obs[i].as_slice()).collect();
            let actions: Vec<f32> = mb.iter().flat_map(|&i| rollout.actions[i].iter().copied()).collect();
            let old: Vec<f32> = mb.iter().map(|&i| rollout.log_probs[i] as f32).collect();
            let a_mb: Vec<f64> = mb.iter().map(|&i| adv[i]).collect();
            let mean_a = a_mb.iter().sum::<f64>() / m as f64;
            let std_a = (a_mb.iter().map(|a| (a - mean_a).powi(2)).sum::<f64>() / m as f64).sqrt();
            let a_norm: Vec<f32> = a_mb.iter().map(|a| ((a - mean_a) / (std_a + 1e-8)) as f32).collect();
            let r_mb: Vec<f32> = mb.iter().map(|&i| ret[i] as f32).collect();

            // Actor.
            let mean = agent.means(&agent.actor, &obs, device);
            let log_std = agent.log_std(&agent.actor);
            let act = Tensor::<2>::from_data(TensorData::new(actions, vec![m, a_len]), device);
            let z = (act - mean) / log_std.clone().exp().unsqueeze_dim::<2>(0);
            let logp: Tensor<1> = (z.powi_scalar(2).mul_scalar(-0.5) - log_std.clone().unsqueeze_dim::<2>(0))
                .sum_dim(1)
                .reshape([m])
                .sub_scalar(0.5 * LN_2PI * a_len as f64);
            let old_t = t1(old, device);
            let log_ratio = logp - old_t;
            let ratio = log_ratio.clone().exp();
            let adv_t = t1(a_norm, device);
            let surr =
                (ratio.clone() * adv_t.clone()).min_pair(ratio.clone().clamp(1.0 - cfg.clip, 1.0 + cfg.clip) * adv_t);
            let entropy = log_std.sum().add_scalar(0.5 * (1.0 + LN_2PI) * a_len as f64);
            let loss_a = surr.mean().neg() - entropy.clone().mul_scalar(cfg.entropy_coef);
            let lr_stats = to_vec(log_ratio);
            let ratios = to_vec(ratio);
            sums.actor_loss += f64::from(to_vec(loss_a.clone())[0]);
            sums.entropy += f64::from(to_vec(entropy)[0]);
            sums.approx_kl -= lr_stats.iter().map(|&x| f64::from(x)).sum::<f64>() / m as f64;
            sums.clip_fraction +=
                ratios.iter().filter(|&&r| (f64::from(r) - 1.0).abs() > cfg.clip).count() as f64 / m as f64;
            let grads = GradientsParams::from_grads(loss_a.backward(), &agent.actor);
            agent.actor = optim_actor.step(cfg.actor_lr, agent.actor.clone(), grads);

            // Critic.
            let v = agent.values(&agent.critic, &obs, device);
            let loss_c = (v - t1(r_mb, device)).abs().mean();
            sums.critic_loss += f64::from(to_vec(loss_c.clone())[0]);
            let grads = GradientsParams::from_grads(loss_c.backward(), &agent.critic);
            agent.critic = optim_critic.step(cfg.critic_lr, agent.critic.clone(), grads);
            batches += 1;
        }
    }
    let k = batches.max(1) as f64;
    UpdateStats {
        actor_loss: sums.actor_loss / k,
        critic_loss: sums.critic_loss / k,
        entropy: sums.entropy / k,
        approx_kl: sums.approx_kl / k,
        clip_fraction: sums.clip_fraction / k,
    }
}
