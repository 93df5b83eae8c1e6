//! PPO: Gaussian action sampling, the rollout's transitions, and the update.
//!
//! Update, over `update_epochs` passes of shuffled minibatches of the rollout (advantages
//! normalised per minibatch), with per-dimension log densities l_j = log N(a_j; mu_j, sigma_j):
//!
//!   log rho_g = sum_{j in g} (l_j - l_j^old)     for each group g of action components
//!   L_actor   = -mean_{samples, g} min(rho_g A, clip(rho_g, 1 - kappa, 1 + kappa) A) - c_H H
//!   L_critic  = mean loss(v(s, tau) - (R - shift) / scale)
//!
//! The groups are the cells (`ratio = "per_cell"`, the default: one ratio per cell over its own
//! components, the factorised ratio of multi-agent PPO with a shared reward) or the whole action
//! (`ratio = "joint"`, the paper's: one ratio over all 300 components). H is the entropy per action
//! component, mean_j (log sigma_j + (1 + ln 2 pi) / 2). The critic's loss is Huber (default),
//! squared or absolute (the paper's); tau is the fraction of the episode still to go (the critic's
//! time input); v is the critic's output, the value V = shift + scale v
//! ([`crate::value_norm`]). Each net has its own Adam optimiser; the gradient of each step is
//! clipped to a global norm (all parameters of the net together) of `max_grad_norm`. The actor's epochs stop
//! early once an epoch's mean KL estimate of the whole action, the mean over samples of the sum
//! over the groups of (rho_g - 1) - log rho_g (the non-negative estimator), exceeds `target_kl`;
//! the critic trains through every epoch.

use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use rand::seq::SliceRandom;
use rand::Rng;
use rand_distr::StandardNormal;

use crate::action_baseline::{fit_step, group_advantages, ActionBaseline};
use crate::agent::{to_vec, Agent};
use crate::config::{CriticLoss, PpoConfig, RatioKind};
pub use crate::grad_norm::clip_global_norm;

const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// Transitions of one episode, or of several one after the other (an update's batch).
#[derive(Clone, Debug, Default)]
pub struct Rollout {
    pub obs: Vec<Vec<f32>>,
    /// Fraction of the episode still to go at each observation (the critic's time input).
    pub to_go: Vec<f32>,
    pub actions: Vec<Vec<f32>>,
    /// Per-dimension log densities of the actions under the policy that sampled them.
    pub log_probs: Vec<Vec<f32>>,
    /// The standard normal draws z of the actions (action = mean + exp(log_std) z), for the
    /// action-dependent baseline.
    pub noise: Vec<Vec<f32>>,
    /// Per-component shifts of the log-std the rollout drew with (`ppo.noise_bound_margin`'s
    /// taper near the bound, fixed data in the update); empty without the taper.
    pub log_std_offsets: Vec<Vec<f32>>,
    /// Rewards as the learner sees them (normalised when `normalise_rewards`).
    pub rewards: Vec<f64>,
    pub dones: Vec<bool>,
    /// Reward terms (speed, flow, miss) per step, unnormalised.
    pub terms: Vec<[f64; 3]>,
}

impl Rollout {
    /// Append the transitions of `other` (a batch of several episodes).
    pub fn append(&mut self, other: &Rollout) {
        self.obs.extend_from_slice(&other.obs);
        self.to_go.extend_from_slice(&other.to_go);
        self.actions.extend_from_slice(&other.actions);
        self.log_probs.extend_from_slice(&other.log_probs);
        self.noise.extend_from_slice(&other.noise);
        self.log_std_offsets.extend_from_slice(&other.log_std_offsets);
        self.rewards.extend_from_slice(&other.rewards);
        self.dones.extend_from_slice(&other.dones);
        self.terms.extend_from_slice(&other.terms);
    }
}

/// Standard normal draws, one per action component (the exploration noise z).
pub fn draw_noise(len: usize, rng: &mut impl Rng) -> Vec<f64> {
    (0..len).map(|_| rng.sample(StandardNormal)).collect()
}

/// The action mean + exp(log_std) z and its per-dimension log densities under
/// N(mean, exp(log_std)^2).
pub fn perturb(mean: &[f32], log_std: &[f32], z: &[f64]) -> (Vec<f32>, Vec<f32>) {
    perturb_conditional(mean, log_std, z, z, 1.0)
}

