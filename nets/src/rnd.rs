//! Random network distillation (SISL's exploration bonus for π_imp): a fixed random target f̂ and a predictor f with input dropout, `r_int = ‖f(s′) − f̂(s′)‖²`, min-max normalised per batch.

use burn::module::Module;
use burn::tensor::{Device, Distribution, Tensor};
use serde::{Deserialize, Serialize};

use crate::mlp::Mlp;

/// Sizes of the RND networks; the defaults are the paper's (`[128]×4` → 10, input dropout 0.7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RndConfig {
    pub hidden: Vec<usize>,
    pub output: usize,
    /// Probability that an input feature of the predictor is dropped while it trains.
    pub input_dropout: f64,
}

impl Default for RndConfig {
    fn default() -> Self {
        RndConfig { hidden: vec![128; 4], output: 10, input_dropout: 0.7 }
    }
}

impl RndConfig {
    pub fn init(&self, state_dim: usize, device: &Device) -> Rnd {
        Rnd {
            // Fixed, so untracked: a tracked target's forward graphs never reach a backward pass
            // and were never freed (~6 MB per π_imp update at paper sizes).
            target: Mlp::new(state_dim, &self.hidden, self.output, device).no_grad(),
            predictor: Mlp::new(state_dim, &self.hidden, self.output, device),
            input_dropout: self.input_dropout,
        }
    }
}

/// The target is never trained: its parameters track no gradients and its output is detached.
#[derive(Module, Debug)]
pub struct Rnd {
    target: Mlp,
    predictor: Mlp,
    #[module(skip)]
    input_dropout: f64,
}

impl Rnd {
    /// Squared prediction error per row; `training` applies the input dropout (inverted scaling).
    ///
    /// # Shapes
    /// `[n, state_dim] → [n, 1]`
    pub fn error(&self, states: Tensor<2>, training: bool) -> Tensor<2> {
        let target = self.target.forward(states.clone()).detach();
        let input = if training && self.input_dropout > 0.0 {
            let keep = 1.0 - self.input_dropout;
            let mask = Tensor::random(states.shape(), Distribution::Bernoulli(keep), &states.device());
            states * mask.div_scalar(keep)
        } else {
            states
        };
        (self.predictor.forward(input) - target).square().sum_dim(1)
    }

    /// The same networks with the target untracked again (after loading a checkpoint's record
    /// into it, whatever the record's loader did with the parameters' tracking).
    pub fn with_fixed_target(self) -> Self {
        Rnd { target: self.target.no_grad(), ..self }
    }

    /// The predictor's training loss on a batch: mean squared error with input dropout.
    pub fn loss(&self, states: Tensor<2>) -> Tensor<1> {
        self.error(states, true).mean()
    }

    /// The intrinsic reward of a batch of next states: prediction error (no dropout) scaled to
    /// [0, 1] over the batch (the authors' per-task-batch min-max normalisation). Gradients stopped.
    ///
    /// # Shapes
    /// `[n, state_dim] → [n, 1]`
    pub fn intrinsic_reward(&self, next_states: Tensor<2>) -> Tensor<2> {
        let e = self.error(next_states, false).detach();
        let lo = e.clone().min();
        let hi = e.clone().max();
        let span = (hi - lo.clone()).clamp_min(1e-8);
        (e - lo.unsqueeze()) / span.unsqueeze()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::optim::{AdamConfig, GradientsParams};
    use burn::tensor::TensorData;

    fn values(x: Tensor<2>) -> Vec<f32> {
        x.into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn intrinsic_reward_is_min_max_normalised() {
        let device = Device::flex();
        device.seed(1);
        let rnd = RndConfig { hidden: vec![16], output: 4, input_dropout: 0.7 }.init(3, &device);
        let s = Tensor::<2>::random([32, 3], Distribution::Normal(0.0, 1.0), &device);
        let r = values(rnd.intrinsic_reward(s));
        let (lo, hi) = r.iter().fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(lo.abs() < 1e-6 && (hi - 1.0).abs() < 1e-6, "{lo} {hi}");
    }

    #[test]
    fn training_lowers_the_error_on_seen_states_more_than_on_unseen_ones() {
        let device = Device::flex().autodiff();
        device.seed(2);
        let mut rnd = RndConfig { hidden: vec![64, 64], output: 8, input_dropout: 0.0 }.init(2, &device);
        let mut opt = AdamConfig::new().init();
        // Seen: a small cluster around (1, 1). Unseen: far away at (-4, 3).
        let seen = Tensor::<2>::random([128, 2], Distribution::Normal(0.0, 0.1), &device).add_scalar(1.0);
        let unseen = Tensor::<2>::from_data(TensorData::new(vec![-4.0f32, 3.0], [1, 2]), &device);
        let target_before = values(rnd.target.forward(unseen.clone()));
        for _ in 0..300 {
            let loss = rnd.loss(seen.clone());
            let grads = GradientsParams::from_grads(loss.backward(), &rnd);
            rnd = opt.step(1e-3, rnd, grads);
        }
        let e_seen = values(rnd.error(seen, false).mean().unsqueeze())[0];
        let e_unseen = values(rnd.error(unseen.clone(), false))[0];
        assert!(e_seen * 10.0 < e_unseen, "seen {e_seen} unseen {e_unseen}");
        // The target stayed fixed and out of the autodiff graph (a tracked target leaked memory).
        assert_eq!(values(rnd.target.forward(unseen.clone())), target_before);
        struct Tracked(usize);
        impl burn::module::ModuleVisitor for Tracked {
            fn visit_float<const D: usize>(&mut self, p: &burn::module::Param<Tensor<D>>) {
                self.0 += p.val().is_require_grad() as usize;
            }
        }
        let (mut target, mut predictor) = (Tracked(0), Tracked(0));
        rnd.target.visit(&mut target);
        rnd.predictor.visit(&mut predictor);
        assert_eq!(target.0, 0, "target parameters track gradients");
        assert!(predictor.0 > 0, "the predictor must stay trainable");
    }

    #[test]
    fn dropout_only_while_training() {
        let device = Device::flex();
        device.seed(3);
        let rnd = RndConfig::default().init(4, &device);
        let s = Tensor::<2>::ones([8, 4], &device);
        assert_eq!(values(rnd.error(s.clone(), false)), values(rnd.error(s.clone(), false)));
        assert_ne!(values(rnd.error(s.clone(), true)), values(rnd.error(s, false)));
    }
}
