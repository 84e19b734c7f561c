//! What the learner reports: `metrics.csv`'s rows (names and values from one list), the `@progress` line `sisl run` shows, and the averages of an iteration's updates.

use crate::improvement::ImprovementMetrics;
use crate::sac::SacMetrics;

/// The named cells of one `metrics.csv` row after its `phase` label: the header is the names of
/// this same list ([`columns`]), so a column and its value cannot drift apart.
pub struct RowInputs<'a> {
    pub iteration: usize,
    /// π_h's episodes (a flat policy's where only flat policies act).
    pub episodes: usize,
    pub ret: f64,
    pub success: f64,
    pub m: &'a UpdateMetrics,
    pub updates: usize,
    pub env_steps: usize,
    pub env_steps_per_s: f64,
    pub updates_per_s: f64,
    pub policy_lag: f64,
    pub beta: f64,
    pub rejected: u64,
    pub wall_s: f64,
    /// The learner's own CPU seconds (user + system) since it started, like `wall_s`.
    pub cpu_s: f64,
    /// The mean return of π_imp's episodes (NaN without).
    pub imp_return: f64,
    pub skill_version: u64,
}

/// One row's cells, in column order.
pub fn row_cells(r: &RowInputs) -> Vec<(&'static str, f64)> {
    let (m, nan) = (r.m, f64::NAN);
    let imp = m.improvement.as_ref();
    let i = imp.map(|x| x.imp);
    let flat = |f: fn(&crate::flat_sac::FlatMetrics) -> f64| i.as_ref().map_or(nan, f);
    vec![
        ("iteration", r.iteration as f64),
        ("episodes", r.episodes as f64),
        ("return", r.ret),
        ("success", r.success),
        ("critic_loss", m.sac.critic_loss),
        ("policy_loss", m.sac.policy_loss),
        ("q_mean", m.sac.q_mean),
        ("kl", m.sac.kl),
        ("alpha", m.sac.alpha),
        ("beta", r.beta),
        ("encoder_kl", m.encoder_kl),
        ("updates", r.updates as f64),
        ("env_steps", r.env_steps as f64),
        ("env_steps_per_s", r.env_steps_per_s),
        ("updates_per_s", r.updates_per_s),
        ("policy_lag", r.policy_lag),
        ("rejected", r.rejected as f64),
        ("wall_s", r.wall_s),
        ("cpu_s", r.cpu_s),
        // A flat policy's numbers (SISL's π_imp; SAC's and PEARL's too), R̂ and the online buffers
        // (SISL): NaN where a run has none.
        ("return_imp", if imp.is_some() { r.imp_return } else { nan }),
        ("imp_updates", imp.map_or(nan, |x| x.imp_updates as f64)),
        ("imp_online_share", imp.map_or(nan, |x| x.online_share)),
        ("imp_critic_loss", flat(|f| f.critic_loss)),
        ("imp_alpha", flat(|f| f.alpha)),
        ("imp_log_pi", flat(|f| f.log_pi)),
        ("imp_bc_nll", flat(|f| f.bc_nll)),
        ("rnd_loss", flat(|f| f.rnd_loss)),
        ("intrinsic_reward", flat(|f| f.intrinsic)),
        ("reward_mse", imp.map_or(nan, |x| x.reward_mse)),
        ("reward_heldout_mse", imp.map_or(nan, |x| x.reward_heldout_mse)),
        ("reward_updates", imp.map_or(nan, |x| x.reward_updates as f64)),
        ("refine_steps", imp.map_or(nan, |x| x.refine_steps as f64)),
        ("online_return", imp.map_or(nan, |x| x.online_return)),
        ("online_length", imp.map_or(nan, |x| x.online_length)),
        ("online_fraction", imp.map_or(nan, |x| x.online_fraction)),
        ("online_size", imp.map_or(nan, |x| x.online_size)),
        ("skill_version", r.skill_version as f64),
    ]
}

/// The header of `metrics.csv`: `phase`, then [`row_cells`]' names.
pub fn columns() -> Vec<&'static str> {
    let m = UpdateMetrics::default();
    let empty = RowInputs {
        iteration: 0,
        episodes: 0,
        ret: 0.0,
        success: 0.0,
        m: &m,
        updates: 0,
        env_steps: 0,
        env_steps_per_s: 0.0,
        updates_per_s: 0.0,
        policy_lag: 0.0,
        beta: 0.0,
        rejected: 0,
        wall_s: 0.0,
        cpu_s: 0.0,
        imp_return: 0.0,
        skill_version: 0,
    };
    std::iter::once("phase").chain(row_cells(&empty).into_iter().map(|(name, _)| name)).collect()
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