/// The action mean + exp(log_std) u of the autoregressive noise u (`ppo.noise_correlation`) and
/// its per-dimension log densities given the previous action: the innovation `eta` drawn this
/// step, of spread `s` = sqrt(1 - rho^2) (1 at an episode's first step, where u = eta, and for a
/// held draw, where [`perturb`] reads u as its own innovation), has density N(0, 1), so the
/// action's is that of N(mean + ..., (exp(log_std) s)^2) at it.
pub fn perturb_conditional(mean: &[f32], log_std: &[f32], u: &[f64], eta: &[f64], s: f64) -> (Vec<f32>, Vec<f32>) {
    let mut a = Vec::with_capacity(mean.len());
    let mut logp = Vec::with_capacity(mean.len());
    let ln_s = s.ln();
    for (((&m, &ls), &u), &e) in mean.iter().zip(log_std).zip(u).zip(eta) {
        a.push((f64::from(m) + f64::from(ls).exp() * u) as f32);
        logp.push((-0.5 * e * e - f64::from(ls) - ln_s - 0.5 * LN_2PI) as f32);
    }
    (a, logp)
}

/// Log density of `action` under N(mean, exp(log_std)^2), summed over the dimensions.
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

/// The per-component log densities of the actions of samples `mb` of `rollout` under `agent`'s
/// policy ([m, action components]), and its entropy per component: each sample's log-std is the
/// net's plus `log_std_shift` (`ppo.final_std_factor`'s schedule) plus the taper's offsets the
/// rollout drew with (`ppo.noise_bound_margin`). With the autoregressive noise (`correlation`
/// rho > 0, `ppo.noise_correlation`) a sample that follows a step of its episode has the density
/// of its action given the previous one, N(mu_t + rho (sigma_t / sigma_(t-1)) (a_(t-1) -
/// mu_(t-1)), sigma_t^2 (1 - rho^2)), with both means the current policy's (its gradient flows
/// through both); an episode's first step has N(mu_t, sigma_t^2). Under the policy that drew the
/// rollout they are the rollout's own `log_probs`, so that every ratio starts at 1. The entropy
/// is the marginal one, mean (log sigma + (1 + ln 2 pi) / 2).
pub fn log_densities(
    agent: &Agent,
    rollout: &Rollout,
    mb: &[usize],
    log_std_shift: f64,
    correlation: f64,
    device: &Device,
) -> (Tensor<2>, Tensor<1>) {
    let m = mb.len();
    let a_len = rollout.actions.first().map_or(0, Vec::len);
    let rows =
        |idx: &[usize], of: &[Vec<f32>]| -> Vec<f32> { idx.iter().flat_map(|&i| of[i].iter().copied()).collect() };
    let act = t2(rows(mb, &rollout.actions), [m, a_len], device);
    let log_std = agent.log_std(&agent.actor).add_scalar(log_std_shift);
    let offsets = if rollout.log_std_offsets.is_empty() { None } else { Some(&rollout.log_std_offsets) };
    let ls = match offsets {
        // [1, O], broadcast over the samples.
        None => log_std.clone().unsqueeze_dim::<2>(0),
        Some(off) => log_std.clone().unsqueeze_dim::<2>(0) + t2(rows(mb, off), [m, a_len], device),
    };
    let entropy = ls.clone().mean().add_scalar(0.5 * (1.0 + LN_2PI));
    // The previous step of each sample's episode, if any (episodes lie one after the other).
    let prev: Vec<Option<usize>> =
        mb.iter().map(|&i| (correlation > 0.0 && i > 0 && !rollout.dones[i - 1]).then(|| i - 1)).collect();
    if prev.iter().all(Option::is_none) {
        let obs: Vec<&[f32]> = mb.iter().map(|&i| rollout.obs[i].as_slice()).collect();
        let mean = agent.means(&agent.actor, &obs, device);
        let z = (act - mean) / ls.clone().exp();
        let logp = (z.powi_scalar(2).mul_scalar(-0.5) - ls).sub_scalar(0.5 * LN_2PI);
        return (logp, entropy);
    }
    // One forward pass over the samples and their previous steps (a first step stands in for
    // its own previous one, with a zero coefficient).
    let before: Vec<usize> = mb.iter().zip(&prev).map(|(&i, p)| p.unwrap_or(i)).collect();
    let obs: Vec<&[f32]> = mb.iter().chain(&before).map(|&i| rollout.obs[i].as_slice()).collect();
    let both = agent.means(&agent.actor, &obs, device);
    let mean = both.clone().narrow(0, 0, m);
    let mean_prev = both.narrow(0, m, m);
    let act_prev = t2(rows(&before, &rollout.actions), [m, a_len], device);
    let s = (1.0 - correlation * correlation).sqrt();
    let mut coef = Vec::with_capacity(m * a_len);
    let mut log_s = Vec::with_capacity(m * a_len);
    for (&i, p) in mb.iter().zip(&prev) {
        for j in 0..a_len {
            match p {
                Some(p) => {
                    let ratio = offsets.map_or(1.0, |off| f64::from(off[i][j] - off[*p][j]).exp());
                    coef.push((correlation * ratio) as f32);
                    log_s.push(s.ln() as f32);
                }
                None => {
                    coef.push(0.0);
                    log_s.push(0.0);
                }
            }
        }
    }
    let log_s = t2(log_s, [m, a_len], device);
    let cond = mean + t2(coef, [m, a_len], device) * (act_prev - mean_prev);
    let spread = ls.clone() + log_s;
    let z = (act - cond) / spread.clone().exp();
    let logp = (z.powi_scalar(2).mul_scalar(-0.5) - spread).sub_scalar(0.5 * LN_2PI);
    (logp, entropy)
}

