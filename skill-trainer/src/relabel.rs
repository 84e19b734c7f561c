//! SISL's maximum-return relabelling of the offline data (Eq. 5–7): Ĝ(τ̃) = max_i Σ_t γ^t R̂(s_t, a_t, i), bounded by the largest return, refreshed round-robin; windows drawn by P_B_off = softmax(Ĝ/T), and the mixing weight β.

use std::ops::Range;

use burn::tensor::{Device, Tensor, TensorData};
use rand::RngExt;
use sisl_envs::dataset::OfflineDataset;
use sisl_nets::RewardModel;

/// The offline episodes long enough for a window, with their relabelled returns.
pub struct OfflinePriorities {
    episodes: Vec<Range<usize>>,
    /// Ĝ per episode.
    pub g_hat: Vec<f64>,
    cursor: usize,
    horizon: usize,
}

/// β = exp(Ḡ_on/T) / (exp(Ḡ_on/T) + exp(Ḡ_off/T)) (Eq. 7), computed stably; 0 without online data.
pub fn mixing_weight(g_on: Option<f64>, g_off: f64, temperature: f64) -> f64 {
    match g_on {
        None => 0.0,
        Some(on) => 1.0 / (1.0 + ((g_off - on) / temperature).exp()),
    }
}

impl OfflinePriorities {
    /// Every episode starts at `initial` (the authors use the maximum return, so unlabelled data
    /// is not starved before R̂ has learned anything).
    pub fn new(ds: &OfflineDataset, horizon: usize, initial: f64) -> Self {
        let episodes: Vec<Range<usize>> = ds.episodes().into_iter().filter(|e| e.len() >= horizon).collect();
        OfflinePriorities { g_hat: vec![initial; episodes.len()], episodes, cursor: 0, horizon }
    }

    pub fn len(&self) -> usize {
        self.episodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.episodes.is_empty()
    }

    /// Ḡ_off, the mean relabelled return.
    pub fn mean(&self) -> f64 {
        self.g_hat.iter().sum::<f64>() / self.g_hat.len().max(1) as f64
    }

    /// Where the round-robin relabelling goes on from.
    pub fn cursor(&self) -> usize {
        self.cursor
    }

    /// Puts back Ĝ and the cursor of [`Self::g_hat`] and [`Self::cursor`] (a resumed run).
    pub fn restore(&mut self, g_hat: Vec<f64>, cursor: usize) -> anyhow::Result<()> {
        if g_hat.len() != self.episodes.len() || (cursor >= g_hat.len() && !g_hat.is_empty()) {
            anyhow::bail!("Ĝ of {} episodes at {cursor}, the dataset has {} episodes", g_hat.len(), self.episodes.len());
        }
        (self.g_hat, self.cursor) = (g_hat, cursor);
        Ok(())
    }

    /// Relabels the next `n` episodes (round-robin) with R̂ over its tasks, scoring each task's
    /// predicted rewards by `score`.
    pub fn refresh(&mut self, n: usize, ds: &OfflineDataset, model: &RewardModel, score: Score, device: &Device) {
        let tasks = model.tasks();
        let (sd, ad) = (ds.obs_dim, ds.act_dim);
        for _ in 0..n.min(self.episodes.len()) {
            let e = self.episodes[self.cursor].clone();
            let len = e.len();
            let width = sd + ad + tasks;
            let mut x = Vec::with_capacity(len * tasks * width);
            for i in 0..tasks {
                for t in e.clone() {
                    x.extend_from_slice(&ds.observations[t * sd..(t + 1) * sd]);
                    x.extend_from_slice(&ds.actions[t * ad..(t + 1) * ad]);
                    x.extend((0..tasks).map(|k| if k == i { 1.0 } else { 0.0 }));
                }
            }
            let input = Tensor::<2>::from_data(TensorData::new(x, [len * tasks, width]), device);
            let r = model.forward(input).into_data().try_into_vec::<f32>().expect("R̂ outputs f32");
            self.g_hat[self.cursor] = r.chunks(len).map(|task_r| score.of(task_r)).fold(f64::NEG_INFINITY, f64::max);
            self.cursor = (self.cursor + 1) % self.episodes.len();
        }
    }

    /// Starts of `n` windows: an episode drawn by softmax(Ĝ/T) (uniformly when `uniform`), then a
    /// window uniformly inside it.
    pub fn sample_starts(&self, n: usize, temperature: f64, uniform: bool, rng: &mut impl rand::Rng) -> Vec<usize> {
        let top = self.g_hat.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let weights: Vec<f64> = self.g_hat.iter().map(|g| if uniform { 1.0 } else { ((g - top) / temperature).exp() }).collect();
        let total: f64 = weights.iter().sum();
        (0..n)
            .map(|_| {
                let mut u = rng.random::<f64>() * total;
                let i = weights.iter().position(|w| {
                    u -= w;
                    u <= 0.0
                });
                let e = &self.episodes[i.unwrap_or(self.episodes.len() - 1)];
                rng.random_range(e.start..=e.end - self.horizon)
            })
            .collect()
    }
}

/// What one task's predicted rewards along an offline episode are worth (`sisl.relabel`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Score {
    /// Σ_t γ^t R̂ (Eq. 5), at most `cap` (none: unbounded).
    Discounted { gamma: f64, cap: Option<f64> },
    /// The steps with R̂ > `bound`, at most `max` (the authors' release).
    Events { bound: f64, max: f64 },
}

impl Score {
    /// The score `config` asks for, `gamma` discounting Eq. 5.
    pub fn of_config(c: &sisl_config::SislConfig, gamma: f64) -> Self {
        match c.relabel {
            sisl_config::Relabel::Discounted => Score::Discounted { gamma, cap: Some(c.return_max) },
            sisl_config::Relabel::DiscountedUncapped => Score::Discounted { gamma, cap: None },
            sisl_config::Relabel::Events => Score::Events { bound: c.reward_bound, max: c.return_max },
        }
    }

