//! SiMPL: π_h over frozen skills, KL-regularised SAC toward the skill prior, with the Set Transformer task encoder trained through the critic; per task one prior-e and one posterior-e episode an iteration.

use std::path::Path;

use burn::module::Module;
use sisl_nets::GradShards;
use sisl_nets::weights::{load_bytes, to_bytes};
use sisl_protocol::{EpisodeOrder, PolicyKind};

use super::{MetaTrainer, Saved};
use crate::checkpoint::{LearnerState, LearnerWeights};
use crate::clock::{Arrived, Clock, EpisodeResult, check_interrupt};
use crate::report::UpdateMetrics;
use crate::sac::HighLevelSac;
use crate::task_contexts::{TaskContexts, context_updates};
use crate::test_agents::high::HighAgents;
use crate::test_agents::{PolicyService, TaskAgents};
use crate::update::high_level_update;

/// π_h, Q_h, Q̄_h and λ, the task encoder and the per-task buffers.
pub struct Simpl {
    pub sac: HighLevelSac,
    pub ctx: TaskContexts,
    /// The update's gradient shards (`run.threads` of them).
    shards: GradShards,
}

impl Simpl {
    pub fn new(c: &Clock, tasks: usize) -> Self {
        let sac = HighLevelSac::fresh(&c.config, c.dims, &c.device);
        let ctx = TaskContexts::new(c, tasks, c.config.high_level.buffer_size);
        Simpl { sac, ctx, shards: GradShards::new(c.config.run.threads) }
    }

    /// Takes an episode of π_h into the buffers; its outcome.
    pub fn take(&mut self, a: Arrived) -> EpisodeResult {
        self.ctx.push(a.episode, a.result.task as usize, &a.rows);
        a.result
    }

    /// π_h, Q_h and λ start over, and their buffers unless `keep_buffers` (SISL's refresh; the
    /// encoder and its buffers stay).
    pub fn reinitialise(&mut self, c: &Clock, keep_buffers: bool) {
        self.sac = HighLevelSac::fresh(&c.config, c.dims, &c.device);
        if !keep_buffers {
            self.ctx.clear_rl();
        }
    }

    /// `n` of π_h's updates (the iteration's, or a warm-up's).
    pub fn updates(&mut self, c: &mut Clock, n: usize) -> anyhow::Result<UpdateMetrics> {
        let mut m = UpdateMetrics::default();
        for _ in 0..n {
            check_interrupt()?;
            let _span = tracing::info_span!("update").entered();
            m.add(high_level_update(c, &mut self.ctx, &mut self.sac, &self.shards));
        }
        m.finish(n);
        Ok(m)
    }
}

impl MetaTrainer for Simpl {
    fn low_level(&self) -> bool {
        false
    }

    fn orders(&mut self, c: &mut Clock, tasks: Vec<usize>) -> Vec<EpisodeOrder> {
        self.ctx.orders(c, tasks, PolicyKind::High)
    }

    fn publish(&mut self, c: &mut Clock) -> anyhow::Result<(u64, u64)> {
        let _span = tracing::info_span!("publish_policy").entered();
        Ok((c.io.publish_policy(c.updates, 0, &to_bytes(&self.sac.policy))?, 0))
    }

    fn observe(&mut self, _c: &mut Clock, arrived: Vec<Arrived>) -> anyhow::Result<Vec<EpisodeResult>> {
        Ok(arrived.into_iter().map(|a| self.take(a)).collect())
    }

    /// `reuse_rate` · new transitions / (tasks per update · batch) updates, at least one.
    fn update(&mut self, c: &mut Clock) -> anyhow::Result<(UpdateMetrics, usize)> {
        let new = self.ctx.new_rows();
        let n = context_updates(&c.config, new, new);
        Ok((self.updates(c, n)?, n))
    }

    fn beta(&self) -> f64 {
        self.ctx.beta.mean()
    }

    fn save(&self, _c: &Clock, dir: &Path) -> anyhow::Result<Saved> {
        self.ctx.save_buffers(dir)?;
        let [policy, critic, target] = self.sac.to_bytes();
        Ok(Saved {
            weights: LearnerWeights { policy, critic, target, encoder: to_bytes(&self.ctx.encoder) },
            alpha: self.sac.alpha,
            beta: self.ctx.beta.clone(),
            imp_alpha: None,
            refresh_due: false,
            reward_steps: None,
            refine_steps: None,
        })
    }

    fn restore(&mut self, w: &LearnerWeights, state: &LearnerState, dir: &Path) -> anyhow::Result<()> {
        let load = |e: sisl_nets::NetsError| anyhow::anyhow!("checkpoint {}: {e}", dir.display());
        self.sac.policy = load_bytes(self.sac.policy.clone(), &w.policy).map_err(load)?;
        self.sac.critic = load_bytes(self.sac.critic.clone(), &w.critic).map_err(load)?;
        self.sac.target = load_bytes(self.sac.target.clone(), &w.target).map_err(load)?.no_grad();
        self.sac.alpha = state.alpha;
        self.ctx.restore(w, state, load)
    }

    fn resume(&mut self, _c: &mut Clock, dir: &Path, _state: &LearnerState) -> anyhow::Result<String> {
        self.ctx.load_buffers(dir)?;
        Ok(String::new())
    }

    /// A copy of the meta-trained π_h per test task, e fixed at the posterior mean of its
    /// context episodes.
    fn test_agents(&mut self, c: &mut Clock, n_tasks: usize) -> anyhow::Result<Box<dyn TaskAgents>> {
        let policy = to_bytes(&self.sac.policy);
        let latents = self.ctx.test_latents(c, n_tasks, PolicyService::High, &policy)?;
        Ok(Box::new(HighAgents::from_meta_trained(c, &self.sac, latents)))
    }
}
