//! Graph isomorphism network (Xu et al., 2019) on the absolute positions, as in Pishgu.
//!
//! h_i = MLP((1 + eps) x_i + sum_{j != i} x_j) over the present nodes of the complete graph,
//! with x_i the node's observed absolute positions (T_in x 2, flattened) and eps learned.
//! The (1 + eps) self term keeps the node's own trajectory distinct from the sum of the others.

use burn::module::Param;
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

#[derive(Module, Debug)]
pub struct Gin {
    pub(crate) eps: Param<Tensor<1>>,
    pub(crate) l1: Linear,
    pub(crate) l2: Linear,
}

impl Gin {
    pub fn new(d_in: usize, h: usize, device: &Device) -> Self {
        Self {
            eps: Param::from_tensor(Tensor::zeros([1], device)),
            l1: LinearConfig::new(d_in, h).init(device),
            l2: LinearConfig::new(h, h).init(device),
        }
    }

    /// x [B, K, D], sum_adj [B, K, K] (1 on every pair of present nodes, self included),
    /// mask [B, K] -> [B, K, H], zero on absent nodes.
    pub fn forward(&self, x: Tensor<3>, sum_adj: Tensor<3>, mask: Tensor<2>) -> Tensor<3> {
        let eps = self.eps.val().unsqueeze_dim::<2>(0).unsqueeze_dim::<3>(0);
        let agg = sum_adj.matmul(x.clone()) + x * eps;
        let h = relu(self.l2.forward(relu(self.l1.forward(agg))));
        h * mask.unsqueeze_dim::<3>(2)
    }
}
