//! What the learner reports: the columns of `metrics.csv`, the `@progress` line `sisl run` shows, and the averages of an iteration's updates.

use crate::improvement::ImprovementMetrics;
use crate::sac::SacMetrics;

/// Columns of `metrics.csv`: one row per iteration and phase.
pub const COLUMNS: &[&str] = &[
    "phase",
    "iteration",
    "episodes",
    "return",
    "success",
    "critic_loss",
    "policy_loss",
    "q_mean",
    "kl",
    "alpha",
    "beta",
    "encoder_kl",
    "updates",
    "env_steps",
    "env_steps_per_s",
    "updates_per_s",
    "policy_lag",
    "rejected",
    "wall_s",
    // SISL (NaN in other runs): π_imp's return and updates, its SAC, RND and R̂, the online buffers.
    "return_imp",
    "imp_updates",
    "imp_critic_loss",
    "imp_alpha",
    "imp_log_pi",
    "imp_bc_nll",
    "rnd_loss",
    "intrinsic_reward",
    "reward_mse",
    "online_return",
    "online_size",
    "skill_version",
];

/// The SISL columns' values of an iteration (NaN where a run has no π_imp).
pub fn improvement_cells(m: Option<&ImprovementMetrics>, imp_return: f64, skill_version: u64) -> [f64; 12] {
    let Some(m) = m else {
        let mut nan = [f64::NAN; 12];
        nan[11] = skill_version as f64;
        return nan;
    };
    let i = &m.imp;
    [
        imp_return,
        m.imp_updates as f64,
        i.critic_loss,
        i.alpha,
        i.log_pi,
        i.bc_nll,
        i.rnd_loss,
        i.intrinsic,
        m.reward_mse,
        m.online_return,
        m.online_size,
        skill_version as f64,
    ]
}

/// Progress as one machine-readable line on stdout; `sisl run` turns it into its progress bar.
pub fn report_progress(phase: &str, iteration: usize, of: usize, ret: f64, success: f64, steps_per_s: f64, updates_per_s: f64) {
    println!(
        "@progress {{\"phase\":\"{phase}\",\"iteration\":{iteration},\"of\":{of},\"return\":{ret:.4},\"success\":{success:.4},\"env_steps_per_s\":{steps_per_s:.0},\"updates_per_s\":{updates_per_s:.1}}}"
    );
}

/// Averages over an iteration's updates.
#[derive(Debug, Clone, Copy, Default)]
pub struct UpdateMetrics {
    pub sac: SacMetrics,
    pub encoder_kl: f64,
    /// SISL's π_imp / R̂ / B_on numbers of the iteration.
    pub improvement: Option<ImprovementMetrics>,
}

impl UpdateMetrics {
    pub fn add(&mut self, (m, enc_kl): (SacMetrics, f64)) {
        self.sac.critic_loss += m.critic_loss;
        self.sac.policy_loss += m.policy_loss;
        self.sac.q_mean += m.q_mean;
        self.sac.kl += m.kl;
        self.sac.alpha = m.alpha;
        self.encoder_kl += enc_kl;
    }

    pub fn finish(&mut self, n: usize) {
        let n = n.max(1) as f64;
        self.sac.critic_loss /= n;
        self.sac.policy_loss /= n;
        self.sac.q_mean /= n;
        self.sac.kl /= n;
        self.encoder_kl /= n;
    }
}
