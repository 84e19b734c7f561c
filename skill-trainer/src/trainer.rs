//! One skill-model update (Eq. 1 with Adam) and the held-out reconstruction error.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor};
use sisl_config::SkillTrainConfig;
use sisl_core::rng::{SislRng, seeded};
use sisl_nets::gaussian::standard_normal;
use sisl_nets::shards::sum_parts;
use sisl_nets::{GradShards, SkillBatch, SkillModel, SkillObjective};

use crate::windows::Windows;

/// The stream of [`sisl_core::rng::seeded`] the reparameterisation noise draws from.
const NOISE_STREAM: u64 = 0x5C1;

/// The numbers of one update.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepMetrics {
    pub loss: f64,
    pub recon: f64,
    pub kl_q: f64,
    pub kl_prior: f64,
    /// Global L2 norm of the gradient over all parameters.
    pub grad_norm: f64,
}

impl StepMetrics {
    /// A step that had nothing to train on: every number NaN.
    pub fn skipped() -> Self {
        StepMetrics { loss: f64::NAN, recon: f64::NAN, kl_q: f64::NAN, kl_prior: f64::NAN, grad_norm: f64::NAN }
    }
}

/// The skill model with its optimizer, on a training device.
pub struct SkillTrainer {
    model: SkillModel,
    optim: ModuleOptimizer,
    cfg: SkillTrainConfig,
    device: Device,
    shards: GradShards,
    /// The reparameterisation noise's own generator: its draws do not depend on what else in the
    /// process draws from the device's generator, or when.
    noise: SislRng,
    steps: usize,
}

struct GradNorm<'a> {
    grads: &'a GradientsParams,
    sum_sq: Option<Tensor<1>>,
}

impl ModuleVisitor for GradNorm<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.grads.get::<D>(param.id) {
            let s = g.square().sum();
            self.sum_sq = Some(match self.sum_sq.take() {
                Some(acc) => acc + s,
                None => s,
            });
        }
    }
}

fn scalar(t: Tensor<1>) -> f64 {
    t.into_scalar::<f32>() as f64
}

impl SkillTrainer {
    /// A fresh model for the given dimensions, seeded by the config.
    pub fn new(cfg: &SkillTrainConfig, state_dim: usize, action_dim: usize) -> Self {
        let device = cfg.device.training();
        device.seed(cfg.seed);
        let model = cfg.model.clone().for_dims(state_dim, action_dim).init(&device);
        SkillTrainer {
            model,
            optim: AdamConfig::new().init(),
            cfg: cfg.clone(),
            device,
            shards: GradShards::new(cfg.threads),
            noise: seeded(cfg.seed, NOISE_STREAM),
            steps: 0,
        }
    }

    /// Replaces the weights with a record's (a pre-trained model to refine); the optimizer starts fresh.
    pub fn load_model(&mut self, bytes: &[u8]) -> Result<(), sisl_nets::NetsError> {
        self.model = sisl_nets::weights::load_bytes(self.model.clone(), bytes)?;
        Ok(())
    }

    /// The device batches must be built on.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The model being trained.
    pub fn model(&self) -> &SkillModel {
        &self.model
    }

    /// Updates done so far.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Counts on from `steps` updates (a resumed refinement whose weights were loaded).
    pub fn count_from(&mut self, steps: usize) {
        self.steps = steps;
    }

    /// One Adam step on Eq. 1: the batch's gradient summed over `threads` shards (see
    /// [`GradShards`]), the reparameterisation noise drawn once for the whole batch.
    pub fn step(&mut self, batch: &SkillBatch) -> StepMetrics {
        let b = batch.states.dims()[0];
        let eps = standard_normal(&mut self.noise, [b, self.model.config().z_dim], &self.device);
        let objective = SkillObjective { kl_weight: self.cfg.kl_weight, reduction: self.cfg.loss_reduction };
        let (params, parts) = self.shards.grads(&self.model, b, |model: &SkillModel, shard| {
            let loss = model.loss_with_noise(&batch.shard(shard), objective, shard.take(&eps));
            let w = shard.weight(b);
            let terms = [loss.total.clone(), loss.recon, loss.kl_q, loss.kl_prior].map(|t| scalar(t.detach()) * w);
            (loss.total.mul_scalar(w), terms)
        });
        let mut norm = GradNorm { grads: &params, sum_sq: None };
        self.model.visit(&mut norm);
        let grad_norm = norm.sum_sq.map_or(0.0, |s| scalar(s).sqrt());
        self.model = self.optim.step(self.cfg.lr, self.model.clone(), params);
        self.steps += 1;
        let [loss, recon, kl_q, kl_prior] = sum_parts(&parts);
        StepMetrics { loss, recon, kl_q, kl_prior, grad_norm }
    }

