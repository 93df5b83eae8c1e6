//! A synthetic upper-level environment with a known optimum, shaped like the real one: 3 lanes
//! of 20 cells, 5 past steps of 3 features per cell, 5 action components per cell (300 in all),
//! no simulator.
//!
//! Each cell c (lane l, index i) has a state d_c(t) in [0, 1], a travelling wave per lane on a
//! peak that builds and falls over the episode's T steps, plus noise:
//!
//!   d_c(t) = clamp(m(t) + 0.35 sin(2 pi (i / 20 + phi_l) - omega_l t) + 0.05 n, 0, 1),
//!   m(t)   = 0.35 + 0.3 sin(pi t / T)
//!
//! with phases phi_l and speeds omega_l drawn per episode. The observation holds, per cell and
//! past step, (d, 0.1 + 0.5 d, 1 - d) in the real observation's order (occupancy, count, speed)
//! and the "penetration" of the episode last. The optimal action of cell c, component j, depends
//! on the cell's own state and on its neighbours' on the lane:
//!
//!   a*_{c,j} = clamp(b_j + k_j (d_c - 1/2) + m_j (d_{c+1} - d_{c-1}), -0.9, 0.9)
//!
//! and the loss of an action couples neighbouring cells, so that it does not separate per cell:
//!
//!   L(a, t) = mean_{c,j} (a_{c,j} - a*_{c,j})^2
//!             + mean_{(c, c+1) on a lane, j} ((a_{c,j} - a_{c+1,j}) - (a*_{c,j} - a*_{c+1,j}))^2
//!
//! An action reaches the reward over the next D steps, as a change of the MPC weights reaches the
//! flow and the misses over the next tens of seconds (D = `delay`, 5 by default; 1: at once):
//!
//!   r_t = -alpha (1/D) sum_{k=0}^{D-1} L(a_{t-k}, t-k) - beta mean_c d_c + sigma e,   e ~ N(0, 1), shared by all cells
//!
//! The losses do not interact, so the optimum stays a*(s_t); the credit of an action spans D steps.
//! Without the delay the env would favour a short credit horizon by construction (a new noise
//! draw every step with GAE lambda 0 closes the most of its gap there, and the least with D = 5:
//! docs/notes/2026-12-24-trainer-bound-and-delay.md).
//!
//! (e = sqrt(rho) e_seed + sqrt(1 - rho) e_own: a share rho = `common_noise` of it is drawn from
//! the episode's seed, the rest from the instance's own stream)
//!
//! The level term -beta mean_c d_c does not depend on the action: as the real reward's speed and
//! flow terms follow the demand, the return's level follows the peak, and a critic that does not
//! track it leaves the advantages with the level's spread (beta = 5: the level moves by about 1.5
//! per step over the episode, three times the noise).
//!
//! with a = clip(action, -1, 1). Action 0 is far from the optimum (the offsets b_j), the constant
//! best action closes only part of the gap (the state terms carry the rest), and sigma = 0.5 is
//! the spread of the real reward per step, which its miss term dominates (-2 per miss at about
//! 0.07 misses per 1-s step at 60 %: 2 sqrt(0.07) = 0.53).

#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use weave_rl::{Environment, ObsLayout, RlError, Transition};

pub const LANES: usize = 3;
pub const CELLS_PER_LANE: usize = 20;
pub const DEPTH: usize = 5;
pub const PER_CELL: usize = 5;
const B: [f32; PER_CELL] = [0.3, -0.3, 0.3, 0.3, -0.3];
const K: [f32; PER_CELL] = [1.0, -0.8, 0.6, -1.0, 0.8];
const M: [f32; PER_CELL] = [0.6, 0.4, -0.6, 0.0, 0.5];

