//! The SPiRL skill model (SPEC §1, Eq. 1): encoder q(z | s, a) over an H_s-step window, decoder π_l(a | s, z), prior p(z | s_0), and its loss.

use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::{Device, Distribution, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::gaussian::DiagGaussian;
use crate::lstm::LastStateLstm;
use crate::mlp::{Activation, Mlp};

/// How Eq. 1's terms are reduced over a window's elements.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LossReduction {
    /// The paper's Eq. 1: π_l's NLL summed over the window's H·|a| action elements, KL(q ‖ N(0, I))
    /// summed over z's dimensions.
    #[default]
    Sum,
    /// The authors' release (`Spirl.py`): the NLL averaged per action element and KL(q ‖ N(0, I))
    /// per z dimension (λ_kld_l = 5e-4 was tuned with it); KL(⌊q⌋ ‖ p) summed either way.
    Mean,
}

/// The weights of Eq. 1: λ_kld_l and the reduction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkillObjective {
    pub kl_weight: f64,
    pub reduction: LossReduction,
}

/// Sizes of the skill model; the defaults are the paper's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SkillModelConfig {
    /// Observation size (set from the world, not the config file).
    #[serde(skip)]
    pub state_dim: usize,
    /// Action size (set from the world).
    #[serde(skip)]
    pub action_dim: usize,
    /// dim(z).
    pub z_dim: usize,
    /// Skill length H_s in env steps.
    pub horizon: usize,
    /// Encoder embedding and LSTM width.
    pub encoder_hidden: usize,
    /// Decoder π_l hidden layers.
    pub decoder_hidden: Vec<usize>,
    /// Prior p hidden layers.
    pub prior_hidden: Vec<usize>,
    /// log-std of q and p are clamped to this range.
    pub log_std_min: f64,
    pub log_std_max: f64,
}

impl Default for SkillModelConfig {
    fn default() -> Self {
        SkillModelConfig {
            state_dim: 0,
            action_dim: 0,
            z_dim: 10,
            horizon: 10,
            encoder_hidden: 128,
            decoder_hidden: vec![128; 6],
            prior_hidden: vec![128; 7],
            log_std_min: -10.0,
            log_std_max: 2.0,
        }
    }
}

impl SkillModelConfig {
    /// The config with the world's dimensions filled in.
    pub fn for_dims(mut self, state_dim: usize, action_dim: usize) -> Self {
        self.state_dim = state_dim;
        self.action_dim = action_dim;
        self
    }

    /// The sizes as one string, e.g. `skills/s4/a2/z10/h10/e128/d128x6/p128x7`: weights travel only
    /// between processes that agree on it (an iceoryx2 service attribute).
    pub fn layout(&self) -> String {
        let layers = crate::mlp::layers_label;
        format!(
            "skills/s{}/a{}/z{}/h{}/e{}/d{}/p{}",
            self.state_dim,
            self.action_dim,
            self.z_dim,
            self.horizon,
            self.encoder_hidden,
            layers(&self.decoder_hidden),
            layers(&self.prior_hidden)
        )
    }

    /// A fresh, randomly initialised model.
    pub fn init(&self, device: &Device) -> SkillModel {
        let (s, a, z, h) = (self.state_dim, self.action_dim, self.z_dim, self.encoder_hidden);
        SkillModel {
            embed: LinearConfig::new(s + a, h).init(device),
            lstm: LastStateLstm::new(h, h, device),
            head: LinearConfig::new(h, 2 * z).init(device),
            decoder: Mlp::new(s + z, &self.decoder_hidden, a, Activation::LeakyRelu, device),
            prior: Mlp::new(s, &self.prior_hidden, 2 * z, Activation::LeakyRelu, device),
            config: self.clone(),
        }
    }
}

/// A batch of H_s-step windows.
///
/// # Shapes
/// `states`: `[batch, horizon, state_dim]`, `actions`: `[batch, horizon, action_dim]`
#[derive(Debug, Clone)]
pub struct SkillBatch {
    pub states: Tensor<3>,
    pub actions: Tensor<3>,
}

impl SkillBatch {
    /// From row-major windows: `states` holds `batch·horizon·state_dim` floats, `actions` likewise.
    pub fn from_windows(states: Vec<f32>, actions: Vec<f32>, cfg: &SkillModelConfig, device: &Device) -> Self {
        let batch = states.len() / (cfg.horizon * cfg.state_dim);
        SkillBatch {
            states: Tensor::from_data(TensorData::new(states, [batch, cfg.horizon, cfg.state_dim]), device),
            actions: Tensor::from_data(TensorData::new(actions, [batch, cfg.horizon, cfg.action_dim]), device),
        }
    }
}

impl SkillBatch {
    /// The windows of one shard of the batch.
    pub fn shard(&self, shard: crate::Shard) -> Self {
        SkillBatch { states: shard.take(&self.states), actions: shard.take(&self.actions) }
    }
}

/// The terms of Eq. 1, each averaged over the batch.
#[derive(Debug, Clone)]
pub struct SkillLoss {
    /// `recon + λ·kl_q + kl_prior`, the quantity minimised.
    pub total: Tensor<1>,
    /// Σ_k −log π_l(a_k | s_k, z), unit-variance Gaussian NLL summed over the window.
    pub recon: Tensor<1>,
    /// KL(q ‖ N(0, I)).
    pub kl_q: Tensor<1>,
    /// KL(⌊q⌋ ‖ p): trains the prior only.
    pub kl_prior: Tensor<1>,
}

/// Encoder q, decoder π_l and prior p.
#[derive(Module, Debug)]
pub struct SkillModel {
    embed: Linear,
    lstm: LastStateLstm,
    head: Linear,
    decoder: Mlp,
    prior: Mlp,
    #[module(skip)]
    config: SkillModelConfig,
}

