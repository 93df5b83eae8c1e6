//! The input convolution, split by what its channels depend on.
//!
//! The C = F + H_g + H input channels of a node at step t are its features x_t (F, vary with
//! node and step), the graph branch G_t of its scene (H_g, the same on every node of a scene)
//! and its GIN embedding h (H, the same on every step). With W_k the weights of tap k (applied
//! to step t + k - 1) split into those three blocks,
//!
//!   y_t = b + sum_k Wx_k x_{t+k-1} + sum_k Wg_k G_{t+k-1} + sum_{k valid at t} Wh_k h,
//!
//! so the graph part is computed once per scene and step and the GIN part once per node and
//! tap (3 products of [N, H] instead of one per step): 2.5 times fewer multiply-adds than the
//! convolution over all channels, and the [N T_in, C] input is never assembled.

use ndarray::Array2;

use super::layers::{Conv3, Dense};

pub(crate) struct InputConv {
    feats: Conv3,
    graph: Option<Conv3>,
    gin: [Dense; 3],
}

impl InputConv {
    /// The convolution `c` over [features (f), graph branch (hg), GIN (h)].
    pub(crate) fn new(c: &Conv3, f: usize, hg: usize, h: usize) -> Self {
        let gin = std::array::from_fn(|k| Dense::from_matrix(c.tap(k, f + hg, f + hg + h), None));
        Self { feats: c.channels(0, f, true), graph: (hg > 0).then(|| c.channels(f, f + hg, false)), gin }
    }

    /// feats [N T_in, F], graph [B T_in, H_g] (rows of a scene's steps, scenes in order), gin
    /// [N, H], nodes per scene -> [N T_in, C_out] (before the activation).
    pub(crate) fn forward(
        &self,
        feats: &Array2<f32>,
        graph: Option<&Array2<f32>>,
        gin: &Array2<f32>,
        nodes: &[usize],
        t_in: usize,
    ) -> Array2<f32> {
        let mut y = self.feats.forward(feats.view(), t_in);
        let c_out = y.ncols();
        let ys = y.as_slice_mut().expect("owned");
        if let (Some(conv), Some(g)) = (&self.graph, graph) {
            let yg = conv.forward(g.view(), t_in);
            let yg = yg.as_slice().expect("owned");
            let mut node = 0;
            for (b, &n) in nodes.iter().enumerate() {
                let scene = &yg[b * t_in * c_out..(b + 1) * t_in * c_out];
                for steps in ys[node * t_in * c_out..(node + n) * t_in * c_out].chunks_exact_mut(t_in * c_out) {
                    steps.iter_mut().zip(scene).for_each(|(y, g)| *y += g);
                }
                node += n;
            }
        }
        let taps: Vec<Array2<f32>> = self.gin.iter().map(|d| d.forward(gin.view())).collect();
        let taps: Vec<&[f32]> = taps.iter().map(|t| t.as_slice().expect("owned")).collect();
        for (r, row) in ys.chunks_exact_mut(c_out).enumerate() {
            let (node, t) = (r / t_in, r % t_in);
            let at = node * c_out..(node + 1) * c_out;
            for (k, tap) in taps.iter().enumerate() {
                // Tap k reads step t + k - 1: it exists for 0 < t + k <= t_in.
                if (1..=t_in).contains(&(t + k)) {
                    row.iter_mut().zip(&tap[at.clone()]).for_each(|(y, v)| *y += v);
                }
            }
        }
        y
    }
}