pub struct Synthetic {
    pub steps: usize,
    /// Reward weight alpha and noise sigma.
    pub alpha: f64,
    pub sigma: f64,
    /// Weight of the action-independent level term.
    pub beta: f64,
    /// Share of the noise's variance that episodes of the same seed share (0.5; 1: all of it,
    /// as the states; 0: every instance draws its own). Two simulations of one seed with
    /// different weights part as their traffic does, so the real reward's noise is only partly
    /// common to a mirrored pair; a share below 1 keeps the synthetic env from handing the
    /// pairing a noise that cancels exactly.
    pub common_noise: f64,
    /// Which instance this is (its own noise stream, with `common_noise` < 1).
    pub instance: u64,
    /// The bound the reward clips actions to (1, as the real action's).
    pub clip: f32,
    /// The reward takes tanh of the action instead of clipping it (false; `WEAVE_SYNTH_SQUASH`
    /// set: true): what a squashed Gaussian policy would give, as a diagnostic of the bound.
    pub squash: bool,
    /// Observe the features centred and scaled ((x - 1/2) / 0.3 for d and 1 - d, (x - 0.35) / 0.15
    /// for the count) instead of raw (false; `WEAVE_SYNTH_CENTRED` set: true): a diagnostic of the
    /// observation's scale.
    pub centred: bool,
    /// Observe, in place of the two redundant features (both affine in d), the cell's difference
    /// to its lane neighbours, 3 (d_(c+1) - d_(c-1)), and to its previous frame, 3 (d(t) - d(t-1))
    /// (false; `WEAVE_SYNTH_DIFFS` set: true): a diagnostic of the input's conditioning, since
    /// neighbouring cells and frames correlate at about 0.95 and the differences the optimum
    /// reads are directions of small variance.
    pub diffs: bool,
    /// Steps over which an action's loss reaches the reward (5; 1: at once; `WEAVE_SYNTH_DELAY`).
    /// The reward of step t carries the mean loss of the actions of steps t - D + 1 ... t, each
    /// of its own state.
    pub delay: usize,
    /// The losses of the last `delay` actions, newest first.
    pending: Vec<f64>,
    t: usize,
    rng: ChaCha8Rng,
    own_rng: ChaCha8Rng,
    phase: [f32; LANES],
    omega: [f32; LANES],
    pen: f32,
    /// Past states, newest first: DEPTH frames of cells.
    history: Vec<Vec<f32>>,
    /// The episode's noiseless return of the action terms so far (its validation score).
    score: f64,
}

impl Synthetic {
    pub fn new(steps: usize) -> Self {
        Self {
            steps,
            alpha: 10.0,
            sigma: 0.5,
            beta: 5.0,
            common_noise: 0.5,
            instance: 0,
            clip: 1.0,
            // Read here so that every instance (training, validation, evaluation) agrees.
            centred: std::env::var_os("WEAVE_SYNTH_CENTRED").is_some(),
            diffs: std::env::var_os("WEAVE_SYNTH_DIFFS").is_some(),
            squash: std::env::var_os("WEAVE_SYNTH_SQUASH").is_some(),
            delay: std::env::var("WEAVE_SYNTH_DELAY")
                .ok()
                .map_or(5, |v| v.parse().expect("WEAVE_SYNTH_DELAY: a step count")),
            pending: Vec::new(),
            t: 0,
            rng: ChaCha8Rng::seed_from_u64(0),
            own_rng: ChaCha8Rng::seed_from_u64(0),
            phase: [0.0; LANES],
            omega: [0.0; LANES],
            pen: 0.0,
            history: Vec::new(),
            score: 0.0,
        }
    }

    pub fn layout() -> ObsLayout {
        ObsLayout { lanes: LANES, cells_per_lane: CELLS_PER_LANE, depth: DEPTH, per_cell: PER_CELL }
    }

    fn state(&mut self) -> Vec<f32> {
        let t = self.t as f32;
        let peak = 0.35 + 0.3 * (std::f32::consts::PI * t / self.steps.max(1) as f32).sin();
        let mut d = Vec::with_capacity(LANES * CELLS_PER_LANE);
        for l in 0..LANES {
            for i in 0..CELLS_PER_LANE {
                let n: f32 = self.rng.sample(StandardNormal);
                let x = i as f32 / CELLS_PER_LANE as f32 + self.phase[l];
                let v = peak + 0.35 * (std::f32::consts::TAU * x - self.omega[l] * t).sin() + 0.05 * n;
                d.push(v.clamp(0.0, 1.0));
            }
        }
        d
    }

