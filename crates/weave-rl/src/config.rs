//! Settings of the PPO upper level, with their defaults and `validate()`.

use serde::{Deserialize, Serialize};

use crate::error::RlError;
pub use crate::net_config::{Activation, ActorHead, NetConfig};
pub use crate::scope::{Scope, DEFAULT_WINDOW};

/// The critic's loss on the (normalised) returns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CriticLoss {
    /// mean |V - R| (the paper's): its gradient has the same size whatever the error, so with
    /// Adam the output moves by about the learning rate per step and never catches up.
    Absolute,
    /// mean (V - R)^2 / 2.
    Squared,
    /// Huber with threshold `huber_delta` (the default): squared near the target, linear beyond.
    #[default]
    Huber,
}

/// Which probability ratio the clipped surrogate uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RatioKind {
    /// One ratio of the whole 300-dimensional action (the paper's): its log is a sum of 300
    /// per-dimension terms, so noise alone moves it out of the clip range.
    Joint,
    /// One ratio per cell (its own action components), clipped per cell and averaged, as
    /// multi-agent PPO does for agents that share one reward (the default).
    #[default]
    PerCell,
}

/// How the episodes of an update explore.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pairing {
    /// Every episode its own simulation seed, CAV share and noise.
    Independent,
    /// Episodes in pairs (the default): the second of a pair runs the first's simulation seed
    /// and CAV share with the first's noise negated (antithetic sampling on common random
    /// numbers), and at every step both advantages are replaced by half their difference,
    /// +-(A_1 - A_2) / 2. What the two episodes share (the arrivals, the demand's level, the
    /// reward's noise as far as the traffic does not part) cancels from the advantages, and the
    /// policy gradient at the mean is the same estimate as from the two raw advantages while the
    /// two runs see the same states (the score of -z is minus the score of z). At the policy
    /// that drew them, a pair's log-std gradients cancel (both draws are equally likely).
    #[default]
    Mirrored,
}

/// What the end of an episode (the scenario's end, a time limit) means for the returns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeLimit {
    /// A terminal state, value 0 (the paper's): the last steps' advantages then depend on the time
    /// to the end, which the observation does not hold.
    Terminal,
    /// Bootstrap with the critic's V(s_T) (the default): the traffic goes on after the episode.
    #[default]
    Bootstrap,
}

