//! Episodes of the current policy: the rollouts a PPO update learns from, collected on several
//! environments at once (one thread each).
//!
//! Every random choice of an episode (its simulation seed, its penetration rate, its action
//! noise) comes from generators seeded by (training seed, episode index), and the policy is
//! the same for all episodes of an update, so which environment runs which episode, and in
//! which order the threads finish, changes nothing: a seed gives the same rollouts on one
//! environment or on two.

use std::time::Instant;

use burn::module::Module;
use burn::prelude::*;
use rand_chacha::ChaCha8Rng;

use weave_control::upper::ACTION_BOUND;

use crate::agent::{to_vec, Agent};
use crate::environment::{Environment, Progress};
use crate::error::RlError;
use crate::ppo::{draw_noise, perturb, perturb_conditional, Rollout};

/// What an episode is: its index, simulation seed and CAV share, and its noise generator.
pub struct EpisodePlan {
    pub episode: usize,
    pub sim_seed: u64,
    pub penetration: f64,
    pub noise: ChaCha8Rng,
    /// Negate every noise draw (the second episode of a mirrored pair).
    pub mirror: bool,
    /// Added to the actor's log-std for the exploration noise (`ppo.final_std_factor`'s schedule).
    pub log_std_shift: f64,
}

/// How a rollout explores: the hold of a noise draw, the taper near the bound and the
/// autoregressive noise's correlation (`ppo.noise_hold_steps`, `ppo.noise_bound_margin`,
/// `ppo.noise_correlation`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exploration {
    pub hold_steps: usize,
    pub bound_margin: f64,
    pub correlation: f64,
}

impl Exploration {
    /// The exploration of `cfg`.
    pub fn of(cfg: &crate::config::PpoConfig) -> Self {
        Self {
            hold_steps: cfg.noise_hold_steps,
            bound_margin: cfg.noise_bound_margin,
            correlation: cfg.noise_correlation,
        }
    }
}

/// The smallest spread the taper leaves, as a share of the policy's: a mean at or beyond the
/// bound keeps some noise, so that its draws can still find the way back.
const TAPER_FLOOR: f64 = 0.1;

/// The taper's log-std offsets, ln min(1, max(TAPER_FLOOR, (B - |mu|) / (margin sigma))) per
/// component (B = [`ACTION_BOUND`]; `ppo.noise_bound_margin`): the spread that puts the bound
/// `margin` spreads beyond the mean, never wider than the policy's.
pub fn bound_taper(mean: &[f32], log_std: &[f32], margin: f64) -> Vec<f32> {
    mean.iter()
        .zip(log_std)
        .map(|(&m, &ls)| {
            let room = ACTION_BOUND - f64::from(m).abs();
            let share = (room / (margin * f64::from(ls).exp())).clamp(TAPER_FLOOR, 1.0);
            share.ln() as f32
        })
        .collect()
}

/// One finished episode.
pub struct Episode {
    pub episode: usize,
    pub sim_seed: u64,
    pub penetration: f64,
    /// Transitions with the raw rewards (the trainer normalises them).
    pub roll: Rollout,
    /// The undiscounted sum of the raw rewards.
    pub raw_return: f64,
    /// The observation after the last step (for the time-limit bootstrap).
    pub last_obs: Vec<f32>,
    /// Wall time [s]: environment steps, of which HV prediction, and policy forward passes.
    pub env_s: f64,
    pub predictor_s: f64,
    pub policy_s: f64,
    pub wall_s: f64,
}

/// The inference copy of `agent` (no autodiff graph), for rollouts on other threads.
pub fn inference_copy(agent: &Agent) -> Agent {
    Agent { actor: agent.actor.valid(), critic: agent.critic.valid(), ..agent.clone() }
}