    fn observation(&self) -> Vec<f32> {
        let n = LANES * CELLS_PER_LANE;
        let mut o = vec![0.0f32; 3 * n * DEPTH + 1];
        for (h, frame) in self.history.iter().enumerate() {
            for (c, &d) in frame.iter().enumerate() {
                let features = if self.diffs {
                    let (l, i) = (c / CELLS_PER_LANE, c % CELLS_PER_LANE);
                    let at = |j: isize| {
                        let j = if (0..CELLS_PER_LANE as isize).contains(&j) { j as usize } else { i };
                        frame[l * CELLS_PER_LANE + j]
                    };
                    let older = self.history.get(h + 1).map_or(d, |f| f[c]);
                    [d, 3.0 * (at(i as isize + 1) - at(i as isize - 1)), 3.0 * (d - older)]
                } else if self.centred {
                    [(d - 0.5) / 0.3, (0.5 * d - 0.25) / 0.15, (0.5 - d) / 0.3]
                } else {
                    [d, 0.1 + 0.5 * d, 1.0 - d]
                };
                for (f, v) in features.into_iter().enumerate() {
                    o[(f * n + c) * DEPTH + h] = v;
                }
            }
        }
        o[3 * n * DEPTH] = self.pen;
        o
    }

    /// The optimal action of the current state.
    pub fn optimum(&self) -> Vec<f32> {
        let d = &self.history[0];
        let mut a = Vec::with_capacity(d.len() * PER_CELL);
        for l in 0..LANES {
            for i in 0..CELLS_PER_LANE {
                let at = |k: isize| {
                    let j = i as isize + k;
                    if (0..CELLS_PER_LANE as isize).contains(&j) {
                        d[l * CELLS_PER_LANE + j as usize]
                    } else {
                        d[l * CELLS_PER_LANE + i]
                    }
                };
                for j in 0..PER_CELL {
                    a.push((B[j] + K[j] * (at(0) - 0.5) + M[j] * (at(1) - at(-1))).clamp(-0.9, 0.9));
                }
            }
        }
        a
    }

    /// The noiseless reward of `action` in the current state.
    pub fn loss(&self, action: &[f32]) -> f64 {
        let opt = self.optimum();
        let a: Vec<f32> = if self.squash {
            action.iter().map(|x| x.tanh()).collect()
        } else {
            action.iter().map(|x| x.clamp(-self.clip, self.clip)).collect()
        };
        let own = a.iter().zip(&opt).map(|(x, y)| f64::from(x - y).powi(2)).sum::<f64>() / a.len() as f64;
        let (mut pair, mut pairs) = (0.0, 0usize);
        for l in 0..LANES {
            for i in 0..CELLS_PER_LANE - 1 {
                for j in 0..PER_CELL {
                    let k0 = (l * CELLS_PER_LANE + i) * PER_CELL + j;
                    let k1 = k0 + PER_CELL;
                    pair += f64::from((a[k0] - a[k1]) - (opt[k0] - opt[k1])).powi(2);
                    pairs += 1;
                }
            }
        }
        own + pair / pairs as f64
    }
}

/// A factor on the waves' speeds (1; `WEAVE_SYNTH_OMEGA`): 0 stills the waves, so that a held
/// noise draw meets the same optimum over its hold (apart from the peak's slow level and the
/// cells' own noise), a diagnostic of the hold's blur.
fn omega_scale() -> f32 {
    std::env::var("WEAVE_SYNTH_OMEGA").ok().map_or(1.0, |v| v.parse().expect("WEAVE_SYNTH_OMEGA: a number"))
}

impl Environment for Synthetic {
    fn layout(&self) -> ObsLayout {
        Self::layout()
    }

    fn score(&self) -> Option<f64> {
        Some(self.score)
    }

    fn episode_steps(&self) -> usize {
        self.steps
    }

    fn reset(&mut self, seed: u64, penetration: f64) -> Result<Vec<f32>, RlError> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.own_rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (self.instance + 1));
        self.t = 0;
        self.score = 0.0;
        self.pending.clear();
        self.pen = penetration as f32;
        for l in 0..LANES {
            self.phase[l] = self.rng.random_range(0.0..1.0);
            self.omega[l] = self.rng.random_range(0.05..0.25) * omega_scale();
        }
        let first = self.state();
        self.history = vec![first; DEPTH];
        Ok(self.observation())
    }

    fn step(&mut self, action: &[f32]) -> Result<Transition, RlError> {
        let common: f64 = self.rng.sample(StandardNormal);
        let own: f64 = self.own_rng.sample(StandardNormal);
        let noise = self.common_noise.sqrt() * common + (1.0 - self.common_noise).sqrt() * own;
        let d = &self.history[0];
        let level = d.iter().map(|&x| f64::from(x)).sum::<f64>() / d.len() as f64;
        let loss = self.loss(action);
        self.score -= self.alpha * loss;
        self.pending.insert(0, loss);
        self.pending.truncate(self.delay.max(1));
        let felt = self.pending.iter().sum::<f64>() / self.delay.max(1) as f64;
        let reward = -self.alpha * felt - self.beta * level + self.sigma * noise;
        self.t += 1;
        let next = self.state();
        self.history.insert(0, next);
        self.history.truncate(DEPTH);
        Ok(Transition {
            observation: self.observation(),
            reward,
            terms: [reward, 0.0, 0.0],
            done: self.t >= self.steps,
        })
    }
}

