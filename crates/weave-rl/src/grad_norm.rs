//! Global gradient-norm clipping: every gradient of a net scaled by one factor so that their
//! norm over all the net's parameters together is at most a bound.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::prelude::*;

use crate::agent::to_vec;

/// Sum of the squared gradients of a module's float parameters.
struct SquaredNorm<'a> {
    grads: &'a GradientsParams,
    sum: f64,
}

impl ModuleVisitor for SquaredNorm<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.grads.get::<D>(param.id) {
            self.sum += f64::from(to_vec(g.square().sum())[0]);
        }
    }
}

/// Every gradient of a module's float parameters scaled by `factor`.
struct Scale<'a> {
    grads: &'a mut GradientsParams,
    factor: f64,
}

impl ModuleVisitor for Scale<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.grads.remove::<D>(param.id) {
            self.grads.register::<D>(param.id, g.mul_scalar(self.factor));
        }
    }
}

/// Clip the gradients of `module` to the global norm `max_norm`; returns the norm before.
pub fn clip_global_norm<M: Module>(grads: &mut GradientsParams, module: &M, max_norm: f64) -> f64 {
    let mut n = SquaredNorm { grads, sum: 0.0 };
    module.visit(&mut n);
    let norm = n.sum.sqrt();
    if norm > max_norm && norm.is_finite() {
        module.visit(&mut Scale { grads, factor: max_norm / norm });
    }
    norm
}