/// PPO hyper-parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    /// Adam learning rate of the actor (2e-3; the paper's 3e-4 in `legacy()`): with the
    /// running average of `policy_average` a larger step's wander averages out.
    pub actor_lr: f64,
    /// Adam learning rate of the critic (1e-3; the paper's 3e-4 is too slow for the critic to
    /// follow the policy).
    pub critic_lr: f64,
    /// Discount factor gamma per upper-level step (0.99).
    pub gamma: f64,
    /// GAE lambda (0.9; the paper's 0.95 in `legacy()`): on the synthetic env 0.9 lets the
    /// critic explain three quarters of the returns' variance where 0.95 left it near a half,
    /// with the actor's progress the same within the spread between seeds.
    pub gae_lambda: f64,
    /// Clip threshold kappa of the surrogate (0.2).
    pub clip: f64,
    /// Passes over a rollout per update (10).
    pub update_epochs: usize,
    /// Samples per minibatch where `minibatches` is 0 (64).
    pub minibatch: usize,
    /// Minibatches per epoch (4; 0: minibatches of `minibatch` samples): the update takes as
    /// many steps whatever the episodes' length, so a learning rate moves the policy as far per
    /// update on the 100-step synthetic env as on the road's 600-step peak.
    pub minibatches: usize,
    /// Weight of the entropy bonus in the actor loss (0).
    pub entropy_coef: f64,
    /// Largest global gradient norm (all parameters of a net together) per step (0.5).
    pub max_grad_norm: f64,
    /// The critic's loss (`huber`; the paper's `absolute`).
    pub critic_loss: CriticLoss,
    /// Threshold of the Huber loss, in normalised return units (1).
    pub huber_delta: f64,
    /// Divide the rewards by the running standard deviation of the discounted return (true), so
    /// that returns and the critic's targets are of order 1 whatever the reward's scale.
    pub normalise_rewards: bool,
    /// The end of an episode: `bootstrap` with V(s_T) (default) or `terminal` (the paper's).
    pub time_limit: TimeLimit,
    /// The fraction of the episode still to go as an input of the critic (true); the actor never
    /// sees it (a policy also drives the full hour).
    pub critic_time_input: bool,
    /// The probability ratio of the surrogate: `per_cell` (default) or `joint` (the paper's).
    pub ratio: RatioKind,
    /// Stop the actor's epochs once an epoch's mean KL estimate of the whole action (the sum over
    /// the ratio groups of (r - 1) - log r) exceeds this (0.6, about 2e-3 per component; 0:
    /// never). On the synthetic env with independent episodes 0.02 learnt half as fast as 0.1
    /// and 0.3 fitted the noise; with mirrored pairs, whose advantages carry less of it, 0.3
    /// learnt faster than 0.1, and with the learning rate of 2e-3 0.6 learnt faster than 0.3,
    /// which ended almost every update after its first epoch.
    pub target_kl: f64,
    /// The KL target falls with the learning rates (`target_kl` times the factor of
    /// `lr_anneal_episodes`; false). The KL stop ends almost every update after one to five
    /// epochs, so with a constant target the step per update stays the target's whatever the
    /// learning rate. Annealing it does not move the synthetic env's plateau (0.837 of the gap
    /// against 0.831 in 200 episodes, training seed 1; the KL per update fell from 0.3 to 0.04):
    /// the step size is not what holds the trainer there
    /// (docs/notes/2026-12-24-trainer-bias.md), so it is off.
    pub kl_anneal: bool,
    /// Episodes over which both learning rates fall linearly to a tenth, constant after (400;
    /// 0: constant). A fixed horizon rather than the run's episode count, so that training on
    /// after a finished run repeats the uninterrupted schedule.
    pub lr_anneal_episodes: usize,
    /// Upper-level steps over which one draw of the exploration noise is held (1: a new draw
    /// every step). A perturbation held for several steps changes the reward of all of them, so
    /// the advantage, which sums the next steps' rewards, carries it above the reward's noise.
    pub noise_hold_steps: usize,
    /// The critic learns the returns normalised by their running mean and spread (true;
    /// crate::value_norm); false: the returns as they are.
    pub value_norm: bool,
    /// `mirrored` pairs of episodes (the default; `rollouts` must then be even) or
    /// `independent` episodes.
    pub pairing: Pairing,
    /// An action-dependent baseline per ratio group (false; needs `ratio = "per_cell"`): a net of
    /// the actor's shape learns h(s) with A ~ sum_k z_k h_k(s) (z the exploration noise of each
    /// component), and the advantage of cell g is A - sum_{k not in g} z_k h_k(s): the other
    /// cells' share of the one scalar reward taken out of each cell's advantage. Unbiased (z_k
    /// is independent of the cell's own noise and h of both), it removes the noise that 295
    /// other components put into each cell's signal (ppo.rs; docs/upper.md).
    pub action_baseline: bool,
    /// The exploration noise's spread falls by this factor over `lr_anneal_episodes`,
    /// geometrically (a shift of ln(factor) x progress added to the learned log-std; 1: no
    /// schedule). With mirrored pairs the log-std does not learn (a pair's log-std gradients
    /// cancel), so without a schedule the spread stays the initial one, and the actions a
    /// sample pushes beyond the bound of +-1 earn the bound's reward: the trained mean then
    /// optimises a reward smoothed over clipped draws, whose optimum lies off the true one
    /// near the bounds. A falling spread shrinks that bias as the policy settles.
    pub final_std_factor: f64,
    /// The exploration noise of each component is narrowed near the action's bound (2; 0: off):
    /// its spread is min(sigma, (B - |mu|) / margin), at least a tenth of sigma
    /// ([`crate::rollout::bound_taper`]), so that the bound B = weave_control::upper::ACTION_BOUND
    /// lies `margin` spreads beyond the mean and few draws are clipped. A draw beyond the bound acts
    /// as the bound, so with a constant spread the trained mean optimises the reward smoothed
    /// over clipped draws, whose optimum lies outward of the true one (1-d quadratic, sigma
    /// e^-1: an optimum at 0.7 is learnt at 0.98); with the spread tapered, and held fixed in the
    /// update as the rollout drew it, the mean's fixed point is the optimum's (0.708 at margin 2,
    /// 0.700 at 3). On the synthetic env, 200 episodes, training seeds 1-3: 0.852 / 0.850 / 0.857
    /// of the gap at margin 2 against 0.828 / 0.795 / 0.802 without (3: 0.829 on seed 1, the
    /// narrower noise learning the slopes more slowly).
    pub noise_bound_margin: f64,
    /// Correlation rho of an autoregressive exploration noise from step to step (0: off, the
    /// noise of `noise_hold_steps`). With rho > 0 the noise of each component follows
    /// u_t = rho u_(t-1) + sqrt(1 - rho^2) eta_t (eta standard normal, u_0 = eta_0; the action
    /// mean + sigma_t u_t), so that a perturbation lasts about 1 / (1 - rho) steps as a held one
    /// does, and the update reads each action's density given the previous one's,
    /// N(mu_t + rho (sigma_t / sigma_(t-1)) (a_(t-1) - mu_(t-1)), sigma_t^2 (1 - rho^2)): the
    /// score of the draw that was made at step t (the innovation eta_t), where a held draw's
    /// per-step densities credit one draw to every step it is held over and push the mean at
    /// s_t towards the optima of the states that follow. Needs `noise_hold_steps = 1`. Off: on
    /// the synthetic env (delay 5, 200 episodes, training seed 1) rho 0.9 closed 0.549 of the gap
    /// (0.575 with GAE lambda 0.97) against the held noise's 0.872. The offsets are learnt, the
    /// slopes not (own slopes 0.06 of 1.0): a slope's change moves the conditional mean by the
    /// state's step-to-step change, whose jitter the narrow innovation (sigma sqrt(1 - rho^2))
    /// reads as a large KL, so the trust region all but freezes the state dependence
    /// (docs/notes/2026-12-24-trainer-noise-and-context.md).
    pub noise_correlation: f64,
    /// Weight per update of the shipped policy's running average (0: off, the live actor
    /// ships): validation scores, and the folder ships, an exponential moving average of the
    /// actor's parameters over the updates ([`crate::policy_average`]), while the rollouts draw
    /// from the live actor.
    pub policy_average: f64,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            actor_lr: 2e-3,
            critic_lr: 1e-3,
            gamma: 0.99,
            gae_lambda: 0.9,
            clip: 0.2,
            update_epochs: 10,
            minibatch: 64,
            minibatches: 4,
            entropy_coef: 0.0,
            max_grad_norm: 0.5,
            critic_loss: CriticLoss::Huber,
            huber_delta: 1.0,
            normalise_rewards: true,
            time_limit: TimeLimit::Bootstrap,
            critic_time_input: true,
            ratio: RatioKind::PerCell,
            target_kl: 0.6,
            kl_anneal: false,
            lr_anneal_episodes: 400,
            noise_hold_steps: 10,
            value_norm: true,
            pairing: Pairing::Mirrored,
            action_baseline: false,
            final_std_factor: 1.0,
            noise_bound_margin: 2.0,
            noise_correlation: 0.0,
            policy_average: 0.95,
        }
    }
}

