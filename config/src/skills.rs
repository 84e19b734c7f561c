//! The `[skills]` section: the skill model's sizes and how the skill-trainer trains it (SPEC §1–2).

use serde::{Deserialize, Serialize};
use sisl_nets::{DeviceKind, LossReduction, SkillModelConfig};

use crate::checks::at_least_one;

/// Skill pre-training settings; the defaults are the paper's (SPiRL / SISL `SpirlCL.py`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SkillTrainConfig {
    /// Network sizes.
    pub model: SkillModelConfig,
    /// Gradient steps of pre-training.
    pub steps: usize,
    /// Windows per batch.
    pub batch_size: usize,
    /// Adam learning rate.
    pub lr: f64,
    /// λ_kld_l, the weight of KL(q ‖ N(0, I)).
    pub kl_weight: f64,
    /// Eq. 1 summed over a window's elements (`sum`, the paper) or averaged (`mean`, the release).
    /// Left out of the settings' JSON at its default, so the skills cached before it keep their key.
    #[serde(skip_serializing_if = "is_sum")]
    pub loss_reduction: LossReduction,
    /// Fraction of the dataset's episodes kept aside for held-out reconstruction error.
    pub holdout_fraction: f64,
    /// Steps between held-out evaluations (an "epoch" in the metrics).
    pub eval_every: usize,
    /// Steps between checkpoints (one is always written at the end).
    pub checkpoint_every: usize,
    /// Seed of initialisation, batch sampling and the hold-out split.
    pub seed: u64,
    /// Compute device.
    pub device: DeviceKind,
    /// CPU threads for tensor work, and the shards each batch's gradient is cut into (one thread
    /// each, summed in shard order; `sisl_nets::GradShards`): the numbers depend on this setting,
    /// not on the machine's cores. Kept at 1 because in meta-training the skill-trainer shares the
    /// cores with the learner and the actors; a pre-training on its own runs ~1.5× faster on 2.
    pub threads: usize,
}

impl Default for SkillTrainConfig {
    fn default() -> Self {
        SkillTrainConfig {
            model: SkillModelConfig::default(),
            steps: 20_000,
            batch_size: 128,
            lr: 1e-3,
            kl_weight: 5e-4,
            loss_reduction: LossReduction::Sum,
            holdout_fraction: 0.05,
            eval_every: 1000,
            checkpoint_every: 5000,
            seed: 0,
            device: DeviceKind::Flex,
            threads: 1,
        }
    }
}

fn is_sum(r: &LossReduction) -> bool {
    *r == LossReduction::Sum
}

impl SkillTrainConfig {
    /// Checks every value; the message names the key.
    pub fn validate(&self) -> Result<(), String> {
        let m = &self.model;
        at_least_one("skills", &[("model.z_dim", m.z_dim), ("model.horizon", m.horizon), ("model.encoder_hidden", m.encoder_hidden)])?;
        if m.decoder_hidden.contains(&0) || m.prior_hidden.contains(&0) {
            return Err("invalid setting skills.model: hidden layer sizes must be at least 1".into());
        }
        if m.log_std_min.partial_cmp(&m.log_std_max) != Some(std::cmp::Ordering::Less) {
            return Err("invalid setting skills.model.log_std_min: must be below log_std_max".into());
        }
        let counts = [
            ("steps", self.steps),
            ("batch_size", self.batch_size),
            ("eval_every", self.eval_every),
            ("checkpoint_every", self.checkpoint_every),
            ("threads", self.threads),
        ];
        at_least_one("skills", &counts)?;
        self.device.check_built().map_err(|e| format!("invalid setting skills.device: {e}"))?;
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(format!("invalid setting skills.lr: must be > 0, got {}", self.lr));
        }
        if !(self.kl_weight.is_finite() && self.kl_weight >= 0.0) {
            return Err(format!("invalid setting skills.kl_weight: must be >= 0, got {}", self.kl_weight));
        }
        if !(0.0..0.5).contains(&self.holdout_fraction) {
            return Err(format!("invalid setting skills.holdout_fraction: must be in [0, 0.5), got {}", self.holdout_fraction));
        }
        Ok(())
    }
}
