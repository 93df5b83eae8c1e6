//! `weave train upper`: PPO on [`Environment`]s, one update per `rollouts` episodes, a
//! checkpoint after every update.
//!
//! Per update: `rollouts` episodes of the current policy, run at once on the environments given
//! ([`crate::rollout`]), the exploration noise held over `noise_hold_steps` steps; the rewards
//! divided by the running standard deviation of the discounted return, this update's episodes
//! included (`normalise_rewards`); the critic's values with the fraction of the episode still to
//! go, mapped from its normalised output ([`crate::value_norm`]); GAE per episode with V(s_T)
//! bootstrapped at the time limit (`time_limit = "bootstrap"`); with mirrored pairs
//! (`pairing = "mirrored"`) each pair's advantages replaced by +-half their difference
//! ([`mirror_advantages`]); one PPO update ([`crate::ppo`], with the action-dependent
//! baseline of [`crate::action_baseline`] when `action_baseline`) on the episodes together at
//! learning rates annealed over `lr_anneal_episodes` (and the exploration spread with them
//! when `final_std_factor` < 1); every
//! `validation.every` episodes a validation ([`crate::validation`]). `train_log.csv` logs per
//! episode the return and its terms and the time split of the episode (environment, of it the
//! HV predictor, policy forward passes, its share of the update), and per update (on each of its
//! episodes) the losses, the critic's explained variance on the episode, the KL estimate, the
//! clip fraction, the entropy, the learning rate, the epochs the KL stop left, the gradient
//! norms, the share of active conv units and the share of the advantages the action-dependent
//! baseline explained. The log's rows and the resumable state are [`crate::run_state`]'s, the
//! folder's files [`crate::checkpoint`]'s.
//!
//! Output folder: `policy.bpk` + `card.json` (the best validated actor, or the last one before
//! any validation; with `ppo.policy_average` the actor's running average in both places),
//! `train_log.csv` (one row per episode), `validation.csv` (one row per validation) and
//! `checkpoint/` (`actor.bpk`, `critic.bpk`, the two Adam states, the baseline's net and Adam
//! state when it is on, the running average `averaged_actor.bpk` when it is on, the best
//! validated actor and `state.json`).
//! Starting again with the same folder and settings resumes after the last finished update: every random choice of episode e (its simulation seed, its
//! penetration rate, the action noise) and of the update after it (the minibatch order) is drawn
//! from generators seeded by (seed, e), and updates cover aligned groups of episodes, so a
//! resumed run repeats the uninterrupted one exactly.

use std::path::Path;
use std::time::Instant;

use burn::optim::AdamConfig;
use burn::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::action_baseline::ActionBaseline;
use crate::agent::Agent;
pub use crate::checkpoint::{best_index, best_validation, BEST};
use crate::checkpoint::{checkpoint, write_policy};
use crate::config::{episode_seed, Pairing, TimeLimit, TrainConfig};
use crate::environment::{Environment, Progress};
use crate::error::RlError;
pub use crate::gae::explained_variance;
use crate::gae::gae;
use crate::nets::Actor;
use crate::policy_average;
use crate::ppo::{update, values, Batch, Rollout, UpdateStats, ValueScale};
use crate::rollout::{collect, EpisodePlan, Exploration};
pub use crate::run_state::{EpisodeLog, RunInfo, RunningStat, TrainState, Trained};
use crate::store::{actor_bytes, io, load_module, module_bytes, read, write_atomic};
use crate::validation::{validate, write_csv};
use crate::value_norm::ValueNorm;

/// Mixed into the training seed for the action-dependent baseline's initial weights.
const BASELINE_SEED: u64 = 0xBA5E_11AE;

fn rng_for(seed: u64, episode: usize, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream * 1_000_003 + episode as u64);
    r
}

/// Adam without its own clipping: the update clips each net's gradient to a global norm.
fn optimiser(_cfg: &TrainConfig) -> burn::optim::ModuleOptimizer {
    AdamConfig::new().init()
}

