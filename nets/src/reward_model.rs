//! SISL's reward model R̂(s, a, i): an MLP on `[s, a, one-hot(task)]` the learner fits by MSE and the skill-trainer uses to relabel offline trajectories with their best task's return.

use burn::module::Module;
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::mlp::{Activation, Mlp, layers_label};

/// Sizes of R̂; the default is the paper's `[128]×3`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardModelConfig {
    pub hidden: Vec<usize>,
    /// After every hidden layer (the release: ReLU).
    pub activation: Activation,
}

impl Default for RewardModelConfig {
    fn default() -> Self {
        RewardModelConfig { hidden: vec![128; 3], activation: Activation::Relu }
    }
}

impl RewardModelConfig {
    pub fn init(&self, state_dim: usize, action_dim: usize, tasks: usize, device: &Device) -> RewardModel {
        RewardModel { mlp: Mlp::new(state_dim + action_dim + tasks, &self.hidden, 1, self.activation, device), tasks }
    }

    /// The R̂ layout string (a service attribute).
    pub fn layout(&self, state_dim: usize, action_dim: usize, tasks: usize) -> String {
        format!("reward/s{state_dim}/a{action_dim}/t{tasks}/h{}", layers_label(&self.hidden))
    }
}

#[derive(Module, Debug)]
pub struct RewardModel {
    mlp: Mlp,
    #[module(skip)]
    tasks: usize,
}

impl RewardModel {
    /// # Shapes
    /// `[n, state + action + tasks] → [n, 1]`
    pub fn forward(&self, sa_task: Tensor<2>) -> Tensor<2> {
        self.mlp.forward(sa_task)
    }

    /// Mean squared error against observed rewards `[n, 1]`.
    pub fn loss(&self, sa_task: Tensor<2>, rewards: Tensor<2>) -> Tensor<1> {
        (self.forward(sa_task) - rewards).square().mean()
    }

    /// Number of tasks of the one-hot.
    pub fn tasks(&self) -> usize {
        self.tasks
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::optim::{AdamConfig, GradientsParams};
    use burn::tensor::TensorData;

    #[test]
    fn fits_a_task_dependent_reward() {
        // r = s·a for task 0 and −s·a for task 1, on a grid of (s, a).
        let device = Device::flex().autodiff();
        device.seed(7);
        let mut rows = Vec::new();
        let mut rewards = Vec::new();
        for i in 0..16 {
            for j in 0..8 {
                for task in 0..2 {
                    let (s, a) = (i as f32 / 8.0 - 1.0, j as f32 / 4.0 - 1.0);
                    rows.extend_from_slice(&[s, a, (task == 0) as u8 as f32, (task == 1) as u8 as f32]);
                    rewards.push(if task == 0 { s * a } else { -s * a });
                }
            }
        }
        let n = rewards.len();
        let x = Tensor::<2>::from_data(TensorData::new(rows, [n, 4]), &device);
        let y = Tensor::<2>::from_data(TensorData::new(rewards, [n, 1]), &device);
        let mut model = RewardModelConfig { hidden: vec![64, 64], ..RewardModelConfig::default() }.init(1, 1, 2, &device);
        let mut opt = AdamConfig::new().init();
        let first = model.loss(x.clone(), y.clone()).into_scalar::<f32>();
        for _ in 0..400 {
            let loss = model.loss(x.clone(), y.clone());
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = opt.step(3e-3, model, grads);
        }
        let last = model.loss(x, y).into_scalar::<f32>();
        assert!(last < first * 0.05 && last < 0.01, "mse {first} → {last}");
        assert_eq!(model.tasks(), 2);
    }
}
