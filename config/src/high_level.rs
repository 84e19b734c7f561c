//! The `[high_level]` and `[meta_test]` sections: π_h, Q_h and the task encoder, KL-regularised SAC, and the fine-tuning of Algorithm 2 (SPEC §1–2, SiMPL's Maze2D values).

use serde::{Deserialize, Serialize};
use sisl_nets::{HighLevelNetConfig, TaskEncoderConfig};

use crate::checks::{at_least_one, positive};

/// Which of a task's encoder transitions a rollout's posterior latent is encoded from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RolloutContext {
    /// `context_size` drawn at random from the task's encoder buffer (the authors' release).
    Sampled,
    /// The newest `context_size` (sisl before #24).
    Newest,
}

/// Meta-training of the high level; the defaults are the paper's Maze2D values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HighLevelConfig {
    /// π_h and Q_h sizes and dim(e).
    pub net: HighLevelNetConfig,
    /// Set Transformer sizes.
    pub encoder: TaskEncoderConfig,
    /// High-level transitions kept per task (RL buffer and encoder buffer alike).
    pub buffer_size: usize,
    /// Transitions per task in a batch.
    pub batch_size: usize,
    /// Context transitions a posterior latent is encoded from.
    pub context_size: usize,
    /// Which of them a rollout's posterior-e episode is encoded from (updates always sample).
    pub rollout_context: RolloutContext,
    /// Context transitions of the "prior" tasks of a batch (SiMPL encodes some tasks from very few).
    pub prior_context_size: usize,
    /// Tasks per update encoded from `prior_context_size` transitions.
    pub prior_tasks: usize,
    /// Tasks per update encoded from `context_size` transitions.
    pub posterior_tasks: usize,
    /// Updates per iteration = reuse_rate · new transitions / (tasks per update · batch_size), at least 1.
    pub reuse_rate: usize,
    pub gamma: f64,
    /// Polyak factor of the target critics.
    pub tau: f64,
    /// Adam learning rate of π_h, Q_h and q_e.
    pub lr: f64,
    /// Learning rate of the KL coefficients.
    pub coefficient_lr: f64,
    /// λ_kld_h at the start, its target KL(π_h ‖ p), and the clip of the KL in the TD target.
    pub policy_kl_init: f64,
    pub policy_target_kl: f64,
    pub kl_clip: f64,
    /// β_e at the start and its target KL(q_e ‖ N(0, I)).
    pub encoder_kl_init: f64,
    pub encoder_target_kl: f64,
    /// One β_e per training task, each tuned on its own task's KL (the authors' release,
    /// `Sisl.py`'s `betas`); false: one β_e for all tasks, tuned on the mean KL (SiMPL's code and
    /// sisl before #24).
    pub encoder_kl_per_task: bool,
}

impl Default for HighLevelConfig {
    fn default() -> Self {
        HighLevelConfig {
            net: HighLevelNetConfig::default(),
            encoder: TaskEncoderConfig::default(),
            buffer_size: 20_000,
            batch_size: 1024,
            context_size: 8192,
            rollout_context: RolloutContext::Sampled,
            prior_context_size: 4,
            prior_tasks: 4,
            posterior_tasks: 26,
            reuse_rate: 256,
            gamma: 0.99,
            tau: 0.005,
            lr: 3e-4,
            coefficient_lr: 3e-4,
            policy_kl_init: 0.001,
            policy_target_kl: 1.0,
            kl_clip: 5.0,
            encoder_kl_init: 3e-6,
            encoder_target_kl: 10.0,
            encoder_kl_per_task: true,
        }
    }
}