fn split_gaussian(out: Tensor<2>, z: usize, cfg: &SkillModelConfig) -> DiagGaussian {
    let mean = out.clone().narrow(1, 0, z);
    let log_std = out.narrow(1, z, z).clamp(cfg.log_std_min, cfg.log_std_max);
    DiagGaussian::new(mean, log_std)
}

impl SkillModel {
    pub fn config(&self) -> &SkillModelConfig {
        &self.config
    }

    /// q(z | s_{t:t+H}, a_{t:t+H}): the LSTM's last output through a linear head.
    pub fn encode(&self, states: Tensor<3>, actions: Tensor<3>) -> DiagGaussian {
        let [b, h, _] = states.dims();
        let x = Tensor::cat(vec![states, actions], 2);
        let d = x.dims()[2];
        // Embedded step by step: the LSTM takes separate steps (see `lstm`), and slicing the data
        // here costs nothing in the backward pass, where slicing an embedding would.
        let steps = (0..h).map(|t| self.embed.forward(x.clone().narrow(1, t, 1).reshape([b, d])));
        split_gaussian(self.head.forward(self.lstm.forward(steps)), self.config.z_dim, &self.config)
    }

    /// π_l's mean action for states `[n, state_dim]` and skills `[n, z_dim]`.
    pub fn decode(&self, states: Tensor<2>, z: Tensor<2>) -> Tensor<2> {
        self.decoder.forward(Tensor::cat(vec![states, z], 1))
    }

    /// p(z | s) for states `[n, state_dim]`.
    pub fn prior(&self, states: Tensor<2>) -> DiagGaussian {
        split_gaussian(self.prior.forward(states), self.config.z_dim, &self.config)
    }

    /// Decodes a window with one skill per row: `states [b, h, s]`, `z [b, z]` → actions `[b, h, a]`.
    pub fn decode_window(&self, states: Tensor<3>, z: Tensor<2>) -> Tensor<3> {
        let [b, h, s] = states.dims();
        let zz = z.unsqueeze_dim::<3>(1).repeat_dim(1, h).reshape([b * h, self.config.z_dim]);
        self.decode(states.reshape([b * h, s]), zz).reshape([b, h, self.config.action_dim])
    }

    /// Eq. 1 on a batch, with z drawn by reparameterisation from q.
    pub fn loss(&self, batch: &SkillBatch, objective: SkillObjective) -> SkillLoss {
        let b = batch.states.dims()[0];
        let eps = Tensor::random([b, self.config.z_dim], Distribution::Normal(0.0, 1.0), &batch.states.device());
        self.loss_with_noise(batch, objective, eps)
    }

    /// [`Self::loss`] with the reparameterisation noise given: `eps` `[batch, z_dim]`, standard normal.
    pub fn loss_with_noise(&self, batch: &SkillBatch, objective: SkillObjective, eps: Tensor<2>) -> SkillLoss {
        let [b, h, s] = batch.states.dims();
        let q = self.encode(batch.states.clone(), batch.actions.clone());
        let z = q.rsample_with(eps);
        let mu = self.decode_window(batch.states.clone(), z);
        let sq = (batch.actions.clone() - mu).square().sum_dim(2).sum_dim(1).reshape([b]);
        let const_term = 0.5 * (h * self.config.action_dim) as f64 * (2.0 * std::f64::consts::PI).ln();
        let (per_action, per_z) = match objective.reduction {
            LossReduction::Sum => (1.0, 1.0),
            LossReduction::Mean => (1.0 / (h * self.config.action_dim) as f64, 1.0 / self.config.z_dim as f64),
        };
        let recon = sq.mul_scalar(0.5).add_scalar(const_term).mean().mul_scalar(per_action);
        let kl_q = q.kl_standard().mean().mul_scalar(per_z);
        let s0 = batch.states.clone().narrow(1, 0, 1).reshape([b, s]);
        let kl_prior = q.detach().kl(&self.prior(s0)).mean();
        let total = recon.clone() + kl_q.clone().mul_scalar(objective.kl_weight) + kl_prior.clone();
        SkillLoss { total, recon, kl_q, kl_prior }
    }

    /// Mean squared error per action element of π_l with z = q's mean (no sampling): the held-out metric.
    pub fn reconstruction_mse(&self, batch: &SkillBatch) -> Tensor<1> {
        let q = self.encode(batch.states.clone(), batch.actions.clone());
        let mu = self.decode_window(batch.states.clone(), q.mean);
        (batch.actions.clone() - mu).square().mean()
    }
}

impl SkillModel {
    /// Outputs on a fixed, input-independent probe: π_l's actions and p's mean for 8 synthetic
    /// states and skills. Two processes holding the same weights get the same floats, bit for bit.
    pub fn probe_outputs(&self) -> Vec<f32> {
        let (s, z) = (self.config.state_dim, self.config.z_dim);
        let device = self.embed.weight.device();
        let states: Vec<f32> = (0..8 * s).map(|i| ((i * 37 % 101) as f32 / 101.0) * 10.0).collect();
        let zs: Vec<f32> = (0..8 * z).map(|i| ((i * 53 % 97) as f32 / 97.0) * 2.0 - 1.0).collect();
        let states = Tensor::<2>::from_data(TensorData::new(states, [8, s]), &device);
        let zs = Tensor::<2>::from_data(TensorData::new(zs, [8, z]), &device);
        let mut out = self.decode(states.clone(), zs).into_data().try_to_vec::<f32>().unwrap_or_default();
        out.extend(self.prior(states).mean.into_data().try_to_vec::<f32>().unwrap_or_default());
        out
    }
}

#[cfg(test)]
#[path = "skill_tests.rs"]
mod tests;
