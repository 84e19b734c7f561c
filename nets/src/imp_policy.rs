//! The skill-improvement policy π_imp(a | s, i): one tanh-squashed Gaussian MLP for all training tasks, conditioned on the task one-hot (SISL, SPEC §1), with the log-probs SAC and the behaviour-cloning term need.

use burn::module::Module;
use burn::tensor::{Device, Distribution, Tensor};
use serde::{Deserialize, Serialize};

use crate::mlp::{Activation, Mlp, layers_label};

/// Sizes of π_imp and Q_imp; the defaults are the paper's (`[256]×4`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImpNetConfig {
    pub hidden: Vec<usize>,
    /// After every hidden layer of π_imp and Q_imp (the release: ReLU).
    pub activation: Activation,
}

impl Default for ImpNetConfig {
    fn default() -> Self {
        ImpNetConfig { hidden: vec![256; 4], activation: Activation::Relu }
    }
}

/// π_imp's log-std range (the release's; sisl before #24 clamped at −20).
const LOG_STD_MIN: f64 = -10.0;
const LOG_STD_MAX: f64 = 2.0;
/// Actions are kept inside (−1, 1) by this margin before atanh.
const EDGE: f64 = 1e-6;

impl ImpNetConfig {
    /// π_imp on `[s, one-hot(task)]`.
    pub fn init_policy(&self, state_dim: usize, tasks: usize, action_dim: usize, device: &Device) -> ImpPolicy {
        ImpPolicy { mlp: Mlp::new(state_dim + tasks, &self.hidden, 2 * action_dim, self.activation, device), action_dim }
    }

    /// The π_imp layout string (a service attribute).
    pub fn policy_layout(&self, state_dim: usize, tasks: usize, action_dim: usize) -> String {
        format!("imp/s{state_dim}/t{tasks}/a{action_dim}/h{}", layers_label(&self.hidden))
    }
}

/// `a = tanh(u)`, `u ~ N(mean(x), exp(log_std(x))²)`, log-std clamped to [−20, 2].
#[derive(Module, Debug)]
pub struct ImpPolicy {
    mlp: Mlp,
    #[module(skip)]
    action_dim: usize,
}

/// The pre-squash Gaussian of a batch.
#[derive(Debug, Clone)]
pub struct TanhGaussian {
    pub mean: Tensor<2>,
    pub log_std: Tensor<2>,
}

const HALF_LN_2PI: f64 = 0.918_938_533_204_672_7;

impl TanhGaussian {
    /// log N(u; mean, std) − Σ log(1 − tanh(u)²), summed over dimensions. Shape `[n, 1]`.
    fn log_prob_of_pre_squash(&self, u: Tensor<2>) -> Tensor<2> {
        let z = (u.clone() - self.mean.clone()) / self.log_std.clone().exp();
        let gauss = (z.square().mul_scalar(-0.5) - self.log_std.clone()).sub_scalar(HALF_LN_2PI);
        let squash = u.tanh().square().neg().add_scalar(1.0 + EDGE).log();
        (gauss - squash).sum_dim(1)
    }

    /// A reparameterised action and its log-probability. Shapes `[n, a]`, `[n, 1]`.
    pub fn rsample(&self) -> (Tensor<2>, Tensor<2>) {
        self.rsample_with(Tensor::random(self.mean.shape(), Distribution::Normal(0.0, 1.0), &self.mean.device()))
    }

    /// [`Self::rsample`] with the standard-normal noise given, shaped like the mean.
    pub fn rsample_with(&self, eps: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let u = self.mean.clone() + self.log_std.clone().exp() * eps;
        (u.clone().tanh(), self.log_prob_of_pre_squash(u))
    }

    /// log π(a) of given actions in (−1, 1) (clamped just inside). Shape `[n, 1]`.
    pub fn log_prob(&self, actions: Tensor<2>) -> Tensor<2> {
        let a = actions.clamp(-1.0 + EDGE, 1.0 - EDGE);
        // atanh(a) = ½ ln((1 + a)/(1 − a))
        let u = ((a.clone().add_scalar(1.0)) / (a.neg().add_scalar(1.0))).log().mul_scalar(0.5);
        self.log_prob_of_pre_squash(u)
    }