    fn of(self, r: &[f32]) -> f64 {
        match self {
            Score::Discounted { gamma, cap } => discounted(r, gamma).min(cap.unwrap_or(f64::INFINITY)),
            Score::Events { bound, max } => (r.iter().filter(|&&x| x as f64 > bound).count() as f64).min(max),
        }
    }
}

fn discounted(r: &[f32], gamma: f64) -> f64 {
    r.iter().rev().fold(0.0, |acc, &x| x as f64 + gamma * acc)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::windows::tests::dataset;

    #[test]
    fn beta_follows_eq_7() {
        assert_eq!(mixing_weight(None, 1.0, 0.5), 0.0);
        assert!((mixing_weight(Some(1.0), 1.0, 0.5) - 0.5).abs() < 1e-12);
        // exp(1/0.5) / (exp(1/0.5) + exp(0)) = e² / (e² + 1)
        let want = 2f64.exp() / (2f64.exp() + 1.0);
        assert!((mixing_weight(Some(1.0), 0.0, 0.5) - want).abs() < 1e-12);
        assert!(mixing_weight(Some(-500.0), 500.0, 0.5) >= 0.0);
    }

    #[test]
    fn discounting() {
        assert!((discounted(&[1.0, 0.0, 2.0], 0.5) - (1.0 + 0.25 * 2.0)).abs() < 1e-12);
    }

    #[test]
    fn events_are_counted_above_the_bound_up_to_the_cap() {
        let r = [0.1, 0.9, 0.85, 0.75, 2.0];
        // 0.9, 0.85 and 2.0 exceed 0.8: 3 events.
        assert_eq!(Score::Events { bound: 0.8, max: 4.0 }.of(&r), 3.0);
        assert_eq!(Score::Events { bound: 0.8, max: 1.0 }.of(&r), 1.0);
        assert_eq!(Score::Events { bound: 0.8, max: 1.0 }.of(&[0.5; 100]), 0.0);
        // The discounted sum of 100 steps of 0.5 is far above any Maze2D return, unless bounded.
        assert!(Score::Discounted { gamma: 0.99, cap: None }.of(&[0.5; 100]) > 30.0);
        assert_eq!(Score::Discounted { gamma: 0.99, cap: Some(1.0) }.of(&[0.5; 100]), 1.0);
        assert!((Score::Discounted { gamma: 0.5, cap: Some(1.0) }.of(&[0.0, 0.8]) - 0.4).abs() < 1e-6);
        let c = sisl_config::SislConfig::default();
        assert_eq!(Score::of_config(&c, 0.99), Score::Discounted { gamma: 0.99, cap: Some(1.0) }, "Ĝ is bounded by default");
    }

    #[test]
    fn sampling_follows_the_softmax_of_the_relabelled_returns() {
        let ds = dataset(&[20, 20, 5]);
        let mut p = OfflinePriorities::new(&ds, 10, 1.0);
        assert_eq!(p.len(), 2, "the 5-step episode holds no window");
        // Ĝ = (1, 0) at T = 0.5: P = (e², 1)/(e² + 1) ≈ (0.881, 0.119).
        p.g_hat = vec![1.0, 0.0];
        let mut rng = sisl_core::rng::seeded(3, 0);
        let starts = p.sample_starts(20_000, 0.5, false, &mut rng);
        assert!(starts.iter().all(|&s| s <= 10 || (20..=30).contains(&s)));
        let first = starts.iter().filter(|&&s| s < 20).count() as f64 / 20_000.0;
        assert!((first - 0.881).abs() < 0.01, "{first}");
        let uniform = p.sample_starts(20_000, 0.5, true, &mut rng);
        let first = uniform.iter().filter(|&&s| s < 20).count() as f64 / 20_000.0;
        assert!((first - 0.5).abs() < 0.02, "{first}");
    }

    #[test]
    fn refresh_takes_the_best_task_return() {
        // R̂ with zero weights outputs its last bias; make it 1 so Σ γ^t over 20 steps is known.
        let device = Device::flex();
        let ds = dataset(&[20, 20]);
        let model = sisl_nets::RewardModelConfig { hidden: vec![4], ..Default::default() }.init(1, 1, 3, &device);
        struct Const;
        impl burn::module::ModuleMapper for Const {
            fn map_float<const D: usize>(&mut self, p: burn::module::Param<Tensor<D>>) -> burn::module::Param<Tensor<D>> {
                p.map(|t| if D == 1 { t.ones_like() } else { t.zeros_like() })
            }
        }
        let model = burn::module::Module::map(model, &mut Const);
        let mut p = OfflinePriorities::new(&ds, 10, 1.0);
        p.refresh(1, &ds, &model, Score::Discounted { gamma: 0.9, cap: None }, &device);
        let want = (1.0 - 0.9f64.powi(20)) / (1.0 - 0.9);
        assert!((p.g_hat[0] - want).abs() < 1e-4, "{} vs {want}", p.g_hat[0]);
        assert_eq!(p.g_hat[1], 1.0, "only one episode was refreshed");
        // Counting events instead: R̂ = 1 is no event above 1.5, and one at each of the 20 steps above 0.5.
        p.refresh(1, &ds, &model, Score::Events { bound: 1.5, max: 1.0 }, &device);
        assert_eq!(p.g_hat[1], 0.0);
        p.refresh(1, &ds, &model, Score::Events { bound: 0.5, max: 50.0 }, &device);
        assert_eq!(p.g_hat[0], 20.0);
    }
}
