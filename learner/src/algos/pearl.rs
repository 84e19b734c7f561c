//! PEARL (and PEARL+RND): context-based meta-RL without skills — SiMPL's task sampling, episodes, buffers and Set Transformer encoder, with a flat SAC π(a | s, e) on low-level transitions in place of π_h.

use std::path::Path;

use burn::module::Module;
use burn::optim::GradientsParams;
use sisl_nets::weights::{load_bytes, to_bytes};
use sisl_protocol::{EpisodeOrder, PolicyKind};

use super::{MetaTrainer, Saved};
use crate::checkpoint::{LearnerState, LearnerWeights};
use crate::clock::{Arrived, Clock, EpisodeResult, check_interrupt};
use crate::flat_sac::{FlatBatch, FlatMetrics, FlatSac};
use crate::improvement::{ImprovementMetrics, add};
use crate::report::UpdateMetrics;
use crate::sac::SacMetrics;
use crate::task_contexts::{TaskContexts, context_updates};
use crate::test_agents::flat::FlatAgents;
use crate::test_agents::{PolicyService, TaskAgents};

/// The flat policy π(a | s, e) with its critics, the task encoder and the per-task buffers of env steps.
pub struct Pearl {
    flat: FlatSac,
    ctx: TaskContexts,
}

impl Pearl {
    pub fn new(c: &Clock, tasks: usize) -> Self {
        let intrinsic = if c.config.run.algo.flat_rnd() { c.config.sisl.imp.intrinsic } else { 0.0 };
        let flat = FlatSac::for_tasks(&c.config, c.dims, c.config.high_level.net.e_dim, intrinsic, 0.0, &c.device);
        Pearl { flat, ctx: TaskContexts::new(c, tasks, c.config.sisl.imp.buffer_size) }
    }

    /// One update: the flat SAC on rows conditioned on e, the encoder's KL term in the critic's
    /// loss. `kl` is NaN (there is no prior to be close to); `alpha` is the entropy temperature.
    fn update_once(&mut self, c: &mut Clock) -> (SacMetrics, f64, FlatMetrics) {
        let b = self.ctx.task_batch(c);
        let t_all = b.tasks();
        let enc = b.encode(&self.ctx.encoder, 0..t_all);
        let batch = FlatBatch::with_latent(&b.raw_rows, enc.e, c.layout.state, c.layout.z, &c.device);
        let extra = enc.weighted_kl.div_scalar(t_all as f64);
        let _span = tracing::info_span!("flat_sac_and_encoder").entered();
        let (m, mut grads) = self.flat.update_with(&batch, None, Some(extra));
        let params = GradientsParams::from_module(&mut grads, &self.ctx.encoder);
        self.ctx.step_encoder(c.config.high_level.lr, params, &enc.tuning_kls);
        c.updates += 1;
        let sac = SacMetrics { critic_loss: m.critic_loss, policy_loss: m.policy_loss, q_mean: m.q_mean, kl: f64::NAN, alpha: m.alpha };
        (sac, enc.kl_value / t_all as f64, m)
    }
}

impl MetaTrainer for Pearl {
    fn low_level(&self) -> bool {
        true
    }

    /// SiMPL's episodes, every one under the flat policy (slot 0 of the flat-policy service).
    fn orders(&mut self, c: &mut Clock, tasks: Vec<usize>) -> Vec<EpisodeOrder> {
        self.ctx.orders(c, tasks, PolicyKind::Flat)
    }

    fn publish(&mut self, c: &mut Clock) -> anyhow::Result<(u64, u64)> {
        Ok((c.io.policy_version(), c.io.publish_flat(c.updates, 0, &to_bytes(&self.flat.policy))?))
    }

    /// Every episode's low-level rows into the task's buffers.
    fn observe(&mut self, _c: &mut Clock, arrived: Vec<Arrived>) -> anyhow::Result<Vec<EpisodeResult>> {
        let mut results = Vec::new();
        for mut a in arrived {
            let rows = a.take_low_rows();
            self.ctx.push(a.episode, a.result.task as usize, &rows);
            results.push(a.result);
        }
        Ok(results)
    }

    /// SiMPL's budget with one transition counted per H_s env steps, so PEARL gets as many
    /// gradient steps per episode as π_h does.
    fn update(&mut self, c: &mut Clock) -> anyhow::Result<(UpdateMetrics, usize)> {
        let new = self.ctx.new_rows();
        let n = context_updates(&c.config, new, new.div_ceil(c.dims.horizon));
        let mut m = UpdateMetrics::default();
        let mut flat_sum = FlatMetrics::default();
        for _ in 0..n {
            check_interrupt()?;
            let _span = tracing::info_span!("update").entered();
            let (sac, encoder_kl, flat) = self.update_once(c);
            m.add((sac, encoder_kl));
            add(&mut flat_sum, &flat, 1.0);
        }
        m.finish(n);
        m.improvement = Some(ImprovementMetrics::flat(flat_sum, n));
        Ok((m, n))
    }

    fn beta(&self) -> f64 {
        self.ctx.beta.mean()
    }

    fn save(&self, _c: &Clock, dir: &Path) -> anyhow::Result<Saved> {
        self.ctx.save_buffers(dir)?;
        let f = &self.flat;
        Ok(Saved {
            weights: LearnerWeights {
                policy: to_bytes(&f.policy),
                critic: to_bytes(&f.critic),
                target: to_bytes(&f.target),
                encoder: to_bytes(&self.ctx.encoder),
            },
            alpha: f.alpha,
            beta: self.ctx.beta.clone(),
            imp_alpha: None,
            refresh_due: false,
            reward_steps: None,
            refine_steps: None,
        })
    }

    fn restore(&mut self, w: &LearnerWeights, state: &LearnerState, dir: &Path) -> anyhow::Result<()> {
        let load = |e: sisl_nets::NetsError| anyhow::anyhow!("checkpoint {}: {e}", dir.display());
        let f = &mut self.flat;
        f.policy = load_bytes(f.policy.clone(), &w.policy).map_err(load)?;
        f.critic = load_bytes(f.critic.clone(), &w.critic).map_err(load)?;
        f.target = load_bytes(f.target.clone(), &w.target).map_err(load)?.no_grad();
        f.alpha = state.alpha;
        self.ctx.restore(w, state, load)
    }

    fn resume(&mut self, _c: &mut Clock, dir: &Path, _state: &LearnerState) -> anyhow::Result<String> {
        self.ctx.load_buffers(dir)?;
        Ok(String::new())
    }

    /// As the paper modified PEARL: e fixed at each test task's posterior mean, a copy of π, Q, Q̄
    /// and α per task fine-tuned on its own episodes.
    fn test_agents(&mut self, c: &mut Clock, n_tasks: usize) -> anyhow::Result<Box<dyn TaskAgents>> {
        let policy = to_bytes(&self.flat.policy);
        let latents = self.ctx.test_latents(c, n_tasks, PolicyService::Flat, &policy)?;
        Ok(Box::new(FlatAgents::from_meta_trained(c, &self.flat, latents)))
    }
}