/// The noiseless return of `act` (observation -> action) over the episodes of `seeds`, and of
/// action 0 and of the optimum on the same episodes.
pub fn evaluate(seeds: &[u64], steps: usize, mut act: impl FnMut(&[f32]) -> Vec<f32>) -> (f64, f64, f64) {
    let (mut policy, mut zero, mut best) = (0.0, 0.0, 0.0);
    for &s in seeds {
        let mut env = Synthetic::new(steps);
        let mut obs = env.reset(s, 0.6).unwrap();
        for _ in 0..steps {
            let a = act(&obs);
            policy -= env.alpha * env.loss(&a);
            zero -= env.alpha * env.loss(&vec![0.0; a.len()]);
            best -= env.alpha * env.loss(&env.optimum());
            obs = env.step(&a).unwrap().observation;
        }
    }
    let n = seeds.len() as f64;
    (policy / n, zero / n, best / n)
}

/// Least-squares coefficients (offset, own-state slope, neighbour slope) per action component of
/// `act` on the states of `seeds`: a_{c,j} ~ b_j + k_j (d_c - 1/2) + m_j (d_{c+1} - d_{c-1}), over
/// the cells whose optimum is inside the clamp (|a*| < 0.9), so that the optimum's own fit gives
/// back (B, K, M). The trained policy's coefficients beside those say which part of the optimum
/// it has learnt.
pub fn decompose(seeds: &[u64], steps: usize, mut act: impl FnMut(&[f32]) -> Vec<f32>) -> Vec<[f64; 3]> {
    // Normal equations per component: X^T X and X^T y with x = (1, own, neighbour).
    let mut xtx = [[[0.0f64; 3]; 3]; PER_CELL];
    let mut xty = [[0.0f64; 3]; PER_CELL];
    for &s in seeds {
        let mut env = Synthetic::new(steps);
        let mut obs = env.reset(s, 0.6).unwrap();
        for _ in 0..steps {
            let a = act(&obs);
            let opt = env.optimum();
            let d = &env.history[0];
            for l in 0..LANES {
                for i in 1..CELLS_PER_LANE - 1 {
                    let c = l * CELLS_PER_LANE + i;
                    let x = [1.0, f64::from(d[c] - 0.5), f64::from(d[c + 1] - d[c - 1])];
                    for j in 0..PER_CELL {
                        if opt[c * PER_CELL + j].abs() >= 0.9 {
                            continue;
                        }
                        let y = f64::from(a[c * PER_CELL + j]);
                        for p in 0..3 {
                            xty[j][p] += x[p] * y;
                            for q in 0..3 {
                                xtx[j][p][q] += x[p] * x[q];
                            }
                        }
                    }
                }
            }
            obs = env.step(&a).unwrap().observation;
        }
    }
    (0..PER_CELL).map(|j| solve3(xtx[j], xty[j])).collect()
}

/// The optimum's coefficients (B, K, M) per component.
pub fn optimum_coefficients() -> Vec<[f64; 3]> {
    (0..PER_CELL).map(|j| [f64::from(B[j]), f64::from(K[j]), f64::from(M[j])]).collect()
}

/// x with a x = b (Gaussian elimination with partial pivoting).
#[allow(clippy::needless_range_loop)]
fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> [f64; 3] {
    for k in 0..3 {
        let p = (k..3).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs())).unwrap();
        a.swap(k, p);
        b.swap(k, p);
        for i in k + 1..3 {
            let f = a[i][k] / a[k][k];
            for q in k..3 {
                a[i][q] -= f * a[k][q];
            }
            b[i] -= f * b[k];
        }
    }
    let mut x = [0.0; 3];
    for k in (0..3).rev() {
        x[k] = (b[k] - (k + 1..3).map(|q| a[k][q] * x[q]).sum::<f64>()) / a[k][k];
    }
    x
}
