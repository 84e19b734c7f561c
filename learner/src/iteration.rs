//! One meta-training iteration of the learner: the work order (SiMPL's prior-e and posterior-e episodes per π_h task — PEARL's under its flat π(a | s, e) — one π_imp episode per π_imp task under SISL's fairness rule), collection into the buffers, the updates, the log, and SISL's periodic skill refresh.

use std::time::Instant;

use burn::module::Module;
use rand::seq::SliceRandom;
use sisl_config::Ablation;
use sisl_protocol::{EpisodeOrder, PolicyKind, WorkOrder};

use crate::buffer::HlBuffer;
use crate::imp_sac::ImpMetrics;
use crate::improvement::{ImprovementMetrics, add};
use crate::io::Interrupted;
use crate::learner::{Learner, fresh_sac};
use crate::report::UpdateMetrics;

impl Learner {
    /// A π_imp episode on training task `task`.
    fn improvement_order(&mut self, task: usize) -> EpisodeOrder {
        EpisodeOrder { policy: PolicyKind::Improvement as u32, ..self.order(0, task, Vec::new(), true, 0) }
    }

    /// Publishes π_imp (SISL); returns its version (0 without π_imp).
    fn publish_improvement(&mut self) -> anyhow::Result<u64> {
        let Some(imp) = &self.improvement else { return Ok(0) };
        let _span = tracing::info_span!("publish_improvement").entered();
        let bytes = sisl_nets::weights::to_bytes(&imp.sac.policy);
        self.io.publish_improvement(self.updates, 0, &bytes)
    }

    fn publish_policy(&mut self) -> anyhow::Result<u64> {
        let _span = tracing::info_span!("publish_policy").entered();
        let bytes = sisl_nets::weights::to_bytes(&self.sac.policy);
        self.io.publish_policy(self.updates, 0, &bytes)
    }

