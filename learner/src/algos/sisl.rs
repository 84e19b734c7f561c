//! SISL: SiMPL plus the skill-improvement policy π_imp (SAC with RND) on half the tasks, the online buffers `B_on`, the reward model R̂ for the skill-trainer's relabelling, and the skill refresh every K_iter iterations.

use std::path::Path;

use burn::module::Module;
use sisl_config::run_dir::RunDir;
use sisl_config::{Ablation, Budget, OnlineIntake};
use sisl_nets::weights::to_bytes;
use sisl_protocol::{EpisodeOrder, EpisodeSet, PolicyKind};

use super::simpl::Simpl;
use super::{MetaTrainer, Saved};
use crate::checkpoint::{LearnerState, LearnerWeights};
use crate::clock::{Arrived, Clock, EpisodeResult};
use crate::improvement::{Improvement, Steps};
use crate::report::UpdateMetrics;
use crate::task_contexts::context_updates;
use crate::test_agents::TaskAgents;

/// SiMPL's part and π_imp's, what this iteration fed them, and whether a refresh is owed.
pub struct Sisl {
    simpl: Simpl,
    imp: Improvement,
    /// The refresh after the current iteration has been asked for and its skills not taken in yet.
    refresh_due: bool,
    /// This iteration's new `B_imp` transitions: π_imp's, and π_h's posterior ones.
    new_imp_rows: usize,
    new_posterior_rows: usize,
    /// Transitions of this iteration's episodes that entered `B_on`.
    entered_online: usize,
    /// The refinement steps the next work order carries.
    refine_steps: u32,
}

impl Sisl {
    pub fn new(c: &Clock, tasks: usize) -> Self {
        let imp = Improvement::new(&c.config, c.dims, tasks, &c.device);
        Sisl {
            simpl: Simpl::new(c, tasks),
            imp,
            refresh_due: false,
            new_imp_rows: 0,
            new_posterior_rows: 0,
            entered_online: 0,
            // The first iteration has earned no budget yet.
            refine_steps: c.config.sisl.skill_steps_per_iteration as u32,
        }
    }

    /// Whether this iteration's `episode` of `policy` runs π_h with e ~ q_e(·|c) (SiMPL's
    /// orders mark the prior-e ones).
    fn is_posterior(&self, policy: PolicyKind, episode: u64) -> bool {
        policy == PolicyKind::High && !self.simpl.ctx.is_prior(episode)
    }

    /// Whether this iteration's `episode` of `policy` is offered to `B_on`: π_imp's and the
    /// posterior-e π_h episodes, the prior-e ones too under `online_intake = "all"`.
    fn offered_online(&self, c: &Clock, policy: PolicyKind, episode: u64) -> bool {
        policy == PolicyKind::Flat || self.is_posterior(policy, episode) || c.config.sisl.online_intake == OnlineIntake::All
    }

    /// This iteration's π_imp and R̂ updates and the next iteration's refinement steps, as
    /// `sisl.budget` counts them; `pi_h` is π_h's updates of the iteration.
    fn budget(&self, c: &Clock, pi_h: usize) -> (Steps, usize) {
        let s = &c.config.sisl;
        let (i, h) = (&s.imp, c.dims.horizon);
        let (steps, refine) = match s.budget {
            Budget::Paper => (Steps { imp: pi_h, reward: pi_h }, pi_h),
            Budget::Release => {
                let ratio = i.update_ratio;
                let loops = (self.new_imp_rows + self.new_posterior_rows) / h / i.tasks_per_update;
                let n = ((loops as f64 * ratio) as usize).max(ratio as usize);
                let skill = (self.entered_online as f64 / h as f64 * s.skill_train_ratio) as usize;
                (Steps { imp: n, reward: n }, skill.min(2 * n).max(s.skill_train_ratio as usize))
            }
            Budget::Fixed => {
                let per_batch = (i.tasks_per_update * i.batch_size) as f64;
                let n = if self.new_imp_rows == 0 { 0 } else { ((i.update_ratio * self.new_imp_rows as f64 / per_batch) as usize).max(1) };
                (Steps { imp: n, reward: s.reward_updates }, s.skill_steps_per_iteration)
            }
        };
        let imp = if s.has(Ablation::NoImp) { 0 } else { steps.imp };
        (Steps { imp, ..steps }, refine.max(1))
    }

    /// The periodic refresh: the skill-trainer's refined skills become the acting skills and the
    /// KL prior; π_h, Q_h and λ start over (unless `no_reinit`), their buffers too unless
    /// `refresh_keeps_buffers`, then the warm-up (`refresh_warmup`). Actors pick the new version
    /// up at the next work order, never mid-episode.
    fn refresh_skills(&mut self, c: &mut Clock) -> anyhow::Result<()> {
        let _span = tracing::info_span!("skill_refresh").entered();
        c.io.request_refresh(c.iteration as u32)?;
        let (skills, version) = c.io.wait_for_skills(c.skills.clone(), c.timeout())?;
        c.skills = skills.no_grad();
        c.skill_version = version;
        let s = &c.config.sisl;
        let (keep, keep_buffers, warm) = (s.has(Ablation::NoReinit), s.refresh_keeps_buffers, s.refresh_warmup);
        if !keep {
            self.simpl.reinitialise(c, keep_buffers);
        }
        self.refresh_due = false;
        let pi_h = match (keep, keep_buffers) {
            (true, _) => "π_h, Q_h, λ and their buffers kept (no_reinit)",
            (false, true) => "π_h, Q_h and λ re-initialised, their buffers kept",
            (false, false) => "π_h, Q_h, λ and their buffers re-initialised",
        };
        eprintln!("learner: skills v{version} after iteration {}; {pi_h}", c.iteration);
        if warm && !keep {
            self.warm_up(c)?;
        }
        Ok(())
    }