impl PpoConfig {
    /// The settings of the trainer before its remedies (the paper's literal choices where it
    /// states them): absolute-error critic on raw rewards, the time limit as terminal, one joint
    /// ratio, no KL stop, constant learning rates. Kept to show what they do (they do not train).
    pub fn legacy() -> Self {
        Self {
            critic_loss: CriticLoss::Absolute,
            normalise_rewards: false,
            time_limit: TimeLimit::Terminal,
            critic_time_input: false,
            ratio: RatioKind::Joint,
            target_kl: 0.0,
            kl_anneal: false,
            lr_anneal_episodes: 0,
            noise_hold_steps: 1,
            value_norm: false,
            pairing: Pairing::Independent,
            action_baseline: false,
            final_std_factor: 1.0,
            noise_bound_margin: 0.0,
            gae_lambda: 0.95,
            actor_lr: 3e-4,
            critic_lr: 3e-4,
            minibatches: 0,
            policy_average: 0.0,
            ..Self::default()
        }
    }
}

/// Validation during training (crate::validation): the policy's mean action against action 0
/// on held-out cases.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ValidationConfig {
    /// Episodes between two validations (20; 0: no validation, the last policy ships).
    pub every: usize,
    /// Simulation seeds of the cases (211-215, the PPO validation seeds of the project's seed
    /// plan: never a test, tuning or training seed).
    pub seeds: Vec<u64>,
    /// CAV shares of the cases (0.4, 0.6, 0.8), each with every seed.
    pub penetrations: Vec<f64>,
}

impl Default for ValidationConfig {
    fn default() -> Self {
        Self { every: 20, seeds: (211..=215).collect(), penetrations: vec![0.4, 0.6, 0.8] }
    }
}

/// Settings of `weave train upper`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    pub scope: Scope,
    /// Episodes in all (50, the paper's).
    pub episodes: usize,
    /// Episodes collected with one policy before each update (2), run at once on as many
    /// environments as the caller gives (one thread each: two on two cores).
    pub rollouts: usize,
    /// Seed of the initialisation, the episodes' simulation seeds and penetration rates, the
    /// action noise and the minibatch order (1).
    pub seed: u64,
    /// CAV shares an episode draws from, uniformly (0.2, 0.4, 0.6, 0.8, 1.0).
    pub penetrations: Vec<f64>,
    pub ppo: PpoConfig,
    pub nets: NetConfig,
    pub validation: ValidationConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            scope: Scope::Global,
            episodes: 50,
            rollouts: 2,
            seed: 1,
            penetrations: vec![0.2, 0.4, 0.6, 0.8, 1.0],
            ppo: PpoConfig::default(),
            nets: NetConfig::default(),
            validation: ValidationConfig::default(),
        }
    }
}