    /// One meta-training iteration: collect, update, log.
    pub fn train_iteration(&mut self) -> anyhow::Result<()> {
        let _span = tracing::info_span!("iteration", n = self.iteration + 1).entered();
        let n_train = self.rl.len();
        let mut tasks: Vec<usize> = (0..n_train).collect();
        tasks.shuffle(&mut self.rng);
        let per_iter = match self.config.run.tasks_per_iteration {
            0 => n_train,
            k => k.min(n_train),
        };
        tasks.truncate(per_iter);
        // SISL's fairness rule: half of the sampled tasks run π_h, the other half π_imp.
        let imp_tasks: Vec<usize> = match &self.improvement {
            Some(_) if !self.config.sisl.has(Ablation::NoImp) => tasks.split_off(tasks.len() / 2),
            _ => Vec::new(),
        };
        tasks.sort_unstable();
        let mut episodes = Vec::new();
        let mut prior_ids = std::collections::BTreeSet::new();
        for &task in &tasks {
            let latent = self.prior_latent();
            let o = self.order(0, task, latent, true, 0);
            prior_ids.insert(o.episode);
            episodes.push(o);
            let latent = if self.enc[task].is_empty() { self.prior_latent() } else { self.posterior_latent(task) };
            episodes.push(self.order(0, task, latent, true, 0));
        }
        for &task in &imp_tasks {
            let o = self.improvement_order(task);
            episodes.push(o);
        }
        let (version, improvement_version) = match &self.flat {
            // PEARL: every episode runs the flat π(a | s, e), slot 0 of the flat-policy service.
            Some(flat) => {
                for o in &mut episodes {
                    o.policy = PolicyKind::Improvement as u32;
                }
                let bytes = sisl_nets::weights::to_bytes(&flat.policy);
                (self.io.policy_version, self.io.publish_improvement(self.updates, 0, &bytes)?)
            }
            None => (self.publish_policy()?, self.publish_improvement()?),
        };
        let order = WorkOrder {
            iteration: self.iteration as u32 + 1,
            policy_version: version,
            skill_version: self.skill_version,
            improvement_version,
            episodes,
        };
        let layout = self.layout;
        let (collected, arrived) = self.collect_in_order(order)?;
        let mut results = Vec::new();
        let mut imp_results = Vec::new();
        // (π_imp results are logged beside π_h's: `log` tells them apart by policy.)
        let mut new_rows = 0usize;
        let mut new_imp_rows = 0usize;
        let pearl = self.flat.is_some();
        for mut a in arrived {
            let task = a.result.task as usize;
            if pearl {
                // PEARL learns from the low-level rows.
                a.rows = a.low.take().map(|(low, _)| low).unwrap_or_default();
            }
            let is_imp = !pearl && a.policy == PolicyKind::Improvement as u32;
            if let (Some(imp), Some((low, traj))) = (self.improvement.as_mut(), a.low) {
                if is_imp {
                    new_imp_rows += imp.store_improvement_rows(task, &low);
                }
                imp.offer_online(task, traj)?;
            }
            if is_imp {
                imp_results.push(a.result);
                continue;
            }
            for r in a.rows.chunks(layout.width()) {
                self.rl[task].push(r);
                if prior_ids.contains(&a.episode) {
                    self.enc[task].push(r);
                }
                new_rows += 1;
            }
            results.push(a.result);
        }
        let hl = &self.config.high_level;
        let tasks_per_update = hl.prior_tasks + hl.posterior_tasks;
        // PEARL's rows are env steps: counted per H_s of them, it gets as many updates per
        // episode as π_h does.
        let new_transitions = if pearl { new_rows.div_ceil(self.dims.horizon) } else { new_rows };
        let n_updates = if new_rows == 0 { 0 } else { (hl.reuse_rate * new_transitions / (tasks_per_update * hl.batch_size)).max(1) };
        let update_started = Instant::now();
        let mut m = UpdateMetrics::default();
        let mut flat_sum = ImpMetrics::default();
        for _ in 0..n_updates {
            // Ctrl-C is answered within one update, not after the iteration's (tens of seconds).
            if sisl_protocol::shutdown::requested() {
                return Err(Interrupted.into());
            }
            let _span = tracing::info_span!("update").entered();
            let (sac, encoder_kl, flat) = self.update();
            m.add((sac, encoder_kl));
            if let Some(f) = flat {
                add(&mut flat_sum, &f, 1.0);
            }
        }
        m.finish(n_updates);
        if pearl {
            m.improvement = Some(ImprovementMetrics::flat(flat_sum, n_updates));
        }
        if let Some(imp) = self.improvement.as_mut() {
            m.improvement = Some(imp.update(new_imp_rows, &mut self.rng));
            let bytes = sisl_nets::weights::to_bytes(&imp.reward);
            // Step = this iteration's number: the skill-trainer relabels iteration k + 1 with R̂ of k.
            self.io.publish_reward_model(self.iteration as u64 + 1, &bytes)?;
        }
        let update_s = update_started.elapsed().as_secs_f64();
        self.iteration += 1;
        let of = self.config.run.iterations;
        results.extend(imp_results);
        self.log("train", self.iteration, &results, &m, n_updates, collected.env_steps, collected.seconds, update_s, collected.policy_lag)?;
        if self.improvement.is_some() && self.iteration.is_multiple_of(self.config.sisl.k_iter) && self.iteration < of {
            self.refresh_due = true;
            self.refresh_skills()?;
        }
        // After the refresh, so that a resumed run starts with the skills and π_h it had.
        if self.iteration.is_multiple_of(self.config.run.checkpoint_every) || self.iteration == of {
            self.checkpoint()?;
        }
        Ok(())
    }

    /// SISL's periodic refresh: the skill-trainer's refined skills become the acting skills and
    /// the KL prior; π_h, Q_h, λ and the π_h buffers start over (unless `no_reinit`). Actors pick
    /// the new version up at the next work order, never mid-episode.
    pub fn refresh_skills(&mut self) -> anyhow::Result<()> {
        let _span = tracing::info_span!("skill_refresh").entered();
        self.io.request_refresh(self.iteration as u32)?;
        let (skills, version) = self.io.wait_for_skills(self.skills.clone(), self.timeout())?;
        self.skills = skills.no_grad();
        self.skill_version = version;
        let keep = self.config.sisl.has(Ablation::NoReinit);
        if !keep {
            self.sac = fresh_sac(&self.config, self.dims, &self.device);
            let hl = &self.config.high_level;
            self.rl = (0..self.rl.len()).map(|_| HlBuffer::new(self.layout, hl.buffer_size)).collect();
        }
        self.refresh_due = false;
        let pi_h = if keep { "kept (no_reinit)" } else { "re-initialised" };
        eprintln!("learner: skills v{version} after iteration {}; π_h, Q_h, λ and their buffers {pi_h}", self.iteration);
        Ok(())
    }
}