/// Train on `envs` into `out` (resuming from its checkpoint): `cfg.rollouts` episodes per
/// update, run at once on as many of the environments as there are (give two on two cores; the
/// result does not depend on how many). `progress` follows the first environment's episode;
/// `on_episode` sees the log after every update's checkpoint.
pub fn train(
    cfg: &TrainConfig,
    envs: &mut [&mut (dyn Environment + Send)],
    out: &Path,
    info: &RunInfo,
    mut progress: impl FnMut(Progress),
    mut on_episode: impl FnMut(&[EpisodeLog]),
) -> Result<Trained, RlError> {
    cfg.validate()?;
    let Some(layout) = envs.first().map(|e| e.layout()) else {
        return Err(RlError::Config { field: "envs".into(), why: "training needs at least one environment".into() });
    };
    if envs.iter().any(|e| e.layout() != layout || e.episode_steps() != envs[0].episode_steps()) {
        return Err(RlError::Config {
            field: "envs".into(),
            why: "the environments differ in layout or length".into(),
        });
    }
    let ck = out.join("checkpoint");
    std::fs::create_dir_all(&ck).map_err(io(&ck))?;
    let device = Device::flex().autodiff();
    let mut agent = Agent::seeded(cfg.seed, cfg.scope, layout, &cfg.nets, cfg.ppo.critic_time_input, &device);
    // Burn's CPU kernels run on rayon, and some can split a float reduction over the pool's
    // threads (burn-flex sums of 4M elements and more), where the order of the partial sums
    // depends on how work is stolen. The learner's own operations run in a one-thread pool of
    // their own, so that a seed gives the same policy on any machine and beside any other work;
    // the envs keep the global pool (their results do not depend on the thread count).
    let learner =
        rayon::ThreadPoolBuilder::new().num_threads(1).thread_name(|_| "weave-rl-learner".into()).build().map_err(
            |e| RlError::Config { field: "threads".into(), why: format!("cannot start the learner's thread: {e}") },
        )?;
    let mut opt_a = optimiser(cfg);
    let mut opt_c = optimiser(cfg);
    // The action-dependent baseline's net (a seed of its own: the actor and critic of a seed
    // do not depend on whether it is on) and optimiser.
    let mut baseline = cfg
        .ppo
        .action_baseline
        .then(|| (agent.seeded_actor_shape(cfg.seed ^ BASELINE_SEED, &cfg.nets, &device), optimiser(cfg)));
    let state_path = ck.join("state.json");
    let resumed = state_path.exists();
    let mut st = TrainState {
        config: cfg.clone(),
        layout,
        episodes_done: 0,
        log: Vec::new(),
        return_stat: RunningStat::default(),
        validation: Vec::new(),
        zero_scores: Vec::new(),
        value_norm: ValueNorm::default(),
    };
    if resumed {
        let saved: TrainState = serde_json::from_slice(&read(&state_path)?)
            .map_err(|e| RlError::Format { path: state_path.clone(), why: e.to_string() })?;
        // The episode count may grow (train on after a finished run); every other setting must
        // be the checkpoint's.
        let same = TrainConfig { episodes: cfg.episodes, ..saved.config.clone() } == *cfg;
        if !same || saved.layout != layout {
            return Err(RlError::Config {
                field: "out".into(),
                why: format!("{} holds a checkpoint of other settings; use another folder", out.display()),
            });
        }
        st = TrainState { config: cfg.clone(), ..saved };
        agent.actor = load_module(agent.actor, read(&ck.join("actor.bpk"))?, &ck.join("actor.bpk"))?;
        agent.critic = load_module(agent.critic, read(&ck.join("critic.bpk"))?, &ck.join("critic.bpk"))?;
        let mut optims = vec![(&mut opt_a, "actor_optim.bpk"), (&mut opt_c, "critic_optim.bpk")];
        if let Some((net, opt_b)) = baseline.as_mut() {
            let p = ck.join("baseline.bpk");
            *net = load_module(net.clone(), read(&p)?, &p)?;
            optims.push((opt_b, "baseline_optim.bpk"));
        }
        for (opt, name) in optims {
            let p = ck.join(name);
            let loaded = std::mem::replace(opt, optimiser(cfg))
                .load(&p)
                .map_err(|e| RlError::Format { path: p.clone(), why: format!("{e:?}") })?;
            *opt = loaded;
        }
    }
    // The running average of the actor (`ppo.policy_average`): what validation scores and the
    // folder ships, while the rollouts draw from the live actor.
    let averaging = cfg.ppo.policy_average > 0.0;
    let mut averaged: Option<Actor> = None;
    if averaging && st.episodes_done > 0 {
        let p = ck.join(AVERAGED);
        averaged = Some(load_module(agent.actor.clone(), read(&p)?, &p)?);
    }
    let horizon = envs[0].episode_steps().max(1) as f32;
    while st.episodes_done < cfg.episodes {
        let first = st.episodes_done;
        let start = Instant::now();
        // Updates cover aligned groups of `rollouts` episodes, so that a run resumed after an
        // interruption repeats the uninterrupted one's groups.
        let end = ((first / cfg.rollouts + 1) * cfg.rollouts).min(cfg.episodes);
        // A mirrored pair's second episode draws what its first draws (seed, share, noise).
        let mirrored = cfg.ppo.pairing == Pairing::Mirrored;
        let plans: Vec<EpisodePlan> = (first..end)
            .map(|e| {
                let mirror = mirrored && e % 2 == 1;
                let d = if mirror { e - 1 } else { e };
                EpisodePlan {
                    episode: e,
                    sim_seed: episode_seed(cfg.seed, d),
                    penetration: cfg.penetrations[rng_for(cfg.seed, d, 1).random_range(0..cfg.penetrations.len())],
                    noise: rng_for(cfg.seed, d, 2),
                    mirror,
                    log_std_shift: cfg.ppo.log_std_shift(first),
                }
            })
            .collect();
        let last_return = st.log.last().map(|l| l.episode_return);
        let mut report = |p: Progress| progress(Progress { last_return, ..p });
        let explore = Exploration::of(&cfg.ppo);
        let mut episodes = collect(envs, &agent, plans, explore, cfg.episodes, &mut report)?;

        let t_update = Instant::now();
        // Reward scaling by the running spread of the discounted return, this update's
        // episodes included (so that the first update is scaled by its own spread rather than
        // by the few values seen at its start); its mean is not removed: shifting a reward
        // changes what an episode's end is worth.
        for ep in &episodes {
            let mut discounted = 0.0;
            for r in &ep.roll.rewards {
                discounted = discounted * cfg.ppo.gamma + r;
                st.return_stat.push(discounted);
            }
        }
        if cfg.ppo.normalise_rewards {
            let std = st.return_stat.std();
            for ep in &mut episodes {
                ep.roll.rewards.iter_mut().for_each(|r| *r /= std);
            }
        }
        // Advantages per episode; at the time limit the traffic goes on: bootstrap with V(s_T)
        // (its time to go is 0), or treat it as terminal (the paper's).
        let scale = |n: &ValueNorm| if cfg.ppo.value_norm { n.scale() } else { ValueScale::IDENTITY };
        let norm = scale(&st.value_norm);
        let mut batch_roll = Rollout::default();
        let (mut ep_adv, mut rets, mut ev) = (Vec::<Vec<f64>>::new(), Vec::new(), Vec::new());
        for ep in &episodes {
            let roll = &ep.roll;
            let v = learner.install(|| values(&agent, &roll.obs, &roll.to_go, norm, &device));
            let (dones, last_value) = match cfg.ppo.time_limit {
                TimeLimit::Terminal => (roll.dones.clone(), 0.0),
                TimeLimit::Bootstrap => {
                    let tail = 1.0 - roll.obs.len() as f32 / horizon;
                    let last = learner
                        .install(|| values(&agent, std::slice::from_ref(&ep.last_obs), &[tail], norm, &device))[0];
                    (vec![false; roll.dones.len()], last)
                }
            };
            let (a, r) = gae(&roll.rewards, &v, &dones, last_value, cfg.ppo.gamma, cfg.ppo.gae_lambda);
            ev.push(explained_variance(&r, &v));
            ep_adv.push(a);
            rets.extend(r);
            batch_roll.append(roll);
        }
        if mirrored {
            for pair in ep_adv.chunks_mut(2) {
                if let [a1, a2] = pair {
                    mirror_advantages(a1, a2);
                }
            }
        }
        let adv: Vec<f64> = ep_adv.concat();
        let lr_factor = cfg.ppo.lr_factor(first);
        st.value_norm.push(&rets);
        let value_norm = scale(&st.value_norm);
        let log_std_shift = cfg.ppo.log_std_shift(first);
        let batch = Batch { rollout: &batch_roll, advantages: &adv, returns: &rets, value_norm, log_std_shift };
        let stats: UpdateStats = learner.install(|| {
            update(
                &mut agent,
                (&mut opt_a, &mut opt_c),
                baseline.as_mut().map(|(net, optim)| ActionBaseline { net, optim }),
                &batch,
                &cfg.ppo,
                lr_factor,
                &mut rng_for(cfg.seed, first, 3),
                &device,
            )
        });
        if averaging {
            let updates = first / cfg.rollouts + 1;
            averaged = Some(policy_average::average(averaged.take(), &agent.actor, cfg.ppo.policy_average, updates));
        }
        let probe: Vec<&[f32]> =
            batch_roll.obs.iter().step_by((batch_roll.obs.len() / 32).max(1)).map(|o| o.as_slice()).collect();
        let active_units = learner.install(|| agent.active_share(&probe, &device));
        let update_s = t_update.elapsed().as_secs_f64();
        let wall_s = start.elapsed().as_secs_f64();
        for (ep, explained_variance) in episodes.iter().zip(ev) {
            let sum = |j: usize| ep.roll.terms.iter().map(|t| t[j]).sum::<f64>();
            st.log.push(EpisodeLog {
                episode: ep.episode,
                sim_seed: ep.sim_seed,
                penetration: ep.penetration,
                steps: ep.roll.rewards.len(),
                episode_return: ep.raw_return,
                speed_term: sum(0),
                flow_term: sum(1),
                miss_term: sum(2),
                actor_loss: stats.actor_loss,
                critic_loss: stats.critic_loss,
                entropy: stats.entropy,
                approx_kl: stats.approx_kl,
                clip_fraction: stats.clip_fraction,
                wall_s: wall_s / episodes.len() as f64,
                explained_variance,
                learning_rate: cfg.ppo.actor_lr * lr_factor,
                epochs: stats.epochs,
                actor_grad_norm: stats.actor_grad_norm,
                critic_grad_norm: stats.critic_grad_norm,
                active_units,
                env_s: ep.env_s,
                predictor_s: ep.predictor_s,
                policy_s: ep.policy_s,
                update_s: update_s / episodes.len() as f64,
                update: first / cfg.rollouts,
                baseline_ev: stats.baseline_ev.is_finite().then_some(stats.baseline_ev),
            });
        }
        st.episodes_done += episodes.len();
        // The policy that is validated and shipped: the live actor, or its running average.
        let shown = shown_agent(&agent, averaged.as_ref());
        // Validation when this update crossed a multiple of `validation.every` episodes.
        let every = cfg.validation.every;
        if every > 0 && st.episodes_done / every > first / every {
            let row = validate(envs, &shown, &cfg.validation, &mut st.zero_scores, st.episodes_done, &mut progress)?;
            st.validation.push(row);
            if best_index(&st.validation) == Some(st.validation.len() - 1) {
                let p = ck.join(BEST);
                write_atomic(&p, &actor_bytes(&shown.actor, &p)?)?;
            }
            write_csv(out, &st.validation)?;
        }
        write_policy(out, cfg, &st, &shown, info)?;
        if let Some(avg) = &averaged {
            let p = ck.join(AVERAGED);
            write_atomic(&p, &module_bytes(avg, &p)?)?;
        }
        checkpoint(&ck, &agent, (&opt_a, &opt_c), baseline.as_ref(), &st)?;
        on_episode(&st.log);
    }
    let card = write_policy(out, cfg, &st, &shown_agent(&agent, averaged.as_ref()), info)?;
    Ok(Trained { card, log: st.log, validation: st.validation, resumed })
}

/// The running average of the actor in `checkpoint/` (`ppo.policy_average`).
const AVERAGED: &str = "averaged_actor.bpk";

/// `agent` with its actor replaced by `averaged` where there is one.
fn shown_agent(agent: &Agent, averaged: Option<&Actor>) -> Agent {
    match averaged {
        Some(a) => Agent { actor: a.clone(), ..agent.clone() },
        None => agent.clone(),
    }
}

/// The advantages of a mirrored pair, step by step: both replaced by +-(A_1 - A_2) / 2 over the
/// steps both episodes have (a longer episode's tail keeps its own).
pub fn mirror_advantages(a1: &mut [f64], a2: &mut [f64]) {
    for (x, y) in a1.iter_mut().zip(a2.iter_mut()) {
        let d = 0.5 * (*x - *y);
        (*x, *y) = (d, -d);
    }
}
