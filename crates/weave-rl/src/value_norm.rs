//! Value normalisation: the critic learns the returns shifted and scaled by running statistics of
//! the returns it is fitted to, V = shift + scale x output (as MAPPO's value normalisation does).
//!
//! Without it the critic's output has to travel to the returns' level (several units on the
//! normalised reward scale, most of the target's size) one Adam step of about the learning rate
//! at a time, and the advantages meanwhile carry the whole level error; with it the output starts
//! near the targets' mean at once and its steps go to the part that varies with the state.
//! The statistics are debiased exponential averages over updates of the targets' mean and mean
//! square, so that they follow the returns as the policy improves.

use serde::{Deserialize, Serialize};

use crate::ppo::ValueScale;

/// Weight of the old statistics per update (0.9: about the last ten updates count).
pub const DECAY: f64 = 0.9;
/// Smallest scale (normalised reward units), so that targets that hardly vary are not blown up.
pub const MIN_SCALE: f64 = 1e-2;

/// Running statistics of the critic's targets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ValueNorm {
    pub mean: f64,
    pub mean_sq: f64,
    /// Sum of the averages' weights (debiasing: 1 - DECAY^updates).
    pub weight: f64,
}

impl ValueNorm {
    /// Take in one update's targets.
    pub fn push(&mut self, targets: &[f64]) {
        if targets.is_empty() {
            return;
        }
        let n = targets.len() as f64;
        let m = targets.iter().sum::<f64>() / n;
        let q = targets.iter().map(|x| x * x).sum::<f64>() / n;
        self.mean = DECAY * self.mean + (1.0 - DECAY) * m;
        self.mean_sq = DECAY * self.mean_sq + (1.0 - DECAY) * q;
        self.weight = DECAY * self.weight + (1.0 - DECAY);
    }

    /// The map from the critic's output to a value (the identity before any target).
    pub fn scale(&self) -> ValueScale {
        if self.weight <= 0.0 {
            return ValueScale::IDENTITY;
        }
        let mu = self.mean / self.weight;
        let var = (self.mean_sq / self.weight - mu * mu).max(0.0);
        ValueScale { shift: mu, scale: var.sqrt().max(MIN_SCALE) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_update_gives_the_targets_mean_and_spread() {
        let mut n = ValueNorm::default();
        assert_eq!(n.scale(), ValueScale::IDENTITY);
        n.push(&[-6.0, -4.0, -5.0, -5.0]);
        let s = n.scale();
        // Debiased: after one update the statistics are the batch's own (mean -5, sd sqrt(0.5)).
        assert!((s.shift + 5.0).abs() < 1e-12, "{s:?}");
        assert!((s.scale - 0.5f64.sqrt()).abs() < 1e-12, "{s:?}");
        // Constant targets: the scale stops at its floor.
        let mut c = ValueNorm::default();
        c.push(&[2.0; 8]);
        assert_eq!(c.scale().scale, MIN_SCALE);
    }
}
