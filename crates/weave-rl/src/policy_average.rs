//! Iterate averaging of the actor (`ppo.policy_average`): an exponential moving average of the
//! actor's parameters over the updates, the policy that validation scores and the folder ships,
//! while the rollouts keep drawing from the live actor.
//!
//! Near its optimum a policy-gradient step is mostly noise: each update's estimate of the
//! gradient carries the other 299 components' exploration in every cell's advantage, so the
//! live parameters wander about the optimum with a spread set by the learning rate. The average
//! of the iterates (Polyak and Juditsky's averaging, here exponential so that it forgets the
//! early iterates) keeps the drift and cancels much of the wander.

use std::collections::VecDeque;

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::prelude::*;

use crate::nets::Actor;

/// Every float parameter of a module, flattened, in the order the module visits them.
struct Collect {
    params: VecDeque<Tensor<1>>,
}

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.params.push_back(param.val().detach().reshape([-1]));
    }
}

/// Each parameter replaced by `keep` x itself + (1 - keep) x the live one at the same place (two
/// actors of one architecture visit their parameters in the same order; the average's ids are
/// its own, since a loaded checkpoint's ids need not be the live actor's).
struct Blend {
    live: VecDeque<Tensor<1>>,
    keep: f64,
}

impl ModuleMapper for Blend {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let live = self.live.pop_front().expect("the average and the live actor share one architecture");
        let keep = self.keep;
        param.map(|avg| {
            let shape = avg.shape();
            assert_eq!(shape.num_elements(), live.shape().num_elements(), "parameters of one architecture");
            avg.detach().mul_scalar(keep).add(live.reshape(shape).mul_scalar(1.0 - keep))
        })
    }
}

/// The average after `updates` updates (counting the one just made), given the average before
/// it (None before the first) and the live actor: the weight of the old average is
/// min(`decay`, (n - 1) / n), so that the first update's actor starts it and the early average
/// is the plain mean of the iterates so far, as an exponential average with its start debiased.
pub fn average(before: Option<Actor>, live: &Actor, decay: f64, updates: usize) -> Actor {
    let Some(avg) = before else {
        return live.clone();
    };
    let n = updates.max(1) as f64;
    let keep = decay.min((n - 1.0) / n);
    let mut c = Collect { params: VecDeque::new() };
    live.visit(&mut c);
    avg.map(&mut Blend { live: c.params, keep })
}
