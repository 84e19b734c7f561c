//! Random network distillation (SISL's exploration bonus for π_imp): a fixed random target f̂ and a predictor f with input dropout on (s′ normalised per task, task one-hot), `r_int = ‖f − f̂‖²` min-max normalised per task's rows.

use burn::module::{Module, Param};
use burn::tensor::{Device, Distribution, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::mlp::{Activation, Mlp};
use crate::running_stats::{RowGroup, RunningStats};

/// Sizes and variant of the RND networks; the defaults are the paper's sizes (`[128]×4` → 10,
/// input dropout 0.7) and the authors' release for the rest (`Sisl.py`'s `update_exploration`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RndConfig {
    pub hidden: Vec<usize>,
    pub output: usize,
    /// Probability that an input feature of the predictor is dropped.
    pub input_dropout: f64,
    /// The release's per-task RND: s′ normalised by a running mean and variance per task
    /// (updated with every batch), the networks conditioned on the policy's task columns (the
    /// one-hot; PEARL's latent), the bonus min-max scaled over each task's rows. False: raw s′,
    /// unconditioned, min-max over the whole batch (sisl before #24).
    pub per_task: bool,
    /// The predictor trains on every `train_every`-th update (the release's Maze2D
    /// `rnd_train_freq` = 2000, counted from the first update); 1: every update.
    pub train_every: u64,
    /// The bonus comes from the predictor with its input dropout, as the release's (whose one
    /// forward pass serves both); false: from the predictor without dropout.
    pub bonus_dropout: bool,
    /// After every hidden layer of the target and the predictor (the release: ReLU).
    pub activation: Activation,
}

impl Default for RndConfig {
    fn default() -> Self {
        RndConfig {
            hidden: vec![128; 4],
            output: 10,
            input_dropout: 0.7,
            per_task: true,
            train_every: 2000,
            bonus_dropout: true,
            activation: Activation::Relu,
        }
    }
}

impl RndConfig {
    /// Networks over s′ (and, with `per_task`, `conditions` columns), and `groups` sets of
    /// running statistics (one per task).
    pub fn init(&self, state_dim: usize, conditions: usize, groups: usize, device: &Device) -> Rnd {
        let input = state_dim + if self.per_task { conditions } else { 0 };
        Rnd {
            // Fixed, so untracked: a tracked target's forward graphs never reach a backward pass
            // and were never freed (~6 MB per π_imp update at paper sizes).
            target: Mlp::new(input, &self.hidden, self.output, self.activation, device).no_grad(),
            predictor: Mlp::new(input, &self.hidden, self.output, self.activation, device),
            stats: RunningStats::new(groups.max(1), state_dim, device),
            calls: Param::from_tensor(Tensor::zeros([1], device)).set_require_grad(false),
            input_dropout: self.input_dropout,
            per_task: self.per_task,
            train_every: self.train_every.max(1),
            bonus_dropout: self.bonus_dropout,
            output: self.output,
        }
    }
}

/// The target is never trained: its parameters track no gradients and its output is detached.
#[derive(Module, Debug)]
pub struct Rnd {
    target: Mlp,
    predictor: Mlp,
    /// s′'s running mean and variance per task (used with `per_task`).
    stats: RunningStats,
    /// Batches [`Self::step`] has been called on (what `train_every` counts).
    calls: Param<Tensor<1>>,
    #[module(skip)]
    input_dropout: f64,
    #[module(skip)]
    per_task: bool,
    #[module(skip)]
    train_every: u64,
    #[module(skip)]
    bonus_dropout: bool,
    #[module(skip)]
    output: usize,
}

/// What [`Rnd::step`] hands the SAC update: the bonus, and the predictor's loss to train on
/// when this batch is one of its `train_every`.
pub struct RndStep {
    /// `[n, 1]`, in [0, 1], without autodiff.
    pub bonus: Tensor<2>,
    /// The predictor's loss with its graph, on a batch it trains on; none otherwise.
    pub loss: Option<Tensor<1>>,
    /// The predictor's loss on the batch, trained on or not.
    pub loss_value: f64,
}