    /// The release's warm-up of a re-initialised π_h: one posterior-e episode per training task
    /// under the new skills (into π_h's buffers only: not `B_on`, not `B_imp`), then π_h's updates
    /// for them, SiMPL's count.
    fn warm_up(&mut self, c: &mut Clock) -> anyhow::Result<()> {
        let _span = tracing::info_span!("refresh_warmup").entered();
        let mut episodes = Vec::new();
        for task in 0..c.train_tasks {
            let latent = self.simpl.ctx.latent(c, task);
            episodes.push(c.order(PolicyKind::High, EpisodeSet::Train, task, latent, true, 0));
        }
        let (policy, _) = self.simpl.publish(c)?;
        let order = sisl_protocol::WorkOrder {
            iteration: c.iteration as u32,
            policy_version: policy,
            skill_version: c.skill_version,
            flat_version: 0,
            refine_steps: 0,
            episodes,
        };
        let (_, arrived) = c.collect_in_order(order)?;
        let before = self.simpl.ctx.new_rows();
        for a in arrived {
            self.simpl.take(a);
        }
        let new = self.simpl.ctx.new_rows() - before;
        let n = context_updates(&c.config, new, new);
        self.simpl.updates(c, n)?;
        eprintln!("learner: π_h warmed up on {} posterior episodes ({new} high-level transitions), {n} updates", c.train_tasks);
        Ok(())
    }
}

impl MetaTrainer for Sisl {
    fn low_level(&self) -> bool {
        true
    }

    /// `B_on` starts from the offline data where `sisl.online_start` asks for it.
    fn start(&mut self, _c: &mut Clock, offline: Option<&Path>) -> anyhow::Result<()> {
        if !self.imp.starts_from_offline() {
            return Ok(());
        }
        let Some(path) = offline else {
            anyhow::bail!("sisl.online_start = \"offline\" needs the offline dataset: pass --offline DATASET");
        };
        let ds = sisl_envs::dataset::OfflineDataset::read_npz(path).map_err(|e| anyhow::anyhow!("dataset {}: {e}", path.display()))?;
        self.imp.start_online_from(&ds)?;
        let online = &self.imp.online;
        let per_task = online.iter().map(|b| b.transitions()).sum::<usize>() / online.len().max(1);
        eprintln!("learner: B_on starts from the offline data, {per_task} transitions per task");
        Ok(())
    }

    /// The fairness rule: half of the sampled tasks run π_h (SiMPL's two episodes each), the
    /// other half one π_imp episode each (all run π_h under `no_imp`).
    /// π_imp's and the posterior-e π_h episodes are offered to `B_on`, the prior-e ones too under
    /// `online_intake = "all"`.
    fn orders(&mut self, c: &mut Clock, mut tasks: Vec<usize>) -> Vec<EpisodeOrder> {
        let imp_tasks = if c.config.sisl.has(Ablation::NoImp) { Vec::new() } else { tasks.split_off(tasks.len() / 2) };
        let mut episodes = self.simpl.orders(c, tasks);
        for task in imp_tasks {
            episodes.push(c.order(PolicyKind::Flat, EpisodeSet::Train, task, Vec::new(), true, 0));
        }
        (self.new_imp_rows, self.new_posterior_rows, self.entered_online) = (0, 0, 0);
        for o in &mut episodes {
            o.online = self.offered_online(c, o.policy, o.episode);
        }
        episodes
    }

    fn refine_steps(&self) -> u32 {
        self.refine_steps
    }

    fn publish(&mut self, c: &mut Clock) -> anyhow::Result<(u64, u64)> {
        let (policy, _) = self.simpl.publish(c)?;
        let _span = tracing::info_span!("publish_flat").entered();
        Ok((policy, c.io.publish_flat(c.updates, 0, &to_bytes(&self.imp.sac.policy))?))
    }