/// Meta-test (Algorithm 2); the defaults are SiMPL's fine-tuning on Maze2D.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MetaTestConfig {
    /// Test tasks used (0: all of them).
    pub tasks: usize,
    /// Episodes per task with e ~ N(0, I) whose transitions give the posterior mean e.
    pub context_episodes: usize,
    /// Fine-tuning iterations: one episode per task each.
    pub iterations: usize,
    /// Transitions per update.
    pub batch_size: usize,
    /// High-level transitions kept per task.
    pub buffer_size: usize,
    /// Updates per new high-level transition.
    pub updates_per_transition: f64,
    /// The target KL of each test task's λ (SiMPL's and the SPEC's 1; the authors' release
    /// fine-tunes with 4, `MetaTest.py`).
    pub target_kl: f64,
    pub kl_clip: f64,
    /// Episodes per task under each task's final policy after the last iteration, with no
    /// updates (`phase = eval`, `final_eval_return`): the final return from many episodes
    /// instead of one per task (0: none).
    pub eval_episodes: usize,
    /// After each fine-tuning iteration one more episode per task at each skill's mean (no
    /// sampling; `phase = test_mean`), and the final evaluation repeated so (`phase = eval_mean`,
    /// `final_eval_mean_return`): how the authors' release scores meta-test. False: none.
    pub deterministic_eval: bool,
    /// SAC+HER: the share of each batch whose goal is relabelled to a position the same episode
    /// reached at or after the step (HER's "future" strategy; k = 4 relabelled goals per real one
    /// is 0.8, Andrychowicz et al. 2017).
    pub her_future: f64,
}

impl Default for MetaTestConfig {
    fn default() -> Self {
        MetaTestConfig {
            tasks: 0,
            context_episodes: 20,
            iterations: 500,
            batch_size: 256,
            buffer_size: 20_000,
            updates_per_transition: 1.0,
            target_kl: 1.0,
            kl_clip: 5.0,
            eval_episodes: 10,
            deterministic_eval: true,
            her_future: 0.8,
        }
    }
}

impl HighLevelConfig {
    pub fn validate(&self) -> Result<(), String> {
        let n = &self.net;
        let e = &self.encoder;
        if n.hidden.is_empty() || n.hidden.contains(&0) {
            return Err("invalid setting high_level.net.hidden: needs layers of at least 1 unit".into());
        }
        if e.hidden == 0 || e.heads == 0 || !e.hidden.is_multiple_of(e.heads) {
            return Err(format!(
                "invalid setting high_level.encoder: hidden ({}) must be a positive multiple of heads ({})",
                e.hidden, e.heads
            ));
        }
        at_least_one(
            "high_level",
            &[
                ("net.e_dim", n.e_dim),
                ("encoder.inducing_points", e.inducing_points),
                ("buffer_size", self.buffer_size),
                ("batch_size", self.batch_size),
                ("context_size", self.context_size),
                ("prior_context_size", self.prior_context_size),
                ("reuse_rate", self.reuse_rate),
            ],
        )?;
        if self.prior_tasks + self.posterior_tasks == 0 {
            return Err("invalid setting high_level.posterior_tasks: prior_tasks + posterior_tasks must be at least 1".into());
        }
        if !(0.0..=1.0).contains(&self.gamma) || !(0.0..=1.0).contains(&self.tau) {
            return Err("invalid setting high_level.gamma / tau: must be in [0, 1]".into());
        }
        positive(
            "high_level",
            &[
                ("lr", self.lr),
                ("coefficient_lr", self.coefficient_lr),
                ("policy_kl_init", self.policy_kl_init),
                ("policy_target_kl", self.policy_target_kl),
                ("kl_clip", self.kl_clip),
                ("encoder_kl_init", self.encoder_kl_init),
                ("encoder_target_kl", self.encoder_target_kl),
            ],
        )
    }
}

impl MetaTestConfig {
    pub fn validate(&self) -> Result<(), String> {
        at_least_one(
            "meta_test",
            &[("context_episodes", self.context_episodes), ("batch_size", self.batch_size), ("buffer_size", self.buffer_size)],
        )?;
        positive(
            "meta_test",
            &[("updates_per_transition", self.updates_per_transition), ("target_kl", self.target_kl), ("kl_clip", self.kl_clip)],
        )?;
        if !(0.0..=1.0).contains(&self.her_future) {
            return Err(format!("invalid setting meta_test.her_future: must be in [0, 1], got {}", self.her_future));
        }
        Ok(())
    }
}