impl Rnd {
    /// One batch's RND: the input ([`Self::input`], updating the statistics), the error with
    /// dropout, the bonus from it (`bonus_dropout`) or from a pass without dropout, and — when the
    /// predictor trains on this batch (the first and every `train_every`-th) — its loss. Only such a
    /// batch's pass is tracked: a graph that never reaches a backward pass is never freed (a
    /// learner grew by gigabytes in a dozen iterations before this).
    pub fn step(&mut self, s2: Tensor<2>, conditions: Tensor<2>, groups: &[RowGroup]) -> RndStep {
        let input = self.input(s2, conditions, groups);
        let calls = self.calls.val().into_scalar::<f32>() as u64;
        let counter_device = self.calls.val().device();
        self.calls = Param::from_tensor(Tensor::full([1], (calls + 1) as f32, &counter_device)).set_require_grad(false);
        let train = calls.is_multiple_of(self.train_every);
        let plain = self.valid();
        let (error, loss) = if train {
            let error = self.error(input.clone(), true);
            (error.clone().detach().inner(), Some(self.loss(error)))
        } else {
            (plain.error(input.clone().inner(), true), None)
        };
        let loss_value = plain.loss(error.clone()).into_scalar::<f32>() as f64;
        let bonus_error = if self.bonus_dropout { error } else { plain.error(input.inner(), false) };
        let bonus = self.intrinsic_reward(bonus_error, groups);
        RndStep { bonus, loss, loss_value }
    }

    /// The networks' input for a batch of next states `s2` (`[n, state_dim]`) with the policy's
    /// conditioning columns `conditions` (`[n, c]`) and its rows' task groups: with `per_task`, s′
    /// normalised by its task's statistics (updated with these rows first) ⊕ the conditions;
    /// otherwise s′ as it is. Gradients stopped.
    pub fn input(&mut self, s2: Tensor<2>, conditions: Tensor<2>, groups: &[RowGroup]) -> Tensor<2> {
        if !self.per_task {
            return s2.detach();
        }
        let [n, d] = s2.dims();
        let device = s2.device();
        let x: Vec<f32> = s2.into_data().iter::<f32>().collect();
        let normalised = self.stats.update_and_normalise(&x, groups);
        let s = Tensor::<2>::from_data(TensorData::new(normalised, [n, d]), &device);
        Tensor::cat(vec![s, conditions.detach()], 1)
    }

    /// Squared prediction error per row on `input` ([`Self::input`]); `dropout` applies the
    /// predictor's input dropout (inverted scaling).
    ///
    /// # Shapes
    /// `[n, input] → [n, 1]`
    pub fn error(&self, input: Tensor<2>, dropout: bool) -> Tensor<2> {
        let target = self.target.forward(input.clone()).detach();
        let input = if dropout && self.input_dropout > 0.0 {
            let keep = 1.0 - self.input_dropout;
            let mask = Tensor::random(input.shape(), Distribution::Bernoulli(keep), &input.device());
            input * mask.div_scalar(keep)
        } else {
            input
        };
        (self.predictor.forward(input) - target).square().sum_dim(1)
    }

    /// The same networks with the target and the statistics untracked again (after loading a
    /// checkpoint's record into them, whatever the record's loader did with the parameters' tracking).
    pub fn with_fixed_target(self) -> Self {
        Rnd { target: self.target.no_grad(), stats: self.stats.no_grad(), calls: self.calls.set_require_grad(false), ..self }
    }

    /// The predictor's training loss from its per-row squared errors `error` ([`Self::error`]
    /// with dropout): the mean squared error per output.
    pub fn loss(&self, error: Tensor<2>) -> Tensor<1> {
        error.mean().div_scalar(self.output as f64)
    }

