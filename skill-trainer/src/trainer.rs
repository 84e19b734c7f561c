//! One skill-model update (Eq. 1 with Adam) and the held-out reconstruction error.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Gradients, Tensor};
use sisl_config::SkillTrainConfig;
use sisl_nets::{SkillBatch, SkillModel};

use crate::windows::Windows;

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

/// The skill model with its optimizer, on a training device.
pub struct SkillTrainer {
    model: SkillModel,
    optim: ModuleOptimizer,
    cfg: SkillTrainConfig,
    device: Device,
    steps: usize,
}

struct GradNorm<'a> {
    grads: &'a Gradients,
    sum_sq: Option<Tensor<1>>,
}

impl ModuleVisitor for GradNorm<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = param.val().grad(self.grads) {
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
        SkillTrainer { model, optim: AdamConfig::new().init(), cfg: cfg.clone(), device, steps: 0 }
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

    /// One Adam step on Eq. 1.
    pub fn step(&mut self, batch: &SkillBatch) -> StepMetrics {
        let loss = self.model.loss(batch, self.cfg.kl_weight);
        let metrics = [loss.total.clone(), loss.recon.clone().detach(), loss.kl_q.clone().detach(), loss.kl_prior.clone().detach()];
        let grads = loss.total.backward();
        let mut norm = GradNorm { grads: &grads, sum_sq: None };
        self.model.visit(&mut norm);
        let grad_norm = norm.sum_sq.map_or(0.0, |s| scalar(s).sqrt());
        let params = GradientsParams::from_grads(grads, &self.model);
        self.model = self.optim.step(self.cfg.lr, self.model.clone(), params);
        self.steps += 1;
        let [total, recon, kl_q, kl_prior] = metrics.map(|t| scalar(t.detach()));
        StepMetrics { loss: total, recon, kl_q, kl_prior, grad_norm }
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

    /// Model weights as bytes.
    pub fn model_bytes(&self) -> Vec<u8> {
        sisl_nets::weights::to_bytes(&self.model)
    }

    /// Optimizer state as bytes.
    pub fn optimizer_bytes(&self) -> Vec<u8> {
        self.optim.into_bytes().map(|b| b.to_vec()).unwrap_or_default()
    }
}