/// Run one episode of `agent` (means plus held Gaussian noise of its log-std) on `env`.
pub fn run_episode(
    env: &mut dyn Environment,
    agent: &Agent,
    mut plan: EpisodePlan,
    explore: Exploration,
    episodes: usize,
    progress: &mut dyn FnMut(Progress),
) -> Result<Episode, RlError> {
    let start = Instant::now();
    let device = Device::flex();
    let mut roll = Rollout::default();
    let horizon = env.episode_steps().max(1) as f32;
    let mut obs = env.reset(plan.sim_seed, plan.penetration)?;
    let log_std: Vec<f32> =
        to_vec(agent.log_std(&agent.actor)).into_iter().map(|l| (f64::from(l) + plan.log_std_shift) as f32).collect();
    let (mut env_s, mut policy_s, mut ret) = (0.0, 0.0, 0.0);
    let predictor_before = env.predictor_seconds();
    let rho = explore.correlation;
    let mut z: Vec<f64> = Vec::new();
    loop {
        let t_policy = Instant::now();
        let mean = to_vec(agent.means(&agent.actor, &[&obs], &device));
        // The exploration noise: a perturbation of the weights that lasts long enough for the
        // traffic to answer it. Either autoregressive (`noise_correlation` > 0: a new innovation
        // every step, the density of the action given the previous one) or drawn afresh every
        // `noise_hold_steps` steps and held in between.
        let first = roll.obs.is_empty();
        let mut innovation = None;
        if rho > 0.0 {
            let mut eta = draw_noise(mean.len(), &mut plan.noise);
            if plan.mirror {
                eta.iter_mut().for_each(|x| *x = -*x);
            }
            if first {
                z = eta.clone();
                innovation = Some((eta, 1.0));
            } else {
                let s = (1.0 - rho * rho).sqrt();
                z.iter_mut().zip(&eta).for_each(|(u, e)| *u = rho * *u + s * e);
                innovation = Some((eta, s));
            }
        } else if roll.obs.len() % explore.hold_steps == 0 {
            z = draw_noise(mean.len(), &mut plan.noise);
            if plan.mirror {
                z.iter_mut().for_each(|x| *x = -*x);
            }
        }
        let ls: Vec<f32> = if explore.bound_margin > 0.0 {
            let off = bound_taper(&mean, &log_std, explore.bound_margin);
            let ls = log_std.iter().zip(&off).map(|(l, o)| l + o).collect();
            roll.log_std_offsets.push(off);
            ls
        } else {
            log_std.clone()
        };
        let (action, logp) = match &innovation {
            Some((eta, s)) => perturb_conditional(&mean, &ls, &z, eta, *s),
            None => perturb(&mean, &ls, &z),
        };
        policy_s += t_policy.elapsed().as_secs_f64();
        let t_env = Instant::now();
        let tr = env.step(&action)?;
        env_s += t_env.elapsed().as_secs_f64();
        ret += tr.reward;
        roll.to_go.push(1.0 - roll.obs.len() as f32 / horizon);
        roll.obs.push(std::mem::replace(&mut obs, tr.observation));
        roll.actions.push(action);
        roll.log_probs.push(logp);
        roll.noise.push(z.iter().map(|&x| x as f32).collect());
        roll.rewards.push(tr.reward);
        roll.dones.push(tr.done);
        roll.terms.push(tr.terms);
        progress(Progress {
            episode: plan.episode,
            episodes,
            step: roll.rewards.len(),
            partial_return: ret,
            last_return: None,
            validation_case: None,
        });
        if tr.done {
            break;
        }
    }
    Ok(Episode {
        episode: plan.episode,
        sim_seed: plan.sim_seed,
        penetration: plan.penetration,
        roll,
        raw_return: ret,
        last_obs: obs,
        env_s,
        predictor_s: env.predictor_seconds() - predictor_before,
        policy_s,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// Run `jobs` on `envs`, as many at once as there are environments (one thread each, the first
/// on this thread with `progress`); the results come back in the order of `jobs`.
pub fn on_envs<J: Send, T: Send>(
    envs: &mut [&mut (dyn Environment + Send)],
    jobs: Vec<J>,
    run: impl Fn(&mut dyn Environment, J, &mut dyn FnMut(Progress)) -> Result<T, RlError> + Sync,
    progress: &mut dyn FnMut(Progress),
) -> Result<Vec<T>, RlError> {
    if envs.is_empty() {
        return Err(RlError::Config { field: "envs".into(), why: "training needs at least one environment".into() });
    }
    let mut done = Vec::with_capacity(jobs.len());
    let mut jobs = jobs.into_iter().peekable();
    while jobs.peek().is_some() {
        let wave: Vec<J> = jobs.by_ref().take(envs.len()).collect();
        let results: Vec<Result<T, RlError>> = std::thread::scope(|s| {
            let mut wave = wave.into_iter();
            let (first_env, rest) = envs.split_first_mut().expect("at least one environment");
            let first_job = wave.next().expect("a wave has a job");
            let run = &run;
            let handles: Vec<_> = rest
                .iter_mut()
                .zip(wave)
                .map(|(env, job)| s.spawn(move || run(&mut **env, job, &mut |_| {})))
                .collect();
            let mut out = vec![run(&mut **first_env, first_job, progress)];
            out.extend(handles.into_iter().map(|h| h.join().expect("a rollout thread panicked")));
            out
        });
        for r in results {
            done.push(r?);
        }
    }
    Ok(done)
}

/// Run the episodes of `plans` with `agent` on `envs` (in parallel, [`on_envs`]); the episodes
/// come back in the order of `plans`.
pub fn collect(
    envs: &mut [&mut (dyn Environment + Send)],
    agent: &Agent,
    plans: Vec<EpisodePlan>,
    explore: Exploration,
    episodes: usize,
    progress: &mut dyn FnMut(Progress),
) -> Result<Vec<Episode>, RlError> {
    let policy = inference_copy(agent);
    on_envs(envs, plans, |env, plan, report| run_episode(env, &policy, plan, explore, episodes, report), progress)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_taper_narrows_the_noise_only_near_the_bound_and_keeps_a_floor() {
        let ls = (-1.0f32).exp().ln(); // sigma = e^-1 = 0.368
        let off = bound_taper(&[0.0, 0.2, -0.5, 0.9, -0.99, 1.3], &[ls; 6], 2.0);
        // Room of 1 and 0.8 hold 2 spreads: untouched.
        assert_eq!(off[0], 0.0);
        assert_eq!(off[1], 0.0);
        // Room 0.5: a spread of 0.25, the bound 2 of them away.
        let s = |o: f32| (f64::from(ls + o)).exp();
        assert!((s(off[2]) - 0.25).abs() < 1e-6, "{}", s(off[2]));
        assert!((s(off[3]) - 0.05).abs() < 1e-6, "{}", s(off[3]));
        // At and beyond the bound: a tenth of the spread.
        let floor = 0.1 * (-1.0f64).exp();
        assert!((s(off[4]) - floor).abs() < 1e-6 && (s(off[5]) - floor).abs() < 1e-6);
    }
}