    /// π_imp's episodes into `B_imp` (π_h's posterior ones too under `imp.posterior_episodes`),
    /// the ordered ones offered to `B_on`, π_h's into SiMPL's buffers; π_h's outcomes first, then
    /// π_imp's.
    fn observe(&mut self, c: &mut Clock, arrived: Vec<Arrived>) -> anyhow::Result<Vec<EpisodeResult>> {
        let mut results = Vec::new();
        let mut imp_results = Vec::new();
        let posterior_to_imp = c.config.sisl.imp.posterior_episodes;
        for mut a in arrived {
            let task = a.result.task as usize;
            let is_imp = a.policy == PolicyKind::Flat as u32;
            let policy = if is_imp { PolicyKind::Flat } else { PolicyKind::High };
            if let Some((low, traj)) = a.low.take() {
                if is_imp {
                    self.new_imp_rows += self.imp.store_improvement_rows(task, &low);
                } else if posterior_to_imp && self.is_posterior(policy, a.episode) {
                    self.new_posterior_rows += self.imp.store_improvement_rows(task, &low);
                }
                let len = traj.len();
                if self.offered_online(c, policy, a.episode) && self.imp.offer_online(task, traj)? {
                    self.entered_online += len;
                }
            }
            if is_imp {
                imp_results.push(a.result);
            } else {
                results.push(self.simpl.take(a));
            }
        }
        results.extend(imp_results);
        Ok(results)
    }

    /// SiMPL's updates, then π_imp's and R̂'s; R̂ goes to the skill-trainer, stamped with this
    /// iteration's number (the skill-trainer relabels iteration k + 1 with R̂ of k).
    fn update(&mut self, c: &mut Clock) -> anyhow::Result<(UpdateMetrics, usize)> {
        let (mut m, n) = self.simpl.update(c)?;
        let (steps, refine) = self.budget(c, n);
        let mut im = self.imp.update(steps, &mut c.rng);
        self.refine_steps = refine as u32;
        im.refine_steps = refine;
        m.improvement = Some(im);
        c.io.publish_reward_model(c.iteration as u64 + 1, &to_bytes(&self.imp.reward))?;
        Ok((m, n))
    }

    fn beta(&self) -> f64 {
        self.simpl.beta()
    }

    fn after_iteration(&mut self, c: &mut Clock) -> anyhow::Result<()> {
        if c.iteration.is_multiple_of(c.config.sisl.k_iter) && c.iteration < c.config.run.iterations {
            self.refresh_due = true;
            self.refresh_skills(c)?;
        }
        Ok(())
    }

    fn finish_pending(&mut self, c: &mut Clock) -> anyhow::Result<bool> {
        if !self.refresh_due {
            return Ok(false);
        }
        self.refresh_skills(c)?;
        Ok(true)
    }

    /// Writes the episode ids of the learner's `B_on` copies, to compare with the skill-trainer's.
    fn end_training(&self, c: &Clock) -> anyhow::Result<()> {
        let ids: Vec<Vec<u64>> = self.imp.online.iter().map(sisl_core::replay::OnlineBuffer::episode_ids).collect();
        std::fs::write(RunDir::new(&c.run_dir).online_digest("learner"), serde_json::to_vec(&ids)?)?;
        Ok(())
    }

    /// SiMPL's part, then π_imp, R̂, `B_imp`, `B_on` and the acting skills of this iteration (the
    /// refreshed ones after a K_iter refresh: what a resumed skill-trainer serves again).
    fn save(&self, c: &Clock, dir: &Path) -> anyhow::Result<Saved> {
        let mut saved = self.simpl.save(c, dir)?;
        self.imp.save(dir)?;
        sisl_core::atomic_file::write_atomic(&dir.join(sisl_config::run_dir::ACTING_SKILLS), &to_bytes(&c.skills))?;
        saved.imp_alpha = Some(self.imp.sac.alpha);
        saved.refresh_due = self.refresh_due;
        saved.reward_steps = Some(self.imp.reward_steps);
        saved.refine_steps = Some(self.refine_steps);
        Ok(saved)
    }

    fn restore(&mut self, w: &LearnerWeights, state: &LearnerState, dir: &Path) -> anyhow::Result<()> {
        self.simpl.restore(w, state, dir)
    }

    /// SiMPL's buffers, π_imp, R̂, `B_imp` and `B_on`; R̂ is published again for the
    /// skill-trainer's next relabelling.
    fn resume(&mut self, c: &mut Clock, dir: &Path, state: &LearnerState) -> anyhow::Result<String> {
        self.simpl.resume(c, dir, state)?;
        let alpha = state.imp_alpha.ok_or_else(|| anyhow::anyhow!("{}: the checkpoint has no π_imp (not a SISL run's)", dir.display()))?;
        self.imp.load(dir, alpha)?;
        // A checkpoint from before R̂'s step count was kept was written after its pre-training.
        self.imp.reward_steps = state.reward_steps.unwrap_or(1);
        self.refresh_due = state.refresh_due;
        self.refine_steps = state.refine_steps.unwrap_or(c.config.sisl.skill_steps_per_iteration as u32);
        c.io.publish_reward_model(c.iteration as u64, &to_bytes(&self.imp.reward))?;
        let online = self.imp.online.iter().map(|b| b.trajectories().len()).sum::<usize>();
        Ok(format!(" with π_imp, R̂, B_imp and {online} B_on trajectories"))
    }

    /// Meta-test fine-tunes π_h alone, as in SiMPL.
    fn test_agents(&mut self, c: &mut Clock, n_tasks: usize) -> anyhow::Result<Box<dyn TaskAgents>> {
        self.simpl.test_agents(c, n_tasks)
    }
}
