//! Meta-test agents without skills: a flat SAC per test task on its low-level transitions — SAC's from scratch, or a copy of PEARL's meta-trained π(a | s, e) with e fixed at the task's posterior mean.

use burn::tensor::{Tensor, TensorData};

use super::{PolicyService, TaskAgents};
use crate::buffer::{RowLayout, TransitionRing};
use crate::clock::check_interrupt;

use crate::clock::{Arrived, Clock};
use crate::flat_sac::{FlatBatch, FlatMetrics, FlatSac, FlatShape};
use crate::improvement::{ImprovementMetrics, add};
use crate::report::UpdateMetrics;

/// Per test task: a flat SAC, its buffer of `[s, a, r, done, s']` rows, and its latent (empty for
/// SAC, whose policy takes a one-task one-hot instead).
pub struct FlatAgents {
    sacs: Vec<FlatSac>,
    buffers: Vec<TransitionRing>,
    latents: Vec<Vec<f32>>,
    shape: FlatShape,
}

/// Gradient updates per task for `new_rows` low-level transitions: `updates_per_transition` per
/// H_s steps, the same number of updates per episode as the skill methods' π_h gets (one
/// high-level transition per H_s steps).
pub fn updates_for(updates_per_transition: f64, new_rows: usize, horizon: usize) -> usize {
    (updates_per_transition * new_rows as f64 / horizon.max(1) as f64).ceil() as usize
}

impl FlatAgents {
    /// SAC and SAC+RND: a fresh one-task flat SAC per test task (SAC+RND takes π_imp's δ_ext and
    /// δ_int, SAC the same δ_ext without the bonus).
    pub fn from_scratch(l: &Clock, n_tasks: usize, rnd: bool) -> Self {
        let intrinsic = if rnd { l.config.sisl.imp.intrinsic } else { 0.0 };
        let sacs = (0..n_tasks).map(|_| FlatSac::for_tasks(&l.config, l.dims, 1, intrinsic, 0.0, &l.device)).collect();
        Self::new(l, sacs, vec![Vec::new(); n_tasks])
    }

    /// PEARL: a copy of the meta-trained flat SAC per task (fresh optimizers), conditioned on
    /// `latents[task]`.
    pub fn from_meta_trained(l: &Clock, meta: &FlatSac, latents: Vec<Vec<f32>>) -> Self {
        let sacs = latents.iter().map(|_| meta.fork()).collect();
        Self::new(l, sacs, latents)
    }

    fn new(l: &Clock, sacs: Vec<FlatSac>, latents: Vec<Vec<f32>>) -> Self {
        let shape = FlatShape { state: l.dims.state, action: l.dims.action, tasks: 1 };
        let layout = RowLayout { state: shape.state, z: shape.action };
        let buffers = latents.iter().map(|_| TransitionRing::new(layout, l.config.sisl.imp.buffer_size)).collect();
        FlatAgents { sacs, buffers, latents, shape }
    }
}

impl TaskAgents for FlatAgents {
    fn service(&self) -> PolicyService {
        PolicyService::Flat
    }

    fn latents(&self) -> &[Vec<f32>] {
        &self.latents
    }

    fn weights(&self) -> Vec<Vec<u8>> {
        self.sacs.iter().map(|a| sisl_nets::weights::to_bytes(&a.policy)).collect()
    }

    fn observe(&mut self, task: usize, episode: &Arrived) -> usize {
        let Some((rows, _)) = &episode.low else { return 0 };
        let buffer = &mut self.buffers[task];
        let w = buffer.layout().width();
        for r in rows.chunks_exact(w) {
            buffer.push(r);
        }
        rows.len() / w
    }

    /// [`updates_for`] updates per task, each on a `meta_test.batch_size` batch of its buffer.
    fn fine_tune(&mut self, l: &mut Clock, new_rows: &[usize]) -> anyhow::Result<(UpdateMetrics, usize)> {
        let mt = l.config.meta_test.clone();
        let w = RowLayout { state: self.shape.state, z: self.shape.action }.width();
        let mut sum = FlatMetrics::default();
        let mut n_updates = 0;
        for (task, &new) in new_rows.iter().enumerate() {
            for _ in 0..updates_for(mt.updates_per_transition, new, l.dims.horizon) {
                check_interrupt()?;
                let mut rows = Vec::new();
                self.buffers[task].sample_into(mt.batch_size, &mut l.rng, &mut rows);
                let n = rows.len() / w;
                let latent = &self.latents[task];
                let batch = if latent.is_empty() {
                    FlatBatch::from_rows(&rows, &vec![0; n], self.shape, &l.device)
                } else {
                    let e: Vec<f32> = latent.iter().copied().cycle().take(n * latent.len()).collect();
                    let e = Tensor::<2>::from_data(TensorData::new(e, [n, latent.len()]), &l.device);
                    FlatBatch::with_latent(&rows, e, self.shape.state, self.shape.action, &l.device)
                };
                let _span = tracing::info_span!("sac_update").entered();
                add(&mut sum, &self.sacs[task].update(&batch, None), 1.0);
                n_updates += 1;
                l.updates += 1;
            }
        }
        Ok((metrics(sum, n_updates), n_updates))
    }
}

/// The iteration's averages in the metrics columns: the SAC columns hold the flat SAC's critic
/// and policy losses, Q and α (`kl` is NaN: there is no prior), the π_imp columns the same plus
/// log π and RND's numbers.
fn metrics(sum: FlatMetrics, n: usize) -> UpdateMetrics {
    let improvement = ImprovementMetrics::flat(sum, n);
    let mean = improvement.imp;
    let mut m = UpdateMetrics::default();
    m.sac.critic_loss = mean.critic_loss;
    m.sac.policy_loss = mean.policy_loss;
    m.sac.q_mean = mean.q_mean;
    m.sac.kl = f64::NAN;
    m.sac.alpha = mean.alpha;
    m.improvement = Some(improvement);
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_update_per_horizon_of_new_steps_times_the_rate() {
        assert_eq!(updates_for(1.0, 2000, 10), 200);
        assert_eq!(updates_for(0.25, 2000, 10), 50);
        assert_eq!(updates_for(0.25, 15, 10), 1);
        assert_eq!(updates_for(0.25, 0, 10), 0);
    }
}
