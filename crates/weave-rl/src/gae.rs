//! Generalised advantage estimation (Schulman et al., 2016).
//!
//! For a rollout of T steps with rewards r_t, values V_t = V(s_t), episode ends d_t (1 when
//! s_{t+1} is terminal) and the value V_T of the state after the last step:
//!
//!   delta_t = r_t + gamma (1 - d_t) V_{t+1} - V_t
//!   A_t     = delta_t + gamma lambda (1 - d_t) A_{t+1},   A_T = 0
//!   R_t     = A_t + V_t   (the critic's target)

/// Advantages and returns of a rollout (`values` has T entries, `last_value` is V_T).
pub fn gae(
    rewards: &[f64],
    values: &[f64],
    dones: &[bool],
    last_value: f64,
    gamma: f64,
    lambda: f64,
) -> (Vec<f64>, Vec<f64>) {
    let t = rewards.len();
    assert_eq!(values.len(), t, "one value per step");
    assert_eq!(dones.len(), t, "one done flag per step");
    let mut adv = vec![0.0; t];
    let mut next_adv = 0.0;
    let mut next_value = last_value;
    for k in (0..t).rev() {
        let live = if dones[k] { 0.0 } else { 1.0 };
        let delta = rewards[k] + gamma * live * next_value - values[k];
        next_adv = delta + gamma * lambda * live * next_adv;
        adv[k] = next_adv;
        next_value = values[k];
    }
    let ret = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, ret)
}

/// 1 - Var(returns - values) / Var(returns) (NaN when the returns do not vary).
pub fn explained_variance(returns: &[f64], values: &[f64]) -> f64 {
    let var = |x: &[f64]| {
        let m = x.iter().sum::<f64>() / x.len().max(1) as f64;
        x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / x.len().max(1) as f64
    };
    let resid: Vec<f64> = returns.iter().zip(values).map(|(r, v)| r - v).collect();
    let vr = var(returns);
    if vr > 0.0 {
        1.0 - var(&resid) / vr
    } else {
        f64::NAN
    }
}
