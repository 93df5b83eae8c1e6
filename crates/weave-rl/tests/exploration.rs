//! The exploration noise of the rollouts: the update reads the densities the rollout drew with
//! (the bound's taper, the autoregressive noise), and the autoregressive noise's statistics.

mod common;

use common::{small_layout, toy_config, Toy};
use weave_rl::Scope;

#[test]
fn the_update_reads_the_rollouts_own_log_densities_with_and_without_the_taper() {
    // The ratio of every sample is 1 under the policy that drew it: the update's log densities
    // (the taper's offsets and the autoregressive noise's conditioning included) equal the
    // rollout's, on a shuffled minibatch of two episodes one after the other (so that a sample's
    // previous step is found across the shuffle and never across an episode's start). Not a
    // learning test: a mismatch can still learn the toy (its gradient keeps its sign), but its
    // ratios start off 1 and clip.
    use burn::prelude::Device;
    use rand::seq::SliceRandom;
    use rand::SeedableRng;
    use weave_rl::rollout::{run_episode, EpisodePlan, Exploration};
    for (margin, correlation) in [(0.0, 0.0), (2.0, 0.0), (0.0, 0.8), (2.0, 0.8)] {
        let device = Device::flex();
        let layout = small_layout();
        let mut cfg = toy_config(Scope::Global, 1, 3);
        // A spread of 1 (log-std 0): the bound lies within two spreads of every mean, so the
        // taper narrows every component.
        cfg.nets.init_log_std = 0.0;
        let agent = weave_rl::Agent::new(Scope::Global, layout, &cfg.nets, true, &device);
        let mut roll = weave_rl::ppo::Rollout::default();
        for (episode, seed) in [(0, 9u64), (1, 10)] {
            let mut env = Toy::new(layout, 12);
            let plan = EpisodePlan {
                episode,
                sim_seed: 5,
                penetration: 0.6,
                noise: rand_chacha::ChaCha8Rng::seed_from_u64(seed),
                mirror: false,
                log_std_shift: 0.0,
            };
            let explore = Exploration { hold_steps: 1, bound_margin: margin, correlation };
            roll.append(&run_episode(&mut env, &agent, plan, explore, 2, &mut |_| {}).unwrap().roll);
        }
        assert_eq!(roll.log_std_offsets.len(), if margin > 0.0 { roll.obs.len() } else { 0 });
        if margin > 0.0 {
            assert!(roll.log_std_offsets.iter().flatten().all(|&o| o < 0.0));
        }
        let mut mb: Vec<usize> = (0..roll.obs.len()).collect();
        mb.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(4));
        let (logp, _) = weave_rl::ppo::log_densities(&agent, &roll, &mb, 0.0, correlation, &device);
        let ours = weave_rl::agent::to_vec(logp);
        let theirs: Vec<f32> = mb.iter().flat_map(|&i| roll.log_probs[i].iter().copied()).collect();
        assert_eq!(ours.len(), theirs.len());
        for (a, b) in ours.iter().zip(&theirs) {
            assert!((a - b).abs() < 1e-4, "margin {margin}, rho {correlation}: {a} against the rollout's {b}");
        }
        // Read without the conditioning, the autoregressive rollout's densities differ: the
        // check above can fail.
        if correlation > 0.0 {
            let (plain, _) = weave_rl::ppo::log_densities(&agent, &roll, &mb, 0.0, 0.0, &device);
            let plain = weave_rl::agent::to_vec(plain);
            let off = plain.iter().zip(&theirs).filter(|(a, b)| (*a - *b).abs() > 1e-3).count();
            assert!(off > plain.len() / 2, "only {off} of {} densities differ unconditioned", plain.len());
        }
    }
}

#[test]
fn the_autoregressive_noise_has_unit_spread_and_the_set_correlation() {
    // u_t = rho u_(t-1) + sqrt(1 - rho^2) eta_t: every component's marginal spread stays 1 and
    // its lag-1 correlation is rho (a long episode of the toy, all components pooled).
    use burn::prelude::Device;
    use rand::SeedableRng;
    use weave_rl::rollout::{run_episode, EpisodePlan, Exploration};
    let device = Device::flex();
    let layout = small_layout();
    let cfg = toy_config(Scope::Global, 1, 3);
    let agent = weave_rl::Agent::new(Scope::Global, layout, &cfg.nets, true, &device);
    let mut env = Toy::new(layout, 400);
    let plan = EpisodePlan {
        episode: 0,
        sim_seed: 5,
        penetration: 0.6,
        noise: rand_chacha::ChaCha8Rng::seed_from_u64(2),
        mirror: false,
        log_std_shift: 0.0,
    };
    let rho = 0.8;
    let explore = Exploration { hold_steps: 1, bound_margin: 0.0, correlation: rho };
    let u = run_episode(&mut env, &agent, plan, explore, 1, &mut |_| {}).unwrap().roll.noise;
    let (mut var, mut cov, mut n) = (0.0, 0.0, 0.0);
    for t in 1..u.len() {
        for (now, before) in u[t].iter().zip(&u[t - 1]) {
            var += f64::from(*now).powi(2);
            cov += f64::from(now * before);
            n += 1.0;
        }
    }
    let (var, corr) = (var / n, cov / var);
    assert!((var - 1.0).abs() < 0.1, "marginal variance {var}");
    assert!((corr - rho).abs() < 0.05, "lag-1 correlation {corr}");
}