/// The simulation seed of episode `episode` of a run with seed `seed`: 100 + 1000 seed + episode,
/// never one of the test seeds 1-5.
pub fn episode_seed(seed: u64, episode: usize) -> u64 {
    100 + 1000 * seed + episode as u64
}

impl TrainConfig {
    /// Check the settings, naming the field of the first bad one.
    pub fn validate(&self) -> Result<(), RlError> {
        let bad = |field: &str, why: String| Err(RlError::Config { field: field.into(), why });
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if self.episodes == 0 {
            return bad("episodes", "must be at least 1".into());
        }
        if self.rollouts == 0 {
            return bad("rollouts", "must be at least 1".into());
        }
        if self.ppo.pairing == Pairing::Mirrored && !self.rollouts.is_multiple_of(2) {
            return bad("rollouts", format!("{} must be even with ppo.pairing = \"mirrored\"", self.rollouts));
        }
        for (f, list) in
            [("penetrations", &self.penetrations), ("validation.penetrations", &self.validation.penetrations)]
        {
            if list.is_empty() || list.iter().any(|p| !(0.0..=1.0).contains(p)) {
                return bad(f, format!("{list:?} must be a non-empty list of shares in [0, 1]"));
            }
        }
        if self.validation.seeds.is_empty() {
            return bad("validation.seeds", "must name at least one seed".into());
        }
        if let Scope::Local { window } = self.scope {
            if window > 50 {
                return bad("scope.window", format!("{window} must be at most 50"));
            }
        }
        let p = &self.ppo;
        for (f, v) in [
            ("ppo.actor_lr", p.actor_lr),
            ("ppo.critic_lr", p.critic_lr),
            ("ppo.clip", p.clip),
            ("ppo.max_grad_norm", p.max_grad_norm),
            ("ppo.huber_delta", p.huber_delta),
        ] {
            if !pos(v) {
                return bad(f, format!("{v} must be positive"));
            }
        }
        for (f, v) in [("ppo.gamma", p.gamma), ("ppo.gae_lambda", p.gae_lambda)] {
            if !(0.0..=1.0).contains(&v) {
                return bad(f, format!("{v} must be in [0, 1]"));
            }
        }
        if !(p.target_kl.is_finite() && p.target_kl >= 0.0) {
            return bad("ppo.target_kl", format!("{} must be non-negative", p.target_kl));
        }
        if !(p.entropy_coef.is_finite() && p.entropy_coef >= 0.0) {
            return bad("ppo.entropy_coef", format!("{} must be non-negative", p.entropy_coef));
        }
        if p.update_epochs == 0 {
            return bad("ppo.update_epochs", "must be at least 1".into());
        }
        if p.action_baseline && p.ratio == RatioKind::Joint {
            return bad(
                "ppo.action_baseline",
                "needs ppo.ratio = \"per_cell\" (one joint ratio has no other cells to take out)".into(),
            );
        }
        if !(p.final_std_factor.is_finite() && p.final_std_factor > 0.0 && p.final_std_factor <= 1.0) {
            return bad("ppo.final_std_factor", format!("{} must be in (0, 1]", p.final_std_factor));
        }
        if !(p.noise_bound_margin.is_finite() && p.noise_bound_margin >= 0.0) {
            return bad("ppo.noise_bound_margin", format!("{} must be a non-negative number", p.noise_bound_margin));
        }
        if p.noise_hold_steps == 0 {
            return bad("ppo.noise_hold_steps", "must be at least 1".into());
        }
        if !(p.noise_correlation.is_finite() && (0.0..1.0).contains(&p.noise_correlation)) {
            return bad("ppo.noise_correlation", format!("{} must be in [0, 1)", p.noise_correlation));
        }
        if !(p.policy_average.is_finite() && (0.0..1.0).contains(&p.policy_average)) {
            return bad("ppo.policy_average", format!("{} must be in [0, 1)", p.policy_average));
        }
        if p.noise_correlation > 0.0 && p.noise_hold_steps != 1 {
            return bad(
                "ppo.noise_hold_steps",
                format!(
                    "{} must be 1 with ppo.noise_correlation > 0 (the autoregressive noise replaces the hold)",
                    p.noise_hold_steps
                ),
            );
        }
        if p.minibatch == 0 {
            return bad("ppo.minibatch", "must be at least 1".into());
        }
        let n = &self.nets;
        if n.conv_channels == 0
            || n.actor_hidden.contains(&0)
            || n.critic_hidden.contains(&0)
            || n.tiled_hidden.contains(&0)
            || n.tiled_context == 0
        {
            return bad("nets", "channel and layer widths must be at least 1".into());
        }
        if !n.init_log_std.is_finite() {
            return bad("nets.init_log_std", "must be a finite number".into());
        }
        Ok(())
    }
}
