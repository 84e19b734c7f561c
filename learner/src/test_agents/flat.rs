//! Meta-test agents without skills: a flat SAC per test task on its low-level transitions — SAC's from scratch, SAC+HER's from scratch given the goal with hindsight-relabelled replay, or a copy of PEARL's meta-trained π(a | s, e) with e fixed at the task's posterior mean.

use burn::tensor::{Tensor, TensorData};

use super::{PolicyService, TaskAgents};
use crate::buffer::{RowLayout, TransitionRing};
use crate::clock::check_interrupt;

use crate::clock::{Arrived, Clock};
use crate::flat_sac::{FlatBatch, FlatMetrics, FlatSac, FlatShape};
use crate::her::HerReplay;
use crate::improvement::{ImprovementMetrics, add};
use crate::report::UpdateMetrics;
use sisl_config::run::GOAL_DIM;
use sisl_envs::Goal;

/// Per test task: a flat SAC, its replay of `[s, a, r, done, s']` rows, and its latent (empty for
/// SAC, whose policy takes a one-task one-hot instead; SAC+HER's goal position; PEARL's e).
pub struct FlatAgents {
    sacs: Vec<FlatSac>,
    replays: Vec<Replay>,
    latents: Vec<Vec<f32>>,
    shape: FlatShape,
    /// SAC+HER: the share of goals relabelled (`meta_test.her_future`).
    her_future: f64,
}

/// Where a task's batches come from.
enum Replay {
    /// Its transitions, drawn uniformly, conditioned on the task's fixed latent.
    Uniform(TransitionRing),
    /// SAC+HER: its whole episodes, each row conditioned on its own (relabelled) goal.
    Hindsight(HerReplay, Goal),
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

    /// SAC+HER: a fresh flat SAC per test task over states and a goal position, with hindsight
    /// replay; the actors condition each task's policy on its goal.
    pub fn goal_conditioned(l: &Clock, goals: &[Goal]) -> Self {
        let sacs = goals.iter().map(|_| FlatSac::for_tasks(&l.config, l.dims, GOAL_DIM, 0.0, 0.0, &l.device)).collect();
        let latents = goals.iter().map(|g| vec![g.position[0] as f32, g.position[1] as f32]).collect();
        let mut agents = Self::new(l, sacs, latents);
        let capacity = l.config.sisl.imp.buffer_size;
        agents.replays = goals.iter().map(|&g| Replay::Hindsight(HerReplay::new(l.dims.state, l.dims.action, capacity), g)).collect();
        agents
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
        let replays = latents.iter().map(|_| Replay::Uniform(TransitionRing::new(layout, l.config.sisl.imp.buffer_size))).collect();
        FlatAgents { sacs, replays, latents, shape, her_future: l.config.meta_test.her_future }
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
        let w = RowLayout { state: self.shape.state, z: self.shape.action }.width();
        match &mut self.replays[task] {
            Replay::Uniform(buffer) => rows.chunks_exact(w).for_each(|r| buffer.push(r)),
            Replay::Hindsight(replay, _) => replay.push_episode(rows),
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
                let (rows, latents) = match &self.replays[task] {
                    Replay::Uniform(buffer) => {
                        let mut rows = Vec::new();
                        buffer.sample_into(mt.batch_size, &mut l.rng, &mut rows);
                        let n = rows.len() / w;
                        (rows, self.latents[task].iter().copied().cycle().take(n * self.latents[task].len()).collect())
                    }
                    Replay::Hindsight(replay, goal) => replay.sample(mt.batch_size, *goal, self.her_future, &mut l.rng),
                };
                let n = rows.len() / w;
                let batch = if latents.is_empty() {
                    FlatBatch::from_rows(&rows, &vec![0; n], self.shape, &l.device)
                } else {
                    let e = Tensor::<2>::from_data(TensorData::new(latents, [n, self.latents[task].len()]), &l.device);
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