    /// log N(a; mean, std) of the given actions under the pre-tanh Gaussian, without the squash
    /// (the authors' release's behaviour-cloning likelihood: bounded where a = ±1, where the exact
    /// [`Self::log_prob`] is not). Shape `[n, 1]`.
    pub fn log_prob_pre_tanh(&self, actions: Tensor<2>) -> Tensor<2> {
        let z = (actions - self.mean.clone()) / self.log_std.clone().exp();
        (z.square().mul_scalar(-0.5) - self.log_std.clone()).sub_scalar(HALF_LN_2PI).sum_dim(1)
    }

    /// The deterministic action tanh(mean).
    pub fn mode(&self) -> Tensor<2> {
        self.mean.clone().tanh()
    }
}

impl ImpPolicy {
    /// # Shapes
    /// `state_task`: `[n, state_dim + tasks]`
    pub fn forward(&self, state_task: Tensor<2>) -> TanhGaussian {
        let out = self.mlp.forward(state_task);
        let a = self.action_dim;
        TanhGaussian { mean: out.clone().narrow(1, 0, a), log_std: out.narrow(1, a, a).clamp(LOG_STD_MIN, LOG_STD_MAX) }
    }
}

/// `[s, one-hot(task)]` rows for a batch; `tasks[i] < n_tasks`.
pub fn with_task_one_hot(states: &[f32], state_dim: usize, tasks: &[usize], n_tasks: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(tasks.len() * (state_dim + n_tasks));
    for (row, &task) in states.chunks_exact(state_dim).zip(tasks) {
        out.extend_from_slice(row);
        out.extend((0..n_tasks).map(|k| if k == task { 1.0 } else { 0.0 }));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::TensorData;

    fn t(v: Vec<f32>, cols: usize) -> Tensor<2> {
        let rows = v.len() / cols;
        Tensor::from_data(TensorData::new(v, [rows, cols]), &Device::flex())
    }

    fn values(x: Tensor<2>) -> Vec<f32> {
        x.into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn log_prob_matches_hand_computation() {
        // u ~ N(0.2, 0.5²) at a = tanh(0.3): log N(0.3) − log(1 − tanh(0.3)²).
        let g = TanhGaussian { mean: t(vec![0.2], 1), log_std: t(vec![0.5f32.ln()], 1) };
        let lp = values(g.log_prob(t(vec![0.3f32.tanh()], 1)))[0] as f64;
        let gauss = -0.5 * (0.1f64 / 0.5).powi(2) - 0.5f64.ln() - HALF_LN_2PI;
        let want = gauss - (1.0 - 0.3f64.tanh().powi(2)).ln();
        assert!((lp - want).abs() < 1e-4, "{lp} vs {want}");
    }

    #[test]
    fn sampled_log_prob_agrees_with_log_prob_of_the_sample() {
        let device = Device::flex();
        device.seed(4);
        let g = TanhGaussian { mean: t(vec![0.1, -0.4, 0.0, 1.0], 2), log_std: t(vec![-1.0, -0.5, -2.0, 0.0], 2) };
        let (a, lp) = g.rsample();
        let (a, lp) = (a, values(lp));
        assert!(values(a.clone()).iter().all(|v| v.abs() < 1.0));
        let again = values(g.log_prob(a));
        for (x, y) in lp.iter().zip(&again) {
            assert!((x - y).abs() < 1e-2, "{lp:?} vs {again:?}");
        }
    }

    #[test]
    fn one_hot_rows() {
        let rows = with_task_one_hot(&[1.0, 2.0, 3.0, 4.0], 2, &[2, 0], 3);
        assert_eq!(rows, vec![1.0, 2.0, 0.0, 0.0, 1.0, 3.0, 4.0, 1.0, 0.0, 0.0]);
        let pi = ImpNetConfig { hidden: vec![8], ..ImpNetConfig::default() }.init_policy(2, 3, 2, &Device::flex());
        let g = pi.forward(t(rows, 5));
        assert_eq!(g.mean.dims(), [2, 2]);
        assert!(values(g.log_std).iter().all(|&v| (LOG_STD_MIN as f32..=LOG_STD_MAX as f32).contains(&v)));
    }
}
