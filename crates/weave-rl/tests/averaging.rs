//! The running average of the actor (`ppo.policy_average`): the mean of the parameters, its
//! debiased start, and a training with it that resumes exactly and ships the average.

mod common;

use std::path::Path;

use burn::module::{Module, ModuleVisitor, Param};
use burn::prelude::*;
use common::{probe_actions, small_layout, toy_config, Toy};
use weave_rl::policy_average::average;
use weave_rl::{train, RunInfo, Scope};

/// Every float parameter of a module, flattened, in visiting order.
struct Flat(Vec<f32>);

impl ModuleVisitor for Flat {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.0.extend(weave_rl::agent::to_vec(param.val().reshape([-1])));
    }
}

fn flat<M: Module>(m: &M) -> Vec<f32> {
    let mut f = Flat(Vec::new());
    m.visit(&mut f);
    f.0
}

#[test]
fn the_average_weighs_the_old_mean_by_the_decay_after_a_debiased_start() {
    let device = Device::flex();
    let mut cfg = toy_config(Scope::Global, 1, 3);
    let a = weave_rl::Agent::seeded(1, Scope::Global, small_layout(), &cfg.nets, true, &device);
    cfg.nets.init_log_std = -2.0;
    let b = a.seeded_actor_shape(2, &cfg.nets, &device);
    let (fa, fb) = (flat(&a.actor), flat(&b));
    assert_eq!(fa.len(), fb.len());
    assert!(fa.iter().zip(&fb).any(|(x, y)| x != y), "two seeds give two actors");
    // The first update's actor starts the average.
    assert_eq!(flat(&average(None, &b, 0.95, 1)), fb);
    // After two updates the plain mean of the two (the decay is not reached yet), after a hundred
    // the decay's weight.
    for (updates, keep) in [(2, 0.5), (100, 0.95)] {
        let avg = flat(&average(Some(a.actor.clone()), &b, 0.95, updates));
        for ((m, x), y) in avg.iter().zip(&fa).zip(&fb) {
            let want = keep * x + (1.0 - keep) * y;
            assert!((m - want).abs() < 1e-6, "after {updates} updates {m} where {want}");
        }
    }
    // The log-std too: -1 and -2 average to -1.5.
    let avg = average(Some(a.actor.clone()), &b, 0.95, 2);
    let log_std = weave_rl::agent::to_vec(a.log_std(&avg));
    assert!(log_std.iter().all(|v| (v + 1.5).abs() < 1e-6), "{log_std:?}");
}

fn run(cfg: &weave_rl::TrainConfig, out: &Path) -> weave_rl::Trained {
    let (mut a, mut b) = (Toy::new(small_layout(), 16), Toy::new(small_layout(), 16));
    train(cfg, &mut [&mut a, &mut b], out, &RunInfo::default(), |_| {}, |_| {}).expect("training runs")
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("weave-rl-avg-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn a_run_with_the_average_resumes_exactly_and_ships_the_average_not_the_live_actor() {
    let (whole, split, live) = (tmp("whole"), tmp("split"), tmp("live"));
    let cfg = |episodes, decay| {
        let mut c = toy_config(Scope::Global, episodes, 5);
        c.ppo.policy_average = decay;
        c
    };
    run(&cfg(8, 0.9), &whole);
    run(&cfg(4, 0.9), &split);
    run(&cfg(8, 0.9), &split);
    assert_eq!(probe_actions(&whole), probe_actions(&split));
    assert!(whole.join("checkpoint/averaged_actor.bpk").exists());
    // The same run without the average: the live actors are the same (the average does not feed
    // back into the rollouts), the shipped policies differ.
    run(&cfg(8, 0.0), &live);
    let read = |p: &Path| std::fs::read(p).unwrap();
    let device = Device::flex();
    let agent = weave_rl::Agent::seeded(5, Scope::Global, small_layout(), &cfg(8, 0.0).nets, true, &device);
    let load = |p: &Path| flat(&weave_rl::store::load_module(agent.actor.clone(), read(p), p).expect("actor loads"));
    assert_eq!(load(&whole.join("checkpoint/actor.bpk")), load(&live.join("checkpoint/actor.bpk")));
    assert_ne!(probe_actions(&whole), probe_actions(&live));
    for d in [whole, split, live] {
        let _ = std::fs::remove_dir_all(d);
    }
}
