//! The trainer on the synthetic environment with a known optimum (tests/common/synthetic.rs):
//! the default settings close most of the gap between action 0 and the optimum; the settings of
//! the trainer before its remedies do not.

mod common;

use std::path::{Path, PathBuf};

use common::synthetic::{decompose, evaluate, optimum_coefficients, Synthetic};
use weave_rl::{train, NetConfig, PpoConfig, PpoPolicy, RunInfo, Scope, TrainConfig, ValidationConfig};

/// Evaluation episodes (never trained on: training episodes use seeds 100 + 1000 seed + e).
const EVAL_SEEDS: [u64; 3] = [9_001, 9_002, 9_003];

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("weave-rl-synth-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Train `cfg` on the synthetic env; the share of the gap between action 0's noiseless return
/// and the optimum's that the trained mean action closes (the shipped, best validated one), the
/// critic's mean explained variance over the last ten episodes, and the episodes' returns.
fn gap_closed(cfg: &TrainConfig, steps: usize, out: &Path) -> (f64, f64, Vec<f64>) {
    let mut env = Synthetic::new(steps);
    if let Ok(a) = std::env::var("WEAVE_SYNTH_ALPHA") {
        env.alpha = a.parse().unwrap();
    }
    if let Ok(s) = std::env::var("WEAVE_SYNTH_SIGMA") {
        env.sigma = s.parse().unwrap();
    }
    if let Ok(b) = std::env::var("WEAVE_SYNTH_BETA") {
        env.beta = b.parse().unwrap();
    }
    if let Ok(c) = std::env::var("WEAVE_SYNTH_COMMON") {
        env.common_noise = c.parse().unwrap();
    }
    if let Ok(c) = std::env::var("WEAVE_SYNTH_CLIP") {
        env.clip = c.parse().unwrap();
    }
    let verbose = std::env::var("WEAVE_SYNTH_VERBOSE").is_ok();
    let mut twin = Synthetic::new(steps);
    (twin.alpha, twin.sigma, twin.beta, twin.common_noise) = (env.alpha, env.sigma, env.beta, env.common_noise);
    twin.clip = env.clip;
    twin.instance = 1;
    let t = train(cfg, &mut [&mut env, &mut twin], out, &RunInfo::default(), |_| {}, |log| {
        if verbose {
            let l = log.last().unwrap();
            println!(
                "  e {} ret {:.1} ev {:.3} bev {:.3} kl {:.4} clip {:.3} epochs {} ent {:.3} gn {:.2}/{:.2} act {:.2} env {:.2} pol {:.2} upd {:.2}",
                l.episode, l.episode_return, l.explained_variance, l.baseline_ev.unwrap_or(f64::NAN), l.approx_kl, l.clip_fraction, l.epochs,
                l.entropy, l.actor_grad_norm, l.critic_grad_norm, l.active_units, l.env_s, l.policy_s, l.update_s
            );
        }
    })
    .expect("training runs");
    let p = PpoPolicy::load(out).expect("policy loads");
    let (policy, zero, best) = evaluate(&EVAL_SEEDS, steps, |o| p.mean_actions(&[o]));
    if std::env::var("WEAVE_SYNTH_DECOMPOSE").is_ok() {
        // Which part of the optimum the policy has: its per-component fit beside the optimum's.
        // With the squash the reward sees tanh of the mean.
        let squash = env.squash;
        let fit = decompose(&EVAL_SEEDS, steps, |o| {
            let m = p.mean_actions(&[o]);
            if squash {
                m.iter().map(|x| x.tanh()).collect()
            } else {
                m
            }
        });
        // The validation curve as shares of the validation episodes' gap (their scores are the
        // noiseless returns of the same episodes, so the gap of action 0 and the optimum on them).
        let (_, vz, vb) = evaluate(&VALIDATION_SEEDS, steps, |o| p.mean_actions(&[o]));
        let curve: Vec<String> =
            t.validation.iter().map(|r| format!("{}:{:.3}", r.episodes, r.gain / (vb - vz))).collect();
        println!("  validation: {}", curve.join(" "));
        for (j, (f, o)) in fit.iter().zip(optimum_coefficients()).enumerate() {
            println!(
                "  component {j}: offset {:+.3} (optimum {:+.3}), own slope {:+.3} ({:+.3}), neighbour slope {:+.3} ({:+.3})",
                f[0], o[0], f[1], o[1], f[2], o[2]
            );
        }
    }
    let ev: Vec<f64> = t.log.iter().map(|l| l.explained_variance).collect();
    let tail = &ev[ev.len().saturating_sub(10)..];
    let returns = t.log.iter().map(|l| l.episode_return).collect();
    ((policy - zero) / (best - zero), tail.iter().sum::<f64>() / tail.len() as f64, returns)
}

/// `cfg` with the `path=value` settings of `spec` (joined by `+`).
fn with_overrides(cfg: &TrainConfig, spec: &str) -> TrainConfig {
    let mut v = serde_json::to_value(cfg).unwrap();
    for pair in spec.split('+') {
        let (path, value) = pair.split_once('=').expect("path=value");
        let value = serde_json::from_str(value).unwrap_or_else(|_| serde_json::Value::String(value.into()));
        let mut at = &mut v;
        for key in path.split('.') {
            at = at.get_mut(key).unwrap_or_else(|| panic!("no setting {path}"));
        }
        *at = value;
    }
    serde_json::from_value(v).expect("settings")
}

/// Validation seeds of the synthetic runs (apart from the evaluation seeds).
const VALIDATION_SEEDS: [u64; 3] = [8_001, 8_002, 8_003];

fn config(seed: u64, episodes: usize) -> TrainConfig {
    let validation = ValidationConfig { every: 10, seeds: VALIDATION_SEEDS.to_vec(), penetrations: vec![0.6] };
    TrainConfig { scope: Scope::Global, episodes, seed, penetrations: vec![0.6], validation, ..Default::default() }
}

/// The critic follows the return on the synthetic env, whose level rises and falls with its peak
/// as the real reward follows the demand: with the default settings its explained variance over
/// the last ten of 60 episodes is at least 0.5; the critic before the remedies (plain tanh layers
/// that saturate, no value normalisation; PpoConfig::legacy and NetConfig::legacy) stays near 0
/// on the same episodes.
#[test]
fn the_critic_follows_the_returns_of_the_synthetic_env() {
    let mut legacy = config(1, 60);
    legacy.ppo = PpoConfig::legacy();
    legacy.nets = NetConfig::legacy();
    let cases = [("default", config(1, 60)), ("legacy", legacy)];
    let ev: Vec<f64> = std::thread::scope(|s| {
        let handles: Vec<_> = cases
            .iter()
            .map(|(name, cfg)| {
                s.spawn(move || {
                    let out = tmp(&format!("critic-{name}"));
                    let (_, ev, _) = gap_closed(cfg, 100, &out);
                    let _ = std::fs::remove_dir_all(&out);
                    ev
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert!(ev[0] >= 0.5, "default critic: explained variance {:.3}", ev[0]);
    assert!(ev[1] < 0.3, "legacy critic: explained variance {:.3} (the check would not fail)", ev[1]);
}

/// The trainer issue's check: with the default settings, on training seeds 1-3 and within
/// 400 episodes, the trained mean action closes at least 90 % of the gap between action 0 and
/// the optimum, and the critic's explained variance over the last ten episodes is at least 0.5
/// (docs/notes/2026-12-25-trainer-averaging.md: 0.917 / 0.916 / 0.920 of the gap).
/// `WEAVE_SYNTH_SETTINGS=legacy` runs it with the settings before the remedies, which fail it.
/// The three trainings run at once (about 8 minutes on two cores).
#[test]
fn the_default_trainer_closes_most_of_the_gap_to_the_optimum() {
    let legacy = std::env::var("WEAVE_SYNTH_SETTINGS").as_deref() == Ok("legacy");
    let results: Vec<(u64, f64, f64)> = std::thread::scope(|s| {
        let handles: Vec<_> = (1..=3u64)
            .map(|seed| {
                s.spawn(move || {
                    let mut cfg = config(seed, 400);
                    if legacy {
                        cfg.ppo = PpoConfig::legacy();
                        cfg.nets = NetConfig::legacy();
                    }
                    let out = tmp(&format!("accept-{seed}"));
                    let (closed, ev, _) = gap_closed(&cfg, 100, &out);
                    let _ = std::fs::remove_dir_all(&out);
                    (seed, closed, ev)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (seed, closed, ev) in &results {
        println!("seed {seed}: gap closed {closed:.3}, explained variance {ev:.3}");
    }
    for (seed, closed, ev) in results {
        assert!(closed >= 0.9, "seed {seed}: closed {closed:.3} of the gap");
        assert!(ev >= 0.5, "seed {seed}: explained variance {ev:.3}");
    }
}

/// A comparison of settings on the synthetic env, printed (`cargo test --release -p weave-rl
/// --test synthetic -- --ignored --nocapture`; WEAVE_SYNTH_EPISODES, WEAVE_SYNTH_STEPS and
/// WEAVE_SYNTH_VARIANTS, a list separated by commas (or by `;` where a value holds commas) of default, legacy, joint, independent, terminal, absolute,
/// relu, raw, init, lowlr, highlr, loosekl, nokl, fast, local, legacy-local, dense; WEAVE_SYNTH_ALPHA and WEAVE_SYNTH_SIGMA set the
/// reward's weight and noise, WEAVE_SYNTH_COMMON the share of the noise common to a seed, WEAVE_SYNTH_CLIP the bound the training reward
/// clips actions to (evaluation keeps 1), WEAVE_SYNTH_SQUASH makes the reward take tanh of the
/// action instead of clipping it, WEAVE_SYNTH_CENTRED centres the observation's features,
/// WEAVE_SYNTH_DELAY the steps over which an action reaches the reward (5), WEAVE_SYNTH_DECOMPOSE prints the trained means' fit per component, WEAVE_SYNTH_VERBOSE prints every update,
/// WEAVE_SYNTH_SEEDS the training seeds, default 1,2,3).
#[test]
#[ignore]
fn compare_settings_on_the_synthetic_env() {
    let var = |k: &str, d: &str| std::env::var(k).unwrap_or_else(|_| d.into());
    let episodes: usize = var("WEAVE_SYNTH_EPISODES", "40").parse().unwrap();
    let steps: usize = var("WEAVE_SYNTH_STEPS", "100").parse().unwrap();
    let seeds: Vec<u64> = var("WEAVE_SYNTH_SEEDS", "1,2,3").split(',').map(|s| s.parse().unwrap()).collect();
    // Separated by `;` where a variant's values hold commas (`nets.actor_hidden=[128,512,8]`).
    let variants = var("WEAVE_SYNTH_VARIANTS", "default,legacy");
    let sep = if variants.contains(';') { ';' } else { ',' };
    for variant in variants.split(sep) {
        for &seed in &seeds {
            let mut cfg = config(seed, episodes);
            match variant {
                "default" => {}
                "legacy" => {
                    cfg.ppo = PpoConfig::legacy();
                    cfg.nets = NetConfig::legacy();
                }
                "joint" => cfg.ppo.ratio = weave_rl::config::RatioKind::Joint,
                "independent" => cfg.ppo.pairing = weave_rl::config::Pairing::Independent,
                "terminal" => cfg.ppo.time_limit = weave_rl::config::TimeLimit::Terminal,
                "absolute" => cfg.ppo.critic_loss = weave_rl::config::CriticLoss::Absolute,
                "raw" => cfg.ppo.normalise_rewards = false,
                "relu" => cfg.nets.conv_activation = weave_rl::config::Activation::Relu,
                "init" => cfg.nets.orthogonal_init = false,
                "local" => cfg.scope = Scope::Local { window: 1 },
                "dense" => cfg.nets.actor_head = weave_rl::config::ActorHead::Dense,
                "legacy-local" => {
                    cfg.ppo = PpoConfig::legacy();
                    cfg.nets = NetConfig::legacy();
                    cfg.scope = Scope::Local { window: 1 };
                }
                "lowlr" => cfg.ppo.actor_lr = 3e-5,
                "highlr" => cfg.ppo.actor_lr = 1e-3,
                "loosekl" => cfg.ppo.target_kl = 0.1,
                "nokl" => cfg.ppo.target_kl = 0.0,
                "fast" => {
                    cfg.ppo.target_kl = 0.1;
                    cfg.ppo.actor_lr = 1e-3;
                }
                // Any settings as `path=value` pairs joined by `+`, e.g.
                // `ppo.gae_lambda=0.5+nets.init_log_std=-0.5` (values read as JSON, else strings).
                other if other.contains('=') => cfg = with_overrides(&cfg, other),
                other => panic!("unknown variant {other}"),
            }
            let out = tmp(&format!("{variant}-{seed}"));
            let t0 = std::time::Instant::now();
            let (closed, ev, returns) = gap_closed(&cfg, steps, &out);
            println!(
                "{variant} seed {seed}: gap closed {:.3}, explained variance {ev:.3}, {:.0} s, returns first {:.1} last {:.1}",
                closed,
                t0.elapsed().as_secs_f64(),
                returns.first().unwrap(),
                returns.last().unwrap()
            );
            let _ = std::fs::remove_dir_all(&out);
        }
    }
}

/// Whether the default actor can represent the synthetic env's optimum at all: its means fitted
/// by regression on the optimal actions of 40 episodes' states (Adam, squared error, no RL), then
/// the gap closed on the evaluation seeds as the trainer's test measures it. A diagnostic of the
/// trainer's plateau (`cargo test --release -p weave-rl --test synthetic represent -- --ignored
/// --nocapture`; WEAVE_SYNTH_FIT_EPOCHS, default 30).
#[test]
#[ignore]
fn the_default_actor_can_represent_the_optimum() {
    use burn::optim::{AdamConfig, GradientsParams};
    use burn::prelude::*;
    let device = Device::flex().autodiff();
    let steps = 100;
    let epochs: usize = std::env::var("WEAVE_SYNTH_FIT_EPOCHS").ok().and_then(|v| v.parse().ok()).unwrap_or(30);
    let mut agent =
        weave_rl::Agent::seeded(1, Scope::Global, Synthetic::layout(), &NetConfig::default(), true, &device);
    let mut data: Vec<(Vec<f32>, Vec<f32>)> = Vec::new();
    for s in 0..40u64 {
        let mut env = Synthetic::new(steps);
        let mut obs = weave_rl::Environment::reset(&mut env, 5_000 + s, 0.6).unwrap();
        for _ in 0..steps {
            let opt = env.optimum();
            let next = weave_rl::Environment::step(&mut env, &opt).unwrap().observation;
            data.push((obs, opt));
            obs = next;
        }
    }
    let mut optim = AdamConfig::new().init();
    let mut order: Vec<usize> = (0..data.len()).collect();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(7);
    for epoch in 0..epochs {
        rand::seq::SliceRandom::shuffle(order.as_mut_slice(), &mut rng);
        let mut sum = 0.0;
        for mb in order.chunks(64) {
            let obs: Vec<&[f32]> = mb.iter().map(|&i| data[i].0.as_slice()).collect();
            let target: Vec<f32> = mb.iter().flat_map(|&i| data[i].1.iter().copied()).collect();
            let width = data[0].1.len();
            let t = Tensor::<2>::from_data(TensorData::new(target, vec![mb.len(), width]), &device);
            let m = agent.means(&agent.actor, &obs, &device);
            let loss = (m - t).powi_scalar(2).mean();
            sum += f64::from(weave_rl::agent::to_vec(loss.clone())[0]);
            let grads = GradientsParams::from_grads(loss.backward(), &agent.actor);
            agent.actor = optim.step(1e-3, agent.actor.clone(), grads);
        }
        if epoch % 5 == 4 || epoch + 1 == epochs {
            let (policy, zero, best) =
                evaluate(&EVAL_SEEDS, steps, |o| weave_rl::agent::to_vec(agent.means(&agent.actor, &[o], &device)));
            println!(
                "epoch {}: training loss {:.5}, gap closed {:.3}",
                epoch + 1,
                sum / (data.len() as f64 / 64.0),
                (policy - zero) / (best - zero)
            );
        }
    }
}