/// Means of one update.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UpdateStats {
    pub actor_loss: f64,
    pub critic_loss: f64,
    /// Entropy per action component.
    pub entropy: f64,
    /// Mean over the samples of sum_g (rho_g - 1) - log rho_g: the KL estimate of the whole action.
    pub approx_kl: f64,
    /// Share of (sample, group) ratios outside the clip range.
    pub clip_fraction: f64,
    /// The actor's epochs (fewer than `update_epochs` when the KL stop ended them).
    pub epochs: usize,
    /// Mean global gradient norm of the actor and the critic before clipping.
    pub actor_grad_norm: f64,
    pub critic_grad_norm: f64,
    /// Share of the advantages' variance that the action-dependent baseline explained before
    /// the update (NaN without one).
    pub baseline_ev: f64,
}

fn t1(v: Vec<f32>, device: &Device) -> Tensor<1> {
    let n = v.len();
    Tensor::from_data(TensorData::new(v, vec![n]), device)
}

fn t2(v: Vec<f32>, s: [usize; 2], device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(v, s.to_vec()), device)
}

/// Critic values of every observation of `obs` (in chunks of 256), without gradients, mapped
/// by `norm` from the critic's output to values.
pub fn values(agent: &Agent, obs: &[Vec<f32>], to_go: &[f32], norm: ValueScale, device: &Device) -> Vec<f64> {
    let critic = agent.critic.clone();
    obs.chunks(256)
        .zip(to_go.chunks(256))
        .flat_map(|(c, t)| {
            let refs: Vec<&[f32]> = c.iter().map(|o| o.as_slice()).collect();
            to_vec(agent.values(&critic, &refs, t, device))
                .into_iter()
                .map(move |v| norm.shift + norm.scale * f64::from(v))
        })
        .collect()
}

/// The critic's loss of values `v` against targets `r`.
fn critic_loss(v: Tensor<1>, r: Tensor<1>, cfg: &PpoConfig) -> Tensor<1> {
    let d = v - r;
    match cfg.critic_loss {
        CriticLoss::Absolute => d.abs().mean(),
        CriticLoss::Squared => d.powi_scalar(2).mul_scalar(0.5).mean(),
        CriticLoss::Huber => {
            // 0.5 q^2 + delta (|d| - q) with q = min(|d|, delta): 0.5 d^2 inside, linear beyond.
            let a = d.abs();
            let q = a.clone().clamp_max(cfg.huber_delta);
            (q.clone().powi_scalar(2).mul_scalar(0.5) + (a - q).mul_scalar(cfg.huber_delta)).mean()
        }
    }
}

