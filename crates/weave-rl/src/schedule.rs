//! The schedules of a training over its episodes: the learning rates' and the exploration
//! spread's (`ppo.lr_anneal_episodes`, `ppo.final_std_factor`).

use crate::config::PpoConfig;

impl PpoConfig {
    /// The shift of the log-std at episode `episode` (`final_std_factor`).
    pub fn log_std_shift(&self, episode: usize) -> f64 {
        if self.lr_anneal_episodes == 0 {
            0.0
        } else {
            self.final_std_factor.ln() * (episode as f64 / self.lr_anneal_episodes as f64).min(1.0)
        }
    }

    /// The learning-rate factor of episode `episode` (`lr_anneal_episodes`).
    pub fn lr_factor(&self, episode: usize) -> f64 {
        if self.lr_anneal_episodes == 0 {
            1.0
        } else {
            1.0 - 0.9 * (episode as f64 / self.lr_anneal_episodes as f64).min(1.0)
        }
    }
}
