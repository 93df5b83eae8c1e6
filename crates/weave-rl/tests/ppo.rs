//! PPO: GAE against hand-computed values, learning on a toy env, determinism, resume, save/load.

mod common;

use std::path::Path;

use common::{probe_actions, small_layout, toy_config, Toy};
use weave_control::WeightPolicy;
use weave_rl::gae::gae;
use weave_rl::{train, PpoPolicy, RunInfo, Scope};

fn run(cfg: &weave_rl::TrainConfig, out: &Path, steps: usize) -> weave_rl::Trained {
    // No lock: tests run in parallel threads, and training must repeat exactly even while other
    // threads load policies (burn's generator is one per process; `Agent::seeded`).
    let (mut a, mut b) = (Toy::new(small_layout(), steps), Toy::new(small_layout(), steps));
    train(cfg, &mut [&mut a, &mut b], out, &RunInfo::default(), |_| {}, |_| {}).expect("training runs")
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("weave-rl-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A run's log without its wall-clock times (what a resumed run must repeat exactly).
fn without_times(t: &weave_rl::Trained) -> Vec<weave_rl::EpisodeLog> {
    t.log
        .iter()
        .map(|l| weave_rl::EpisodeLog { wall_s: 0.0, env_s: 0.0, policy_s: 0.0, update_s: 0.0, ..l.clone() })
        .collect()
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).expect("file exists")
}

#[test]
fn gae_matches_hand_computed_values() {
    // gamma 0.9, lambda 0.8; the episode ends after the third step, a new one runs two steps.
    let r = [1.0, 2.0, 3.0, 1.0, 0.0];
    let v = [0.5, 1.0, 1.5, 2.0, 1.0];
    let d = [false, false, true, false, false];
    let (adv, ret) = gae(&r, &v, &d, 4.0, 0.9, 0.8);
    // Backwards: step 4: delta = 0 + 0.9 * 4 - 1 = 2.6, A = 2.6.
    // step 3: delta = 1 + 0.9 * 1 - 2 = -0.1, A = -0.1 + 0.72 * 2.6 = 1.772.
    // step 2 (terminal): delta = 3 - 1.5 = 1.5, A = 1.5.
    // step 1: delta = 2 + 0.9 * 1.5 - 1 = 2.35, A = 2.35 + 0.72 * 1.5 = 3.43.
    // step 0: delta = 1 + 0.9 * 1 - 0.5 = 1.4, A = 1.4 + 0.72 * 3.43 = 3.8696.
    let want = [3.8696, 3.43, 1.5, 1.772, 2.6];
    for (a, w) in adv.iter().zip(want) {
        assert!((a - w).abs() < 1e-12, "{adv:?} vs {want:?}");
    }
    for k in 0..5 {
        assert!((ret[k] - (want[k] + v[k])).abs() < 1e-12);
    }
}

#[test]
fn ppo_learns_the_toy_target_within_a_minute() {
    for scope in [Scope::Global, Scope::Local { window: 1 }] {
        let out = tmp(&format!("learn-{}", scope.controller()));
        let t = run(&toy_config(scope, 25, 7), &out, 64);
        let ret: Vec<f64> = t.log.iter().map(|l| l.episode_return).collect();
        let first = ret[..3].iter().sum::<f64>() / 3.0;
        let last = ret[ret.len() - 3..].iter().sum::<f64>() / 3.0;
        // The untrained policy's mean is 0: a squared error of about 0.25 + 0.37^2 per step.
        assert!(first < -20.0, "{scope:?}: first returns {first}");
        assert!(last > 0.5 * first, "{scope:?}: the return must at least halve its gap: {first} -> {last} ({ret:?})");
        let _ = std::fs::remove_dir_all(&out);
    }
}

#[test]
fn without_the_taper_at_the_bound_ppo_learns_the_toy_target_too() {
    // The default narrows the noise near the bound (`ppo.noise_bound_margin`), and the toy's
    // target (0.5) lies within two spreads of it: the test above runs the taper, this one the
    // constant spread.
    let out = tmp("learn-no-taper");
    let mut cfg = toy_config(Scope::Global, 25, 7);
    cfg.ppo.noise_bound_margin = 0.0;
    let t = run(&cfg, &out, 64);
    let ret: Vec<f64> = t.log.iter().map(|l| l.episode_return).collect();
    let first = ret[..3].iter().sum::<f64>() / 3.0;
    let last = ret[ret.len() - 3..].iter().sum::<f64>() / 3.0;
    assert!(last > 0.5 * first, "the return must at least halve its gap: {first} -> {last} ({ret:?})");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_same_seed_gives_the_same_policy_and_another_seed_another() {
    let (a, b, c) = (tmp("seed-a"), tmp("seed-b"), tmp("seed-c"));
    run(&toy_config(Scope::Global, 2, 3), &a, 16);
    run(&toy_config(Scope::Global, 2, 3), &b, 16);
    run(&toy_config(Scope::Global, 2, 4), &c, 16);
    assert_eq!(probe_actions(&a), probe_actions(&b));
    assert_ne!(probe_actions(&a), probe_actions(&c));
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn one_environment_or_two_give_the_same_policy() {
    // Two rollouts per update: run at once on two environments, or one after the other on one.
    let (two, one) = (tmp("envs-two"), tmp("envs-one"));
    let cfg = toy_config(Scope::Global, 4, 8);
    let t_two = run(&cfg, &two, 16);
    let mut env = Toy::new(small_layout(), 16);
    let t_one = train(&cfg, &mut [&mut env], &one, &RunInfo::default(), |_| {}, |_| {}).expect("training runs");
    let returns = |t: &weave_rl::Trained| t.log.iter().map(|l| l.episode_return).collect::<Vec<_>>();
    assert_eq!(returns(&t_two), returns(&t_one));
    assert_eq!(t_two.log.iter().map(|l| l.update).collect::<Vec<_>>(), [0, 0, 1, 1]);
    assert_eq!(probe_actions(&two), probe_actions(&one));
    for d in [two, one] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn validation_compares_with_action_zero_and_the_best_validated_policy_ships() {
    let out = tmp("validation");
    let mut cfg = toy_config(Scope::Global, 8, 2);
    cfg.validation = weave_rl::ValidationConfig { every: 2, seeds: vec![9_001, 9_002], penetrations: vec![0.5] };
    let t = run(&cfg, &out, 16);
    assert_eq!(t.validation.iter().map(|r| r.episodes).collect::<Vec<_>>(), [2, 4, 6, 8]);
    // Action 0 scores -0.25 per step on the toy (target 0.5): -4 over 16 steps, on every case.
    for r in &t.validation {
        assert_eq!(r.cases, 2);
        assert!((r.zero_score + 4.0).abs() < 1e-6, "{r:?}");
        assert!((r.gain - (r.policy_score - r.zero_score)).abs() < 1e-9, "{r:?}");
        assert!(r.low <= r.gain && r.gain <= r.high, "{r:?}");
    }
    // The mean action moves toward the target: the last validation gains over action 0.
    assert!(t.validation.last().unwrap().gain > 0.0, "{:?}", t.validation);
    // The card names the best validation, and the shipped weights are the best validated actor's.
    let best = t.validation.iter().map(|r| r.gain).fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(t.card.validation.as_ref().map(|r| r.gain), Some(best));
    assert_eq!(read(&out.join("policy.bpk")), read(&out.join("checkpoint").join(weave_rl::train::BEST)));
    let csv = std::fs::read_to_string(out.join("validation.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    // An environment without a score cannot be validated: a clear error, not a panic.
    let _ = std::fs::remove_dir_all(&out);
    let mut env = NoScore(Toy::new(small_layout(), 16));
    let err = train(&cfg, &mut [&mut env], &out, &RunInfo::default(), |_| {}, |_| {}).unwrap_err().to_string();
    assert!(err.starts_with("validation:"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}

/// The toy without a validation score.
struct NoScore(Toy);

impl weave_rl::Environment for NoScore {
    fn layout(&self) -> weave_rl::ObsLayout {
        self.0.layout()
    }
    fn episode_steps(&self) -> usize {
        self.0.episode_steps()
    }
    fn reset(&mut self, seed: u64, penetration: f64) -> Result<Vec<f32>, weave_rl::RlError> {
        self.0.reset(seed, penetration)
    }
    fn step(&mut self, action: &[f32]) -> Result<weave_rl::Transition, weave_rl::RlError> {
        self.0.step(action)
    }
}

#[test]
fn an_interrupted_run_resumes_to_the_same_policy() {
    let (whole, split) = (tmp("whole"), tmp("split"));
    let cfg = toy_config(Scope::Local { window: 1 }, 4, 5);
    let t_whole = run(&cfg, &whole, 16);
    let first = run(&toy_config(Scope::Local { window: 1 }, 2, 5), &split, 16);
    assert!(!first.resumed);
    let t_split = run(&cfg, &split, 16);
    assert!(t_split.resumed);
    assert_eq!(without_times(&t_whole), without_times(&t_split));
    assert_eq!(probe_actions(&whole), probe_actions(&split));
    // A checkpoint of other settings is refused, naming the folder.
    let mut other = cfg.clone();
    other.ppo.clip = 0.3;
    let mut env = Toy::new(small_layout(), 16);
    let err = train(&other, &mut [&mut env], &split, &RunInfo::default(), |_| {}, |_| {}).unwrap_err().to_string();
    assert!(err.starts_with("out:"), "{err}");
    for d in [whole, split] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The action-dependent baseline (`ppo.action_baseline`): its net and optimiser travel in the
/// checkpoint (an interrupted run resumes to the same policy), and on the toy env, whose reward
/// has the same gradient in every component, it learns to explain part of the advantages.
#[test]
fn the_action_baseline_resumes_and_learns_the_toys_advantages() {
    let (whole, split) = (tmp("baseline-whole"), tmp("baseline-split"));
    let cfg = |episodes| {
        let mut c = toy_config(Scope::Global, episodes, 5);
        c.ppo.action_baseline = true;
        // The KL stop the baseline was built with: with 0.6 the policy moves further per update
        // and h, fitted to the advantages before it, lags more (median 0.21 on this run).
        c.ppo.target_kl = 0.3;
        c
    };
    let t_whole = run(&cfg(16), &whole, 32);
    run(&cfg(8), &split, 32);
    let t_split = run(&cfg(16), &split, 32);
    assert!(t_split.resumed);
    assert_eq!(without_times(&t_whole), without_times(&t_split));
    assert_eq!(probe_actions(&whole), probe_actions(&split));
    assert!(split.join("checkpoint/baseline.bpk").exists());
    // One value per update (its two episodes repeat it). h lags the policy by an update, so the
    // share swings (negative where the policy overshot the target and the gradient turned);
    // its median over the updates shows that it learns at all (an untrained h gives about 0).
    let mut ev: Vec<f64> =
        t_whole.log.iter().step_by(2).map(|l| l.baseline_ev.expect("logged with the baseline on")).collect();
    ev.sort_by(f64::total_cmp);
    let median = 0.5 * (ev[ev.len() / 2 - 1] + ev[ev.len() / 2]);
    assert!(median > 0.3, "the baseline explains a median {median:.3} of the advantages ({ev:?})");
    // Without it nothing is logged; with a joint ratio it is refused, naming the field.
    let mut joint = cfg(2);
    joint.ppo.ratio = weave_rl::config::RatioKind::Joint;
    let err = joint.validate().unwrap_err().to_string();
    assert!(err.starts_with("ppo.action_baseline"), "{err}");
    for d in [whole, split] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_saved_policy_loads_to_the_same_actions_and_a_tampered_one_is_refused() {
    let out = tmp("save");
    run(&toy_config(Scope::Global, 3, 9), &out, 16);
    let mut p1 = PpoPolicy::load(&out).expect("loads");
    let copy = tmp("save-copy");
    std::fs::create_dir_all(&copy).unwrap();
    for f in ["policy.bpk", "card.json"] {
        std::fs::copy(out.join(f), copy.join(f)).unwrap();
    }
    let mut p2 = PpoPolicy::load(&copy).expect("the copy loads");
    let obs: Vec<f32> = (0..small_layout().obs_len()).map(|i| (i as f32 * 0.37).fract()).collect();
    let a1 = p1.act(&obs);
    assert_eq!(a1.len(), small_layout().action_len());
    assert!(a1.iter().any(|&a| a != 0.0), "trained means are not all zero");
    assert_eq!(a1, p2.act(&obs));
    // A wrong-sized observation gives no action rather than a panic.
    assert!(p1.act(&obs[1..]).is_empty());
    let mut bytes = read(&copy.join("policy.bpk"));
    let k = bytes.len() / 2;
    bytes[k] ^= 0x55;
    std::fs::write(copy.join("policy.bpk"), bytes).unwrap();
    let err = PpoPolicy::load(&copy).err().expect("tampered weights are refused").to_string();
    assert!(err.contains("sha256"), "{err}");
    for d in [out, copy] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn bad_training_settings_name_the_field() {
    let mut cfg = toy_config(Scope::Global, 1, 1);
    cfg.penetrations = vec![1.5];
    assert!(cfg.validate().unwrap_err().to_string().starts_with("penetrations:"));
    let mut cfg = toy_config(Scope::Global, 1, 1);
    cfg.ppo.gamma = 1.5;
    assert!(cfg.validate().unwrap_err().to_string().starts_with("ppo.gamma:"));
    let mut cfg = toy_config(Scope::Global, 0, 1);
    cfg.episodes = 0;
    assert!(cfg.validate().unwrap_err().to_string().starts_with("episodes:"));
    let mut cfg = toy_config(Scope::Global, 1, 1);
    cfg.ppo.noise_bound_margin = -1.0;
    assert!(cfg.validate().unwrap_err().to_string().starts_with("ppo.noise_bound_margin:"));
    let mut cfg = toy_config(Scope::Global, 1, 1);
    cfg.ppo.noise_correlation = 1.0;
    assert!(cfg.validate().unwrap_err().to_string().starts_with("ppo.noise_correlation:"));
    cfg.ppo.noise_correlation = 0.9;
    cfg.ppo.noise_hold_steps = 10;
    assert!(cfg.validate().unwrap_err().to_string().starts_with("ppo.noise_hold_steps:"));
    let mut cfg = toy_config(Scope::Global, 1, 1);
    cfg.ppo.policy_average = 1.0;
    assert!(cfg.validate().unwrap_err().to_string().starts_with("ppo.policy_average:"));
    let mut cfg = toy_config(Scope::Global, 1, 1);
    cfg.nets.tiled_context = 0;
    assert!(cfg.validate().unwrap_err().to_string().starts_with("nets:"));
    let text = "episodes = 3\nbogus = 1\n";
    let err = toml::from_str::<weave_rl::TrainConfig>(text).unwrap_err().to_string();
    assert!(err.contains("bogus"), "{err}");
}

#[test]
fn mirrored_pairs_share_seed_and_share_and_their_advantages_are_half_the_difference() {
    use weave_rl::train::mirror_advantages;
    // Steps both episodes have: (1 - -1) / 2 = 1, (3 - 1) / 2 = 1; the longer tail keeps its own.
    let (mut a1, mut a2) = (vec![1.0, 3.0], vec![-1.0, 1.0, 5.0]);
    mirror_advantages(&mut a1, &mut a2);
    assert_eq!((a1, a2), (vec![1.0, 1.0], vec![-1.0, -1.0, 5.0]));

    let out = tmp("mirrored");
    let mut cfg = toy_config(Scope::Global, 6, 5);
    cfg.ppo.pairing = weave_rl::config::Pairing::Mirrored;
    let t = run(&cfg, &out, 8);
    let cases: Vec<(u64, f64)> = t.log.iter().map(|l| (l.sim_seed, l.penetration)).collect();
    for k in 0..3 {
        assert_eq!(cases[2 * k], cases[2 * k + 1], "pair {k}: {cases:?}");
    }
    assert_ne!(cases[0].0, cases[2].0, "pairs draw their own seeds: {cases:?}");
    // The second episode's noise is the first's negated, not repeated: the returns differ.
    assert_ne!(t.log[0].episode_return, t.log[1].episode_return);
    let _ = std::fs::remove_dir_all(&out);

    let mut odd = toy_config(Scope::Global, 6, 5);
    odd.ppo.pairing = weave_rl::config::Pairing::Mirrored;
    odd.rollouts = 3;
    assert!(odd.validate().unwrap_err().to_string().starts_with("rollouts:"));
}

#[test]
fn gae_bootstraps_the_time_limit_with_the_last_value() {
    // A time limit after three steps: no step is terminal, and V(s_T) = 4 continues the returns.
    // gamma 0.9, lambda 0.8 (gamma lambda = 0.72):
    // step 2: delta = 3 + 0.9 * 4 - 1.5 = 5.1, A = 5.1.
    // step 1: delta = 2 + 0.9 * 1.5 - 1 = 2.35, A = 2.35 + 0.72 * 5.1 = 6.022.
    // step 0: delta = 1 + 0.9 * 1 - 0.5 = 1.4, A = 1.4 + 0.72 * 6.022 = 5.73584.
    let (adv, ret) = gae(&[1.0, 2.0, 3.0], &[0.5, 1.0, 1.5], &[false; 3], 4.0, 0.9, 0.8);
    for (a, w) in adv.iter().zip([5.73584, 6.022, 5.1]) {
        assert!((a - w).abs() < 1e-12, "{adv:?}");
    }
    assert!((ret[2] - 6.6).abs() < 1e-12, "{ret:?}");
    // Treated as terminal, the last step's advantage loses the bootstrap: 3 - 1.5.
    let (terminal, _) = gae(&[1.0, 2.0, 3.0], &[0.5, 1.0, 1.5], &[false, false, true], 4.0, 0.9, 0.8);
    assert!((terminal[2] - 1.5).abs() < 1e-12);
}

#[test]
fn the_critic_fits_a_fixed_rollouts_returns() {
    use burn::prelude::*;
    use rand::SeedableRng;
    use weave_rl::ppo::{update, values, Batch, Rollout, ValueScale};
    use weave_rl::Environment;

    let layout = small_layout();
    let cfg = toy_config(Scope::Global, 1, 3);
    let device = Device::flex().autodiff();
    let mut agent = weave_rl::Agent::seeded(3, Scope::Global, layout, &cfg.nets, true, &device);
    // 128 observations of the toy env; returns that depend on the observation and the time to go.
    let mut env = Toy::new(layout, 128);
    let mut roll = Rollout::default();
    let mut obs = env.reset(11, 0.5).unwrap();
    for t in 0..128 {
        let a = vec![0.0; layout.action_len()];
        roll.to_go.push(1.0 - t as f32 / 128.0);
        roll.log_probs.push(vec![0.0; a.len()]);
        roll.actions.push(a.clone());
        roll.rewards.push(0.0);
        roll.dones.push(false);
        roll.terms.push([0.0; 3]);
        roll.obs.push(std::mem::replace(&mut obs, env.step(&a).unwrap().observation));
    }
    let returns: Vec<f64> = roll
        .obs
        .iter()
        .zip(&roll.to_go)
        .map(|(o, &g)| 4.0 * (o[..6].iter().map(|&x| f64::from(x)).sum::<f64>() / 6.0 - 0.5) + f64::from(g))
        .collect();
    let zeros = vec![0.0; returns.len()];
    let batch = Batch {
        rollout: &roll,
        advantages: &zeros,
        returns: &returns,
        value_norm: ValueScale::IDENTITY,
        log_std_shift: 0.0,
    };
    let (mut oa, mut oc) = (burn::optim::AdamConfig::new().init(), burn::optim::AdamConfig::new().init());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    for _ in 0..40 {
        update(&mut agent, (&mut oa, &mut oc), None, &batch, &cfg.ppo, 1.0, &mut rng, &device);
    }
    let v = values(&agent, &roll.obs, &roll.to_go, ValueScale::IDENTITY, &device);
    let ev = weave_rl::explained_variance(&returns, &v);
    assert!(ev > 0.9, "explained variance {ev}");
}
