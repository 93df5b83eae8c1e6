//! The action-dependent baseline (`ppo.action_baseline`): each cell's advantage without the
//! other cells' share of the one scalar reward.
//!
//! The upper level gets one reward for 300 action components. With a state baseline alone the
//! advantage of a sample is A = sum_k z_k g_k(s) sigma + noise to first order in the exploration
//! noise z (g the reward's gradient in the action), so the signal of one cell's five components
//! sits under the first-order effects of the other 295. A net of the actor's shape learns
//! h(s) with A ~ sum_k z_k h_k(s) by least squares, and the surrogate of cell g uses
//!
//!   A_g = A - sum_{k not in g} z_k h_k(s)
//!
//! which has the same expectation against the cell's own score (z_k of another cell is
//! independent of the cell's own draws, and h depends on the state alone), so the policy
//! gradient stays unbiased, while the other cells' first-order terms leave its variance as far
//! as h has learnt them. This is the factorised action-dependent baseline of Wu et al. (2018,
//! "Variance reduction for policy gradient with action-dependent factorized baselines"), with
//! the baseline linear in the noise. h is the net before the update's own fit (trained on the
//! earlier batches), so that the batch's advantages do not fit their own noise.

use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::prelude::*;

use crate::agent::{to_vec, Agent};
use crate::gae::explained_variance;
use crate::grad_norm::clip_global_norm;
use crate::nets::Actor;

/// The baseline's net and its optimiser, as the update uses them.
pub struct ActionBaseline<'a> {
    pub net: &'a mut Actor,
    pub optim: &'a mut ModuleOptimizer,
}

/// h(s) . z per sample and per group: (totals [n], group sums [n x groups], row-major).
fn predicted_shares(
    agent: &Agent,
    net: &Actor,
    (obs, noise): (&[Vec<f32>], &[Vec<f32>]),
    groups: usize,
    per_group: usize,
    device: &Device,
) -> (Vec<f64>, Vec<f64>) {
    let mut totals = Vec::with_capacity(obs.len());
    let mut shares = Vec::with_capacity(obs.len() * groups);
    for (obs, noise) in obs.chunks(256).zip(noise.chunks(256)) {
        let refs: Vec<&[f32]> = obs.iter().map(|o| o.as_slice()).collect();
        let h = to_vec(agent.means(net, &refs, device));
        for (row, z) in h.chunks(groups * per_group).zip(noise) {
            let mut total = 0.0;
            for (hg, zg) in row.chunks(per_group).zip(z.chunks(per_group)) {
                let s: f64 = hg.iter().zip(zg).map(|(&a, &b)| f64::from(a) * f64::from(b)).sum();
                shares.push(s);
                total += s;
            }
            totals.push(total);
        }
    }
    (totals, shares)
}

/// The scale h works in: the root mean square of a batch's advantages (h learns A / scale,
/// whose size does not shrink as the policy nears an optimum and its advantages with it).
pub fn scale(advantages: &[f64]) -> f64 {
    (advantages.iter().map(|a| a * a).sum::<f64>() / advantages.len().max(1) as f64).sqrt().max(1e-12)
}

/// The advantages per (sample, group), row-major [n x groups], of the samples' observations and
/// noise draws (the advantages with their [`scale`]), with the other groups' predicted shares taken out, and the share of the
/// advantages' variance that h . z explains (before the update: the baseline's fit on data it
/// has not seen).
pub fn group_advantages(
    agent: &Agent,
    net: &Actor,
    samples: (&[Vec<f32>], &[Vec<f32>]),
    (advantages, s): (&[f64], f64),
    (groups, per_group): (usize, usize),
    device: &Device,
) -> (Vec<f64>, f64) {
    let (totals, shares) = predicted_shares(agent, net, samples, groups, per_group, device);
    let mut out = Vec::with_capacity(shares.len());
    for ((&a, &total), row) in advantages.iter().zip(&totals).zip(shares.chunks(groups)) {
        out.extend(row.iter().map(|&own| a - s * (total - own)));
    }
    let predicted: Vec<f64> = totals.iter().map(|t| s * t).collect();
    (out, explained_variance(advantages, &predicted))
}

/// One least-squares step of the baseline on a minibatch: mean (A / scale - h(s) . z)^2 / 2
/// (`advantages` already divided by the batch's [`scale`]).
#[allow(clippy::too_many_arguments)]
pub fn fit_step(
    agent: &Agent,
    baseline: &mut ActionBaseline<'_>,
    obs: &[&[f32]],
    noise: Vec<f32>,
    advantages: Vec<f32>,
    lr: f64,
    max_grad_norm: f64,
    device: &Device,
) {
    let m = obs.len();
    let h = agent.means(baseline.net, obs, device);
    let width = h.dims()[1];
    let z = Tensor::<2>::from_data(TensorData::new(noise, vec![m, width]), device);
    let pred = (h * z).sum_dim(1).reshape([m]);
    let target = Tensor::<1>::from_data(TensorData::new(advantages, vec![m]), device);
    let loss = (pred - target).powi_scalar(2).mul_scalar(0.5).mean();
    let mut grads = GradientsParams::from_grads(loss.backward(), &*baseline.net);
    clip_global_norm(&mut grads, &*baseline.net, max_grad_norm);
    *baseline.net = baseline.optim.step(lr, baseline.net.clone(), grads);
}