    /// The intrinsic reward from per-row errors `error`: scaled to [0, 1] over each task's rows
    /// (`per_task`, the release) or over the whole batch. Gradients stopped.
    ///
    /// # Shapes
    /// `[n, 1] → [n, 1]`
    pub fn intrinsic_reward(&self, error: Tensor<2>, groups: &[RowGroup]) -> Tensor<2> {
        let n = error.dims()[0];
        let device = error.device();
        let e: Vec<f32> = error.detach().into_data().iter::<f32>().collect();
        let whole = [RowGroup { group: 0, start: 0, len: n }];
        let spans = if self.per_task { groups } else { &whole[..] };
        let mut out = vec![0.0f32; n];
        for g in spans {
            let rows = &e[g.start..g.start + g.len];
            let (lo, hi) = rows.iter().fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
            let span = (hi - lo).max(1e-8);
            for (o, &v) in out[g.start..g.start + g.len].iter_mut().zip(rows) {
                *o = (v - lo) / span;
            }
        }
        Tensor::from_data(TensorData::new(out, [n, 1]), &device)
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

    /// The sisl-before-#24 variant: raw s′, unconditioned, min-max over the batch.
    fn plain(hidden: Vec<usize>, output: usize, input_dropout: f64) -> RndConfig {
        RndConfig {
            hidden,
            output,
            input_dropout,
            per_task: false,
            train_every: 1,
            bonus_dropout: false,
            activation: Activation::LeakyRelu,
        }
    }

    #[test]
    fn intrinsic_reward_is_min_max_normalised_over_the_batch_or_per_task() {
        let device = Device::flex();
        device.seed(1);
        let groups = [RowGroup { group: 0, start: 0, len: 16 }, RowGroup { group: 1, start: 16, len: 16 }];
        let s = Tensor::<2>::random([32, 3], Distribution::Normal(0.0, 1.0), &device);
        let range = |r: &[f32]| r.iter().fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        let mut whole = plain(vec![16], 4, 0.7).init(3, 0, 1, &device);
        let x = whole.input(s.clone(), Tensor::zeros([32, 0], &device), &groups);
        let r = values(whole.intrinsic_reward(whole.error(x, false), &groups));
        let (lo, hi) = range(&r);
        assert!(lo.abs() < 1e-6 && (hi - 1.0).abs() < 1e-6, "{lo} {hi}");
        let (a, b) = (range(&r[..16]), range(&r[16..]));
        assert!(a != (0.0, 1.0) || b != (0.0, 1.0), "one half holds the batch's extremes");
        let mut per_task = RndConfig { hidden: vec![16], output: 4, ..RndConfig::default() }.init(3, 2, 2, &device);
        let one_hot = Tensor::<2>::from_data(
            TensorData::new((0..32).flat_map(|i| if i < 16 { [1.0f32, 0.0] } else { [0.0, 1.0] }).collect::<Vec<_>>(), [32, 2]),
            &device,
        );
        let x = per_task.input(s, one_hot, &groups);
        assert_eq!(x.dims(), [32, 5], "s′ ⊕ the one-hot");
        let r = values(per_task.intrinsic_reward(per_task.error(x, true), &groups));
        for half in [&r[..16], &r[16..]] {
            let (lo, hi) = range(half);
            assert!(lo.abs() < 1e-6 && (hi - 1.0).abs() < 1e-6, "each task's rows span [0, 1]: {lo} {hi}");
        }
    }

    #[test]
    fn per_task_inputs_are_normalised_by_their_own_tasks_statistics() {
        let device = Device::flex();
        let mut rnd = RndConfig { hidden: vec![8], output: 2, ..RndConfig::default() }.init(1, 1, 2, &device);
        // Task 0's states near 100, task 1's near -3: each normalised to mean 0 by its own numbers.
        let s: Vec<f32> = (0..8).map(|i| if i < 4 { 100.0 + i as f32 } else { -3.0 - i as f32 }).collect();
        let groups = [RowGroup { group: 0, start: 0, len: 4 }, RowGroup { group: 1, start: 4, len: 4 }];
        let x = rnd.input(Tensor::from_data(TensorData::new(s, [8, 1]), &device), Tensor::zeros([8, 1], &device), &groups);
        let x = values(x.narrow(1, 0, 1));
        for half in [&x[..4], &x[4..]] {
            let mean = half.iter().sum::<f32>() / 4.0;
            // Not exactly 0: the starting count 1e-4 at mean 0 pulls each mean by ~1e-4 of its size.
            assert!(mean.abs() < 1e-2 && half.iter().all(|v| v.abs() < 2.0), "{x:?}");
        }
    }

    #[test]
    fn training_lowers_the_error_on_seen_states_more_than_on_unseen_ones() {
        let device = Device::flex().autodiff();
        device.seed(2);
        let mut rnd = plain(vec![64, 64], 8, 0.0).init(2, 0, 1, &device);
        let mut opt = AdamConfig::new().init();
        // Seen: a small cluster around (1, 1). Unseen: far away at (-4, 3).
        let seen = Tensor::<2>::random([128, 2], Distribution::Normal(0.0, 0.1), &device).add_scalar(1.0);
        let unseen = Tensor::<2>::from_data(TensorData::new(vec![-4.0f32, 3.0], [1, 2]), &device);
        let target_before = values(rnd.target.forward(unseen.clone()));
        for _ in 0..300 {
            let loss = rnd.loss(rnd.error(seen.clone(), true));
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
        let (mut target, mut predictor, mut stats) = (Tracked(0), Tracked(0), Tracked(0));
        rnd.target.visit(&mut target);
        rnd.predictor.visit(&mut predictor);
        rnd.stats.visit(&mut stats);
        assert_eq!(target.0 + stats.0, 0, "target or statistics parameters track gradients");
        assert!(predictor.0 > 0, "the predictor must stay trainable");
    }

    #[test]
    fn the_predictor_trains_on_the_first_batch_and_every_train_every_th() {
        let device = Device::flex();
        let mut rnd = RndConfig { hidden: vec![8], output: 2, train_every: 3, ..RndConfig::default() }.init(2, 1, 1, &device);
        let groups = [RowGroup { group: 0, start: 0, len: 4 }];
        let due: Vec<bool> =
            (0..7).map(|_| rnd.step(Tensor::ones([4, 2], &device), Tensor::ones([4, 1], &device), &groups).loss.is_some()).collect();
        assert_eq!(due, [true, false, false, true, false, false, true]);
        // The count is part of the module's record, so a checkpoint resumes the cadence.
        let bytes = crate::weights::to_bytes(&rnd);
        let fresh = RndConfig { hidden: vec![8], output: 2, train_every: 3, ..RndConfig::default() }.init(2, 1, 1, &device);
        let mut back = crate::weights::load_bytes(fresh, &bytes).unwrap().with_fixed_target();
        assert!(back.step(Tensor::ones([4, 2], &device), Tensor::ones([4, 1], &device), &groups).loss.is_none(), "call 7 is not due");
    }

    #[test]
    fn only_a_batch_the_predictor_trains_on_is_tracked() {
        // A tracked pass that never reaches a backward pass is never freed: the learner grew by
        // ~0.3 GB per iteration when every batch's pass was tracked and 1 in 2,000 trained.
        let device = Device::flex().autodiff();
        let mut rnd = RndConfig { hidden: vec![8], output: 2, train_every: 2, ..RndConfig::default() }.init(2, 1, 1, &device);
        let groups = [RowGroup { group: 0, start: 0, len: 4 }];
        let mut step = || rnd.step(Tensor::ones([4, 2], &device), Tensor::ones([4, 1], &device), &groups);
        let (due, skipped) = (step(), step());
        assert!(due.loss.as_ref().is_some_and(|l| l.is_tracked()) && !due.bonus.is_tracked());
        assert!(skipped.loss.is_none() && !skipped.bonus.is_tracked() && skipped.loss_value > 0.0);
    }

    #[test]
    fn dropout_only_where_asked() {
        let device = Device::flex();
        device.seed(3);
        let rnd = plain(vec![128; 4], 10, 0.7).init(4, 0, 1, &device);
        let s = Tensor::<2>::ones([8, 4], &device);
        assert_eq!(values(rnd.error(s.clone(), false)), values(rnd.error(s.clone(), false)));
        assert_ne!(values(rnd.error(s.clone(), true)), values(rnd.error(s, false)));
    }
}