/// What an update works on besides the agent.
pub struct Batch<'a> {
    pub rollout: &'a Rollout,
    pub advantages: &'a [f64],
    pub returns: &'a [f64],
    /// The critic's scale: it learns (R - shift) / scale ([`crate::value_norm`]).
    pub value_norm: ValueScale,
    /// Added to the actor's log-std, as in the rollouts that drew the batch
    /// (`ppo.final_std_factor`).
    pub log_std_shift: f64,
}

/// The affine map between the critic's output and a value: V = shift + scale x output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValueScale {
    pub shift: f64,
    pub scale: f64,
}

impl ValueScale {
    /// The identity (the critic's output is the value).
    pub const IDENTITY: ValueScale = ValueScale { shift: 0.0, scale: 1.0 };
}

/// The PPO update of `agent` (on the autodiff `device`) from `batch`, with learning rates scaled
/// by `lr_factor`; `rng` orders the minibatches. With `baseline` (`ppo.action_baseline`) each
/// group's advantage is taken without the other groups' predicted share
/// ([`crate::action_baseline`]), and the baseline is fitted through every epoch as the critic.
#[allow(clippy::too_many_arguments)]
pub fn update(
    agent: &mut Agent,
    optim: (&mut ModuleOptimizer, &mut ModuleOptimizer),
    mut baseline: Option<ActionBaseline<'_>>,
    batch: &Batch<'_>,
    cfg: &PpoConfig,
    lr_factor: f64,
    rng: &mut impl Rng,
    device: &Device,
) -> UpdateStats {
    let (optim_actor, optim_critic) = optim;
    let rollout = batch.rollout;
    let n = rollout.obs.len();
    let a_len = rollout.actions.first().map_or(0, Vec::len);
    // Ratio groups: the cells' components, or the whole action.
    let (groups, per_group) = match cfg.ratio {
        RatioKind::PerCell => (agent.layout.cells(), agent.layout.per_cell),
        RatioKind::Joint => (1, a_len),
    };
    debug_assert_eq!(groups * per_group, a_len);
    // With the baseline, the advantage of every (sample, group): the sample's less the other
    // groups' predicted shares (h from before this update's fit); without, the sample's own.
    let adv_scale = if baseline.is_some() { crate::action_baseline::scale(batch.advantages) } else { 1.0 };
    let (group_adv, baseline_ev) = match &baseline {
        None => (Vec::new(), f64::NAN),
        Some(b) => group_advantages(
            agent,
            b.net,
            (&rollout.obs, &rollout.noise),
            (batch.advantages, adv_scale),
            (groups, per_group),
            device,
        ),
    };
    let mut idx: Vec<usize> = (0..n).collect();
    let mut sums = UpdateStats::default();
    let (mut batches, mut actor_batches) = (0usize, 0usize);
    // The KL stop ends the actor's epochs; the critic trains on for all of them (it has its own
    // targets, and a critic that stops with the actor after one epoch never fits).
    let mut actor_on = true;
    let size = if cfg.minibatches > 0 { n.div_ceil(cfg.minibatches) } else { cfg.minibatch };
    for _ in 0..cfg.update_epochs {
        idx.shuffle(rng);
        let (mut epoch_kl, mut epoch_batches) = (0.0, 0usize);
        for mb in idx.chunks(size.max(1)) {
            let m = mb.len();
            let obs: Vec<&[f32]> = mb.iter().map(|&i| rollout.obs[i].as_slice()).collect();
            let to_go: Vec<f32> = mb.iter().map(|&i| rollout.to_go[i]).collect();
            let old: Vec<f32> = mb.iter().flat_map(|&i| rollout.log_probs[i].iter().copied()).collect();
            // Normalised over the minibatch: over its (sample, group) advantages with the
            // baseline, over its samples without (then repeated per group; the same mean and
            // spread, and the sums of the trainings made before the baseline existed).
            let a_mb: Vec<f64> = match baseline {
                Some(_) => mb.iter().flat_map(|&i| group_adv[i * groups..(i + 1) * groups].iter().copied()).collect(),
                None => mb.iter().map(|&i| batch.advantages[i]).collect(),
            };
            let k = a_mb.len() as f64;
            let mean_a = a_mb.iter().sum::<f64>() / k;
            let std_a = (a_mb.iter().map(|a| (a - mean_a).powi(2)).sum::<f64>() / k).sqrt();
            let per_sample = if baseline.is_some() { 1 } else { groups };
            let a_norm: Vec<f32> = a_mb
                .iter()
                .flat_map(|a| std::iter::repeat_n(((a - mean_a) / (std_a + 1e-8)) as f32, per_sample))
                .collect();
            let vn = batch.value_norm;
            let r_mb: Vec<f32> = mb.iter().map(|&i| ((batch.returns[i] - vn.shift) / vn.scale) as f32).collect();

            // Critic.
            let v = agent.values(&agent.critic, &obs, &to_go, device);
            let loss_c = critic_loss(v, t1(r_mb, device), cfg);
            sums.critic_loss += f64::from(to_vec(loss_c.clone())[0]);
            let mut grads = GradientsParams::from_grads(loss_c.backward(), &agent.critic);
            sums.critic_grad_norm += clip_global_norm(&mut grads, &agent.critic, cfg.max_grad_norm);
            agent.critic = optim_critic.step(cfg.critic_lr * lr_factor, agent.critic.clone(), grads);
            if let Some(b) = baseline.as_mut() {
                let noise: Vec<f32> = mb.iter().flat_map(|&i| rollout.noise[i].iter().copied()).collect();
                let target: Vec<f32> = mb.iter().map(|&i| (batch.advantages[i] / adv_scale) as f32).collect();
                let lr = cfg.critic_lr * lr_factor;
                fit_step(agent, b, &obs, noise, target, lr, cfg.max_grad_norm, device);
            }
            batches += 1;
            if !actor_on {
                continue;
            }

            // Actor.
            let (logp, entropy) = log_densities(agent, rollout, mb, batch.log_std_shift, cfg.noise_correlation, device);
            let log_ratio: Tensor<2> =
                (logp - t2(old, [m, a_len], device)).reshape([m, groups, per_group]).sum_dim(2).reshape([m, groups]);
            let ratio = log_ratio.clone().exp();
            let adv_t = t2(a_norm, [m, groups], device);
            let surr =
                (ratio.clone() * adv_t.clone()).min_pair(ratio.clone().clamp(1.0 - cfg.clip, 1.0 + cfg.clip) * adv_t);
            let loss_a = surr.mean().neg() - entropy.clone().mul_scalar(cfg.entropy_coef);
            let lr = to_vec(log_ratio);
            // The KL of the whole action per sample: the per-group estimates summed over the
            // groups (a factorised policy's KL is the sum of its factors'), so that the KL stop
            // bounds the step of the whole policy whichever ratio clips.
            let kl = lr.iter().map(|&x| f64::from(x).exp() - 1.0 - f64::from(x)).sum::<f64>() / m as f64;
            sums.actor_loss += f64::from(to_vec(loss_a.clone())[0]);
            sums.entropy += f64::from(to_vec(entropy)[0]);
            sums.approx_kl += kl;
            sums.clip_fraction +=
                lr.iter().filter(|&&x| (f64::from(x).exp() - 1.0).abs() > cfg.clip).count() as f64 / lr.len() as f64;
            let mut grads = GradientsParams::from_grads(loss_a.backward(), &agent.actor);
            sums.actor_grad_norm += clip_global_norm(&mut grads, &agent.actor, cfg.max_grad_norm);
            agent.actor = optim_actor.step(cfg.actor_lr * lr_factor, agent.actor.clone(), grads);
            actor_batches += 1;
            epoch_kl += kl;
            epoch_batches += 1;
        }
        if actor_on {
            sums.epochs += 1;
            let target = if cfg.kl_anneal { cfg.target_kl * lr_factor } else { cfg.target_kl };
            if target > 0.0 && epoch_kl / epoch_batches.max(1) as f64 > target {
                actor_on = false;
            }
        }
    }
    let (k, ka) = (batches.max(1) as f64, actor_batches.max(1) as f64);
    UpdateStats {
        actor_loss: sums.actor_loss / ka,
        critic_loss: sums.critic_loss / k,
        entropy: sums.entropy / ka,
        approx_kl: sums.approx_kl / ka,
        clip_fraction: sums.clip_fraction / ka,
        epochs: sums.epochs,
        actor_grad_norm: sums.actor_grad_norm / ka,
        critic_grad_norm: sums.critic_grad_norm / k,
        baseline_ev,
    }
}
