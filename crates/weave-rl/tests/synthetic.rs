//! The trainer on the synthetic environment with a known optimum (tests/common/synthetic.rs):
//! the default settings close most of the gap between action 0 and the optimum; the settings of
//! the trainer before its remedies do not.

mod common;

use std::path::{Path, PathBuf};

use common::synthetic::{evaluate, Synthetic};
use weave_rl::{train, NetConfig, PpoConfig, PpoPolicy, RunInfo, Scope, TrainConfig};

/// Evaluation episodes (never trained on: training episodes use seeds 100 + 1000 seed + e).
const EVAL_SEEDS: [u64; 3] = [9_001, 9_002, 9_003];

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("weave-rl-synth-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Train `cfg` on the synthetic env; the share of the gap between action 0's noiseless return
/// and the optimum's that the trained mean action closes, and the last episodes' explained
/// variance.
fn gap_closed(cfg: &TrainConfig, steps: usize, out: &Path) -> (f64, f64, Vec<f64>) {
    let mut env = Synthetic::new(steps);
    if let Ok(a) = std::env::var("WEAVE_SYNTH_ALPHA") {
        env.alpha = a.parse().unwrap();
    }
    if let Ok(s) = std::env::var("WEAVE_SYNTH_SIGMA") {
        env.sigma = s.parse().unwrap();
    }
    let verbose = std::env::var("WEAVE_SYNTH_VERBOSE").is_ok();
    let t = train(cfg, &mut env, out, &RunInfo::default(), |_| {}, |log| {
        if verbose {
            let l = log.last().unwrap();
            println!(
                "  e {} ret {:.1} ev {:.3} kl {:.4} clip {:.3} epochs {} ent {:.3} gn {:.2}/{:.2} act {:.2} env {:.2} pol {:.2} upd {:.2}",
                l.episode, l.episode_return, l.explained_variance, l.approx_kl, l.clip_fraction, l.epochs,
                l.entropy, l.actor_grad_norm, l.critic_grad_norm, l.active_units, l.env_s, l.policy_s, l.update_s
            );
        }
    })
    .expect("training runs");
    let p = PpoPolicy::load(out).expect("policy loads");
    let (policy, zero, best) = evaluate(&EVAL_SEEDS, steps, |o| p.mean_actions(&[o]));
    let ev: Vec<f64> = t.log.iter().map(|l| l.explained_variance).collect();
    let tail = &ev[ev.len().saturating_sub(5)..];
    let returns = t.log.iter().map(|l| l.episode_return).collect();
    ((policy - zero) / (best - zero), tail.iter().sum::<f64>() / tail.len() as f64, returns)
}

fn config(seed: u64, episodes: usize) -> TrainConfig {
    TrainConfig { scope: Scope::Global, episodes, seed, penetrations: vec![0.6], ..Default::default() }
}

/// A comparison of settings on the synthetic env, printed (`cargo test --release -p weave-rl
/// --test synthetic -- --ignored --nocapture`; WEAVE_SYNTH_EPISODES, WEAVE_SYNTH_STEPS and
/// WEAVE_SYNTH_VARIANTS, a comma-separated list of default, legacy, joint, terminal, absolute,
/// relu, raw, init, lowlr, highlr, loosekl, nokl, fast, local, legacy-local, dense; WEAVE_SYNTH_ALPHA and WEAVE_SYNTH_SIGMA set the
/// reward's weight and noise, WEAVE_SYNTH_VERBOSE prints every update; training seeds 1-3).
#[test]
#[ignore]
fn compare_settings_on_the_synthetic_env() {
    let var = |k: &str, d: &str| std::env::var(k).unwrap_or_else(|_| d.into());
    let episodes: usize = var("WEAVE_SYNTH_EPISODES", "40").parse().unwrap();
    let steps: usize = var("WEAVE_SYNTH_STEPS", "100").parse().unwrap();
    for variant in var("WEAVE_SYNTH_VARIANTS", "default,legacy").split(',') {
        for seed in 1..=3 {
            let mut cfg = config(seed, episodes);
            match variant {
                "default" => {}
                "legacy" => {
                    cfg.ppo = PpoConfig::legacy();
                    cfg.nets = NetConfig::legacy();
                }
                "joint" => cfg.ppo.ratio = weave_rl::config::RatioKind::Joint,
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