    /// A batch of `n` training windows sampled with `rng`.
    pub fn sample_batch(&self, windows: &Windows, n: usize, rng: &mut impl rand::Rng) -> SkillBatch {
        let (s, a) = windows.sample(n, rng);
        SkillBatch::from_windows(s, a, self.model.config(), &self.device)
    }

    /// Mean squared action error of π_l with z = q's mean over the windows at `starts`, in chunks of 1024.
    pub fn reconstruction_mse(&self, windows: &Windows, starts: &[usize]) -> f64 {
        if starts.is_empty() {
            return f64::NAN;
        }
        let model = self.model.valid();
        let device = self.device.clone().without_autodiff();
        let mut sum = 0.0;
        for chunk in starts.chunks(1024) {
            let (s, a) = windows.gather(chunk);
            let batch = SkillBatch::from_windows(s, a, model.config(), &device);
            sum += scalar(model.reconstruction_mse(&batch)) * chunk.len() as f64;
        }
        sum / starts.len() as f64
    }

    /// Mean squared action error on `batch` of the model being trained and of `other` (the same
    /// windows, z = q's mean): how far training moved the skills on those windows.
    pub fn reconstruction_mse_against(&self, other: &SkillModel, batch: &SkillBatch) -> (f64, f64) {
        (scalar(self.model.valid().reconstruction_mse(batch)), scalar(other.valid().reconstruction_mse(batch)))
    }

    /// Model weights as bytes.
    pub fn model_bytes(&self) -> Vec<u8> {
        sisl_nets::weights::to_bytes(&self.model)
    }

    /// Optimizer state as bytes.
    pub fn optimizer_bytes(&self) -> Vec<u8> {
        self.optim.into_bytes().map(|b| b.to_vec()).expect("the optimizer's record serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sisl_nets::SkillModelConfig;

    /// One step on a fixed batch from the same initial weights (those of `seed`'s fresh trainer,
    /// made once) with `threads` gradient shards: the step's numbers and the weights after it.
    fn one_step(weights: &[u8], threads: usize) -> (StepMetrics, Vec<f32>) {
        let mut trainer = SkillTrainer::new(&small(threads), 4, 2);
        trainer.load_model(weights).expect("the same sizes");
        let n = 24 * 10;
        let states: Vec<f32> = (0..n * 4).map(|i| (i * 31 % 47) as f32 / 4.7).collect();
        let actions: Vec<f32> = (0..n * 2).map(|i| (i * 17 % 29) as f32 / 14.5 - 1.0).collect();
        let batch = SkillBatch::from_windows(states, actions, trainer.model().config(), trainer.device());
        let m = trainer.step(&batch);
        (m, trainer.model().probe_outputs())
    }

    fn small(threads: usize) -> SkillTrainConfig {
        let model = SkillModelConfig { encoder_hidden: 16, decoder_hidden: vec![16; 2], prior_hidden: vec![16; 2], ..Default::default() };
        SkillTrainConfig { model, threads, batch_size: 24, seed: 9, ..Default::default() }
    }

    #[test]
    fn a_sharded_step_is_the_whole_batch_step_up_to_rounding_and_repeats_bit_for_bit() {
        let weights = SkillTrainer::new(&small(1), 4, 2).model_bytes();
        let (whole, w_out) = one_step(&weights, 1);
        let (split, s_out) = one_step(&weights, 3);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-4 * a.abs().max(1.0);
        assert!(close(whole.loss, split.loss) && close(whole.kl_prior, split.kl_prior), "{whole:?} vs {split:?}");
        assert!(close(whole.grad_norm, split.grad_norm), "{whole:?} vs {split:?}");
        for (a, b) in w_out.iter().zip(&s_out) {
            assert!((a - b).abs() <= 1e-4 * a.abs().max(1.0), "after the step: {a} vs {b}");
        }
        assert_eq!(one_step(&weights, 3).1, s_out, "three shards again: the same bits");
    }
}
